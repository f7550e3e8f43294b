//! One step's search for its plan in the converged scheme ([`super::Controller`]'s `plan_step`):
//! the candidates in the order the module docs of [`super`] give (warm start, or the iterate of a
//! warm solve the step budget cut; the worker's offered plan; the restart, the cold schemes, the
//! rescue), each solve recorded in the step's [`Search`], which keeps the best converged plan.
//! [`StepSolves`] holds disjoint borrows of the controller's fields, so the candidates run without
//! a copy of the settings and a warm step allocates nothing.

use super::{background, shift, ControllerSettings, GuardMultiStart, Horizon, Memory};
use crate::mpc::closed_loop::{MpcError, StatusCounts};
use crate::mpc::planner::{Plan, Planner, PlannerSettings, WarmStart};
use crate::solver::{Silent, SolverStatus};
use std::time::Instant;

/// The state of one step's search for its plan.
#[derive(Debug)]
pub(super) struct Search {
    /// The best converged plan so far.
    pub(super) chosen: Option<Plan>,
    /// Candidates beyond the warm solve are wanted (the command's `cold`).
    pub(super) cold: bool,
    /// Solver iterations of the step so far.
    pub(super) iterations: usize,
    /// Status of the step's last solve.
    pub(super) last_status: SolverStatus,
}

impl Search {
    /// Nothing chosen, and cold until a warm plan within the guard says otherwise.
    pub(super) fn new() -> Self {
        Self {
            chosen: None,
            cold: true,
            iterations: 0,
            last_status: SolverStatus::NumericalFailure,
        }
    }

    /// Records the solve that ended with `plan`: its iterations, its status as the step's last,
    /// and that status in `failed` (which counts only the solves that did not converge).
    pub(super) fn record(&mut self, plan: &Plan, failed: &mut StatusCounts) {
        self.iterations += plan.result.iterations;
        self.last_status = plan.status();
        failed.add(self.last_status);
    }

    /// Whether `plan` converged below the chosen plan's cost (or nothing is chosen yet).
    pub(super) fn improves(&self, plan: &Plan) -> bool {
        plan.status() == SolverStatus::Converged
            && self
                .chosen
                .as_ref()
                .is_none_or(|c| plan.objective < c.objective)
    }

    /// Records the solve that ended with `plan` and chooses the plan when it improves on the
    /// chosen one; otherwise hands it back.
    pub(super) fn offer(&mut self, plan: Plan, failed: &mut StatusCounts) -> Option<Plan> {
        self.record(&plan, failed);
        if self.improves(&plan) {
            self.chosen = Some(plan);
            None
        } else {
            Some(plan)
        }
    }

    /// Whether the chosen plan is above the guard: nothing chosen, or its cost more than `guard`
    /// times the predicted cost of the plan in use (`prev`).
    pub(super) fn above_guard(&self, guard: f64, prev: Option<&(Plan, f64)>) -> bool {
        match (&self.chosen, prev) {
            (Some(c), Some((_, pobj))) => c.objective > guard * pobj,
            (Some(_), None) => false,
            (None, _) => true,
        }
    }
}

/// One step's solves: its [`Search`] and disjoint borrows of the controller's fields (the step's
/// planner, the planner settings, limited when faults are injected, the loop memory and the warm
/// path's buffers), so that the candidates run without a copy of the settings.
pub(super) struct StepSolves<'a> {
    pub(super) planner: &'a mut Planner,
    /// The planner settings of the step (warm solve, cold schemes, rescue).
    pub(super) settings: &'a PlannerSettings,
    /// The restart candidate's planner settings.
    pub(super) restart: Option<&'a PlannerSettings>,
    pub(super) controller: &'a ControllerSettings,
    pub(super) memory: &'a mut Memory,
    pub(super) warm_start: &'a mut WarmStart,
    pub(super) candidate: &'a mut Plan,
    /// See `Controller::resume`.
    pub(super) resume: &'a mut Plan,
    /// The step's intervals.
    pub(super) remaining: usize,
    /// The command's count of the solves that did not converge.
    pub(super) failed: &'a mut StatusCounts,
    pub(super) search: Search,
}

