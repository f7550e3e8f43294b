//! Monte Carlo sweeps (`slipmpc sweep`, `slipmpc merge`): many closed loops of one base scenario
//! with drawn initial states, plant friction, noise seeds and pushes.
//!
//! A sweep file (TOML):
//!
//! ```toml
//! name = "mu-200"                               # optional; default: the file's stem
//! scenario = "../scenarios/paper-point.toml"    # the base scenario, relative to this file
//! runs = 200                                    # 1 … 10⁶; with [grid]: optional, a multiple of it
//! seed = 1                                      # every draw derives from (seed, run index)
//! [initial]                                     # optional
//! position_radius = 1.0                         # (x, y) uniform in this disc around the base's (m)
//! around = { theta = 0.5 }                      # uniform in base ± half-width, by state name
//! range = { w1 = [-2.0, 2.0], w2 = [-2.0, 2.0] } # uniform in [lo, hi], replacing the base value
//! [friction]                                    # optional: the plant's (the model keeps [robot])
//! mu_dynamic = [0.4, 0.8]                       # plant μ_d uniform in [lo, hi]
//! mu_static_offset = 0.1                        # μ_s = μ_d + offset (a number or [lo, hi])
//! [disturbance]                                 # optional
//! noise_seeds = true                            # a noise seed per run (default true)
//! push_time = [1.0, 3.0]                        # a push per run, time and Δvy uniform
//! push_lateral = [-0.5, 0.5]
//! [grid]                                        # optional: 1 or 2 keys, see `grid`
//! mu_dynamic = [0.4, 0.5, 0.6]                  # the plant's μ_d on a grid …
//! theta = [-0.5, 0.0, 0.5]                      # … × the initial heading (any state name)
//! ```
//!
//! Unknown keys are rejected; errors name the file, the key and the value.
//!
//! **Determinism.** Run `i`'s parameters come from `(seed, i)` alone ([`SweepSpec::run_params`],
//! a splitmix64/xoshiro256** stream per run), each run is sequential, and rows are kept in index
//! order, so the outputs do not depend on `--jobs` or on sharding (timings aside).
//!
//! **Shards.** `--shard K/M` (`0 ≤ K < M`) runs the indices `i ≡ K (mod M)` (round robin, so
//! every shard gets a similar mix of runs); `K` is 0-based like a Slurm array `--array=0-(M-1)`'s
//! `SLURM_ARRAY_TASK_ID`. [`merge`] combines the shards' folders into the files an unsharded run
//! writes.
//!
//! **Journal and resume.** Every finished run is appended to `journal.jsonl` in the output folder
//! as one synced JSON line before it counts as done ([`journal`]); the final files are then
//! written from the journal, streamed in index order, so memory does not grow with the runs.
//! `--resume` keeps the runs of an interrupted sweep's journal (a kill -9 at any instant leaves
//! at most a torn last line, which is dropped) and runs only the others; a journal written by
//! another sweep (a different spec, base scenario, or shard) is refused. The final files equal an
//! uninterrupted sweep's byte for byte apart from timings.
//!
//! **Outputs** (all atomic; `sweep.json` last, so its presence means the folder is complete; it is
//! removed when a sweep starts): `runs.csv` (one [`RunRow`] per run, in index order; timing
//! columns last), `sweep.json` ([`SweepSummary`]: success rate, quantiles of the final error,
//! fallbacks, failures, the grid block; all timings under `timing`, with this process's runs per
//! core-second and resident memory samples), `sweep.png` (final error against friction
//! mismatch), `grid.png` (for a grid sweep: heat maps of success and median final error).
//!
//! A run that fails (an error of the plant or the planner, or even a panic) becomes a failed row
//! with its message; it never stops the sweep.

pub mod grid;
pub mod journal;
pub mod spec;
pub mod summary;

pub use grid::{Grid, GridAxis, GridCell, GridSummary};
pub use journal::{Journal, JOURNAL_FILE};
pub use spec::{RunParams, SweepSpec};
pub use summary::{
    write_outputs, Failure, FallbackTotals, Quantiles, RssSample, SessionTiming, SummaryBuilder,
    SweepSummary, Timing,
};

