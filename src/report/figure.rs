//! The closed-loop figure: `figure.png` and `figure.svg`, drawn by the same code on both backends.
//!
//! Panels, as in the paper's Fig. 2 and Fig. 3:
//! * **(a)** the path in the plane at equal axis scales (1 m is the same length on both axes), with
//!   the heading drawn as arrows at regular times, the stretches where a wheel slides highlighted,
//!   the start, the end and the target (a point or a line) marked;
//! * **(b)** forward velocity `vx`, yaw rate `ω` and the slip speeds `|v_r1|`, `|v_r2|`;
//! * **(c)** each wheel's contact mode (rolling/sliding) and the brake state as step traces;
//! * **(d)** the applied torques `u1`, `u2`, with the intervals where the brake is on shaded;
//! * **(e)**, optional: the online friction estimate (`μ_d` and the bounds on `μ_s`).
//! * **(f)**, optional (tracking): the lateral and heading errors against the reference over time,
//!   with the in-band threshold; the reference path is drawn in panel (a).
//!
//! The path panel goes to the left of the time panels when the path is about as tall as it is wide,
//! and above them when it is wide (e.g. stabilisation to a line).

use std::path::{Path, PathBuf};

use plotters::coord::combinators::BindKeyPoints;
use plotters::coord::ranged1d::AsRangedCoord;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use super::io::write_bytes;
use super::style::*;
use super::ReportError;
use crate::model::{Mode, Modes};

/// A target line in the plane: the points `point + s·(cos heading, sin heading)`.
///
/// Task 2 of the paper (reach the x axis, x free) is `LineTarget::horizontal(0.0)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineTarget {
    /// A point on the line `(x, y)` \[m\].
    pub point: (f64, f64),
    /// Direction of the line \[rad\]; 0 is parallel to the x axis.
    pub heading: f64,
}

impl LineTarget {
    /// The line `y = y0` (x free).
    pub fn horizontal(y0: f64) -> Self {
        Self {
            point: (0.0, y0),
            heading: 0.0,
        }
    }

    /// The line `x = x0` (y free).
    pub fn vertical(x0: f64) -> Self {
        Self {
            point: (x0, 0.0),
            heading: std::f64::consts::FRAC_PI_2,
        }
    }

    /// A legend label such as `target line y = 0`.
    fn label(&self) -> String {
        let (s, c) = self.heading.sin_cos();
        if s.abs() < 1e-9 {
            format!("target line y = {}", tick(&self.point.1))
        } else if c.abs() < 1e-9 {
            format!("target line x = {}", tick(&self.point.0))
        } else {
            "target line".to_string()
        }
    }
}

/// The online friction estimate over time, for the optional fifth panel.
///
/// Values are held from one sample to the next (drawn as steps), as an estimate updated once per MPC
/// step would be.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FrictionSeries {
    /// Times of the estimates \[s\].
    pub t: Vec<f64>,
    /// Estimate of the dynamic friction coefficient `μ_d`.
    pub mu_dynamic: Vec<f64>,
    /// Optional one-sigma uncertainty of `mu_dynamic`, drawn as a band.
    pub mu_dynamic_sigma: Option<Vec<f64>>,
    /// Lower bound on the static coefficient `μ_s` (from rolling wheels).
    pub mu_static_low: Vec<f64>,
    /// Upper bound on `μ_s` (from observed slip onsets); `f64::INFINITY` while there is none.
    pub mu_static_high: Vec<f64>,
    /// The plant's true `μ_d`, when known (simulation), drawn as a dashed reference.
    pub plant_mu_dynamic: Option<f64>,
    /// The plant's true `μ_s`, when known, drawn as a dashed reference.
    pub plant_mu_static: Option<f64>,
}

/// The reference of a tracking run and the errors against it, sampled at the figure's times `t`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrackingSeries {
    /// Reference position x \[m\].
    pub x: Vec<f64>,
    /// Reference position y \[m\].
    pub y: Vec<f64>,
    /// Cross-track error \[m\].
    pub lateral_error: Vec<f64>,
    /// Heading error \[rad\].
    pub heading_error: Vec<f64>,
    /// The in-band threshold on the lateral error \[m\].
    pub band: f64,
}

