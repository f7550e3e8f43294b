//! Witness functions with a direction, and their localisation on the dense output.
//!
//! * A rolling wheel: `|F_i| − μ_s N` ([`cone_margin`]); fires **rising** through zero (slip onset).
//! * A sliding wheel: `|v_ri| − δ`; fires **falling** through zero (the slip has stopped). A 2-D slip
//!   speed touches zero without changing sign, hence the offset `δ`. Within a step `[a, b]` the witness
//!   is evaluated as `v_ri(t)·d − δ` with `d = v_ri(a)/|v_ri(a)|`, the slip direction at the step start:
//!   equal to `|v_ri| − δ` at `a`, smooth, and negative at `b` if the slip passed through zero inside
//!   the step (where `|v_ri|` would show only a V that both step ends see as positive).
//! * While braking, each wheel's `|w_i| − u_max/K_b`, **either** direction: the kink where the brake
//!   law saturates, a breakpoint so that no step straddles it (no mode change).
//!
//! Direction semantics: a witness fires on a step `[a, b]` only if its value at `a` is strictly on the
//! "before" side and its value at `b` is on or past zero. A witness that has just fired starts the next
//! step *disarmed* (its previous value is taken as zero), so a value that is exactly zero, or a hair on
//! the wrong side by roundoff, at a restart does not fire again at once. A rolling wheel whose margin is
//! exactly zero at a restart and positive at the end of the first step fires at the step start.

use super::field::{robot_state, Field, NA};
use super::modes::pair_margin;
use crate::model::contact::{cone_margin, ZERO_SLIP};
use crate::model::{slip_velocities, Mode, Params, Vec2, NX};

/// Unit slip directions of both wheels at `z` (zero vector for a wheel with slip below `ZERO_SLIP`).
pub fn slip_directions(p: &Params, z: &[f64; NX]) -> [Vec2<f64>; 2] {
    slip_velocities(p, z).map(|v| {
        let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
        if n > ZERO_SLIP {
            [v[0] / n, v[1] / n]
        } else {
            [0.0, 0.0]
        }
    })
}

/// What a witness watches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Witness {
    /// Rolling wheel `i` (0-based): friction-cone margin, rising. With both wheels rolling a single
    /// witness `Cone(0)` watches the pair ([`pair_margin`]: the best split of the lateral force).
    Cone(usize),
    /// Sliding wheel `i`: slip speed minus δ, falling.
    Stick(usize),
    /// Braking wheel `i`: `|w_i|` minus the brake saturation speed, either direction.
    BrakeKink(usize),
}

impl Witness {
    /// The wheel it belongs to (0-based).
    pub fn wheel(self) -> usize {
        match self {
            Witness::Cone(i) | Witness::Stick(i) | Witness::BrakeKink(i) => i,
        }
    }

    /// Value of the witness on the augmented state `y`; `dirs` are the slip directions at the step
    /// start and `offs` the slip offsets δ of the wheels (used by [`Witness::Stick`]).
    pub fn value(
        self,
        field: &Field<'_>,
        y: &[f64; NA],
        offs: &[f64; 2],
        dirs: &[Vec2<f64>; 2],
    ) -> f64 {
        let z = robot_state(y);
        let p: &Params = field.params;
        match self {
            Witness::Cone(i) => {
                let f = field.forces(&z).forces;
                if field.modes == [Mode::Rolling; 2] {
                    pair_margin(p, &f)
                } else {
                    cone_margin(p, f[i])
                }
            }
            Witness::Stick(i) => {
                let v = slip_velocities(p, &z)[i];
                v[0] * dirs[i][0] + v[1] * dirs[i][1] - offs[i]
            }
            Witness::BrakeKink(i) => z[6 + i].abs() - p.brake_saturation_speed(),
        }
    }

