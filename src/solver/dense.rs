//! Dense symmetric indefinite `LDLᵀ` with Bunch–Kaufman partial pivoting, for the small blocks of the
//! stage-wise KKT factorisation (typically 19 × 19, 35 × 35 with the pulse form).
//!
//! At step `k` the pivot is a 1 × 1 or 2 × 2 block chosen by the Bunch–Kaufman test
//! (`α = (1 + √17)/8`), the trailing rows and columns are interchanged and updated; `L`'s columns overwrite the strict lower part (LAPACK `dsytf2` with `uplo = L`, product
//! form: earlier columns are not interchanged). The block diagonal gives the inertia. Everything works
//! in place on caller-owned memory: no allocation.
//!
//! The full-storage kernels (`factor`, `solve`, `solve_many`) are compiled for tests only: they are
//! the reference the tests hold the product kernels to. The stage-wise KKT factorisation uses the
//! packed lower-triangle variants ([`factor_packed`] and the split solves, further below): same
//! pivoting, half the storage and arithmetic, and fixed-size paths for 19 × 19 and 35 × 35 blocks.

use super::kkt::Inertia;

const ALPHA: f64 = 0.640_388_203_202_208_4; // (1 + √17) / 8

/// Pivot bookkeeping of one factorisation: the interchange partner of each step and the block size.
#[derive(Debug, Clone, Default)]
pub struct Pivots {
    /// `piv[k]`: the row interchanged with `k` (1 × 1) or with `k + 1` (2 × 2 starting at `k`).
    piv: Vec<usize>,
    /// 1: a 1 × 1 pivot at `k`; 2: a 2 × 2 pivot at `(k, k + 1)`; 0: the second row of a 2 × 2.
    kind: Vec<u8>,
    /// Square work buffer of the fixed-size factorisation ([`FIXED_N`] columns of `LD` rows), when
    /// the room suffices for it; without it [`factor_packed`] takes the generic path.
    work: Vec<f64>,
}

impl Pivots {
    /// Room for matrices up to `n × n`.
    pub fn new(n: usize) -> Self {
        Self {
            piv: vec![0; n],
            kind: vec![0; n],
            work: if n >= FIXED_PULSE_N {
                vec![0.0; k35::BUF]
            } else if n >= FIXED_N {
                vec![0.0; k19::BUF]
            } else {
                Vec::new()
            },
        }
    }
}

/// Adds the inertia of a 2 × 2 pivot block with determinant `det` and trace `trace`.
#[inline]
fn add_2x2_inertia(inertia: &mut Inertia, det: f64, trace: f64) {
    let toward = |inertia: &mut Inertia, k: usize| {
        if trace > 0.0 {
            inertia.positive += k;
        } else {
            inertia.negative += k;
        }
    };
    if det < 0.0 {
        inertia.positive += 1;
        inertia.negative += 1;
    } else if det > 0.0 {
        toward(inertia, 2);
    } else {
        inertia.zero += 1;
        toward(inertia, 1);
    }
}

#[cfg(test)]
#[inline]
fn at(n: usize, i: usize, j: usize) -> usize {
    i + j * n
}

/// Interchanges rows and columns `p` and `q` of the trailing matrix `A[k.., k..]` (full storage).
#[cfg(test)]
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
#[cfg(test)]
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
            add_2x2_inertia(&mut inertia, det, d11 + d22);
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
#[cfg(test)]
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
#[cfg(test)]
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

// ---------------------------------------------------------------------------------------------
// Packed lower storage: the kernels of the stage-wise KKT factorisation.
//
// Only the lower triangle is stored, column by column: column `j` holds rows `j..n` and starts at
// `packed_col(n, j)`. This halves the memory and the arithmetic of the full-storage routines above.
// The solve is split into its three factors, `A = F D Fᵀ` with `F = P₀ L₀ P₁ L₁ …` (product form):
// [`forward_packed`] applies `F⁻¹`, [`dinv_packed`] `D⁻¹`, [`backward_packed`] `F⁻ᵀ`, so that a
// Schur complement `Gᵀ A⁻¹ G = Yᵀ D⁻¹ Y` (`Y = F⁻¹ G`) needs only the forward half.
//
// Every kernel is written once as an `#[inline(always)]` body taking the sizes as arguments; the
// public entry points call it with constant sizes for the smooth transcription's blocks (19 × 19,
// 8 right-hand sides), where the compiler unrolls and vectorises with known trip counts, and with
// the run-time sizes otherwise. Both paths perform the same operations in the same order, so their
// results agree bit for bit (tested).
// ---------------------------------------------------------------------------------------------

