//! The advanced-step feedback's cases ([`crate::solver::sensitivity`]) at N = 80 (task 1).
//!
//! The task-1 problem is solved (hard stage, warm from the cold scheme's solution, as a real-time
//! preparation would solve it for the predicted state), then:
//!
//! * `prepare/task1`: [`Planner::prepare_feedback`] at the solution: gradient, Jacobian, Lagrangian
//!   Hessian, `Σ` and the KKT factorisation with inertia check;
//! * `feedback/task1`: the feedback for a measured `z_0` that differs from the predicted one by
//!   [`MEASUREMENT_OFFSET`] (alternately `+` and `−`), [`Planner::feedback`]: interval 0's
//!   right-hand side ([`crate::ocp::SmoothTranscription::initial_state_step`], which also sets the
//!   new `z_0`) and [`crate::solver::Ipm::feedback`] (one back-substitution, the bound safeguard).
//!
//! Both are timed call by call (not in batches), so their maxima are those of single calls.

use super::{time_repeated, CaseResult, Timing};
use crate::model::NX;
use crate::mpc::{Plan, Planner, PlannerSettings};
use crate::ocp::OcpConfig;
use crate::solver::{Preparation, Silent, SolverStatus};
use std::hint::black_box;

/// The measured state's offset from the predicted one (SI: m, m, rad, rad, m/s, m/s, rad/s, rad/s):
/// a millimetre and a milliradian, a centimetre per second and a centiradian per second.
pub const MEASUREMENT_OFFSET: [f64; NX] = [1e-3, -1e-3, 1e-3, -1e-3, 1e-2, -1e-2, 1e-2, -1e-2];

/// Why the feedback cases could not run.
#[derive(Debug, thiserror::Error)]
pub enum FeedbackBenchError {
    /// The solve before the preparation did not converge.
    #[error("the solve before the preparation ended `{0}`")]
    NotConverged(&'static str),
    /// The KKT matrix at the solution could not be factorised with the right inertia.
    #[error("the preparation failed at the solution")]
    Preparation,
}

/// `prepare/<name>` and `feedback/<name>` at the solution `plan` of `cfg`; `repeat` preparations and
/// `repeat_feedback` feedbacks, each after one untimed warm-up call.
pub fn advanced_step(
    name: &str,
    cfg: OcpConfig,
    plan: &Plan,
    repeat: usize,
    repeat_feedback: usize,
) -> Result<[CaseResult; 2], super::BenchError> {
    let settings = PlannerSettings::default();
    let mut planner = Planner::new(cfg, &settings)?;
    let solved = planner.solve_warm_start(&plan.shifted(cfg.intervals), &settings, &mut Silent)?;
    if solved.status() != SolverStatus::Converged {
        return Err(FeedbackBenchError::NotConverged(solved.status().name()).into());
    }
    let mut failure = None;
    let prepare = time_repeated(repeat, || match planner.prepare_feedback(&settings) {
        Ok(Preparation::Ready { .. }) => {}
        Ok(Preparation::Failed) => failure = Some(FeedbackBenchError::Preparation.into()),
        Err(e) => failure = Some(e.into()),
    });
    let predicted = cfg.initial_state;
    let mut sign = 1.0;
    let feedback = time_repeated(repeat_feedback, || {
        sign = -sign;
        let z0: [f64; NX] = std::array::from_fn(|i| predicted[i] + sign * MEASUREMENT_OFFSET[i]);
        // The prepared plan was solved for the predicted state.
        planner.transcription_mut().set_initial_state(&predicted);
        match planner.feedback(&z0) {
            Ok(info) => {
                black_box(info);
            }
            Err(e) => failure = Some(e.into()),
        }
    });
    if let Some(e) = failure {
        return Err(e);
    }
    let row = |case: String, ms: &[f64]| CaseResult {
        case,
        iterations: None,
        ms: Timing::of(ms),
        objective: None,
    };
    Ok([
        row(format!("prepare/{name}"), &prepare),
        row(format!("feedback/{name}"), &feedback),
    ])
}

/// `rti_feedback/closed_loop` and `rti_prepare/closed_loop`: every feedback phase and every
/// preparation of `loops` task-1 closed loops on the exact plant (after one untimed warm-up loop)
/// with the real-time iteration ([`crate::mpc::Scheme::Rti`], default settings: one Newton step per
/// sample); the objective column holds the last loop's final error.
pub fn rti_closed_loop(loops: usize) -> Result<[CaseResult; 2], super::BenchError> {
    use crate::mpc::{self, ClosedLoopProblem, MpcSettings, Scheme};
    let problem = ClosedLoopProblem {
        ocp: super::task1(),
        plant: crate::model::Params::default(),
    };
    let mut settings = MpcSettings::default();
    settings.controller.scheme = Scheme::Rti;
    mpc::run(&problem, &settings, &mut Silent)?;
    let (mut feedback, mut prepare) = (Vec::new(), Vec::new());
    let mut last_error = f64::NAN;
    for _ in 0..loops.max(1) {
        let r = mpc::run(&problem, &settings, &mut Silent)?;
        feedback.extend(r.steps.iter().filter(|s| s.feedback).map(|s| s.solve_ms));
        prepare.extend(r.steps.iter().filter_map(|s| s.prepare_ms));
        last_error = super::final_error(&problem.ocp, &r.plant.state());
    }
    let row = |case: &str, ms: &[f64]| CaseResult {
        case: case.to_owned(),
        iterations: None,
        ms: Timing::of(ms),
        objective: Some(last_error),
    };
    Ok([
        row("rti_feedback/closed_loop", &feedback),
        row("rti_prepare/closed_loop", &prepare),
    ])
}
