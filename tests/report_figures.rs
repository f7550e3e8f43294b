//! Figures from synthetic but realistic records: files exist, have the expected size, are not blank,
//! leave no temporary behind; bad data is an error, not a panic.
//!
//! The images are left under `$TMPDIR/slipmpc-report-tests/` for a look.

mod common;

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use slipmpc::report::{
    figure::figure_size, write_compare_plot, write_figure, write_figure_png, write_figure_svg,
    write_sweep_plot, CompareData, FigureData, FrictionSeries, LineTarget, MethodSeries,
    ReportError, SweepPlotData, SweepPoint,
};

fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join("slipmpc-report-tests").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let w = u32::from_be_bytes([b[16], b[17], b[18], b[19]]);
    let h = u32::from_be_bytes([b[20], b[21], b[22], b[23]]);
    (w, h)
}

fn assert_no_tmp(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "temporary file {name} left behind");
    }
}

/// Brake PWM of the synthetic MPC: interval length and the relaxed α of each interval.
const H: f64 = 0.1;
fn alpha(t: f64) -> f64 {
    match t {
        t if t < 0.3 => 0.5,
        t if t < 2.0 => 1.0,
        t if t < 3.5 => 0.6,
        t if t < 6.0 => 1.0,
        _ => 0.35,
    }
}

/// Fills the sampled kinematics, modes and torques from a position function of time.
fn synthetic(
    title: &str,
    t_end: f64,
    pos: impl Fn(f64) -> (f64, f64),
    slide_until: [f64; 2],
) -> FigureData {
    let dt = 0.005;
    let n = (t_end / dt).round() as usize + 1;
    let mut d = FigureData {
        title: title.to_string(),
        ..Default::default()
    };
    let mut prev_theta: Option<f64> = None;
    for i in 0..n {
        let t = i as f64 * dt;
        let (x, y) = pos(t);
        let e = 1e-4;
        let (xa, ya) = pos((t - e).max(0.0));
        let (xb, yb) = pos(t + e);
        let (dx, dy) = ((xb - xa) / (2.0 * e), (yb - ya) / (2.0 * e));
        let speed = (dx * dx + dy * dy).sqrt();
        let mut theta = if speed > 1e-6 {
            dy.atan2(dx)
        } else {
            prev_theta.unwrap_or(1.0)
        };
        if let Some(p) = prev_theta {
            // Unwrap.
            while theta - p > PI {
                theta -= 2.0 * PI;
            }
            while theta - p < -PI {
                theta += 2.0 * PI;
            }
        }
        let omega = prev_theta.map_or(0.0, |p| (theta - p) / dt);
        prev_theta = Some(theta);
        let slip = |until: f64, v0: f64| {
            if t < until {
                v0 * (1.0 - t / until)
            } else {
                0.0
            }
        };
        let k = (t / H).floor();
        let a = alpha(t);
        let brake = t < t_end - 1e-9 && (t - k * H) >= a * H;
        let u1 = 6.0 * (-0.6 * t).exp() * (1.3 * t).cos() + 0.4;
        let u2 = 5.0 * (-0.5 * t).exp() * (0.9 * t + 0.5).sin() - 0.2;
        d.t.push(t);
        d.x.push(x);
        d.y.push(y);
        d.theta.push(theta);
        d.vx.push(speed);
        d.omega.push(omega);
        d.slip1.push(slip(slide_until[0], 0.45));
        d.slip2.push(slip(slide_until[1], 0.5));
        d.rolling1.push(t >= slide_until[0]);
        d.rolling2.push(t >= slide_until[1]);
        d.brake_on.push(brake);
        // The brake's torque opposes the wheel speed (taken as ∝ vx here).
        d.torque1.push(if brake { -1.5 * speed } else { u1 });
        d.torque2.push(if brake { -1.5 * speed } else { u2 });
    }
    d
}

/// Task 1 of the paper: from (0, 4), heading 1 rad, to the origin in 8 s; both wheels slide for
/// about 0.2 s.
fn point_task() -> FigureData {
    let p0 = (0.0, 4.0);
    let p1 = (p0.0 + 1.5 * 1f64.cos(), p0.1 + 1.5 * 1f64.sin());
    let p2 = (3.0, -1.0);
    let p3 = (0.0, 0.0);
    let bez = move |t: f64| {
        let s = (t / 8.0).clamp(0.0, 1.0);
        let s = s * s * (3.0 - 2.0 * s); // smooth start and stop
        let b = |a: f64, b: f64, c: f64, d: f64| {
            (1.0 - s).powi(3) * a
                + 3.0 * (1.0 - s).powi(2) * s * b
                + 3.0 * (1.0 - s) * s * s * c
                + s.powi(3) * d
        };
        (b(p0.0, p1.0, p2.0, p3.0), b(p0.1, p1.1, p2.1, p3.1))
    };
    let mut d = synthetic("paper-point", 8.0, bez, [0.2, 0.22]);
    d.start = [0.0, 4.0, 1.0];
    d.target = Some((0.0, 0.0));
    d.subtitle = Some("final error 0.0037 · wheels roll from 0.20 s / 0.22 s · PWM brake".into());
    d
}

