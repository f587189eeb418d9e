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
//! Both formats draw one layout: `scene` places everything in pixel coordinates (the axes'
//! ranges and ticks from `axis`, lines and bands cut to the plot area by `clip`, colours,
//! markers and sizes from `style`, text sizes from `font`) as a list of primitives, which `svg`
//! writes as text and `png` rasterizes and encodes.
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

mod axis;
mod clip;
mod font;
mod png;
mod scene;
mod style;
mod svg;

use std::fmt;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use self::png::Raster;
use scene::build_scene;
use svg::render_svg;

/// A point in pixel coordinates: x to the right, y down.
type Xy = (f64, f64);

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
    /// Writing or renaming the file at the path failed.
    Io(PathBuf, std::io::Error),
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
            Self::Io(path, e) => write!(f, "cannot write {}: {e}", path.display()),
            Self::Encode(e) => write!(f, "cannot encode PNG: {e}"),
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io(_, e) => Some(e),
            _ => None,
        }
    }
}

/// The file formats of a chart, chosen by the extension of its path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Svg,
    Png,
}

impl Format {
    /// The format of a chart written to `path`: `.svg` or `.png`, case-insensitive.
    fn of(path: &Path) -> Result<Self, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(Self::Svg),
            Some("png") => Ok(Self::Png),
            _ => Err(PlotError::UnsupportedExtension(path.to_path_buf())),
        }
    }
}

/// Checks that [`Chart::write`] can write a chart of the format of `path` (its extension), to
/// refuse a bad path before the work that produces the chart.
pub fn check_path(path: &Path) -> Result<(), PlotError> {
    Format::of(path).map(|_| ())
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
        let bytes = match Format::of(path)? {
            Format::Svg => self.to_svg().into_bytes(),
            Format::Png => self.to_png()?,
        };
        if crate::file::is_special(path) {
            return std::fs::write(path, &bytes).map_err(|e| PlotError::Io(path.to_path_buf(), e));
        }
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
        result.map_err(|e| PlotError::Io(path.to_path_buf(), e))
    }
}

#[cfg(test)]
mod tests {
    use super::scene::build_scene;
    use super::style::{BACKGROUND, PALETTE, Rgb, TEXT};
    use super::*;

    fn decode(bytes: &[u8]) -> (::png::OutputInfo, Vec<u8>) {
        let decoder = ::png::Decoder::new(std::io::Cursor::new(bytes));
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
        assert_eq!(info.color_type, ::png::ColorType::Rgb);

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
        let err = chart.write(&missing).unwrap_err();
        assert!(matches!(err, PlotError::Io(..)), "{err}");
        assert!(
            std::error::Error::source(&err).is_some(),
            "the I/O error is its source"
        );
        let bad = chart.write(&dir.join("chart.txt")).unwrap_err();
        assert!(std::error::Error::source(&bad).is_none());
        assert!(err.to_string().contains(missing.to_str().unwrap()), "{err}");
        for (path, ok) in [
            ("a.SVG", true),
            ("a.png", true),
            ("a.jpg", false),
            ("svg", false),
        ] {
            assert_eq!(check_path(Path::new(path)).is_ok(), ok, "{path}");
        }

        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["chart.PNG", "chart.svg"], "no temporary files left");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
