//! The slip-unaware baseline (`[mpc] predictor = "rolling"`): the pure-rolling dynamic unicycle with
//! the paper's actuators (motor torques and the embedded brake), transcribed like the smooth model.
//!
//! With both wheels rolling (`v_r1 = v_r2 = 0`, so `vy = 0`) the robot has two degrees of freedom,
//! the wheel speeds, with `vx = −r (w1 + w2)/2` and `ω = r (w2 − w1)/(2L)`. Its kinetic energy
//! `½ m vx² + ½ I ω² + ½ I_s (w1² + w2²)` is a constant quadratic form in `w`, and the rolling
//! constraint forces do no work, so Lagrange's equations are
//!
//! ```text
//! M_r w' = τ,   M_r = [[a + b + I_s, a − b], [a − b, a + b + I_s]],   a = m r²/4,  b = I r²/(4 L²),
//! ```
//!
//! with `I_s = I_w + G² I_rotor` the spin inertia ([`Params::spin_inertia`]: the motor's rotor turns
//! with the wheel, so a geared robot's rolling dynamics carry its reflected inertia).
//!
//! `τ_i` the embedded torque of Eq. 20. The vector field on the full state `z` is then
//! `vx' = −r (w1' + w2')/2`, `ω' = r (w2' − w1')/(2L)`, `vy' = 0` and the kinematics of Eq. 1
//! (`x' = vx cos θ − vy sin θ`, `y' = vx sin θ + vy cos θ`, `θ' = ω`). On the rolling manifold it
//! keeps `v_r = 0` exactly (`d/dt (vx ± L ω + r w_i) = 0`): the plan is the unicycle's. The controller
//! projects the measured state onto the manifold before planning (the baseline cannot represent
//! slip).
//!
//! Variables, constraints, cost and patterns are those of the smooth transcription (the field
//! depends on a subset of its inputs); the Hessian of `λᵀ f` comes from second-order duals.

use super::assembly::{LocalBlock, Scatter};
use super::config::{ConfigError, OcpConfig};
use super::dual::{hessian_entry, seed_second, state_with_active};
use super::layout::Layout;
use super::smooth::{assemble_hessian, assemble_jacobian, hessian_pairs, jacobian_pairs, LOCALS};
use super::stages::Stages;
use super::transcription::staged_nlp_methods;
use crate::model::{embedded_torque, idx, Params, Scalar, NU, NX};
use crate::solver::Nlp;

/// The pure-rolling vector field (module docs). `control = [α, u1, u2]`.
pub fn rolling_dynamics<T: Scalar>(p: &Params, z: &[T; NX], control: &[T; NU]) -> [T; NX] {
    let tau = [
        embedded_torque(p, control[0], control[1], z[idx::W1]),
        embedded_torque(p, control[0], control[2], z[idx::W2]),
    ];
    let (l, r) = (p.half_track, p.wheel_radius);
    let a = p.total_mass() * r * r / 4.0;
    let b = p.yaw_inertia() * r * r / (4.0 * l * l);
    let (d, o) = (a + b + p.spin_inertia(), a - b);
    let det = d * d - o * o;
    let dw1 = (tau[0] * d - tau[1] * o) / det;
    let dw2 = (tau[1] * d - tau[0] * o) / det;
    let (vx, vy, th) = (z[idx::VX], z[idx::VY], z[idx::THETA]);
    let (s, c) = (th.sin(), th.cos());
    [
        vx * c - vy * s,
        vx * s + vy * c,
        z[idx::OMEGA],
        (dw1 + dw2) * (-r / 2.0),
        T::from(0.0),
        (dw2 - dw1) * (r / (2.0 * l)),
        dw1,
        dw2,
    ]
}

/// The embedded OCP with the pure-rolling predictor, as an [`Nlp`].
#[derive(Debug, Clone)]
pub struct RollingTranscription {
    stages: Stages,
    jacobian: Scatter,
    hessian: Scatter,
    jacobian_block: LocalBlock,
    hessian_block: LocalBlock,
}

impl RollingTranscription {
    /// Builds the transcription and its sparsity patterns.
    pub fn new(config: OcpConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        let layout = Layout::new(config.intervals, 0);
        Ok(Self {
            stages: Stages::new(config, layout),
            jacobian: Scatter::jacobian(&layout, NX, &jacobian_pairs()),
            hessian: Scatter::hessian(&layout, &hessian_pairs()),
            jacobian_block: LocalBlock::new(NX, LOCALS),
            hessian_block: LocalBlock::new(LOCALS, LOCALS),
        })
    }

