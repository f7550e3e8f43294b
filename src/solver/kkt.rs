//! The KKT system of one interior-point iteration and its stage-wise factorisation.
//!
//! ```text
//! K = [ W + Σ + δw I    Jᵀ   ]      W = ∇²L (lower pattern, mirrored), Σ = barrier diagonal,
//!     [ J             −δc I  ]      J = constraint Jacobian.
//! ```
//!
//! Rows and columns are grouped by stage ([`StageLayout`]): block `k` holds stage `k`'s variables then
//! its constraints. Stage `k` couples only to the last `link` variables of stage `k − 1`, so `K` is
//! block tridiagonal with off-diagonal blocks `G_k` that are non-zero in the link columns only.
//! A backward block elimination factorises it in `O(K)`:
//!
//! ```text
//! M_{K−1} = S_{K−1};   M_{k−1} = S_{k−1} − G_kᵀ M_k⁻¹ G_k   (only the link × link corner changes)
//! ```
//!
//! each `M_k` by a dense Bunch–Kaufman `LDLᵀ` ([`super::dense`]), which also gives its inertia. By Haynsworth's
//! additivity the inertia of `K` is the sum of the blocks' inertias; the interior-point method needs
//! exactly `n` positive and `m` negative eigenvalues and raises `δw` otherwise.
//!
//! With `M_k = F_k D_k F_kᵀ` (`F_k` the permuted unit-lower factor) the update is
//! `G_kᵀ M_k⁻¹ G_k = Y_kᵀ Z_k` with `Y_k = F_k⁻¹ G_k` and `Z_k = D_k⁻¹ Y_k`: only the forward half of a
//! many-right-hand-side solve, and only the lower triangle of the (symmetric) update is formed. The
//! blocks are stored as packed lower triangles; only `Z_k` is kept for [`StageKkt::solve`]:
//!
//! ```text
//! backward: v_k = F_k⁻¹ r̃_k,  r̃_{k−1}[link] −= Z_kᵀ v_k,  u_k = D_k⁻¹ v_k
//! forward:  x_k = F_k⁻ᵀ (u_k − Z_k x_{k−1}[link])
//! ```
//!
//! All memory is allocated in [`StageKkt::new`]; `factorize` and `solve` do not allocate.

use super::dense::{self, packed_at, packed_col, packed_len, Pivots};
use super::problem::StageLayout;

/// Why a KKT structure cannot be built from a problem's patterns.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StructureError {
    /// The stage layout's sizes do not add up to the problem's.
    #[error("stage layout covers {layout} {what}, the problem has {problem}")]
    LayoutSize {
        what: &'static str,
        layout: usize,
        problem: usize,
    },
    /// A link longer than a stage.
    #[error("stage {stage} has {vars} variables, fewer than the link of {link}")]
    LinkTooLong {
        stage: usize,
        vars: usize,
        link: usize,
    },
    /// A Hessian entry couples variables that the layout says are not coupled.
    #[error("Hessian entry ({row}, {col}) couples stages that the stage layout keeps apart")]
    HessianOutsideLayout { row: usize, col: usize },
    /// A Jacobian entry involves a variable that the layout says the constraint cannot touch.
    #[error("Jacobian entry ({row}, {col}) lies outside the stage layout")]
    JacobianOutsideLayout { row: usize, col: usize },
    /// An index beyond the problem's size.
    #[error("{what} pattern entry ({row}, {col}) is out of range")]
    OutOfRange {
        what: &'static str,
        row: usize,
        col: usize,
    },
}

/// Inertia of a symmetric matrix: numbers of positive, negative and zero eigenvalues.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Inertia {
    pub positive: usize,
    pub negative: usize,
    pub zero: usize,
}

/// Where a pattern entry lands in the block storage.
#[derive(Debug, Clone, Copy)]
enum Slot {
    /// Diagonal block `b`, local (row, col); mirrored when off the diagonal.
    Diag {
        block: usize,
        row: usize,
        col: usize,
    },
    /// Coupling block `G_b` (rows of block b, columns = link variables of block b − 1).
    Link {
        block: usize,
        row: usize,
        col: usize,
    },
}

