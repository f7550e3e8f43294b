//! The real-time iteration ([`Scheme::Rti`]): [`Controller::prepare`] and [`Controller::feedback`].
//!
//! As in acados' RTI, the work of a step is split at the moment the measurement arrives. The
//! measured state `z_0` is a parameter of the step's NLP that enters only interval 0's defect
//! constraints (`crate::ocp::sensitivity`), so the time-critical part can be prepared before it is
//! known. For an interior-point solver the natural relative is the *advanced-step* controller of
//! Zavala and Biegler (2009):
//!
//! * **Preparation** (after the command of step `k` has been sent, while the robot executes it):
//!   the plan in use is shifted (shrinking horizon) or rolled (receding) to step `k + 1`, the
//!   problem of step `k + 1` is set up for the *predicted* state `ẑ_{k+1}` (node `z_1` of the plan
//!   in use, i.e. the model's prediction under the command just sent) at the predicted time
//!   `t_k + h`, and the KKT matrix is linearised and factorised
//!   ([`crate::solver::Ipm::prepare_feedback_at`]) at a point chosen by
//!   [`ControllerSettings::rti_iterations`](super::ControllerSettings::rti_iterations):
//!   - `Some(0)` (default, Diehl's RTI): the shifted plan itself, at the barrier parameter the
//!     last solve ended with; no solver iteration at all;
//!   - `Some(k)`: the iterate after at most `k` iterations of the warm solve from the shifted plan
//!     (its filter line search globalises them), at that solve's barrier parameter;
//!   - `None` (Zavala and Biegler's advanced step): that warm solve run to convergence.
//! * **Feedback** (once `z_{k+1}` is measured): ONE back-substitution on the prepared
//!   factorisation ([`crate::solver::sensitivity`]) with the right-hand side of the change `ẑ → z`
//!   (interval 0's constraint change and its Lagrangian-gradient change). With `Some(0)` the
//!   prepared point's own barrier-KKT residual is added: the step is the Newton step of the barrier
//!   problem for the measured state, so over the samples the plans converge as Newton's method
//!   does while the measurements move them (Diehl's RTI). With `Some(k)` and `None` the prepared
//!   point is the solve's iterate and the feedback is the *tangential predictor* alone, exact to
//!   `O(|z − ẑ|²)` at a converged preparation; a capped solve's remaining residual is left to the
//!   next preparation, whose line search globalises its steps. (Adding it, i.e. an unglobalised
//!   Newton step after the capped ones, was measured to drift: on the 50 Hz figure-eight the plans'
//!   cost grew a thousandfold within 0.2 s of a braking phase and the preparations stalled, 25
//!   cold re-solves in 60 s with 3 iterations from μ = 1e-4; with the tangent step none with 5.)
//!   Its first
//!   control is realised and returned; its primal-dual point becomes the plan in use, from which
//!   the next preparation starts. No solve, no factorisation, no allocation.
//!
//! **Barrier and bounds over the iterations.** The barrier parameter is held within a sample
//! (the feedback linearises the complementarity products `s_i z_i` about the prepared `μ`, so it
//! steps towards that central path) and changes only through the preparations' solves: with
//! `Some(0)` it stays at the value the last solve (step 0, or a converged step after a failed
//! preparation) ended with; with `Some(k)` each preparation starts at
//! [`ControllerSettings::rti_barrier`](super::ControllerSettings::rti_barrier) (default the warm
//! settings' `μ₀`, 1e-4) and a few iterations rarely lower it, so the plans sit on the central
//! path at about that `μ` (a larger one keeps the capped iterates away from the bounds where the
//! brake's bilinear term makes the Hessian indefinite: the 50 Hz figure-eight runs at 1e-3);
//! with `None` each ends at the converged solve's `μ`. Bounds are never violated: the
//! feedback keeps every bound slack and bound multiplier at least `1 − τ_min` of its prepared
//! value per component (its fraction to the boundary), and a preparation's solve pushes its start
//! inside by the warm bound push. An active bound stays active to first order, and a change of
//! the active set is the preparations' business (the line-searched iterations of `Some(k)` and
//! `None` handle it; `Some(0)` only by the clipped Newton steps).
//!
//! Measured (`slipmpc run`, `bench`): on the paper's tasks `Some(0)` reproduces the converged
//! scheme's closed loops (final error 0.00372 / 0.00892, motor energy 289.85 / 306.24) with a
//! preparation of ~0.2 ms at N = 80; on the receding-horizon figure-eight it doubles the motor
//! energy (a clipped Newton step per sample does not follow the moving active set), where
//! `Some(3)` is within 0.1 % of the converged scheme's energy and lateral error (20 Hz); at 50 Hz
//! `Some(3)` from `rti_barrier = 1e-3` is within 0.3 % of it with no cold step after step 0.
//!
//! **When there is nothing prepared** the feedback is the converged scheme's step (warm start,
//! guard, candidates, fallback): at step 0 (no plan to shift yet; a deployment computes it before
//! the robot starts), when the preparation's solve failed (stalled, numerical failure; or, for
//! `None`, did not converge) or its KKT matrix could not be factorised with the right inertia, when the feedback's control is not finite, and for a step
//! with injected faults. The model the feedback plans with is the prepared one; a friction
//! estimate learnt from the measurement (`adapt_friction`) enters at the next preparation.
//!
//! **Under a step budget** ([`ControllerSettings::step_budget`](super::ControllerSettings::step_budget))
//! a step's feedback and the preparation after it share the budget: the preparation's solve runs
//! under a deadline at `start + budget − feedback time − reserve` (the reserve, for the
//! factorisation after the solve, learnt from the previous preparation), a solve that runs out is
//! still prepared at its iterate (status `time_limit`, as `iteration_limit` for `Some(k)`), and the
//! preparation after step 0 is not budgeted (step 0 is not). Measured on the 50 Hz figure-eight
//! with a 2 ms budget: from `rti_barrier = 1e-3` the iterations that fit keep the plans (no
//! fallback); from 1e-4 they do not (about four fit, five are needed), and the run falls back
//! step after step.
//!
//! The preparation assumes the next feedback comes at `t_k + h` (the tracking reference is set up
//! for that time).

