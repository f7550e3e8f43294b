//! Dense symmetric indefinite `LDLᵀ` with Bunch–Kaufman partial pivoting, for the small blocks of the
//! stage-wise KKT factorisation (typically 19 × 19).
//!
//! The matrix is stored in full, column-major. At step `k` the pivot is a 1 × 1 or 2 × 2 block chosen
//! by the Bunch–Kaufman test (`α = (1 + √17)/8`), the trailing rows and columns are interchanged and
//! updated; `L`'s columns overwrite the strict lower part (LAPACK `dsytf2` with `uplo = L`, product
//! form: earlier columns are not interchanged). The block diagonal gives the inertia. Everything works
//! in place on caller-owned memory: no allocation.

use super::kkt::Inertia;

const ALPHA: f64 = 0.640_388_203_202_208_4; // (1 + √17) / 8

/// Pivot bookkeeping of one factorisation: the interchange partner of each step and the block size.
#[derive(Debug, Clone, Default)]
pub struct Pivots {
    /// `piv[k]`: the row interchanged with `k` (1 × 1) or with `k + 1` (2 × 2 starting at `k`).
    piv: Vec<usize>,
    /// 1: a 1 × 1 pivot at `k`; 2: a 2 × 2 pivot at `(k, k + 1)`; 0: the second row of a 2 × 2.
    kind: Vec<u8>,
}

impl Pivots {
    /// Room for matrices up to `n × n`.
    pub fn new(n: usize) -> Self {
        Self {
            piv: vec![0; n],
            kind: vec![0; n],
        }
    }
}

#[inline]
fn at(n: usize, i: usize, j: usize) -> usize {
    i + j * n
}

/// Interchanges rows and columns `p` and `q` of the trailing matrix `A[k.., k..]` (full storage).
fn swap_trailing(a: &mut [f64], n: usize, k: usize, p: usize, q: usize) {
    if p == q {
        return;
    }
    for j in k..n {
        a.swap(at(n, p, j), at(n, q, j));
    }
    for i in k..n {
        a.swap(at(n, i, p), at(n, i, q));
    }
}