#[derive(Debug)]
struct Block {
    nv: usize,
    nc: usize,
    var_start: usize,
    con_start: usize,
    /// Where the assembled block lies in [`StageKkt::assembled`]: the packed lower triangle's first
    /// `nv` columns (the constraint × constraint corner holds only the diagonal of [`KktDiagonal`]),
    /// then the coupling G (s × link, row-major; empty for block 0).
    a_start: usize,
    a_len: usize,
    g_start: usize,
    /// The block with its diagonal and Schur update (packed lower), overwritten by its LDLᵀ factor.
    s: Vec<f64>,
    pivots: Pivots,
    /// Z = D⁻¹ F⁻¹ G (s × link), row-major.
    z: Vec<f64>,
    /// Local right-hand side / solution.
    rhs: Vec<f64>,
}

impl Block {
    fn size(&self) -> usize {
        self.nv + self.nc
    }
}

/// Values that define one KKT matrix besides the derivative values.
#[derive(Debug, Clone, Copy)]
pub struct KktDiagonal<'a> {
    /// Barrier diagonal `Σ` (length n).
    pub sigma: &'a [f64],
    /// Primal regularisation `δw`.
    pub delta_w: f64,
    /// Dual regularisation `δc`.
    pub delta_c: f64,
    /// Further per-constraint dual diagonal `D` (subtracted like `δc`), e.g. `1/(2 c4 w_i)` of a
    /// primal-dual penalty stage; empty for none.
    pub dual: &'a [f64],
}

/// Block-tridiagonal KKT matrix with its factorisation, allocated once per pattern.
pub struct StageKkt {
    n: usize,
    m: usize,
    link: usize,
    blocks: Vec<Block>,
    /// The assembled derivative values of all blocks, block after block (see [`Block::a_start`]).
    assembled: Vec<f64>,
    /// For each Hessian / Jacobian pattern entry, its offset in `assembled` (precomputed once).
    hess_slots: Vec<u32>,
    jac_slots: Vec<u32>,
    inertia: Inertia,
    /// Scratch: Y = F⁻¹ G of the block being eliminated (max block size × link, row-major).
    y: Vec<f64>,
}

impl std::fmt::Debug for StageKkt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StageKkt")
            .field("n", &self.n)
            .field("m", &self.m)
            .field("stages", &self.blocks.len())
            .field("link", &self.link)
            .finish_non_exhaustive()
    }
}

