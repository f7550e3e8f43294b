//! The OCP in the robot's own units: what the solver sees (see [`model::units`](crate::model::units)).
//!
//! A transcription is built from an [`OcpConfig`] in SI and solves its nondimensional form:
//!
//! ```text
//! ẑ = z / s_z,   û = u / s_u,   t̂ = t / τ,   p̂ = the parameters in units (mass M, length ℓ, time τ)
//! ```
//!
//! with `s_z = [ℓ, ℓ, 1, ℓ/τ, ℓ/τ, 1/τ, 1/τ, 1/τ]` and `s_u = [1, M ℓ²/τ², M ℓ²/τ²]`. The equations of
//! motion are dimensionally homogeneous, so the nondimensional problem is the same model evaluated
//! with `p̂`: the code of the SI model serves unchanged.
//!
//! * **Cost.** The cost keeps its value (`Ĵ = J`, one unit of cost): each weight absorbs its terms'
//!   units, `ĉ0 ŵ_i = c0 w_i s_z,i²`, `ĉ1,2 = c1,2 τ s_u²`, `ĉ3 = c3 τ (ℓ/τ)²`; `ε̂ = ε τ/ℓ`. Weights
//!   written in the robot's units (the scenario's defaults, `scenario::Cost`) are thus the same
//!   numbers on every robot, and mean what the paper's weights mean on the paper's robot.
//! * **Defects in momentum form.** The velocity rows of the midpoint defect,
//!   `(ν_{j+1} − ν_j)/ĥ − M̂⁻¹ (forces)`, carry the inverse inertias (`1/Î_w` is ~100 on a
//!   TurtleBot in these units, 0.25 on the paper's robot). Each velocity row `k` is multiplied by
//!   `M̂_k / M₀,k`, the robot's nondimensional mass-matrix entry over the paper's: the rows become
//!   momentum balances `M̂ (ν_{j+1} − ν_j)/ĥ − forces`, expressed relative to the paper's robot so that
//!   its rows are unchanged. A constant row scaling changes neither the feasible set nor the
//!   minimiser of the hard stage; it conditions the KKT system (MODEL.md §5: the constraint
//!   Jacobian's condition number falls from 7·10⁶ to 3·10³ on a TurtleBot) and weighs the penalty
//!   stages' `c4 Σ ĥ |ĉ|²` by momentum instead of acceleration.
//! * **Reported in SI.** Nodes, controls, the final error and the largest defect (in SI rate units,
//!   `(z_{j+1} − z_j)/h − f`) are converted back at the transcription's boundary; the largest
//!   defect also in robot units (the rate form `(ẑ_{j+1} − ẑ_j)/ĥ − f̂`, the momentum rows divided
//!   by their factors), which the planner's tolerance bounds ([`Scaling::defect_tolerance`]).
//!
//! For the paper's robot every factor is exactly 1, so its problem, iterates and optima are those
//! of the SI formulation to the last bit.

use super::config::OcpConfig;
use crate::model::{Params, Units, NU, NX};

/// The units of one problem and the factors derived from them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    /// The robot's characteristic units.
    pub units: Units,
    /// Unit of each state component (SI per nondimensional unit).
    pub state: [f64; NX],
    /// Unit of each control.
    pub control: [f64; NU],
    /// Factor of each defect row (1 for the kinematic rows, `M̂_k / M₀,k` for the velocity rows).
    pub rows: [f64; NX],
}

impl Scaling {
    /// The scaling of a robot.
    pub fn of(params: &Params) -> Self {
        let units = Units::of(params);
        let mass = units.params_to_unit(params).mass_diagonal();
        let reference = Params::default().mass_diagonal();
        let mut rows = [1.0; NX];
        for k in 0..5 {
            rows[3 + k] = mass[k] / reference[k];
        }
        Self {
            units,
            state: units.state(),
            control: units.control(),
            rows,
        }
    }

    /// The problem in these units (see the [module docs](self)).
    pub fn config_to_unit(&self, c: &OcpConfig) -> OcpConfig {
        let u = &self.units;
        let (tau, v, torque) = (u.time, u.velocity(), u.torque());
        OcpConfig {
            params: u.params_to_unit(&c.params),
            horizon: c.horizon / tau,
            initial_state: u.state_to_unit(&c.initial_state),
            target: u.state_to_unit(&c.target),
            terminal_weights: std::array::from_fn(|i| {
                c.terminal_weights[i] * (self.state[i] * self.state[i])
            }),
            motor: c.motor.map(|w| w * tau * (torque * torque)),
            slip: c.slip * tau * (v * v),
            friction_smoothing: c.friction_smoothing / v,
            ..*c
        }
    }

    /// The tolerance on the nondimensional, row-scaled defects that bounds every defect in robot
    /// units ([`Scaling::defect_to_unit`]) by `unit_tol`: `min_i unit_tol · r_i`, `r_i` the row
    /// factors. Scale-free: geometrically similar robots get the same tolerance; for the paper's
    /// robot every `r_i` is 1.
    pub fn defect_tolerance(&self, unit_tol: f64) -> f64 {
        self.rows
            .iter()
            .map(|r| unit_tol * r)
            .fold(f64::INFINITY, f64::min)
    }

    /// Defect `ĉ_i` of row `i` (nondimensional, row-scaled) in the rate form in robot units,
    /// `(ẑ_{j+1} − ẑ_j)/ĥ − f̂`: the momentum row divided by its factor (state unit per `τ`).
    #[inline]
    pub fn defect_to_unit(&self, i: usize, c: f64) -> f64 {
        c / self.rows[i]
    }

    /// Defect `ĉ_i` of row `i` (nondimensional, row-scaled) in SI rate units.
    #[inline]
    pub fn defect_to_si(&self, i: usize, c: f64) -> f64 {
        c / self.rows[i] * (self.state[i] / self.units.time)
    }
}
