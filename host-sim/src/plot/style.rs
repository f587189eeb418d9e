//! The look of a chart: colours, marker shapes and layout sizes, shared by the layout and both
//! renderers.

use super::Xy;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct Rgb(pub(super) u8, pub(super) u8, pub(super) u8);

impl Rgb {
    pub(super) fn hex(self) -> String {
        format!("#{:02x}{:02x}{:02x}", self.0, self.1, self.2)
    }
}

/// Series colours (the "Tableau 10" palette), cycled by series index.
pub(super) const PALETTE: [Rgb; 10] = [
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
pub(super) const SHAPES: [Shape; 5] = [
    Shape::Circle,
    Shape::Square,
    Shape::Triangle,
    Shape::Diamond,
    Shape::InvertedTriangle,
];

pub(super) const BACKGROUND: Rgb = Rgb(255, 255, 255);
pub(super) const GRID: Rgb = Rgb(228, 228, 228);
pub(super) const FRAME: Rgb = Rgb(51, 51, 51);
pub(super) const TEXT: Rgb = Rgb(34, 34, 34);
pub(super) const LEGEND_BORDER: Rgb = Rgb(187, 187, 187);

pub(super) const MARGIN: i32 = 14;
pub(super) const TICK_LEN: i32 = 5;
pub(super) const LINE_WIDTH: f64 = 2.0;
pub(super) const WHISKER_WIDTH: f64 = 1.2;
pub(super) const WHISKER_CAP: f64 = 3.5;
pub(super) const MARKER_RADIUS: f64 = 3.5;
pub(super) const BAND_OPACITY: f64 = 0.18;
pub(super) const LEGEND_ROW: i32 = 20;
pub(super) const LEGEND_SWATCH: i32 = 28;
pub(super) const LEGEND_MAX_CHARS: usize = 24;
/// At most about this many markers per series; denser series get every k-th.
pub(super) const MAX_MARKERS: usize = 30;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Shape {
    Circle,
    Square,
    Triangle,
    Diamond,
    InvertedTriangle,
}

impl Shape {
    /// Polygon vertices around `(cx, cy)`; empty for the circle.
    pub(super) fn polygon(self, (cx, cy): Xy, r: f64) -> Vec<Xy> {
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