    /// Sign that the witness value takes *after* it fires, given its value `prev` before the step:
    /// `+1` rising, `−1` falling; for either direction the opposite of `prev`'s sign (0 if `prev` is 0).
    fn after_sign(self, prev: f64) -> f64 {
        match self {
            Witness::Cone(_) => 1.0,
            Witness::Stick(_) => -1.0,
            Witness::BrakeKink(_) => {
                if prev > 0.0 {
                    -1.0
                } else if prev < 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// The active witnesses of one mode and input, with their values at the current step start.
#[derive(Debug, Clone, Copy)]
pub struct WitnessSet {
    /// Witnesses (at most four: one per wheel for the mode, one per wheel for the brake kink).
    pub list: [Option<Witness>; 4],
    /// Their values at the start of the current step (0: disarmed).
    pub prev: [f64; 4],
    /// Slip directions at the start of the current step.
    pub dirs: [Vec2<f64>; 2],
    /// Offsets δ of the stick witnesses in the current step.
    pub offs: [f64; 2],
    /// The offsets for a 1-D and a 2-D slip.
    deltas: Deltas,
}

/// Offsets δ of the stick witness: for a slip that stays on a line (beside a rolling wheel, or with
/// exactly zero lateral slip) and for a genuinely 2-D slip, whose direction turns ever faster as it
/// shrinks, so that below about `rtol·|ν|/margin` the integration error swamps its decay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deltas {
    /// δ of a 1-D slip.
    pub one_d: f64,
    /// δ of a 2-D slip.
    pub two_d: f64,
}

impl Deltas {
    /// Offsets of both wheels at state `z` under `field`'s modes.
    fn at(self, field: &Field<'_>, z: &[f64; NX]) -> [f64; 2] {
        let lateral_free = !field.modes.contains(&Mode::Rolling);
        if lateral_free && z[crate::model::idx::VY] != 0.0 {
            [self.two_d; 2]
        } else {
            [self.one_d; 2]
        }
    }
}

/// A witness that crossed during a step, with its localised time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// The witness.
    pub witness: Witness,
    /// Earliest time at or past the crossing found (within the localisation tolerance of the root).
    pub t: f64,
}

impl WitnessSet {
    /// The witnesses for `modes` (and the brake kinks if `brake_kinks`), evaluated at `y`.
    /// Witnesses in `disarm` start disarmed.
    pub fn new(
        field: &Field<'_>,
        y: &[f64; NA],
        deltas: Deltas,
        brake_kinks: bool,
        disarm: &[Witness],
    ) -> Self {
        let mut list = [None; 4];
        for i in 0..2 {
            list[i] = match field.modes[i] {
                Mode::Rolling if i == 1 && field.modes[0] == Mode::Rolling => None,
                Mode::Rolling => Some(Witness::Cone(i)),
                Mode::Sliding => Some(Witness::Stick(i)),
            };
            if brake_kinks && field.brake_on {
                list[2 + i] = Some(Witness::BrakeKink(i));
            }
        }
        let z = robot_state(y);
        let dirs = slip_directions(field.params, &z);
        let offs = deltas.at(field, &z);
        let mut prev = [0.0; 4];
        for k in 0..4 {
            if let Some(w) = list[k] {
                prev[k] = if disarm.contains(&w) {
                    0.0
                } else {
                    w.value(field, y, &offs, &dirs)
                };
            }
        }
        Self {
            list,
            prev,
            dirs,
            offs,
            deltas,
        }
    }

    /// Values of all witnesses at `y` (0 for absent ones), with the current step's slip directions.
    pub fn values(&self, field: &Field<'_>, y: &[f64; NA]) -> [f64; 4] {
        let mut out = [0.0; 4];
        for k in 0..4 {
            if let Some(w) = self.list[k] {
                out[k] = w.value(field, y, &self.offs, &self.dirs);
            }
        }
        out
    }

    /// Moves on to the next step, which starts at `y`, where the witnesses took the values `cur`
    /// (with the old slip directions). The slip witnesses are re-based on the new slip directions.
    pub fn rebase(&mut self, field: &Field<'_>, y: &[f64; NA], cur: &[f64; 4]) {
        let z = robot_state(y);
        self.dirs = slip_directions(field.params, &z);
        self.offs = self.deltas.at(field, &z);
        for k in 0..4 {
            self.prev[k] = match self.list[k] {
                Some(w @ Witness::Stick(_)) => w.value(field, y, &self.offs, &self.dirs),
                _ => cur[k],
            };
        }
    }

    /// Witnesses that cross on the step whose start values are `self.prev` and end values `cur`,
    /// localised on the dense output `interp` over `[a, b]`. Returns the crossings (at most four).
    pub fn crossings(
        &self,
        field: &Field<'_>,
        cur: &[f64; 4],
        a: f64,
        b: f64,
        tol: f64,
        interp: impl Fn(f64, &mut [f64; NA]),
    ) -> [Option<Crossing>; 4] {
        let mut out = [None; 4];
        for k in 0..4 {
            let Some(w) = self.list[k] else { continue };
            let prev = self.prev[k];
            let sign = w.after_sign(prev);
            if sign == 0.0 {
                continue;
            }
            let (s0, s1) = (sign * prev, sign * cur[k]);
            if s1 < 0.0 {
                continue;
            }
            if s0 >= 0.0 {
                // Only a rolling wheel at the cone boundary at a restart (prev exactly 0) with the force
                // still growing: it slides from the step start.
                if matches!(w, Witness::Cone(_)) && prev == 0.0 && cur[k] > 0.0 {
                    out[k] = Some(Crossing { witness: w, t: a });
                }
                continue;
            }
            let g = |t: f64| {
                let mut y = [0.0; NA];
                interp(t, &mut y);
                sign * w.value(field, &y, &self.offs, &self.dirs)
            };
            out[k] = Some(Crossing {
                witness: w,
                t: illinois(g, a, b, s0, s1, tol),
            });
        }
        out
    }
}

/// Localises a root of `g` on `[a, b]` with `g(a) = ga < 0 ≤ g(b) = gb` by the Illinois variant of
/// regula falsi (with a bisection safeguard). Returns `t` with `g(t) ≥ 0` and a point `< t` within
/// `tol` where `g < 0`.
pub fn illinois(g: impl Fn(f64) -> f64, a: f64, b: f64, ga: f64, gb: f64, tol: f64) -> f64 {
    let (mut lo, mut hi, mut glo, mut ghi) = (a, b, ga, gb);
    let mut side = 0i8;
    for iter in 0..200 {
        if hi - lo <= tol {
            break;
        }
        let width = hi - lo;
        let mut t = if iter % 8 == 7 {
            0.5 * (lo + hi)
        } else {
            hi - ghi * (hi - lo) / (ghi - glo)
        };
        if !(t > lo && t < hi) {
            t = 0.5 * (lo + hi);
        }
        let gt = g(t);
        if gt >= 0.0 {
            hi = t;
            ghi = gt;
            if side == 1 {
                glo *= 0.5;
            }
            side = 1;
        } else {
            lo = t;
            glo = gt;
            if side == -1 {
                ghi *= 0.5;
            }
            side = -1;
        }
        // Guarantee progress when the secant creeps along one side.
        if hi - lo > 0.75 * width && iter % 8 == 6 {
            let mid = 0.5 * (lo + hi);
            let gm = g(mid);
            if gm >= 0.0 {
                hi = mid;
                ghi = gm;
            } else {
                lo = mid;
                glo = gm;
            }
            side = 0;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::illinois;

    #[test]
    fn illinois_brackets_the_root_tightly() {
        let root = 0.3f64.sqrt();
        let t = illinois(|t| t * t - 0.3, 0.0, 1.0, -0.3, 0.7, 1e-14);
        assert!(t >= root && t - root < 1e-13, "{t} vs {root}");
        // A flat, one-sided function still converges.
        let t = illinois(
            |t| (t - 0.9).powi(3) + 1e-30,
            0.0,
            1.0,
            -0.729,
            0.001,
            1e-13,
        );
        assert!((t - 0.9).abs() < 1e-4, "{t}");
    }
}