/// Block size of the smooth transcription (11 variables + 8 defects) given a fixed-size path.
pub const FIXED_N: usize = 19;
/// Number of right-hand sides (the link) given a fixed-size path.
pub const FIXED_M: usize = 8;
/// Block size of the pulse transcription (19 variables + 16 defects) given a fixed-size path.
pub const FIXED_PULSE_N: usize = 35;

/// Length of the packed lower triangle of an `n × n` matrix.
#[inline(always)]
pub fn packed_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Offset of column `j` (rows `j..n`) in packed lower storage.
#[inline(always)]
pub fn packed_col(n: usize, j: usize) -> usize {
    j * (2 * n + 1 - j) / 2
}

/// Offset of entry `(i, j)`, `i ≥ j`, in packed lower storage.
#[inline(always)]
pub fn packed_at(n: usize, i: usize, j: usize) -> usize {
    debug_assert!(i >= j && i < n);
    packed_col(n, j) + i - j
}

/// Interchanges rows and columns `kk < kp` of the trailing matrix `A[k.., k..]` (lower storage;
/// for a 2 × 2 pivot, `kk = k + 1` and the entries of column `k` move too).
#[inline(always)]
fn swap_lower(a: &mut [f64], n: usize, k: usize, kk: usize, kp: usize) {
    let (ckk, ckp) = (packed_col(n, kk), packed_col(n, kp));
    for i in kp + 1..n {
        a.swap(ckk + i - kk, ckp + i - kp);
    }
    for j in kk + 1..kp {
        a.swap(ckk + j - kk, packed_at(n, kp, j));
    }
    a.swap(ckk, ckp);
    if kk > k {
        let ck = packed_col(n, k);
        a.swap(ck + kk - k, ck + kp - k);
    }
}

#[inline(always)]
fn factor_packed_body(a: &mut [f64], n: usize, pivots: &mut Pivots) -> Inertia {
    let a = &mut a[..packed_len(n)];
    let mut inertia = Inertia::default();
    let mut k = 0;
    while k < n {
        let ck = packed_col(n, k);
        let absakk = a[ck].abs();
        let (mut imax, mut colmax) = (k, 0.0_f64);
        for (t, v) in a[ck + 1..ck + n - k].iter().enumerate() {
            let v = v.abs();
            if v > colmax {
                colmax = v;
                imax = k + 1 + t;
            }
        }
        if absakk.max(colmax) == 0.0 {
            pivots.piv[k] = k;
            pivots.kind[k] = 1;
            inertia.zero += 1;
            k += 1;
            continue;
        }
        let (kp, kstep) = if absakk >= ALPHA * colmax {
            (k, 1)
        } else {
            // Largest off-diagonal magnitude in row imax of the trailing matrix.
            let mut rowmax = 0.0_f64;
            for j in k..imax {
                rowmax = rowmax.max(a[packed_at(n, imax, j)].abs());
            }
            let ci = packed_col(n, imax);
            for v in &a[ci + 1..ci + n - imax] {
                rowmax = rowmax.max(v.abs());
            }
            if absakk * rowmax >= ALPHA * colmax * colmax {
                (k, 1)
            } else if a[ci].abs() >= ALPHA * rowmax {
                (imax, 1)
            } else {
                (imax, 2)
            }
        };
        let kk = k + kstep - 1;
        if kp != kk {
            swap_lower(a, n, k, kk, kp);
        }
        if kstep == 1 {
            pivots.piv[k] = kp;
            pivots.kind[k] = 1;
            let d = a[ck];
            if d > 0.0 {
                inertia.positive += 1;
            } else if d < 0.0 {
                inertia.negative += 1;
            } else {
                inertia.zero += 1;
            }
            let inv = 1.0 / d;
            // A(k+1.., k+1..) −= c cᵀ / d, c = A(k+1.., k); then c /= d.
            let (left, right) = a.split_at_mut(packed_col(n, k + 1));
            let c = &mut left[ck + 1..];
            let mut off = 0;
            for jj in 0..c.len() {
                let len = c.len() - jj;
                let cj = c[jj];
                if cj != 0.0 {
                    let f = cj * inv;
                    for (x, cv) in right[off..off + len].iter_mut().zip(&c[jj..]) {
                        *x -= cv * f;
                    }
                }
                off += len;
            }
            for v in c.iter_mut() {
                *v *= inv;
            }
        } else {
            pivots.piv[k] = kp;
            pivots.piv[k + 1] = kp;
            pivots.kind[k] = 2;
            pivots.kind[k + 1] = 0;
            let c1 = packed_col(n, k + 1);
            let (d11, d21, d22) = (a[ck], a[ck + 1], a[c1]);
            let det = d11 * d22 - d21 * d21;
            add_2x2_inertia(&mut inertia, det, d11 + d22);
            // W = C D⁻¹ overwrites C (rows k+2..), then A22 −= W Cᵀ with C = W D recomputed.
            let (left, right) = a.split_at_mut(packed_col(n, k + 2));
            let (w1c, w2c) = left[ck + 2..].split_at_mut(n - k - 2 + 1);
            let w1c = &mut w1c[..n - k - 2];
            for (p, q) in w1c.iter_mut().zip(w2c.iter_mut()) {
                let (x1, x2) = (*p, *q);
                *p = (d22 * x1 - d21 * x2) / det;
                *q = (d11 * x2 - d21 * x1) / det;
            }
            let (w1c, w2c) = (&*w1c, &*w2c);
            let mut off = 0;
            for jj in 0..w1c.len() {
                let len = w1c.len() - jj;
                let (w1, w2) = (w1c[jj], w2c[jj]);
                let (e1, e2) = (d11 * w1 + d21 * w2, d21 * w1 + d22 * w2);
                for ((x, p), q) in right[off..off + len]
                    .iter_mut()
                    .zip(&w1c[jj..])
                    .zip(&w2c[jj..])
                {
                    *x -= p * e1 + q * e2;
                }
                off += len;
            }
        }
        k += kstep;
    }
    inertia
}