    fn defect(&self, x: &[f64], j: usize) -> [f64; NX] {
        let cfg = &self.stages.scaled;
        let (zj, zn, u) = (
            self.stages.node(x, j),
            self.stages.node(x, j + 1),
            self.stages.control(x, j),
        );
        let zmid: [f64; NX] = std::array::from_fn(|i| 0.5 * (zj[i] + zn[i]));
        let f = rolling_dynamics(&cfg.params, &zmid, &u);
        let inv_h = 1.0 / cfg.step();
        let rows = &self.stages.scaling.rows;
        std::array::from_fn(|i| ((zn[i] - zj[i]) * inv_h - f[i]) * rows[i])
    }
}

impl super::transcription::sealed::Staged for RollingTranscription {
    fn stages(&self) -> &Stages {
        &self.stages
    }
    fn stages_mut(&mut self) -> &mut Stages {
        &mut self.stages
    }
}

impl RollingTranscription {
    fn max_defect_by(&self, x: &[f64], to: impl Fn(usize, f64) -> f64) -> f64 {
        (0..self.stages.layout.intervals())
            .flat_map(|j| {
                let c = self.defect(x, j);
                (0..NX).map(move |i| (i, c[i]))
            })
            .fold(0.0, |m: f64, (i, c)| m.max(to(i, c).abs()))
    }
}

impl super::Transcription for RollingTranscription {
    fn max_defect(&self, x: &[f64]) -> f64 {
        let s = &self.stages.scaling;
        self.max_defect_by(x, |i, c| s.defect_to_si(i, c))
    }
    fn max_unit_defect(&self, x: &[f64]) -> f64 {
        let s = &self.stages.scaling;
        self.max_defect_by(x, |i, c| s.defect_to_unit(i, c))
    }
}

impl Nlp for RollingTranscription {
    staged_nlp_methods!(NX);

    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.stages.bounds(lower, upper);
    }

    fn constraints(&mut self, x: &[f64], c: &mut [f64]) {
        for j in 0..self.stages.layout.intervals() {
            c[NX * j..NX * (j + 1)].copy_from_slice(&self.defect(x, j));
        }
    }

    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) {
        let p = self.stages.scaled.params;
        assemble_jacobian(
            &self.stages,
            &self.jacobian,
            &mut self.jacobian_block,
            x,
            values,
            |z, u| rolling_dynamics(&p, z, u),
        );
    }

    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) {
        let p = self.stages.scaled.params;
        assemble_hessian(
            &self.stages,
            &self.hessian,
            &mut self.hessian_block,
            (x, sigma, lambda),
            values,
            |w, zmid, _, lam| {
                let d = seed_second(*w);
                let z = state_with_active(zmid, &d[..6]);
                let f = rolling_dynamics(&p, &z, &[d[6], d[7], d[8]]);
                std::array::from_fn(|k| {
                    std::array::from_fn(|l| {
                        (0..NX).map(|r| lam[r] * hessian_entry(&f[r], k, l)).sum()
                    })
                })
            },
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{contact::hybrid_dynamics, slip_velocities, Mode};

    /// On the rolling manifold of `p`, the pure-rolling field equals the hybrid model's field in
    /// mode RR (whose spin rows carry `I_s = I_w + G² I_rotor`) for a few controls.
    fn assert_rolling_field_is_mode_rr(p: &Params) {
        // A rolling state: w from vx, ω.
        let (vx, om) = (0.7, -0.3);
        let (l, r) = (p.half_track, p.wheel_radius);
        let z = [
            0.2,
            -0.4,
            0.9,
            vx,
            0.0,
            om,
            -(vx + l * om) / r,
            -(vx - l * om) / r,
        ];
        assert!(slip_velocities(p, &z)
            .iter()
            .all(|v| v[0].abs() < 1e-15 && v[1].abs() < 1e-15));
        for u in [[1.0, 5.0, -3.0], [0.4, 12.0, 7.0], [0.0, 0.0, 0.0]] {
            let tau = [
                embedded_torque(p, u[0], u[1], z[6]),
                embedded_torque(p, u[0], u[2], z[7]),
            ];
            let want = hybrid_dynamics(p, &z, tau, [Mode::Rolling; 2], [[0.0; 2]; 2]);
            let got = rolling_dynamics(p, &z, &u);
            for i in 0..NX {
                assert!((got[i] - want[i]).abs() < 1e-12, "{i}: {got:?} vs {want:?}");
            }
        }
    }

    #[test]
    fn on_the_rolling_manifold_the_field_is_the_hybrid_model_in_mode_rr() {
        assert_rolling_field_is_mode_rr(&Params::default());
    }

    #[test]
    fn a_geared_robot_rolls_with_its_rotor_inertia() {
        // G² I_rotor = 100 · 0.02 = 2, half the wheel's own 4: the spin inertia is 6, not 4. With
        // `wheel_inertia` in place of the spin inertia the field's w' differ from mode RR's by
        // a third (this test failed before the fix).
        let p = Params {
            gear_ratio: 10.0,
            rotor_inertia: 0.02,
            ..Params::default()
        };
        assert_eq!(p.spin_inertia(), 6.0);
        assert_rolling_field_is_mode_rr(&p);
    }
}