/// Everything the closed-loop figure shows: plain time series sampled at the times `t`.
///
/// Every `Vec` other than `t` must have one entry per entry of `t`. Samples may repeat a time (the
/// two sides of an event or of a brake switch), which keeps the steps of the torques sharp.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FigureData {
    /// The figure title, normally the scenario's name.
    pub title: String,
    /// An optional second line under the title (e.g. `final error 0.0037, PWM brake`).
    pub subtitle: Option<String>,
    /// Sample times \[s\], non-decreasing.
    pub t: Vec<f64>,
    /// Position x \[m\].
    pub x: Vec<f64>,
    /// Position y \[m\].
    pub y: Vec<f64>,
    /// Heading θ \[rad\].
    pub theta: Vec<f64>,
    /// Forward velocity vx (body frame) \[m/s\].
    pub vx: Vec<f64>,
    /// Yaw rate ω \[rad/s\].
    pub omega: Vec<f64>,
    /// Slip speed of wheel 1, |v_r1| \[m/s\].
    pub slip1: Vec<f64>,
    /// Slip speed of wheel 2, |v_r2| \[m/s\].
    pub slip2: Vec<f64>,
    /// Whether wheel 1 rolls at each sample (else it slides).
    pub rolling1: Vec<bool>,
    /// Whether wheel 2 rolls at each sample (else it slides).
    pub rolling2: Vec<bool>,
    /// Whether the regenerative brake is on at each sample.
    pub brake_on: Vec<bool>,
    /// Torque applied to wheel 1 \[N·m\] (the motor's, or the brake's while it is on).
    pub torque1: Vec<f64>,
    /// Torque applied to wheel 2 \[N·m\].
    pub torque2: Vec<f64>,
    /// Initial pose `[x, y, θ]` \[m, m, rad\].
    pub start: [f64; 3],
    /// Target point `(x, y)` \[m\], if the task ends at a point.
    pub target: Option<(f64, f64)>,
    /// Target line, if the task ends on a line.
    pub target_line: Option<LineTarget>,
    /// Optional friction estimate: adds panel (e).
    pub friction: Option<FrictionSeries>,
    /// Optional reference and tracking errors: the reference in panel (a), and panel (f).
    pub tracking: Option<TrackingSeries>,
}

impl FigureData {
    /// Sets `rolling1` and `rolling2` from per-sample contact modes.
    pub fn set_modes(&mut self, modes: &[Modes]) {
        self.rolling1 = modes.iter().map(|m| m[0] == Mode::Rolling).collect();
        self.rolling2 = modes.iter().map(|m| m[1] == Mode::Rolling).collect();
    }

    /// Checks the data: lengths, finiteness, monotone time. `path` only names the figure in errors.
    pub fn validate(&self, path: &Path) -> Result<(), ReportError> {
        let c = Check { path };
        c.time("t", &self.t)?;
        let n = self.t.len();
        for (name, v) in [
            ("x", &self.x),
            ("y", &self.y),
            ("theta", &self.theta),
            ("vx", &self.vx),
            ("omega", &self.omega),
            ("slip1", &self.slip1),
            ("slip2", &self.slip2),
            ("torque1", &self.torque1),
            ("torque2", &self.torque2),
        ] {
            c.series(name, v, n)?;
        }
        c.len("rolling1", &self.rolling1, n)?;
        c.len("rolling2", &self.rolling2, n)?;
        c.len("brake_on", &self.brake_on, n)?;
        c.finite("start", &self.start)?;
        if let Some((x, y)) = self.target {
            c.finite("target", &[x, y])?;
        }
        if let Some(l) = self.target_line {
            c.finite("target_line", &[l.point.0, l.point.1, l.heading])?;
        }
        if let Some(f) = &self.friction {
            c.time("friction.t", &f.t)?;
            let m = f.t.len();
            c.series("friction.mu_dynamic", &f.mu_dynamic, m)?;
            c.series("friction.mu_static_low", &f.mu_static_low, m)?;
            c.len("friction.mu_static_high", &f.mu_static_high, m)?;
            if let Some(i) = f.mu_static_high.iter().position(|v| v.is_nan()) {
                return Err(c.fail(format!(
                    "series `friction.mu_static_high` is NaN at sample {i} (use +inf for no bound)"
                )));
            }
            if let Some(s) = &f.mu_dynamic_sigma {
                c.series("friction.mu_dynamic_sigma", s, m)?;
            }
            let plant: Vec<f64> = f
                .plant_mu_dynamic
                .into_iter()
                .chain(f.plant_mu_static)
                .collect();
            c.finite("friction.plant", &plant)?;
        }
        if let Some(r) = &self.tracking {
            c.series("tracking.x", &r.x, n)?;
            c.series("tracking.y", &r.y, n)?;
            c.series("tracking.lateral_error", &r.lateral_error, n)?;
            c.series("tracking.heading_error", &r.heading_error, n)?;
            c.finite("tracking.band", &[r.band])?;
        }
        Ok(())
    }
}

/// Writes `figure.png` and `figure.svg` into `dir` (which must exist).
pub fn write_figure(dir: &Path, data: &FigureData) -> Result<(), ReportError> {
    write_figure_png(&dir.join("figure.png"), data)?;
    write_figure_svg(&dir.join("figure.svg"), data)
}

/// Writes the figure as a PNG to `path` (atomically, via `<stem>.tmp.png`).
pub fn write_figure_png(path: &Path, data: &FigureData) -> Result<(), ReportError> {
    data.validate(path)?;
    let lay = Layout::of(data);
    write_png(path, lay.size, |root| draw_figure(root, data, &lay))
}

