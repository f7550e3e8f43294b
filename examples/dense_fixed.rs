//! The dense kernel's fixed-size paths against the generic one: median time of one `LDLᵀ`
//! factorisation of a KKT-shaped 19 × 19 (blend) and 35 × 35 (pulse form) block.
//!
//! ```sh
//! cargo run --release --example dense_fixed
//! ```

use slipmpc::solver::dense::{factor_packed, factor_packed_generic, packed_at, packed_len, Pivots};
use std::time::Instant;

/// A KKT-shaped packed block: a positive-definite `H` of `nv` variables (with off-diagonal
/// coupling), a dense `J` of `nc` rows, a small negative constraint diagonal.
fn block(nv: usize, nc: usize) -> Vec<f64> {
    let n = nv + nc;
    let mut a = vec![0.0; packed_len(n)];
    let mut s = 12345u64;
    let mut r = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for j in 0..n {
        for i in j..n {
            a[packed_at(n, i, j)] = match (i < nv, j < nv) {
                (true, true) if i == j => 4.0 + r(),
                (true, true) => 0.3 * r(),
                (false, true) => r(),
                (false, false) if i == j => -1e-8,
                _ => 0.0,
            };
        }
    }
    a
}

fn median_ns(n: usize, a: &[f64], fixed: bool) -> f64 {
    let mut p = Pivots::new(n);
    let mut times = Vec::new();
    for _ in 0..2001 {
        let mut b = a.to_vec();
        let t = Instant::now();
        if fixed {
            factor_packed(&mut b, n, &mut p);
        } else {
            factor_packed_generic(&mut b, std::hint::black_box(n), &mut p);
        }
        times.push(t.elapsed().as_nanos() as f64);
        std::hint::black_box(&b);
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    for (nv, nc) in [(11, 8), (19, 16)] {
        let n = nv + nc;
        let a = block(nv, nc);
        let (g, f) = (median_ns(n, &a, false), median_ns(n, &a, true));
        println!(
            "{n} × {n}: generic {:.2} µs, fixed {:.2} µs ({:.2}×)",
            g * 1e-3,
            f * 1e-3,
            g / f
        );
    }
}