/// Task 2 of the paper: from (0, 1), heading 1 rad, to the line y = 0 at vx = 1.
fn line_task() -> FigureData {
    let pos = |t: f64| {
        let x = t - (1.0 - (-2.0 * t).exp()) / 2.0 + 0.6 * (1.0 - (-t).exp());
        let y = (1.0 + 3.0 * t) * (-1.5 * t).exp();
        (x, y)
    };
    let mut d = synthetic("paper-line", 8.0, pos, [0.15, 0.3]);
    d.start = [0.0, 1.0, 1.0];
    d.target_line = Some(LineTarget::horizontal(0.0));
    d
}

fn friction() -> FrictionSeries {
    let t: Vec<f64> = (0..=80).map(|k| k as f64 * 0.1).collect();
    let mu_dynamic = t.iter().map(|&t| 0.48 + 0.12 * (-4.0 * t).exp()).collect();
    let sigma = t.iter().map(|&t| 0.005 + 0.08 * (-3.0 * t).exp()).collect();
    let low = t
        .iter()
        .map(|&t| if t < 0.3 { 0.0 } else { 0.52 })
        .collect();
    let high = t
        .iter()
        .map(|&t| {
            if t < 0.2 {
                f64::INFINITY
            } else {
                0.62 - 0.04 * (1.0 - (-t).exp())
            }
        })
        .collect();
    FrictionSeries {
        t,
        mu_dynamic,
        mu_dynamic_sigma: Some(sigma),
        mu_static_low: low,
        mu_static_high: high,
        plant_mu_dynamic: Some(0.48),
        plant_mu_static: Some(0.56),
    }
}

fn check_figure(dir: &Path, d: &FigureData) {
    write_figure(dir, d).unwrap();
    let png = dir.join("figure.png");
    let svg = dir.join("figure.svg");
    assert_eq!(png_size(&png), figure_size(d));
    let png_len = std::fs::metadata(&png).unwrap().len();
    assert!(png_len > 30_000, "PNG suspiciously small: {png_len} bytes");
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.starts_with("<svg"), "not an SVG");
    assert!(svg_text.contains(&d.title), "SVG lacks the title");
    assert!(svg_text.contains("(d) applied torques"));
    assert_no_tmp(dir);
}

#[test]
fn point_task_figure() {
    let dir = out_dir("point");
    let d = point_task();
    check_figure(&dir, &d);
    // Square-ish path: the path panel sits beside the time panels.
    assert_eq!(figure_size(&d).0, 1800);
}

#[test]
fn line_task_figure_with_friction_panel() {
    let dir = out_dir("line");
    let mut d = line_task();
    let plain = figure_size(&d);
    d.friction = Some(friction());
    check_figure(&dir, &d);
    assert!(
        figure_size(&d).1 > plain.1,
        "the friction panel adds height"
    );
    assert!(std::fs::read_to_string(dir.join("figure.svg"))
        .unwrap()
        .contains("(e) friction estimate"));
}

#[test]
fn friction_panel_on_point_task() {
    let dir = out_dir("point-friction");
    let mut d = point_task();
    d.title = "mismatch-adaptive".into();
    d.subtitle = None;
    d.friction = Some(friction());
    check_figure(&dir, &d);
}

#[test]
fn title_with_markup_characters_is_escaped_in_svg() {
    let dir = out_dir("escape");
    let mut d = point_task();
    d.title = "a<b & c".into();
    write_figure_svg(&dir.join("figure.svg"), &d).unwrap();
    let svg = std::fs::read_to_string(dir.join("figure.svg")).unwrap();
    assert!(svg.contains("a&lt;b &amp; c"));
}

fn expect_invalid(d: &FigureData, what: &str) {
    let dir = out_dir(&format!("bad-{what}"));
    let png = dir.join("figure.png");
    match write_figure_png(&png, d) {
        Err(ReportError::InvalidData { path, reason }) => {
            assert_eq!(path, png);
            assert!(!reason.is_empty());
        }
        other => panic!("{what}: expected InvalidData, got {other:?}"),
    }
    assert!(write_figure_svg(&dir.join("figure.svg"), d).is_err());
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "{what}: files written"
    );
}

#[test]
fn bad_figure_data_is_an_error() {
    let mut d = point_task();
    d.x[10] = f64::NAN;
    expect_invalid(&d, "nan");

    let mut d = point_task();
    d.torque2[3] = f64::INFINITY;
    expect_invalid(&d, "inf");

    expect_invalid(&FigureData::default(), "empty");

    let mut d = point_task();
    d.rolling1.pop();
    expect_invalid(&d, "length");

    let mut d = point_task();
    d.t.swap(5, 6);
    expect_invalid(&d, "time-order");

    let mut d = point_task();
    d.start[2] = f64::NAN;
    expect_invalid(&d, "start");

    let mut d = point_task();
    let mut f = friction();
    f.mu_static_high[4] = f64::NAN;
    d.friction = Some(f);
    expect_invalid(&d, "friction-nan");

    let mut d = point_task();
    let mut f = friction();
    f.mu_dynamic.clear();
    d.friction = Some(f);
    expect_invalid(&d, "friction-empty");
}

