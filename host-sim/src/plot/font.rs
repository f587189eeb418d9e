//! The bitmap fonts of the PNG renderer and the matching sizes of SVG text.

use embedded_graphics::mono_font::{MonoFont, iso_8859_1};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum FontKind {
    Tick,
    Label,
    Title,
}

impl FontKind {
    pub(super) fn mono(self) -> &'static MonoFont<'static> {
        match self {
            Self::Tick => &iso_8859_1::FONT_7X13,
            Self::Label => &iso_8859_1::FONT_8X13_BOLD,
            Self::Title => &iso_8859_1::FONT_10X20,
        }
    }

    pub(super) fn char_width(self) -> i32 {
        let font = self.mono();
        (font.character_size.width + font.character_spacing) as i32
    }

    pub(super) fn height(self) -> i32 {
        self.mono().character_size.height as i32
    }

    /// Width of `text` in pixels (the PNG width; SVG text is about as wide).
    pub(super) fn width(self, text: &str) -> i32 {
        let n = text.chars().count() as i32;
        (n * self.char_width() - self.mono().character_spacing as i32).max(0)
    }

    pub(super) fn svg_size(self) -> f64 {
        match self {
            Self::Tick => 12.0,
            Self::Label => 13.0,
            Self::Title => 17.0,
        }
    }

    pub(super) fn svg_weight(self) -> &'static str {
        match self {
            Self::Tick => "normal",
            Self::Label | Self::Title => "bold",
        }
    }
}