impl StageKkt {
    /// Builds the block structure from the problem's layout and patterns.
    pub fn new(
        layout: &StageLayout,
        n: usize,
        m: usize,
        hessian_pattern: &[(usize, usize)],
        jacobian_pattern: &[(usize, usize)],
    ) -> Result<Self, StructureError> {
        let nv_total: usize = layout.variables.iter().sum();
        let nc_total: usize = layout.constraints.iter().sum();
        if nv_total != n {
            return Err(StructureError::LayoutSize {
                what: "variables",
                layout: nv_total,
                problem: n,
            });
        }
        if nc_total != m || layout.constraints.len() != layout.variables.len() {
            return Err(StructureError::LayoutSize {
                what: "constraints",
                layout: nc_total,
                problem: m,
            });
        }
        let link = layout.link;
        let mut blocks = Vec::with_capacity(layout.variables.len());
        let mut var_pos = vec![(0, 0); n];
        let mut con_pos = vec![(0, 0); m];
        let (mut vs, mut cs) = (0, 0);
        let mut max_size = 1;
        let mut asm_len = 0;
        for (k, (&nv, &nc)) in layout.variables.iter().zip(&layout.constraints).enumerate() {
            if k + 1 < layout.variables.len() && nv < link {
                return Err(StructureError::LinkTooLong {
                    stage: k,
                    vars: nv,
                    link,
                });
            }
            let s = nv + nc;
            max_size = max_size.max(s);
            for i in 0..nv {
                var_pos[vs + i] = (k, i);
            }
            for i in 0..nc {
                con_pos[cs + i] = (k, nv + i);
            }
            blocks.push(Block {
                nv,
                nc,
                var_start: vs,
                con_start: cs,
                a_start: asm_len,
                a_len: packed_col(s, nv),
                g_start: asm_len + packed_col(s, nv),
                s: vec![0.0; packed_len(s)],
                pivots: Pivots::new(s),
                z: vec![0.0; if k > 0 { s * link } else { 0 }],
                rhs: vec![0.0; s],
            });
            vs += nv;
            cs += nc;
            asm_len += packed_col(s, nv) + if k > 0 { s * link } else { 0 };
        }
        // Local link index of variable v of block b (b's trailing `link` variables).
        let link_index = |blocks: &[Block], b: usize, local: usize| -> Option<usize> {
            let nv = blocks[b].nv;
            (local + link >= nv && local < nv).then(|| local + link - nv)
        };
        // Where entry (row in block `br` at local `lr`, column variable in block `bc` at local `lc`)
        // lands: the diagonal block, or the coupling block of the next stage's link columns.
        let place = |br: usize, lr: usize, bc: usize, lc: usize| -> Option<Slot> {
            if br == bc {
                Some(Slot::Diag {
                    block: br,
                    row: lr,
                    col: lc,
                })
            } else if br == bc + 1 {
                link_index(&blocks, bc, lc).map(|li| Slot::Link {
                    block: br,
                    row: lr,
                    col: li,
                })
            } else {
                None
            }
        };
        let mut hess_slots = Vec::with_capacity(hessian_pattern.len());
        for &(r, c) in hessian_pattern {
            if r >= n || c >= n {
                return Err(StructureError::OutOfRange {
                    what: "Hessian",
                    row: r,
                    col: c,
                });
            }
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            let ((br, lr), (bc, lc)) = (var_pos[r], var_pos[c]);
            let slot = place(br, lr, bc, lc)
                .ok_or(StructureError::HessianOutsideLayout { row: r, col: c })?;
            hess_slots.push(slot);
        }
        let mut jac_slots = Vec::with_capacity(jacobian_pattern.len());
        for &(r, c) in jacobian_pattern {
            if r >= m || c >= n {
                return Err(StructureError::OutOfRange {
                    what: "Jacobian",
                    row: r,
                    col: c,
                });
            }
            let ((br, lr), (bc, lc)) = (con_pos[r], var_pos[c]);
            let slot = place(br, lr, bc, lc)
                .ok_or(StructureError::JacobianOutsideLayout { row: r, col: c })?;
            jac_slots.push(slot);
        }
        let flatten = |slots: Vec<Slot>, blocks: &[Block]| -> Vec<u32> {
            slots
                .into_iter()
                .map(|slot| match slot {
                    // Rows are never before columns here: Hessian entries are normalised to the
                    // lower triangle and constraint rows follow the block's variables.
                    Slot::Diag { block, row, col } => {
                        let b = &blocks[block];
                        (b.a_start + packed_at(b.size(), row, col)) as u32
                    }
                    Slot::Link { block, row, col } => {
                        (blocks[block].g_start + row * link + col) as u32
                    }
                })
                .collect()
        };
        let hess_slots = flatten(hess_slots, &blocks);
        let jac_slots = flatten(jac_slots, &blocks);
        Ok(Self {
            n,
            m,
            link,
            blocks,
            assembled: vec![0.0; asm_len],
            hess_slots,
            jac_slots,
            inertia: Inertia::default(),
            y: vec![0.0; max_size * link],
        })
    }

    /// Number of variables `n`.
    pub fn num_variables(&self) -> usize {
        self.n
    }

    /// Number of constraints `m`.
    pub fn num_constraints(&self) -> usize {
        self.m
    }

    /// Inertia of the last factorised matrix.
    pub fn inertia(&self) -> Inertia {
        self.inertia
    }

