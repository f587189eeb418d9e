//! Line charts of learning curves, written as SVG or PNG.
//!
//! A `Chart` holds several `Series` of `Point`s — for instance the success
//! rate of five agents over blocks of trials — and each point may carry a spread
//! (`low..high`, such as the minimum and maximum over runs), drawn as a
//! translucent band or as whiskers (see `Spread`).
//!
//! `Chart::to_svg` writes the chart as hand-made SVG text and
//! `Chart::to_png` rasterizes the same layout in pure Rust, with an embedded
//! bitmap font, so neither needs system fonts or C libraries. Both are
//! deterministic: the same chart always gives the same bytes.
//!
//! Points whose `x` or `y` is not finite are skipped and break the line there;
//! a non-finite `low` or `high` is ignored. Empty charts render an empty frame.
//!
//! ```
//! use host_sim::plot::{Chart, Point, Series};
//!
//! let chart = Chart {
//!     title: "Success rate".into(),
//!     x_label: "Trial".into(),
//!     y_label: "Success rate (%)".into(),
//!     y_range: Some((0.0, 100.0)),
//!     series: vec![Series::new(
//!         "Q",
//!         vec![
//!             Point::with_spread(200.0, 20.0, 10.0, 35.0),
//!             Point::with_spread(400.0, 45.0, 30.0, 60.0),
//!             Point::new(600.0, 70.0),
//!         ],
//!     )],
//!     ..Chart::default()
//! };
//! let svg = chart.to_svg();
//! assert!(svg.starts_with("<?xml"));
//! let png = chart.to_png().unwrap();
//! assert_eq!(&png[..4], b"\x89PNG");
//! ```

use std::fmt::{self, Write as _};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use embedded_graphics::Drawable as _;
use embedded_graphics::mono_font::{MonoFont, MonoTextStyle, iso_8859_1};
use embedded_graphics::pixelcolor::BinaryColor;
use embedded_graphics::text::{Baseline, Text};

/// Width of a rendered chart: SVG user units and PNG pixels.
pub const WIDTH: u32 = 800;
/// Height of a rendered chart: SVG user units and PNG pixels.
pub const HEIGHT: u32 = 500;

/// One point of a [`Series`]: `y` at `x`, with an optional spread `low..high`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Point {
    /// Position on the horizontal axis, e.g. the trial number.
    pub x: f64,
    /// Value on the vertical axis, e.g. the mean success rate.
    pub y: f64,
    /// Lower end of the spread (e.g. the minimum over runs), if any.
    pub low: Option<f64>,
    /// Upper end of the spread (e.g. the maximum over runs), if any.
    pub high: Option<f64>,
}

impl Point {
    /// A point without spread.
    pub const fn new(x: f64, y: f64) -> Self {
        Self {
            x,
            y,
            low: None,
            high: None,
        }
    }

    /// A point with a spread from `low` to `high`.
    pub const fn with_spread(x: f64, y: f64, low: f64, high: f64) -> Self {
        Self {
            x,
            y,
            low: Some(low),
            high: Some(high),
        }
    }
}

/// One named curve of a [`Chart`], drawn in its own colour and marker shape.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Name shown in the legend.
    pub name: String,
    /// Points in drawing order (normally increasing `x`).
    pub points: Vec<Point>,
}

impl Series {
    /// A series named `name` with the given points.
    pub fn new(name: impl Into<String>, points: Vec<Point>) -> Self {
        Self {
            name: name.into(),
            points,
        }
    }
}

/// How the spread (`low..high`) of the points is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Spread {
    /// A translucent band in the series colour between the lows and highs.
    #[default]
    Band,
    /// A vertical whisker with caps at every point that has a spread.
    Whiskers,
    /// The spread is not drawn.
    Hidden,
}

