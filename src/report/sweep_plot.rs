//! `sweep.png`: the final error of every run of a Monte Carlo sweep (log scale) against the friction
//! mismatch `μ_d(plant) − μ_d(model)`, successes and failures marked differently, with the success
//! tolerance as a dashed line.

use std::path::Path;

use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::style::*;
use super::ReportError;

/// One run of a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Friction mismatch `μ_d(plant) − μ_d(model)`.
    pub mismatch: f64,
    /// Final error `|z(T) − z_f|` over the non-free components (≥ 0; errors too small for the
    /// log axis, such as 0, are drawn a decade below the smallest positive one).
    pub final_error: f64,
    /// Whether the run met the tolerance (and finished).
    pub success: bool,
}

/// What `sweep.png` shows.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SweepPlotData {
    /// Title, e.g. the sweep's name.
    pub title: String,
    /// One point per run.
    pub points: Vec<SweepPoint>,
    /// The success tolerance on the final error, drawn as a dashed line.
    pub tolerance: Option<f64>,
}

/// The level at which final errors too small for the log axis (0, say) are drawn: a tenth of the
/// smallest positive error (or of the tolerance), at most.
fn error_floor(d: &SweepPlotData) -> f64 {
    let smallest = d
        .points
        .iter()
        .map(|p| p.final_error)
        .chain(d.tolerance)
        .filter(|&e| e > 0.0)
        .fold(f64::INFINITY, f64::min);
    if smallest.is_finite() {
        smallest / 10.0
    } else {
        1e-6
    }
}

impl SweepPlotData {
    /// Checks the data: at least one point, finite values, non-negative errors. `path` only names
    /// the figure in errors.
    pub fn validate(&self, path: &Path) -> Result<(), ReportError> {
        let c = Check { path };
        if self.points.is_empty() {
            return Err(c.fail("the sweep has no runs to plot"));
        }
        for (i, p) in self.points.iter().enumerate() {
            if !p.mismatch.is_finite() {
                return Err(c.fail(format!(
                    "run {i} has a non-finite mismatch ({})",
                    p.mismatch
                )));
            }
            if !(p.final_error.is_finite() && p.final_error >= 0.0) {
                return Err(c.fail(format!(
                    "run {i} has an invalid final error ({}); it must be finite and ≥ 0",
                    p.final_error
                )));
            }
        }
        if let Some(tol) = self.tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(c.fail(format!("the tolerance must be positive, not {tol}")));
            }
        }
        Ok(())
    }
}

/// Writes `sweep.png` (1200 × 800 pixels) to `path`, atomically.
pub fn write_sweep_plot(path: &Path, data: &SweepPlotData) -> Result<(), ReportError> {
    data.validate(path)?;
    write_png(path, SWEEP_SIZE, |root| draw(root, data))
}

/// Pixel size of `sweep.png`.
pub const SWEEP_SIZE: (u32, u32) = (1200, 800);

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    d: &SweepPlotData,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let floor = error_floor(d);
    let err = |p: &SweepPoint| p.final_error.max(floor);
    let (xlo, xhi) = min_max(d.points.iter().map(|p| &p.mismatch)).unwrap_or((-1.0, 1.0));
    let xr = padded(xlo, xhi, 0.06);
    let errs: Vec<f64> = d.points.iter().map(err).chain(d.tolerance).collect();
    let (elo, ehi) = min_max(&errs).unwrap_or((1e-3, 1.0));
    let ylo = 10f64.powf(elo.log10().floor());
    let mut yhi = 10f64.powf(ehi.log10().ceil());
    if yhi <= ylo {
        yhi = ylo * 10.0;
    }
    let successes = d.points.iter().filter(|p| p.success).count();
    let failures = d.points.len() - successes;
    let caption = format!(
        "{}: {successes} of {} runs succeeded",
        d.title,
        d.points.len()
    );
    let mut chart = ChartBuilder::on(root)
        .caption(caption, bold(26))
        .margin(20)
        .x_label_area_size(64)
        .y_label_area_size(96)
        .build_cartesian_2d(xr.0..xr.1, (ylo..yhi).log_scale())?;
    house_mesh(
        chart
            .configure_mesh()
            .x_desc("friction mismatch μ_d(plant) − μ_d(model)")
            .y_desc("final error |z(T) − z_f|")
            .x_labels(10)
            .x_label_formatter(&tick)
            .y_label_formatter(&log_tick),
        TICK_SIZE + 2,
        AXIS_DESC_SIZE + 2,
    )
    .draw()?;
    if let Some(tol) = d.tolerance {
        let style = pal::DARK.stroke_width(2);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(xr.0, tol), (xr.1, tol)],
                12,
                7,
                style,
            ))?
            .label(format!("tolerance {}", tick(&tol)))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    let ok: Vec<(f64, f64)> = d
        .points
        .iter()
        .filter(|p| p.success)
        .map(|p| (p.mismatch, err(p)))
        .collect();
    let bad: Vec<(f64, f64)> = d
        .points
        .iter()
        .filter(|p| !p.success)
        .map(|p| (p.mismatch, err(p)))
        .collect();
    chart
        .draw_series(ok.iter().map(|&c| marker(Shape::Ring, c, 11, pal::GREEN)))?
        .label(format!("success ({successes})"))
        .legend(|(x, y)| marker(Shape::Ring, (x + 12, y), 11, pal::GREEN));
    chart
        .draw_series(bad.iter().map(|&c| marker(Shape::Cross, c, 13, pal::RED)))?
        .label(format!("failure ({failures})"))
        .legend(|(x, y)| marker(Shape::Cross, (x + 12, y), 13, pal::RED));
    let crowd = d.points.iter().map(|p| {
        (
            p.mismatch,
            (err(p).log10() - ylo.log10()) / (yhi.log10() - ylo.log10()),
        )
    });
    draw_legend(
        &mut chart,
        legend_corner(crowd, xr, (0.0, 1.0)),
        12,
        LEGEND_SIZE + 2,
    )?;
    Ok(())
}