impl StepSolves<'_> {
    /// The warm candidate (with a warm start and a plan in use): the hard stage from the shifted
    /// plan in use or, when the budget cut the last step's warm solve, from that solve's iterate.
    /// A converged plan is chosen, the step turning cold when it is above the guard (shrinking
    /// horizon only); an iterate the budget cut is kept in `resume` for the next step.
    pub(super) fn warm_candidate(&mut self) -> Result<(), MpcError> {
        let horizon = self.controller.horizon;
        let memory = &mut *self.memory;
        let (true, Some((pplan, pobj))) = (self.controller.warm_start, memory.prev.as_ref()) else {
            return Ok(());
        };
        // The last step's warm solve, cut by the budget, resumes where it stopped.
        let resumed = memory.resume.take() == Some(memory.k.wrapping_sub(1));
        let base = if resumed { &*self.resume } else { pplan };
        shift(horizon, base, self.remaining, self.warm_start);
        let plan = &mut *self.candidate;
        self.planner
            .solve_warm_start_into(self.warm_start, self.settings, &mut Silent, plan)?;
        self.search.record(plan, self.failed);
        if plan.status() == SolverStatus::TimeLimit && plan.x.iter().all(|v| v.is_finite()) {
            std::mem::swap(plan, self.resume);
            memory.resume = Some(memory.k);
        } else if plan.status() == SolverStatus::Converged {
            // The guard is a shrinking-horizon test (there the optimal cost-to-go does not
            // grow); a receding window's cost moves with the reference and the new tail.
            let guard = self.controller.guard_ratio;
            let within_guard = horizon == Horizon::Receding || plan.objective <= guard * pobj;
            self.search.cold = !within_guard;
            self.search.chosen = Some(std::mem::replace(plan, Plan::empty()));
        }
        Ok(())
    }

    /// Takes the plan the background worker finished, when it is for this step (or, shrinking, an
    /// earlier one) and below the chosen plan's cost: the warm solve from it is chosen when it
    /// converges below the chosen plan's cost, the step then cold when above the guard.
    pub(super) fn take_offered(
        &mut self,
        worker: Option<&mut background::Worker>,
    ) -> Result<(), MpcError> {
        let finished = worker.and_then(|w| w.take()).transpose()?;
        let shrinking = self.controller.horizon == Horizon::Shrinking;
        let k = self.memory.k;
        let Some(offered) = finished
            .filter(|o| o.step == k || (shrinking && o.step < k))
            .and_then(|o| o.plan)
            .filter(|p| {
                in_time(self.planner)
                    && self
                        .search
                        .chosen
                        .as_ref()
                        .is_none_or(|c| p.objective < c.objective)
            })
        else {
            return Ok(());
        };
        // The worker's plan for the predicted state (shifted to this step when it came late),
        // corrected for the measured one.
        let mut start = WarmStart {
            x: Vec::new(),
            duals: None,
        };
        offered.shift_into(self.remaining, &mut start);
        let mut plan = Plan::empty();
        self.planner
            .solve_warm_start_into(&start, self.settings, &mut Silent, &mut plan)?;
        self.search.record(&plan, self.failed);
        if self.search.improves(&plan) {
            self.search.chosen = Some(plan);
            let guard = self.controller.guard_ratio;
            self.search.cold =
                shrinking && self.search.above_guard(guard, self.memory.prev.as_ref());
        }
        Ok(())
    }

    /// What the worker gets at the step's end (`Controller::launch`) instead of this step running
    /// its cold candidates; `None` when the step runs them itself or needs none.
    pub(super) fn deferral(&self, worker: Option<&background::Worker>) -> Option<(Vec<f64>, f64)> {
        // When the guard fires on a converged warm plan, its candidates go to the worker (if idle):
        // the restart's guess (the plan in use shifted to the next step) and the guard's baseline.
        let horizon = self.controller.horizon;
        let next_intervals = match horizon {
            Horizon::Shrinking => self.remaining - 1,
            Horizon::Receding => self.remaining,
        };
        match (worker, self.memory.prev.as_ref()) {
            (Some(w), Some((pplan, pobj)))
                if self.search.cold
                    && self.search.chosen.is_some()
                    && !w.busy()
                    && next_intervals > 0 =>
            {
                let mut guess = WarmStart {
                    x: Vec::new(),
                    duals: None,
                };
                shift(horizon, pplan, next_intervals, &mut guess);
                Some((guess.x, *pobj))
            }
            _ => None,
        }
    }

    /// The cold candidates, each only while the deadline allows a solve: the restart from the
    /// shifted plan in use; while the chosen plan is above the guard, the cold schemes; when
    /// nothing converged, the planner's rescue.
    pub(super) fn cold_candidates(&mut self) -> Result<(), MpcError> {
        let guard = self.controller.guard_ratio;
        let mut run_schemes = true;
        if let (true, true, Some(restart), Some((pplan, _))) = (
            in_time(self.planner),
            self.controller.warm_start,
            self.restart,
            self.memory.prev.as_ref(),
        ) {
            // The cheapest candidate first: the shifted plan without its multipliers, re-centred.
            shift(
                self.controller.horizon,
                pplan,
                self.remaining,
                self.warm_start,
            );
            let plan = self
                .planner
                .solve_warm(&self.warm_start.x, restart, &mut Silent)?;
            self.search.offer(plan, self.failed);
            run_schemes = self.search.above_guard(guard, self.memory.prev.as_ref());
        }
        if run_schemes && in_time(self.planner) {
            self.cold_schemes()?;
        }
        if self.memory.k == 0 && in_time(self.planner) {
            self.multistart_candidate(self.controller.step0_starts)?;
        } else if run_schemes
            && in_time(self.planner)
            && self.search.above_guard(guard, self.memory.prev.as_ref())
        {
            self.multistart_candidate(self.controller.guard_starts)?;
        }
        if self.search.chosen.is_none() && run_schemes && in_time(self.planner) {
            // Both cold candidates failed: the planner's rescue schemes before a fallback.
            if let Some(plan) = self.planner.solve_rescue(self.settings, &mut Silent)? {
                self.search.offer(plan, self.failed);
            }
        }
        Ok(())
    }

    /// The cold schemes: the paper's; when its plan is still above the guard (a worse local
    /// optimum of the nonconvex OCP), the scheme with the other penalty form as a second
    /// candidate. At the first step, the first finite attempt is kept when nothing converges.
    fn cold_schemes(&mut self) -> Result<(), MpcError> {
        let guard = self.controller.guard_ratio;
        let settings = self.settings;
        // A very stiff brake: the brake-gain continuation first (`mpc::planner`'s rescue).
        if self.planner.brake_continuation_first(settings) {
            if let Some(plan) = self
                .planner
                .solve_brake_continuation(settings, &mut Silent)?
            {
                self.search.offer(plan, self.failed);
            }
            if !self.search.above_guard(guard, self.memory.prev.as_ref()) {
                return Ok(());
            }
        }
        let alternative = background::alternative_scheme(&settings.scheme);
        for (attempt, scheme) in [&settings.scheme, &alternative].into_iter().enumerate() {
            let plan = self.planner.solve_scheme(scheme, &mut Silent)?;
            let memory = &mut *self.memory;
            if let Some(plan) = self.search.offer(plan, self.failed) {
                if self.search.chosen.is_none()
                    && memory.k == 0
                    && memory.first_plan.is_none()
                    && plan.x.iter().all(|v| v.is_finite())
                {
                    // Nothing to fall back on at the first step: keep the attempt.
                    memory.first_plan = Some(plan);
                }
            }
            if !self.search.above_guard(guard, memory.prev.as_ref())
                || attempt == 1
                || !in_time(self.planner)
            {
                break;
            }
        }
        Ok(())
    }
}