use crate::mpc::{self, LoopMetrics};
use crate::report::{create_output_dir, ReportError};
use crate::scenario::settings::{closed_loop_problem, mpc_settings};
use crate::scenario::InputError;
use crate::solver::Silent;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::num::NonZeroUsize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a sweep (or a merge) could not run or be written. A run that fails is a row, not an error.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file, its base scenario or a file read back (a shard's `sweep.json`, the
    /// journal) is unusable.
    #[error(transparent)]
    Input(#[from] InputError),
    /// An output could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// A shard that is not `K/M` with `0 ≤ K < M`, or a worker pool that cannot start.
    #[error("{0}")]
    Options(String),
    /// Shard folders that do not belong together, or that leave runs out.
    #[error("merge: {0}")]
    Merge(String),
    /// A journal that cannot be resumed (another sweep's, corrupt, or in use).
    #[error("journal {0}")]
    Journal(String),
}

/// A slice of a sweep: the runs `i` with `i % count == index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// `K`, 0-based.
    pub index: usize,
    /// `M ≥ 1`.
    pub count: usize,
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Parses `K/M` with `0 ≤ K < M`.
    pub fn parse(s: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Options(format!("shard `{s}`: expected K/M with 0 ≤ K < M"));
        let (k, m) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = k.trim().parse().map_err(|_| bad())?;
        let count: usize = m.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }

    /// The run indices of this shard among `runs`.
    pub fn indices(&self, runs: usize) -> Vec<usize> {
        (self.index..runs).step_by(self.count).collect()
    }

    fn is_all(&self) -> bool {
        self.count == 1
    }
}

/// How to run a sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SweepOptions {
    /// Worker threads (a local rayon pool). Default: the available parallelism.
    pub jobs: NonZeroUsize,
    /// The slice to run. Default: all runs.
    pub shard: Shard,
    /// Keep the runs already in the output folder's journal and run only the others. Default
    /// false: start afresh.
    pub resume: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        Self {
            jobs: std::thread::available_parallelism().unwrap_or(NonZeroUsize::MIN),
            shard: Shard::ALL,
            resume: false,
        }
    }
}

/// One row of `runs.csv`: a run's parameters and outcome. Outcome fields are empty for a run that
/// failed with an error (then `error` says why). Timing columns come last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Run index.
    pub index: usize,
    /// Initial state.
    pub x: f64,
    /// Initial `y`.
    pub y: f64,
    /// Initial `θ`.
    pub theta: f64,
    /// Initial `vx`.
    pub vx: f64,
    /// Initial `vy`.
    pub vy: f64,
    /// Initial `ω`.
    pub omega: f64,
    /// Initial `w1`.
    pub w1: f64,
    /// Initial `w2`.
    pub w2: f64,
    /// The plant's friction.
    pub mu_dynamic: f64,
    /// The plant's `μ_s`.
    pub mu_static: f64,
    /// `μ_d(plant) − μ_d(model)`.
    pub mismatch: f64,
    /// The run's noise seed.
    pub noise_seed: u64,
    /// The push, if any.
    pub push_time: Option<f64>,
    /// The push's `Δvy` (m/s), if any.
    pub push_lateral: Option<f64>,
    /// Final error within the tolerance (and no error).
    pub success: bool,
    /// `|z(T) − z_f|` over the non-free components.
    pub final_error: Option<f64>,
    /// First time each wheel rolls (s) (empty: never, or the run failed).
    pub first_rolling_1: Option<f64>,
    /// First roll of wheel 2 (s).
    pub first_rolling_2: Option<f64>,
    /// `∫ u1² + u2² dt` on the plant.
    pub motor_energy: Option<f64>,
    /// Steps that applied the fallback plan, in all and by status.
    pub fallbacks: Option<usize>,
    /// Fallbacks after the iteration limit.
    pub fallbacks_iteration_limit: Option<usize>,
    /// Fallbacks after the time limit.
    pub fallbacks_time_limit: Option<usize>,
    /// Fallbacks after a stall.
    pub fallbacks_stalled: Option<usize>,
    /// Fallbacks after a numerical failure.
    pub fallbacks_numerical_failure: Option<usize>,
    /// Solves that did not converge (including those rescued within their step).
    pub failed_solves: Option<usize>,
    /// Steps that ran the cold scheme.
    pub cold_steps: Option<usize>,
    /// Why the run failed with an error (empty otherwise).
    pub error: String,
    /// Median and maximum solve time per step (ms) (timing).
    pub solve_ms_median: Option<f64>,
    /// Largest solve time of a step (ms) (timing).
    pub solve_ms_max: Option<f64>,
    /// Wall time of the run (ms) (timing).
    pub wall_ms: f64,
}

/// The columns of `runs.csv` that are timings (excluded when comparing outputs).
pub const TIMING_COLUMNS: [&str; 3] = ["solve_ms_median", "solve_ms_max", "wall_ms"];

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_owned()
    }
}