/// Writes the figure as an SVG to `path` (atomically, via `name.tmp`).
pub fn write_figure_svg(path: &Path, data: &FigureData) -> Result<(), ReportError> {
    data.validate(path)?;
    ensure_fonts()?;
    let lay = Layout::of(data);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, lay.size).into_drawing_area();
        draw_figure(&root, data, &lay).map_err(plot_err(path))?;
        root.present().map_err(plot_err(path))?;
    }
    write_bytes(path, svg.as_bytes())
}

/// The pixel size `(width, height)` the figure of `data` is drawn at.
pub fn figure_size(data: &FigureData) -> (u32, u32) {
    Layout::of(data).size
}

/// Where the panels go.
struct Layout {
    /// Canvas size in pixels.
    size: (u32, u32),
    /// `Some(width)` of the path column when the path is to the left of the time panels, `None`
    /// when it is above them.
    side: Option<u32>,
    /// Height of the path row when it is above the time panels.
    path_height: u32,
    /// Number of time panels (3, or 4 with the friction panel).
    panels: u32,
}

/// Height of the title block.
const TITLE_H: u32 = 56;
/// Height of the subtitle line.
const SUBTITLE_H: u32 = 30;
/// Space for the y tick labels and description of every time panel (equal, so the time axes line
/// up).
const TIME_Y_LABELS: u32 = 118;
/// Space for the x tick labels and description.
const X_LABELS: u32 = 58;
/// Margin around each chart.
const MARGIN: u32 = 12;

impl Layout {
    fn of(d: &FigureData) -> Self {
        let panels = 3 + u32::from(d.friction.is_some()) + u32::from(d.tracking.is_some());
        let head = TITLE_H + if d.subtitle.is_some() { SUBTITLE_H } else { 0 };
        let (bx, by) = path_bounds(d);
        let aspect = (bx.1 - bx.0) / (by.1 - by.0);
        if aspect <= 1.6 {
            let panel_h = 330;
            Self {
                size: (1800, head + panels * panel_h),
                side: Some(760),
                path_height: 0,
                panels,
            }
        } else {
            // Wide path: a full-width row on top, as tall as the path needs (within limits).
            let plot_w = 1600.0 - f64::from(2 * MARGIN + 80);
            let want = plot_w / aspect + f64::from(2 * MARGIN + X_LABELS + 40);
            let path_height = want.clamp(320.0, 640.0) as u32;
            let panel_h = 300;
            Self {
                size: (1600, head + path_height + panels * panel_h),
                side: None,
                path_height,
                panels,
            }
        }
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    d: &FigureData,
    lay: &Layout,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (w, h) = root.dim_in_pixel();
    let (head, body) = root.split_vertically(TITLE_H);
    head.draw_text(
        &d.title,
        &bold(TITLE_SIZE).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        )),
        ((w / 2) as i32, (TITLE_H / 2) as i32 + 2),
    )?;
    let body = match &d.subtitle {
        Some(s) => {
            let (sub, body) = body.split_vertically(SUBTITLE_H);
            sub.draw_text(
                s,
                &text(SUBTITLE_SIZE)
                    .color(&pal::DARK)
                    .pos(plotters::style::text_anchor::Pos::new(
                        plotters::style::text_anchor::HPos::Center,
                        plotters::style::text_anchor::VPos::Center,
                    )),
                ((w / 2) as i32, (SUBTITLE_H / 2) as i32 - 2),
            )?;
            body
        }
        None => body,
    };
    let _ = h;
    let (path_area, time_area) = match lay.side {
        Some(left_w) => body.split_horizontally(left_w),
        None => body.split_vertically(lay.path_height),
    };
    draw_path(&path_area, d)?;
    let panels = time_area.split_evenly((lay.panels as usize, 1));
    let t_range = (d.t[0], d.t[d.t.len() - 1]);
    draw_velocities(&panels[0], d, t_range)?;
    draw_modes(&panels[1], d, t_range)?;
    draw_torques(&panels[2], d, t_range)?;
    if let (Some(f), Some(area)) = (&d.friction, panels.get(3)) {
        draw_friction(area, f, t_range)?;
    }
    if let (Some(r), Some(area)) = (&d.tracking, panels.last().filter(|_| panels.len() > 3)) {
        draw_tracking_errors(area, d, r, t_range)?;
    }
    Ok(())
}

/// Panel (f): the lateral and heading errors against the reference, and the band.
fn draw_tracking_errors<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    d: &FigureData,
    r: &TrackingSeries,
    t: (f64, f64),
) -> DrawResult<DB> {
    let band = vec![r.band; d.t.len()];
    let lateral: Vec<f64> = r.lateral_error.iter().map(|e| e.abs()).collect();
    let heading: Vec<f64> = r.heading_error.iter().map(|e| e.abs()).collect();
    let lines = [
        Line {
            label: "|lateral error| [m]",
            values: &lateral,
            color: pal::BLUE,
        },
        Line {
            label: "|heading error| [rad]",
            values: &heading,
            color: pal::GREEN,
        },
        Line {
            label: "band [m]",
            values: &band,
            color: pal::RED,
        },
    ];
    draw_lines(
        area,
        "(f) tracking error",
        "[m]; heading [rad]",
        &d.t,
        t,
        &lines,
        None,
    )
}

