//! The quadratic-penalty reformulation of an equality-constrained problem (paper Eq. 22–24):
//!
//! ```text
//! min  f(x) + c4 Σ_i w_i c_i(x)²   s.t.  l ≤ x ≤ u
//! ```
//!
//! The gradient is `∇f + 2 c4 Jᵀ W c`; the Hessian `∇²f + 2 c4 (Jᵀ W J + Σ w_i c_i ∇²c_i)` (exact) or
//! without the last sum (Gauss–Newton). Its pattern is the problem's Lagrangian pattern followed by
//! the pattern of `Jᵀ J`, computed once. The stage layout is the problem's with no constraints, so the
//! same block-tridiagonal factorisation applies.

use super::problem::{Nlp, StageLayout};
use super::settings::PenaltyHessian;
use std::collections::HashMap;

/// Memory and patterns of the penalty reformulation of one problem (allocated once).
#[derive(Debug, Clone)]
pub struct PenaltyAdapter {
    /// Penalty weight `c4`.
    pub c4: f64,
    /// Hessian variant.
    pub hessian: PenaltyHessian,
    n: usize,
    weights: Vec<f64>,
    c: Vec<f64>,
    jac: Vec<f64>,
    jac_cols: Vec<usize>,
    jac_rows: Vec<usize>,
    inner_hess_len: usize,
    hess_pattern: Vec<(usize, usize)>,
    /// `(k1, k2, slot)`: `H[slot] += J[k1] J[k2] × weight of the row`, with the row in `jtj_row`.
    jtj_terms: Vec<(u32, u32, u32)>,
    jtj_row: Vec<u32>,
    lambda: Vec<f64>,
    c_at: Vec<f64>,
    jac_at: Vec<f64>,
    c_valid: bool,
    jac_valid: bool,
    layout: StageLayout,
}

impl PenaltyAdapter {
    /// Builds the adapter for `nlp` (patterns are read once).
    pub fn new<P: Nlp + ?Sized>(nlp: &P, hessian: PenaltyHessian) -> Self {
        let n = nlp.num_variables();
        let m = nlp.num_constraints();
        let jp = nlp.jacobian_pattern();
        let mut hess_pattern = nlp.hessian_pattern();
        let inner_hess_len = hess_pattern.len();
        let mut by_row: Vec<Vec<usize>> = vec![Vec::new(); m];
        for (k, &(r, _)) in jp.iter().enumerate() {
            by_row[r].push(k);
        }
        let mut slots: HashMap<(usize, usize), usize> = HashMap::new();
        let mut jtj_terms = Vec::new();
        let mut jtj_row = Vec::new();
        for (r, ks) in by_row.iter().enumerate() {
            for &k1 in ks {
                for &k2 in ks {
                    let (c1, c2) = (jp[k1].1, jp[k2].1);
                    if c1 < c2 || (c1 == c2 && k1 > k2) {
                        continue;
                    }
                    let slot = *slots.entry((c1, c2)).or_insert_with(|| {
                        hess_pattern.push((c1, c2));
                        hess_pattern.len() - 1
                    });
                    // A pair of distinct entries in the same column appears twice in JᵀJ.
                    jtj_terms.push((k1 as u32, k2 as u32, slot as u32));
                    jtj_row.push(r as u32);
                    if c1 == c2 && k1 != k2 {
                        jtj_terms.push((k2 as u32, k1 as u32, slot as u32));
                        jtj_row.push(r as u32);
                    }
                }
            }
        }
        let mut weights = vec![1.0; m];
        nlp.constraint_weights(&mut weights);
        let mut layout = nlp.stage_layout();
        layout.constraints.iter_mut().for_each(|c| *c = 0);
        Self {
            c4: 1.0,
            hessian,
            n,
            weights,
            c: vec![0.0; m],
            jac: vec![0.0; jp.len()],
            jac_cols: jp.iter().map(|&(_, c)| c).collect(),
            jac_rows: jp.iter().map(|&(r, _)| r).collect(),
            inner_hess_len,
            hess_pattern,
            jtj_terms,
            jtj_row,
            lambda: vec![0.0; m],
            c_at: vec![f64::NAN; n],
            jac_at: vec![f64::NAN; n],
            c_valid: false,
            jac_valid: false,
            layout,
        }
    }

