//! The advanced-step feedback (issue 15): the sensitivity step for a new measured state `z_0`
//! against converged re-solves with `z_0` perturbed.
//!
//! The solution `x*(z_0)` of the barrier problem is smooth in `z_0` (strict complementarity, second
//! order sufficiency, linear independence), so the feedback `x* + dx` and the re-solve
//! `x*(z_0 + ε d)` agree to `O(ε²)`: halving ε quarters the error, while the step itself halves.
//! Both transcriptions' right-hand sides (interval 0 alone, and whole evaluations of the NLP) are
//! compared, and the feedback point is checked to be strictly inside the bounds.

mod common;

use slipmpc::model::{Units, NX};
use slipmpc::mpc::{Planner, PlannerSettings};
use slipmpc::ocp::sensitivity::initial_state_step_by_evaluation;
use slipmpc::ocp::{
    InitialStateStep, OcpConfig, PulseTranscription, SmoothTranscription, Transcription,
};
use slipmpc::solver::{
    FeedbackInfo, Ipm, Nlp, ParameterStep, Preparation, Settings, Silent, SolverStatus,
};

/// A converged solution of `cfg` in an [`Ipm`] with its transcription.
fn solved(cfg: OcpConfig) -> (SmoothTranscription, Ipm, Settings) {
    solved_with(cfg, &PlannerSettings::default(), |c| {
        SmoothTranscription::new(c).expect("valid")
    })
}

/// A converged solution of `cfg` with the planner `settings`, re-solved tightly in an [`Ipm`] on
/// the transcription `make` builds (the one the settings select).
fn solved_with<T: Transcription>(
    cfg: OcpConfig,
    settings: &PlannerSettings,
    make: impl Fn(OcpConfig) -> T,
) -> (T, Ipm, Settings) {
    let plan = Planner::new(cfg, settings)
        .and_then(|mut p| p.solve_cold(settings, &mut Silent))
        .expect("the cold scheme runs");
    assert_eq!(plan.status(), SolverStatus::Converged);
    let mut t = make(cfg);
    let mut ipm = Ipm::new(&t).expect("solver");
    let s = Settings {
        tol: 1e-10,
        ..Settings::default()
    };
    ipm.set_primal_dual_start(
        &plan.x,
        &plan.lambda,
        (&plan.bound_duals.0, &plan.bound_duals.1),
    )
    .expect("lengths");
    let info = ipm.solve(&mut t, &s, &mut Silent).expect("solve");
    assert_eq!(info.status, SolverStatus::Converged);
    (t, ipm, s)
}

/// `z_0` of `cfg` moved by `eps` (in the robot's units) along a direction that excites every
/// state (SI).
fn perturbed(cfg: &OcpConfig, eps: f64) -> [f64; NX] {
    let d = [1.0, -0.7, 0.5, 0.8, -0.6, 0.4, 1.5, -1.2];
    let unit = Units::of(&cfg.params).state();
    std::array::from_fn(|i| cfg.initial_state[i] + eps * d[i] * unit[i])
}

/// The feedback of the prepared `ipm` for the measured state `z0` (which `t` takes).
fn feed<T: Transcription + ?Sized>(t: &mut T, ipm: &mut Ipm, z0: &[f64; NX]) -> FeedbackInfo {
    let (mut rx, mut rc) = (vec![0.0; t.num_variables()], vec![0.0; t.num_constraints()]);
    let (x, lambda) = (ipm.x().to_vec(), ipm.lambda().to_vec());
    t.initial_state_step(
        &x,
        &lambda,
        z0,
        InitialStateStep {
            primal: &mut rx,
            constraints: &mut rc,
        },
    );
    ipm.feedback(ParameterStep {
        primal: &rx,
        constraints: &rc,
    })
    .expect("prepared")
}

