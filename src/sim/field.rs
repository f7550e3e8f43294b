//! The vector field the plant integrates: the robot in fixed contact modes under one input phase,
//! augmented with running quadratures.
//!
//! **Friction past zero slip.** The Coulomb law `−μ_d N v/|v|` flips as the slip passes through zero,
//! and Runge–Kutta stages of a step that contains a stick event do evaluate beyond it. So inside a step
//! the law is extended smoothly (continuously, and constant along the slip line) past zero with the slip
//! direction `d` at the step start: a 2-D slip `v` with `v·d < 0` is reflected, `v ← v − 2 (v·d) d`,
//! before normalising; a 1-D slip (beside a rolling wheel) keeps the friction sign of the step start.
//! Where `v·d > 0` this is exactly Eq. 4, and the stick witness (`v·d − δ`) stops every step before the
//! extension is reached, so the integrated trajectory only ever sees Eq. 4.
//!
//! The augmented state is `y = [z (8), q (NQ)]` with the quadratures, in order,
//! `∫ u·w`, `∫ F·v_r`, `∫ u1²` (motor only), `∫ u2²` (motor only), `∫ |v_r1|² + |v_r2|²`,
//! `∫ u·w` (motor only).

use crate::model::contact::{constraint_forces, ZERO_SLIP};
use crate::model::{
    brake_torque, slip_velocities, state_derivative, ContactForces, Mode, Modes, Params, Vec2, NX,
};

/// Number of quadratures integrated alongside the state.
pub const NQ: usize = 6;
/// Dimension of the augmented state.
pub const NA: usize = NX + NQ;

/// Index of each quadrature in the augmented state.
pub mod q {
    use super::NX;
    /// Work of the wheel torques `∫ u1 w1 + u2 w2 dt`.
    pub const WORK_TORQUE: usize = NX;
    /// Work of the contact forces `∫ F1·v_r1 + F2·v_r2 dt` (≤ 0).
    pub const WORK_FRICTION: usize = NX + 1;
    /// `∫ u1² dt` over motor phases.
    pub const EFFORT1: usize = NX + 2;
    /// `∫ u2² dt` over motor phases.
    pub const EFFORT2: usize = NX + 3;
    /// `∫ |v_r1|² + |v_r2|² dt`.
    pub const SLIP: usize = NX + 4;
    /// `∫ u·w dt` over motor phases.
    pub const MOTOR_WORK: usize = NX + 5;
}

/// The robot in fixed modes under a fixed input.
#[derive(Debug, Clone, Copy)]
pub struct Field<'a> {
    /// Physical parameters.
    pub params: &'a Params,
    /// Contact modes.
    pub modes: Modes,
    /// Friction directions of wheels sliding at zero slip.
    pub hints: [Vec2<f64>; 2],
    /// Brake on (torques from the brake law) or motor torques.
    pub brake_on: bool,
    /// With the brake off: the share of the time the motor drives (1: a motor phase; below 1, an
    /// averaged fast PWM whose torque is `duty u + (1 − duty) u_brake(w)`).
    pub duty: f64,
    /// Motor torques (already saturated) while the brake is off.
    pub torque: [f64; 2],
    /// Unit slip directions at the start of the current step (zero vector: no slip there).
    pub dirs: [Vec2<f64>; 2],
}

/// The robot state part of an augmented state.
pub fn robot_state(y: &[f64; NA]) -> [f64; NX] {
    let mut z = [0.0; NX];
    z.copy_from_slice(&y[..NX]);
    z
}

impl Field<'_> {
    /// Wheel torques applied at state `z`.
    pub fn torques(&self, z: &[f64; NX]) -> [f64; 2] {
        let brake = || {
            [
                brake_torque(self.params, z[6]),
                brake_torque(self.params, z[7]),
            ]
        };
        if self.brake_on {
            brake()
        } else if self.duty < 1.0 {
            let (d, b) = (self.duty, brake());
            [
                d * self.torque[0] + (1.0 - d) * b[0],
                d * self.torque[1] + (1.0 - d) * b[1],
            ]
        } else {
            self.torque
        }
    }

    /// The brake law acts (a brake phase or an averaged fast PWM): its saturation kinks are
    /// breakpoints.
    pub fn braking(&self) -> bool {
        self.brake_on || self.duty < 1.0
    }

    /// Contact forces at state `z` with wheel torques `u`.
    pub fn forces_with(&self, z: &[f64; NX], u: [f64; 2]) -> ContactForces<f64> {
        let p = self.params;
        let fd = p.sliding_force();
        let v = slip_velocities(p, z);
        let lateral_free = !self.modes.contains(&Mode::Rolling);
        let mut sliding = [[0.0; 2]; 2];
        for i in 0..2 {
            if self.modes[i] == Mode::Rolling {
                continue;
            }
            let d = self.dirs[i];
            let h = self.hints[i];
            sliding[i] = if lateral_free {
                let mut w = v[i];
                let dot = w[0] * d[0] + w[1] * d[1];
                if dot < 0.0 {
                    w = [w[0] - 2.0 * dot * d[0], w[1] - 2.0 * dot * d[1]];
                }
                let n = (w[0] * w[0] + w[1] * w[1]).sqrt();
                if n > ZERO_SLIP {
                    [-fd * w[0] / n, -fd * w[1] / n]
                } else {
                    let hn = (h[0] * h[0] + h[1] * h[1]).sqrt();
                    let hn = if hn > 0.0 { hn } else { 1.0 };
                    [fd * h[0] / hn, fd * h[1] / hn]
                }
            } else {
                let s = if d[0] != 0.0 {
                    d[0].signum()
                } else if v[i][0].abs() > ZERO_SLIP {
                    v[i][0].signum()
                } else if h[0] >= 0.0 {
                    -1.0
                } else {
                    1.0
                };
                [-fd * s, 0.0]
            };
        }
        constraint_forces(p, z, u, self.modes, sliding)
    }

    /// Contact forces at state `z`.
    pub fn forces(&self, z: &[f64; NX]) -> ContactForces<f64> {
        self.forces_with(z, self.torques(z))
    }

    /// The augmented derivative `dy = f(y)` (autonomous).
    pub fn eval(&self, y: &[f64; NA], dy: &mut [f64; NA]) {
        let z = robot_state(y);
        let u = self.torques(&z);
        let cf = self.forces_with(&z, u);
        let dz = state_derivative(self.params, &z, u, cf.forces);
        dy[..NX].copy_from_slice(&dz);
        let v = slip_velocities(self.params, &z);
        let f = cf.forces;
        let pu = u[0] * z[6] + u[1] * z[7];
        dy[q::WORK_TORQUE] = pu;
        dy[q::WORK_FRICTION] =
            f[0][0] * v[0][0] + f[0][1] * v[0][1] + f[1][0] * v[1][0] + f[1][1] * v[1][1];
        // The motor's share: its effort and work are those of the drive torque while it drives
        // (an averaged fast PWM: duty × the drive's, the brake's share being the rest of `u`).
        let d = if self.brake_on { 0.0 } else { self.duty };
        let um = self.torque;
        let (e1, e2, pm) = if d < 1.0 {
            (um[0] * um[0], um[1] * um[1], um[0] * z[6] + um[1] * z[7])
        } else {
            (u[0] * u[0], u[1] * u[1], pu)
        };
        dy[q::EFFORT1] = d * e1;
        dy[q::EFFORT2] = d * e2;
        dy[q::SLIP] = v[0][0] * v[0][0] + v[0][1] * v[0][1] + v[1][0] * v[1][0] + v[1][1] * v[1][1];
        dy[q::MOTOR_WORK] = d * pm;
    }
}