/// Factorises the `n × n` symmetric matrix `a` in place and returns its inertia.
pub fn factor(a: &mut [f64], n: usize, pivots: &mut Pivots) -> Inertia {
    let mut inertia = Inertia::default();
    let mut k = 0;
    while k < n {
        let absakk = a[at(n, k, k)].abs();
        let (mut imax, mut colmax) = (k, 0.0_f64);
        for i in k + 1..n {
            let v = a[at(n, i, k)].abs();
            if v > colmax {
                colmax = v;
                imax = i;
            }
        }
        if absakk.max(colmax) == 0.0 {
            // A zero column: a zero eigenvalue; nothing to eliminate.
            pivots.piv[k] = k;
            pivots.kind[k] = 1;
            inertia.zero += 1;
            k += 1;
            continue;
        }
        let (kp, kstep) = if absakk >= ALPHA * colmax {
            (k, 1)
        } else {
            let mut rowmax = 0.0_f64;
            for j in k..n {
                if j != imax {
                    rowmax = rowmax.max(a[at(n, imax, j)].abs());
                }
            }
            if absakk * rowmax >= ALPHA * colmax * colmax {
                (k, 1)
            } else if a[at(n, imax, imax)].abs() >= ALPHA * rowmax {
                (imax, 1)
            } else {
                (imax, 2)
            }
        };
        let kk = k + kstep - 1;
        swap_trailing(a, n, k, kk, kp);
        if kstep == 1 {
            pivots.piv[k] = kp;
            pivots.kind[k] = 1;
            let d = a[at(n, k, k)];
            if d > 0.0 {
                inertia.positive += 1;
            } else if d < 0.0 {
                inertia.negative += 1;
            } else {
                inertia.zero += 1;
            }
            let inv = 1.0 / d;
            // Columns j > k live after column k: split so both can be borrowed.
            let (left, right) = a.split_at_mut((k + 1) * n);
            let ck = &mut left[k * n + k + 1..k * n + n];
            for (jj, col) in right.chunks_exact_mut(n).enumerate() {
                let cj = ck[jj];
                if cj != 0.0 {
                    let f = cj * inv;
                    for (x, c) in col[k + 1..].iter_mut().zip(ck.iter()) {
                        *x -= c * f;
                    }
                }
            }
            for c in ck.iter_mut() {
                *c *= inv;
            }
        } else {
            pivots.piv[k] = kp;
            pivots.piv[k + 1] = kp;
            pivots.kind[k] = 2;
            pivots.kind[k + 1] = 0;
            let (d11, d21, d22) = (a[at(n, k, k)], a[at(n, k + 1, k)], a[at(n, k + 1, k + 1)]);
            let det = d11 * d22 - d21 * d21;
            if det < 0.0 {
                inertia.positive += 1;
                inertia.negative += 1;
            } else if det > 0.0 {
                if d11 + d22 > 0.0 {
                    inertia.positive += 2;
                } else {
                    inertia.negative += 2;
                }
            } else {
                inertia.zero += 1;
                if d11 + d22 > 0.0 {
                    inertia.positive += 1;
                } else {
                    inertia.negative += 1;
                }
            }
            // W = C D⁻¹ (rows k+2..), then A22 −= W Cᵀ; W overwrites C.
            for i in k + 2..n {
                let (c1, c2) = (a[at(n, i, k)], a[at(n, i, k + 1)]);
                a[at(n, i, k)] = (d22 * c1 - d21 * c2) / det;
                a[at(n, i, k + 1)] = (d11 * c2 - d21 * c1) / det;
            }
            let (left, right) = a.split_at_mut((k + 2) * n);
            let w1c = &left[k * n + k + 2..k * n + n];
            let w2c = &left[(k + 1) * n + k + 2..(k + 1) * n + n];
            for (jj, col) in right.chunks_exact_mut(n).enumerate() {
                // C_j = D W_j (the original column entries of row j).
                let (w1, w2) = (w1c[jj], w2c[jj]);
                let (c1, c2) = (d11 * w1 + d21 * w2, d21 * w1 + d22 * w2);
                for ((x, p), q) in col[k + 2..].iter_mut().zip(w1c).zip(w2c) {
                    *x -= p * c1 + q * c2;
                }
            }
        }
        k += kstep;
    }
    inertia
}

