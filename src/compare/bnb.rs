//! Best-first branch and bound over the brake schedule, with the embedded (relaxed) solve of each
//! node as its bound. The algorithm, and how non-converged nodes are handled, is written out in
//! the [module docs](super), and so are the multi-start relaxations at the nodes
//! ([`CompareConfig::bnb_starts`]): the node's single solve, then a multi-start of the node's
//! problem (`α` bounded by its schedule), the lower converged objective being the node's bound;
//! the nodes where the multi-start was lower are listed ([`ImprovedNode`]).

use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::rc::Rc;
use std::time::Instant;

use super::worker::{fixed_alpha_bounds, Attempt, Plan, Schedule, StatusTally, Worker};
use super::{
    ms, BnbMultiStart, BnbStats, CompareConfig, CompareError, ImprovedNode, Method, MethodOutcome,
};
use crate::mpc::multistart::{self, MultiStartSettings};
use crate::mpc::{BrakeModel, PlannerSettings};
use crate::solver::SolverStatus;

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

/// The node's schedule as text, interval by interval: `1` fixed motor, `0` fixed brake, `-` free.
fn schedule_text(schedule: Schedule, n: usize) -> String {
    (0..n)
        .map(|j| match (schedule.is_fixed(j), schedule.is_on(j)) {
            (false, _) => '-',
            (true, true) => '1',
            (true, false) => '0',
        })
        .collect()
}

/// The node's relaxation by multi-start ([`CompareConfig::bnb_starts`] starts, `α` bounded by the
/// schedule), merged with the node's single solve `single`: the lower converged plan is kept, its
/// NLPs, statuses and iterations are added up, and a node where the multi-start was lower by more
/// than [`CompareConfig::bnb_relative_tolerance`] (or converged where the single solve did not) is
/// recorded in `report`. `single` unchanged for one start.
fn node_multistart(
    config: &CompareConfig,
    worker: &Worker,
    node: &Node,
    single: Attempt,
    report: &mut BnbMultiStart,
) -> Result<Attempt, CompareError> {
    if config.bnb_starts <= 1 {
        return Ok(single);
    }
    let n = worker.intervals();
    let bounds: Vec<(f64, f64)> = (0..n)
        .map(|j| match node.schedule.is_fixed(j) {
            true => fixed_alpha_bounds(node.schedule.is_on(j)),
            false => (0.0, 1.0),
        })
        .collect();
    // The worker's transcription is the plain smooth blend (midpoint brake): the same problem.
    let planner = PlannerSettings {
        brake_model: BrakeModel::Blend,
        ..config.planner.clone()
    };
    let multi = MultiStartSettings {
        starts: config.bnb_starts,
        ..MultiStartSettings::default()
    };
    let m = multistart::solve_bounded(*worker.ocp(), &planner, &multi, &bounds)
        .map_err(super::from_multistart)?;
    let mut merged = Attempt {
        nlps: single.nlps,
        statuses: single.statuses,
        iterations: single.iterations,
        plan: single.plan,
    };
    // The starts that ran (none is skipped without a budget; a duplicate of start 0 is not run).
    for status in m.candidates.iter().filter_map(|c| c.status) {
        merged.nlps += 1;
        merged.statuses.add(status);
    }
    merged.iterations += m.candidates.iter().map(|c| c.iterations).sum::<usize>();
    let winner = &m.candidates[m.winner];
    let ms_ok = winner.status == Some(SolverStatus::Converged) && winner.objective.is_finite();
    let single_ok =
        merged.plan.status == SolverStatus::Converged && merged.plan.objective.is_finite();
    let j = merged.plan.objective;
    let lower = !single_ok || winner.objective < j - config.bnb_relative_tolerance * j.abs();
    if ms_ok && lower {
        report.improved.push(ImprovedNode {
            schedule: schedule_text(node.schedule, n),
            depth: node.depth,
            single: single_ok.then_some(j),
            multistart: winner.objective,
            start: winner.name.clone(),
        });
        merged.plan = Plan {
            x: m.plan.x,
            objective: m.plan.objective,
            status: SolverStatus::Converged,
            iterations: merged.iterations,
        };
    }
    if node.depth == 0 {
        report.root_bound =
            (merged.plan.status == SolverStatus::Converged).then_some(merged.plan.objective);
    }
    Ok(merged)
}

/// Runs branch and bound on `worker`'s horizon (`N ≤ 64`); the multi-start's report is `None`
/// for one start per node.
pub(crate) fn branch_and_bound(
    config: &CompareConfig,
    worker: &mut Worker,
) -> Result<(MethodOutcome, BnbStats, Option<BnbMultiStart>), CompareError> {
    let n = worker.intervals();
    let t = Instant::now();
    let mut stats = BnbStats {
        complete: true,
        ..BnbStats::default()
    };
    let mut statuses = StatusTally::default();
    let mut report = BnbMultiStart {
        starts: config.bnb_starts,
        root_bound: None,
        improved: Vec::new(),
    };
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
        let attempt = node_multistart(config, worker, &node, attempt, &mut report)?;
        stats.nodes += 1;
        nlps += attempt.nlps;
        iterations += attempt.iterations;
        statuses.merge(&attempt.statuses);
        let converged = attempt.converged() && attempt.plan.objective.is_finite();
        let fractional = most_fractional(worker, node.schedule, &attempt.plan.x);
        let (bound, warm, branch) = if converged {
            let bound = attempt.plan.objective;
            if bound < node.bound - config.bnb_relative_tolerance * node.bound.abs() {
                stats.below_parent += 1;
            }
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
    let report = (config.bnb_starts > 1).then_some(report);
    Ok((outcome, stats, report))
}
