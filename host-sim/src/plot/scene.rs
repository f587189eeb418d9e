//! The scene: the layout of a chart in pixel coordinates, as primitives that both renderers
//! draw.

use super::axis::Axis;
use super::clip::{Rect, clip_polygon, clip_polyline, clip_segment};
use super::font::FontKind;
use super::style::*;
use super::{Chart, HEIGHT, Point, Spread, WIDTH, Xy};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Anchor {
    Start,
    Middle,
    End,
}

#[derive(Debug, Clone, PartialEq)]
pub(super) enum Prim {
    /// A filled, pixel-aligned rectangle: backgrounds, grid, frame, ticks.
    Rect {
        x: i32,
        y: i32,
        w: i32,
        h: i32,
        color: Rgb,
    },
    /// Translucent filled polygons.
    Band { polygons: Vec<Vec<Xy>>, color: Rgb },
    /// Stroked polylines, one SVG path.
    Lines {
        class: &'static str,
        paths: Vec<Vec<Xy>>,
        color: Rgb,
        width: f64,
    },
    /// Filled markers, one SVG path.
    Markers {
        shape: Shape,
        centers: Vec<Xy>,
        color: Rgb,
    },
    /// One line of text; `y` is its vertical centre (or, when `vertical`,
    /// the text is turned to read upwards and centred on `(x, y)`).
    Text {
        text: String,
        x: f64,
        y: f64,
        anchor: Anchor,
        font: FontKind,
        vertical: bool,
    },
}

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Scene {
    pub(super) title: String,
    pub(super) plot: Rect,
    pub(super) prims: Vec<Prim>,
}

/// Text as drawn: control characters (newlines, tabs, ...) become spaces.
pub(super) fn clean_text(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// `s` cut to at most `max` characters, ending in "..." when cut.
pub(super) fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() > max {
        let mut t: String = s.chars().take(max.saturating_sub(3)).collect();
        t.push_str("...");
        t
    } else {
        s.to_owned()
    }
}

/// Where to centre a text of width `tw` wanted at `at`, keeping it in `lo..hi`.
pub(super) fn keep_inside(at: f64, tw: i32, lo: i32, hi: i32) -> f64 {
    let half = f64::from(tw) / 2.0;
    let (lo, hi) = (f64::from(lo) + half, f64::from(hi) - half);
    if lo > hi { at } else { at.clamp(lo, hi) }
}

pub(super) fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|v| v.is_finite())
}

pub(super) fn rule(x: i32, y: i32, w: i32, h: i32, color: Rgb) -> Prim {
    Prim::Rect { x, y, w, h, color }
}

pub(super) fn text(
    text: String,
    (x, y): Xy,
    anchor: Anchor,
    font: FontKind,
    vertical: bool,
) -> Prim {
    Prim::Text {
        text,
        x,
        y,
        anchor,
        font,
        vertical,
    }
}

