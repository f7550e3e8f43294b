//! Second derivatives of one interval's vector field, `∇²(λᵀ f)` over the 9 inputs
//! `w = (z_mid[ACTIVE], α, u1, u2)`, by an exact chain rule over the model's building blocks.
//!
//! Eq. 1 is affine in the wheel torques and the contact forces with constant coefficients
//! (`M ν' = h(ν) + B τ + J1ᵀ F1 + J2ᵀ F2`, `M`, `B`, `J_i` constant), and the slip velocities are
//! linear, `v_ri = J_i ν`. Writing `f(w) = g(z, τ(w), F(w))` with `g` = [`state_derivative`],
//! `τ_i` = [`embedded_torque`]`(α, u_i, w_i)` and `F_i` = [`smooth_friction`]`(v_ri(z))`:
//!
//! ```text
//! ∇²(λᵀf) = ∇²_zz (λᵀg)(z; τ, F fixed)
//!         + Σ_i  ∂(λᵀg)/∂τ_i · ∇²τ_i(α, u_i, w_i)
//!         + Σ_ik ∂(λᵀg)/∂F_ik · J_iᵀ ∇²_v F_ik(v_ri) J_i          (smooth friction only)
//! ```
//!
//! (the cross terms of `g` between `z` and `(τ, F)` and its second derivatives in `(τ, F)` vanish;
//! at fixed `τ, F`, `g` is curved only in `θ, vx, vy, ω`).
//! Each piece is evaluated with `num-dual` numbers of the smallest dimension that covers it — the
//! same generic model functions, an order of magnitude cheaper than one second-order evaluation over
//! all 9 inputs. The finite-difference tests check the result against the full model.

use super::dual::{
    first_derivative, hessian_entry, seed_first, seed_second, state_with_active, ACTIVE,
};
use crate::model::{
    embedded_torque, idx, slip_velocities, smooth_friction, state_derivative, Params, NU, NX,
};
use num_dual::{Dual2SVec64, DualSVec64};

/// Number of vector-field inputs `w = (z_mid[ACTIVE], α, u1, u2)`.
pub(crate) const INPUTS: usize = ACTIVE.len() + NU;

/// Position of `α`, `u1`, `u2` in `w`.
const ALPHA: usize = ACTIVE.len();

/// Positions in `w` of the states in which [`state_derivative`] is nonlinear at fixed torques and
/// forces: `θ, vx, vy, ω` (the kinematics and the term `h(ν)` of Eq. 1; the wheel speeds enter only
/// through the torques and forces).
const CURVED: [usize; 4] = [0, 1, 2, 3];

/// Position of each wheel speed `w_i` in `w`.
const WHEEL_SPEED: [usize; 2] = [4, 5];

/// How the contact forces enter the vector field.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Friction {
    /// The smooth law `F_i = −μ_d N v_ri / sqrt(|v_ri|² + ε²)` with this `ε`.
    Smooth(f64),
    /// Given forces (variables of the NLP, constants for `w`).
    Given([[f64; 2]; 2]),
}

/// The wheel torques of Eq. 20 at `z` for `u = (α, u1, u2)`.
pub(crate) fn torques<T: crate::model::Scalar>(p: &Params, z: &[T; NX], u: [T; NU]) -> [T; 2] {
    [
        embedded_torque(p, u[0], u[1], z[idx::W1]),
        embedded_torque(p, u[0], u[2], z[idx::W2]),
    ]
}