use super::{control_of, shift, Command, Controller, Horizon, Scheme};
use crate::model::{Params, NX};
use crate::mpc::closed_loop::MpcError;
use crate::mpc::planner::Plan;
use crate::ocp::OcpConfig;
use crate::solver::{Deadline, Preparation, Silent, SolverStatus};
use std::time::{Duration, Instant};

/// A preparation for the next step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Prepared {
    /// The step it serves.
    k: usize,
    /// Its planner.
    index: usize,
    /// The predictor's model it was solved with.
    model: Params,
    /// The status of the preparation's solve (`iteration_limit` without one).
    status: SolverStatus,
}

impl Controller {
    /// The real-time iteration's preparation of the next step (module docs): shift, warm solve for
    /// the predicted state, derivatives and factorisation. A no-op with [`Scheme::Converged`],
    /// before the first step and after the last; when it does not succeed, the next
    /// [`Controller::feedback`] is a converged step. Records its time in the command's
    /// `prepare_ms`.
    pub fn prepare(&mut self) -> Result<(), MpcError> {
        self.prepared = None;
        if self.settings.scheme != Scheme::Rti {
            return Ok(());
        }
        let start = Instant::now();
        let k = self.memory.k;
        let n = self.ocp.intervals;
        let remaining = match self.settings.horizon {
            Horizon::Shrinking if k >= n => return Ok(()),
            Horizon::Shrinking => n - k,
            Horizon::Receding => n,
        };
        let Some(&predicted) = self.command.plan_states().get(1) else {
            return Ok(());
        };
        let config = OcpConfig {
            intervals: remaining,
            horizon: self.ocp.step() * remaining as f64,
            initial_state: predicted,
            params: self.current_model(),
            ..self.ocp
        };
        let index = self.planners.len().min(remaining) - 1;
        self.load_problem(index, &config, self.command.t + self.ocp.step());
        let Some((plan, _)) = self.memory.prev.as_ref() else {
            return Ok(());
        };
        shift(self.settings.horizon, plan, remaining, &mut self.warm_start);
        let deadline = self.preparation_deadline(start);
        let planner = &mut self.planners[index];
        let (status, preparation) = match self.settings.rti_iterations {
            Some(0) => {
                let mu = self.memory.barrier;
                let settings = &self.settings.planner;
                let prep = planner.prepare_feedback_from(&self.warm_start, settings, mu)?;
                (SolverStatus::IterationLimit, Some(prep))
            }
            capped => {
                planner.set_deadline(deadline);
                let settings = &self.rti_planner;
                let candidate = &mut self.candidate;
                planner.solve_warm_start_into(
                    &self.warm_start,
                    settings,
                    &mut Silent,
                    candidate,
                )?;
                let status = candidate.status();
                // A capped preparation may end at its cap or at the step budget.
                let usable = status == SolverStatus::Converged
                    || (capped.is_some()
                        && matches!(
                            status,
                            SolverStatus::IterationLimit | SolverStatus::TimeLimit
                        ));
                self.memory.barrier = planner.barrier_parameter();
                let prep = usable
                    .then(|| planner.prepare_feedback(settings))
                    .transpose()?;
                self.memory
                    .preparation_budget
                    .learn(planner.deadline(), Instant::now());
                planner.set_deadline(None);
                (status, prep)
            }
        };
        if let Some(Preparation::Ready { .. }) = preparation {
            self.prepared = Some(Prepared {
                k,
                index,
                model: config.params,
                status,
            });
        }
        self.command.prepare_ms = Some(start.elapsed().as_secs_f64() * 1e3);
        Ok(())
    }

