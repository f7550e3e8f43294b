//! The blend's brake term under a stiff brake: the brake torque of Eq. 20 evaluated at a fitted
//! point of the interval instead of the midpoint (`[mpc] brake_model = "stiff_blend"`, what `auto`
//! uses under `realization = "fast_pwm"` when the brake is stiff for the interval).
//!
//! # Why
//!
//! A fast PWM driver applies the blend `α u + (1 − α) u_brake(w)` exactly (MODEL.md §7), so the
//! blend is the right model; what goes wrong with a shorted-winding brake is its integration. The
//! stiff term `−(1 − α) K_b w / I_s` of a wheel's rate, integrated by the implicit midpoint rule
//! over `h`, decays by `R_mid(x) = (1 − x/2)/(1 + x/2)`, `x = h (1 − α) K_b / I_s`: A- but not
//! L-stable, −0.81 on the TurtleBot3 Burger (`x` = 18.7 at `α = 0`) and −0.93 on the Waffle (57),
//! so the predicted wheel rate rings (`w_{j+1} ≈ −w_j`) where the plant's stops.
//!
//! # The rule (θ-form, fitted)
//!
//! In the defect of interval `j`, `(z_{j+1} − z_j)/h − f(z_mid, u_j) = 0`, only the brake torque
//! of each wheel moves, from `u_brake(w_mid)` to `u_brake(w_θ)`,
//!
//! ```text
//! w_θ,i = (1 − θ) w_j,i + θ w_{j+1,i} = w_mid,i + (θ − ½) (w_{j+1,i} − w_j,i),
//! θ(x) = 1/(1 − e^{−x}) − 1/x,        x = h (1 − α_j) K_b / I_s.
//! ```
//!
//! For a free wheel (`u_brake = −K_b w`, no friction) the interval then decays by
//! `(1 − (1 − θ) x)/(1 + θ x) = e^{−x}`: exact for any `x` (exponential fitting), and L-stable
//! (`θ → 1`, implicit Euler, as `x → ∞`); `θ → ½ + x/12` as `x → 0`, the midpoint rule, so the
//! rule is second order where the brake is soft. `θ` depends on `α_j` smoothly (it is analytic in
//! `x`), so the derivatives stay exact. A saturated brake (`|w| > u_max/K_b`) is a constant torque,
//! which the point does not change.
//!
//! **The rolling case.** On a rolling wheel the brake acts, through the (stiff) smooth friction,
//! on the wheel plus its share of the body's inertia, `I_eff ≫ I_s`, so the true decay is
//! `e^{−x_eff}`, `x_eff = x I_s/I_eff`. With the midpoint friction tying the wheel to the body,
//! the rule then behaves as the θ-method with the `θ` of `x` (near 1) on the slow decay: its
//! factor `(1 − (1 − θ) x_eff)/(1 + θ x_eff)` is first-order accurate, between implicit Euler's
//! `1/(1 + x_eff)` and the midpoint's. It does not under-predict the braking of a rolling robot
//! (as fitting the *gain* to `I_s` would: `K̃ = K_b tanh(x/2)/(x/2)` is 0.11 K_b on the Burger),
//! it over-predicts the remaining speed by at most `1/(1 + x_eff) − e^{−x_eff}` (≤ 0.16 of the
//! rate, at `x_eff` ≈ 1.3). The tests bound both cases against the averaged plant.
//!
//! # Measured (the choice)
//!
//! Over one interval against the averaged fast-PWM plant (`tests/stiff_blend.rs`, the TurtleBot3
//! Burger's shorted brake, robot units): sliding with `x = 9.3`, 3.8e-7 (the midpoint: 0.55);
//! rolling to a stop (`x = 18.7`, `x_eff = 7.9`), 9.5e-3 (midpoint 8.5e-2). In the zoo under
//! `fast_pwm` (`slipmpc zoo --set mpc.realization=fast_pwm`): 42/42 closed loops succeed (35/42
//! with the midpoint), 22 fallbacks, all in the TurtleBots' point tasks' cold schemes at `α ≈ 1`
//! (the skid; the brake nearly off); one-step prediction error median over cases 2.5e-4, largest
//! case median 6.7e-4, largest 1.25 (step 0's stick inside the interval). The brake at the end node
//! (`θ = 1`) did as well in the loop (19 fallbacks on the TurtleBots, Kobuki and the paper robot,
//! against 22) but predicts worse (largest case median 9.1e-4) and is first order where the brake is
//! only moderately stiff; the fitted point is exact for the sliding decay. README, "Stiff brakes
//! under fast PWM".
//!
//! # Derivatives
//!
//! The change is a correction of the two wheel rows of the vector field,
//!
//! ```text
//! g_i(α, w_mid,i, δ_i) = (1 − α) (u_brake(w_mid,i + (θ(x) − ½) δ_i) − u_brake(w_mid,i)) / I_s,
//! δ_i = w_{j+1,i} − w_j,i,
//! ```
//!
//! added to the blend's field, whose derivatives are unchanged. `g_i`'s gradient and Hessian over
//! its three inputs come from second-order `num-dual` numbers, and the linear map
//! `(α, w_mid, δ) ← (α_j, w_j,i, w_{j+1,i})` spreads them onto the interval's locals. The
//! corrected entries are all in the blend's patterns (the wheel rows already depend on `w_j`,
//! `w_{j+1}` and `α_j`).