#[test]
fn degenerate_but_valid_data_draws() {
    // A robot that never moves: flat series, a zero-size path.
    let dir = out_dir("still");
    let n = 50;
    let d = FigureData {
        title: "standing still".into(),
        t: (0..n).map(|i| i as f64 * 0.1).collect(),
        x: vec![1.0; n],
        y: vec![2.0; n],
        theta: vec![0.5; n],
        vx: vec![0.0; n],
        omega: vec![0.0; n],
        slip1: vec![0.0; n],
        slip2: vec![0.0; n],
        rolling1: vec![true; n],
        rolling2: vec![true; n],
        brake_on: vec![false; n],
        torque1: vec![0.0; n],
        torque2: vec![0.0; n],
        start: [1.0, 2.0, 0.5],
        ..Default::default()
    };
    write_figure(&dir, &d).unwrap();
    assert_eq!(png_size(&dir.join("figure.png")), figure_size(&d));
}

#[test]
fn figure_into_missing_folder_fails_cleanly() {
    let dir = out_dir("missing");
    let png = dir.join("no-such-folder").join("figure.png");
    let err = write_figure_png(&png, &point_task()).unwrap_err();
    assert!(err.to_string().contains("no-such-folder"), "{err}");
    assert_no_tmp(&dir);
}

/// A 200-run sweep: plant μ_d in [0.4, 0.8] against the model's 0.6; a few failures.
fn sweep() -> SweepPlotData {
    let mut rng = common::Rng(12345);
    let mut rand = move || rng.next();
    let points = (0..200)
        .map(|i| {
            let mismatch = 0.4 * rand() - 0.2;
            let base = 0.004 * (1.0 + 8.0 * mismatch.abs()) * (2.0 * rand() - 1.0).exp();
            let fail = i % 67 == 5;
            let final_error = if fail { 0.05 + rand() } else { base };
            SweepPoint {
                mismatch,
                final_error: if i == 7 { 0.0 } else { final_error },
                success: final_error <= 0.02,
            }
        })
        .collect();
    SweepPlotData {
        title: "task 1, plant friction sweep".into(),
        points,
        tolerance: Some(0.02),
    }
}

#[test]
fn sweep_plot() {
    let dir = out_dir("sweep");
    let png = dir.join("sweep.png");
    write_sweep_plot(&png, &sweep()).unwrap();
    assert_eq!(png_size(&png), slipmpc::report::sweep_plot::SWEEP_SIZE);
    assert!(std::fs::metadata(&png).unwrap().len() > 15_000);
    assert_no_tmp(&dir);

    let mut bad = sweep();
    bad.points[3].final_error = f64::NAN;
    assert!(matches!(
        write_sweep_plot(&dir.join("bad.png"), &bad),
        Err(ReportError::InvalidData { .. })
    ));
    let empty = SweepPlotData::default();
    assert!(write_sweep_plot(&dir.join("empty.png"), &empty).is_err());
    let mut neg = sweep();
    neg.points[0].final_error = -1.0;
    assert!(write_sweep_plot(&dir.join("neg.png"), &neg).is_err());
    assert!(!dir.join("bad.png").exists() && !dir.join("empty.png").exists());
}

fn compare() -> CompareData {
    let ns = [4usize, 6, 8, 10, 12, 14];
    let series = |name: &str, ns: &[usize], ms: &dyn Fn(f64) -> f64, gap: &dyn Fn(f64) -> f64| {
        MethodSeries {
            name: name.into(),
            n: ns.to_vec(),
            wall_ms: ns.iter().map(|&n| ms(n as f64)).collect(),
            gap: ns.iter().map(|&n| gap(n as f64)).collect(),
        }
    };
    CompareData {
        title: "paper-point: embedding against combinatorial search".into(),
        methods: vec![
            series("embedded (relaxed)", &ns, &|n| 3.0 * n, &|n| -2.0 / n),
            series("embedded + SUR + re-solve", &ns, &|n| 7.0 * n, &|n| 1.5 / n),
            series("branch and bound", &ns, &|n| 4.0 * 1.6f64.powf(n), &|_| 0.0),
            series("enumeration", &ns[..5], &|n| 2.5 * 2f64.powf(n), &|_| 0.0),
        ],
    }
}

#[test]
fn compare_plot() {
    let dir = out_dir("compare");
    let png = dir.join("compare.png");
    write_compare_plot(&png, &compare()).unwrap();
    assert_eq!(png_size(&png), slipmpc::report::compare_plot::COMPARE_SIZE);
    assert!(std::fs::metadata(&png).unwrap().len() > 15_000);
    assert_no_tmp(&dir);

    let mut bad = compare();
    bad.methods[1].gap[2] = f64::NAN;
    assert!(write_compare_plot(&dir.join("bad.png"), &bad).is_err());
    let mut bad = compare();
    bad.methods[0].wall_ms.pop();
    assert!(write_compare_plot(&dir.join("bad.png"), &bad).is_err());
    assert!(write_compare_plot(&dir.join("bad.png"), &CompareData::default()).is_err());
    assert!(!dir.join("bad.png").exists());
}
