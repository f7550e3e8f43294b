//! Best-first branch and bound over the brake schedule, with the embedded (relaxed) solve of each
//! node as its bound. The algorithm, and how non-converged nodes are handled, is written out in
//! the [module docs](super).

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::rc::Rc;
use std::time::Instant;

use super::worker::{Schedule, StatusTally, Worker};
use super::{ms, BnbStats, CompareConfig, CompareError, Method, MethodOutcome};

/// A node waiting in the queue.
#[derive(Debug)]
struct Node {
    schedule: Schedule,
    /// The bound inherited from the parent (−∞ at the root).
    bound: f64,
    depth: usize,
    /// Whether this child's value is the rounding of the parent's relaxed value.
    preferred: bool,
    /// Insertion number (for a deterministic order).
    seq: usize,
    /// The parent's solution, the warm start.
    warm: Option<Rc<Vec<f64>>>,
}

impl Node {
    /// Priority: the smaller bound first, then the deeper node, then the preferred child, then
    /// the older one.
    fn key(&self, other: &Self) -> Ordering {
        other
            .bound
            .total_cmp(&self.bound)
            .then(self.depth.cmp(&other.depth))
            .then(self.preferred.cmp(&other.preferred))
            .then(other.seq.cmp(&self.seq))
    }
}

impl PartialEq for Node {
    fn eq(&self, other: &Self) -> bool {
        self.key(other) == Ordering::Equal
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Node {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key(other)
    }
}

/// The most fractional free interval of `x` (largest `min(α, 1 − α)`) and that distance; `None`
/// if there is no free interval with a finite `α`.
fn most_fractional(worker: &Worker, schedule: Schedule, x: &[f64]) -> Option<(usize, f64)> {
    (0..worker.intervals())
        .filter(|&j| !schedule.is_fixed(j))
        .filter_map(|j| {
            let a = x[worker.alpha_offset(j)];
            a.is_finite().then(|| (j, a.min(1.0 - a).max(0.0)))
        })
        .fold(None, |best, (j, f)| match best {
            Some((_, g)) if g >= f => best,
            _ => Some((j, f)),
        })
}

/// Runs branch and bound on `worker`'s horizon (`N ≤ 64`).
pub(crate) fn branch_and_bound(
    config: &CompareConfig,
    worker: &mut Worker,
) -> Result<(MethodOutcome, BnbStats), CompareError> {
    let n = worker.intervals();
    let t = Instant::now();
    let mut stats = BnbStats {
        complete: true,
        ..BnbStats::default()
    };
    let mut statuses = StatusTally::default();
    let (mut nlps, mut iterations, mut seq) = (0, 0, 0);
    let mut incumbent: Option<(f64, u64)> = None;
    let prunes = |bound: f64, incumbent: Option<(f64, u64)>| {
        incumbent.is_some_and(|(j, _)| bound >= j - config.bnb_relative_tolerance * j.abs())
    };
    let mut heap = BinaryHeap::new();
    heap.push(Node {
        schedule: Schedule::default(),
        bound: f64::NEG_INFINITY,
        depth: 0,
        preferred: true,
        seq,
        warm: None,
    });
    while let Some(node) = heap.pop() {
        if prunes(node.bound, incumbent) {
            stats.pruned += 1;
            continue;
        }
        if stats.nodes >= config.max_bnb_nodes {
            stats.complete = false;
            break;
        }
        let attempt = worker.solve(
            node.schedule,
            config.node_start,
            node.warm.as_deref().map(|x| x.as_slice()),
            &config.planner,
        )?;
        stats.nodes += 1;
        nlps += attempt.nlps;
        iterations += attempt.iterations;
        statuses.merge(&attempt.statuses);
        let converged = attempt.converged() && attempt.plan.objective.is_finite();
        let fractional = most_fractional(worker, node.schedule, &attempt.plan.x);
        let (bound, warm, branch) = if converged {
            let bound = attempt.plan.objective;
            if prunes(bound, incumbent) {
                stats.pruned += 1;
                continue;
            }
            match fractional {
                Some((j, f)) if f > config.integrality_tolerance => {
                    (bound, Some(Rc::new(attempt.plan.x)), j)
                }
                _ => {
                    // Binary (or a leaf): an incumbent candidate.
                    stats.integral += 1;
                    let ones = (0..n).fold(node.schedule.ones, |m, j| {
                        let free_on = !node.schedule.is_fixed(j)
                            && attempt.plan.x[worker.alpha_offset(j)] >= 0.5;
                        if free_on {
                            m | 1u64 << j
                        } else {
                            m
                        }
                    });
                    if incumbent.is_none_or(|(j, _)| bound < j) {
                        incumbent = Some((bound, ones));
                    }
                    continue;
                }
            }
        } else {
            // No valid bound: keep the inherited one, branch, warm-start the children from the
            // parent's solution. A failed leaf is dropped (no incumbent from it).
            stats.unconverged_nodes += 1;
            let first_free = (0..n).find(|&j| !node.schedule.is_fixed(j));
            match fractional.map(|f| f.0).or(first_free) {
                Some(j) => (node.bound, node.warm.clone(), j),
                None => continue,
            }
        };
        let relaxed_on = warm
            .as_ref()
            .map(|x| x[worker.alpha_offset(branch)] >= 0.5)
            .unwrap_or(true);
        for on in [false, true] {
            seq += 1;
            heap.push(Node {
                schedule: node.schedule.with(branch, on),
                bound,
                depth: node.depth + 1,
                preferred: on == relaxed_on,
                seq,
                warm: warm.clone(),
            });
        }
    }
    let outcome = MethodOutcome {
        method: Method::BranchAndBound,
        skipped: None,
        objective: incumbent.map(|i| i.0),
        gap: None,
        abs_gap: None,
        wall_ms: ms(t),
        nlps,
        iterations,
        statuses,
        schedule: incumbent
            .map(|(_, ones)| (0..n).map(|j| (ones >> j & 1) as f64).collect())
            .unwrap_or_default(),
    };
    Ok((outcome, stats))
}