/// Solves `A x = b` in place with the factorisation of [`factor`].
pub fn solve(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    // Forward: L D y = P b, interchanges applied as they occurred.
    let mut k = 0;
    while k < n {
        if pivots.kind[k] == 1 {
            b.swap(k, pivots.piv[k]);
            let bk = b[k];
            if bk != 0.0 {
                let col = &a[k * n + k + 1..k * n + n];
                for (x, c) in b[k + 1..n].iter_mut().zip(col) {
                    *x -= c * bk;
                }
            }
            let d = a[at(n, k, k)];
            b[k] = if d != 0.0 { bk / d } else { 0.0 };
            k += 1;
        } else {
            b.swap(k + 1, pivots.piv[k]);
            let (b1, b2) = (b[k], b[k + 1]);
            let c1 = &a[k * n + k + 2..k * n + n];
            let c2 = &a[(k + 1) * n + k + 2..(k + 1) * n + n];
            for ((x, p), q) in b[k + 2..n].iter_mut().zip(c1).zip(c2) {
                *x -= p * b1 + q * b2;
            }
            let (d11, d21, d22) = (a[at(n, k, k)], a[at(n, k + 1, k)], a[at(n, k + 1, k + 1)]);
            let det = d11 * d22 - d21 * d21;
            b[k] = (d22 * b1 - d21 * b2) / det;
            b[k + 1] = (d11 * b2 - d21 * b1) / det;
            k += 2;
        }
    }
    // Backward: Lᵀ x = y, interchanges undone in reverse order.
    let mut k = n;
    while k > 0 {
        let j = k - 1;
        if pivots.kind[j] == 1 {
            let col = &a[j * n + j + 1..j * n + n];
            let s: f64 = col.iter().zip(&b[j + 1..n]).map(|(c, x)| c * x).sum();
            b[j] -= s;
            b.swap(j, pivots.piv[j]);
            k -= 1;
        } else {
            // 2 × 2 block at (j − 1, j).
            let j0 = j - 1;
            let c0 = &a[j0 * n + j + 1..j0 * n + n];
            let c1 = &a[j * n + j + 1..j * n + n];
            let (mut s0, mut s1) = (0.0, 0.0);
            for ((p, q), x) in c0.iter().zip(c1).zip(&b[j + 1..n]) {
                s0 += p * x;
                s1 += q * x;
            }
            b[j0] -= s0;
            b[j] -= s1;
            b.swap(j, pivots.piv[j0]);
            k -= 2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn solves_random_indefinite_systems_and_counts_inertia() {
        let mut st = 11;
        for n in [1, 2, 3, 5, 8, 19, 27] {
            for trial in 0..20 {
                // A = Q diag(d) Qᵀ with known signs; Q from Gram–Schmidt of a random matrix.
                let mut q = vec![0.0; n * n];
                for v in q.iter_mut() {
                    *v = lcg(&mut st);
                }
                for j in 0..n {
                    for p in 0..j {
                        let dot: f64 = (0..n).map(|i| q[i + j * n] * q[i + p * n]).sum();
                        for i in 0..n {
                            q[i + j * n] -= dot * q[i + p * n];
                        }
                    }
                    let nrm: f64 = (0..n).map(|i| q[i + j * n].powi(2)).sum::<f64>().sqrt();
                    for i in 0..n {
                        q[i + j * n] /= nrm;
                    }
                }
                let d: Vec<f64> = (0..n)
                    .map(|i| {
                        let m = 0.1 + lcg(&mut st).abs() * 10.0;
                        if (i + trial) % 3 == 0 {
                            -m
                        } else {
                            m
                        }
                    })
                    .collect();
                let mut a = vec![0.0; n * n];
                for i in 0..n {
                    for j in 0..n {
                        a[i + j * n] = (0..n).map(|p| q[i + p * n] * d[p] * q[j + p * n]).sum();
                    }
                }
                let orig = a.clone();
                let mut piv = Pivots::new(n);
                let inertia = factor(&mut a, n, &mut piv);
                let neg = d.iter().filter(|v| **v < 0.0).count();
                assert_eq!(
                    (inertia.positive, inertia.negative, inertia.zero),
                    (n - neg, neg, 0)
                );
                let b: Vec<f64> = (0..n).map(|_| lcg(&mut st)).collect();
                let mut x = b.clone();
                solve(&a, n, &piv, &mut x);
                for i in 0..n {
                    let r: f64 = (0..n).map(|j| orig[i + j * n] * x[j]).sum::<f64>() - b[i];
                    assert!(r.abs() < 1e-9, "n = {n}: residual {r}");
                }
            }
        }
    }

    #[test]
    fn kkt_shaped_matrix_with_zero_diagonal_needs_two_by_two_pivots() {
        // [[0, 1], [1, 0]]: indefinite, every 1 × 1 pivot is zero.
        let mut a = vec![0.0, 1.0, 1.0, 0.0];
        let mut piv = Pivots::new(2);
        let inertia = factor(&mut a, 2, &mut piv);
        assert_eq!((inertia.positive, inertia.negative), (1, 1));
        let mut x = vec![3.0, 5.0];
        solve(&a, 2, &piv, &mut x);
        assert_eq!(x, vec![5.0, 3.0]);
    }
}

/// Solves `A X = B` in place for `m` right-hand sides stored **row-major** (`x[i * m + c]`), so the
/// inner loops run over the right-hand sides contiguously.
pub fn solve_many(a: &[f64], n: usize, pivots: &Pivots, x: &mut [f64], m: usize) {
    let swap_rows = |x: &mut [f64], p: usize, q: usize| {
        if p != q {
            for c in 0..m {
                x.swap(p * m + c, q * m + c);
            }
        }
    };
    let mut k = 0;
    while k < n {
        if pivots.kind[k] == 1 {
            swap_rows(x, k, pivots.piv[k]);
            let (top, rest) = x.split_at_mut((k + 1) * m);
            let xk = &mut top[k * m..];
            for (i, row) in rest.chunks_exact_mut(m).enumerate() {
                let l = a[at(n, k + 1 + i, k)];
                if l != 0.0 {
                    for (r, v) in row.iter_mut().zip(xk.iter()) {
                        *r -= l * v;
                    }
                }
            }
            let d = a[at(n, k, k)];
            let inv = if d != 0.0 { 1.0 / d } else { 0.0 };
            for v in xk.iter_mut() {
                *v *= inv;
            }
            k += 1;
        } else {
            swap_rows(x, k + 1, pivots.piv[k]);
            let (top, rest) = x.split_at_mut((k + 2) * m);
            let (x1, x2) = top[k * m..].split_at_mut(m);
            for (i, row) in rest.chunks_exact_mut(m).enumerate() {
                let (l1, l2) = (a[at(n, k + 2 + i, k)], a[at(n, k + 2 + i, k + 1)]);
                for ((r, p), q) in row.iter_mut().zip(x1.iter()).zip(x2.iter()) {
                    *r -= l1 * p + l2 * q;
                }
            }
            let (d11, d21, d22) = (a[at(n, k, k)], a[at(n, k + 1, k)], a[at(n, k + 1, k + 1)]);
            let det = d11 * d22 - d21 * d21;
            for (p, q) in x1.iter_mut().zip(x2.iter_mut()) {
                let (b1, b2) = (*p, *q);
                *p = (d22 * b1 - d21 * b2) / det;
                *q = (d11 * b2 - d21 * b1) / det;
            }
            k += 2;
        }
    }
    let mut k = n;
    while k > 0 {
        let j = k - 1;
        if pivots.kind[j] == 1 {
            let (top, rest) = x.split_at_mut((j + 1) * m);
            let xj = &mut top[j * m..];
            for (i, row) in rest.chunks_exact(m).enumerate() {
                let l = a[at(n, j + 1 + i, j)];
                if l != 0.0 {
                    for (v, r) in xj.iter_mut().zip(row) {
                        *v -= l * r;
                    }
                }
            }
            swap_rows(x, j, pivots.piv[j]);
            k -= 1;
        } else {
            let j0 = j - 1;
            let (top, rest) = x.split_at_mut((j + 1) * m);
            let (x0, x1) = top[j0 * m..].split_at_mut(m);
            for (i, row) in rest.chunks_exact(m).enumerate() {
                let (l0, l1) = (a[at(n, j + 1 + i, j0)], a[at(n, j + 1 + i, j)]);
                for ((p, q), r) in x0.iter_mut().zip(x1.iter_mut()).zip(row) {
                    *p -= l0 * r;
                    *q -= l1 * r;
                }
            }
            swap_rows(x, j, pivots.piv[j0]);
            k -= 2;
        }
    }
}

#[cfg(test)]
mod many_tests {
    use super::*;

    #[test]
    fn many_right_hand_sides_agree_with_single_solves() {
        let n = 7;
        let m = 3;
        let mut a: Vec<f64> = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i + j * n] = ((i * 7 + j * 3) % 5) as f64 - 2.0 + if i == j { 0.3 } else { 0.0 };
                a[j + i * n] = a[i + j * n];
            }
        }
        for i in 0..n {
            for j in 0..i {
                a[i + j * n] = a[j + i * n];
            }
        }
        let mut piv = Pivots::new(n);
        factor(&mut a, n, &mut piv);
        let mut x: Vec<f64> = (0..n * m).map(|k| (k as f64 * 0.37).sin()).collect();
        let b = x.clone();
        solve_many(&a, n, &piv, &mut x, m);
        for c in 0..m {
            let mut col: Vec<f64> = (0..n).map(|i| b[i * m + c]).collect();
            solve(&a, n, &piv, &mut col);
            for i in 0..n {
                assert!((col[i] - x[i * m + c]).abs() < 1e-12);
            }
        }
    }
}