/// Factorises the `n × n` symmetric matrix `a` (packed lower, [`packed_len`]`(n)` entries) in place
/// and returns its inertia; [`forward_packed`], [`dinv_packed`] and [`backward_packed`] solve with it.
pub fn factor_packed(a: &mut [f64], n: usize, pivots: &mut Pivots) -> Inertia {
    if n == FIXED_N && pivots.work.len() >= k19::BUF {
        k19::factor(a, pivots)
    } else if n == FIXED_PULSE_N && pivots.work.len() >= k35::BUF {
        k35::factor(a, pivots)
    } else {
        factor_packed_body(a, n, pivots)
    }
}

// ---------------------------------------------------------------------------------------------
// Fixed-size factorisation of the 19 × 19 (blend) and 35 × 35 (pulse form) blocks, one module
// per size from one macro (`fixed_kernel!`).
//
// The packed lower triangle is unpacked into a column-major square buffer with an even leading
// dimension (`LD = N + 1`, a work vector owned by the `Pivots`, so no allocation), factorised there
// and packed back. The trailing update of step `k` is written out column by column
// (`each_column!`): column `j` is updated over the rows `j & !1 .. N`, a range known at compile
// time, so every inner loop is fully unrolled and vectorised (whole SSE pairs, no remainder or
// trip-count logic), where the packed loops had run-time trip counts of about 6 and their
// overhead dominated. The extra row (`j − 1` for odd `j`) and the copy-in of each column (rows
// `0..N`, taken from the packed entries ending with column `j`) only touch entries above the
// diagonal, which are never read; the padding row N stays zero. Every entry on and below the
// diagonal sees the operations of the generic packed path in the same order, and the pivot search
// looks at the same values: the results agree bit for bit (tested).
// ---------------------------------------------------------------------------------------------

