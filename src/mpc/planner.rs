//! The open-loop planner: one embedded OCP (transcription) and the solver memory for it.
//!
//! A cold plan is the paper's scheme from the zero guess (penalty stages `c4 = 1 … 1e4`, then the hard
//! stage); a warm plan is the hard stage alone from a given guess (the shifted previous solution).

use crate::ocp::{ConfigError, CostTerms, OcpConfig, SmoothTranscription};
use crate::solver::{
    Continuation, ContinuationResult, ContinuationSettings, Nlp, Observer, Settings, SolverError, SolverStatus,
};

/// Why a plan could not be attempted (bad input; a plan that did not converge is a status).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Solver(#[from] SolverError),
}

/// Settings of the planner.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerSettings {
    /// The cold scheme (penalty schedule, stage tolerances).
    pub scheme: ContinuationSettings,
    /// The hard solve of a warm-started plan. Default: [`Settings::default`] with `μ_0 = 1e-4` and a
    /// bound push of 1e-6, so a good guess is not pushed away from its active bounds.
    pub warm: Settings,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            scheme: ContinuationSettings::default(),
            warm: Settings { mu_init: 1e-4, bound_push: 1e-6, max_iterations: 100, ..Settings::default() },
        }
    }
}

/// A solved (or attempted) open-loop plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Number of intervals.
    pub intervals: usize,
    /// The NLP solution `[u_0, z_1, …, u_{N−1}, z_N]`.
    pub x: Vec<f64>,
    /// The objective `J` without any penalty term.
    pub objective: f64,
    /// Its terms.
    pub terms: CostTerms,
    /// `‖c‖∞` of the midpoint defects.
    pub max_defect: f64,
    /// 2-norm of `z_N − z_f` over the non-free components.
    pub final_error: f64,
    /// Solver report, per stage.
    pub result: ContinuationResult,
}

impl Plan {
    /// The scheme's status (the hard stage's).
    pub fn status(&self) -> SolverStatus {
        self.result.status
    }
}

/// One OCP and the solver memory for it, reused across solves of the same horizon length.
#[derive(Debug)]
pub struct Planner {
    transcription: SmoothTranscription,
    scheme: Continuation,
}

impl Planner {
    /// Builds the transcription and allocates the solver for it.
    pub fn new(config: OcpConfig, settings: &PlannerSettings) -> Result<Self, PlanError> {
        let mut transcription = SmoothTranscription::new(config)?;
        let scheme = Continuation::new(&mut transcription, settings.scheme.hessian)?;
        Ok(Self { transcription, scheme })
    }

    /// The transcription (to change the initial state or the model's parameters in place).
    pub fn transcription_mut(&mut self) -> &mut SmoothTranscription {
        &mut self.transcription
    }

    /// The transcription.
    pub fn transcription(&self) -> &SmoothTranscription {
        &self.transcription
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.transcription.config().intervals
    }

    fn finish(&mut self, result: ContinuationResult) -> Plan {
        let x = self.scheme.x().to_vec();
        let t = &mut self.transcription;
        let terms = t.cost_terms(&x);
        Plan {
            intervals: t.config().intervals,
            objective: t.objective(&x),
            terms,
            max_defect: t.max_defect(&x),
            final_error: t.final_error(&x),
            x,
            result,
        }
    }

    /// The paper's cold scheme from the zero guess.
    pub fn solve_cold(&mut self, settings: &PlannerSettings, observer: &mut dyn Observer) -> Result<Plan, PlanError> {
        self.solve_scheme(&settings.scheme, observer)
    }

    /// The cold scheme from the zero guess with explicit scheme settings.
    pub fn solve_scheme(
        &mut self,
        scheme: &ContinuationSettings,
        observer: &mut dyn Observer,
    ) -> Result<Plan, PlanError> {
        let x0 = self.transcription.zero_guess();
        let result = self.scheme.solve(&mut self.transcription, &x0, scheme, observer)?;
        Ok(self.finish(result))
    }

    /// The hard stage alone from `guess`.
    pub fn solve_warm(
        &mut self,
        guess: &[f64],
        settings: &PlannerSettings,
        observer: &mut dyn Observer,
    ) -> Result<Plan, PlanError> {
        let result = self.scheme.solve_hard(&mut self.transcription, guess, None, &settings.warm, observer)?;
        Ok(self.finish(result))
    }
}