/// Data bounds of panel (a) before padding: the path, the start, the target and the point of the
/// target line nearest to the path's centre.
fn path_bounds(d: &FigureData) -> ((f64, f64), (f64, f64)) {
    let mut xs: Vec<f64> = d.x.clone();
    let mut ys: Vec<f64> = d.y.clone();
    xs.push(d.start[0]);
    ys.push(d.start[1]);
    if let Some((x, y)) = d.target {
        xs.push(x);
        ys.push(y);
    }
    if let Some(l) = d.target_line {
        let (cx, cy) = (
            xs.iter().sum::<f64>() / xs.len() as f64,
            ys.iter().sum::<f64>() / ys.len() as f64,
        );
        let (s, c) = l.heading.sin_cos();
        let along = (cx - l.point.0) * c + (cy - l.point.1) * s;
        xs.push(l.point.0 + along * c);
        ys.push(l.point.1 + along * s);
    }
    if let Some(r) = &d.tracking {
        xs.extend(&r.x);
        ys.extend(&r.y);
    }
    let bx = min_max(&xs).unwrap_or((-1.0, 1.0));
    let by = min_max(&ys).unwrap_or((-1.0, 1.0));
    let (bx, by) = (padded(bx.0, bx.1, 0.0), padded(by.0, by.1, 0.0));
    // Keep extreme aspect ratios drawable: at least 1/8 of the other span.
    let (sx, sy) = (bx.1 - bx.0, by.1 - by.0);
    let grow = |b: (f64, f64), s: f64, min: f64| {
        if s < min {
            let c = 0.5 * (b.0 + b.1);
            (c - 0.5 * min, c + 0.5 * min)
        } else {
            b
        }
    };
    (grow(bx, sx, sy / 8.0), grow(by, sy, sx / 8.0))
}

/// Axis ranges that show the data box `x × y` (padded) in a plotting area of `pw × ph` pixels at
/// the same metres per pixel on both axes.
pub(crate) fn equal_ranges(
    x: (f64, f64),
    y: (f64, f64),
    pw: f64,
    ph: f64,
) -> ((f64, f64), (f64, f64)) {
    let pad = 0.07 * (x.1 - x.0).max(y.1 - y.0);
    let (sx, sy) = (x.1 - x.0 + 2.0 * pad, y.1 - y.0 + 2.0 * pad);
    let scale = (sx / pw).max(sy / ph); // metres per pixel
    let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
    let (hx, hy) = (0.5 * scale * pw, 0.5 * scale * ph);
    ((cx - hx, cx + hx), (cy - hy, cy + hy))
}

/// The part of `line` inside the box, if any (Liang–Barsky clipping of the infinite line).
fn clip_line(l: &LineTarget, x: (f64, f64), y: (f64, f64)) -> Option<[(f64, f64); 2]> {
    let (s, c) = l.heading.sin_cos();
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (p, d, a, b) in [(l.point.0, c, x.0, x.1), (l.point.1, s, y.0, y.1)] {
        if d.abs() < 1e-12 {
            if p < a || p > b {
                return None;
            }
        } else {
            let (t0, t1) = ((a - p) / d, (b - p) / d);
            lo = lo.max(t0.min(t1));
            hi = hi.min(t0.max(t1));
        }
    }
    (lo < hi).then_some([
        (l.point.0 + lo * c, l.point.1 + lo * s),
        (l.point.0 + hi * c, l.point.1 + hi * s),
    ])
}

/// Indices of the samples closest after `t0 + k·dt`, k = 0, 1, ...
fn regular_samples(t: &[f64], dt: f64) -> Vec<usize> {
    let mut out = Vec::new();
    let mut next = t[0];
    for (i, &ti) in t.iter().enumerate() {
        if ti >= next - 1e-9 {
            out.push(i);
            while next <= ti + 1e-9 {
                next += dt;
            }
        }
    }
    out
}

/// The time between heading arrows: 0.5 s, longer for long runs (at most ~24 arrows).
fn arrow_interval(duration: f64) -> f64 {
    nice_step(duration / 24.0).max(0.5)
}

