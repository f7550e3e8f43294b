//! Mode selection at a restart of the plant.
//!
//! This is the mode map η of [`crate::model::select_modes`] with two refinements an event-driven
//! integration needs:
//!
//! * the rolling candidates are given explicitly, so that a wheel whose constraint force has just left
//!   the friction cone can be *forced* to slide even if, by roundoff at the located event time, its
//!   force is a hair inside the cone;
//! * the candidates are first projected M-orthogonally onto `v_r = 0`, so that a wheel that is tried as
//!   rolling and released again slides from exactly zero slip, with its friction along the lost hold
//!   force (its slip of about `δ` would otherwise set a friction direction that drives it through zero).
//!
//! With candidates `{i : |v_ri| ≤ tol}` and no forced wheels, the result equals `select_modes` up to the
//! projection (tested in `tests/plant.rs`).

use crate::model::contact::{cone_margin, contact_forces, project_onto_rolling, slip_speed};
use crate::model::{slip_velocities, Mode, Modes, Params, Vec2, NX};

/// Outcome of a reselection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Selection {
    /// The selected modes.
    pub modes: Modes,
    /// Friction directions of wheels that slide at zero slip.
    pub hints: [Vec2<f64>; 2],
}

/// Unit vector along `f`, or `fallback` if `f` vanishes.
fn unit(f: Vec2<f64>, fallback: Vec2<f64>) -> Vec2<f64> {
    let n = (f[0] * f[0] + f[1] * f[1]).sqrt();
    if n > 0.0 {
        [f[0] / n, f[1] / n]
    } else {
        fallback
    }
}

/// Rolling candidates under the memoryless rule: wheels whose slip speed is at most `tol`.
pub fn candidates(p: &Params, z: &[f64; NX], tol: f64) -> [bool; 2] {
    [slip_speed(p, z, 0) <= tol, slip_speed(p, z, 1) <= tol]
}

/// Selects the modes at state `z` (modified: candidates are projected onto rolling).
///
/// `torque(z)` gives the wheel torques at a state (the brake law depends on it). Wheels in
/// `forced_hints` (`Some(direction)`) slide from zero slip with friction along `direction`, whatever
/// their slip. Among the candidates, while a rolling force leaves the friction cone the worst violator
/// is released with its friction along its hold force.
pub fn select(
    p: &Params,
    z: &mut [f64; NX],
    torque: impl Fn(&[f64; NX]) -> [f64; 2],
    candidates: [bool; 2],
    forced_hints: [Option<Vec2<f64>>; 2],
) -> Selection {
    let mut modes = [Mode::Sliding; 2];
    for i in 0..2 {
        if candidates[i] && forced_hints[i].is_none() {
            modes[i] = Mode::Rolling;
        }
    }
    project_onto_rolling(p, z, modes);
    let v = slip_velocities(p, z);
    let mut hints = [[0.0; 2]; 2];
    for i in 0..2 {
        hints[i] = match forced_hints[i] {
            Some(h) => unit(h, [1.0, 0.0]),
            None => unit([-v[i][0], -v[i][1]], [1.0, 0.0]),
        };
    }
    let u = torque(z);
    loop {
        let cf = contact_forces(p, z, u, modes, hints);
        let mut worst: Option<(usize, f64)> = None;
        for i in 0..2 {
            if modes[i] == Mode::Rolling {
                let excess = cone_margin(p, cf.forces[i]);
                if excess > 0.0 && worst.is_none_or(|(_, e)| excess > e) {
                    worst = Some((i, excess));
                }
            }
        }
        match worst {
            None => return Selection { modes, hints },
            Some((i, _)) => {
                hints[i] = unit(cf.forces[i], hints[i]);
                modes[i] = Mode::Sliding;
            }
        }
    }
}