    /// The deadline of a preparation that started at `start` under
    /// [`ControllerSettings::step_budget`](super::ControllerSettings::step_budget): the step's
    /// feedback and preparation share the budget, the preparation keeping a reserve for its
    /// factorisation after the solve (learnt from the previous preparation). The preparation after
    /// step 0 is not budgeted (step 0 is not) but is timed, with a deadline an hour away.
    fn preparation_deadline(&self, start: Instant) -> Option<Deadline> {
        let budget = self.settings.step_budget?;
        let estimate = self.memory.preparation_budget;
        let available = match self.command.k {
            0 => Duration::from_secs(3600),
            _ => {
                let spent = Duration::from_secs_f64(self.command.solve_ms.max(0.0) / 1e3);
                budget.saturating_sub(spent + estimate.reserve)
            }
        };
        Some(Deadline::new(start + available, estimate.iteration))
    }

    /// The command for the measured state `z` at time `t`: with a preparation for this step, the
    /// real-time iteration's feedback (one back-substitution, module docs); otherwise (the
    /// converged scheme, step 0, a failed preparation, injected faults) the converged step.
    pub fn feedback(&mut self, t: f64, z: &[f64; NX]) -> Result<&Command, MpcError> {
        let prepared = self.prepared.take().filter(|p| p.k == self.memory.k);
        match prepared {
            Some(p) if !self.faults.any() => self.feedback_step(p, t, z)?,
            _ => self.converged(t, z)?,
        }
        Ok(&self.command)
    }

    /// The converged step, keeping the barrier parameter its solve ended with.
    fn converged(&mut self, t: f64, z: &[f64; NX]) -> Result<(), MpcError> {
        let remaining = match self.settings.horizon {
            Horizon::Shrinking => self.ocp.intervals.saturating_sub(self.memory.k),
            Horizon::Receding => self.ocp.intervals,
        };
        self.converged_step(t, z)?;
        let index = self.planners.len().min(remaining.max(1)) - 1;
        self.memory.barrier = self.planners[index].barrier_parameter();
        Ok(())
    }

    /// The feedback phase on the preparation `p`.
    fn feedback_step(&mut self, p: Prepared, t: f64, z: &[f64; NX]) -> Result<(), MpcError> {
        let start = Instant::now();
        let mut problem = self.step_problem(z)?;
        problem.config.params = p.model;
        let planner = &mut self.planners[p.index];
        planner.feedback(&problem.config.initial_state)?;
        let point = planner.feedback_point();
        let plan = &mut self.candidate;
        copy(point.x, &mut plan.x);
        copy(point.lambda, &mut plan.lambda);
        copy(point.bound_duals.0, &mut plan.bound_duals.0);
        copy(point.bound_duals.1, &mut plan.bound_duals.1);
        plan.intervals = problem.config.intervals;
        plan.result.status = p.status;
        plan.result.iterations = 0;
        // The predicted cost (the other cost figures stay those of the last solve into this buffer).
        plan.objective = planner.transcription_mut().objective(&plan.x);
        if !control_of(&self.units, &plan.x)
            .iter()
            .all(|v| v.is_finite())
        {
            return self.converged(t, z);
        }
        let mut cmd = self.begin_command(t, &p.model);
        let chosen = std::mem::replace(&mut self.candidate, Plan::empty());
        self.adopt(Some(chosen), p.status, &problem.config, &mut cmd);
        cmd.feedback = true;
        cmd.cold = false;
        cmd.iterations = 0;
        cmd.solve_ms = start.elapsed().as_secs_f64() * 1e3;
        self.finish_command(cmd, &problem);
        Ok(())
    }
}

/// `to = from`, reusing `to`'s memory.
fn copy(from: &[f64], to: &mut Vec<f64>) {
    to.clear();
    to.extend_from_slice(from);
}