use super::assembly::LocalBlock;
use crate::model::{idx, Field, Scalar, NX};
use num_dual::Dual2SVec64;

/// Where the predictor's blend evaluates the brake torque within an interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BrakePoint {
    /// At the midpoint `w_mid`, with the rest of the field (the paper's).
    #[default]
    Midpoint,
    /// At the fitted point `w_θ` of the module docs: exact decay of a free wheel, L-stable.
    Fitted,
}

/// `θ(x) = 1/(1 − e^{−x}) − 1/x` for `x ≥ 0`; below `x = 0.1` its series
/// `½ + x/12 − x³/720 + x⁵/30240` (the closed form cancels there; the series' error is below
/// 1e-13).
pub fn fitted_theta<T: Scalar>(x: T) -> T {
    if x.re() < 0.1 {
        let x2 = x * x;
        x * (x2 * (x2 * (1.0 / 30240.0) - 1.0 / 720.0) + 1.0 / 12.0) + 0.5
    } else {
        (T::from(1.0) - (-x).exp()).recip() - x.recip()
    }
}

/// The correction `g(α, w_mid, δ)` of spin DOF `dof`'s rate row (module docs; `I_s` that DOF's
/// spin inertia), in the units of `field` and `h`.
pub fn brake_correction<T: Scalar>(
    field: &Field,
    dof: usize,
    h: f64,
    alpha: T,
    w_mid: T,
    delta: T,
) -> T {
    let inv_i = 1.0 / field.spin_inertia[dof];
    let one_minus = T::from(1.0) - alpha;
    let x = one_minus * (h * field.brake_gain * inv_i);
    let w = w_mid + (fitted_theta(x) - 0.5) * delta;
    one_minus * (field.brake_torque(w) - field.brake_torque(w_mid)) * inv_i
}

/// The wheel rows of `z'` that the fitted point changes.
pub(crate) const WHEELS: [usize; 2] = [idx::W1, idx::W2];

/// `g_i` for both wheels of interval `[z_j, z_{j+1}]` with `α`.
pub(crate) fn corrections(
    field: &Field,
    h: f64,
    alpha: f64,
    zj: &[f64; NX],
    zn: &[f64; NX],
) -> [f64; 2] {
    std::array::from_fn(|d| {
        let i = WHEELS[d];
        let (mid, delta) = (0.5 * (zj[i] + zn[i]), zn[i] - zj[i]);
        brake_correction(field, d, h, alpha, mid, delta)
    })
}

/// `g_i`'s value, gradient and Hessian over `(α, w_mid, δ)`, mapped onto the locals
/// `(α_j, w_j,i, w_{j+1,i})`: `∂(α, w_mid, δ)/∂(α_j, w_j, w_{j+1}) = [[1,0,0],[0,½,½],[0,−1,1]]`.
fn local_derivatives(
    field: &Field,
    dof: usize,
    h: f64,
    alpha: f64,
    wj: f64,
    wn: f64,
) -> (f64, [f64; 3], [[f64; 3]; 3]) {
    let d: [Dual2SVec64<3>; 3] = super::dual::seed_second([alpha, 0.5 * (wj + wn), wn - wj]);
    let g = brake_correction(field, dof, h, d[0], d[1], d[2]);
    let grad: [f64; 3] = std::array::from_fn(|k| g.v1.0.as_ref().map_or(0.0, |m| m[k]));
    let hess: [[f64; 3]; 3] =
        std::array::from_fn(|k| std::array::from_fn(|l| super::dual::hessian_entry(&g, k, l)));
    const A: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 0.5, 0.5], [0.0, -1.0, 1.0]];
    let lg: [f64; 3] = std::array::from_fn(|a| (0..3).map(|k| grad[k] * A[k][a]).sum());
    let lh: [[f64; 3]; 3] = std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            (0..3)
                .map(|k| (0..3).map(|l| A[k][a] * hess[k][l] * A[l][b]).sum::<f64>())
                .sum()
        })
    });
    (g.re, lg, lh)
}

/// Interval locals of `g_i`'s inputs: `α_j` (local `alpha`), `w_j,i`, `w_{j+1,i}` (`next + i`).
fn locals(alpha: usize, next: usize, i: usize) -> [usize; 3] {
    [alpha, i, next + i]
}

