//! The real-time iteration (`[mpc] scheme = "rti"`, `mpc::controller::rti`): its closed loops
//! against the converged scheme's, `step` = `feedback` + `prepare`, and the advanced-step variant's
//! feedback for the predicted state.

use slipmpc::model::Params;
use slipmpc::mpc::{
    self, ClosedLoopProblem, Controller, ControllerSettings, MpcSettings, Scheme, StepRecord,
};
use slipmpc::ocp::OcpConfig;
use slipmpc::sim::{self, Plant};
use slipmpc::solver::Silent;

fn rti(iterations: Option<usize>) -> ControllerSettings {
    ControllerSettings {
        scheme: Scheme::Rti,
        rti_iterations: iterations,
        ..ControllerSettings::default()
    }
}

/// Final error and motor energy of the closed loop of `ocp` on the exact plant, and its steps.
fn closed_loop(ocp: OcpConfig, controller: ControllerSettings) -> (f64, f64, Vec<StepRecord>) {
    let problem = ClosedLoopProblem {
        ocp,
        plant: ocp.params,
    };
    let settings = MpcSettings {
        controller,
        ..MpcSettings::default()
    };
    let r = mpc::run(&problem, &settings, &mut Silent).expect("the loop runs");
    let z = r.plant.state();
    let err = (0..8)
        .filter(|&i| !ocp.free[i])
        .map(|i| (z[i] - ocp.target[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    let q = r.plant.quadratures();
    (err, q.motor_effort[0] + q.motor_effort[1], r.steps)
}

#[test]
fn rti_closed_loops_succeed_with_the_converged_schemes_motor_energy() {
    for ocp in [OcpConfig::default(), OcpConfig::paper_task2()] {
        let (err_c, energy_c, _) = closed_loop(ocp, ControllerSettings::default());
        for iterations in [Some(0), None] {
            let (err, energy, steps) = closed_loop(ocp, rti(iterations));
            assert!(err < 0.05, "{iterations:?}: final error {err}");
            assert!(
                (energy - energy_c).abs() <= 0.05 * energy_c,
                "{iterations:?}: motor energy {energy} vs converged {energy_c} (error {err} vs {err_c})"
            );
            // Step 0 is the converged scheme's; the rest are feedbacks on prepared plans.
            assert!(!steps[0].feedback && steps[0].prepare_ms.is_some());
            assert!(steps[1..].iter().all(|s| s.feedback && s.iterations == 0));
            assert!(steps.last().is_some_and(|s| s.prepare_ms.is_none()));
        }
    }
}

#[test]
fn step_is_feedback_then_prepare() {
    let cfg = OcpConfig::default();
    let settings = rti(Some(0));
    let mut by_step = Controller::new(&cfg, &settings).expect("controller");
    let mut by_hand = Controller::new(&cfg, &settings).expect("controller");
    let mut plant = Plant::new(
        Params::default(),
        cfg.initial_state,
        sim::Settings::default(),
    )
    .expect("plant");
    for _ in 0..cfg.intervals {
        let (t, z) = (plant.time(), plant.state());
        let a = by_step.step(t, &z).expect("step");
        let (alpha, torque, states) = (a.alpha, a.torque, a.plan_states().to_vec());
        let phases = a.phases().to_vec();
        let b = by_hand.feedback(t, &z).expect("feedback");
        assert_eq!((alpha, torque), (b.alpha, b.torque));
        assert_eq!(states, b.plan_states());
        by_hand.prepare().expect("prepare");
        plant.run(&phases).expect("plant");
    }
}

#[test]
fn the_advanced_step_feedback_for_the_predicted_state_is_the_converged_step() {
    // With `rti_iterations = None` the preparation solves step 1's problem for the predicted state
    // to convergence, from the shifted plan, as the converged scheme's warm solve does (the guard
    // is off, so that is its whole step). When the measurement equals the prediction the feedback
    // is a Newton step on that converged point's residual: the same plan to the solve's accuracy.
    for cfg in [OcpConfig::default(), OcpConfig::paper_task2()] {
        let no_guard = |s: ControllerSettings| ControllerSettings {
            guard_ratio: 1e9,
            ..s
        };
        let mut rti_ctrl = Controller::new(&cfg, &no_guard(rti(None))).expect("controller");
        let mut conv =
            Controller::new(&cfg, &no_guard(ControllerSettings::default())).expect("controller");
        let first = rti_ctrl.step(0.0, &cfg.initial_state).expect("step 0");
        let predicted = first.plan_states()[1];
        conv.step(0.0, &cfg.initial_state).expect("step 0");
        let h = cfg.step();
        let fb = rti_ctrl.feedback(h, &predicted).expect("feedback");
        assert!(fb.feedback);
        let (fb_controls, fb_states) = (fb.plan_controls().to_vec(), fb.plan_states().to_vec());
        let solved = conv.step(h, &predicted).expect("step 1");
        assert!(!solved.feedback);
        let gap = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs() / (1.0 + y.abs()))
                .fold(0.0, f64::max)
        };
        let controls = fb_controls
            .iter()
            .zip(solved.plan_controls())
            .map(|(a, b)| gap(a, b))
            .fold(0.0, f64::max);
        let states = fb_states
            .iter()
            .zip(solved.plan_states())
            .map(|(a, b)| gap(a, b))
            .fold(0.0, f64::max);
        assert!(
            controls < 1e-5 && states < 1e-5,
            "controls {controls:e}, states {states:e}"
        );
    }
}

#[test]
fn capped_preparations_keep_their_plans_through_the_50hz_braking_phase() {
    // The 50 Hz figure-eight (h = 0.02 s, N = 50) brakes partly (0 < α < 1) from t ≈ 4.5 s, where
    // warm solves need many iterations. Its first 8 s with the real-time iteration of 3 capped
    // preparation iterations started at μ = 1e-3: every step after step 0 is a feedback on a
    // prepared plan (no cold re-solve, no fallback), the reference tracked as closely as by the
    // converged scheme and with its motor energy within 5 %.
    use slipmpc::jobs::run::{run_closed_loop, summarize};
    use slipmpc::scenario::Scenario;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/track-figure8-dry-50hz.toml"
    );
    let mut rti = Scenario::load(path).expect("scenario");
    rti.task.duration = Some(8.0);
    assert_eq!(
        (rti.mpc.scheme, rti.mpc.rti_iterations, rti.mpc.rti_barrier),
        (Scheme::Rti, 3, Some(1e-3))
    );
    let mut converged = rti.clone();
    converged.mpc.scheme = Scheme::Converged;
    let run = run_closed_loop(&rti, &mut Silent).expect("runs");
    let r = summarize(&rti, &run);
    let c = summarize(
        &converged,
        &run_closed_loop(&converged, &mut Silent).expect("runs"),
    );
    assert!(run.steps[1..]
        .iter()
        .all(|s| s.feedback && !s.cold && !s.fallback));
    let (rt, ct) = (r.tracking.expect("tracking"), c.tracking.expect("tracking"));
    assert!(rt.success, "{rt:?}");
    assert!(
        rt.rms_lateral_error <= 2.0 * ct.rms_lateral_error.max(1e-3),
        "RMS {} vs converged {}",
        rt.rms_lateral_error,
        ct.rms_lateral_error
    );
    assert!(
        (r.motor_energy - c.motor_energy).abs() <= 0.05 * c.motor_energy,
        "motor energy {} vs converged {}",
        r.motor_energy,
        c.motor_energy
    );
}
