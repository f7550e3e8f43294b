//! Where each stage's variables sit in the NLP vector.
//!
//! The variables are ordered stage-wise, `x = [u_0, w_0, z_1, u_1, w_1, z_2, …, u_{N−1}, w_{N−1}, z_N]`,
//! with the controls `u_j = (α_j, u1_j, u2_j)`, an optional block `w_j` of per-interval algebraic
//! variables (the contact forces and slacks of the complementarity transcription; empty for the smooth
//! one) and the nodes `z_{j+1}`. The node `z_0` is the measured state, a parameter, not a variable.
//! Interval `j` thus owns the contiguous slice `[u_j, w_j, z_{j+1}]` of length [`Layout::stride`].

use crate::model::{NU, NX};

/// Offsets of the stage variables in `x`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    intervals: usize,
    algebraic: usize,
}

impl Layout {
    /// The layout of `intervals` intervals with `algebraic` extra variables per interval.
    pub fn new(intervals: usize, algebraic: usize) -> Self {
        Self {
            intervals,
            algebraic,
        }
    }

    /// Number of intervals `N`.
    pub fn intervals(&self) -> usize {
        self.intervals
    }

    /// Number of algebraic variables `w_j` per interval (0 for the smooth transcription).
    pub fn algebraic_len(&self) -> usize {
        self.algebraic
    }

    /// Number of variables per interval, `3 + algebraic + 8`.
    pub fn stride(&self) -> usize {
        NU + self.algebraic + NX
    }

    /// Total number of variables, `N · stride`.
    pub fn num_variables(&self) -> usize {
        self.intervals * self.stride()
    }

    /// Offset of `u_j = (α_j, u1_j, u2_j)`, `j < N`.
    pub fn control(&self, j: usize) -> usize {
        debug_assert!(j < self.intervals);
        j * self.stride()
    }

    /// Offset of the algebraic block `w_j`, `j < N`.
    pub fn algebraic(&self, j: usize) -> usize {
        debug_assert!(j < self.intervals);
        j * self.stride() + NU
    }

    /// Offset of the node `z_j`, `1 ≤ j ≤ N`; `None` for `z_0`, which is not a variable.
    pub fn node(&self, j: usize) -> Option<usize> {
        debug_assert!(j <= self.intervals);
        (j > 0).then(|| (j - 1) * self.stride() + NU + self.algebraic)
    }

    /// Variables of interval `j` in the order `[z_j, u_j, w_j, z_{j+1}]` (the *local* order used by the
    /// per-interval derivative blocks): the global index of local variable `a`, or `None` when it is
    /// a component of `z_0`.
    pub(crate) fn local_to_global(&self, j: usize, a: usize) -> Option<usize> {
        if a < NX {
            self.node(j).map(|o| o + a)
        } else {
            // u_j, w_j, z_{j+1} are contiguous in x, starting at the control offset.
            Some(self.control(j) + a - NX)
        }
    }

    /// Number of local variables of one interval, `8 + 3 + algebraic + 8`.
    pub(crate) fn locals(&self) -> usize {
        NX + self.stride()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_interleave_stage_wise() {
        let l = Layout::new(3, 0);
        assert_eq!(l.num_variables(), 33);
        assert_eq!(
            (l.control(0), l.node(1), l.control(1), l.node(2)),
            (0, Some(3), 11, Some(14))
        );
        assert_eq!(l.node(0), None);
        assert_eq!(l.node(3), Some(25));
        let l = Layout::new(2, 10);
        assert_eq!(l.stride(), 21);
        assert_eq!(
            (l.control(1), l.algebraic(1), l.node(2)),
            (21, 24, Some(34))
        );
        // Local order [z_j, u_j, w_j, z_{j+1}] maps to consecutive globals.
        let g: Vec<_> = (0..l.locals())
            .map(|a| l.local_to_global(1, a).unwrap())
            .collect();
        assert_eq!(g, (13..42).collect::<Vec<_>>());
        assert_eq!(l.local_to_global(0, 7), None);
        assert_eq!(l.local_to_global(0, 8), Some(0));
    }
}
