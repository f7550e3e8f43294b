//! Small dense symmetric linear algebra with a fixed capacity: the rank-revealing solves of the
//! contact mechanics ([`super::mechanics`]) and of the normal loads ([`super::loads`]).
//!
//! # Algorithm
//!
//! A symmetric positive semi-definite `k × k` matrix `G` (`k ≤` [`CAP`]) is diagonalised by the
//! cyclic Jacobi method: sweep over the off-diagonal pairs `(p, q)`, annihilate each with a plane
//! rotation (Rutishauser's stable formulas: `θ = (g_qq − g_pp) / (2 g_pq)`,
//! `t = sgn θ / (|θ| + sqrt(θ² + 1))`, `c = 1/sqrt(1 + t²)`, `s = t c`), accumulate the rotations
//! into `V`, until the off-diagonal mass is below `1e-30` of the diagonal's (quadratic convergence:
//! 5–8 sweeps for the sizes here). Then `G = V Λ Vᵀ`, and the minimum-norm solution of `G x = b`
//! (the Moore–Penrose pseudo-inverse applied to `b`) is `x = Σ_{λ_i > tol} v_i (v_iᵀ b) / λ_i`, with
//! `tol = RANK_TOLERANCE · max λ`. An eigenvalue below `tol` is a redundant direction (two stuck
//! contacts constraining the same velocity), not a small stiffness: it is dropped, which is what
//! makes the solution the minimum-norm one instead of a near-singular blow-up.
//!
//! Why hand-written and not `nalgebra`/`faer`: the matrices are at most 16 × 16 and depend only on
//! the robot and the set of stuck contacts (never on the state), the decomposition must live in a
//! fixed-capacity value on the stack (no allocation per call: the plant's and the OCP's hot loops
//! call it) and the right-hand side is generic over the scalar (`f64` or a dual number), which the
//! crates' dynamic-size decompositions do not take. Jacobi is the textbook choice for small
//! symmetric matrices: unconditionally convergent and accurate in the small eigenvalues, which is
//! what the rank decision needs.

use super::Scalar;

/// Largest matrix order: two rows per stuck contact, [`super::robot::MAX_WHEELS`] wheels.
pub const CAP: usize = 16;

/// Eigenvalues below this share of the largest are treated as zero (a redundant constraint).
pub const RANK_TOLERANCE: f64 = 1e-10;

/// The eigendecomposition `G = V Λ Vᵀ` of a symmetric `k × k` matrix, `k ≤ CAP`.
#[derive(Debug, Clone, Copy)]
pub struct SymEigen {
    /// Order `k`.
    pub order: usize,
    /// Eigenvalues `λ_i` (the first `k`).
    pub values: [f64; CAP],
    /// Eigenvectors as columns: `vectors[r][i]` is component `r` of `v_i`.
    pub vectors: [[f64; CAP]; CAP],
}

impl SymEigen {
    /// Diagonalises the leading `k × k` block of `g` (symmetric; only that block is read).
    ///
    /// # Panics
    /// If `k > CAP` (the callers check their sizes when the robot is built).
    pub fn new(g: &[[f64; CAP]; CAP], k: usize) -> Self {
        assert!(k <= CAP, "matrix order {k} above the capacity {CAP}");
        let mut a = *g;
        let mut v = [[0.0; CAP]; CAP];
        for (i, row) in v.iter_mut().enumerate().take(k) {
            row[i] = 1.0;
        }
        for _sweep in 0..64 {
            let off: f64 = (0..k)
                .flat_map(|p| (0..k).filter(move |&q| q != p).map(move |q| (p, q)))
                .map(|(p, q)| a[p][q] * a[p][q])
                .sum();
            let diag: f64 = (0..k).map(|p| a[p][p] * a[p][p]).sum();
            if off <= 1e-30 * diag || off == 0.0 {
                break;
            }
            for p in 0..k {
                for q in p + 1..k {
                    rotate(&mut a, &mut v, k, p, q);
                }
            }
        }
        let mut values = [0.0; CAP];
        for (i, x) in values.iter_mut().enumerate().take(k) {
            *x = a[i][i];
        }
        Self {
            order: k,
            values,
            vectors: v,
        }
    }

