//! The PNG renderer: a scene rasterized in pure Rust (anti-aliased shapes, the bitmap font) and
//! encoded.

use embedded_graphics::Drawable as _;
use embedded_graphics::mono_font::MonoTextStyle;
use embedded_graphics::pixelcolor::BinaryColor;
use embedded_graphics::text::{Baseline, Text};

use super::PlotError;
use super::Xy;
use super::font::FontKind;
use super::scene::{Anchor, Prim, Scene};
use super::style::{BACKGROUND, BAND_OPACITY, MARKER_RADIUS, Rgb, Shape, TEXT};

/// An RGB framebuffer plus a coverage mask for anti-aliased shapes.
#[derive(Debug)]
pub(super) struct Raster {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    cov: Vec<f32>,
    row: Vec<f32>,
    /// Bounding box of non-zero coverage: x0, y0, x1, y1 (inclusive).
    dirty: Option<(usize, usize, usize, usize)>,
}

/// A 1-bit target for the bitmap font.
#[derive(Debug)]
pub(super) struct GlyphMask {
    w: u32,
    h: u32,
    bits: Vec<bool>,
}

impl embedded_graphics::geometry::OriginDimensions for GlyphMask {
    fn size(&self) -> embedded_graphics::geometry::Size {
        embedded_graphics::geometry::Size::new(self.w, self.h)
    }
}

impl embedded_graphics::draw_target::DrawTarget for GlyphMask {
    type Color = BinaryColor;
    type Error = std::convert::Infallible;

    fn draw_iter<I>(&mut self, pixels: I) -> Result<(), Self::Error>
    where
        I: IntoIterator<Item = embedded_graphics::Pixel<Self::Color>>,
    {
        for embedded_graphics::Pixel(p, c) in pixels {
            if c == BinaryColor::On
                && p.x >= 0
                && p.y >= 0
                && (p.x as u32) < self.w
                && (p.y as u32) < self.h
            {
                self.bits[p.y as usize * self.w as usize + p.x as usize] = true;
            }
        }
        Ok(())
    }
}

