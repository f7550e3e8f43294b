//! Exhaustive enumeration of the brake schedules `α ∈ {0, 1}^N`, in parallel.
//!
//! Each rayon worker thread of the pool owns one [`Worker`] (transcription, solver memory and
//! guess buffer), built before the loop and found through `rayon::current_thread_index()`, so the
//! transcription and buffers are allocated once per worker, not per NLP (the solver's workspace too
//! unless [`CompareConfig::fresh_solver`] asks for a rebuild per NLP). The per-schedule results are
//! a few numbers each.

use std::sync::{Mutex, PoisonError};
use std::time::Instant;

use rayon::prelude::*;

use super::worker::{Schedule, StatusTally, Worker};
use super::{ms, CompareConfig, CompareError, Method, MethodOutcome};
use crate::ocp::OcpConfig;

/// The result of one schedule's NLP.
#[derive(Debug, Clone, Copy)]
struct Leaf {
    /// Objective if converged, NaN otherwise.
    objective: f64,
    nlps: usize,
    iterations: usize,
    statuses: StatusTally,
}

/// Solves the NLP of every schedule of `ocp.intervals ≤ 63` intervals on `pool`; warm starts (if
/// [`CompareConfig::enumeration_start`] asks for them) come from `relaxed_x`. Returns the outcome
/// and the number of schedules without a converged solve.
pub(crate) fn enumerate(
    config: &CompareConfig,
    ocp: OcpConfig,
    relaxed_x: &[f64],
    pool: &rayon::ThreadPool,
) -> Result<(MethodOutcome, usize), CompareError> {
    let n = ocp.intervals;
    if n >= 63 {
        let reason = format!("N = {n}: 2^N schedules cannot be counted");
        return Ok((MethodOutcome::skipped(Method::Enumeration, reason), 0));
    }
    let workers: Vec<Mutex<Worker>> = (0..pool.current_num_threads().max(1))
        .map(|_| Worker::new(ocp, &config.planner, config.fresh_solver).map(Mutex::new))
        .collect::<Result<_, _>>()?;
    let count = 1usize << n;
    let t = Instant::now();
    let leaves: Vec<Leaf> = pool.install(|| {
        (0..count)
            .into_par_iter()
            .map(|ones| {
                let slot = rayon::current_thread_index().unwrap_or(0) % workers.len();
                // Each thread only ever locks its own slot: no contention.
                let mut worker = workers[slot].lock().unwrap_or_else(PoisonError::into_inner);
                let a = worker.solve(
                    Schedule::complete(n, ones as u64),
                    config.enumeration_start,
                    Some(relaxed_x),
                    &config.planner,
                )?;
                Ok(Leaf {
                    objective: if a.converged() {
                        a.plan.objective
                    } else {
                        f64::NAN
                    },
                    nlps: a.nlps,
                    iterations: a.iterations,
                    statuses: a.statuses,
                })
            })
            .collect::<Result<Vec<_>, CompareError>>()
    })?;
    let wall_ms = ms(t);
    let mut statuses = StatusTally::default();
    let (mut nlps, mut iterations) = (0, 0);
    let mut best: Option<(usize, f64)> = None;
    let mut unsolved = 0;
    for (ones, leaf) in leaves.iter().enumerate() {
        statuses.merge(&leaf.statuses);
        nlps += leaf.nlps;
        iterations += leaf.iterations;
        unsolved += usize::from(!leaf.objective.is_finite());
        if leaf.objective.is_finite() && best.is_none_or(|(_, j)| leaf.objective < j) {
            best = Some((ones, leaf.objective));
        }
    }
    let outcome = MethodOutcome {
        method: Method::Enumeration,
        skipped: None,
        objective: best.map(|b| b.1),
        gap: None,
        abs_gap: None,
        wall_ms,
        nlps,
        iterations,
        statuses,
        schedule: best
            .map(|(ones, _)| (0..n).map(|j| (ones >> j & 1) as f64).collect())
            .unwrap_or_default(),
    };
    Ok((outcome, unsolved))
}