    /// Assembles and factorises `K` for the given derivative values; returns the inertia.
    ///
    /// When a block shows the wrong inertia the factorisation stops there and the partial inertia
    /// (which then cannot equal `(n, m, 0)`) is returned: the matrix is unusable anyway.
    pub fn factorize(
        &mut self,
        hessian: &[f64],
        jacobian: &[f64],
        diag: KktDiagonal<'_>,
    ) -> Inertia {
        self.assemble(hessian, jacobian);
        self.refactorize(diag)
    }

    /// Scatters the derivative values into the blocks (once per iteration); [`StageKkt::refactorize`]
    /// then factorises with any diagonal, as often as the inertia correction needs.
    pub fn assemble(&mut self, hessian: &[f64], jacobian: &[f64]) {
        let asm = &mut self.assembled;
        asm.fill(0.0);
        for (&slot, &v) in self.hess_slots.iter().zip(hessian) {
            asm[slot as usize] += v;
        }
        for (&slot, &v) in self.jac_slots.iter().zip(jacobian) {
            asm[slot as usize] += v;
        }
    }

    /// Factorises the last assembled matrix plus the given diagonal; returns the inertia.
    pub fn refactorize(&mut self, diag: KktDiagonal<'_>) -> Inertia {
        let link = self.link;
        let mut inertia = Inertia::default();
        let nblocks = self.blocks.len();
        let asm = &self.assembled;
        if let Some(last) = self.blocks.last_mut() {
            Self::load(last, asm, &diag);
        }
        for k in (0..nblocks).rev() {
            let (head, tail) = self.blocks.split_at_mut(k);
            let b = &mut tail[0];
            let s = b.size();
            let bi = dense::factor_packed(&mut b.s, s, &mut b.pivots);
            inertia.positive += bi.positive;
            inertia.negative += bi.negative;
            inertia.zero += bi.zero;
            if (bi.positive, bi.negative, bi.zero) != (b.nv, b.nc, 0) {
                // The trailing blocks form the KKT matrix of the tail problem, whose null space embeds
                // in the full one: a block of the wrong inertia proves the whole matrix wrong, so the
                // remaining blocks are not factorised (the caller will regularise and retry).
                self.inertia = inertia;
                return inertia;
            }
            if k == 0 {
                continue;
            }
            // Y = F⁻¹ G, Z = D⁻¹ Y (row-major s × link), then S_{k−1}[link, link] −= Yᵀ Z (lower part).
            let y = &mut self.y[..s * link];
            y.copy_from_slice(&asm[b.g_start..b.g_start + s * link]);
            dense::forward_many_packed(&b.s, s, &b.pivots, y, link);
            dense::dinv_many_packed(&b.s, s, &b.pivots, y, &mut b.z, link);
            let prev = &mut head[k - 1];
            Self::load(prev, asm, &diag);
            let ps = prev.size();
            let off = prev.nv - link;
            Self::schur_update(&mut prev.s, ps, off, y, &b.z, s, link);
        }
        self.inertia = inertia;
        inertia
    }

    /// `S ← A + diagonal` for one block (before its Schur update and factorisation).
    #[inline]
    fn load(b: &mut Block, assembled: &[f64], diag: &KktDiagonal<'_>) {
        let (nv, s) = (b.nv, b.size());
        let na = b.a_len;
        b.s[..na].copy_from_slice(&assembled[b.a_start..b.a_start + na]);
        b.s[na..].fill(0.0);
        let (sigma, dual) = (&diag.sigma[b.var_start..b.var_start + nv], diag.dual);
        for (l, &sg) in sigma.iter().enumerate() {
            b.s[packed_col(s, l)] += sg + diag.delta_w;
        }
        for l in 0..b.nc {
            let d = dual.get(b.con_start + l).copied().unwrap_or(0.0);
            b.s[packed_col(s, nv + l)] -= diag.delta_c + d;
        }
    }

