//! Solver settings with documented defaults and validation.
//!
//! Besides the tolerances and limits, [`Settings`] holds every tuning constant of the interior-point
//! method (the names in brackets are IPOPT's, whose defaults these are unless stated): the barrier
//! update ([`super::barrier`]), the inertia correction ([`super::step`]) and the filter line search
//! ([`super::linesearch`]). The defaults are the values the paper's figures were made with.

use std::time::Duration;

/// An impossible setting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("solver setting `{field}` = {value}: {reason}")]
pub struct SettingsError {
    /// The setting's name (as the field of [`Settings`], or of the caller's settings).
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What the value must satisfy.
    pub reason: &'static str,
}

/// How the penalty stages form the Hessian of `c4 Σ w_i c_i²`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PenaltyHessian {
    /// `2 c4 (Jᵀ W J + Σ w_i c_i ∇²c_i)`: the exact Hessian.
    Exact,
    /// `2 c4 Jᵀ W J`: Gauss–Newton, positive semidefinite.
    GaussNewton,
}

/// Settings of one interior-point solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Overall tolerance on the scaled optimality error (dual, primal, complementarity). Default 1e-8.
    pub tol: f64,
    /// Absolute tolerance on the constraint violation `‖c‖∞`. Default 1e-9.
    pub constraint_tol: f64,
    /// Absolute tolerance on the unscaled dual infeasibility. Default 1e-6.
    pub dual_tol: f64,
    /// Absolute tolerance on the complementarity `max |s z|`. Default 1e-6.
    pub complementarity_tol: f64,
    /// Iteration limit. Default 500.
    pub max_iterations: usize,
    /// Wall-clock limit; `None` for none. Default none.
    pub time_limit: Option<Duration>,
    /// Initial barrier parameter. Default 0.1.
    pub mu_init: f64,
    /// Smallest barrier parameter. Default 1e-11.
    pub mu_min: f64,
    /// Relative distance a starting point is pushed inside its bounds. Default 1e-2.
    pub bound_push: f64,
    /// Barrier decrease: μ ← max(μ_min, min(κ μ, μ^θ)), κ = 0.2. Default 0.2.
    pub mu_linear_decrease: f64,
    /// Barrier decrease exponent θ. Default 1.5.
    pub mu_superlinear_power: f64,
    /// First primal regularisation tried when the KKT inertia is wrong. Default 1e-4.
    pub first_regularization: f64,
    /// Largest primal regularisation before the solve gives up. Default 1e40.
    pub max_regularization: f64,
    /// Steps of iterative refinement of each KKT solve. Default 2.
    pub refinement_steps: usize,
    /// Iterative refinement stops once the KKT residual is at most this times
    /// `max(‖rhs‖∞, 1)`. Default 1e-10 (IPOPT's `residual_ratio_max`; measured on both paper tasks:
    /// the same iterates and closed-loop plans as 1e-14, 14 % fewer instructions per cold solve).
    pub refinement_tol: f64,
    /// Tiny steps in a row (see [`Settings::tiny_step_tol`]) at the smallest barrier parameter before
    /// the solve is called stalled. Default 10.
    pub stall_iterations: usize,
    /// A Newton step is tiny when `|dx_i| ≤ tiny_step_tol (1 + |x_i|)` for every `i`; a tiny step is
    /// taken without a line search. Default 1e-15.
    pub tiny_step_tol: f64,

    // Barrier and optimality error.
    /// Multipliers whose mean magnitude exceeds this scale the dual and complementarity parts of the
    /// optimality error down (`s_max`). Default 100.
    pub scaling_threshold: f64,
    /// The barrier parameter decreases once the barrier problem's optimality error is at most this
    /// times μ (`κ_ε`). Default 10.
    pub barrier_tol_factor: f64,
    /// Smallest fraction-to-the-boundary parameter: `τ = max(tau_min, 1 − μ)`. Default 0.99.
    pub tau_min: f64,
    /// After each step the bound multipliers are kept within `[μ/(κ_Σ s), κ_Σ μ/s]` (`κ_Σ`), at
    /// least 1. Default 1e10.
    pub kappa_sigma: f64,
    /// Given (warm-start) bound multipliers are raised to at least this times the initial μ.
    /// Default 1e-12.
    pub warm_dual_floor: f64,

    // Inertia correction.
    /// Smallest primal regularisation (`δw_min`). Default 1e-20.
    pub min_regularization: f64,
    /// The first primal regularisation tried in an iteration is the last one used divided by this
    /// (the inverse of `κ_w⁻`), at least 1. Default 3.
    pub regularization_decrease: f64,
    /// Growth of the primal regularisation while none has been used in the solve yet (`κ̄_w⁺`),
    /// above 1. Default 100.
    pub first_regularization_increase: f64,
    /// Growth of the primal regularisation otherwise (`κ_w⁺`), above 1. Default 8.
    pub regularization_increase: f64,
    /// Dual regularisation of a singular KKT matrix: `δc = jacobian_regularization μ^κ_c`
    /// (`δ̄_c`). Default 1e-8.
    pub jacobian_regularization: f64,
    /// The exponent `κ_c` of the dual regularisation, in `[0, 1]`. Default 0.25.
    pub jacobian_regularization_exponent: f64,

    // Filter line search.
    /// Required decrease of the constraint violation θ for filter acceptance (`γ_θ`), in (0, 1).
    /// Default 1e-5.
    pub filter_gamma_theta: f64,
    /// Required decrease of the barrier function φ for filter acceptance (`γ_φ`), in (0, 1).
    /// Default 1e-5.
    pub filter_gamma_phi: f64,
    /// Armijo constant (`η_φ`), in (0, 1/2). Default 1e-4.
    pub armijo_eta: f64,
    /// Exponent of θ in the switching condition (`s_θ`), above 1. Default 1.1.
    pub switching_s_theta: f64,
    /// Exponent of the directional derivative in the switching condition (`s_φ`), above 1.
    /// Default 2.3.
    pub switching_s_phi: f64,
    /// Factor of the switching condition (`δ`). Default 1.
    pub switching_delta: f64,
    /// Trial points with `θ > filter_theta_max_factor max(θ_0, 1)` are rejected. Default 1e4.
    pub filter_theta_max_factor: f64,
    /// Below `θ_min = filter_theta_min_factor max(θ_0, 1)` a switching step must satisfy Armijo's
    /// condition. Default 1e-4.
    pub filter_theta_min_factor: f64,
    /// Safety factor of the smallest step size (`α_min` = this times the step the filter
    /// conditions need), in (0, 1]. Default 0.05.
    pub alpha_min_fraction: f64,
    /// For a descent direction the smallest step size is at least this. Default 1e-14 (not
    /// IPOPT's: where `θ = 0`, as always in a penalty solve, the filter formula for `α_min` is 0 and
    /// the backtracking would not end).
    pub alpha_min_floor: f64,
    /// Backtracking factor of the line search, in (0, 1). Default 0.5.
    pub backtracking: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            constraint_tol: 1e-9,
            dual_tol: 1e-6,
            complementarity_tol: 1e-6,
            max_iterations: 500,
            time_limit: None,
            mu_init: 0.1,
            mu_min: 1e-11,
            bound_push: 1e-2,
            mu_linear_decrease: 0.2,
            mu_superlinear_power: 1.5,
            first_regularization: 1e-4,
            max_regularization: 1e40,
            refinement_steps: 2,
            refinement_tol: 1e-10,
            stall_iterations: 10,
            tiny_step_tol: 1e-15,
            scaling_threshold: 100.0,
            barrier_tol_factor: 10.0,
            tau_min: 0.99,
            kappa_sigma: 1e10,
            warm_dual_floor: 1e-12,
            min_regularization: 1e-20,
            regularization_decrease: 3.0,
            first_regularization_increase: 100.0,
            regularization_increase: 8.0,
            jacobian_regularization: 1e-8,
            jacobian_regularization_exponent: 0.25,
            filter_gamma_theta: 1e-5,
            filter_gamma_phi: 1e-5,
            armijo_eta: 1e-4,
            switching_s_theta: 1.1,
            switching_s_phi: 2.3,
            switching_delta: 1.0,
            filter_theta_max_factor: 1e4,
            filter_theta_min_factor: 1e-4,
            alpha_min_fraction: 0.05,
            alpha_min_floor: 1e-14,
            backtracking: 0.5,
        }
    }
}

