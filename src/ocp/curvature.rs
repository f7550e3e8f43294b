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
//! The first derivatives in this sum come from the generic model functions with first-order
//! `num-dual` numbers; the three small second-derivative blocks (`∇²_zz g`, `∇²τ_i`, `∇²_v F_i`) are
//! written out analytically, which is several times cheaper than second-order duals. The tests
//! check each block, and the whole sum, against second-order dual evaluations of the model
//! functions, so a model change that the analytic blocks miss is caught; the finite-difference
//! tests check the result against the full model.

use super::dual::{first_derivative, seed_first, state_with_active, ACTIVE};
use crate::model::{
    brake_torque, embedded_torque, idx, slip_velocities, smooth_friction, state_derivative, Params,
    NU, NX,
};
use num_dual::DualSVec64;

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
///
/// The first derivatives (`∂(λᵀg)/∂(τ, F)`, the slip Jacobians `J_i`, the brake slope) come from
/// the generic model functions with first-order duals; the second derivatives of the three pieces
/// are analytic ([`state_curvature`], [`torque_hessian`], [`friction_hessian`]), each checked against
/// a second-order dual evaluation of the model in the tests.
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
    let g = state_derivative(p, &zc, [d[0], d[1]], [[d[2], d[3]], [d[4], d[5]]])
        .iter()
        .zip(lambda)
        .fold(DualSVec64::from_re(0.0), |acc, (fr, &l)| acc + *fr * l);
    let dg: [f64; 6] = std::array::from_fn(|k| first_derivative(&g, k));

    // ∇²_zz (λᵀg) with the torques and forces fixed: g is then nonlinear in (θ, vx, vy, ω) only.
    let hz = state_curvature(zmid, lambda);
    for (n, &k) in CURVED.iter().enumerate() {
        for (m, &l) in CURVED.iter().enumerate() {
            h[k][l] = hz[n][m];
        }
    }

    // Σ_i ∂(λᵀg)/∂τ_i ∇²τ_i over (α, u_i, w_i).
    for i in 0..2 {
        let ht = torque_hessian(p, zmid[[idx::W1, idx::W2][i]]);
        let at = [ALPHA, ALPHA + 1 + i, WHEEL_SPEED[i]];
        for (k, &ka) in at.iter().enumerate() {
            for (l, &la) in at.iter().enumerate() {
                h[ka][la] += dg[i] * ht[k][l];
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
            // Σ_k dg_k ∇²_v F_ik, a 2×2 matrix, then (m J_i) and J_iᵀ (m J_i).
            let m = friction_hessian(p, v[i], eps, [dg[2 + 2 * i], dg[3 + 2 * i]]);
            let mj: [[f64; 6]; 2] = std::array::from_fn(|a| {
                std::array::from_fn(|l| m[a][0] * jac[0][l] + m[a][1] * jac[1][l])
            });
            for k in 0..ACTIVE.len() {
                let (j0, j1) = (jac[0][k], jac[1][k]);
                if j0 == 0.0 && j1 == 0.0 {
                    continue;
                }
                for l in 0..ACTIVE.len() {
                    h[k][l] += j0 * mj[0][l] + j1 * mj[1][l];
                }
            }
        }
    }
    h
}

/// `∇²(λᵀg)` over `(θ, vx, vy, ω)` at fixed torques and forces, where [`state_derivative`] is
/// curved: in the kinematics `(vx cos θ − vy sin θ, vx sin θ + vy cos θ)` (rows 0, 1) and in
/// `h(ν) = (ω vy, −ω vx)` (rows 3, 4); every other entry of `g` is affine in `z`.
fn state_curvature(z: &[f64; NX], lambda: &[f64]) -> [[f64; 4]; 4] {
    let (s, c) = z[idx::THETA].sin_cos();
    let (vx, vy) = (z[idx::VX], z[idx::VY]);
    let (l0, l1) = (lambda[0], lambda[1]);
    // Positions in (θ, vx, vy, ω).
    const TH: usize = 0;
    const VX: usize = 1;
    const VY: usize = 2;
    const OM: usize = 3;
    let mut h = [[0.0; 4]; 4];
    // λ0 (vx c − vy s) + λ1 (vx s + vy c).
    h[TH][TH] = -(l0 * (vx * c - vy * s) + l1 * (vx * s + vy * c));
    h[TH][VX] = l1 * c - l0 * s;
    h[TH][VY] = -(l0 * c + l1 * s);
    // λ3 ω vy − λ4 ω vx.
    h[VY][OM] = lambda[3];
    h[VX][OM] = -lambda[4];
    for (a, b) in [(TH, VX), (TH, VY), (VY, OM), (VX, OM)] {
        h[b][a] = h[a][b];
    }
    h
}

