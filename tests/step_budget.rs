//! The step budget (issue 15, `[mpc] step_budget_ms`): what a budget does to a step, without any
//! timing assertion. A budget too small for any iteration turns every step after the first into
//! the fallback (the shifted previous plan: the open-loop plan of step 0, applied interval by
//! interval), and the loop still completes; a budget far above every step changes nothing.

use slipmpc::model::Params;
use slipmpc::mpc::{Controller, ControllerSettings};
use slipmpc::ocp::OcpConfig;
use slipmpc::sim::{self, Plant};
use slipmpc::solver::{Deadline, Ipm, Settings, Silent, SolverStatus};
use std::time::{Duration, Instant};

/// `(objective, status, fallback)` of every step of a task-1 closed loop on the exact plant.
fn closed_loop(budget: Option<Duration>) -> Vec<(f64, SolverStatus, bool)> {
    let cfg = OcpConfig::default();
    let settings = ControllerSettings {
        step_budget: budget,
        ..ControllerSettings::default()
    };
    let mut controller = Controller::new(&cfg, &settings).expect("controller");
    let mut plant = Plant::new(
        Params::default(),
        cfg.initial_state,
        sim::Settings::default(),
    )
    .expect("plant");
    (0..cfg.intervals)
        .map(|_| {
            let (t, z) = (plant.time(), plant.state());
            let cmd = controller.step(t, &z).expect("step");
            let out = (cmd.objective, cmd.status, cmd.fallback);
            let phases = cmd.phases().to_vec();
            plant.run(&phases).expect("plant");
            out
        })
        .collect()
}

#[test]
fn a_budget_below_one_iteration_falls_back_on_every_later_step() {
    let steps = closed_loop(Some(Duration::from_nanos(1)));
    assert_eq!(
        steps[0].1,
        SolverStatus::Converged,
        "step 0 is not budgeted"
    );
    for (k, &(objective, status, fallback)) in steps.iter().enumerate().skip(1) {
        assert!(fallback, "step {k}");
        assert_eq!(status, SolverStatus::TimeLimit, "step {k}");
        // The fallback keeps the plan of step 0.
        assert_eq!(objective, steps[0].0, "step {k}");
    }
}

#[test]
fn a_generous_budget_changes_nothing() {
    let free = closed_loop(None);
    let budgeted = closed_loop(Some(Duration::from_secs(600)));
    assert_eq!(free, budgeted);
}

#[test]
fn a_passed_deadline_ends_a_solve_at_once() {
    let mut t = slipmpc::ocp::SmoothTranscription::new(OcpConfig::default()).expect("valid");
    let mut ipm = Ipm::new(&t).expect("solver");
    ipm.set_start(&vec![0.0; slipmpc::solver::Nlp::num_variables(&t)])
        .expect("length");
    ipm.set_deadline(Some(Deadline::new(Instant::now(), Duration::ZERO)));
    let info = ipm
        .solve(&mut t, &Settings::default(), &mut Silent)
        .expect("solve");
    assert_eq!((info.status, info.iterations), (SolverStatus::TimeLimit, 0));
}

#[test]
fn a_solve_starts_no_iteration_predicted_to_overrun_its_deadline() {
    let mut t = slipmpc::ocp::SmoothTranscription::new(OcpConfig::default()).expect("valid");
    let mut ipm = Ipm::new(&t).expect("solver");
    let zero = vec![0.0; slipmpc::solver::Nlp::num_variables(&t)];
    // An hour left, but an iteration predicted to take two.
    let hour = Duration::from_secs(3600);
    ipm.set_start(&zero).expect("length");
    ipm.set_deadline(Some(Deadline::new(Instant::now() + hour, 2 * hour)));
    let info = ipm
        .solve(&mut t, &Settings::default(), &mut Silent)
        .expect("solve");
    assert_eq!((info.status, info.iterations), (SolverStatus::TimeLimit, 0));
    // An hour left and no prediction: the solve runs as without a deadline, timing its iterations.
    ipm.set_deadline(None);
    ipm.set_start(&zero).expect("length");
    let free = ipm
        .solve(&mut t, &Settings::default(), &mut Silent)
        .expect("solve");
    ipm.set_start(&zero).expect("length");
    let before = Instant::now();
    ipm.set_deadline(Some(Deadline::new(before + hour, Duration::ZERO)));
    let timed = ipm
        .solve(&mut t, &Settings::default(), &mut Silent)
        .expect("solve");
    assert_eq!(
        (timed.status, timed.iterations, timed.objective),
        (free.status, free.iterations, free.objective)
    );
    let d = ipm.deadline().expect("set");
    assert!(d.longest_observed() > Duration::ZERO);
    assert!(d.returned().is_some_and(|r| r > before));
}