impl Raster {
    pub(super) fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            rgb: [BACKGROUND.0, BACKGROUND.1, BACKGROUND.2].repeat(w * h),
            cov: vec![0.0; w * h],
            row: vec![0.0; w + 1],
            dirty: None,
        }
    }

    /// Pixel index range `[lo, hi]` covering `[a, b]`, clamped to `0..n`.
    pub(super) fn span(a: f64, b: f64, n: usize) -> Option<(usize, usize)> {
        let lo = a.floor().max(0.0);
        let hi = b.ceil().min(n as f64 - 1.0);
        // `then` also rejects NaN bounds.
        (lo <= hi).then_some((lo as usize, hi as usize))
    }

    pub(super) fn mark(&mut self, x0: usize, y0: usize, x1: usize, y1: usize) {
        self.dirty = Some(match self.dirty {
            None => (x0, y0, x1, y1),
            Some((a, b, c, d)) => (a.min(x0), b.min(y0), c.max(x1), d.max(y1)),
        });
    }

    pub(super) fn fill_rect(&mut self, x: i32, y: i32, w: i32, h: i32, c: Rgb) {
        let x0 = x.max(0) as usize;
        let y0 = y.max(0) as usize;
        let x1 = (x.saturating_add(w)).clamp(0, self.w as i32) as usize;
        let y1 = (y.saturating_add(h)).clamp(0, self.h as i32) as usize;
        for yy in y0..y1 {
            for xx in x0..x1 {
                let i = 3 * (yy * self.w + xx);
                self.rgb[i..i + 3].copy_from_slice(&[c.0, c.1, c.2]);
            }
        }
    }

    /// Adds a round-capped stroke of `width` from `a` to `b` to the mask.
    pub(super) fn stroke(&mut self, a: Xy, b: Xy, width: f64) {
        let hw = width / 2.0;
        let ext = hw + 1.0;
        let Some((x0, x1)) = Self::span(a.0.min(b.0) - ext, a.0.max(b.0) + ext, self.w) else {
            return;
        };
        let Some((y0, y1)) = Self::span(a.1.min(b.1) - ext, a.1.max(b.1) + ext, self.h) else {
            return;
        };
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        for y in y0..=y1 {
            let py = y as f64 + 0.5;
            for x in x0..=x1 {
                let px = x as f64 + 0.5;
                let t = if len2 > 0.0 {
                    (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (ex, ey) = (px - (a.0 + t * dx), py - (a.1 + t * dy));
                let d = (ex * ex + ey * ey).sqrt();
                let c = (hw + 0.5 - d).clamp(0.0, 1.0) as f32;
                let cell = &mut self.cov[y * self.w + x];
                *cell = cell.max(c);
            }
        }
        self.mark(x0, y0, x1, y1);
    }

    /// Adds a filled disk to the mask.
    pub(super) fn disk(&mut self, (cx, cy): Xy, r: f64) {
        let Some((x0, x1)) = Self::span(cx - r - 1.0, cx + r + 1.0, self.w) else {
            return;
        };
        let Some((y0, y1)) = Self::span(cy - r - 1.0, cy + r + 1.0, self.h) else {
            return;
        };
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (ex, ey) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                let c = (r + 0.5 - (ex * ex + ey * ey).sqrt()).clamp(0.0, 1.0) as f32;
                let cell = &mut self.cov[y * self.w + x];
                *cell = cell.max(c);
            }
        }
        self.mark(x0, y0, x1, y1);
    }

    /// Adds a filled polygon (even-odd rule) to the mask, with 4 sub-rows
    /// per pixel row and exact horizontal coverage.
    pub(super) fn polygon(&mut self, pts: &[Xy]) {
        if pts.len() < 3 {
            return;
        }
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts {
            xmin = xmin.min(x);
            xmax = xmax.max(x);
            ymin = ymin.min(y);
            ymax = ymax.max(y);
        }
        let Some((x0, x1)) = Self::span(xmin, xmax, self.w) else {
            return;
        };
        let Some((y0, y1)) = Self::span(ymin, ymax, self.h) else {
            return;
        };
        const SUB: usize = 4;
        let weight = 1.0 / SUB as f32;
        let mut xs: Vec<f64> = Vec::new();
        for y in y0..=y1 {
            self.row[x0..=x1].fill(0.0);
            for s in 0..SUB {
                let sy = y as f64 + (s as f64 + 0.5) / SUB as f64;
                xs.clear();
                let mut prev = pts[pts.len() - 1];
                for &cur in pts {
                    if (prev.1 <= sy) != (cur.1 <= sy) {
                        xs.push(prev.0 + (sy - prev.1) * (cur.0 - prev.0) / (cur.1 - prev.1));
                    }
                    prev = cur;
                }
                xs.sort_by(f64::total_cmp);
                for pair in xs.chunks_exact(2) {
                    let xa = pair[0].clamp(x0 as f64, x1 as f64 + 1.0);
                    let xb = pair[1].clamp(x0 as f64, x1 as f64 + 1.0);
                    if xb <= xa {
                        continue;
                    }
                    let ia = xa.floor() as usize;
                    let ib = (xb.floor() as usize).min(x1 + 1);
                    if ia == ib {
                        self.row[ia] += (xb - xa) as f32 * weight;
                    } else {
                        self.row[ia] += (ia as f64 + 1.0 - xa) as f32 * weight;
                        for cell in &mut self.row[ia + 1..ib] {
                            *cell += weight;
                        }
                        self.row[ib] += (xb - ib as f64) as f32 * weight;
                    }
                }
            }
            for x in x0..=x1 {
                let c = self.row[x].min(1.0);
                let cell = &mut self.cov[y * self.w + x];
                *cell = cell.max(c);
            }
        }
        self.mark(x0, y0, x1, y1);
    }

    /// Paints the mask in `color` at `opacity` and clears it.
    pub(super) fn composite(&mut self, color: Rgb, opacity: f32) {
        let Some((x0, y0, x1, y1)) = self.dirty.take() else {
            return;
        };
        let src = [f32::from(color.0), f32::from(color.1), f32::from(color.2)];
        for y in y0..=y1 {
            for x in x0..=x1 {
                let k = y * self.w + x;
                let a = self.cov[k] * opacity;
                self.cov[k] = 0.0;
                if a <= 0.0 {
                    continue;
                }
                for (ch, s) in self.rgb[3 * k..3 * k + 3].iter_mut().zip(src) {
                    *ch = (f32::from(*ch) * (1.0 - a) + s * a)
                        .round()
                        .clamp(0.0, 255.0) as u8;
                }
            }
        }
    }

    pub(super) fn marker(&mut self, shape: Shape, c: Xy) {
        if shape == Shape::Circle {
            self.disk(c, MARKER_RADIUS);
        } else {
            self.polygon(&shape.polygon(c, MARKER_RADIUS));
        }
    }

    pub(super) fn text(
        &mut self,
        s: &str,
        (x, y): Xy,
        anchor: Anchor,
        font: FontKind,
        vertical: bool,
    ) {
        let tw = font.width(s);
        let th = font.height();
        if tw <= 0 {
            return;
        }
        let mut mask = GlyphMask {
            w: tw as u32,
            h: th as u32,
            bits: vec![false; (tw * th) as usize],
        };
        let style = MonoTextStyle::new(font.mono(), BinaryColor::On);
        let origin = embedded_graphics::geometry::Point::zero();
        let Ok(_) = Text::with_baseline(s, origin, style, Baseline::Top).draw(&mut mask);
        let shift = match anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => f64::from(tw) / 2.0,
            Anchor::End => f64::from(tw),
        };
        // Top-left corner of the (possibly turned) text box.
        let (ox, oy) = if vertical {
            (
                (x - f64::from(th) / 2.0).round() as i64,
                (y - shift).round() as i64,
            )
        } else {
            (
                (x - shift).round() as i64,
                (y - f64::from(th) / 2.0).round() as i64,
            )
        };
        for my in 0..th as i64 {
            for mx in 0..tw as i64 {
                if !mask.bits[(my * i64::from(tw) + mx) as usize] {
                    continue;
                }
                // Turned text reads upwards: glyph column mx goes to row tw-1-mx.
                let (dx, dy) = if vertical {
                    (my, i64::from(tw) - 1 - mx)
                } else {
                    (mx, my)
                };
                let (px, py) = (ox + dx, oy + dy);
                if px >= 0 && py >= 0 && (px as usize) < self.w && (py as usize) < self.h {
                    let i = 3 * (py as usize * self.w + px as usize);
                    self.rgb[i..i + 3].copy_from_slice(&[TEXT.0, TEXT.1, TEXT.2]);
                }
            }
        }
    }

    pub(super) fn draw(&mut self, scene: &Scene) {
        for prim in &scene.prims {
            match prim {
                Prim::Rect { x, y, w, h, color } => self.fill_rect(*x, *y, *w, *h, *color),
                Prim::Band { polygons, color } => {
                    for poly in polygons {
                        self.polygon(poly);
                    }
                    self.composite(*color, BAND_OPACITY as f32);
                }
                Prim::Lines {
                    paths,
                    color,
                    width,
                    ..
                } => {
                    for path in paths {
                        for pair in path.windows(2) {
                            self.stroke(pair[0], pair[1], *width);
                        }
                    }
                    self.composite(*color, 1.0);
                }
                Prim::Markers {
                    shape,
                    centers,
                    color,
                } => {
                    for &c in centers {
                        self.marker(*shape, c);
                    }
                    self.composite(*color, 1.0);
                }
                Prim::Text {
                    text,
                    x,
                    y,
                    anchor,
                    font,
                    vertical,
                } => self.text(text, (*x, *y), *anchor, *font, *vertical),
            }
        }
    }

    pub(super) fn encode_png(&self) -> Result<Vec<u8>, PlotError> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Balanced);
        let encode = |e: png::EncodingError| PlotError::Encode(e.to_string());
        let mut writer = encoder.write_header().map_err(encode)?;
        writer.write_image_data(&self.rgb).map_err(encode)?;
        writer.finish().map_err(encode)?;
        Ok(out)
    }
}
