//! Seeding and reading `num-dual` numbers for the per-interval derivatives.
//!
//! The model's vector field and slip cost do not depend on the position `(x, y)` (the dynamics are
//! translation invariant), so derivatives are taken only with respect to the [`ACTIVE`] states; the
//! position enters the defects only through the difference quotient. The tests check this against
//! finite differences, so a model change that breaks it is caught.

use crate::model::{idx, Scalar, NX};
use num_dual::{Dual2SVec64, DualSVec64};

/// The states the vector field and the slip cost depend on: `θ, vx, vy, ω, w1, w2`.
pub(crate) const ACTIVE: [usize; 6] = [idx::THETA, idx::VX, idx::VY, idx::OMEGA, idx::W1, idx::W2];

/// Whether state component `i` is in [`ACTIVE`].
pub(crate) fn is_active(i: usize) -> bool {
    ACTIVE.contains(&i)
}

/// First-order duals of `values`, variable `k` seeded with the unit direction `e_k`.
#[inline]
pub(crate) fn seed_first<const D: usize>(values: [f64; D]) -> [DualSVec64<D>; D] {
    std::array::from_fn(|k| DualSVec64::from_re(values[k]).derivative(k))
}

/// Second-order duals of `values`, variable `k` seeded with the unit direction `e_k`.
#[inline]
pub(crate) fn seed_second<const D: usize>(values: [f64; D]) -> [Dual2SVec64<D>; D] {
    std::array::from_fn(|k| Dual2SVec64::from_re(values[k]).derivative(k))
}

/// A state whose [`ACTIVE`] components are the duals `active` and whose position is the constant
/// `(z[0], z[1])`.
#[inline]
pub(crate) fn state_with_active<T: Scalar>(z: &[f64; NX], active: &[T]) -> [T; NX] {
    let mut out = [T::from(0.0); NX];
    out[idx::X] = T::from(z[idx::X]);
    out[idx::Y] = T::from(z[idx::Y]);
    for (k, &i) in ACTIVE.iter().enumerate() {
        out[i] = active[k];
    }
    out
}

/// `∂d/∂x_k` of a first-order dual.
#[inline]
pub(crate) fn first_derivative<const D: usize>(d: &DualSVec64<D>, k: usize) -> f64 {
    d.eps.0.as_ref().map_or(0.0, |m| m[k])
}

/// `∂²d/∂x_k∂x_l` of a second-order dual.
#[inline]
pub(crate) fn hessian_entry<const D: usize>(d: &Dual2SVec64<D>, k: usize, l: usize) -> f64 {
    d.v2.0.as_ref().map_or(0.0, |m| m[(k, l)])
}

/// How the 9 inputs `w = (z_mid[ACTIVE], α, u1, u2)` of an interval's vector field map to the local
/// variables `[z_j, u_j, …, z_{j+1}]` (`z_{j+1}` starting at local index `next`): `(local, input,
/// ∂input/∂local)`, in increasing local order. `z_mid = (z_j + z_{j+1}) / 2` gives the factor ½.
pub(crate) fn midpoint_inputs(next: usize) -> [(usize, usize, f64); 15] {
    let mut out = [(0, 0, 0.0); 15];
    for (k, &i) in ACTIVE.iter().enumerate() {
        out[k] = (i, k, 0.5);
        out[9 + k] = (next + i, k, 0.5);
    }
    for c in 0..3 {
        out[6 + c] = (NX + c, 6 + c, 1.0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_accessors_read_derivatives() {
        let [a, b] = seed_second([2.0, 3.0]);
        let d = a * a * b;
        assert_eq!(d.re, 12.0);
        assert_eq!(hessian_entry(&d, 0, 0), 6.0);
        assert_eq!(hessian_entry(&d, 0, 1), 4.0);
        assert_eq!(hessian_entry(&d, 1, 1), 0.0);
        let [a, b] = seed_first([2.0, 3.0]);
        let d = a * b;
        assert_eq!(
            (first_derivative(&d, 0), first_derivative(&d, 1)),
            (3.0, 2.0)
        );
    }

    #[test]
    fn midpoint_inputs_are_sorted_by_local() {
        let m = midpoint_inputs(11);
        assert!(m.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(m[6], (8, 6, 1.0));
        assert_eq!(m[14], (18, 5, 0.5));
    }
}