impl StepSolves<'_> {
    /// The multi-start of the first step ([`ControllerSettings::step0_starts`]) or of the guard's
    /// cold re-solves ([`ControllerSettings::guard_starts`], recorded in the memory): its winner,
    /// re-solved warm on the step's planner (so that the planner holds the plan it offers), is a
    /// candidate. Shrinking horizon without tracking only (a fresh planner has no tracking term).
    fn multistart_candidate(&mut self, starts: usize) -> Result<(), MpcError> {
        if starts <= 1
            || self.controller.tracking.is_some()
            || self.controller.horizon != Horizon::Shrinking
        {
            return Ok(());
        }
        let config = *self.planner.transcription().config();
        let multi = crate::mpc::multistart::MultiStartSettings {
            starts,
            ..Default::default()
        };
        let Ok(m) = crate::mpc::multistart::solve(config, self.settings, &multi) else {
            return Ok(());
        };
        if self.memory.k > 0 {
            let converged = |c: &&crate::mpc::multistart::Candidate| {
                c.status == Some(SolverStatus::Converged) && c.objective.is_finite()
            };
            self.memory.guard_multistarts.push(GuardMultiStart {
                k: self.memory.k,
                best: m
                    .candidates
                    .iter()
                    .filter(converged)
                    .map(|c| c.objective)
                    .reduce(f64::min),
                winner: m.candidates[m.winner].name.clone(),
            });
        }
        if m.winner == 0 {
            return Ok(()); // the paper's start: the cold scheme's plan, already a candidate
        }
        let w = &m.plan;
        let start = WarmStart {
            x: w.x.clone(),
            duals: Some((
                w.lambda.clone(),
                w.bound_duals.0.clone(),
                w.bound_duals.1.clone(),
            )),
        };
        let plan = self
            .planner
            .solve_warm_start(&start, self.settings, &mut Silent)?;
        self.search.offer(plan, self.failed);
        Ok(())
    }
}

/// Whether a solve can still start under the planner's deadline (always, without one).
fn in_time(planner: &Planner) -> bool {
    planner.deadline().is_none_or(|d| !d.passed(Instant::now()))
}