/// The fixed-size factorisation of `$n × $n` blocks, in module `$name` (see above).
macro_rules! fixed_kernel {
    ($name:ident, $n:literal) => {
        mod $name {
            use super::{add_2x2_inertia, packed_col, packed_len, Inertia, Pivots, ALPHA};

        pub(super) const N: usize = $n;
                pub(super) const LD: usize = N + 1;
                pub(super) const BUF: usize = LD * N;
        /// `dst = src`, `N` entries, in pieces of 8, short enough to be copied inline.
        #[inline(always)]
        fn copy_col(dst: &mut [f64], src: &[f64]) {
            let mut lo = 0;
            while lo < N {
                let hi = if lo + 8 < N { lo + 8 } else { N };
                dst[lo..hi].copy_from_slice(&src[lo..hi]);
                lo = hi;
            }
        }

        /// Expands `$m!(j)` for every column `j = 1..N` of the fixed-size block (listed up to 34, the
        /// largest `N`; the columns `j ≥ N` are compile-time dead), so that each column's update has a row
        /// range known at compile time.
        macro_rules! each_column {
            ($m:ident) => {
                $m!(1); $m!(2); $m!(3); $m!(4); $m!(5); $m!(6); $m!(7); $m!(8); $m!(9); $m!(10);
                $m!(11); $m!(12); $m!(13); $m!(14); $m!(15); $m!(16); $m!(17); $m!(18); $m!(19);
                $m!(20); $m!(21); $m!(22); $m!(23); $m!(24); $m!(25); $m!(26); $m!(27); $m!(28);
                $m!(29); $m!(30); $m!(31); $m!(32); $m!(33); $m!(34);
            };
        }

        /// Step `k` with the 1 × 1 pivot `d = A(k, k)`: `A(j.., j) −= c f_j` for the columns `j > k` with
        /// `c_j ≠ 0`, `c = A(.., k)`, `f_j = c_j / d`, then `A(k+1.., k) = c / d`. Column `j` is updated
        /// from the even row `j & !1` on (its lower triangle and at most one entry above the diagonal).
        #[inline(always)]
        fn fixed_rank1(buf: &mut [f64; BUF], k: usize, inv: f64) {
            let (head, tail) = buf.split_at_mut((k + 1) * LD);
            let colk = &mut head[k * LD..(k + 1) * LD];
            macro_rules! column {
                ($j:literal) => {
                    if $j < N && $j > k {
                        let cj = colk[$j];
                        let f = cj * inv;
                        if cj != 0.0 {
                            let off = ($j - k - 1) * LD;
                            let r = $j & !1;
                            for (x, cv) in tail[off + r..off + N].iter_mut().zip(&colk[r..N]) {
                                *x -= cv * f;
                            }
                        }
                        // L(j, k) = c_j / d: rows j.. of c are still unscaled for the later columns.
                        colk[$j] = f;
                    }
                };
            }
            each_column!(column);
        }

        /// Step `k` with the 2 × 2 pivot `D = [d11 d21; d21 d22]`: `W = C D⁻¹` overwrites
        /// `C = A(k+2.., k..k+2)`, then `A(j.., j) −= w₁ e₁ⱼ + w₂ e₂ⱼ` for the columns `j > k + 1`,
        /// `(e₁ⱼ, e₂ⱼ) = D W(j, :)` (rows from `j & !1` on, as in [`fixed_rank1`]).
        #[inline(always)]
        fn fixed_rank2(buf: &mut [f64; BUF], k: usize, d: (f64, f64, f64)) {
            let (d11, d21, d22) = d;
            let det = d11 * d22 - d21 * d21;
            let (head, tail) = buf.split_at_mut((k + 2) * LD);
            let (c1, c2) = head[k * LD..(k + 2) * LD].split_at_mut(LD);
            for (p, q) in c1[k + 2..N].iter_mut().zip(c2[k + 2..N].iter_mut()) {
                let (x1, x2) = (*p, *q);
                *p = (d22 * x1 - d21 * x2) / det;
                *q = (d11 * x2 - d21 * x1) / det;
            }
            // Rows k..k+2 of the two columns (the pivot block and the entry above it) enter the update
            // only on entries above the diagonal.
            let (c1, c2) = (&*c1, &*c2);
            macro_rules! column {
                ($j:literal) => {
                    if $j < N && $j > k + 1 {
                        let (w1, w2) = (c1[$j], c2[$j]);
                        let (e1, e2) = (d11 * w1 + d21 * w2, d21 * w1 + d22 * w2);
                        let off = ($j - k - 2) * LD;
                        let r = $j & !1;
                        for ((x, p), q) in tail[off + r..off + N]
                            .iter_mut()
                            .zip(&c1[r..N])
                            .zip(&c2[r..N])
                        {
                            *x -= p * e1 + q * e2;
                        }
                    }
                };
            }
            each_column!(column);
        }

        #[inline(never)]
        pub(super) fn factor(a: &mut [f64], pivots: &mut Pivots) -> Inertia {
            let a = &mut a[..packed_len(N)];
            let piv = &mut pivots.piv[..N];
            let kind = &mut pivots.kind[..N];
            let buf: &mut [f64; BUF] = (&mut pivots.work[..BUF]).try_into().unwrap();
            // Unpack: column j of the buffer, rows 0..N, from the packed entries ending with column j
            // (rows j..N); the rows above the diagonal receive entries of earlier columns, never read.
            for (j, col) in buf.chunks_exact_mut(LD).enumerate() {
                let start = packed_col(N, j) - j;
                copy_col(&mut col[..N], &a[start..start + N]);
            }
            let at = |i: usize, j: usize| j * LD + i;
            let mut inertia = Inertia::default();
            let mut k = 0;
            while k < N {
                let ck = at(k, k);
                let absakk = buf[ck].abs();
                // Largest magnitude below the diagonal: a branch-free pass over the whole column (rows
                // above the diagonal masked); its first position only when the pivot test needs it.
                // (Four running maxima, merged at the end: the maximum does not depend on the order.)
                let colk: &[f64; LD] = buf[k * LD..(k + 1) * LD].try_into().unwrap();
                let mut m = [0.0_f64; 4];
                for (c, ch) in colk.chunks_exact(4).enumerate() {
                    for (l, (v, m)) in ch.iter().zip(m.iter_mut()).enumerate() {
                        let v = if 4 * c + l > k { v.abs() } else { 0.0 };
                        *m = if v > *m { v } else { *m };
                    }
                }
                let m01 = if m[1] > m[0] { m[1] } else { m[0] };
                let m23 = if m[3] > m[2] { m[3] } else { m[2] };
                let colmax = if m23 > m01 { m23 } else { m01 };
                if absakk.max(colmax) == 0.0 {
                    piv[k] = k;
                    kind[k] = 1;
                    inertia.zero += 1;
                    k += 1;
                    continue;
                }
                let (kp, kstep) = if absakk >= ALPHA * colmax {
                    (k, 1)
                } else {
                    let imax = k
                        + 1
                        + colk[k + 1..N]
                            .iter()
                            .position(|v| v.abs() == colmax)
                            .unwrap_or(0);
                    // `if v > m { v } else { m }` is `m.max(v)` here (m is never NaN) in one instruction.
                    let mut rowmax = 0.0_f64;
                    for j in k..imax {
                        let v = buf[at(imax, j)].abs();
                        rowmax = if v > rowmax { v } else { rowmax };
                    }
                    let ci = at(imax, imax);
                    for v in &buf[ci + 1..imax * LD + N] {
                        let v = v.abs();
                        rowmax = if v > rowmax { v } else { rowmax };
                    }
                    if absakk * rowmax >= ALPHA * colmax * colmax {
                        (k, 1)
                    } else if buf[ci].abs() >= ALPHA * rowmax {
                        (imax, 1)
                    } else {
                        (imax, 2)
                    }
                };
                let kk = k + kstep - 1;
                if kp != kk {
                    // Interchange rows and columns kk < kp of the trailing matrix (lower triangle).
                    for i in kp + 1..N {
                        buf.swap(at(i, kk), at(i, kp));
                    }
                    for j in kk + 1..kp {
                        buf.swap(at(j, kk), at(kp, j));
                    }
                    buf.swap(at(kk, kk), at(kp, kp));
                    if kk > k {
                        buf.swap(at(kk, k), at(kp, k));
                    }
                }
                if kstep == 1 {
                    piv[k] = kp;
                    kind[k] = 1;
                    let d = buf[ck];
                    if d > 0.0 {
                        inertia.positive += 1;
                    } else if d < 0.0 {
                        inertia.negative += 1;
                    } else {
                        inertia.zero += 1;
                    }
                    let inv = 1.0 / d;
                    fixed_rank1(buf, k, inv);
                } else {
                    piv[k] = kp;
                    piv[k + 1] = kp;
                    kind[k] = 2;
                    kind[k + 1] = 0;
                    let (d11, d21, d22) = (buf[ck], buf[ck + 1], buf[at(k + 1, k + 1)]);
                    let det = d11 * d22 - d21 * d21;
                    add_2x2_inertia(&mut inertia, det, d11 + d22);
                    fixed_rank2(buf, k, (d11, d21, d22));
                }
                k += kstep;
            }
            // Pack, last column first: each copy's leading entries (garbage from above the diagonal) fall
            // on earlier columns, which are written afterwards.
            for (j, col) in buf.chunks_exact(LD).enumerate().rev() {
                let start = packed_col(N, j) - j;
                copy_col(&mut a[start..start + N], &col[..N]);
            }
            inertia
        }

        }
    };
}