    /// The threshold below which an eigenvalue counts as zero.
    pub fn tolerance(&self) -> f64 {
        let max = self.values[..self.order]
            .iter()
            .fold(0.0_f64, |m, x| m.max(x.abs()));
        RANK_TOLERANCE * max
    }

    /// Numerical rank: the eigenvalues above [`tolerance`](Self::tolerance).
    pub fn rank(&self) -> usize {
        let tol = self.tolerance();
        self.values[..self.order]
            .iter()
            .filter(|x| **x > tol)
            .count()
    }

    /// The minimum-norm solution `x = G⁺ b` (module docs); `b` and `x` have length `k` at least.
    pub fn solve_min_norm<T: Scalar>(&self, b: &[T], x: &mut [T]) {
        let k = self.order;
        let tol = self.tolerance();
        for xi in x.iter_mut().take(k) {
            *xi = T::from(0.0);
        }
        for i in 0..k {
            let lam = self.values[i];
            if lam <= tol {
                continue;
            }
            let mut proj = T::from(0.0);
            for r in 0..k {
                proj += b[r] * self.vectors[r][i];
            }
            let coef = proj * (1.0 / lam);
            for r in 0..k {
                x[r] += coef * self.vectors[r][i];
            }
        }
    }
}

/// One Jacobi rotation annihilating `a[p][q]`, accumulated into `v`.
fn rotate(a: &mut [[f64; CAP]; CAP], v: &mut [[f64; CAP]; CAP], k: usize, p: usize, q: usize) {
    let apq = a[p][q];
    if apq == 0.0 {
        return;
    }
    let theta = (a[q][q] - a[p][p]) / (2.0 * apq);
    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
    let c = 1.0 / (t * t + 1.0).sqrt();
    let s = t * c;
    for r in 0..k {
        let (arp, arq) = (a[r][p], a[r][q]);
        a[r][p] = c * arp - s * arq;
        a[r][q] = s * arp + c * arq;
    }
    for r in 0..k {
        let (apr, aqr) = (a[p][r], a[q][r]);
        a[p][r] = c * apr - s * aqr;
        a[q][r] = s * apr + c * aqr;
    }
    a[p][q] = 0.0;
    a[q][p] = 0.0;
    for row in v.iter_mut().take(k) {
        let (vp, vq) = (row[p], row[q]);
        row[p] = c * vp - s * vq;
        row[q] = s * vp + c * vq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(rows: &[&[f64]]) -> [[f64; CAP]; CAP] {
        let mut g = [[0.0; CAP]; CAP];
        for (i, r) in rows.iter().enumerate() {
            g[i][..r.len()].copy_from_slice(r);
        }
        g
    }

    #[test]
    fn reconstructs_a_full_rank_matrix_and_solves_it() {
        let g = matrix(&[&[4.0, 1.0, 0.5], &[1.0, 3.0, -0.2], &[0.5, -0.2, 2.0]]);
        let e = SymEigen::new(&g, 3);
        assert_eq!(e.rank(), 3);
        for i in 0..3 {
            for j in 0..3 {
                let back: f64 = (0..3)
                    .map(|l| e.vectors[i][l] * e.values[l] * e.vectors[j][l])
                    .sum();
                assert!((back - g[i][j]).abs() < 1e-13);
            }
        }
        let b = [1.0, -2.0, 0.5];
        let mut x = [0.0_f64; 3];
        e.solve_min_norm(&b, &mut x);
        for i in 0..3 {
            let gx: f64 = (0..3).map(|j| g[i][j] * x[j]).sum();
            assert!((gx - b[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn a_repeated_row_gives_the_minimum_norm_solution() {
        // Rows 1 and 2 coincide: rank 2; for b in the range the min-norm x splits equally.
        let g = matrix(&[&[2.0, 0.0, 0.0], &[0.0, 1.0, 1.0], &[0.0, 1.0, 1.0]]);
        let e = SymEigen::new(&g, 3);
        assert_eq!(e.rank(), 2);
        let mut x = [0.0_f64; 3];
        e.solve_min_norm(&[2.0, 3.0, 3.0], &mut x);
        assert!((x[0] - 1.0).abs() < 1e-14);
        assert!(
            (x[1] - 1.5).abs() < 1e-14 && (x[2] - 1.5).abs() < 1e-14,
            "{x:?}"
        );
    }
}
