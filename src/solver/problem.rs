//! The problem interface the solver sees: a smooth NLP
//!
//! ```text
//! minimise f(x)  subject to  c(x) = 0,  lower ≤ x ≤ upper
//! ```
//!
//! with sparse first and second derivatives whose sparsity patterns are fixed when the problem is built.
//! The solver knows nothing of robots; the collocation transcription implements this trait.

/// A smooth nonlinear program with equality constraints and simple bounds.
///
/// Patterns are lists of `(row, col)` pairs in a fixed order; value routines fill slices in that
/// order. The Hessian pattern lists the lower triangle only (`row ≥ col`); duplicates are allowed and
/// summed. Implementations must not allocate in the value routines: the solver calls them once per
/// iteration.
pub trait Nlp {
    /// Number of variables.
    fn num_variables(&self) -> usize;
    /// Number of equality constraints.
    fn num_constraints(&self) -> usize;
    /// Bounds on the variables; use ±∞ for none.
    fn bounds(&self, lower: &mut [f64], upper: &mut [f64]);
    /// Weight `w_i > 0` of each constraint in the quadratic penalty `c4 Σ w_i c_i(x)²`.
    fn constraint_weights(&self, weights: &mut [f64]) {
        weights.fill(1.0);
    }
    /// Objective value `f(x)`.
    fn objective(&mut self, x: &[f64]) -> f64;
    /// Gradient `∇f(x)`, dense.
    fn gradient(&mut self, x: &[f64], grad: &mut [f64]);
    /// Constraint values `c(x)`.
    fn constraints(&mut self, x: &[f64], c: &mut [f64]);
    /// Sparsity pattern of the constraint Jacobian, `(row, col)` pairs.
    fn jacobian_pattern(&self) -> Vec<(usize, usize)>;
    /// Values of the Jacobian in the order of [`Nlp::jacobian_pattern`].
    fn jacobian_values(&mut self, x: &[f64], values: &mut [f64]);
    /// Sparsity pattern of the Hessian of the Lagrangian, lower triangle `(row ≥ col)`.
    fn hessian_pattern(&self) -> Vec<(usize, usize)>;
    /// Values of `σ ∇²f(x) + Σ_i λ_i ∇²c_i(x)` in the order of [`Nlp::hessian_pattern`].
    fn hessian_values(&mut self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]);
    /// The stage structure; the default is one stage (no structure).
    fn stage_layout(&self) -> StageLayout {
        StageLayout::single(self.num_variables(), self.num_constraints())
    }
}

/// The stage structure of a multistage problem, which the solver's linear algebra exploits.
///
/// Variables and constraints are split into consecutive stages `0..K`. The constraints of stage `k`
/// and the Hessian entries of its variables may involve the variables of stage `k` and the last
/// [`StageLayout::link`] variables of stage `k − 1` (its "link", e.g. the state node shared by two
/// collocation intervals), and nothing else. The KKT matrix is then block tridiagonal and one
/// factorisation costs `O(K)`. A problem without structure is one stage.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StageLayout {
    /// Number of variables of each stage, in order; they add up to `n`.
    pub variables: Vec<usize>,
    /// Number of constraints of each stage, in order; they add up to `m`.
    pub constraints: Vec<usize>,
    /// Number of trailing variables of stage `k` that stage `k + 1` may touch.
    pub link: usize,
}

impl StageLayout {
    /// A single stage holding everything (dense linear algebra; for small problems).
    pub fn single(n: usize, m: usize) -> Self {
        Self {
            variables: vec![n],
            constraints: vec![m],
            link: 0,
        }
    }
}
