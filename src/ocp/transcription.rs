//! What the planner needs from a transcription, whichever friction law it uses.

use super::sensitivity::{initial_state_step_by_evaluation, InitialStateStep};
use super::smooth::AlphaBoundsError;
use super::{
    ComplementarityTranscription, CostTerms, Layout, OcpConfig, PulseTranscription, Scaling,
    SmoothTranscription,
};
use crate::model::{Params, NU, NX};
use crate::solver::Nlp;

/// A transcription of the embedded OCP: an [`Nlp`] plus the accessors of its solution.
///
/// The accessors that every transcription shares (the problem data, the layout, the units, the
/// cost, unpacking and shifting a solution) are provided; an implementation supplies the friction
/// law's own parts. The trait is sealed: its implementations are this module's.
pub trait Transcription: Nlp + std::fmt::Debug + Send + sealed::Staged {
    /// The problem data, in SI.
    fn config(&self) -> &OcpConfig {
        &self.stages().config
    }
    /// Where each stage's variables sit in `x`.
    fn layout(&self) -> &Layout {
        &self.stages().layout
    }
    /// The units the problem is solved in: `x` holds nondimensional values.
    fn scaling(&self) -> &Scaling {
        &self.stages().scaling
    }
    /// Overrides the bounds of `α_j` (e.g. to fix the brake schedule). Transcriptions that do not
    /// support it keep `[0, 1]` and answer [`AlphaBoundsError::Unsupported`].
    fn set_alpha_bounds(
        &mut self,
        _j: usize,
        _lower: f64,
        _upper: f64,
    ) -> Result<(), AlphaBoundsError> {
        Err(AlphaBoundsError::Unsupported)
    }
    /// Changes the measured state `z_0` (SI; patterns unchanged; does not allocate).
    fn set_initial_state(&mut self, z0: &[f64; NX]) {
        self.stages_mut().set_initial_state(z0);
    }
    /// Sets `z_0` to `z0` (SI) and writes the right-hand side of the solver's sensitivity step
    /// ([`crate::solver::Ipm::feedback`]) for the change from the current `z_0`, at the primal-dual
    /// point `(x, λ)` ([`super::sensitivity`]). The default evaluates the whole NLP twice and
    /// allocates; a transcription may evaluate interval 0 only.
    fn initial_state_step(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        z0: &[f64; NX],
        out: InitialStateStep<'_>,
    ) {
        initial_state_step_by_evaluation(self, x, lambda, z0, out)
    }
    /// Changes the predictor's parameters (SI; patterns and units unchanged), e.g. an adapted
    /// friction coefficient.
    fn set_params(&mut self, params: Params) {
        self.stages_mut().set_params(params);
    }
    /// Adds (or updates) the tracking stage cost `Σ_j w_j Σ_i q_i (z_j,i − r_j,i)²` with weights
    /// `weights` (SI) and reference nodes `r_0 … r_N` (SI); the terminal target becomes `r_N`.
    fn set_tracking(&mut self, weights: &[f64; NX], nodes: &[[f64; NX]]) {
        self.stages_mut().set_tracking(weights, nodes);
    }
    /// Nodes `z_0..z_N` (including the measured `z_0`) and controls `(α, u1, u2)` of a solution,
    /// in SI.
    fn unpack(&self, x: &[f64]) -> (Vec<[f64; NX]>, Vec<[f64; NU]>) {
        self.stages().unpack(x)
    }
    /// The controls `(α, u1, u2)` of interval `j` of `x`, in SI (does not allocate).
    fn control_si(&self, x: &[f64], j: usize) -> [f64; NU] {
        self.stages().control_si(x, j)
    }
    /// The cost terms of Eq. 25 at `x` (no defect penalty).
    fn cost_terms(&self, x: &[f64]) -> CostTerms {
        self.stages().cost_terms(x)
    }
    /// ∞-norm of the midpoint defects, in SI rate units.
    fn max_defect(&self, x: &[f64]) -> f64;
    /// ∞-norm of the midpoint defects in robot units ([`Scaling::defect_to_unit`]): what the
    /// planner's `defect_tol` bounds.
    fn max_unit_defect(&self, x: &[f64]) -> f64;
    /// 2-norm of `z_N − z_f` over the non-free components, in SI.
    fn final_error(&self, x: &[f64]) -> f64 {
        self.stages().final_error(x)
    }
    /// The paper's initial guess: all variables zero.
    fn zero_guess(&self) -> Vec<f64> {
        vec![0.0; self.layout().num_variables()]
    }
    /// The MPC warm start from the solution `prev_x` of a problem with `prev_intervals ≥ N`
    /// intervals (normally `N + 1`): the first `prev_intervals − N` intervals are dropped.
    ///
    /// # Panics
    /// If `prev_intervals < N` or `prev_x` does not hold `prev_intervals` intervals' variables.
    fn shifted_guess(&self, prev_x: &[f64], prev_intervals: usize) -> Vec<f64> {
        self.stages().shifted_guess(prev_x, prev_intervals)
    }
    /// Sets the complementarity relaxation `τ`; a no-op for transcriptions without one.
    fn set_relaxation(&mut self, _tau: f64) {}
    /// A start for this transcription lifted from a solution of the smooth one (same configuration,
    /// smoothing `eps`); `None` when this is the smooth transcription.
    fn lift_from_smooth(&self, _smooth_x: &[f64], _eps: f64) -> Option<Vec<f64>> {
        None
    }
}