pub(super) fn build_scene(chart: &Chart) -> Scene {
    let w = WIDTH as i32;
    let h = HEIGHT as i32;
    let usable = |p: &&Point| p.x.is_finite() && p.y.is_finite();
    let all = || {
        chart
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(usable)
    };
    let x_axis = Axis::new(all().map(|p| p.x), chart.x_range);
    let y_values = all().flat_map(|p| {
        let spread = chart.spread != Spread::Hidden;
        [
            Some(p.y),
            finite(p.low).filter(|_| spread),
            finite(p.high).filter(|_| spread),
        ]
        .into_iter()
        .flatten()
    });
    let y_axis = Axis::new(y_values, chart.y_range);

    let title = clean_text(&chart.title);
    let x_label = clean_text(&chart.x_label);
    let y_label = clean_text(&chart.y_label);
    let names: Vec<String> = chart
        .series
        .iter()
        .map(|s| truncate(&clean_text(&s.name), LEGEND_MAX_CHARS))
        .collect();

    let tick = FontKind::Tick;
    let label = FontKind::Label;
    let title_font = FontKind::Title;
    let y_tick_w = y_axis
        .labels
        .iter()
        .map(|l| tick.width(l))
        .max()
        .unwrap_or(0);
    let legend_w = if names.is_empty() {
        0
    } else {
        let name_w = names.iter().map(|n| tick.width(n)).max().unwrap_or(0);
        8 + LEGEND_SWATCH + 8 + name_w + 10
    };

    let mut left = MARGIN + y_tick_w + 6 + TICK_LEN;
    if !y_label.trim().is_empty() {
        left += label.height() + 10;
    }
    let mut right = w - 1 - MARGIN - 6;
    if legend_w > 0 {
        right -= legend_w + 14;
    }
    let top = if title.trim().is_empty() {
        MARGIN + 6
    } else {
        MARGIN + title_font.height() + 12
    };
    let mut bottom = h - 1 - MARGIN - TICK_LEN - 4 - tick.height();
    if !x_label.trim().is_empty() {
        bottom -= label.height() + 8;
    }
    // Keep a usable plot area whatever the labels are.
    right = right.max(left + 100);
    bottom = bottom.max(top + 100);

    // Pixel centres of the frame's columns and rows.
    let plot = Rect {
        x0: f64::from(left) + 0.5,
        y0: f64::from(top) + 0.5,
        x1: f64::from(right) + 0.5,
        y1: f64::from(bottom) + 0.5,
    };
    let px = |x: f64| plot.x0 + x_axis.fraction(x) * (plot.x1 - plot.x0);
    let py = |y: f64| plot.y1 - y_axis.fraction(y) * (plot.y1 - plot.y0);
    let on_plot = |v: f64, lo: f64, hi: f64| v >= lo - 0.5 && v <= hi + 0.5;

    let mut prims = vec![rule(0, 0, w, h, BACKGROUND)];

    // Grid lines at the ticks.
    for &t in &x_axis.ticks {
        let x = px(t);
        if on_plot(x, plot.x0, plot.x1) {
            prims.push(rule(x.floor() as i32, top, 1, bottom - top + 1, GRID));
        }
    }
    for &t in &y_axis.ticks {
        let y = py(t);
        if on_plot(y, plot.y0, plot.y1) {
            prims.push(rule(left, y.floor() as i32, right - left + 1, 1, GRID));
        }
    }

    // Series: bands under everything, then whiskers, lines and markers.
    let clip = plot.grow(LINE_WIDTH);
    let mut series_prims = Vec::new();
    for (i, s) in chart.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let shape = SHAPES[i % SHAPES.len()];
        // Runs of consecutive usable points.
        let runs: Vec<&[Point]> = s
            .points
            .split(|p| !(p.x.is_finite() && p.y.is_finite()))
            .filter(|r| !r.is_empty())
            .collect();
        let spread_of = |p: &Point| {
            let a = finite(p.low).unwrap_or(p.y);
            let b = finite(p.high).unwrap_or(p.y);
            (a.min(b), a.max(b))
        };

        let mut polygons = Vec::new();
        let mut whiskers = Vec::new();
        for run in &runs {
            let has_spread = run.iter().any(|p| {
                let (a, b) = spread_of(p);
                a < b
            });
            if !has_spread {
                continue;
            }
            let band = chart.spread == Spread::Band && run.len() >= 2;
            if band {
                let mut poly: Vec<Xy> = run.iter().map(|p| (px(p.x), py(spread_of(p).1))).collect();
                poly.extend(run.iter().rev().map(|p| (px(p.x), py(spread_of(p).0))));
                let poly = clip_polygon(&poly, plot);
                if poly.len() >= 3 {
                    polygons.push(poly);
                }
            } else if chart.spread != Spread::Hidden {
                for p in run.iter() {
                    let (a, b) = spread_of(p);
                    if a >= b {
                        continue;
                    }
                    let (x, ya, yb) = (px(p.x), py(a), py(b));
                    let segments = [
                        ((x, ya), (x, yb)),
                        ((x - WHISKER_CAP, ya), (x + WHISKER_CAP, ya)),
                        ((x - WHISKER_CAP, yb), (x + WHISKER_CAP, yb)),
                    ];
                    for (a, b) in segments {
                        if let Some((a, b)) = clip_segment(a, b, clip) {
                            whiskers.push(vec![a, b]);
                        }
                    }
                }
            }
        }
        if !polygons.is_empty() {
            prims.push(Prim::Band { polygons, color });
        }
        if !whiskers.is_empty() {
            series_prims.push(Prim::Lines {
                class: "whiskers",
                paths: whiskers,
                color,
                width: WHISKER_WIDTH,
            });
        }

        let mut paths = Vec::new();
        for run in runs.iter().filter(|r| r.len() >= 2) {
            let pts: Vec<Xy> = run.iter().map(|p| (px(p.x), py(p.y))).collect();
            paths.extend(clip_polyline(&pts, clip));
        }
        if !paths.is_empty() {
            series_prims.push(Prim::Lines {
                class: "series-line",
                paths,
                color,
                width: LINE_WIDTH,
            });
        }

        let usable_count = s.points.iter().filter(usable).count();
        let stride = usable_count.div_ceil(MAX_MARKERS).max(1);
        let centers: Vec<Xy> = s
            .points
            .iter()
            .filter(usable)
            .step_by(stride)
            .map(|p| (px(p.x), py(p.y)))
            .filter(|&c| plot.grow(0.5).contains(c))
            .collect();
        if !centers.is_empty() {
            series_prims.push(Prim::Markers {
                shape,
                centers,
                color,
            });
        }
    }
    prims.extend(series_prims);

    // Frame and ticks.
    prims.push(rule(left, top, right - left + 1, 1, FRAME));
    prims.push(rule(left, bottom, right - left + 1, 1, FRAME));
    prims.push(rule(left, top, 1, bottom - top + 1, FRAME));
    prims.push(rule(right, top, 1, bottom - top + 1, FRAME));
    let tick_label_y = f64::from(bottom + TICK_LEN + 4) + f64::from(tick.height()) / 2.0;
    for (&t, l) in x_axis.ticks.iter().zip(&x_axis.labels) {
        let x = px(t);
        if on_plot(x, plot.x0, plot.x1) {
            prims.push(rule(x.floor() as i32, bottom + 1, 1, TICK_LEN, FRAME));
            prims.push(text(
                l.clone(),
                (x, tick_label_y),
                Anchor::Middle,
                tick,
                false,
            ));
        }
    }
    for (&t, l) in y_axis.ticks.iter().zip(&y_axis.labels) {
        let y = py(t);
        if on_plot(y, plot.y0, plot.y1) {
            prims.push(rule(left - TICK_LEN, y.floor() as i32, TICK_LEN, 1, FRAME));
            let at = (f64::from(left - TICK_LEN - 4), y);
            prims.push(text(l.clone(), at, Anchor::End, tick, false));
        }
    }

    // Titles, centred on the plot but kept (and if need be cut) inside the image.
    let mid_x = (plot.x0 + plot.x1) / 2.0;
    let mid_y = (plot.y0 + plot.y1) / 2.0;
    let fit = |s: &str, font: FontKind, room: i32| {
        let s = truncate(s, (room / font.char_width()).max(0) as usize);
        let tw = font.width(&s);
        (s, tw)
    };
    if !x_label.trim().is_empty() {
        let (s, tw) = fit(&x_label, label, w - 2 * MARGIN);
        let x = keep_inside(mid_x, tw, MARGIN, w - MARGIN);
        let y =
            f64::from(bottom + TICK_LEN + 4 + tick.height() + 8) + f64::from(label.height()) / 2.0;
        prims.push(text(s, (x, y), Anchor::Middle, label, false));
    }
    if !y_label.trim().is_empty() {
        let (s, tw) = fit(&y_label, label, h - 2 * MARGIN);
        let x = f64::from(MARGIN) + f64::from(label.height()) / 2.0;
        let y = keep_inside(mid_y, tw, MARGIN, h - MARGIN);
        prims.push(text(s, (x, y), Anchor::Middle, label, true));
    }
    if !title.trim().is_empty() {
        let (s, tw) = fit(&title, title_font, w - 2 * MARGIN);
        let x = keep_inside(mid_x, tw, MARGIN, w - MARGIN);
        let y = f64::from(MARGIN) + f64::from(title_font.height()) / 2.0;
        prims.push(text(s, (x, y), Anchor::Middle, title_font, false));
    }

    // Legend, right of the plot.
    if legend_w > 0 {
        let lx = right + 14;
        let ly = top;
        // As many rows as fit; the last one says how many were left out.
        let room = ((h - MARGIN - ly - 10) / LEGEND_ROW).max(1) as usize;
        let (shown, hidden) = if names.len() > room {
            (room - 1, names.len() - (room - 1))
        } else {
            (names.len(), 0)
        };
        let rows = shown + usize::from(hidden > 0);
        let lh = rows as i32 * LEGEND_ROW + 10;
        prims.push(rule(lx, ly, legend_w, lh, BACKGROUND));
        prims.push(rule(lx, ly, legend_w, 1, LEGEND_BORDER));
        prims.push(rule(lx, ly + lh - 1, legend_w, 1, LEGEND_BORDER));
        prims.push(rule(lx, ly, 1, lh, LEGEND_BORDER));
        prims.push(rule(lx + legend_w - 1, ly, 1, lh, LEGEND_BORDER));
        let row_y =
            |i: usize| f64::from(ly + 5 + i as i32 * LEGEND_ROW) + f64::from(LEGEND_ROW) / 2.0;
        if hidden > 0 {
            let more = format!("+{hidden} more");
            let at = (f64::from(lx + 8), row_y(shown));
            prims.push(text(more, at, Anchor::Start, tick, false));
        }
        for (i, name) in names.into_iter().take(shown).enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            let shape = SHAPES[i % SHAPES.len()];
            let cy = row_y(i);
            let x0 = f64::from(lx + 8);
            let x1 = x0 + f64::from(LEGEND_SWATCH);
            prims.push(Prim::Lines {
                class: "legend-line",
                paths: vec![vec![(x0, cy), (x1, cy)]],
                color,
                width: LINE_WIDTH,
            });
            prims.push(Prim::Markers {
                shape,
                centers: vec![((x0 + x1) / 2.0, cy)],
                color,
            });
            prims.push(text(name, (x1 + 8.0, cy), Anchor::Start, tick, false));
        }
    }

    Scene { title, plot, prims }
}