/// The feedback's primal step for `z0` from the prepared solution, and the re-solve's.
fn steps<T: Transcription>(
    t: &mut T,
    ipm: &mut Ipm,
    settings: &Settings,
    z0: &[f64; NX],
) -> (Vec<f64>, Vec<f64>) {
    let x0 = ipm.x().to_vec();
    let lambda0 = ipm.lambda().to_vec();
    let z_start = t.config().initial_state;
    let info = feed(t, ipm, z0);
    assert!(info.step_norm > 0.0);
    let fb: Vec<f64> = ipm
        .feedback_point()
        .x
        .iter()
        .zip(&x0)
        .map(|(a, b)| a - b)
        .collect();
    // The re-solve in a second solver, warm from the prepared solution.
    let mut again = Ipm::new(t).expect("solver");
    let (zl, zu) = ipm.bound_duals();
    again
        .set_primal_dual_start(&x0, &lambda0, (zl, zu))
        .expect("lengths");
    let r = again.solve(t, settings, &mut Silent).expect("solve");
    assert_eq!(r.status, SolverStatus::Converged);
    let re: Vec<f64> = again.x().iter().zip(&x0).map(|(a, b)| a - b).collect();
    t.set_initial_state(&z_start);
    (fb, re)
}

fn max_abs(v: impl Iterator<Item = f64>) -> f64 {
    v.fold(0.0, |m, x| m.max(x.abs()))
}

#[test]
fn feedback_agrees_with_re_solves_to_second_order() {
    for cfg in [OcpConfig::default(), OcpConfig::paper_task2()] {
        let (mut t, mut ipm, s) = solved(cfg);
        second_order(&mut t, &mut ipm, &s, &cfg);
    }
}

#[test]
fn the_pulse_forms_feedback_agrees_with_re_solves_to_second_order() {
    // Task 2. (Task 1's pulse optimum has a weakly active bound, α_67 = 1 with a vanishing
    // multiplier: a re-solve for ε ≤ 2e-3 leaves the bound by 2e-3, an active-set change that no
    // tangent predictor follows, so its error stays at 2e-3 instead of falling as ε².)
    let cfg = OcpConfig::paper_task2();
    let settings = PlannerSettings {
        brake_model: slipmpc::mpc::BrakeModel::Pulse,
        ..PlannerSettings::default()
    };
    let (mut t, mut ipm, s) = solved_with(cfg, &settings, |c| {
        PulseTranscription::new(c).expect("valid")
    });
    second_order(&mut t, &mut ipm, &s, &cfg);
}

/// The feedback for `z_0` moved by ε = 4, 2, 1 · 10⁻³ against re-solves: first-order steps,
/// second-order errors.
fn second_order<T: Transcription>(t: &mut T, ipm: &mut Ipm, s: &Settings, cfg: &OcpConfig) {
    {
        let (t, ipm, s, cfg) = (t, ipm, s, *cfg);
        let prep = ipm.prepare_feedback(t, s).expect("inputs");
        assert!(matches!(prep, Preparation::Ready { .. }), "{prep:?}");
        let mut errors = Vec::new();
        for eps in [4e-3, 2e-3, 1e-3] {
            let (fb, re) = steps(t, ipm, s, &perturbed(&cfg, eps));
            let size = max_abs(re.iter().copied());
            let err = max_abs(fb.iter().zip(&re).map(|(a, b)| a - b));
            assert!(
                err < 0.1 * size,
                "ε = {eps}: error {err:e} of a step {size:e}"
            );
            errors.push((eps, size, err));
        }
        eprintln!(
            "N = {}, half track {}: (ε, |Δx|∞, error) = {errors:?}",
            cfg.intervals, cfg.params.half_track
        );
        for w in errors.windows(2) {
            let (order_step, order_err) = (w[0].1 / w[1].1, w[0].2 / w[1].2);
            assert!(
                (1.7..2.3).contains(&order_step),
                "the step is first order: {errors:?}"
            );
            assert!(order_err > 3.0, "the error is second order: {errors:?}");
        }
    }
}

/// The Pioneer-sized robot of `tests/common`, on the paper's point task in its own units.
fn pioneer() -> OcpConfig {
    let params = common::pioneer();
    let u = Units::of(&params);
    OcpConfig {
        params,
        initial_state: [0.0, 4.0 * u.length, 1.0, 0.0, 0.0, 0.0, u.rate(), u.rate()],
        horizon: 8.0 * u.time,
        ..OcpConfig::default()
    }
}

