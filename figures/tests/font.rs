//! The embedded font draws text with no system font installed.

use auvms_figures::plot::{register_fonts, FONT_FAMILY};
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