fixed_kernel!(k19, 19);
fixed_kernel!(k35, 35);

/// [`factor_packed`] without the fixed-size path (for tests).
#[inline(never)]
pub fn factor_packed_generic(a: &mut [f64], n: usize, pivots: &mut Pivots) -> Inertia {
    factor_packed_body(a, n, pivots)
}

#[inline(always)]
fn forward_body(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    let b = &mut b[..n];
    let mut k = 0;
    while k < n {
        let ck = packed_col(n, k);
        if pivots.kind[k] == 1 {
            b.swap(k, pivots.piv[k]);
            let bk = b[k];
            if bk != 0.0 {
                for (x, c) in b[k + 1..].iter_mut().zip(&a[ck + 1..ck + n - k]) {
                    *x -= c * bk;
                }
            }
            k += 1;
        } else {
            b.swap(k + 1, pivots.piv[k]);
            let (b1, b2) = (b[k], b[k + 1]);
            let c1 = packed_col(n, k + 1);
            let l1 = &a[ck + 2..ck + n - k];
            let l2 = &a[c1 + 1..c1 + n - k - 1];
            for ((x, p), q) in b[k + 2..].iter_mut().zip(l1).zip(l2) {
                *x -= p * b1 + q * b2;
            }
            k += 2;
        }
    }
}