#[test]
fn interval_zero_right_hand_side_equals_whole_evaluations() {
    for cfg in [OcpConfig::default(), pioneer()] {
        interval_zero_rhs(&mut SmoothTranscription::new(cfg).expect("valid"), &cfg);
        // The pulse form (z_0 enters interval 0's motor rows), with a shorted-winding brake too.
        interval_zero_rhs(&mut PulseTranscription::new(cfg).expect("valid"), &cfg);
        let mut stiff = cfg;
        stiff.params.brake_gain *= 100.0;
        interval_zero_rhs(&mut PulseTranscription::new(stiff).expect("valid"), &stiff);
    }
}

fn interval_zero_rhs(t: &mut dyn Transcription, cfg: &OcpConfig) {
    {
        let (n, m) = (t.num_variables(), t.num_constraints());
        // Any point will do: both sides are the same differences.
        let x: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64).sin()).collect();
        let lambda: Vec<f64> = (0..m).map(|i| (0.7 * i as f64).cos()).collect();
        let u = Units::of(&cfg.params);
        let z0: [f64; NX] =
            std::array::from_fn(|i| cfg.initial_state[i] + 0.05 * u.state()[i] * (1.0 + i as f64));
        let mut fast = (vec![0.0; n], vec![0.0; m]);
        let mut full = (vec![0.0; n], vec![0.0; m]);
        let start = t.config().initial_state;
        t.initial_state_step(
            &x,
            &lambda,
            &z0,
            InitialStateStep {
                primal: &mut fast.0,
                constraints: &mut fast.1,
            },
        );
        assert_eq!(t.config().initial_state, z0, "z_0 is set");
        t.set_initial_state(&start);
        initial_state_step_by_evaluation(
            t,
            &x,
            &lambda,
            &z0,
            InitialStateStep {
                primal: &mut full.0,
                constraints: &mut full.1,
            },
        );
        let scale = max_abs(full.0.iter().chain(&full.1).copied());
        assert!(scale > 1e-3, "the change is visible");
        let diff = max_abs(
            fast.0
                .iter()
                .chain(&fast.1)
                .zip(full.0.iter().chain(&full.1))
                .map(|(a, b)| a - b),
        );
        assert!(diff <= 1e-10 * scale, "{diff:e} of {scale:e}");
        // Only interval 0's rows and variables move.
        let stride = t.layout().stride();
        assert!(full.0[stride..].iter().all(|&v| v.abs() <= 1e-10 * scale));
        let rows = t.num_constraints() / cfg.intervals;
        assert!(full.1[rows..].iter().all(|&v| v == 0.0));
    }
}

#[test]
fn a_large_change_is_clipped_by_the_fraction_to_the_boundary() {
    let cfg = OcpConfig::default();
    let (mut t, mut ipm, s) = solved(cfg);
    ipm.prepare_feedback(&mut t, &s).expect("inputs");
    let n = t.num_variables();
    let x = ipm.x().to_vec();
    let mut lower = vec![0.0; n];
    let mut upper = vec![0.0; n];
    t.bounds(&mut lower, &mut upper);
    let info = feed(&mut t, &mut ipm, &perturbed(&cfg, 20.0));
    assert!(info.clipped > 0, "{info:?}");
    let p = ipm.feedback_point();
    for i in 0..n {
        assert!(p.x[i] > lower[i] && p.x[i] < upper[i], "variable {i}");
        for z in [p.bound_duals.0[i], p.bound_duals.1[i]] {
            assert!(z >= 0.0 && z.is_finite());
        }
    }
    // The prepared solution itself is unchanged.
    assert_eq!(ipm.x(), &x[..]);
}

#[test]
fn feedback_needs_a_preparation_and_right_lengths() {
    let cfg = OcpConfig {
        intervals: 10,
        ..OcpConfig::default()
    };
    let mut t = SmoothTranscription::new(cfg).expect("valid");
    let mut ipm = Ipm::new(&t).expect("solver");
    let (n, m) = (t.num_variables(), t.num_constraints());
    let (rx, rc) = (vec![0.0; n], vec![0.0; m]);
    let step = ParameterStep {
        primal: &rx,
        constraints: &rc,
    };
    assert!(ipm.feedback(step).is_err(), "not prepared");
    ipm.set_start(&t.zero_guess()).expect("length");
    ipm.solve(&mut t, &Settings::default(), &mut Silent)
        .expect("solve");
    ipm.prepare_feedback(&mut t, &Settings::default())
        .expect("inputs");
    let short = ParameterStep {
        primal: &rx[1..],
        constraints: &rc,
    };
    assert!(ipm.feedback(short).is_err(), "wrong length");
    let nan = vec![f64::NAN; m];
    let bad = ParameterStep {
        primal: &rx,
        constraints: &nan,
    };
    assert!(ipm.feedback(bad).is_err(), "NaN");
    // A zero change is a Newton step on the prepared solution's own (converged) residual: the
    // point moves by no more than the solve's accuracy.
    ipm.feedback(step).expect("prepared");
    let moved = max_abs(
        ipm.feedback_point()
            .x
            .iter()
            .zip(ipm.x())
            .map(|(a, b)| a - b),
    );
    assert!(moved < 1e-5, "moved {moved:e}");
}

