//! The guard's expensive candidates on a second core ([`super::ControllerSettings::background_candidates`]).
//!
//! When the guard fires at step `k` on a converged warm plan (its cost grew by more than the guard
//! ratio: a worse local optimum), the restart and the cold schemes cost ten to a hundred warm
//! solves. With this option the step does not run them: it adopts the warm plan at once and hands
//! the candidates to a worker thread owned by the controller, which has its own planners (built on
//! the thread once, when the controller is built) and runs with no deadline. A warm solve that
//! failed (or ran out of a step budget) keeps the candidates in the step, as without the option:
//! its fallback is the shifted converged plan, and the worker would otherwise be relaunched on
//! every step of a run of fallbacks, competing with the steps for the machine's cores.
//!
//! # Which problem the worker solves
//!
//! The problem of step `k + 1` **for the predicted state**: `ẑ_{k+1}`, node 1 of the plan adopted at
//! step `k` (the state the robot reaches if the model is right and the command applied), on the
//! next step's horizon (`N − k − 1` intervals, shrinking; the same window at `t + h`, receding),
//! with the step's model. The restart starts from the plan in use *before* step `k` shifted by two
//! intervals (the guess step `k`'s own restart would have used, one interval further); the cold
//! schemes follow while its plan is above the guard against the cost `J_{k−1}` of the plan in use
//! before step `k` (the baseline step `k`'s guard used; the optimal cost-to-go does not grow).
//! The worker returns its best converged plan `P̂`.
//!
//! # What step `k + 1` does with it
//!
//! Step `k + 1` first solves its warm candidate as usual (cost `J_w`). If the worker has finished
//! and `P̂` is for this step, the guard's candidate rule decides: when `P̂` converged and
//! `Ĵ < J_w` (or the warm solve failed), the hard stage is warm-started from `P̂` with its
//! multipliers for the *measured* state `z_{k+1}`; its plan replaces the warm one when it converges
//! with a lower cost. So the plan used is always a solution of the measured state's problem (a plan
//! for `ẑ` is never applied as such), and the correction costs a few warm iterations since
//! `z_{k+1} ≈ ẑ_{k+1}`. The step is then cold (and may launch the worker again) when the plan it
//! keeps is still above the guard. A result that arrives after step `k + 1` (the worker shares the
//! machine) is taken at the first step that finds it, shifted to that step's horizon (shrinking;
//! receding, it is dropped), and compared by its own cost, which then also counts the intervals
//! already run (a conservative test). While the worker is busy a cold step runs its candidates
//! itself, as without the option.
//!
//! # What it does not do (task 1, measured)
//!
//! The plan taken at step `k + 1` cannot undo the control of the warm plan applied at step `k`.
//! At step 1 of task 1 that control alone costs the closed loop: with the warm plan at step 1
//! (119.56) and the lower optimum from step 2 on, the run ends with closed-loop cost 126.77 and
//! motor energy 418.67, against 88.14 and 289.85 when step 1 uses the restart's 85.48; and from
//! step 2 on the warm solve finds the lower optimum by itself (70.79). With a 5 ms budget step 1's
//! warm solve does not converge in time, the step falls back on the step-0 plan, and the option
//! does not engage.

use super::super::planner::{Plan, PlanError, Planner, PlannerSettings};
use crate::model::NX;
use crate::ocp::OcpConfig;
use crate::solver::{ContinuationSettings, Silent, SolverStatus};
use std::sync::mpsc::{channel, Receiver, Sender, TryRecvError};
use std::thread::JoinHandle;

/// The candidates of one predicted step.
#[derive(Debug)]
pub(super) struct Job {
    /// The step the plan is for.
    pub step: usize,
    /// Index of the planner (as in the controller's `planners`).
    pub index: usize,
    /// The predicted step's problem (its initial state the predicted one).
    pub config: OcpConfig,
    /// The reference at the plan's nodes (tracking; empty otherwise).
    pub reference_nodes: Vec<[f64; NX]>,
    /// The restart's guess.
    pub guess: Vec<f64>,
    /// The guard's baseline cost.
    pub baseline: f64,
}

/// The worker's answer to a [`Job`].
#[derive(Debug)]
pub(super) struct Outcome {
    /// The step the plan is for.
    pub step: usize,
    /// The best converged plan, if any.
    pub plan: Option<Plan>,
}

/// What the worker needs beside the jobs.
#[derive(Debug, Clone)]
pub(super) struct WorkerSettings {
    /// The planners' configurations (one per index).
    pub configs: Vec<OcpConfig>,
    /// The planner settings (cold schemes).
    pub planner: PlannerSettings,
    /// The restart candidate's settings (`None`: cold schemes only).
    pub restart: Option<PlannerSettings>,
    /// The guard ratio.
    pub guard_ratio: f64,
    /// The tracking weights (tracking only).
    pub tracking_weights: Option<[f64; NX]>,
}

