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

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    #[test]
    fn text_renders_with_the_embedded_font() {
        register_fonts();
        let mut buffer = vec![0u8; 200 * 100 * 3];
        {
            let root = BitMapBackend::with_buffer(&mut buffer, (200, 100)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            root.draw_text(
                "x (m)",
                &TextStyle::from((FONT_FAMILY, 30).into_font()).color(&BLACK),
                (10, 10),
            )
            .unwrap();
            root.present().unwrap();
        }
        let dark = buffer.chunks(3).filter(|p| p[0] < 128).count();
        assert!(dark > 50, "no glyph pixels drawn ({dark})");
    }
}
