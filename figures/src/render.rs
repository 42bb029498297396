//! Drawing [`Figure`]s with plotters on a bitmap (PNG) and an SVG backend.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{figure_paths, Figure, FigureError, Panel, Path3, Series};
use crate::plot::{register_fonts, FONT_FAMILY};

const PANEL_W: u32 = 560;
const PANEL_H: u32 = 300;
const TITLE_H: u32 = 40;

fn size(rows: usize, cols: usize) -> (u32, u32) {
    (PANEL_W * cols as u32, PANEL_H * rows as u32 + TITLE_H)
}

/// Writes `figure` as PNG and SVG into `dir`; returns both paths.
pub fn render(figure: &Figure, dir: &Path) -> Result<[PathBuf; 2], FigureError> {
    register_fonts();
    let [png, svg] = figure_paths(dir, &figure.file_stem);
    let dims = size(figure.rows, figure.cols);
    draw_grid(BitMapBackend::new(&png, dims).into_drawing_area(), figure)
        .map_err(|e| FigureError::new(&png, e))?;
    draw_grid(SVGBackend::new(&svg, dims).into_drawing_area(), figure)
        .map_err(|e| FigureError::new(&svg, e))?;
    Ok([png, svg])
}

fn range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && (!log || *v > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return if log { (1.0, 10.0) } else { (-1.0, 1.0) };
    }
    if log {
        // Four decades below the top at most: a few near-zero samples would squash the rest.
        return ((lo / 1.5).max(hi * 1e-4), hi * 1.5);
    }
    let span = (hi - lo).max(1e-9 * hi.abs().max(1.0)).max(1e-6);
    (lo - 0.05 * span, hi + 0.05 * span)
}

fn draw_grid<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figure: &Figure,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let root = root
        .titled(&figure.title, (FONT_FAMILY, 22))
        .map_err(|e| e.to_string())?;
    let areas = root.split_evenly((figure.rows, figure.cols));
    for (i, (area, panel)) in areas.iter().zip(&figure.panels).enumerate() {
        draw_panel(area, figure, panel, i == 0).map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    figure: &Figure,
    panel: &Panel,
    legend: bool,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let points = || panel.series.iter().flat_map(|s| s.points.iter());
    let (x0, x1) = range(points().map(|p| p.0), false);
    let (y0, y1) = range(points().map(|p| p.1), figure.log_y);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(70);
    let label_style = (FONT_FAMILY, 15);
    let x_fmt = |x: &f64| match figure.x_tick_label {
        Some(f) => f(*x),
        None => format!("{x}"),
    };
    if figure.log_y {
        let mut chart = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
        chart
            .configure_mesh()
            .x_desc(&figure.x_label)
            .y_desc(&panel.y_label)
            .x_label_formatter(&x_fmt)
            .label_style(label_style)
            .light_line_style(WHITE)
            .draw()?;
        for s in &panel.series {
            draw_series(&mut chart, s)?;
        }
        if legend {
            legend_box(&mut chart)?;
        }
    } else {
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(&figure.x_label)
            .y_desc(&panel.y_label)
            .x_label_formatter(&x_fmt)
            .label_style(label_style)
            .light_line_style(WHITE)
            .draw()?;
        for s in &panel.series {
            draw_series(&mut chart, s)?;
        }
        if legend {
            legend_box(&mut chart)?;
        }
    }
    Ok(())
}

fn draw_series<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    s: &Series,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    // One pixel: plotters joins thicker polylines with mitres, which shoot far past the data
    // at the sharp spikes of a 1 kHz signal.
    let style = ShapeStyle::from(&s.color).stroke_width(1);
    let color = s.color;
    let anno = if s.dashed {
        chart.draw_series(DashedLineSeries::new(s.points.iter().copied(), 6, 4, style))?
    } else {
        chart.draw_series(LineSeries::new(s.points.iter().copied(), style))?
    };
    anno.label(&s.label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    Ok(())
}

fn legend_box<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 14))
        .draw()
}

/// Paper Fig. 5: the vehicle's path in 3D (NED; z drawn downwards as depth), reference dashed.
pub fn render_trajectory_3d(
    file_stem: &str,
    title: &str,
    paths: &[Path3],
    dir: &Path,
) -> Result<[PathBuf; 2], FigureError> {
    register_fonts();
    let [png, svg] = figure_paths(dir, file_stem);
    let dims = (900, 760);
    draw_3d(
        BitMapBackend::new(&png, dims).into_drawing_area(),
        title,
        paths,
    )
    .map_err(|e| FigureError::new(&png, e))?;
    draw_3d(
        SVGBackend::new(&svg, dims).into_drawing_area(),
        title,
        paths,
    )
    .map_err(|e| FigureError::new(&svg, e))?;
    Ok([png, svg])
}

fn draw_3d<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    paths: &[Path3],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let all: Vec<&Vec<(f64, f64, f64)>> = paths.iter().map(|p| &p.points).collect();
    let flat = || all.iter().flat_map(|p| p.iter());
    let (x0, x1) = range(flat().map(|p| p.0), false);
    let (y0, y1) = range(flat().map(|p| p.1), false);
    let (z0, z1) = range(flat().map(|p| -p.2), false);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT_FAMILY, 22))
        .margin(20)
        .build_cartesian_3d(x0..x1, z0..z1, y0..y1)
        .map_err(|e| e.to_string())?;
    chart.with_projection(|mut p| {
        p.pitch = 0.35;
        p.yaw = 0.6;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style((FONT_FAMILY, 13))
        .draw()
        .map_err(|e| e.to_string())?;
    for (s, pts) in paths.iter().zip(&all) {
        let color = s.color;
        let style = ShapeStyle::from(&color).stroke_width(1);
        let projected = pts.iter().map(|&(x, y, z)| (x, -z, y));
        let anno = if s.dashed {
            chart.draw_series(DashedLineSeries::new(projected, 6, 4, style))
        } else {
            chart.draw_series(LineSeries::new(projected, style))
        };
        anno.map_err(|e| e.to_string())?
            .label(&s.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT_FAMILY, 15))
        .draw()
        .map_err(|e| e.to_string())?;
    root.draw_text(
        "axes: x north (m), y east (m), vertical: height = -z (m)",
        &TextStyle::from((FONT_FAMILY, 15).into_font()).color(&BLACK),
        (20, 730),
    )
    .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}