/// A line chart: several series against common axes, with a legend.
///
/// Build it with a struct literal (`..Chart::default()` fills the rest) or
/// with [`Chart::new`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Chart {
    /// Title above the plot; empty for none.
    pub title: String,
    /// Title of the horizontal axis; empty for none.
    pub x_label: String,
    /// Title of the vertical axis; empty for none.
    pub y_label: String,
    /// Fixed horizontal range `(min, max)`; `None` (or an invalid range)
    /// fits the data, widened to round tick values.
    pub x_range: Option<(f64, f64)>,
    /// Fixed vertical range `(min, max)`, e.g. `(0.0, 100.0)` for percentages;
    /// `None` (or an invalid range) fits the data and spreads.
    pub y_range: Option<(f64, f64)>,
    /// How spreads are drawn.
    pub spread: Spread,
    /// The curves, drawn in order; colours and markers follow this order.
    pub series: Vec<Series>,
}

/// Why a chart could not be rendered or written.
#[derive(Debug)]
#[non_exhaustive]
pub enum PlotError {
    /// The path ends neither in `.svg` nor in `.png` (case-insensitive).
    UnsupportedExtension(PathBuf),
    /// Writing or renaming the file failed.
    Io(std::io::Error),
    /// The PNG encoder failed.
    Encode(String),
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnsupportedExtension(path) => write!(
                f,
                "unsupported chart file extension (expected .svg or .png): {}",
                path.display()
            ),
            Self::Io(e) => write!(f, "cannot write chart: {e}"),
            Self::Encode(e) => write!(f, "cannot encode PNG: {e}"),
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl From<std::io::Error> for PlotError {
    fn from(e: std::io::Error) -> Self {
        Self::Io(e)
    }
}

impl Chart {
    /// An empty chart with the given titles, automatic ranges and bands.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// The chart as an SVG document of [`WIDTH`] × [`HEIGHT`] user units.
    ///
    /// Each series with at least two consecutive finite points is one
    /// `<path class="series-line">`; texts are `<text>` elements.
    pub fn to_svg(&self) -> String {
        render_svg(&build_scene(self))
    }

    /// The chart as an RGB PNG image of [`WIDTH`] × [`HEIGHT`] pixels.
    pub fn to_png(&self) -> Result<Vec<u8>, PlotError> {
        let mut raster = Raster::new(WIDTH as usize, HEIGHT as usize);
        raster.draw(&build_scene(self));
        raster.encode_png()
    }

    /// Writes the chart to `path` as SVG or PNG, chosen by the extension
    /// (`.svg` or `.png`, case-insensitive).
    ///
    /// The bytes go to a temporary file in the same folder, which is then
    /// renamed to `path`, so readers never see a partly written chart.
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let bytes = match ext.as_deref() {
            Some("svg") => self.to_svg().into_bytes(),
            Some("png") => self.to_png()?,
            _ => return Err(PlotError::UnsupportedExtension(path.to_path_buf())),
        };
        let Some(name) = path.file_name() else {
            return Err(PlotError::UnsupportedExtension(path.to_path_buf()));
        };
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let tmp = path.with_file_name(format!(
            ".{}.{}-{}.tmp",
            name.to_string_lossy(),
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let result = (|| {
            let mut file = std::fs::File::create(&tmp)?;
            file.write_all(&bytes)?;
            file.sync_all()?;
            drop(file);
            std::fs::rename(&tmp, path)
        })();
        if result.is_err() {
            // Best effort: the original error is what matters.
            let _ = std::fs::remove_file(&tmp);
        }
        result.map_err(PlotError::Io)
    }
}

// ---------------------------------------------------------------------------
// Colours, fonts and layout constants
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Rgb(u8, u8, u8);

impl Rgb {
    fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// Series colours (the "Tableau 10" palette), cycled by series index.
const PALETTE: [Rgb; 10] = [
    Rgb(31, 119, 180),
    Rgb(255, 127, 14),
    Rgb(44, 160, 44),
    Rgb(214, 39, 40),
    Rgb(148, 103, 189),
    Rgb(140, 86, 75),
    Rgb(227, 119, 194),
    Rgb(127, 127, 127),
    Rgb(188, 189, 34),
    Rgb(23, 190, 207),
];

/// Marker shapes, cycled by series index (so colour and shape together
/// distinguish up to ten series, and shapes alone survive grey print).
const SHAPES: [Shape; 5] = [
    Shape::Circle,
    Shape::Square,
    Shape::Triangle,
    Shape::Diamond,
    Shape::InvertedTriangle,
];

const BACKGROUND: Rgb = Rgb(255, 255, 255);
const GRID: Rgb = Rgb(228, 228, 228);
const FRAME: Rgb = Rgb(51, 51, 51);
const TEXT: Rgb = Rgb(34, 34, 34);
const LEGEND_BORDER: Rgb = Rgb(187, 187, 187);

const MARGIN: i32 = 14;
const TICK_LEN: i32 = 5;
const LINE_WIDTH: f64 = 2.0;
const WHISKER_WIDTH: f64 = 1.2;
const WHISKER_CAP: f64 = 3.5;
const MARKER_RADIUS: f64 = 3.5;
const BAND_OPACITY: f64 = 0.18;
const LEGEND_ROW: i32 = 20;
const LEGEND_SWATCH: i32 = 28;
const LEGEND_MAX_CHARS: usize = 24;
/// At most about this many markers per series; denser series get every k-th.
const MAX_MARKERS: usize = 30;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FontKind {
    Tick,
    Label,
    Title,
}

impl FontKind {
    fn mono(self) -> &'static MonoFont<'static> {
        match self {
            Self::Tick => &iso_8859_1::FONT_7X13,
            Self::Label => &iso_8859_1::FONT_8X13_BOLD,
            Self::Title => &iso_8859_1::FONT_10X20,
        }
    }