impl Settings {
    /// Settings for a loose solve (the penalty stages' warm starts), tolerance `tol`.
    pub fn loose(tol: f64) -> Self {
        Self {
            tol,
            constraint_tol: f64::INFINITY,
            dual_tol: tol,
            complementarity_tol: tol,
            ..Self::default()
        }
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), SettingsError> {
        use Allowed::{Closed, Open};
        const POSITIVE: Allowed = Allowed::Positive;
        const UNIT: Allowed = Open(0.0, 1.0, "must lie in (0, 1)");
        const ABOVE_ONE: Allowed = Open(1.0, f64::INFINITY, "must be above 1");
        const AT_LEAST_ONE: Allowed = Closed(1.0, f64::INFINITY, "must be at least 1");
        const TINY: Allowed = Closed(0.0, f64::INFINITY, "must not be negative");
        const EXPONENT: Allowed = Closed(0.0, 1.0, "must lie in [0, 1]");
        const FRACTION: Allowed = Allowed::LeftOpen(0.0, 1.0, "must lie in (0, 1]");
        // One line per setting, in the order of the fields.
        #[rustfmt::skip]
        let checks = [
            ("tol", self.tol, POSITIVE),
            ("constraint_tol", self.constraint_tol, POSITIVE),
            ("dual_tol", self.dual_tol, POSITIVE),
            ("complementarity_tol", self.complementarity_tol, POSITIVE),
            ("mu_init", self.mu_init, POSITIVE),
            ("mu_min", self.mu_min, POSITIVE),
            ("bound_push", self.bound_push, Open(0.0, 0.5, "must lie in (0, 0.5)")),
            ("mu_linear_decrease", self.mu_linear_decrease, UNIT),
            ("mu_superlinear_power", self.mu_superlinear_power, Open(1.0, 2.0, "must lie in (1, 2)")),
            ("first_regularization", self.first_regularization, POSITIVE),
            ("max_regularization", self.max_regularization, POSITIVE),
            ("refinement_tol", self.refinement_tol, POSITIVE),
            ("tiny_step_tol", self.tiny_step_tol, TINY),
            ("scaling_threshold", self.scaling_threshold, POSITIVE),
            ("barrier_tol_factor", self.barrier_tol_factor, POSITIVE),
            ("tau_min", self.tau_min, UNIT),
            ("kappa_sigma", self.kappa_sigma, AT_LEAST_ONE),
            ("warm_dual_floor", self.warm_dual_floor, POSITIVE),
            ("min_regularization", self.min_regularization, POSITIVE),
            ("regularization_decrease", self.regularization_decrease, AT_LEAST_ONE),
            ("first_regularization_increase", self.first_regularization_increase, ABOVE_ONE),
            ("regularization_increase", self.regularization_increase, ABOVE_ONE),
            ("jacobian_regularization", self.jacobian_regularization, POSITIVE),
            ("jacobian_regularization_exponent", self.jacobian_regularization_exponent, EXPONENT),
            ("filter_gamma_theta", self.filter_gamma_theta, UNIT),
            ("filter_gamma_phi", self.filter_gamma_phi, UNIT),
            ("armijo_eta", self.armijo_eta, Open(0.0, 0.5, "must lie in (0, 0.5)")),
            ("switching_s_theta", self.switching_s_theta, ABOVE_ONE),
            ("switching_s_phi", self.switching_s_phi, ABOVE_ONE),
            ("switching_delta", self.switching_delta, POSITIVE),
            ("filter_theta_max_factor", self.filter_theta_max_factor, POSITIVE),
            ("filter_theta_min_factor", self.filter_theta_min_factor, POSITIVE),
            ("alpha_min_fraction", self.alpha_min_fraction, FRACTION),
            ("alpha_min_floor", self.alpha_min_floor, POSITIVE),
            ("backtracking", self.backtracking, UNIT),
        ];
        for (field, value, allowed) in checks {
            if let Some(reason) = allowed.violated_by(value) {
                return Err(SettingsError {
                    field,
                    value,
                    reason,
                });
            }
        }
        if self.max_regularization.is_infinite() {
            return Err(SettingsError {
                field: "max_regularization",
                value: self.max_regularization,
                reason: "must be finite (the inertia correction gives up above it)",
            });
        }
        if self.max_iterations == 0 {
            return Err(SettingsError {
                field: "max_iterations",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// The values a setting may take, with the reason given otherwise.
#[derive(Debug, Clone, Copy)]
enum Allowed {
    /// `value > 0` (+∞ included).
    Positive,
    /// `lower < value < upper`.
    Open(f64, f64, &'static str),
    /// `lower ≤ value ≤ upper`.
    Closed(f64, f64, &'static str),
    /// `lower < value ≤ upper`.
    LeftOpen(f64, f64, &'static str),
}

impl Allowed {
    /// The reason `value` is not allowed, if it is not (NaN never is).
    fn violated_by(self, value: f64) -> Option<&'static str> {
        match self {
            Allowed::Positive => (value.is_nan() || value <= 0.0).then_some("must be positive"),
            Allowed::LeftOpen(lo, hi, reason) => (!(value > lo && value <= hi)).then_some(reason),
            Allowed::Open(lo, hi, reason) => (!(value > lo && value < hi)).then_some(reason),
            Allowed::Closed(lo, hi, reason) => (!(value >= lo && value <= hi)).then_some(reason),
        }
    }
}
