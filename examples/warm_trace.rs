//! A recorded closed loop's warm step k: the cold plan from the plant's state at step k − 1,
//! shifted, then the warm hard solve from the state at step k (diagnostics of failed warm steps).
//!
//! ```sh
//! cargo run --release --example warm_trace -- /tmp/zoo waffle-wet-point 1 [max_iterations]
//! ```
use slipmpc::jobs::zoo::{cases, load_robots};
use slipmpc::jobs::{ocp_config, planner_settings};
use slipmpc::mpc::Planner;
use slipmpc::solver::Silent;

fn state_at(dir: &str, case: &str, t: f64) -> [f64; 8] {
    let text = std::fs::read_to_string(format!("{dir}/{case}/trajectory.csv")).unwrap();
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
    best.1
}

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let (dir, name, k) = (&a[0], &a[1], a[2].parse::<usize>().unwrap());
    let its: usize = a.get(3).map(|v| v.parse().unwrap()).unwrap_or(100);
    let robots = load_robots(std::path::Path::new("scenarios/robots")).unwrap();
    let case = cases(&robots)
        .into_iter()
        .find(|c| c.name().contains(name.as_str()))
        .unwrap();
    let s = case.scenario.clone();
    let h = s.task.horizon / s.task.intervals as f64;
    let mut settings = planner_settings(&s);
    settings.warm.max_iterations = its;
    let config = |k: usize| {
        let mut c = ocp_config(&s);
        c.initial_state = state_at(dir, &case.name(), k as f64 * h);
        c.horizon -= k as f64 * h;
        c.intervals -= k;
        c
    };
    let mut prev = Planner::new(config(k - 1), &settings).unwrap();
    let plan = prev.solve_cold(&settings, &mut Silent).unwrap();
    println!(
        "step {}: cold {:?} its {} J {:.6}",
        k - 1,
        plan.status(),
        plan.result.iterations,
        plan.objective
    );
    let mut p = Planner::new(config(k), &settings).unwrap();
    let start = plan.shifted(plan.intervals - 1);
    let warm = p.solve_warm_start(&start, &settings, &mut Silent).unwrap();
    println!(
        "step {k}: warm {:?} its {} J {:.6}",
        warm.status(),
        warm.result.iterations,
        warm.objective
    );
}