/// The full symmetric `∇²(Σ_r λ_r f_r)` over `w` at `(z_mid, u)`.
pub(crate) fn vector_field_hessian(
    p: &Params,
    zmid: &[f64; NX],
    u: &[f64; NU],
    friction: Friction,
    lambda: &[f64],
) -> [[f64; INPUTS]; INPUTS] {
    let mut h = [[0.0; INPUTS]; INPUTS];
    let tau = torques(p, zmid, *u);
    let v = slip_velocities(p, zmid);
    let forces = match friction {
        Friction::Smooth(eps) => [smooth_friction(p, v[0], eps), smooth_friction(p, v[1], eps)],
        Friction::Given(f) => f,
    };
    let weighted = |f: &[DualSVec64<6>; NX]| -> DualSVec64<6> {
        f.iter()
            .zip(lambda)
            .fold(DualSVec64::from_re(0.0), |acc, (fr, &l)| acc + *fr * l)
    };

    // ∂(λᵀg)/∂(τ1, τ2, F1x, F1y, F2x, F2y): g is affine in them.
    let d = seed_first([
        tau[0],
        tau[1],
        forces[0][0],
        forces[0][1],
        forces[1][0],
        forces[1][1],
    ]);
    let zc = zmid.map(DualSVec64::from_re);
    let g = weighted(&state_derivative(
        p,
        &zc,
        [d[0], d[1]],
        [[d[2], d[3]], [d[4], d[5]]],
    ));
    let dg: [f64; 6] = std::array::from_fn(|k| first_derivative(&g, k));

    // ∇²_zz (λᵀg) with the torques and forces fixed: g is then nonlinear in (θ, vx, vy, ω) only.
    let dz = seed_second(CURVED.map(|k| zmid[ACTIVE[k]]));
    let fixed = |x: f64| Dual2SVec64::<4>::from_re(x);
    let mut z = zmid.map(fixed);
    for (n, &k) in CURVED.iter().enumerate() {
        z[ACTIVE[k]] = dz[n];
    }
    let fz = state_derivative(p, &z, tau.map(fixed), forces.map(|f| f.map(fixed)));
    let lz = fz
        .iter()
        .zip(lambda)
        .fold(fixed(0.0), |acc, (fr, &l)| acc + *fr * l);
    for (n, &k) in CURVED.iter().enumerate() {
        for (m, &l) in CURVED.iter().enumerate() {
            h[k][l] = hessian_entry(&lz, n, m);
        }
    }

    // Σ_i ∂(λᵀg)/∂τ_i ∇²τ_i over (α, u_i, w_i).
    for i in 0..2 {
        let [a, ui, wi] = seed_second([u[0], u[1 + i], zmid[[idx::W1, idx::W2][i]]]);
        let t = embedded_torque(p, a, ui, wi);
        let at = [ALPHA, ALPHA + 1 + i, WHEEL_SPEED[i]];
        for (k, &ka) in at.iter().enumerate() {
            for (l, &la) in at.iter().enumerate() {
                h[ka][la] += dg[i] * hessian_entry(&t, k, l);
            }
        }
    }

    // Σ_ik ∂(λᵀg)/∂F_ik J_iᵀ ∇²_v F_ik J_i for the smooth law.
    if let Friction::Smooth(eps) = friction {
        let dz1 = seed_first(ACTIVE.map(|i| zmid[i]));
        let vj = slip_velocities(p, &state_with_active(zmid, &dz1));
        for i in 0..2 {
            let jac: [[f64; 6]; 2] =
                std::array::from_fn(|c| std::array::from_fn(|k| first_derivative(&vj[i][c], k)));
            let dv = seed_second(v[i]);
            let fv = smooth_friction(p, dv, eps);
            // Σ_k dg_k ∇²_v F_ik, a 2×2 matrix.
            let m: [[f64; 2]; 2] = std::array::from_fn(|a| {
                std::array::from_fn(|b| {
                    (0..2)
                        .map(|k| dg[2 + 2 * i + k] * hessian_entry(&fv[k], a, b))
                        .sum()
                })
            });
            for k in 0..ACTIVE.len() {
                for l in 0..ACTIVE.len() {
                    let mut s = 0.0;
                    for a in 0..2 {
                        for b in 0..2 {
                            s += jac[a][k] * m[a][b] * jac[b][l];
                        }
                    }
                    h[k][l] += s;
                }
            }
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::smooth_dynamics;

    /// The decomposition equals one second-order evaluation of the whole vector field.
    #[test]
    fn chain_rule_matches_the_full_dual_evaluation() {
        let p = Params::default();
        let lambda = [0.3, -1.2, 0.7, 0.4, -0.9, 1.1, 0.2, -0.5];
        for (zmid, u) in [
            (
                [0.3, -1.0, 0.7, 0.4, -0.2, 0.3, 1.1, -0.6],
                [0.6, 12.0, -7.0],
            ),
            (
                [0.0, 2.0, -2.1, -1.4, 0.5, -0.8, 3.5, -4.0],
                [0.2, -3.0, 25.0],
            ),
        ] {
            let eps = 0.05;
            let h = vector_field_hessian(&p, &zmid, &u, Friction::Smooth(eps), &lambda);
            let mut w = [0.0; INPUTS];
            for (k, &i) in ACTIVE.iter().enumerate() {
                w[k] = zmid[i];
            }
            w[ALPHA..].copy_from_slice(&u);
            let d = seed_second(w);
            let z = state_with_active(&zmid, &d[..6]);
            let f = smooth_dynamics(&p, &z, &[d[6], d[7], d[8]], eps);
            let l = f
                .iter()
                .zip(&lambda)
                .fold(Dual2SVec64::<9>::from_re(0.0), |acc, (fr, &l)| {
                    acc + *fr * l
                });
            for (k, row) in h.iter().enumerate() {
                for (m, &e) in row.iter().enumerate() {
                    let full = hessian_entry(&l, k, m);
                    assert!(
                        (e - full).abs() <= 1e-12 * full.abs().max(1.0),
                        "({k}, {m}): {e} vs {full}"
                    );
                }
            }
        }
    }
}