    /// `S[off + r, off + c] −= Σ_i Y[i, r] Z[i, c]` for `r ≥ c` (packed lower `S` of size `ps`).
    #[inline(always)]
    fn schur_update(
        sp: &mut [f64],
        ps: usize,
        off: usize,
        y: &[f64],
        z: &[f64],
        s: usize,
        link: usize,
    ) {
        if link == dense::FIXED_M {
            Self::schur_body::<{ dense::FIXED_M }>(sp, ps, off, y, z, s);
        } else {
            for c in 0..link {
                let col = packed_col(ps, off + c);
                for r in c..link {
                    let mut acc = 0.0;
                    for i in 0..s {
                        acc += y[i * link + r] * z[i * link + c];
                    }
                    sp[col + r - c] -= acc;
                }
            }
        }
    }

    #[inline(always)]
    fn schur_body<const L: usize>(
        sp: &mut [f64],
        ps: usize,
        off: usize,
        y: &[f64],
        z: &[f64],
        s: usize,
    ) {
        // Full L × L accumulation row by row (contiguous, vectorises), lower part written back.
        let mut acc = [[0.0_f64; L]; L];
        for (yi, zi) in y.chunks_exact(L).zip(z.chunks_exact(L)).take(s) {
            for c in 0..L {
                let zc = zi[c];
                for r in 0..L {
                    acc[c][r] += yi[r] * zc;
                }
            }
        }
        for c in 0..L {
            let col = packed_col(ps, off + c);
            for r in c..L {
                sp[col + r - c] -= acc[c][r];
            }
        }
    }

    /// Solves `K [dx; dy] = [rx; ry]` in place with the last factorisation. `rx` has length n and
    /// `ry` length m; on return they hold `dx` and `dy`.
    pub fn solve(&mut self, rx: &mut [f64], ry: &mut [f64]) {
        let link = self.link;
        for b in &mut self.blocks {
            let (nv, vs, cs) = (b.nv, b.var_start, b.con_start);
            b.rhs[..nv].copy_from_slice(&rx[vs..vs + nv]);
            let nc = b.nc;
            b.rhs[nv..].copy_from_slice(&ry[cs..cs + nc]);
        }
        // Backward sweep: v_k = F_k⁻¹ r̃_k, r̃_{k−1}[link] −= Z_kᵀ v_k, u_k = D_k⁻¹ v_k.
        for k in (0..self.blocks.len()).rev() {
            let (head, tail) = self.blocks.split_at_mut(k);
            let b = &mut tail[0];
            let s = b.size();
            dense::forward_packed(&b.s, s, &b.pivots, &mut b.rhs);
            if k > 0 {
                let prev = &mut head[k - 1];
                let off = prev.nv - link;
                let pl = &mut prev.rhs[off..off + link];
                for (zi, &v) in b.z.chunks_exact(link).zip(&b.rhs) {
                    for (p, &zv) in pl.iter_mut().zip(zi) {
                        *p -= zv * v;
                    }
                }
            }
            dense::dinv_packed(&b.s, s, &b.pivots, &mut b.rhs);
        }
        // Forward sweep: x_k = F_k⁻ᵀ (u_k − Z_k x_{k−1}[link]).
        for k in 0..self.blocks.len() {
            let (head, tail) = self.blocks.split_at_mut(k);
            let b = &mut tail[0];
            if k > 0 {
                let prev = &head[k - 1];
                let off = prev.nv - link;
                let xl = &prev.rhs[off..off + link];
                for (r, zi) in b.rhs.iter_mut().zip(b.z.chunks_exact(link)) {
                    *r -= zi.iter().zip(xl).map(|(a, b)| a * b).sum::<f64>();
                }
            }
            let s = b.size();
            dense::backward_packed(&b.s, s, &b.pivots, &mut b.rhs);
        }
        for b in &self.blocks {
            let (nv, vs, cs, nc) = (b.nv, b.var_start, b.con_start, b.nc);
            rx[vs..vs + nv].copy_from_slice(&b.rhs[..nv]);
            ry[cs..cs + nc].copy_from_slice(&b.rhs[nv..]);
        }
    }
}