    fn char_width(self) -> i32 {
        let font = self.mono();
        (font.character_size.width + font.character_spacing) as i32
    }

    fn height(self) -> i32 {
        self.mono().character_size.height as i32
    }

    /// Width of `text` in pixels (the PNG width; SVG text is about as wide).
    fn width(self, text: &str) -> i32 {
        let n = text.chars().count() as i32;
        (n * self.char_width() - self.mono().character_spacing as i32).max(0)
    }

    fn svg_size(self) -> f64 {
        match self {
            Self::Tick => 12.0,
            Self::Label => 13.0,
            Self::Title => 17.0,
        }
    }

    fn svg_weight(self) -> &'static str {
        match self {
            Self::Tick => "normal",
            Self::Label | Self::Title => "bold",
        }
    }
}

// ---------------------------------------------------------------------------
// Scene: the layout in pixel coordinates, shared by both renderers
// ---------------------------------------------------------------------------

type Xy = (f64, f64);

#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn grow(self, d: f64) -> Self {
        Self {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }

    fn contains(self, (x, y): Xy) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Shape {
    Circle,
    Square,
    Triangle,
    Diamond,
    InvertedTriangle,
}

impl Shape {
    /// Polygon vertices around `(cx, cy)`; empty for the circle.
    fn polygon(self, (cx, cy): Xy, r: f64) -> Vec<Xy> {
        let pts: &[Xy] = match self {
            Self::Circle => &[],
            Self::Square => &[(-0.85, -0.85), (0.85, -0.85), (0.85, 0.85), (-0.85, 0.85)],
            Self::Triangle => &[(0.0, -1.25), (1.1, 0.65), (-1.1, 0.65)],
            Self::InvertedTriangle => &[(0.0, 1.25), (-1.1, -0.65), (1.1, -0.65)],
            Self::Diamond => &[(0.0, -1.25), (1.1, 0.0), (0.0, 1.25), (-1.1, 0.0)],
        };
        pts.iter().map(|&(x, y)| (cx + x * r, cy + y * r)).collect()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Anchor {
    Start,
    Middle,
    End,
}

#[derive(Debug, Clone, PartialEq)]
enum Prim {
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
struct Scene {
    title: String,
    plot: Rect,
    prims: Vec<Prim>,
}

/// A numeric axis: its range, tick values and tick labels.
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    labels: Vec<String>,
}

fn nice_step(span: f64) -> f64 {
    let raw = span / 6.0;
    if !(raw.is_finite() && raw > 0.0) {
        return f64::NAN;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm <= 1.0 + 1e-9 {
        1.0
    } else if norm <= 2.0 + 1e-9 {
        2.0
    } else if norm <= 2.5 + 1e-9 {
        2.5
    } else if norm <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

fn decimals(step: f64) -> usize {
    (0..=12)
        .find(|&d| {
            let s = step * 10f64.powi(d as i32);
            (s - s.round()).abs() < 1e-6 * s.abs().max(1.0)
        })
        .unwrap_or(12)
}

impl Axis {
    fn new(values: impl Iterator<Item = f64>, fixed: Option<(f64, f64)>) -> Self {
        let (lo, hi) = match fixed {
            Some((a, b)) if a.is_finite() && b.is_finite() && a < b => (a, b),
            _ => Self::auto_range(values),
        };
        let step = nice_step(hi - lo);
        let mut ticks = Vec::new();
        if step.is_finite() && step > 0.0 {
            let k0 = (lo / step - 1e-9).ceil();
            let k1 = (hi / step + 1e-9).floor();
            if k1 >= k0 && k1 - k0 <= 50.0 {
                let mut k = k0;
                while k <= k1 {
                    let v = k * step;
                    ticks.push(if v.abs() < step * 1e-9 { 0.0 } else { v });
                    k += 1.0;
                }
            }
        }
        if ticks.is_empty() {
            ticks = vec![lo, hi];
        }
        let max_abs = ticks.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let labels = if max_abs >= 1e6 || (step.is_finite() && step < 1e-4) || !step.is_finite() {
            ticks.iter().map(|v| format!("{v:.2e}")).collect()
        } else {
            let d = decimals(step);
            ticks.iter().map(|v| format!("{v:.d$}")).collect()
        };
        Self {
            lo,
            hi,
            ticks,
            labels,
        }
    }

    fn auto_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
        let mut min = f64::INFINITY;
        let mut max = f64::NEG_INFINITY;
        for v in values.filter(|v| v.is_finite()) {
            min = min.min(v);
            max = max.max(v);
        }
        if min > max {
            return (0.0, 1.0);
        }
        if min == max {
            let pad = if min == 0.0 { 1.0 } else { min.abs() * 0.1 };
            min -= pad;
            max += pad;
        }
        let step = nice_step(max - min);
        if step.is_finite() && step > 0.0 {
            let lo = (min / step).floor() * step;
            let hi = (max / step).ceil() * step;
            if lo.is_finite() && hi.is_finite() && lo < hi {
                return (lo, hi);
            }
        }
        (min, max)
    }

    /// Position of `v` as a fraction of the range (finite, clamped far out).
    fn fraction(&self, v: f64) -> f64 {
        // Halving first keeps the differences finite for any finite inputs.
        let t = (v * 0.5 - self.lo * 0.5) / (self.hi * 0.5 - self.lo * 0.5);
        if t.is_nan() { 0.0 } else { t.clamp(-1e5, 1e5) }
    }
}

/// Text as drawn: control characters (newlines, tabs, ...) become spaces.
fn clean_text(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// `s` cut to at most `max` characters, ending in "..." when cut.
fn truncate(s: &str, max: usize) -> String {
    if s.chars().count() > max {
        let mut t: String = s.chars().take(max.saturating_sub(3)).collect();
        t.push_str("...");
        t
    } else {
        s.to_owned()
    }
}

/// Where to centre a text of width `tw` wanted at `at`, keeping it in `lo..hi`.
fn keep_inside(at: f64, tw: i32, lo: i32, hi: i32) -> f64 {
    let half = f64::from(tw) / 2.0;
    let (lo, hi) = (f64::from(lo) + half, f64::from(hi) - half);
    if lo > hi { at } else { at.clamp(lo, hi) }
}

fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|v| v.is_finite())
}

fn rule(x: i32, y: i32, w: i32, h: i32, color: Rgb) -> Prim {
    Prim::Rect { x, y, w, h, color }
}

fn text(text: String, (x, y): Xy, anchor: Anchor, font: FontKind, vertical: bool) -> Prim {
    Prim::Text {
        text,
        x,
        y,
        anchor,
        font,
        vertical,
    }
}

fn build_scene(chart: &Chart) -> Scene {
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

// ---------------------------------------------------------------------------
// Clipping
// ---------------------------------------------------------------------------

/// Liang–Barsky: the part of segment `a`–`b` inside `r`, if any.
fn clip_segment(a: Xy, b: Xy, r: Rect) -> Option<(Xy, Xy)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return None;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return None;
                }
                t1 = t1.min(t);
            }
        }
    }
    let start = if t0 > 0.0 {
        (a.0 + t0 * dx, a.1 + t0 * dy)
    } else {
        a
    };
    let end = if t1 < 1.0 {
        (a.0 + t1 * dx, a.1 + t1 * dy)
    } else {
        b
    };
    Some((start, end))
}

