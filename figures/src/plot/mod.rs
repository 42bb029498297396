//! Plotting shared by every figure: an embedded font, so that no system font is needed
//! (plotters renders text with `ab_glyph` from registered font bytes), and common styling.

pub mod percentile;

use std::sync::Once;

/// DejaVu Sans (Bitstream Vera license, `figures/assets/fonts/LICENSE-DejaVu.txt`).
const SANS_TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// The family name figures use for all their text.
pub const FONT_FAMILY: &str = "sans-serif";

/// Registers the embedded font under [`FONT_FAMILY`]; call before drawing. Idempotent.
pub fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            plotters::style::FontStyle::Normal,
            plotters::style::FontStyle::Bold,
            plotters::style::FontStyle::Italic,
            plotters::style::FontStyle::Oblique,
        ] {
            // Only fails on malformed font bytes, which include_bytes! of a checked-in font
            // rules out; a figure without text would still be drawn.
            let _ = plotters::style::register_font(FONT_FAMILY, style, SANS_TTF);
        }
    });
}
