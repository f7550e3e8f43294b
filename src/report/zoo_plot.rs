//! `zoo.png`: solve times over the robot zoo. One column per robot; per case (floor × task) the cold
//! scheme's time, the median warm step and the largest step (log scale), failed cases crossed.

use std::path::Path;

use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;

use super::style::*;
use super::ReportError;

/// One case of the zoo.
#[derive(Debug, Clone, PartialEq)]
pub struct ZooPoint {
    /// The robot (the column).
    pub robot: String,
    /// The case within the robot's column, e.g. `"icy point"`.
    pub case: String,
    /// Wall time of the open-loop cold scheme (ms).
    pub cold_ms: f64,
    /// Median warm step of the closed loop (ms).
    pub warm_ms: f64,
    /// Largest step of the closed loop (ms).
    pub max_ms: f64,
    /// Converged, succeeded and without fallbacks.
    pub success: bool,
}

/// What `zoo.png` shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ZooPlotData {
    /// The cases, grouped by robot in the order given.
    pub points: Vec<ZooPoint>,
}

impl ZooPlotData {
    /// The robots in order of first appearance.
    fn robots(&self) -> Vec<&str> {
        let mut out: Vec<&str> = Vec::new();
        for p in &self.points {
            if !out.contains(&p.robot.as_str()) {
                out.push(&p.robot);
            }
        }
        out
    }

    /// Checks the data: at least one case, positive finite times. `path` names the figure.
    pub fn validate(&self, path: &Path) -> Result<(), ReportError> {
        let c = Check { path };
        if self.points.is_empty() {
            return Err(c.fail("the zoo has no cases to plot"));
        }
        for p in &self.points {
            for (name, v) in [("cold", p.cold_ms), ("warm", p.warm_ms), ("max", p.max_ms)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(c.fail(format!(
                        "{} {}: {name} time {v} must be finite and ≥ 0",
                        p.robot, p.case
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Pixel size of `zoo.png`.
pub const ZOO_SIZE: (u32, u32) = (1400, 800);

/// Writes `zoo.png` to `path`, atomically.
pub fn write_zoo_plot(path: &Path, data: &ZooPlotData) -> Result<(), ReportError> {
    data.validate(path)?;
    write_png(path, ZOO_SIZE, |root| draw(root, data))
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    d: &ZooPlotData,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let robots = d.robots();
    let cases: Vec<&str> = {
        let mut c: Vec<&str> = Vec::new();
        for p in &d.points {
            if !c.contains(&p.case.as_str()) {
                c.push(&p.case);
            }
        }
        c
    };
    let times: Vec<f64> = d
        .points
        .iter()
        .flat_map(|p| [p.cold_ms, p.warm_ms, p.max_ms])
        .map(|v| v.max(1e-3))
        .collect();
    let (lo, hi) = min_max(&times).unwrap_or((1e-2, 1e3));
    let ylo = 10f64.powf(lo.log10().floor());
    let yhi = 10f64.powf(hi.log10().ceil()).max(ylo * 10.0);
    let ok = d.points.iter().filter(|p| p.success).count();
    let caption = format!(
        "robot zoo: {ok} of {} cases converged and succeeded without fallback",
        d.points.len()
    );
    let n = robots.len() as f64;
    let mut chart = ChartBuilder::on(root)
        .caption(caption, bold(26))
        .margin(20)
        .x_label_area_size(64)
        .y_label_area_size(96)
        .build_cartesian_2d(-0.5..n - 0.5, (ylo..yhi).log_scale())?;
    let labels = robots.clone();
    house_mesh(
        chart
            .configure_mesh()
            .x_desc("robot (within a column: floor × task)")
            .y_desc("solve time (ms)")
            .x_labels(robots.len() * 2 + 1)
            .x_label_formatter(&|x: &f64| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < labels.len() {
                    labels[i as usize].to_string()
                } else {
                    String::new()
                }
            })
            .y_label_formatter(&log_tick),
        TICK_SIZE + 1,
        AXIS_DESC_SIZE + 2,
    )
    .draw()?;
    let spread = 0.7 / cases.len().max(1) as f64;
    let x_of = |p: &ZooPoint| {
        let r = robots.iter().position(|&r| r == p.robot).unwrap_or(0) as f64;
        let c = cases.iter().position(|&c| c == p.case).unwrap_or(0) as f64;
        r - 0.35 + spread * (c + 0.5)
    };
    let series = [
        ("cold scheme", Shape::Square, pal::BLUE),
        ("median warm step", Shape::Circle, pal::GREEN),
        ("largest step", Shape::Triangle, pal::ORANGE),
    ];
    for (k, (label, shape, color)) in series.into_iter().enumerate() {
        let pts: Vec<(f64, f64)> = d
            .points
            .iter()
            .map(|p| (x_of(p), [p.cold_ms, p.warm_ms, p.max_ms][k].max(1e-3)))
            .collect();
        chart
            .draw_series(pts.iter().map(move |&c| marker(shape, c, 10, color)))?
            .label(label)
            .legend(move |(x, y)| marker(shape, (x + 12, y), 10, color));
    }
    let failed: Vec<(f64, f64)> = d
        .points
        .iter()
        .filter(|p| !p.success)
        .map(|p| (x_of(p), p.max_ms.max(1e-3) * 1.6))
        .collect();
    chart
        .draw_series(
            failed
                .iter()
                .map(|&c| marker(Shape::Cross, c, 14, pal::RED)),
        )?
        .label("failed case")
        .legend(|(x, y)| marker(Shape::Cross, (x + 12, y), 14, pal::RED));
    draw_legend(
        &mut chart,
        SeriesLabelPosition::UpperLeft,
        12,
        LEGEND_SIZE + 2,
    )?;
    Ok(())
}