#[inline(always)]
fn dinv_body(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    let mut k = 0;
    while k < n {
        let ck = packed_col(n, k);
        if pivots.kind[k] == 1 {
            let d = a[ck];
            b[k] = if d != 0.0 { b[k] / d } else { 0.0 };
            k += 1;
        } else {
            let (d11, d21, d22) = (a[ck], a[ck + 1], a[packed_col(n, k + 1)]);
            let det = d11 * d22 - d21 * d21;
            let (b1, b2) = (b[k], b[k + 1]);
            b[k] = (d22 * b1 - d21 * b2) / det;
            b[k + 1] = (d11 * b2 - d21 * b1) / det;
            k += 2;
        }
    }
}

#[inline(always)]
fn backward_body(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    let b = &mut b[..n];
    let mut k = n;
    while k > 0 {
        let j = k - 1;
        if pivots.kind[j] == 1 {
            let cj = packed_col(n, j);
            let s: f64 = a[cj + 1..cj + n - j]
                .iter()
                .zip(&b[j + 1..])
                .map(|(c, x)| c * x)
                .sum();
            b[j] -= s;
            b.swap(j, pivots.piv[j]);
            k -= 1;
        } else {
            let j0 = j - 1;
            let (c0, c1) = (packed_col(n, j0), packed_col(n, j));
            let (mut s0, mut s1) = (0.0, 0.0);
            for ((p, q), x) in a[c0 + 2..c0 + n - j0]
                .iter()
                .zip(&a[c1 + 1..c1 + n - j])
                .zip(&b[j + 1..])
            {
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

/// `b ← F⁻¹ b`: the interchanges and unit-lower eliminations of [`factor_packed`], without `D`.
pub fn forward_packed(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    if n == FIXED_N {
        forward_body(a, FIXED_N, pivots, b)
    } else if n == FIXED_PULSE_N {
        forward_body(a, FIXED_PULSE_N, pivots, b)
    } else {
        forward_body(a, n, pivots, b)
    }
}

/// `b ← D⁻¹ b` with the block diagonal of [`factor_packed`] (a zero pivot gives zero).
pub fn dinv_packed(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    dinv_body(a, n, pivots, b)
}

/// `b ← F⁻ᵀ b`: the back substitution with `Lᵀ`, interchanges undone in reverse order.
pub fn backward_packed(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    if n == FIXED_N {
        backward_body(a, FIXED_N, pivots, b)
    } else if n == FIXED_PULSE_N {
        backward_body(a, FIXED_PULSE_N, pivots, b)
    } else {
        backward_body(a, n, pivots, b)
    }
}

/// Solves `A x = b` in place with the factorisation of [`factor_packed`].
pub fn solve_packed(a: &[f64], n: usize, pivots: &Pivots, b: &mut [f64]) {
    forward_packed(a, n, pivots, b);
    dinv_packed(a, n, pivots, b);
    backward_packed(a, n, pivots, b);
}

#[inline(always)]
fn forward_many_body(a: &[f64], n: usize, pivots: &Pivots, x: &mut [f64], m: usize) {
    let x = &mut x[..n * m];
    let mut k = 0;
    while k < n {
        let ck = packed_col(n, k);
        if pivots.kind[k] == 1 {
            let p = pivots.piv[k];
            if p != k {
                let (lo, hi) = x.split_at_mut(p * m);
                lo[k * m..(k + 1) * m].swap_with_slice(&mut hi[..m]);
            }
            let (top, rest) = x.split_at_mut((k + 1) * m);
            let xk = &top[k * m..];
            for (row, &l) in rest.chunks_exact_mut(m).zip(&a[ck + 1..ck + n - k]) {
                if l != 0.0 {
                    for (r, v) in row.iter_mut().zip(xk) {
                        *r -= l * v;
                    }
                }
            }
            k += 1;
        } else {
            let p = pivots.piv[k];
            if p != k + 1 {
                let (lo, hi) = x.split_at_mut(p * m);
                lo[(k + 1) * m..(k + 2) * m].swap_with_slice(&mut hi[..m]);
            }
            let c1 = packed_col(n, k + 1);
            let (top, rest) = x.split_at_mut((k + 2) * m);
            let (x1, x2) = top[k * m..].split_at(m);
            for ((row, &l1), &l2) in rest
                .chunks_exact_mut(m)
                .zip(&a[ck + 2..ck + n - k])
                .zip(&a[c1 + 1..c1 + n - k - 1])
            {
                for ((r, p), q) in row.iter_mut().zip(x1).zip(x2) {
                    *r -= l1 * p + l2 * q;
                }
            }
            k += 2;
        }
    }
}

/// `X ← F⁻¹ X` for `m` right-hand sides stored **row-major** (`x[i * m + c]`), so that the inner
/// loops run over the right-hand sides contiguously.
pub fn forward_many_packed(a: &[f64], n: usize, pivots: &Pivots, x: &mut [f64], m: usize) {
    if n == FIXED_N && m == FIXED_M {
        forward_many_body(a, FIXED_N, pivots, x, FIXED_M)
    } else if n == FIXED_PULSE_N && m == FIXED_M {
        forward_many_body(a, FIXED_PULSE_N, pivots, x, FIXED_M)
    } else {
        forward_many_body(a, n, pivots, x, m)
    }
}

/// [`forward_many_packed`] without the fixed-size path (for tests).
#[inline(never)]
pub fn forward_many_packed_generic(a: &[f64], n: usize, pivots: &Pivots, x: &mut [f64], m: usize) {
    forward_many_body(a, n, pivots, x, m)
}

/// `Z ← D⁻¹ Y` for `m` right-hand sides stored row-major.
pub fn dinv_many_packed(a: &[f64], n: usize, pivots: &Pivots, y: &[f64], z: &mut [f64], m: usize) {
    let mut k = 0;
    while k < n {
        let ck = packed_col(n, k);
        if pivots.kind[k] == 1 {
            let d = a[ck];
            let inv = if d != 0.0 { 1.0 / d } else { 0.0 };
            for (zv, yv) in z[k * m..(k + 1) * m].iter_mut().zip(&y[k * m..(k + 1) * m]) {
                *zv = yv * inv;
            }
            k += 1;
        } else {
            let (d11, d21, d22) = (a[ck], a[ck + 1], a[packed_col(n, k + 1)]);
            let det = d11 * d22 - d21 * d21;
            let (z1, z2) = z[k * m..(k + 2) * m].split_at_mut(m);
            let (y1, y2) = y[k * m..(k + 2) * m].split_at(m);
            for (((p, q), &b1), &b2) in z1.iter_mut().zip(z2.iter_mut()).zip(y1).zip(y2) {
                *p = (d22 * b1 - d21 * b2) / det;
                *q = (d11 * b2 - d21 * b1) / det;
            }
            k += 2;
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

#[cfg(test)]
mod packed_tests {
    use super::*;

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Random symmetric test matrices (full, column-major): KKT-shaped `[H Jᵀ; J −δ I]` with an
    /// indefinite `H` (zero constraint diagonal when `delta == 0`: forces 2 × 2 pivots and
    /// interchanges), with the expected inertia when it is known by construction.
    fn kkt_shaped(st: &mut u64, nv: usize, nc: usize, delta: f64) -> Vec<f64> {
        let n = nv + nc;
        let mut a = vec![0.0; n * n];
        for j in 0..n {
            for i in j..n {
                let v = if i >= nv && j >= nv {
                    if i == j {
                        -delta
                    } else {
                        0.0
                    }
                } else if i == j {
                    3.0 * lcg(st)
                } else if lcg(st) > -0.6 {
                    lcg(st)
                } else {
                    0.0
                };
                a[i + j * n] = v;
                a[j + i * n] = v;
            }
        }
        a
    }

    fn pack(a: &[f64], n: usize) -> Vec<f64> {
        let mut p = vec![0.0; packed_len(n)];
        for j in 0..n {
            for i in j..n {
                p[packed_at(n, i, j)] = a[i + j * n];
            }
        }
        p
    }

    fn cases() -> Vec<(usize, usize, f64)> {
        let mut v = Vec::new();
        for (nv, nc) in [
            (1, 0),
            (1, 1),
            (2, 1),
            (3, 2),
            (4, 4),
            (11, 8),
            (14, 13),
            (20, 12),
        ] {
            for delta in [0.0, 1e-8, 0.3] {
                v.push((nv, nc, delta));
            }
        }
        v
    }

    #[test]
    fn packed_factor_agrees_with_full_storage_in_inertia_and_solution() {
        let mut st = 5;
        let mut two_by_two = 0;
        for (nv, nc, delta) in cases() {
            let n = nv + nc;
            for _ in 0..15 {
                let full = kkt_shaped(&mut st, nv, nc, delta);
                let mut f = full.clone();
                let mut pf = Pivots::new(n);
                let inertia_full = factor(&mut f, n, &mut pf);
                let mut p = pack(&full, n);
                let mut pp = Pivots::new(n);
                let inertia = factor_packed(&mut p, n, &mut pp);
                assert_eq!(inertia, inertia_full, "n = {n}");
                assert_eq!(inertia.positive + inertia.negative + inertia.zero, n);
                two_by_two += pp.kind[..n].iter().filter(|&&k| k == 2).count();
                if inertia.zero > 0 {
                    continue;
                }
                let b: Vec<f64> = (0..n).map(|_| lcg(&mut st)).collect();
                let mut x = b.clone();
                solve_packed(&p, n, &pp, &mut x);
                let mut xf = b.clone();
                solve(&f, n, &pf, &mut xf);
                let scale = 1.0 + x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                for i in 0..n {
                    let r: f64 = (0..n).map(|j| full[i + j * n] * x[j]).sum::<f64>() - b[i];
                    assert!(r.abs() < 1e-9 * scale, "n = {n}: residual {r}");
                    assert!(
                        (x[i] - xf[i]).abs() < 1e-8 * scale,
                        "n = {n}: {x:?} vs {xf:?}"
                    );
                }
            }
        }
        assert!(
            two_by_two > 50,
            "the cases exercise 2 × 2 pivots ({two_by_two})"
        );
    }

    #[test]
    fn fixed_size_path_equals_generic_path_bit_for_bit() {
        let mut st = 23;
        // The blend's 11 + 8 and the pulse form's 19 + 16 blocks.
        for trial in 0..120 {
            let (nv, nc) = if trial < 60 { (11, 8) } else { (19, 16) };
            let (n, m) = (nv + nc, FIXED_M);
            let delta = [0.0, 1e-8, 0.5][trial % 3];
            let full = kkt_shaped(&mut st, nv, nc, delta);
            let mut p1 = pack(&full, n);
            let mut p2 = p1.clone();
            let (mut v1, mut v2) = (Pivots::new(n), Pivots::new(n));
            let i1 = factor_packed(&mut p1, n, &mut v1);
            let i2 = factor_packed_generic(&mut p2, std::hint::black_box(n), &mut v2);
            assert_eq!(i1, i2);
            assert_eq!((&v1.piv, &v1.kind), (&v2.piv, &v2.kind));
            assert!(p1.iter().zip(&p2).all(|(a, b)| a.to_bits() == b.to_bits()));
            let y0: Vec<f64> = (0..n * m).map(|_| lcg(&mut st)).collect();
            let (mut y1, mut y2) = (y0.clone(), y0.clone());
            forward_many_packed(&p1, n, &v1, &mut y1, m);
            forward_many_packed_generic(&p1, std::hint::black_box(n), &v1, &mut y2, m);
            assert!(y1.iter().zip(&y2).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
    }

    #[test]
    fn split_solves_compose_to_the_inverse_and_the_schur_form() {
        // Y = F⁻¹ G, Z = D⁻¹ Y: Gᵀ A⁻¹ G = Yᵀ Z and A⁻¹ G = F⁻ᵀ Z.
        let mut st = 99;
        for (nv, nc, delta) in cases() {
            let n = nv + nc;
            let m = 3;
            let full = kkt_shaped(&mut st, nv, nc, delta);
            let mut p = pack(&full, n);
            let mut piv = Pivots::new(n);
            if factor_packed(&mut p, n, &mut piv).zero > 0 {
                continue;
            }
            let g: Vec<f64> = (0..n * m).map(|_| lcg(&mut st)).collect();
            let mut y = g.clone();
            forward_many_packed(&p, n, &piv, &mut y, m);
            let mut z = vec![0.0; n * m];
            dinv_many_packed(&p, n, &piv, &y, &mut z, m);
            for c in 0..m {
                let mut col: Vec<f64> = (0..n).map(|i| g[i * m + c]).collect();
                solve_packed(&p, n, &piv, &mut col);
                let mut zc: Vec<f64> = (0..n).map(|i| z[i * m + c]).collect();
                backward_packed(&p, n, &piv, &mut zc);
                let scale = 1.0 + col.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                for i in 0..n {
                    assert!((col[i] - zc[i]).abs() < 1e-9 * scale);
                }
                for r in 0..m {
                    let direct: f64 = (0..n).map(|i| g[i * m + r] * col[i]).sum();
                    let schur: f64 = (0..n).map(|i| y[i * m + r] * z[i * m + c]).sum();
                    assert!((direct - schur).abs() < 1e-9 * scale * scale);
                }
            }
        }
    }
}
