//! A problem with its penalty weights rescaled row by row: the same NLP, a different penalty path.
//!
//! [`RowWeighted`] wraps an [`Nlp`] and multiplies the weight `w_i` of constraint `i` in the
//! quadratic penalty `c4 Σ w_i c_i²` by `factors[i mod factors.len()]`; everything else (objective,
//! constraints, derivatives, bounds, stage layout) is the wrapped problem's. The hard stage's
//! feasible set and minimisers are therefore unchanged; only the penalty stages of a continuation
//! ([`super::continuation`]) follow another path, and may end near another local optimum. With the
//! factors periodic in the row index, a multistage problem whose stages have the same rows (one
//! row per state of a collocation interval) weighs each kind of row alike in every stage.

use super::problem::{Nlp, StageLayout};

/// An [`Nlp`] whose penalty weights are multiplied by periodic row factors (module docs).
#[derive(Debug)]
pub struct RowWeighted<'a, P: Nlp + ?Sized> {
    /// The wrapped problem.
    pub inner: &'a mut P,
    /// Factor of the weight of constraint `i` is `factors[i % factors.len()]`; empty for none.
    pub factors: &'a [f64],
}

impl<P: Nlp + ?Sized> Nlp for RowWeighted<'_, P> {
    fn num_variables(&self) -> usize {
        self.inner.num_variables()
    }
    fn num_constraints(&self) -> usize {
        self.inner.num_constraints()
    }
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        self.inner.bounds(lower, upper);
    }
    fn constraint_weights(&self, weights: &mut [f64]) {
        self.inner.constraint_weights(weights);
        if self.factors.is_empty() {
            return;
        }
        for (i, w) in weights.iter_mut().enumerate() {
            *w *= self.factors[i % self.factors.len()];
        }
    }
    fn objective(&mut self, x: &[f64]) -> f64 {
        self.inner.objective(x)
    }
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]) {
        self.inner.gradient(x, grad);
    }
    fn constraints(&mut self, x: &[f64], c: &mut [f64]) {
        self.inner.constraints(x, c);
    }
    fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
        self.inner.jacobian_pattern()
    }
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]) {
        self.inner.jacobian_values(x, values);
    }
    fn hessian_pattern(&self) -> Vec<(usize, usize)> {
        self.inner.hessian_pattern()
    }
    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) {
        self.inner.hessian_values(x, sigma, lambda, values);
    }
    fn stage_layout(&self) -> StageLayout {
        self.inner.stage_layout()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Two;
    impl Nlp for Two {
        fn num_variables(&self) -> usize {
            1
        }
        fn num_constraints(&self) -> usize {
            3
        }
        fn bounds(&self, l: &mut [f64], u: &mut [f64]) {
            l.fill(f64::NEG_INFINITY);
            u.fill(f64::INFINITY);
        }
        fn constraint_weights(&self, w: &mut [f64]) {
            w.fill(0.5);
        }
        fn objective(&mut self, x: &[f64]) -> f64 {
            x[0] * x[0]
        }
        fn gradient(&mut self, x: &[f64], g: &mut [f64]) {
            g[0] = 2.0 * x[0];
        }
        fn constraints(&mut self, x: &[f64], c: &mut [f64]) {
            c.fill(x[0]);
        }
        fn jacobian_pattern(&self) -> Vec<(usize, usize)> {
            vec![(0, 0), (1, 0), (2, 0)]
        }
        fn jacobian_values(&mut self, _: &[f64], v: &mut [f64]) {
            v.fill(1.0);
        }
        fn hessian_pattern(&self) -> Vec<(usize, usize)> {
            vec![(0, 0)]
        }
        fn hessian_values(&mut self, _: &[f64], s: f64, _: &[f64], v: &mut [f64]) {
            v[0] = 2.0 * s;
        }
    }

    #[test]
    fn weights_are_multiplied_periodically_and_nothing_else_changes() {
        let mut p = Two;
        let factors = [2.0, 10.0];
        let w = RowWeighted {
            inner: &mut p,
            factors: &factors,
        };
        let mut weights = [0.0; 3];
        w.constraint_weights(&mut weights);
        assert_eq!(weights, [1.0, 5.0, 1.0]);
        let mut w = w;
        assert_eq!(w.objective(&[3.0]), 9.0);
        let mut c = [0.0; 3];
        w.constraints(&[3.0], &mut c);
        assert_eq!(c, [3.0; 3]);
    }
}
