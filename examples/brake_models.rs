//! Blend against pulse predictor (`[mpc] brake_model`) under `realization = "pwm"` on robots with
//! stiff, shorted-winding brakes (issue 23): closed-loop outcome, step times and the one-step
//! prediction error (the plan's state after interval 0 against the plant's after the realised
//! interval, in the robot's units, ∞-norm over the 8 components).
//!
//! ```sh
//! cargo run --release --example brake_models            # the three stiff cases and the paper's tasks
//! cargo run --release --example brake_models -- burger  # cases whose name contains "burger"
//! ```

use slipmpc::jobs::zoo::{ZooTask, FLOORS};
use slipmpc::jobs::{controller_settings, ocp_config};
use slipmpc::model::{Units, NX};
use slipmpc::mpc::{BrakeModel, Controller};
use slipmpc::scenario::Scenario;
use slipmpc::sim::{self, Plant};

/// One case: a robot file, a brake gain (None: the file's), a floor (None: the file's) and a task
/// (None: the file's).
struct Case {
    name: &'static str,
    file: &'static str,
    brake_gain: Option<f64>,
    floor: Option<usize>,
    task: Option<ZooTask>,
}

const CASES: [Case; 5] = [
    // TurtleBot3 Burger, shorted XL430 (K_b = stall torque / no-load speed = 1.4 / 5.97 N m s):
    // I_s/K_b = 3.55e-4 / 0.2345 = 1.5 ms against h = 28 ms; from a skid (both wheels spinning).
    Case {
        name: "burger-skid-shorted",
        file: "scenarios/robots/turtlebot3-burger.toml",
        brake_gain: Some(0.2345),
        floor: None,
        task: None,
    },
    // Pioneer-3DX-sized on ice, wheels spinning, a brake time constant of 2.4 ms (I_s = 0.0024).
    Case {
        name: "pioneer-ice-shorted",
        file: "scenarios/robots/pioneer-3dx.toml",
        brake_gain: Some(1.0),
        floor: Some(2),
        task: Some(ZooTask::Point),
    },
    // Kobuki-sized onto a line on a wet floor, a brake time constant of 1 ms (I_s = 7.98e-4;
    // ESTIMATE: no datasheet short-circuit figure).
    Case {
        name: "kobuki-wet-line-shorted",
        file: "scenarios/robots/kobuki.toml",
        brake_gain: Some(0.8),
        floor: Some(1),
        task: Some(ZooTask::Line),
    },
    Case {
        name: "paper-point",
        file: "scenarios/paper-point.toml",
        brake_gain: None,
        floor: None,
        task: None,
    },
    Case {
        name: "paper-line",
        file: "scenarios/paper-line.toml",
        brake_gain: None,
        floor: None,
        task: None,
    },
];

fn scenario(case: &Case, model: BrakeModel) -> Result<Scenario, Box<dyn std::error::Error>> {
    let mut s = Scenario::load(case.file)?;
    if let Some(k) = case.brake_gain {
        s.robot.brake_gain = k;
    }
    if let Some(f) = case.floor {
        s.robot.mu_static = FLOORS[f].mu_static;
        s.robot.mu_dynamic = FLOORS[f].mu_dynamic;
    }
    if let Some(t) = case.task {
        let units = Units::of(&s.robot);
        s.task = t.task(&units, s.robot.wheel_radius, s.robot.mu_dynamic);
    }
    s.plant = s.robot;
    s.mpc.brake_model = model;
    Ok(s)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

fn run(case: &Case, model: BrakeModel) -> Result<(), Box<dyn std::error::Error>> {
    let s = scenario(case, model)?;
    let units = Units::of(&s.robot);
    let mut controller = Controller::new(&ocp_config(&s), &controller_settings(&s))?;
    let mut robot = Plant::new(s.plant, s.task.initial_state, sim::Settings::default())?;
    let (mut pred, mut ms, mut its) = (Vec::new(), Vec::new(), Vec::new());
    let (mut cold, mut fallbacks) = (0, 0);
    for _ in 0..controller.steps().unwrap_or(200) {
        let (t, z) = (robot.time(), robot.state());
        let cmd = controller.step(t, &z)?;
        let predicted = cmd.plan_states().get(1).copied();
        cold += usize::from(cmd.cold);
        fallbacks += usize::from(cmd.fallback);
        ms.push(cmd.solve_ms);
        its.push(cmd.iterations as f64);
        robot.run(cmd.phases())?;
        if let Some(p) = predicted {
            let (a, b) = (units.state_to_unit(&p), units.state_to_unit(&robot.state()));
            pred.push((0..NX).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max));
        }
    }
    let z = robot.state();
    let (a, b) = (units.state_to_unit(&z), units.state_to_unit(&s.task.target));
    let unit_err = (0..NX)
        .filter(|&i| !s.task.free[i])
        .map(|i| (a[i] - b[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let max_ms = ms.iter().copied().fold(0.0, f64::max);
    let max_after0 = ms[1..].iter().copied().fold(0.0, f64::max);
    let mut warm = ms[1..].to_vec();
    let pmax = pred.iter().copied().fold(0.0, f64::max);
    println!(
        "{:<24} {:<6} final SI {:.5} units {:.5} success {:<5} fallbacks {:>2} cold {:>2} \
         median step {:.2} ms (after step 0 {:.2}), max {:.1} ms (after step 0 {:.1}), \
         one-step prediction error median {:.2e} max {:.2e}, iterations median {} max {}",
        case.name,
        format!("{model:?}").to_lowercase(),
        s.task.terminal_error(&z),
        unit_err,
        unit_err <= s.task.tolerance,
        fallbacks,
        cold,
        median(&mut ms.clone()),
        median(&mut warm),
        max_ms,
        max_after0,
        median(&mut pred),
        pmax,
        median(&mut its[1..].to_vec()),
        its[1..].iter().copied().fold(0.0, f64::max),
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let filter = std::env::args().nth(1).unwrap_or_default();
    for case in CASES.iter().filter(|c| c.name.contains(&filter)) {
        for model in [BrakeModel::Blend, BrakeModel::Pulse] {
            run(case, model)?;
        }
    }
    Ok(())
}