pub(crate) mod sealed {
    use super::super::stages::Stages;

    /// The shared data of a transcription (sealed: only this crate's transcriptions have it).
    pub trait Staged {
        /// The shared data.
        fn stages(&self) -> &Stages;
        /// The shared data, mutably.
        fn stages_mut(&mut self) -> &mut Stages;
    }
}

impl Transcription for SmoothTranscription {
    fn set_alpha_bounds(
        &mut self,
        j: usize,
        lower: f64,
        upper: f64,
    ) -> Result<(), AlphaBoundsError> {
        SmoothTranscription::set_alpha_bounds(self, j, lower, upper)
    }
    fn initial_state_step(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        z0: &[f64; NX],
        out: InitialStateStep<'_>,
    ) {
        SmoothTranscription::initial_state_step(self, x, lambda, z0, out)
    }
    fn max_defect(&self, x: &[f64]) -> f64 {
        SmoothTranscription::max_defect(self, x)
    }
    fn max_unit_defect(&self, x: &[f64]) -> f64 {
        SmoothTranscription::max_unit_defect(self, x)
    }
}

impl Transcription for PulseTranscription {
    fn set_alpha_bounds(
        &mut self,
        j: usize,
        lower: f64,
        upper: f64,
    ) -> Result<(), AlphaBoundsError> {
        PulseTranscription::set_alpha_bounds(self, j, lower, upper)
    }
    fn initial_state_step(
        &mut self,
        x: &[f64],
        lambda: &[f64],
        z0: &[f64; NX],
        out: InitialStateStep<'_>,
    ) {
        PulseTranscription::initial_state_step(self, x, lambda, z0, out)
    }
    fn max_defect(&self, x: &[f64]) -> f64 {
        PulseTranscription::max_defect(self, x)
    }
    fn max_unit_defect(&self, x: &[f64]) -> f64 {
        PulseTranscription::max_unit_defect(self, x)
    }
}

impl Transcription for ComplementarityTranscription {
    fn max_defect(&self, x: &[f64]) -> f64 {
        ComplementarityTranscription::max_defect(self, x)
    }
    fn max_unit_defect(&self, x: &[f64]) -> f64 {
        ComplementarityTranscription::max_unit_defect(self, x)
    }
    fn set_relaxation(&mut self, tau: f64) {
        self.set_tau(tau)
    }
    fn lift_from_smooth(&self, smooth_x: &[f64], eps: f64) -> Option<Vec<f64>> {
        Some(self.lift_smooth(smooth_x, eps))
    }
}

/// The [`Nlp`] methods every collocation transcription shares, for a transcription with the fields
/// `stages` ([`Stages`](super::stages::Stages)), `jacobian` and `hessian` (the assemblies' scatter
/// patterns) and `$rows` constraints per interval: the sizes, the stage layout, every constraint
/// weighted by `h` (the penalty approximates a time integral), the cost and its gradient, and the
/// derivative patterns. An implementation writes its bounds, constraints and derivative values.
macro_rules! staged_nlp_methods {
    ($rows:expr) => {
        fn num_variables(&self) -> usize {
            self.stages.layout.num_variables()
        }

        fn num_constraints(&self) -> usize {
            $rows * self.stages.layout.intervals()
        }

        fn stage_layout(&self) -> crate::solver::StageLayout {
            self.stages.stage_layout($rows)
        }

        fn constraint_weights(&self, weights: &mut [f64]) {
            weights.fill(self.stages.scaled.step());
        }

        fn objective(&mut self, x: &[f64]) -> f64 {
            self.stages.cost_terms(x).total()
        }

        fn gradient(&mut self, x: &[f64], grad: &mut [f64]) {
            self.stages.gradient(x, grad);
        }

        fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
            self.jacobian.pattern()
        }

        fn hessian_pattern(&self) -> Vec<(usize, usize)> {
            self.hessian.pattern()
        }
    };
}
pub(crate) use staged_nlp_methods;
