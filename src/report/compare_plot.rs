//! `compare.png`: embedding against combinatorial search. Left: wall time against the number of
//! intervals N (log scale), one line per method. Right: each method's objective gap to the
//! enumerated optimum against N.

use std::path::Path;

use plotters::coord::combinators::{BindKeyPoints, IntoLogRange};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::style::*;
use super::ReportError;

/// One method's results over N (e.g. "embedded + SUR", "enumeration", "branch and bound").
///
/// `n`, `wall_ms` and `gap` are parallel; a method may cover fewer N than the others (e.g. the
/// enumeration stops where it becomes too expensive).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MethodSeries {
    /// Method name, used in the legend.
    pub name: String,
    /// Numbers of intervals N.
    pub n: Vec<usize>,
    /// Wall time per N \[ms\] (> 0; zeros are drawn at 1 µs).
    pub wall_ms: Vec<f64>,
    /// Objective minus the enumerated optimum, per N (negative for a lower bound such as the
    /// relaxed problem).
    pub gap: Vec<f64>,
}

/// What `compare.png` shows.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompareData {
    /// Title, e.g. the scenario's name.
    pub title: String,
    /// The methods, drawn in order with distinct colours and markers.
    pub methods: Vec<MethodSeries>,
}

/// Pixel size of `compare.png`.
pub const COMPARE_SIZE: (u32, u32) = (1600, 700);

/// Wall times below this (in ms) are drawn at this value.
const TIME_FLOOR_MS: f64 = 1e-3;

impl CompareData {
    /// Checks the data: at least one method with at least one N, parallel vectors, finite
    /// values, non-negative times. `path` only names the figure in errors.
    pub fn validate(&self, path: &Path) -> Result<(), ReportError> {
        let c = Check { path };
        if self.methods.iter().all(|m| m.n.is_empty()) {
            return Err(c.fail("no method has any result to plot"));
        }
        for m in &self.methods {
            let len = m.n.len();
            c.series(&format!("{}: wall_ms", m.name), &m.wall_ms, len)?;
            c.series(&format!("{}: gap", m.name), &m.gap, len)?;
            if let Some(i) = m.wall_ms.iter().position(|&w| w < 0.0) {
                return Err(c.fail(format!(
                    "{}: negative wall time {} at N = {}",
                    m.name, m.wall_ms[i], m.n[i]
                )));
            }
        }
        Ok(())
    }
}

/// Writes `compare.png` (1600 × 700 pixels) to `path`, atomically.
pub fn write_compare_plot(path: &Path, data: &CompareData) -> Result<(), ReportError> {
    data.validate(path)?;
    write_png(path, COMPARE_SIZE, |root| draw(root, data))
}