/// `∇²τ` of the [`embedded_torque`] `τ = α u + (1 − α) b(w)` over `(α, u, w)`: the brake law `b`
/// is piecewise linear (Eq. 8), so the only curvature is the bilinear coupling, `∂²τ/∂α∂u = 1`,
/// `∂²τ/∂α∂w = −b'(w)` (the brake slope from a first-order dual, zero when saturated).
fn torque_hessian(p: &Params, w: f64) -> [[f64; 3]; 3] {
    let [dw] = seed_first([w]);
    let db = -first_derivative(&brake_torque(p, dw), 0);
    [[0.0, 1.0, db], [1.0, 0.0, 0.0], [db, 0.0, 0.0]]
}

/// `Σ_k d_k ∇²_v F_k` of the [`smooth_friction`] law `F = −c v / s`, `c = μ_d N`,
/// `s = sqrt(|v|² + ε²)`:
///
/// ```text
/// ∂²F_k/∂v_a∂v_b = c/s³ (δ_ka v_b + δ_kb v_a + δ_ab v_k − 3 v_k v_a v_b / s²)
/// Σ_k d_k ∂²F_k/∂v_a∂v_b = c/s³ (d_a v_b + d_b v_a + δ_ab (d·v) − 3 (d·v) v_a v_b / s²)
/// ```
fn friction_hessian(p: &Params, v: [f64; 2], eps: f64, d: [f64; 2]) -> [[f64; 2]; 2] {
    let s2 = v[0] * v[0] + v[1] * v[1] + eps * eps;
    let inv_s2 = s2.recip();
    let k = p.sliding_force() * inv_s2 * inv_s2.sqrt();
    let dv = d[0] * v[0] + d[1] * v[1];
    let q = 3.0 * dv * inv_s2;
    std::array::from_fn(|a| {
        std::array::from_fn(|b| {
            let diag = if a == b { dv } else { 0.0 };
            k * (d[a] * v[b] + d[b] * v[a] + diag - q * v[a] * v[b])
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::smooth_dynamics;
    use crate::ocp::dual::{hessian_entry, seed_second};
    use num_dual::Dual2SVec64;

    const LAMBDA: [f64; NX] = [0.3, -1.2, 0.7, 0.4, -0.9, 1.1, 0.2, -0.5];

    /// States and controls: brake unsaturated on both wheels, saturated on both, mixed; slip
    /// velocities from large to below ε.
    fn points() -> [([f64; NX], [f64; NU]); 4] {
        [
            (
                [0.3, -1.0, 0.7, 0.4, -0.2, 0.3, 1.1, -0.6],
                [0.6, 12.0, -7.0],
            ),
            (
                [0.0, 2.0, -2.1, -1.4, 0.5, -0.8, 3.5, -4.0],
                [0.2, -3.0, 25.0],
            ),
            (
                [1.0, 0.5, 2.9, 0.01, 0.003, -0.02, 3.2, -0.15],
                [1.0, 0.5, -1.0],
            ),
            (
                [0.0, 0.0, -0.4, 0.2, -0.01, 0.05, -1.1, -0.8],
                [0.0, 30.0, -30.0],
            ),
        ]
    }

    fn assert_close(e: f64, full: f64, what: &str) {
        assert!(
            (e - full).abs() <= 1e-12 * full.abs().max(1.0),
            "{what}: {e} vs {full}"
        );
    }

    /// `h` against the Hessian of `λᵀ g(z, u)` by one second-order dual evaluation of `g` over the
    /// active states and the controls at `(zmid, u)`.
    fn assert_matches_full_duals<H: AsRef<[R]>, R: AsRef<[f64]>>(
        h: &H,
        zmid: &[f64; NX],
        u: &[f64; NU],
        g: impl Fn(&[Dual2SVec64<9>; NX], &[Dual2SVec64<9>; NU]) -> [Dual2SVec64<9>; NX],
    ) {
        let mut w = [0.0; INPUTS];
        for (k, &i) in ACTIVE.iter().enumerate() {
            w[k] = zmid[i];
        }
        w[ALPHA..].copy_from_slice(u);
        let d = seed_second(w);
        let z = state_with_active(zmid, &d[..6]);
        let f = g(&z, &[d[6], d[7], d[8]]);
        let l = f
            .iter()
            .zip(&LAMBDA)
            .fold(Dual2SVec64::<9>::from_re(0.0), |acc, (fr, &l)| {
                acc + *fr * l
            });
        for (k, row) in h.as_ref().iter().enumerate() {
            for (m, &e) in row.as_ref().iter().enumerate() {
                assert_close(e, hessian_entry(&l, k, m), &format!("({k}, {m})"));
            }
        }
    }

    /// The decomposition equals one second-order evaluation of the whole vector field.
    #[test]
    fn chain_rule_matches_the_full_dual_evaluation() {
        let p = Params::default();
        for (zmid, u) in points() {
            for eps in [0.05, 1e-3] {
                let h = vector_field_hessian(&p, &zmid, &u, Friction::Smooth(eps), &LAMBDA);
                assert_matches_full_duals(&h, &zmid, &u, |z, u| smooth_dynamics(&p, z, u, eps));
            }
        }
    }

    /// With given forces (constants), the same against a second-order evaluation of `g`.
    #[test]
    fn given_forces_match_the_full_dual_evaluation() {
        let p = Params::default();
        let forces = [[1.3, -0.4], [-2.2, 0.9]];
        for (zmid, u) in points() {
            let h = vector_field_hessian(&p, &zmid, &u, Friction::Given(forces), &LAMBDA);
            let fc = forces.map(|f| f.map(Dual2SVec64::<9>::from_re));
            assert_matches_full_duals(&h, &zmid, &u, |z, u| {
                state_derivative(&p, z, torques(&p, z, *u), fc)
            });
        }
    }

    /// Each analytic block against second-order duals of the model function it stands for.
    #[test]
    fn analytic_blocks_match_second_order_duals() {
        let p = Params::default();
        for (zmid, u) in points() {
            // ∇²_zz (λᵀg) at fixed torques and forces, over all active states.
            let tau = torques(&p, &zmid, u);
            let forces = [[0.7, -1.1], [0.2, 2.4]];
            let d = seed_second(ACTIVE.map(|i| zmid[i]));
            let z = state_with_active(&zmid, &d);
            let c = |x: f64| Dual2SVec64::<6>::from_re(x);
            let f = state_derivative(&p, &z, tau.map(c), forces.map(|f| f.map(c)));
            let l = f
                .iter()
                .zip(&LAMBDA)
                .fold(c(0.0), |acc, (fr, &l)| acc + *fr * l);
            let hz = state_curvature(&zmid, &LAMBDA);
            for k in 0..ACTIVE.len() {
                for m in 0..ACTIVE.len() {
                    let e = match (
                        CURVED.iter().position(|&q| q == k),
                        CURVED.iter().position(|&q| q == m),
                    ) {
                        (Some(a), Some(b)) => hz[a][b],
                        _ => 0.0,
                    };
                    assert_close(e, hessian_entry(&l, k, m), &format!("g ({k}, {m})"));
                }
            }
            // ∇²τ_i over (α, u_i, w_i).
            for i in 0..2 {
                let wi = zmid[[idx::W1, idx::W2][i]];
                let [a, ui, w] = seed_second([u[0], u[1 + i], wi]);
                let t = embedded_torque(&p, a, ui, w);
                let ht = torque_hessian(&p, wi);
                for k in 0..3 {
                    for m in 0..3 {
                        assert_close(ht[k][m], hessian_entry(&t, k, m), &format!("τ ({k}, {m})"));
                    }
                }
            }
            // Σ_k d_k ∇²_v F_k.
            let weights = [0.8, -1.7];
            for v in slip_velocities(&p, &zmid) {
                for eps in [0.05, 1e-3] {
                    let fv = smooth_friction(&p, seed_second(v), eps);
                    let m = friction_hessian(&p, v, eps, weights);
                    for a in 0..2 {
                        for b in 0..2 {
                            let full = weights[0] * hessian_entry(&fv[0], a, b)
                                + weights[1] * hessian_entry(&fv[1], a, b);
                            assert!(
                                (m[a][b] - full).abs() <= 1e-10 * full.abs().max(1.0),
                                "F ({a}, {b}) at {v:?}, ε {eps}: {} vs {full}",
                                m[a][b]
                            );
                        }
                    }
                }
            }
        }
    }
}