/// Runs one closed loop of the sweep (never fails: an error becomes a failed row).
pub fn run_one(spec: &SweepSpec, index: usize) -> RunRow {
    let p = spec.run_params(index);
    let scenario = spec.scenario(&p);
    let z = p.initial_state;
    let mut row = RunRow {
        index,
        x: z[0],
        y: z[1],
        theta: z[2],
        vx: z[3],
        vy: z[4],
        omega: z[5],
        w1: z[6],
        w2: z[7],
        mu_dynamic: p.mu_dynamic,
        mu_static: p.mu_static,
        mismatch: p.mu_dynamic - spec.base.robot.mu_dynamic,
        noise_seed: p.noise_seed,
        push_time: p.push.map(|q| q.time),
        push_lateral: p.push.map(|q| q.lateral),
        success: false,
        final_error: None,
        first_rolling_1: None,
        first_rolling_2: None,
        motor_energy: None,
        fallbacks: None,
        fallbacks_iteration_limit: None,
        fallbacks_time_limit: None,
        fallbacks_stalled: None,
        fallbacks_numerical_failure: None,
        failed_solves: None,
        cold_steps: None,
        error: String::new(),
        solve_ms_median: None,
        solve_ms_max: None,
        wall_ms: 0.0,
    };
    let start = Instant::now();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let problem = closed_loop_problem(&scenario);
        mpc::run(&problem, &mpc_settings(&scenario), &mut Silent)
            .map(|run| (LoopMetrics::of(&run, &problem.ocp), run.faults))
    }));
    row.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    match outcome {
        Ok(Ok((s, faults))) => {
            let finite = |v: f64| v.is_finite().then_some(v);
            let fb = faults.fallbacks;
            row.final_error = finite(s.final_error);
            row.success = s.success(scenario.task.tolerance) && row.final_error.is_some();
            if row.final_error.is_none() {
                row.error = format!("non-finite final error ({})", s.final_error);
            }
            row.first_rolling_1 = s.first_rolling_time[0];
            row.first_rolling_2 = s.first_rolling_time[1];
            row.motor_energy = finite(s.motor_energy);
            row.fallbacks = Some(s.fallbacks);
            row.fallbacks_iteration_limit = Some(fb.iteration_limit);
            row.fallbacks_time_limit = Some(fb.time_limit);
            row.fallbacks_stalled = Some(fb.stalled);
            row.fallbacks_numerical_failure = Some(fb.numerical_failure);
            row.failed_solves = Some(faults.failed_solves.total());
            row.cold_steps = Some(s.cold_steps);
            row.solve_ms_median = finite(s.solve_ms.median);
            row.solve_ms_max = finite(s.solve_ms.max);
        }
        Ok(Err(e)) => row.error = e.to_string(),
        Err(panic) => row.error = format!("panic: {}", panic_message(panic.as_ref())),
    }
    row
}

/// The rows of a finished sweep (or shard), in index order, and its wall time.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRun {
    /// One row per run of the shard, by index.
    pub rows: Vec<RunRow>,
    /// Wall time of the whole sweep (ms).
    pub wall_ms: f64,
    /// Worker threads used.
    pub jobs: usize,
}

/// Runs the shard's runs on a local pool of `options.jobs` threads; `on_done` is called (from the
/// workers) after each run, e.g. to advance a progress bar.
pub fn run_sweep(
    spec: &SweepSpec,
    options: &SweepOptions,
    on_done: &(dyn Fn(&RunRow) + Sync),
) -> Result<SweepRun, SweepError> {
    use rayon::prelude::*;
    let indices = options.shard.indices(spec.runs);
    let pool = worker_pool(options.jobs)?;
    let start = Instant::now();
    let rows = pool.install(|| {
        indices
            .par_iter()
            .map(|&i| {
                let row = run_one(spec, i);
                on_done(&row);
                row
            })
            .collect::<Vec<_>>()
    });
    Ok(SweepRun {
        rows,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
        jobs: options.jobs.get(),
    })
}

/// A local rayon pool of `jobs` worker threads.
fn worker_pool(jobs: NonZeroUsize) -> Result<rayon::ThreadPool, SweepError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.get())
        .build()
        .map_err(|e| SweepError::Options(format!("cannot start {jobs} threads: {e}")))
}

/// What the sweep was: enough for [`merge`] to check that shards belong together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepHeader {
    /// The sweep's name.
    pub name: String,
    /// The sweep file, as given.
    pub sweep_file: String,
    /// The base scenario's name.
    pub scenario: String,
    /// Runs of the whole sweep.
    pub runs: usize,
    /// The seed.
    pub seed: u64,
    /// The success tolerance of the final error.
    pub tolerance: f64,
    /// The model's `μ_d` (the mismatch is relative to it).
    pub model_mu_dynamic: f64,
    /// The axes of the sweep's `[grid]`, if it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<Vec<GridAxis>>,
}