#[test]
fn repeated_feedbacks_are_newton_steps_that_square_the_error() {
    // A real-time iteration: after the sensitivity step for the new z_0, each further preparation
    // at the feedback point (same barrier parameter) and feedback with no change of z_0 is one
    // Newton step of the barrier problem, so the distance to the converged re-solve squares.
    let cfg = OcpConfig::paper_task2();
    let (mut t, mut ipm, s) = solved(cfg);
    let Preparation::Ready { mu, .. } = ipm.prepare_feedback(&mut t, &s).expect("inputs") else {
        panic!("preparation failed");
    };
    let (x0, l0) = (ipm.x().to_vec(), ipm.lambda().to_vec());
    let (zl0, zu0) = (ipm.bound_duals().0.to_vec(), ipm.bound_duals().1.to_vec());
    let z0 = perturbed(&cfg, 4e-3);
    feed(&mut t, &mut ipm, &z0);
    let mut again = Ipm::new(&t).expect("solver");
    again
        .set_primal_dual_start(&x0, &l0, (&zl0, &zu0))
        .expect("lengths");
    let r = again.solve(&mut t, &s, &mut Silent).expect("solve");
    assert_eq!(r.status, SolverStatus::Converged);
    let distance = |ipm: &Ipm| {
        max_abs(
            ipm.feedback_point()
                .x
                .iter()
                .zip(again.x())
                .map(|(a, b)| a - b),
        )
    };
    let mut errors = vec![distance(&ipm)];
    for _ in 0..2 {
        let p = ipm.feedback_point();
        let (x, l) = (p.x.to_vec(), p.lambda.to_vec());
        let (zl, zu) = (p.bound_duals.0.to_vec(), p.bound_duals.1.to_vec());
        ipm.set_primal_dual_start(&x, &l, (&zl, &zu))
            .expect("lengths");
        let prep = ipm.prepare_feedback_at(&mut t, &s, mu).expect("inputs");
        assert!(matches!(prep, Preparation::Ready { .. }), "{prep:?}");
        feed(&mut t, &mut ipm, &z0);
        errors.push(distance(&ipm));
    }
    eprintln!("distance to the re-solve after 1, 2, 3 Newton steps: {errors:?}");
    assert!(errors[0] > 1e-6, "the perturbation moves the solution");
    assert!(errors[1] < 0.1 * errors[0], "{errors:?}");
    assert!(errors[2] < 1e-2 * errors[0], "{errors:?}");
}

#[test]
fn planner_feedback_corrects_the_first_control_as_a_re_solve_does() {
    let cfg = OcpConfig::default();
    let settings = PlannerSettings::default();
    let mut planner = Planner::new(cfg, &settings).expect("planner");
    let plan = planner.solve_cold(&settings, &mut Silent).expect("runs");
    assert_eq!(plan.status(), SolverStatus::Converged);
    let prep = planner.prepare_feedback(&settings).expect("inputs");
    assert!(matches!(prep, Preparation::Ready { .. }), "{prep:?}");
    let measured = perturbed(&cfg, 2e-3);
    planner.feedback(&measured).expect("prepared");
    assert_eq!(planner.transcription().config().initial_state, measured);
    let t = planner.transcription();
    let (prepared, fed_back) = (
        t.control_si(&plan.x, 0),
        t.control_si(planner.feedback_x(), 0),
    );
    let mut again = Planner::new(
        OcpConfig {
            initial_state: measured,
            ..cfg
        },
        &settings,
    )
    .expect("planner");
    let re = again
        .solve_warm_start(&plan.shifted(cfg.intervals), &settings, &mut Silent)
        .expect("runs");
    assert_eq!(re.status(), SolverStatus::Converged);
    let resolved = again.transcription().control_si(&re.x, 0);
    let moved = max_abs((0..3).map(|i| resolved[i] - prepared[i]));
    let error = max_abs((0..3).map(|i| resolved[i] - fed_back[i]));
    assert!(
        moved > 1e-3,
        "the measurement moves the first control: {moved:e}"
    );
    assert!(
        error < 0.05 * moved,
        "error {error:e} of a change {moved:e}"
    );
}

