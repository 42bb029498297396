//! The HdrHistogram-style percentile plot: latency against percentile, the percentile axis
//! log-scaled in `1/(1-p)` so that 90 %, 99 %, 99.9 %, ... are equally spaced and the tail,
//! where real-time behaviour is decided, gets most of the width. One curve per figure.

use std::path::Path;

use hdrhistogram::Histogram;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{register_fonts, FONT_FAMILY};

/// Percentile steps per halving of the distance to 100 %, as in the `.hgrm` tables.
const TICKS_PER_HALF_DISTANCE: u32 = 5;
const NS_PER_US: f64 = 1_000.0;
const SIZE_PX: (u32, u32) = (900, 560);

/// One latency curve.
pub struct Curve<'a> {
    pub label: &'a str,
    /// Samples in ns.
    pub histogram: &'a Histogram<u64>,
}

/// Why a plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("drawing {path}: {message}")]
    Draw { path: String, message: String },
    #[error("nothing to plot: every histogram is empty")]
    Empty,
}

/// `(1/(1-p), latency_us)` points of a histogram; the maximum sits at `p = 1 - 1/n`, the
/// highest percentile `n` samples can resolve.
pub fn percentile_points(histogram: &Histogram<u64>) -> Vec<(f64, f64)> {
    let n = histogram.len() as f64;
    histogram
        .iter_quantiles(TICKS_PER_HALF_DISTANCE)
        .map(|step| {
            let x = (1.0 / (1.0 - step.quantile_iterated_to())).min(n.max(1.0));
            (x, step.value_iterated_to() as f64 / NS_PER_US)
        })
        .collect()
}

/// Writes the plot as PNG.
pub fn write_png(path: &Path, title: &str, curves: &[Curve]) -> Result<(), PlotError> {
    let root = BitMapBackend::new(path, SIZE_PX).into_drawing_area();
    draw(&root, title, curves).map_err(|message| draw_error(path, message))?;
    root.present().map_err(|e| draw_error(path, e.to_string()))
}

/// Writes the plot as SVG.
pub fn write_svg(path: &Path, title: &str, curves: &[Curve]) -> Result<(), PlotError> {
    let root = SVGBackend::new(path, SIZE_PX).into_drawing_area();
    draw(&root, title, curves).map_err(|message| draw_error(path, message))?;
    root.present().map_err(|e| draw_error(path, e.to_string()))
}

fn draw_error(path: &Path, message: String) -> PlotError {
    if message.is_empty() {
        return PlotError::Empty;
    }
    PlotError::Draw {
        path: path.display().to_string(),
        message,
    }
}

/// `1/(1-p)` as a percentile label: 1 -> "0%", 10 -> "90%", 1000 -> "99.9%".
pub fn percentile_label(x: f64) -> String {
    let percent = 100.0 * (1.0 - 1.0 / x);
    let decimals = (x.log10().round() as i32 - 2).max(0) as usize;
    format!("{percent:.decimals$}%")
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Draws onto `root`; an empty error message means there was nothing to draw.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    curves: &[Curve],
) -> Result<(), String> {
    register_fonts();
    let series: Vec<(&str, Vec<(f64, f64)>)> = curves
        .iter()
        .filter(|c| !c.histogram.is_empty())
        .map(|c| (c.label, percentile_points(c.histogram)))
        .collect();
    if series.is_empty() {
        return Err(String::new());
    }
    let points = || series.iter().flat_map(|(_, p)| p.iter());
    let x_max = points().map(|p| p.0).fold(10.0, f64::max);
    let x_max = 10f64.powf(x_max.log10().ceil());
    let y_min = points()
        .map(|p| p.1)
        .fold(f64::INFINITY, f64::min)
        .max(1e-3);
    let y_max = points().map(|p| p.1).fold(0.0, f64::max).max(y_min * 10.0);
    let y_range = 10f64.powf(y_min.log10().floor())..10f64.powf(y_max.log10().ceil());

    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT_FAMILY, 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d((1.0..x_max).log_scale(), y_range.log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("percentile")
        .y_desc("latency (us)")
        .x_label_formatter(&|x| percentile_label(*x))
        .y_label_formatter(&|y| format!("{y}"))
        .label_style((FONT_FAMILY, 14))
        .axis_desc_style((FONT_FAMILY, 16))
        .draw()
        .map_err(e)?;
    for (index, (label, points)) in series.into_iter().enumerate() {
        let color = COLORS[index % COLORS.len()];
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))
            .map_err(e)?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT_FAMILY, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    Ok(())
}
