//! Sparse assembly of per-interval derivative blocks.
//!
//! Every derivative of the transcription is a sum of per-interval blocks over the interval's *local*
//! variables `[z_j, u_j, w_j, z_{j+1}]` (see [`Layout::local_to_global`]). The interval routines fill
//! a small dense [`LocalBlock`]; a [`Scatter`], built once from the structural nonzeros of the block,
//! adds the structural entries into the global value array. Slots shared by neighbouring intervals
//! (the Hessian block of `z_{j+1}`, which both interval `j` and `j + 1` touch) are deduplicated, so the
//! patterns contain each `(row, col)` once.

use super::layout::Layout;
use std::collections::HashMap;

/// A dense `rows × cols` block of one interval's derivatives, reused between intervals.
#[derive(Debug, Clone)]
pub(crate) struct LocalBlock {
    cols: usize,
    data: Vec<f64>,
}

impl LocalBlock {
    /// A zero block.
    pub(crate) fn new(rows: usize, cols: usize) -> Self {
        Self {
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    /// Sets every entry to zero.
    pub(crate) fn clear(&mut self) {
        self.data.fill(0.0);
    }

    /// Adds `v` to entry `(r, c)`.
    #[inline]
    pub(crate) fn add(&mut self, r: usize, c: usize, v: f64) {
        self.data[r * self.cols + c] += v;
    }
}

/// The global pattern of a sum of per-interval blocks and, per interval, where each structural
/// local entry goes.
#[derive(Debug, Clone)]
pub(crate) struct Scatter {
    /// `(row, col)` of each value slot.
    pattern: Vec<(usize, usize)>,
    /// `entries[starts[j]..starts[j + 1]]` are interval `j`'s `(local flat index, slot)` pairs.
    starts: Vec<usize>,
    entries: Vec<(u32, u32)>,
}

impl Scatter {
    /// The Hessian assembly: `pairs` lists the structural local entries `(a, b)`, `a ≥ b`, of every
    /// interval's lower-triangular block over `layout.locals()` variables. Entries touching `z_0` are
    /// dropped; entries met again (shared nodes) reuse their slot. The pattern is lower-triangular
    /// and grouped per interval in the order of `pairs`.
    pub(crate) fn hessian(layout: &Layout, pairs: &[(usize, usize)]) -> Self {
        let nl = layout.locals();
        let mut slots: HashMap<(usize, usize), u32> = HashMap::new();
        let mut pattern = Vec::new();
        let mut starts = vec![0];
        let mut entries = Vec::new();
        for j in 0..layout.intervals() {
            for &(a, b) in pairs {
                debug_assert!(a >= b && a < nl);
                let (Some(r), Some(c)) =
                    (layout.local_to_global(j, a), layout.local_to_global(j, b))
                else {
                    continue;
                };
                let slot = *slots.entry((r, c)).or_insert_with(|| {
                    pattern.push((r, c));
                    (pattern.len() - 1) as u32
                });
                entries.push(((a * nl + b) as u32, slot));
            }
            starts.push(entries.len());
        }
        Self {
            pattern,
            starts,
            entries,
        }
    }

    /// The Jacobian assembly: interval `j` owns constraint rows `j · rows_per_interval + r`, and
    /// `pairs` lists its structural local entries `(r, a)` (constraint row, local variable). Entries
    /// in columns of `z_0` are dropped. The pattern is grouped per interval in the order of `pairs`.
    pub(crate) fn jacobian(
        layout: &Layout,
        rows_per_interval: usize,
        pairs: &[(usize, usize)],
    ) -> Self {
        let nl = layout.locals();
        let mut pattern = Vec::new();
        let mut starts = vec![0];
        let mut entries = Vec::new();
        for j in 0..layout.intervals() {
            for &(r, a) in pairs {
                debug_assert!(r < rows_per_interval && a < nl);
                if let Some(c) = layout.local_to_global(j, a) {
                    entries.push(((r * nl + a) as u32, pattern.len() as u32));
                    pattern.push((j * rows_per_interval + r, c));
                }
            }
            starts.push(entries.len());
        }
        Self {
            pattern,
            starts,
            entries,
        }
    }

    /// The global `(row, col)` pattern.
    pub(crate) fn pattern(&self) -> &[(usize, usize)] {
        &self.pattern
    }

    /// Number of value slots.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.pattern.len()
    }

    /// Adds interval `j`'s structural entries of `block` into `values`.
    #[inline]
    pub(crate) fn add(&self, j: usize, block: &LocalBlock, values: &mut [f64]) {
        for &(local, slot) in &self.entries[self.starts[j]..self.starts[j + 1]] {
            values[slot as usize] += block.data[local as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_node_entries_get_one_slot() {
        let layout = Layout::new(2, 0);
        // The (z_j, z_j) and (z_{j+1}, z_{j+1}) diagonals of the first component.
        let pairs = [(0, 0), (11, 11), (11, 0)];
        let s = Scatter::hessian(&layout, &pairs);
        // Interval 0: only (z_1, z_1) → (3, 3). Interval 1: (z_1, z_1) again, (z_2, z_2), (z_2, z_1).
        assert_eq!(s.pattern(), &[(3, 3), (14, 14), (14, 3)]);
        let mut block = LocalBlock::new(19, 19);
        block.add(0, 0, 1.0);
        block.add(11, 11, 2.0);
        let mut values = vec![0.0; s.len()];
        s.add(0, &block, &mut values);
        s.add(1, &block, &mut values);
        assert_eq!(values, [3.0, 2.0, 0.0]);
    }
}