    /// The penalty problem of `inner` with the current `c4`.
    pub fn view<'a, P: Nlp + ?Sized>(&'a mut self, inner: &'a mut P) -> PenaltyNlp<'a, P> {
        self.c_valid = false;
        self.jac_valid = false;
        PenaltyNlp {
            adapter: self,
            inner,
        }
    }

    /// Multiplier estimates implied by a penalty solution: `λ_i = 2 c4 w_i c_i(x)`, from the last
    /// constraint evaluation.
    pub fn implied_multipliers(&self, out: &mut [f64]) {
        for i in 0..out.len() {
            out[i] = 2.0 * self.c4 * self.weights[i] * self.c[i];
        }
    }
}

/// The penalty problem of `inner`: an [`Nlp`] without equality constraints.
#[derive(Debug)]
pub struct PenaltyNlp<'a, P: ?Sized> {
    adapter: &'a mut PenaltyAdapter,
    inner: &'a mut P,
}

impl<P: Nlp + ?Sized> PenaltyNlp<'_, P> {
    fn ensure_c(&mut self, x: &[f64]) {
        let a = &mut *self.adapter;
        if !(a.c_valid && a.c_at == x) {
            self.inner.constraints(x, &mut a.c);
            a.c_at.copy_from_slice(x);
            a.c_valid = true;
        }
    }
    fn ensure_jac(&mut self, x: &[f64]) {
        let a = &mut *self.adapter;
        if !(a.jac_valid && a.jac_at == x) {
            self.inner.jacobian_values(x, &mut a.jac);
            a.jac_at.copy_from_slice(x);
            a.jac_valid = true;
        }
    }
}

impl<P: Nlp + ?Sized> Nlp for PenaltyNlp<'_, P> {
    fn num_variables(&self) -> usize {
        self.adapter.n
    }
    fn num_constraints(&self) -> usize {
        0
    }
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.bounds(lower, upper)
    }
    fn objective(&mut self, x: &[f64]) -> f64 {
        self.ensure_c(x);
        let a = &*self.adapter;
        let pen: f64 = a.c.iter().zip(&a.weights).map(|(c, w)| w * c * c).sum();
        self.inner.objective(x) + a.c4 * pen
    }
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) {
        self.ensure_c(x);
        self.ensure_jac(x);
        self.inner.gradient(x, grad);
        let a = &*self.adapter;
        for k in 0..a.jac.len() {
            let r = a.jac_rows[k];
            grad[a.jac_cols[k]] += 2.0 * a.c4 * a.weights[r] * a.c[r] * a.jac[k];
        }
    }
    fn constraints(&mut self, _x: &[f64], _c: &mut [f64]) {}
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn jacobian_values(&mut self, _x: &[f64], _values: &mut [f64]) {}
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.adapter.hess_pattern.clone()
    }
    fn hessian_values(&mut self, x: &[f64], sigma: f64, _lambda: &[f64], values: &mut [f64]) {
        self.ensure_c(x);
        self.ensure_jac(x);
        let a = &mut *self.adapter;
        let two_c4 = 2.0 * a.c4 * sigma;
        match a.hessian {
            PenaltyHessian::Exact => {
                for i in 0..a.lambda.len() {
                    a.lambda[i] = two_c4 * a.weights[i] * a.c[i];
                }
            }
            PenaltyHessian::GaussNewton => a.lambda.fill(0.0),
        }
        let hi = a.inner_hess_len;
        self.inner
            .hessian_values(x, sigma, &a.lambda, &mut values[..hi]);
        values[hi..].fill(0.0);
        for (t, &(k1, k2, slot)) in a.jtj_terms.iter().enumerate() {
            let r = a.jtj_row[t] as usize;
            values[slot as usize] +=
                two_c4 * a.weights[r] * a.jac[k1 as usize] * a.jac[k2 as usize];
        }
    }
    fn stage_layout(&self) -> StageLayout {
        self.adapter.layout.clone()
    }
}