/// Runs `[i, j)` of consecutive samples where `flag` holds.
fn runs(flag: impl Fn(usize) -> bool, n: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for i in 0..n {
        match (flag(i), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push((s, i));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((s, n));
    }
    out
}

fn draw_path<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, d: &FigureData) -> DrawResult<DB> {
    let area = area.titled("(a) path in the plane", bold(CAPTION_SIZE))?;
    let (w, h) = area.dim_in_pixel();
    let y_labels = 80u32;
    let pw = f64::from(w.saturating_sub(2 * MARGIN + y_labels).max(10));
    let ph = f64::from(h.saturating_sub(2 * MARGIN + X_LABELS).max(10));
    let (bx, by) = path_bounds(d);
    let (xr, yr) = equal_ranges(bx, by, pw, ph);
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(y_labels)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?;
    house_mesh(
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .x_labels((pw / 70.0) as usize)
            .y_labels((ph / 70.0) as usize)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick),
        TICK_SIZE,
        AXIS_DESC_SIZE,
    )
    .draw()?;

    let n = d.t.len();
    let pts: Vec<(f64, f64)> = d.x.iter().copied().zip(d.y.iter().copied()).collect();

    // Stretches where a wheel slides, under the path.
    let sliding = runs(|i| !(d.rolling1[i] && d.rolling2[i]), n);
    let slide_style = pal::ORANGE.mix(0.55).stroke_width(9);
    for &(a, b) in &sliding {
        draw_line(&mut chart, &pts[a..(b + 1).min(n)], slide_style)?;
    }
    if !sliding.is_empty() {
        legend_entry(&mut chart, "a wheel sliding", legend_line(slide_style))?;
    }

    if let Some(l) = d.target_line {
        if let Some([p, q]) = clip_line(&l, xr, yr) {
            let style = pal::RED.stroke_width(2);
            chart.draw_series(DashedLineSeries::new(vec![p, q], 12, 7, style))?;
            legend_entry(&mut chart, l.label(), legend_line(style))?;
        }
    }

    if let Some(r) = &d.tracking {
        let style = pal::RED.stroke_width(2);
        let reference: Vec<(f64, f64)> = r.x.iter().copied().zip(r.y.iter().copied()).collect();
        chart.draw_series(DashedLineSeries::new(reference, 12, 7, style))?;
        legend_entry(&mut chart, "reference", legend_line(style))?;
    }
    let path_style = pal::BLUE.stroke_width(3);
    draw_line(&mut chart, &pts, path_style)?;
    legend_entry(&mut chart, "path", legend_line(path_style))?;

    // Heading arrows, about 30 px long.
    let dt = arrow_interval(d.t[n - 1] - d.t[0]);
    let len = 30.0 * (xr.1 - xr.0) / pw;
    let arrow_style = pal::DARK.stroke_width(2);
    let arrows: Vec<PathElement<(f64, f64)>> = regular_samples(&d.t, dt)
        .into_iter()
        .map(|i| arrow((d.x[i], d.y[i]), d.theta[i], len, arrow_style))
        .collect();
    chart.draw_series(arrows)?;
    legend_entry(
        &mut chart,
        format!("heading, every {} s", tick(&dt)),
        move |(x, y)| {
            PathElement::new(
                vec![
                    (x, y),
                    (x + 22, y),
                    (x + 15, y - 5),
                    (x + 22, y),
                    (x + 15, y + 5),
                ],
                arrow_style,
            )
        },
    )?;

    let start = (d.start[0], d.start[1]);
    chart.draw_series([Circle::new(start, 8, pal::GREEN.filled())])?;
    legend_entry(&mut chart, "start", |(x, y)| {
        Circle::new((x + 12, y), 7, pal::GREEN.filled())
    })?;
    let end = pts[n - 1];
    chart.draw_series([Circle::new(end, 7, BLACK.stroke_width(2))])?;
    legend_entry(&mut chart, "end", |(x, y)| {
        Circle::new((x + 12, y), 6, BLACK.stroke_width(2))
    })?;
    if let Some(p) = d.target {
        chart.draw_series([Cross::new(p, 9, pal::RED.stroke_width(3))])?;
        legend_entry(&mut chart, "target", |(x, y)| {
            Cross::new((x + 12, y), 7, pal::RED.stroke_width(3))
        })?;
    }

    let mut crowd = pts.clone();
    crowd.push(start);
    crowd.extend(d.target);
    draw_legend(&mut chart, legend_corner(crowd, xr, yr), 10, LEGEND_SIZE)?;
    Ok(())
}

/// An arrow of length `len` from `p` in direction `theta`, with a head of 40% of its length.
fn arrow(p: (f64, f64), theta: f64, len: f64, style: ShapeStyle) -> PathElement<(f64, f64)> {
    let tip = (p.0 + len * theta.cos(), p.1 + len * theta.sin());
    let head = 0.4 * len;
    let wing = |a: f64| (tip.0 - head * a.cos(), tip.1 - head * a.sin());
    let (l, r) = (wing(theta + 0.45), wing(theta - 0.45));
    PathElement::new(vec![p, tip, l, tip, r], style)
}

/// One line of a time panel.
struct Line<'a> {
    label: &'a str,
    values: &'a [f64],
    color: RGBColor,
}