/// Points `(N, value)` of a method, sorted by N.
fn sorted(m: &MethodSeries, values: &[f64], floor: f64) -> Vec<(i32, f64)> {
    let mut pts: Vec<(i32, f64)> =
        m.n.iter()
            .zip(values)
            .map(|(&n, &v)| (i32::try_from(n).unwrap_or(i32::MAX - 1), v.max(floor)))
            .collect();
    pts.sort_by_key(|p| p.0);
    pts
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    d: &CompareData,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let root = root
        .margin(10, 0, 0, 0)
        .titled(&d.title, bold(TITLE_SIZE - 4))?;
    let (left, right) = root.split_horizontally(COMPARE_SIZE.0 / 2);

    let mut ns: Vec<usize> = d.methods.iter().flat_map(|m| m.n.iter().copied()).collect();
    ns.sort_unstable();
    ns.dedup();
    let as_i32 = |n: usize| i32::try_from(n).unwrap_or(i32::MAX - 1);
    let (nlo, nhi) = (as_i32(ns[0]), as_i32(ns[ns.len() - 1]));
    let xr = (nlo - 1, nhi + 1);
    let xrf = (f64::from(xr.0), f64::from(xr.1));
    let keys: Vec<i32> = ns.iter().map(|&n| as_i32(n)).collect();
    let n_fmt = |v: &i32| v.to_string();

    // Left: wall time, log scale.
    let times: Vec<f64> = d
        .methods
        .iter()
        .flat_map(|m| m.wall_ms.iter().map(|w| w.max(TIME_FLOOR_MS)))
        .collect();
    let (tlo, thi) = min_max(&times).unwrap_or((1.0, 10.0));
    let ylo = 10f64.powf(tlo.log10().floor());
    let mut yhi = 10f64.powf(thi.log10().ceil());
    if yhi <= ylo {
        yhi = ylo * 10.0;
    }
    let mut chart = ChartBuilder::on(&left)
        .caption("wall time", bold(CAPTION_SIZE))
        .margin(16)
        .x_label_area_size(X_AREA)
        .y_label_area_size(90)
        .build_cartesian_2d(
            (xr.0..xr.1).with_key_points(keys.clone()),
            (ylo..yhi).log_scale(),
        )?;
    house_mesh(
        chart
            .configure_mesh()
            .x_desc("number of intervals N")
            .y_desc("wall time [ms]")
            .x_label_formatter(&n_fmt)
            .y_label_formatter(&log_tick),
        TICK_SIZE + 1,
        AXIS_DESC_SIZE + 1,
    )
    .draw()?;
    let crowd = draw_methods(
        &mut chart,
        &d.methods,
        |m| sorted(m, &m.wall_ms, TIME_FLOOR_MS),
        |w| (w.log10() - ylo.log10()) / (yhi.log10() - ylo.log10()),
    )?;
    draw_legend(
        &mut chart,
        legend_corner(crowd, xrf, (0.0, 1.0)),
        10,
        LEGEND_SIZE + 1,
    )?;

    // Right: objective gap, linear.
    let gaps: Vec<f64> = d
        .methods
        .iter()
        .flat_map(|m| m.gap.iter().copied())
        .collect();
    let (glo, ghi) = min_max(&gaps).unwrap_or((0.0, 1.0));
    let gr = padded(glo.min(0.0), ghi.max(0.0), 0.08);
    let mut chart = ChartBuilder::on(&right)
        .caption(
            "objective gap to the enumerated optimum",
            bold(CAPTION_SIZE),
        )
        .margin(16)
        .x_label_area_size(X_AREA)
        .y_label_area_size(90)
        .build_cartesian_2d((xr.0..xr.1).with_key_points(keys), gr.0..gr.1)?;
    house_mesh(
        chart
            .configure_mesh()
            .x_desc("number of intervals N")
            .y_desc("J(method) − J(enumerated)")
            .x_label_formatter(&n_fmt)
            .y_label_formatter(&tick)
            .y_labels(8),
        TICK_SIZE + 1,
        AXIS_DESC_SIZE + 1,
    )
    .draw()?;
    chart.draw_series(LineSeries::new(
        vec![(xr.0, 0.0), (xr.1, 0.0)],
        BLACK.mix(0.5).stroke_width(1),
    ))?;
    let crowd = draw_methods(
        &mut chart,
        &d.methods,
        |m| sorted(m, &m.gap, f64::NEG_INFINITY),
        |g| g,
    )?;
    draw_legend(
        &mut chart,
        legend_corner(crowd, xrf, gr),
        10,
        LEGEND_SIZE + 1,
    )?;
    Ok(())
}

/// Draws each method's points (`points` of it) as a line with markers and a legend entry, the
/// markers of later methods smaller so that coinciding points stay visible; returns the points
/// with `y` mapped by `crowd_y` (for placing the legend).
fn draw_methods<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    methods: &[MethodSeries],
    points: impl Fn(&MethodSeries) -> Vec<(i32, f64)>,
    crowd_y: impl Fn(f64) -> f64,
) -> Result<Vec<(f64, f64)>, DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = i32>,
    Y: Ranged<ValueType = f64>,
{
    let mut crowd = Vec::new();
    for (i, m) in methods.iter().enumerate() {
        let color = pal::CYCLE[i % pal::CYCLE.len()];
        let shape = Shape::nth(i);
        let size = (14 - 2 * i as i32).max(7);
        let pts = points(m);
        crowd.extend(pts.iter().map(|&(n, v)| (f64::from(n), crowd_y(v))));
        chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))?;
        chart
            .draw_series(pts.iter().map(|&c| marker(shape, c, size, color)))?
            .label(&m.name)
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (24, 0)], color.stroke_width(2))
                    + marker(shape, (12, 0), size, color)
            });
    }
    Ok(crowd)
}

/// Height of the x label area.
const X_AREA: u32 = 60;