/// The worker thread and its channels.
#[derive(Debug)]
pub(super) struct Worker {
    jobs: Option<Sender<Job>>,
    results: Receiver<Result<Outcome, PlanError>>,
    handle: Option<JoinHandle<()>>,
    busy: bool,
    /// An outcome received by [`Worker::wait`].
    #[cfg(test)]
    parked: Option<Result<Outcome, PlanError>>,
}

impl Worker {
    /// Starts the thread and waits until it has built its planners (so that the building does not
    /// compete with the first steps for a core).
    pub fn spawn(settings: WorkerSettings) -> Result<Self, PlanError> {
        let (jobs, job_rx) = channel::<Job>();
        let (result_tx, results) = channel();
        let (ready_tx, ready) = channel();
        let handle = std::thread::spawn(move || {
            let built: Result<Vec<Planner>, PlanError> = settings
                .configs
                .iter()
                .map(|c| Planner::new(*c, &settings.planner))
                .collect();
            let mut planners = match built {
                Ok(p) => {
                    let _ = ready_tx.send(Ok(()));
                    p
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return;
                }
            };
            for job in job_rx {
                let outcome = solve(&mut planners[job.index], &settings, job);
                if result_tx.send(outcome).is_err() {
                    break;
                }
            }
        });
        let mut worker = Self {
            jobs: Some(jobs),
            results,
            handle: Some(handle),
            busy: false,
            #[cfg(test)]
            parked: None,
        };
        match ready.recv() {
            Ok(Ok(())) => Ok(worker),
            Ok(Err(e)) => Err(e),
            // The thread answers before it ends unless it panicked: pass the panic on.
            Err(_) => match worker.handle.take().map(JoinHandle::join) {
                Some(Err(panic)) => std::panic::resume_unwind(panic),
                _ => unreachable!("the worker answers before it ends"),
            },
        }
    }

    /// Whether a job is running (or its result not yet taken).
    pub fn busy(&self) -> bool {
        self.busy
    }

    /// Hands a job to the worker (when idle).
    pub fn launch(&mut self, job: Job) {
        if let Some(tx) = &self.jobs {
            self.busy = tx.send(job).is_ok();
        }
    }

    /// The finished job's outcome, if any (without waiting).
    pub fn take(&mut self) -> Option<Result<Outcome, PlanError>> {
        if !self.busy {
            return None;
        }
        #[cfg(test)]
        if let Some(r) = self.parked.take() {
            self.busy = false;
            return Some(r);
        }
        match self.results.try_recv() {
            Ok(r) => {
                self.busy = false;
                Some(r)
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.busy = false;
                None
            }
        }
    }

    /// Waits for the running job and keeps its outcome for [`Worker::take`] (tests: a
    /// deterministic hand-over).
    #[cfg(test)]
    pub fn wait(&mut self) {
        if self.busy && self.parked.is_none() {
            self.parked = self.results.recv().ok();
        }
    }

    /// Waits for a running job and drops its outcome (the run was reset).
    pub fn discard(&mut self) {
        #[cfg(test)]
        if self.parked.take().is_some() {
            self.busy = false;
        }
        if self.busy {
            let _ = self.results.recv();
            self.busy = false;
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the job channel ends the thread's loop after its current job.
        self.jobs = None;
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

/// The cold scheme with the other penalty form (the guard's second cold candidate).
pub(super) fn alternative_scheme(scheme: &ContinuationSettings) -> ContinuationSettings {
    use crate::solver::PenaltyForm;
    ContinuationSettings {
        form: match scheme.form {
            PenaltyForm::PrimalDual => PenaltyForm::Primal,
            PenaltyForm::Primal => PenaltyForm::PrimalDual,
        },
        ..scheme.clone()
    }
}

/// The restart, then the cold schemes while the best plan is above the guard.
fn solve(planner: &mut Planner, s: &WorkerSettings, job: Job) -> Result<Outcome, PlanError> {
    let tr = planner.transcription_mut();
    tr.set_initial_state(&job.config.initial_state);
    tr.set_params(job.config.params);
    if let Some(w) = &s.tracking_weights {
        tr.set_tracking(w, &job.reference_nodes);
    }
    let mut best: Option<Plan> = None;
    let consider = |plan: Plan, best: &mut Option<Plan>| {
        if plan.status() == SolverStatus::Converged
            && best.as_ref().is_none_or(|b| plan.objective < b.objective)
        {
            *best = Some(plan);
        }
    };
    if let Some(restart) = &s.restart {
        consider(
            planner.solve_warm(&job.guess, restart, &mut Silent)?,
            &mut best,
        );
    }
    let above = |b: &Option<Plan>| {
        b.as_ref()
            .is_none_or(|b| b.objective > s.guard_ratio * job.baseline)
    };
    let alternative = alternative_scheme(&s.planner.scheme);
    for scheme in [&s.planner.scheme, &alternative] {
        if !above(&best) {
            break;
        }
        consider(planner.solve_scheme(scheme, &mut Silent)?, &mut best);
    }
    Ok(Outcome {
        step: job.step,
        plan: best,
    })
}