/// Y range of a set of series, padded.
fn y_range(series: &[Line<'_>]) -> (f64, f64) {
    let (lo, hi) = min_max(series.iter().flat_map(|s| s.values.iter())).unwrap_or((-1.0, 1.0));
    padded(lo, hi, 0.08)
}

/// Width kept free to the right of every time panel for its legend.
const LEGEND_W: u32 = 172;

/// A time panel's chart: time on x, `Y` on y.
type TimeChart<'a, DB, Y> =
    ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>;

/// Builds a chart on `area` with the shared time axis, the space for the legend on the right and
/// the common styling.
fn time_chart<'a, DB: DrawingBackend, Y: AsRangedCoord>(
    area: &'a DrawingArea<DB, Shift>,
    caption: &str,
    t: (f64, f64),
    y: Y,
) -> Result<TimeChart<'a, DB, Y::CoordDescType>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .caption(caption, bold(CAPTION_SIZE))
        .margin(MARGIN)
        .margin_right(LEGEND_W)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(TIME_Y_LABELS)
        .build_cartesian_2d(t.0..t.1, y)
}

/// A legend symbol of a time panel.
enum Symbol {
    /// A solid line.
    Line(ShapeStyle),
    /// A dashed line.
    Dashed(ShapeStyle),
    /// A filled box.
    Box(ShapeStyle),
}

/// One entry of a time panel's legend.
struct Item {
    label: String,
    symbol: Symbol,
}

impl Item {
    fn new(label: impl Into<String>, symbol: Symbol) -> Self {
        Self {
            label: label.into(),
            symbol,
        }
    }
}

/// Draws the legend of a time panel in the space kept free to the right of its plotting area, so
/// that it never hides data. (The chart's own legend is clipped to the plotting area.)
fn time_legend<'a, DB: DrawingBackend + 'a, Y: Ranged>(
    area: &DrawingArea<DB, Shift>,
    chart: &TimeChart<'a, DB, Y>,
    items: &[Item],
) -> DrawResult<DB> {
    if items.is_empty() {
        return Ok(());
    }
    let plot = chart.plotting_area();
    let (px, py) = plot.get_base_pixel();
    let (ax, ay) = area.get_base_pixel();
    let x0 = px - ax + plot.dim_in_pixel().0 as i32 + 14;
    let y0 = py - ay;
    let style = text(LEGEND_SIZE);
    let row = 22;
    let pad = 7;
    let mut text_w = 0;
    for it in items {
        text_w = text_w.max(area.estimate_text_size(&it.label, &style)?.0 as i32);
    }
    let w = (pad + 24 + 8 + text_w + pad).min(LEGEND_W as i32 - 18);
    let h = 2 * pad + row * items.len() as i32 - 4;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        WHITE.filled(),
    ))?;
    area.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        RGBColor(190, 190, 190).stroke_width(1),
    ))?;
    for (k, it) in items.iter().enumerate() {
        let y = y0 + pad + row * k as i32 + 9;
        let x = x0 + pad;
        match it.symbol {
            Symbol::Line(s) => area.draw(&PathElement::new(vec![(x, y), (x + 24, y)], s))?,
            Symbol::Dashed(s) => {
                area.draw(&PathElement::new(vec![(x, y), (x + 9, y)], s))?;
                area.draw(&PathElement::new(vec![(x + 15, y), (x + 24, y)], s))?;
            }
            Symbol::Box(s) => area.draw(&Rectangle::new([(x, y - 7), (x + 24, y + 7)], s))?,
        }
        area.draw(&Text::new(
            it.label.clone(),
            (x + 32, y),
            style.pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Left,
                plotters::style::text_anchor::VPos::Center,
            )),
        ))?;
    }
    Ok(())
}

/// The mesh of a time panel: `t [s]` below, `y_desc` on the left, six value ticks.
fn draw_time_mesh<DB: DrawingBackend>(
    chart: &mut TimeChart<'_, DB, plotters::coord::types::RangedCoordf64>,
    area: &DrawingArea<DB, Shift>,
    y_desc: &str,
) -> DrawResult<DB> {
    house_mesh(
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(y_desc)
            .x_labels(x_label_count(area))
            .y_labels(6)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick),
        TICK_SIZE,
        AXIS_DESC_SIZE,
    )
    .draw()
}

fn x_label_count<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> usize {
    (area.dim_in_pixel().0.saturating_sub(LEGEND_W) / 75).max(4) as usize
}

