//! The brake-gain continuation: a rescue for cold plans of robots whose brake is stiff for the
//! interval (a motor driver's shorted winding, MODEL.md §7).
//!
//! # Why (measured)
//!
//! The paper's scheme from the zero guess fails on the TurtleBot3s of `scenarios/robots/` with
//! their datasheet brakes (`K_b h / I_s` = 19 on the Burger, 57 on the Waffle): the Burger's wet and
//! icy point tasks stall after 358 / 380 iterations (the rescue schemes too: 1701 in all), with a
//! Hessian correction in 366 of the 380 iterations. The same problems with the brake gain divided
//! by 10 or 100 converge in 29–74 iterations (`cargo run --release --example cold_trace`, variants
//! `VAR=kb=0.1`); neither the torque limit (`umax_grip`) nor the brake's saturation kink is the
//! cause there. A stiff brake makes the embedded torque `α u + (1 − α) u_brake(w)` a strong
//! function of `α` (`∂τ/∂α ≈ K_b w`, 20–60× the grip torque on the TurtleBots): the penalty path
//! from the zero guess wanders through iterates whose brake leaks torques far above the grip.
//!
//! # The rule
//!
//! ```text
//! 1. K₀ = x₀ I_s / h                 the softest gain that is just stiff (x₀ = start_stiffness, 2)
//! 2. the cold scheme with K₀         (same problem otherwise; converges like a soft-brake robot)
//! 3. lift: α ← 1 − (1 − α) K₀/K_b    the same brake torque (1 − α) K_b w in every interval;
//!    z_U,α ← z_U,α K_b/K₀            the same complementarity (1 − α) z_U
//! 4. the hard stage with K_b from the lifted primal-dual point (`final_solve`)
//! 5. if that does not converge: the cold scheme with K_b from the lifted point
//! ```
//!
//! Only for the smooth blend predictors (`Blend`, `StiffBlend`) and only when the brake is stiffer
//! than `x₀` for the interval; the paper's robot (`x = 0.25`) never gets here.

use super::{Plan, PlanError, Planner, PlannerSettings};
use crate::solver::{Observer, Settings, SolverStatus};

/// Settings of the brake-gain continuation ([`PlannerSettings::brake_continuation`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BrakeContinuation {
    /// The stiffness `x₀ = h K₀ / I_s` of the softened brake the continuation starts from. Default
    /// 2 (the stiffness at which [`super::BrakeModel::stiff`] calls a brake stiff). Brakes not
    /// stiffer than this are not continued.
    pub start_stiffness: f64,
    /// The hard solve with the real brake from the lifted soft plan. Default: [`Settings::default`]
    /// with `μ₀ = 1e-4`, a bound push of 1e-6 (the warm solve's) and 300 iterations.
    pub final_solve: Settings,
    /// Brakes stiffer than this (`h K_b / I_s`) run the continuation before the paper's scheme
    /// instead of after it ([`Planner::brake_continuation_first`]). Default 10: the TurtleBot3s
    /// (19, 57), whose paper scheme fails in most skid cases; the other robots of the zoo (2–7)
    /// converge with the paper's scheme.
    pub first_above: f64,
}

impl Default for BrakeContinuation {
    fn default() -> Self {
        Self {
            start_stiffness: 2.0,
            final_solve: Settings {
                mu_init: 1e-4,
                bound_push: 1e-6,
                max_iterations: 300,
                ..Settings::default()
            },
            first_above: 10.0,
        }
    }
}

impl Planner {
    /// Whether the cold plan runs the continuation first (before the paper's scheme): it applies
    /// and the brake is stiffer than [`BrakeContinuation::first_above`].
    pub fn brake_continuation_first(&self, settings: &PlannerSettings) -> bool {
        let config = self.transcription.config();
        settings.brake_continuation.as_ref().is_some_and(|c| {
            self.taus.is_empty()
                && !settings.pulse(config)
                && stiffness(config) > c.first_above.max(c.start_stiffness)
        })
    }

    /// The brake-gain continuation of the module docs: `None` when it does not apply (no
    /// settings, a brake not stiffer than `start_stiffness`, another predictor); else its plan,
    /// with the iterations and time of every solve it ran added up.
    pub fn solve_brake_continuation(
        &mut self,
        settings: &PlannerSettings,
        observer: &mut dyn Observer,
    ) -> Result<Option<Plan>, PlanError> {
        let Some(cont) = settings.brake_continuation.as_ref() else {
            return Ok(None);
        };
        let config = *self.transcription.config();
        let real = config.params;
        let stiffness = stiffness(&config);
        let smooth_blend = self.taus.is_empty() && !settings.pulse(&config);
        if !(smooth_blend && cont.start_stiffness > 0.0 && stiffness > cont.start_stiffness) {
            return Ok(None);
        }
        let ratio = cont.start_stiffness / stiffness; // K₀ / K_b
        let mut soft = real;
        soft.brake_gain = real.brake_gain * ratio;
        self.transcription.set_params(soft);
        let soft_plan = self.solve_scheme(&settings.scheme, observer);
        self.transcription.set_params(real);
        let soft_plan = soft_plan?;
        if soft_plan.status() != SolverStatus::Converged {
            return Ok(Some(soft_plan));
        }
        let mut start = soft_plan.shifted(soft_plan.intervals);
        let layout = *self.transcription.layout();
        for j in 0..soft_plan.intervals {
            let a = layout.control(j);
            start.x[a] = 1.0 - (1.0 - start.x[a]) * ratio;
            if let Some((_, _, zu)) = start.duals.as_mut() {
                zu[a] /= ratio;
            }
        }
        let final_settings = PlannerSettings {
            warm: cont.final_solve.clone(),
            ..settings.clone()
        };
        let mut plan = self.solve_warm_start(&start, &final_settings, observer)?;
        add_cost(&mut plan, &soft_plan);
        if plan.status() != SolverStatus::Converged {
            let first = plan;
            plan = self.solve_scheme_from(&settings.scheme, &start.x, &[], observer)?;
            add_cost(&mut plan, &first);
        }
        Ok(Some(plan))
    }
}

/// The brake's stiffness for the interval, `h K_b / I_s`.
fn stiffness(config: &crate::ocp::OcpConfig) -> f64 {
    config.step() * config.params.brake_gain / config.params.spin_inertia()
}

/// Adds the iterations and time of `earlier` to `plan`'s.
fn add_cost(plan: &mut Plan, earlier: &Plan) {
    plan.result.iterations += earlier.result.iterations;
    plan.result.time += earlier.result.time;
}
