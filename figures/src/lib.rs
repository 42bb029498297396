//! The paper's figures (Figs. 5-14) and a latency percentile plot per run, each written as PNG
//! and SVG from the same drawing code.
//!
//! A figure is data first ([`Figure`]: panels of labelled series), then drawn by one renderer, so
//! every figure shares axes, legends and fonts. [`plot`] holds what every drawing shares (the
//! embedded font) and the HdrHistogram-style percentile plot of `auvms bench`.

mod latency;
pub mod plot;
mod render;
mod tasks;

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

pub use latency::latency_figure;
pub use render::{render, render_trajectory_3d};
pub use tasks::{task1_figures, task2_figures, FigureSet};

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
#[error("figure {path}: {message}")]
pub struct FigureError {
    pub path: PathBuf,
    pub message: String,
}

impl FigureError {
    fn new(path: &Path, message: impl ToString) -> Self {
        Self {
            path: path.to_owned(),
            message: message.to_string(),
        }
    }
}

/// Most points drawn per series; longer series are thinned by a fixed stride (1 kHz runs have
/// tens of thousands of ticks, far more than a figure's pixels).
pub const MAX_POINTS: usize = 2500;

/// One line of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub color: RGBColor,
    /// Dashed: the reference.
    pub dashed: bool,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series from `(x, y)` samples, thinned to at most [`MAX_POINTS`].
    pub fn new(
        label: &str,
        color: RGBColor,
        points: impl ExactSizeIterator<Item = (f64, f64)>,
    ) -> Self {
        let stride = points.len().div_ceil(MAX_POINTS).max(1);
        Self {
            label: label.to_owned(),
            color,
            dashed: false,
            points: points.step_by(stride).collect(),
        }
    }

    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// One path in 3D (m), for Fig. 5.
#[derive(Debug, Clone)]
pub struct Path3 {
    pub label: String,
    pub color: RGBColor,
    pub dashed: bool,
    pub points: Vec<(f64, f64, f64)>,
}

/// One set of axes.
#[derive(Debug, Clone)]
pub struct Panel {
    pub y_label: String,
    pub series: Vec<Series>,
}

/// A grid of panels sharing the x axis quantity.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name without extension (`fig06_position_error`).
    pub file_stem: String,
    pub title: String,
    pub x_label: String,
    pub rows: usize,
    pub cols: usize,
    pub panels: Vec<Panel>,
    /// Logarithmic y axes (latency plots).
    pub log_y: bool,
    /// Formats x tick labels (the latency plot labels percentiles); plain numbers when `None`.
    pub x_tick_label: Option<fn(f64) -> String>,
}

/// Line colour of a controller, the same in every figure; a law's paper-gains row
/// (`fsmadrc (paper gains)`) is its colour halfway to white.
pub fn controller_color(name: &str) -> RGBColor {
    let law = auvms_eval::selection::law_of(name);
    let color = law_color(law);
    if law == name {
        color
    } else {
        let lighter = |c: u8| c + (255 - c) / 2;
        RGBColor(lighter(color.0), lighter(color.1), lighter(color.2))
    }
}

fn law_color(law: &str) -> RGBColor {
    match law {
        "fsmadrc" => RGBColor(214, 39, 40),
        "smadrc" => RGBColor(255, 127, 14),
        "ladrc" => RGBColor(148, 103, 189),
        "pid" => RGBColor(31, 119, 180),
        "cflc" => RGBColor(44, 160, 44),
        "ctpid" => RGBColor(23, 190, 207),
        "fsmadrc_frozen" => RGBColor(140, 86, 75),
        _ => RGBColor(127, 127, 127),
    }
}

/// Colour of the reference (drawn dashed).
pub const REFERENCE_COLOR: RGBColor = RGBColor(0, 0, 0);

/// Files written for one figure: the PNG and the SVG.
pub fn figure_paths(dir: &Path, stem: &str) -> [PathBuf; 2] {
    [
        dir.join(format!("{stem}.png")),
        dir.join(format!("{stem}.svg")),
    ]
}