#[test]
fn after_a_capped_solve_the_feedback_is_the_tangent_step_at_a_point_the_newton_step() {
    // A solve capped at two iterations for a moved z_0 ends at an iterate with a residual. Prepared
    // after that solve, the feedback is the tangential predictor: no change of z_0, no step. Prepared
    // at the same point (`prepare_feedback_at`), it is the Newton step, which moves the iterate by
    // its residual's step; both come from the same matrix, so for a small change of z_0 the Newton
    // step minus its zero-change step is the tangent step.
    let cfg = OcpConfig::default();
    let (mut t, mut ipm, s) = solved(cfg);
    let moved = perturbed(&cfg, 2e-2);
    t.set_initial_state(&moved);
    let capped = Settings {
        max_iterations: 2,
        ..s.clone()
    };
    let info = ipm.solve(&mut t, &capped, &mut Silent).expect("solve");
    assert_eq!(info.status, SolverStatus::IterationLimit);
    let x = ipm.x().to_vec();
    let step_of = |ipm: &Ipm| -> Vec<f64> {
        ipm.feedback_point()
            .x
            .iter()
            .zip(&x)
            .map(|(a, b)| a - b)
            .collect()
    };
    let probe = {
        let d = perturbed(&cfg, 1e-6);
        std::array::from_fn::<f64, NX, _>(|i| moved[i] + d[i] - cfg.initial_state[i])
    };

    let prep = ipm.prepare_feedback(&mut t, &s).expect("inputs");
    assert!(matches!(prep, Preparation::Ready { .. }), "{prep:?}");
    let mu = ipm.last_barrier_parameter();
    feed(&mut t, &mut ipm, &moved);
    assert_eq!(
        max_abs(step_of(&ipm).into_iter()),
        0.0,
        "tangent, no change"
    );
    let (zl, zu) = (ipm.bound_duals().0.to_vec(), ipm.bound_duals().1.to_vec());
    let fb = ipm.feedback_point();
    assert_eq!((fb.bound_duals.0, fb.bound_duals.1), (&zl[..], &zu[..]));
    let tangent_info = feed(&mut t, &mut ipm, &probe);
    let tangent = step_of(&ipm);
    t.set_initial_state(&moved);

    let prep = ipm.prepare_feedback_at(&mut t, &s, mu).expect("inputs");
    assert!(matches!(prep, Preparation::Ready { .. }), "{prep:?}");
    let own_info = feed(&mut t, &mut ipm, &moved);
    let own = step_of(&ipm);
    let newton_info = feed(&mut t, &mut ipm, &probe);
    let newton = step_of(&ipm);
    t.set_initial_state(&moved);
    let clipped = |i: FeedbackInfo| i.clipped + i.clipped_duals;
    assert_eq!(
        (
            clipped(tangent_info),
            clipped(own_info),
            clipped(newton_info)
        ),
        (0, 0, 0),
        "the identity below holds without clipping"
    );
    let residual_step = max_abs(own.iter().copied());
    let tangent_step = max_abs(tangent.iter().copied());
    assert!(
        residual_step > 1e-6,
        "the capped iterate has a residual: {residual_step:e}"
    );
    assert!(
        tangent_step > 1e-9,
        "the probe moves the point: {tangent_step:e}"
    );
    let gap = max_abs(
        newton
            .iter()
            .zip(&own)
            .zip(&tangent)
            .map(|((n, o), g)| n - o - g),
    );
    eprintln!("residual step {residual_step:e}, tangent step {tangent_step:e}, gap {gap:e}");
    assert!(gap <= 1e-6 * tangent_step.max(residual_step), "gap {gap:e}");
}
