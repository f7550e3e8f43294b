//! Solver settings with documented defaults and validation.

use std::time::Duration;

/// An impossible setting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("solver setting `{field}` = {value}: {reason}")]
pub struct SettingsError {
    pub field: &'static str,
    pub value: f64,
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
    /// Iterations without progress (step below 1e-14 relative) before the solve is called stalled.
    /// Default 10.
    pub stall_iterations: usize,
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
        let pos = [
            ("tol", self.tol),
            ("constraint_tol", self.constraint_tol),
            ("dual_tol", self.dual_tol),
            ("complementarity_tol", self.complementarity_tol),
            ("mu_init", self.mu_init),
            ("mu_min", self.mu_min),
            ("first_regularization", self.first_regularization),
            ("max_regularization", self.max_regularization),
            ("refinement_tol", self.refinement_tol),
        ];
        for (field, value) in pos {
            if value.is_nan() || value <= 0.0 {
                return Err(SettingsError {
                    field,
                    value,
                    reason: "must be positive",
                });
            }
        }
        if !(self.bound_push > 0.0 && self.bound_push < 0.5) {
            return Err(SettingsError {
                field: "bound_push",
                value: self.bound_push,
                reason: "must lie in (0, 0.5)",
            });
        }
        if !(self.mu_linear_decrease > 0.0 && self.mu_linear_decrease < 1.0) {
            return Err(SettingsError {
                field: "mu_linear_decrease",
                value: self.mu_linear_decrease,
                reason: "must lie in (0, 1)",
            });
        }
        if !(self.mu_superlinear_power > 1.0 && self.mu_superlinear_power < 2.0) {
            return Err(SettingsError {
                field: "mu_superlinear_power",
                value: self.mu_superlinear_power,
                reason: "must lie in (1, 2)",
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
