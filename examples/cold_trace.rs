//! Per-iteration trace of a zoo case's open-loop cold scheme (diagnostics of the cold blow-ups).
//!
//! ```sh
//! cargo run --release --example cold_trace -- burger-icy-point
//! ```
use slipmpc::jobs::zoo::{cases, load_robots};
use slipmpc::jobs::{ocp_config, planner_settings};
use slipmpc::mpc::Planner;
use slipmpc::solver::{IterationRecord, Observer};

struct Trace(Vec<IterationRecord>);
impl Observer for Trace {
    fn iteration(&mut self, it: &IterationRecord) {
        self.0.push(*it);
    }
}

fn main() {
    let robots = load_robots(std::path::Path::new("scenarios/robots")).unwrap();
    let filt: Vec<String> = std::env::args().skip(1).collect();
    let verbose = std::env::var("TRACE").is_ok();
    for case in cases(&robots) {
        if !filt.iter().any(|f| case.name().contains(f.as_str())) {
            continue;
        }
        let mut s = case.scenario.clone();
        let var = std::env::var("VAR").unwrap_or_default();
        for kv in var.split(',').filter(|v| !v.is_empty()) {
            let (k, v) = kv.split_once('=').unwrap();
            let v: f64 = v.parse().unwrap();
            match k {
                "umax_grip" => {
                    let p = &s.robot;
                    let grip = p.mu_dynamic
                        * (p.body_mass / 2.0 + p.wheel_mass)
                        * p.gravity
                        * p.wheel_radius;
                    s.robot.torque_limit = v * grip;
                }
                "kb" => s.robot.brake_gain *= v,
                _ => {}
            }
        }
        if let Ok(spec) = std::env::var("FROM") {
            // FROM=dir:k  the plant's state at step k of a recorded run (trajectory.csv)
            let (dir, k) = spec.split_once(':').unwrap();
            let k: usize = k.parse().unwrap();
            let h = s.task.horizon / s.task.intervals as f64;
            let t = k as f64 * h;
            let text =
                std::fs::read_to_string(format!("{dir}/{}/trajectory.csv", case.name())).unwrap();
            let mut best = (f64::INFINITY, [0.0; 8]);
            for line in text.lines().skip(1) {
                let v: Vec<&str> = line.split(',').collect();
                let tt: f64 = v[0].parse().unwrap();
                if (tt - t).abs() < best.0 {
                    let mut z = [0.0; 8];
                    for i in 0..8 {
                        z[i] = v[1 + i].parse().unwrap();
                    }
                    best = ((tt - t).abs(), z);
                }
            }
            println!("state at t = {t:.4} (dt {:.1e}): {:?}", best.0, best.1);
            s.task.initial_state = best.1;
            s.task.horizon -= t;
            s.task.intervals -= k;
        }
        let s = &s;
        let mut settings = planner_settings(s);
        for kv in var.split(',').filter(|v| !v.is_empty()) {
            let (k, v) = kv.split_once('=').unwrap();
            let v: f64 = v.parse().unwrap();
            match k {
                "blend" => settings.brake_model = slipmpc::mpc::BrakeModel::Blend,
                "hard_its" => settings.scheme.hard.max_iterations = v as usize,
                "warm_mu" => settings.scheme.warm_mu = v,
                "pen_tol" => {
                    settings.scheme.penalty = slipmpc::solver::Settings {
                        max_iterations: 200,
                        ..slipmpc::solver::Settings::loose(v)
                    }
                }
                "last_its" => settings.scheme.last_stage_max_iterations = v as usize,
                _ => {}
            }
        }
        let mut planner = Planner::new(ocp_config(s), &settings).unwrap();
        let mut tr = Trace(Vec::new());
        let homotopy: Vec<f64> = std::env::var("HOMOTOPY")
            .unwrap_or_default()
            .split(',')
            .filter(|v| !v.is_empty())
            .map(|v| v.parse().unwrap())
            .collect();
        let mut plan;
        if homotopy.is_empty() {
            plan = planner.solve_scheme(&settings.scheme, &mut tr).unwrap();
        } else {
            let real = s.robot;
            let mut soft = real;
            soft.brake_gain = real.brake_gain * homotopy[0];
            planner.transcription_mut().set_params(soft);
            plan = planner.solve_scheme(&settings.scheme, &mut tr).unwrap();
            let mut its = plan.result.iterations;
            println!(
                "  soft x{} {:?} its {} J {:.6}",
                homotopy[0],
                plan.status(),
                plan.result.iterations,
                plan.objective
            );
            let mu: f64 = std::env::var("HMU")
                .ok()
                .map(|v| v.parse().unwrap())
                .unwrap_or(1e-4);
            let mut warm = settings.clone();
            warm.warm.mu_init = mu;
            if let Ok(v) = std::env::var("HITS") {
                warm.warm.max_iterations = v.parse().unwrap();
            }
            let mut fprev = homotopy[0];
            let lift = std::env::var("LIFT").is_ok();
            for &f in homotopy[1..].iter().chain(std::iter::once(&1.0)) {
                if lift {
                    let per = plan.x.len() / plan.intervals;
                    for j in 0..plan.intervals {
                        let a = &mut plan.x[j * per];
                        *a = 1.0 - (1.0 - *a) * fprev / f;
                    }
                    // the duals stay (same sizes)
                }
                fprev = f;
                let mut p = real;
                p.brake_gain = real.brake_gain * f;
                planner.transcription_mut().set_params(p);
                let start = plan.shifted(plan.intervals);
                plan = if std::env::var("LAST").is_ok() {
                    planner
                        .solve_scheme_from(&settings.scheme, &start.x, &[], &mut tr)
                        .unwrap()
                } else {
                    planner.solve_warm_start(&start, &warm, &mut tr).unwrap()
                };
                its += plan.result.iterations;
                println!(
                    "  x{} {:?} its {} J {:.6}",
                    f,
                    plan.status(),
                    plan.result.iterations,
                    plan.objective
                );
            }
            plan.result.iterations = its;
        }
        if std::env::var("DUMP").is_ok() {
            let t = planner.transcription_mut();
            let m = t.num_constraints();
            let mut c = vec![0.0; m];
            t.constraints(&plan.x, &mut c);
            let (zs, us) = t.unpack(&plan.x);
            let per = m / zs.len().saturating_sub(1).max(1);
            let ws = s.robot.brake_saturation_speed();
            for j in 0..us.len() {
                let row = &c[j * per..(j + 1) * per];
                let worst = row.iter().enumerate().fold((0, 0.0f64), |a, (i, v)| {
                    if v.abs() > a.1 {
                        (i, v.abs())
                    } else {
                        a
                    }
                });
                println!("j {:3} a {:.6} u [{:8.4} {:8.4}] w [{:7.3} {:7.3}] -> [{:7.3} {:7.3}] wsat {:.2} worst row {} {:.2e}", j, us[j][0], us[j][1], us[j][2], zs[j][6], zs[j][7], zs[j+1][6], zs[j+1][7], ws, worst.0, worst.1);
            }
        }
        println!(
            "{} {:?} its {} J {:.6}",
            case.name(),
            plan.status(),
            plan.result.iterations,
            plan.objective
        );
        for st in &plan.result.stages {
            println!(
                "  {:?} {:?} its {}",
                st.label, st.info.status, st.info.iterations
            );
        }
        if verbose {
            for it in &tr.0 {
                println!(
                    "{:4} f {:12.5e} pr {:9.2e} du {:9.2e} mu {:8.1e} reg {:8.1e} a {:8.1e}",
                    it.iteration,
                    it.objective,
                    it.primal_infeasibility,
                    it.dual_infeasibility,
                    it.mu,
                    it.regularization,
                    it.step
                );
            }
        }
    }
}