fn draw_lines<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    y_desc: &str,
    t: &[f64],
    t_range: (f64, f64),
    lines: &[Line<'_>],
    brake: Option<&[bool]>,
) -> DrawResult<DB> {
    let yr = y_range(lines);
    let mut chart = time_chart(area, caption, t_range, yr.0..yr.1)?;
    draw_time_mesh(&mut chart, area, y_desc)?;
    let mut items = Vec::new();
    if let Some(on) = brake {
        let n = t.len();
        let fill = pal::GREY.mix(0.18).filled();
        let spans = runs(|i| on[i], n);
        let rects: Vec<Rectangle<(f64, f64)>> = spans
            .iter()
            .map(|&(a, b)| Rectangle::new([(t[a], yr.0), (t[b.min(n - 1)], yr.1)], fill))
            .collect();
        if !rects.is_empty() {
            chart.draw_series(rects)?;
            items.push(Item::new("brake on", Symbol::Box(fill)));
        }
    }
    if yr.0 < 0.0 && yr.1 > 0.0 {
        chart.draw_series(LineSeries::new(
            [(t_range.0, 0.0), (t_range.1, 0.0)],
            BLACK.mix(0.35).stroke_width(1),
        ))?;
    }
    for l in lines {
        let style = l.color.stroke_width(2);
        let pts: Vec<(f64, f64)> = t.iter().copied().zip(l.values.iter().copied()).collect();
        draw_line(&mut chart, &pts, style)?;
        items.push(Item::new(l.label, Symbol::Line(style)));
    }
    time_legend(area, &chart, &items)
}

fn draw_velocities<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    d: &FigureData,
    t: (f64, f64),
) -> DrawResult<DB> {
    let lines = [
        Line {
            label: "vx [m/s]",
            values: &d.vx,
            color: pal::BLUE,
        },
        Line {
            label: "ω [rad/s]",
            values: &d.omega,
            color: pal::GREEN,
        },
        Line {
            label: "|v_r1| [m/s]",
            values: &d.slip1,
            color: pal::ORANGE,
        },
        Line {
            label: "|v_r2| [m/s]",
            values: &d.slip2,
            color: pal::RED,
        },
    ];
    draw_lines(
        area,
        "(b) velocities and wheel slip",
        "[m/s]; ω [rad/s]",
        &d.t,
        t,
        &lines,
        None,
    )
}

fn draw_torques<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    d: &FigureData,
    t: (f64, f64),
) -> DrawResult<DB> {
    let lines = [
        Line {
            label: "u1 (wheel 1)",
            values: &d.torque1,
            color: pal::BLUE,
        },
        Line {
            label: "u2 (wheel 2)",
            values: &d.torque2,
            color: pal::RED,
        },
    ];
    draw_lines(
        area,
        "(d) applied torques",
        "torque [N·m]",
        &d.t,
        t,
        &lines,
        Some(&d.brake_on),
    )
}

/// Step trace `(t_i, v_i), (t_{i+1}, v_i), ...` of per-sample values held until the next sample.
fn step_points<V: Copy>(t: &[f64], v: impl Fn(usize) -> V) -> Vec<(f64, V)> {
    let n = t.len();
    let mut out = Vec::with_capacity(2 * n);
    for i in 0..n {
        out.push((t[i], v(i)));
        if i + 1 < n {
            out.push((t[i + 1], v(i)));
        }
    }
    out
}

fn draw_modes<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    d: &FigureData,
    t: (f64, f64),
) -> DrawResult<DB> {
    // Three lanes in tenths: low level = sliding / off, high level = rolling / on.
    const HIGH: i32 = 6;
    let lanes: [(&str, &[bool], i32, RGBColor); 3] = [
        ("wheel 1", &d.rolling1, 20, pal::BLUE),
        ("wheel 2", &d.rolling2, 10, pal::RED),
        ("brake", &d.brake_on, 0, pal::GREY),
    ];
    let keys = vec![0, HIGH, 10, 10 + HIGH, 20, 20 + HIGH];
    let mut chart = time_chart(
        area,
        "(c) contact modes and brake",
        t,
        (-3..30).with_key_points(keys),
    )?;
    house_mesh(
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .x_labels(x_label_count(area))
            .x_label_formatter(&tick)
            .y_label_formatter(&|v: &i32| {
                match v {
                    26 => "w1 rolling",
                    20 => "w1 sliding",
                    16 => "w2 rolling",
                    10 => "w2 sliding",
                    6 => "brake on",
                    0 => "brake off",
                    _ => "",
                }
                .to_string()
            }),
        TICK_SIZE,
        AXIS_DESC_SIZE,
    )
    .disable_y_mesh()
    .draw()?;
    let mut items = Vec::new();
    for (name, flags, base, color) in lanes {
        let pts = step_points(&d.t, |i| base + if flags[i] { HIGH } else { 0 });
        let style = color.stroke_width(2);
        chart.draw_series(
            AreaSeries::new(pts.clone(), base, color.mix(0.2)).border_style(TRANSPARENT),
        )?;
        draw_line(&mut chart, &pts, style)?;
        items.push(Item::new(name, Symbol::Line(style)));
    }
    time_legend(area, &chart, &items)
}