/// The parts of a polyline inside `r`, as polylines of at least two points.
fn clip_polyline(pts: &[Xy], r: Rect) -> Vec<Vec<Xy>> {
    let mut out = Vec::new();
    let mut cur: Vec<Xy> = Vec::new();
    for pair in pts.windows(2) {
        match clip_segment(pair[0], pair[1], r) {
            Some((a, b)) => {
                if cur.last() != Some(&a) {
                    if cur.len() >= 2 {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.clear();
                    cur.push(a);
                }
                cur.push(b);
            }
            None => {
                if cur.len() >= 2 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() >= 2 {
        out.push(cur);
    }
    out
}

/// Sutherland–Hodgman: the polygon `pts` clipped to `r`.
fn clip_polygon(pts: &[Xy], r: Rect) -> Vec<Xy> {
    type Inside = fn(Xy, Rect) -> bool;
    type Cut = fn(Xy, Xy, Rect) -> Xy;
    let edges: [(Inside, Cut); 4] = [
        (
            |p, r| p.0 >= r.x0,
            |a, b, r| (r.x0, a.1 + (b.1 - a.1) * (r.x0 - a.0) / (b.0 - a.0)),
        ),
        (
            |p, r| p.0 <= r.x1,
            |a, b, r| (r.x1, a.1 + (b.1 - a.1) * (r.x1 - a.0) / (b.0 - a.0)),
        ),
        (
            |p, r| p.1 >= r.y0,
            |a, b, r| (a.0 + (b.0 - a.0) * (r.y0 - a.1) / (b.1 - a.1), r.y0),
        ),
        (
            |p, r| p.1 <= r.y1,
            |a, b, r| (a.0 + (b.0 - a.0) * (r.y1 - a.1) / (b.1 - a.1), r.y1),
        ),
    ];
    let mut poly = pts.to_vec();
    for (inside, cut) in edges {
        if poly.is_empty() {
            break;
        }
        let input = std::mem::take(&mut poly);
        let mut prev = input[input.len() - 1];
        for &cur in &input {
            match (inside(cur, r), inside(prev, r)) {
                (true, true) => poly.push(cur),
                (true, false) => {
                    poly.push(cut(prev, cur, r));
                    poly.push(cur);
                }
                (false, true) => poly.push(cut(prev, cur, r)),
                (false, false) => {}
            }
            prev = cur;
        }
    }
    poly
}

// ---------------------------------------------------------------------------
// SVG
// ---------------------------------------------------------------------------

/// Escapes text for XML content and attribute values.
fn xml_escape(s: &str) -> String {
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
fn num(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" || s.is_empty() {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}

fn path_data(paths: &[Vec<Xy>], close: bool) -> String {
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

fn render_svg(scene: &Scene) -> String {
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

// ---------------------------------------------------------------------------
// PNG rasterizer
// ---------------------------------------------------------------------------

/// An RGB framebuffer plus a coverage mask for anti-aliased shapes.
#[derive(Debug)]
struct Raster {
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
struct GlyphMask {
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
    fn new(w: usize, h: usize) -> Self {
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
    fn span(a: f64, b: f64, n: usize) -> Option<(usize, usize)> {
        let lo = a.floor().max(0.0);
        let hi = b.ceil().min(n as f64 - 1.0);
        // `then` also rejects NaN bounds.
        (lo <= hi).then_some((lo as usize, hi as usize))
    }

    fn mark(&mut self, x0: usize, y0: usize, x1: usize, y1: usize) {
        self.dirty = Some(match self.dirty {
            None => (x0, y0, x1, y1),
            Some((a, b, c, d)) => (a.min(x0), b.min(y0), c.max(x1), d.max(y1)),
        });
    }

    fn fill_rect(&mut self, x: i32, y: i32, w: i32, h: i32, c: Rgb) {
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
    fn stroke(&mut self, a: Xy, b: Xy, width: f64) {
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
    fn disk(&mut self, (cx, cy): Xy, r: f64) {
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
    fn polygon(&mut self, pts: &[Xy]) {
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
    fn composite(&mut self, color: Rgb, opacity: f32) {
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

    fn marker(&mut self, shape: Shape, c: Xy) {
        if shape == Shape::Circle {
            self.disk(c, MARKER_RADIUS);
        } else {
            self.polygon(&shape.polygon(c, MARKER_RADIUS));
        }
    }

    fn text(&mut self, s: &str, (x, y): Xy, anchor: Anchor, font: FontKind, vertical: bool) {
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

    fn draw(&mut self, scene: &Scene) {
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

    fn encode_png(&self) -> Result<Vec<u8>, PlotError> {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> (png::OutputInfo, Vec<u8>) {
        let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut reader = decoder.read_info().expect("PNG header");
        let mut buf = vec![0; reader.output_buffer_size().expect("buffer size")];
        let info = reader.next_frame(&mut buf).expect("PNG frame");
        buf.truncate(info.buffer_size());
        (info, buf)
    }

    fn pixel(buf: &[u8], x: usize, y: usize) -> Rgb {
        let i = 3 * (y * WIDTH as usize + x);
        Rgb(buf[i], buf[i + 1], buf[i + 2])
    }

    fn five_agents() -> Chart {
        let series = ["R", "Q", "BQ", "S", "BS"]
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let points = (1..=15)
                    .map(|b| {
                        let y = 10.0 + 5.0 * i as f64 + 4.0 * b as f64;
                        Point::with_spread(200.0 * b as f64, y, y - 5.0, y + 5.0)
                    })
                    .collect();
                Series::new(*name, points)
            })
            .collect();
        Chart {
            title: "Success rate".into(),
            x_label: "Trial".into(),
            y_label: "Success rate (%)".into(),
            y_range: Some((0.0, 100.0)),
            series,
            ..Chart::default()
        }
    }

    /// Charts with awkward data that must render without panicking.
    fn awkward_charts() -> Vec<Chart> {
        let nan = f64::NAN;
        let inf = f64::INFINITY;
        let mut charts = vec![
            Chart::default(),
            Chart::new("", "", ""),
            Chart {
                series: vec![Series::new("empty", vec![])],
                ..Chart::default()
            },
            Chart {
                title: "all not finite".into(),
                series: vec![Series::new(
                    "nan",
                    vec![
                        Point::new(nan, nan),
                        Point::new(1.0, nan),
                        Point::new(nan, 2.0),
                    ],
                )],
                ..Chart::default()
            },
            Chart {
                title: "mixed".into(),
                x_range: Some((nan, 3.0)),
                y_range: Some((5.0, 1.0)),
                series: vec![
                    Series::new(
                        "gaps",
                        vec![
                            Point::new(0.0, 1.0),
                            Point::new(1.0, nan),
                            Point::with_spread(2.0, 3.0, nan, inf),
                            Point::with_spread(3.0, 2.0, 4.0, 1.0),
                            Point::new(inf, 1.0),
                            Point::new(4.0, 1.5),
                        ],
                    ),
                    Series::new("single", vec![Point::with_spread(1.0, 1.0, 0.5, 1.5)]),
                ],
                ..Chart::default()
            },
            Chart {
                title: "huge".into(),
                series: vec![Series::new(
                    "huge",
                    vec![
                        Point::new(-f64::MAX, -f64::MAX),
                        Point::new(f64::MAX, f64::MAX),
                        Point::new(0.0, f64::MIN_POSITIVE),
                    ],
                )],
                ..Chart::default()
            },
            Chart {
                title: "out of range".into(),
                x_range: Some((-f64::MAX, f64::MAX)),
                y_range: Some((0.0, 1e-300)),
                series: vec![Series::new(
                    "far",
                    vec![
                        Point::with_spread(0.0, 1e300, -1e300, 1e301),
                        Point::new(1.0, -1e300),
                    ],
                )],
                ..Chart::default()
            },
            Chart {
                title: "constant".into(),
                series: vec![Series::new(
                    "flat",
                    (0..100)
                        .map(|i| Point::new(5.0, f64::from(i % 2)))
                        .collect(),
                )],
                ..Chart::default()
            },
            Chart {
                title: "\u{0}\n\t<&>\u{1F600}".repeat(20),
                x_label: "x".repeat(500),
                y_label: "y".repeat(500),
                series: (0..40)
                    .map(|i| Series::new("n".repeat(i * 10), vec![Point::new(0.0, i as f64)]))
                    .collect(),
                ..Chart::default()
            },
        ];
        for spread in [Spread::Whiskers, Spread::Hidden] {
            let mut c = charts[4].clone();
            c.spread = spread;
            charts.push(c);
        }
        charts
    }

    #[test]
    fn svg_has_one_line_per_series_and_legend_names() {
        let svg = five_agents().to_svg();
        assert!(svg.starts_with("<?xml"));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert_eq!(svg.matches(r#"class="series-line""#).count(), 5);
        assert_eq!(svg.matches(r#"class="legend-line""#).count(), 5);
        assert_eq!(svg.matches(r#"class="band""#).count(), 5);
        for name in ["R", "Q", "BQ", "S", "BS"] {
            assert!(
                svg.contains(&format!(">{name}</text>")),
                "legend entry {name}"
            );
        }
        for label in [
            "Success rate</text>",
            "Trial</text>",
            "Success rate (%)</text>",
        ] {
            assert!(svg.contains(label), "{label}");
        }
        for tick in [
            ">0</text>",
            ">20</text>",
            ">100</text>",
            ">1000</text>",
            ">3000</text>",
        ] {
            assert!(svg.contains(tick), "{tick}");
        }
    }

    #[test]
    fn svg_whiskers_and_hidden_spread() {
        let mut chart = five_agents();
        chart.spread = Spread::Whiskers;
        let svg = chart.to_svg();
        assert_eq!(svg.matches(r#"class="whiskers""#).count(), 5);
        assert!(!svg.contains(r#"class="band""#));
        chart.spread = Spread::Hidden;
        let svg = chart.to_svg();
        assert!(!svg.contains(r#"class="whiskers""#));
        assert!(!svg.contains(r#"class="band""#));
        assert_eq!(svg.matches(r#"class="series-line""#).count(), 5);
    }

    #[test]
    fn svg_escapes_text() {
        let mut chart = five_agents();
        chart.title = "T<&>\"'".into();
        chart.series[0].name = "a<b&c>d".into();
        let svg = chart.to_svg();
        assert!(svg.contains("a&lt;b&amp;c&gt;d</text>"));
        assert!(svg.contains("<title>T&lt;&amp;&gt;&quot;&apos;</title>"));
        assert!(!svg.contains("a<b"));
        assert!(!svg.contains("T<&"));
    }

    #[test]
    fn nan_points_break_the_line() {
        let chart = Chart {
            series: vec![Series::new(
                "gap",
                vec![
                    Point::new(0.0, 1.0),
                    Point::new(1.0, 2.0),
                    Point::new(2.0, f64::NAN),
                    Point::new(3.0, 1.0),
                    Point::new(4.0, 2.0),
                ],
            )],
            ..Chart::default()
        };
        let svg = chart.to_svg();
        let line = svg
            .lines()
            .find(|l| l.contains(r#"class="series-line""#))
            .expect("series line");
        assert_eq!(line.matches('M').count(), 2, "{line}");
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    #[test]
    fn png_decodes_with_series_colours() {
        let chart = Chart {
            y_range: Some((0.0, 100.0)),
            series: vec![
                Series::new("flat", vec![Point::new(0.0, 50.0), Point::new(10.0, 50.0)]),
                Series::new("low", vec![Point::new(0.0, 10.0), Point::new(10.0, 10.0)]),
            ],
            ..Chart::new("Flat", "Trial", "Success rate (%)")
        };
        let bytes = chart.to_png().unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let (info, buf) = decode(&bytes);
        assert_eq!((info.width, info.height), (WIDTH, HEIGHT));
        assert_eq!(info.color_type, png::ColorType::Rgb);

        let scene = build_scene(&chart);
        let plot = scene.plot;
        let x = ((plot.x0 + plot.x1) / 2.0) as usize + 3;
        let row = |v: f64| (plot.y1 - v / 100.0 * (plot.y1 - plot.y0)) as usize;
        assert_eq!(pixel(&buf, x, row(50.0)), PALETTE[0]);
        assert_eq!(pixel(&buf, x, row(10.0)), PALETTE[1]);
        assert_eq!(pixel(&buf, x, row(75.0) + 3), BACKGROUND);
        // Some text was drawn (title, ticks, labels, legend).
        assert!(
            buf.chunks(3)
                .filter(|p| *p == [TEXT.0, TEXT.1, TEXT.2])
                .count()
                > 500
        );
    }

    #[test]
    fn png_band_and_markers_are_drawn() {
        let bytes = five_agents().to_png().unwrap();
        let (_, buf) = decode(&bytes);
        for colour in &PALETTE[..5] {
            let count = buf
                .chunks(3)
                .filter(|p| *p == [colour.0, colour.1, colour.2])
                .count();
            assert!(count > 100, "colour {colour:?}: {count} pixels");
        }
    }

    #[test]
    fn awkward_charts_do_not_panic() {
        for chart in awkward_charts() {
            let svg = chart.to_svg();
            assert!(svg.trim_end().ends_with("</svg>"));
            assert!(
                !svg.contains("NaN") && !svg.contains("inf"),
                "{}",
                chart.title
            );
            let (info, _) = decode(&chart.to_png().unwrap());
            assert_eq!((info.width, info.height), (WIDTH, HEIGHT));
        }
    }

    #[test]
    fn output_is_deterministic() {
        let chart = five_agents();
        assert_eq!(chart.to_svg(), chart.clone().to_svg());
        assert_eq!(chart.to_png().unwrap(), chart.clone().to_png().unwrap());
    }

    #[test]
    fn axis_ticks_are_round() {
        let x = Axis::new([200.0, 3000.0].into_iter(), None);
        assert_eq!((x.lo, x.hi), (0.0, 3000.0));
        assert_eq!(
            x.labels,
            ["0", "500", "1000", "1500", "2000", "2500", "3000"]
        );
        let y = Axis::new([1.05, 2.9].into_iter(), None);
        assert_eq!((y.lo, y.hi), (1.0, 3.0));
        assert_eq!(y.labels, ["1.0", "1.5", "2.0", "2.5", "3.0"]);
        let p = Axis::new(std::iter::empty(), Some((0.0, 100.0)));
        assert_eq!(p.labels, ["0", "20", "40", "60", "80", "100"]);
        let n = Axis::new([3.0, 870.0].into_iter(), None);
        assert_eq!((n.lo, n.hi), (0.0, 1000.0));
        let e = Axis::new(std::iter::empty(), None);
        assert_eq!((e.lo, e.hi), (0.0, 1.0));
        let c = Axis::new([5.0, 5.0].into_iter(), None);
        assert!(c.lo < 5.0 && c.hi > 5.0);
    }

    #[test]
    fn write_chooses_format_by_extension() {
        let dir = std::env::temp_dir().join(format!("host-sim-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let chart = five_agents();

        let svg = dir.join("chart.svg");
        chart.write(&svg).unwrap();
        assert_eq!(std::fs::read_to_string(&svg).unwrap(), chart.to_svg());
        let png = dir.join("chart.PNG");
        chart.write(&png).unwrap();
        assert_eq!(std::fs::read(&png).unwrap(), chart.to_png().unwrap());

        for bad in ["chart.txt", "chart", "chart.svg.gz", ".png"] {
            let err = chart.write(&dir.join(bad)).unwrap_err();
            assert!(
                matches!(err, PlotError::UnsupportedExtension(_)),
                "{bad}: {err}"
            );
            assert!(err.to_string().contains("unsupported"));
        }
        let missing = dir.join("no-such-folder").join("chart.svg");
        assert!(matches!(chart.write(&missing), Err(PlotError::Io(_))));

        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["chart.PNG", "chart.svg"], "no temporary files left");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