/// The data one interval's correction needs: the parameters and step (in the NLP's units), `α_j`,
/// the end nodes, and where `α_j` and `z_{j+1}` sit in the interval's locals.
pub(crate) struct Interval<'a> {
    /// The vector field (in the NLP's units).
    pub field: &'a Field,
    /// Interval length `h`.
    pub step: f64,
    /// `α_j`.
    pub alpha: f64,
    /// `z_j`.
    pub start: &'a [f64; NX],
    /// `z_{j+1}`.
    pub end: &'a [f64; NX],
    /// Local index of `α_j`.
    pub alpha_local: usize,
    /// Local index of `z_{j+1}`.
    pub next_local: usize,
}

/// Adds `−row_i ∂g_i/∂(locals)` to the defect Jacobian block (the defect is `… − f − g`, scaled
/// by the row factor `rows[i]`).
pub(crate) fn add_jacobian(iv: &Interval<'_>, rows: &[f64; NX], block: &mut LocalBlock) {
    for (d, i) in WHEELS.into_iter().enumerate() {
        let (_, grad, _) =
            local_derivatives(iv.field, d, iv.step, iv.alpha, iv.start[i], iv.end[i]);
        for (a, col) in locals(iv.alpha_local, iv.next_local, i)
            .into_iter()
            .enumerate()
        {
            block.add(i, col, -grad[a] * rows[i]);
        }
    }
}

/// Adds `−Σ_i λ̃_i ∇²g_i` (λ̃ the multipliers times the row factors) to the lower triangle of the
/// Lagrangian Hessian block.
pub(crate) fn add_hessian(iv: &Interval<'_>, lam: &[f64; NX], block: &mut LocalBlock) {
    for (d, i) in WHEELS.into_iter().enumerate() {
        let (_, _, hess) =
            local_derivatives(iv.field, d, iv.step, iv.alpha, iv.start[i], iv.end[i]);
        let loc = locals(iv.alpha_local, iv.next_local, i);
        for a in 0..3 {
            for b in 0..3 {
                // Lower triangle: row local ≥ column local (`loc` is increasing).
                if loc[a] >= loc[b] {
                    block.add(loc[a], loc[b], -lam[i] * hess[a][b]);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn theta_fits_the_free_decay_and_joins_its_series() {
        for x in [1e-6_f64, 0.05, 0.0999, 0.1, 0.5, 2.0, 18.7, 57.0, 1e3] {
            let t = fitted_theta(x);
            let r = (1.0 - (1.0 - t) * x) / (1.0 + t * x);
            assert!((r - (-x).exp()).abs() < 1e-12, "x = {x}: {r}");
        }
        // The series and the closed form agree on both sides of x = 0.1 (the closed form loses
        // ~1e-16/x² there).
        for x in [0.0999_f64, 0.1001] {
            let closed = 1.0 / (1.0 - (-x).exp()) - 1.0 / x;
            let x2 = x * x;
            let series = 0.5 + x / 12.0 - x * x2 / 720.0 + x * x2 * x2 / 30240.0;
            assert!((fitted_theta(x) - closed).abs() < 1e-12);
            assert!((series - closed).abs() < 1e-12);
        }
        assert_eq!(fitted_theta(0.0_f64), 0.5);
        assert!((fitted_theta(1e4_f64) - 1.0).abs() < 2e-4);
    }

    #[test]
    fn local_derivatives_match_finite_differences() {
        let p = crate::model::Params {
            brake_gain: 2.0,
            ..Default::default()
        };
        let field = Field::of(&p);
        let h = 0.1;
        let (alpha, wj, wn) = (0.3, 0.8, -0.4);
        let (_, grad, hess) = local_derivatives(&field, 1, h, alpha, wj, wn);
        let f = |v: [f64; 3]| local_derivatives(&field, 1, h, v[0], v[1], v[2]);
        let e = 1e-6;
        for a in 0..3 {
            let mut hi = [alpha, wj, wn];
            let mut lo = hi;
            hi[a] += e;
            lo[a] -= e;
            let (gh, dh, _) = f(hi);
            let (gl, dl, _) = f(lo);
            let fd = (gh - gl) / (2.0 * e);
            assert!(
                (fd - grad[a]).abs() < 1e-6 * (1.0 + fd.abs()),
                "grad {a}: {fd} vs {}",
                grad[a]
            );
            for b in 0..3 {
                let fd2 = (dh[b] - dl[b]) / (2.0 * e);
                assert!(
                    (fd2 - hess[a][b]).abs() < 1e-5 * (1.0 + fd2.abs()),
                    "hess {a}{b}: {fd2} vs {}",
                    hess[a][b]
                );
            }
        }
    }
}