impl SweepHeader {
    /// The header of `spec`.
    pub fn of(spec: &SweepSpec) -> Self {
        Self {
            name: spec.name.clone(),
            sweep_file: spec.source.display().to_string(),
            scenario: spec.base.name.clone(),
            runs: spec.runs,
            seed: spec.seed,
            tolerance: spec.base.task.tolerance,
            model_mu_dynamic: spec.base.robot.mu_dynamic,
            grid: spec.grid.as_ref().map(|g| g.axes.clone()),
        }
    }
}

/// What [`sweep`] reports while it runs (e.g. to a progress bar).
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// Before the first run: `resumed` of the shard's `total` runs are already in the journal.
    Started {
        /// Runs taken from the journal.
        resumed: usize,
        /// Of those, runs that did not succeed.
        resumed_failed: usize,
        /// Runs of the shard.
        total: usize,
    },
    /// A run finished and is recorded in the journal.
    Finished(&'a RunRow),
}

/// Resident memory of this process (`VmRSS` of `/proc/self/status`, KiB; `None` where there is no
/// such file).
pub fn resident_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Runs a sweep (or a shard of it) with its journal under `out`, then writes the outputs from the
/// journal. With `options.resume`, the runs already in `out`'s journal are kept and only the
/// others are run (see [`journal`]); a journal of another sweep or shard is refused.
pub fn sweep(
    spec: &SweepSpec,
    options: &SweepOptions,
    out: &Path,
    on_progress: &(dyn Fn(Progress<'_>) + Sync),
) -> Result<SweepSummary, SweepError> {
    use rayon::prelude::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    // Fail on an unwritable folder before the runs, not after.
    create_output_dir(out)?;
    let journal = Journal::open(
        out,
        spec.identity(),
        options.shard,
        spec.runs,
        options.resume,
    )?;
    summary::remove_summary(out)?;
    let todo: Vec<usize> = options
        .shard
        .indices(spec.runs)
        .into_iter()
        .filter(|&i| !journal.is_done(i))
        .collect();
    on_progress(Progress::Started {
        resumed: journal.resumed(),
        resumed_failed: journal.resumed_failed(),
        total: journal.resumed() + todo.len(),
    });
    let pool = worker_pool(options.jobs)?;
    let every = (todo.len() / 10).max(1);
    let rss = Mutex::new(Vec::from_iter(
        resident_kib().map(|rss_kib| RssSample { runs: 0, rss_kib }),
    ));
    let finished = AtomicUsize::new(0);
    let start = Instant::now();
    pool.install(|| {
        todo.par_iter().try_for_each(|&i| {
            let row = run_one(spec, i);
            journal.append(&row)?;
            on_progress(Progress::Finished(&row));
            let n = finished.fetch_add(1, Ordering::Relaxed) + 1;
            if n.is_multiple_of(every) || n == todo.len() {
                if let Some(rss_kib) = resident_kib() {
                    rss.lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .push(RssSample { runs: n, rss_kib });
                }
            }
            Ok::<(), SweepError>(())
        })
    })?;
    let mut rss = rss.into_inner().unwrap_or_else(|p| p.into_inner());
    rss.sort_by_key(|s| s.runs);
    let session = SessionTiming {
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
        jobs: Some(options.jobs.get()),
        runs_resumed: journal.resumed(),
        runs_run: todo.len(),
        rss,
    };
    let shard = (!options.shard.is_all()).then_some(options.shard);
    write_outputs(
        out,
        &SweepHeader::of(spec),
        shard,
        &mut |each| journal.rows_in_order(each),
        session,
    )
}

/// `sweep.json` of a folder, only what [`merge`] needs.
#[derive(Debug, Deserialize)]
struct ShardHead {
    sweep: SweepHeader,
    timing: ShardTiming,
}

#[derive(Debug, Deserialize)]
struct ShardTiming {
    sweep_wall_ms: f64,
}

/// Reads a folder's `runs.csv`.
pub fn read_rows(path: &Path) -> Result<Vec<RunRow>, SweepError> {
    let merge_err = |e: csv::Error| SweepError::Merge(format!("{}: {e}", path.display()));
    let mut r = csv::Reader::from_path(path).map_err(merge_err)?;
    r.deserialize()
        .collect::<Result<Vec<RunRow>, _>>()
        .map_err(merge_err)
}

/// A folder's `runs.csv`, read row by row.
fn rows_of(dir: &Path) -> Result<csv::DeserializeRecordsIntoIter<File, RunRow>, SweepError> {
    let path = dir.join("runs.csv");
    let r = csv::Reader::from_path(&path)
        .map_err(|e| SweepError::Merge(format!("{}: {e}", path.display())))?;
    Ok(r.into_deserialize())
}

fn merge_row(dir: &Path, row: Result<RunRow, csv::Error>) -> Result<RunRow, SweepError> {
    row.map_err(|e| SweepError::Merge(format!("{}: {e}", dir.join("runs.csv").display())))
}

/// The shared header of the folders' `sweep.json` and the sum of their wall times.
fn merge_header(dirs: &[PathBuf]) -> Result<(SweepHeader, f64), SweepError> {
    let mut header: Option<SweepHeader> = None;
    let mut wall = 0.0;
    for dir in dirs {
        let json = dir.join("sweep.json");
        let text = crate::scenario::input::read("shard summary", &json)?;
        let head: ShardHead = serde_json::from_str(&text)
            .map_err(|e| SweepError::Merge(format!("{}: {e}", json.display())))?;
        match &header {
            None => header = Some(head.sweep.clone()),
            Some(h) if *h != head.sweep => {
                return Err(SweepError::Merge(format!(
                    "{} is from another sweep ({:?}, expected {:?})",
                    dir.display(),
                    head.sweep,
                    h
                )));
            }
            Some(_) => {}
        }
        wall += head.timing.sweep_wall_ms;
    }
    let header = header.ok_or_else(|| SweepError::Merge("no folders given".into()))?;
    Ok((header, wall))
}

/// Checks that the folders hold every run of the sweep exactly once, each in index order.
fn check_coverage(dirs: &[PathBuf], runs: usize) -> Result<(), SweepError> {
    let mut seen = vec![false; runs];
    for dir in dirs {
        let mut last: Option<usize> = None;
        for row in rows_of(dir)? {
            let i = merge_row(dir, row)?.index;
            if last.is_some_and(|l| i <= l) {
                return Err(SweepError::Merge(format!(
                    "{}: run {i} after run {} (runs.csv is not in index order)",
                    dir.display(),
                    last.unwrap_or(0)
                )));
            }
            last = Some(i);
            match seen.get_mut(i) {
                None => {
                    return Err(SweepError::Merge(format!(
                        "run {i} is outside the sweep's {runs} runs"
                    )))
                }
                Some(true) => {
                    return Err(SweepError::Merge(format!(
                        "run {i} appears in more than one folder"
                    )))
                }
                Some(s) => *s = true,
            }
        }
    }
    let missing: Vec<usize> = (0..runs).filter(|&i| !seen[i]).collect();
    if !missing.is_empty() {
        let shown: Vec<String> = missing.iter().take(10).map(|i| i.to_string()).collect();
        return Err(SweepError::Merge(format!(
            "{} of {runs} runs are missing (e.g. {}); give every shard's folder",
            missing.len(),
            shown.join(", ")
        )));
    }
    Ok(())
}

/// Combines shard folders (each written by `slipmpc sweep --shard K/M`) into the files an
/// unsharded sweep writes, under `out`. The shards must come from the same sweep (same header)
/// and hold every run exactly once. The rows are streamed: one pass checks the coverage, a
/// second merges the folders' `runs.csv` (each in index order) by index into the outputs, so
/// memory does not grow with the runs.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<SweepSummary, SweepError> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let (header, wall) = merge_header(dirs)?;
    check_coverage(dirs, header.runs)?;
    let session = SessionTiming {
        wall_ms: wall,
        ..SessionTiming::default()
    };
    let mut readers = dirs
        .iter()
        .map(|d| rows_of(d))
        .collect::<Result<Vec<_>, _>>()?;
    write_outputs(
        out,
        &header,
        None,
        &mut |each| {
            // The next row of every folder, smallest index first.
            let mut heads = BinaryHeap::new();
            let mut pending: Vec<Option<RunRow>> = vec![None; readers.len()];
            for (k, r) in readers.iter_mut().enumerate() {
                if let Some(row) = r.next() {
                    let row = merge_row(&dirs[k], row)?;
                    heads.push(Reverse((row.index, k)));
                    pending[k] = Some(row);
                }
            }
            while let Some(Reverse((_, k))) = heads.pop() {
                if let Some(row) = pending[k].take() {
                    each(row)?;
                }
                if let Some(row) = readers[k].next() {
                    let row = merge_row(&dirs[k], row)?;
                    heads.push(Reverse((row.index, k)));
                    pending[k] = Some(row);
                }
            }
            Ok(())
        },
        session,
    )
}