fn draw_friction<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    f: &FrictionSeries,
    t: (f64, f64),
) -> DrawResult<DB> {
    let sigma = |i: usize| f.mu_dynamic_sigma.as_ref().map_or(0.0, |s| s[i].abs());
    let mut finite: Vec<f64> = Vec::new();
    for i in 0..f.t.len() {
        finite.extend([
            f.mu_dynamic[i] - sigma(i),
            f.mu_dynamic[i] + sigma(i),
            f.mu_static_low[i],
        ]);
        if f.mu_static_high[i].is_finite() {
            finite.push(f.mu_static_high[i]);
        }
    }
    finite.extend(f.plant_mu_dynamic);
    finite.extend(f.plant_mu_static);
    let (lo, hi) = min_max(&finite).unwrap_or((0.0, 1.0));
    let yr = padded(lo.min(0.0), hi, 0.1);
    let clip = |v: f64| v.clamp(yr.0, yr.1);
    // The estimate is held from its last sample to the end of the run.
    let mut ft = f.t.clone();
    let held = t.1 > ft[ft.len() - 1];
    if held {
        ft.push(t.1);
    }
    let at = |v: &[f64], i: usize| v[i.min(v.len() - 1)];
    let mut chart = time_chart(area, "(e) friction estimate", t, yr.0..yr.1)?;
    draw_time_mesh(&mut chart, area, "friction coefficient")?;

    let band = |low: &dyn Fn(usize) -> f64, high: &dyn Fn(usize) -> f64| {
        let mut poly = step_points(&ft, |i| clip(high(i)));
        let mut lower = step_points(&ft, |i| clip(low(i)));
        lower.reverse();
        poly.extend(lower);
        poly
    };
    let s_fill = pal::ORANGE.mix(0.28).filled();
    chart.draw_series([Polygon::new(
        band(&|i| at(&f.mu_static_low, i), &|i| at(&f.mu_static_high, i)),
        s_fill,
    )])?;
    let mut items = vec![Item::new("μ_s bounds", Symbol::Box(s_fill))];
    if f.mu_dynamic_sigma.is_some() {
        let d_fill = pal::BLUE.mix(0.22).filled();
        let s = |i: usize| sigma(i.min(f.t.len() - 1));
        chart.draw_series([Polygon::new(
            band(&|i| at(&f.mu_dynamic, i) - s(i), &|i| {
                at(&f.mu_dynamic, i) + s(i)
            }),
            d_fill,
        )])?;
        items.push(Item::new("μ_d ± σ", Symbol::Box(d_fill)));
    }
    let d_style = pal::BLUE.stroke_width(2);
    draw_line(
        &mut chart,
        &step_points(&ft, |i| at(&f.mu_dynamic, i)),
        d_style,
    )?;
    items.push(Item::new("μ_d estimate", Symbol::Line(d_style)));
    for (value, label, color) in [
        (f.plant_mu_dynamic, "plant μ_d", pal::BLUE),
        (f.plant_mu_static, "plant μ_s", pal::ORANGE),
    ] {
        if let Some(v) = value {
            let style = color.stroke_width(2);
            chart.draw_series(DashedLineSeries::new(
                vec![(t.0, v), (t.1, v)],
                10,
                6,
                style,
            ))?;
            items.push(Item::new(label, Symbol::Dashed(style)));
        }
    }
    time_legend(area, &chart, &items)
}

/// The default file names [`write_figure`] writes inside its folder.
pub fn figure_paths(dir: &Path) -> [PathBuf; 2] {
    [dir.join("figure.png"), dir.join("figure.svg")]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equal_ranges_have_equal_scale() {
        let (x, y) = equal_ranges((0.0, 4.0), (-1.0, 1.0), 700.0, 500.0);
        let (mx, my) = ((x.1 - x.0) / 700.0, (y.1 - y.0) / 500.0);
        assert!((mx - my).abs() < 1e-12 * mx);
        assert!(x.0 < 0.0 && x.1 > 4.0 && y.0 < -1.0 && y.1 > 1.0);
    }

    #[test]
    fn clipping_a_horizontal_line() {
        let l = LineTarget::horizontal(0.5);
        let [p, q] = clip_line(&l, (-1.0, 3.0), (0.0, 1.0)).unwrap();
        assert_eq!((p, q), ((-1.0, 0.5), (3.0, 0.5)));
        assert!(clip_line(&l, (-1.0, 3.0), (1.0, 2.0)).is_none());
        let v = LineTarget::vertical(2.0);
        let [p, q] = clip_line(&v, (0.0, 3.0), (0.0, 1.0)).unwrap();
        assert!((p.0 - 2.0).abs() < 1e-12 && (q.0 - 2.0).abs() < 1e-12);
    }

    #[test]
    fn regular_samples_and_runs() {
        let t: Vec<f64> = (0..=20).map(|i| i as f64 * 0.1).collect();
        assert_eq!(regular_samples(&t, 0.5), vec![0, 5, 10, 15, 20]);
        assert_eq!(arrow_interval(8.0), 0.5);
        assert_eq!(arrow_interval(100.0), 5.0);
        let f = [true, true, false, true];
        assert_eq!(runs(|i| f[i], 4), vec![(0, 2), (3, 4)]);
    }
}
