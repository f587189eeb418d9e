//! The SVG renderer: a scene as hand-made SVG text.

use std::fmt::Write as _;

use super::scene::{Anchor, Prim, Scene};
use super::style::{BAND_OPACITY, MARKER_RADIUS, Shape, TEXT};
use super::{HEIGHT, WIDTH, Xy};

/// Escapes text for XML content and attribute values.
pub(super) fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// A coordinate with at most two decimals, without trailing zeros.
pub(super) fn num(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}

pub(super) fn path_data(paths: &[Vec<Xy>], close: bool) -> String {
    let mut d = String::new();
    for path in paths {
        for (i, &(x, y)) in path.iter().enumerate() {
            if !d.is_empty() {
                d.push(' ');
            }
            d.push(if i == 0 { 'M' } else { 'L' });
            let _ = write!(d, "{} {}", num(x), num(y));
        }
        if close && !path.is_empty() {
            d.push_str(" Z");
        }
    }
    d
}

pub(super) fn render_svg(scene: &Scene) -> String {
    let mut s = String::with_capacity(16 * 1024);
    let _ = writeln!(s, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#
    );
    if !scene.title.trim().is_empty() {
        let _ = writeln!(s, "<title>{}</title>", xml_escape(&scene.title));
    }
    for prim in &scene.prims {
        match prim {
            Prim::Rect { x, y, w, h, color } => {
                let _ = writeln!(
                    s,
                    r#"<rect x="{x}" y="{y}" width="{w}" height="{h}" fill="{}"/>"#,
                    color.hex()
                );
            }
            Prim::Band { polygons, color } => {
                let _ = writeln!(
                    s,
                    r#"<path class="band" d="{}" fill="{}" fill-opacity="{BAND_OPACITY}" stroke="none"/>"#,
                    path_data(polygons, true),
                    color.hex()
                );
            }
            Prim::Lines {
                class,
                paths,
                color,
                width,
            } => {
                let _ = writeln!(
                    s,
                    r#"<path class="{class}" d="{}" fill="none" stroke="{}" stroke-width="{width}" stroke-linejoin="round" stroke-linecap="round"/>"#,
                    path_data(paths, false),
                    color.hex()
                );
            }
            Prim::Markers {
                shape,
                centers,
                color,
            } => {
                let mut d = String::new();
                for &(cx, cy) in centers {
                    if !d.is_empty() {
                        d.push(' ');
                    }
                    if *shape == Shape::Circle {
                        let r = MARKER_RADIUS;
                        let _ = write!(
                            d,
                            "M{} {} a{r} {r} 0 1 0 {} 0 a{r} {r} 0 1 0 {} 0 Z",
                            num(cx - r),
                            num(cy),
                            num(2.0 * r),
                            num(-2.0 * r)
                        );
                    } else {
                        d.push_str(&path_data(&[shape.polygon((cx, cy), MARKER_RADIUS)], true));
                    }
                }
                let _ = writeln!(
                    s,
                    r#"<path class="markers" d="{d}" fill="{}"/>"#,
                    color.hex()
                );
            }
            Prim::Text {
                text,
                x,
                y,
                anchor,
                font,
                vertical,
            } => {
                let anchor = match anchor {
                    Anchor::Start => "start",
                    Anchor::Middle => "middle",
                    Anchor::End => "end",
                };
                let size = font.svg_size();
                // Baseline such that the text's x-height is centred on `y`.
                let baseline = y + 0.35 * size;
                let rotate = if *vertical {
                    format!(r#" transform="rotate(-90 {} {})""#, num(*x), num(*y))
                } else {
                    String::new()
                };
                let _ = writeln!(
                    s,
                    r#"<text x="{}" y="{}" font-size="{size}" font-weight="{}" text-anchor="{anchor}" fill="{}"{rotate}>{}</text>"#,
                    num(*x),
                    num(baseline),
                    font.svg_weight(),
                    TEXT.hex(),
                    xml_escape(text)
                );
            }
        }
    }
    s.push_str("</svg>\n");
    s
}
