//! `sweep.json` and the final outputs, aggregated from a stream of rows.
//!
//! A [`SummaryBuilder`] takes the rows one at a time (in index order) and keeps only what the
//! summary needs: counts, the failures, and one `f64` per run for each quantile and for the figure.
//! [`write_outputs`] streams the rows into `runs.csv` through it, so writing the outputs of a
//! sweep of any size never holds all its rows.

use super::grid::{GridCells, GridSummary};
use super::{RunRow, Shard, SweepError, SweepHeader};
use crate::mpc::StatusCounts;
use crate::report::{
    create_output_dir, write_atomic, write_grid_plot, write_json, write_sweep_plot, ReportError,
    SweepPlotData, SweepPoint,
};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Quantiles of a sample (linear interpolation between order statistics; `null` for none).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    /// Smallest.
    pub min: Option<f64>,
    /// 5th percentile.
    pub p05: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 90th percentile.
    pub p90: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
    /// 99th percentile.
    pub p99: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
}

impl Quantiles {
    /// Quantiles of `values` (non-finite values are ignored).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| quantile_sorted(&v, p);
        Self {
            min: q(0.0),
            p05: q(0.05),
            median: q(0.5),
            p90: q(0.9),
            p95: q(0.95),
            p99: q(0.99),
            max: q(1.0),
        }
    }
}

/// The `p`-quantile of sorted finite values (linear interpolation), `None` for none.
pub(crate) fn quantile_sorted(v: &[f64], p: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let pos = p * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(v[lo] + (v[hi] - v[lo]) * (pos - lo as f64))
}

/// A run that did not succeed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// Run index.
    pub index: usize,
    /// The error, or `final error … above tolerance …`.
    pub reason: String,
}

/// Fallbacks over the sweep.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FallbackTotals {
    /// Fallback steps in all runs.
    pub total: usize,
    /// Runs with at least one fallback.
    pub runs_with_fallbacks: usize,
    /// Fallback steps by status.
    pub iteration_limit: usize,
    /// After the time limit.
    pub time_limit: usize,
    /// After a stall.
    pub stalled: usize,
    /// After a numerical failure.
    pub numerical_failure: usize,
    /// Solves that did not converge, in all runs.
    pub failed_solves: usize,
}

/// Resident memory of the sweep's process after some of its runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RssSample {
    /// Runs this process had finished (runs resumed from the journal not counted).
    pub runs: usize,
    /// `VmRSS` of `/proc/self/status` (KiB).
    pub rss_kib: u64,
}

/// What the process that wrote the outputs measured about itself (everything in [`Timing`] beyond
/// the runs' own timings).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SessionTiming {
    /// Wall time of the sweep (ms).
    pub wall_ms: f64,
    /// Worker threads (`None`: merged).
    pub jobs: Option<usize>,
    /// Runs taken from the journal instead of being run.
    pub runs_resumed: usize,
    /// Runs run by this process.
    pub runs_run: usize,
    /// Resident memory samples.
    pub rss: Vec<RssSample>,
}

/// Timings (everything in `sweep.json` that changes from one execution to the next).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Quantiles over the runs of their median solve time per step (ms).
    pub solve_ms_median: Quantiles,
    /// Quantiles over the runs of their largest solve time per step (ms).
    pub solve_ms_max: Quantiles,
    /// Sum of the runs' wall times (ms).
    pub run_wall_ms_total: f64,
    /// Wall time of the sweep (ms) (merged: the sum over the shards; resumed: this process's).
    pub sweep_wall_ms: f64,
    /// Worker threads (merged: `null`).
    pub jobs: Option<usize>,
    /// Runs taken from the journal by `--resume` rather than run by this process.
    #[serde(default)]
    pub runs_resumed: usize,
    /// Runs this process ran per second of wall time per worker thread (`null`: none, or merged).
    #[serde(default)]
    pub runs_per_core_second: Option<f64>,
    /// Resident memory of this process at its start and after every tenth of its runs.
    #[serde(default)]
    pub rss: Vec<RssSample>,
}

/// The contents of `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// What the sweep was.
    pub sweep: SweepHeader,
    /// The slice these outputs hold (`null`: all runs).
    pub shard: Option<Shard>,
    /// Runs in these outputs.
    pub runs_done: usize,
    /// Runs that met the tolerance.
    pub successes: usize,
    /// `successes / runs_done`.
    pub success_rate: f64,
    /// Runs that ended with an error (no final error).
    pub errors: usize,
    /// Quantiles of the final error over the runs that finished.
    pub final_error: Quantiles,
    /// Fallbacks.
    pub fallbacks: FallbackTotals,
    /// Every run that did not succeed, by index.
    pub failures: Vec<Failure>,
    /// Success and final error per grid point (only for a sweep with `[grid]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridSummary>,
    /// Timings.
    pub timing: Timing,
}

/// Accumulates the summary of a stream of rows.
#[derive(Debug)]
pub struct SummaryBuilder {
    header: SweepHeader,
    runs_done: usize,
    successes: usize,
    errors: usize,
    failures: Vec<Failure>,
    final_errors: Vec<f64>,
    solve_median: Vec<f64>,
    solve_max: Vec<f64>,
    by: StatusCounts,
    fallbacks: FallbackTotals,
    run_wall_ms_total: f64,
    points: Vec<SweepPoint>,
    grid: Option<GridCells>,
}

impl SummaryBuilder {
    /// An empty summary of the sweep `header`.
    pub fn new(header: &SweepHeader) -> Self {
        Self {
            header: header.clone(),
            runs_done: 0,
            successes: 0,
            errors: 0,
            failures: Vec::new(),
            final_errors: Vec::new(),
            solve_median: Vec::new(),
            solve_max: Vec::new(),
            by: StatusCounts::default(),
            fallbacks: FallbackTotals::default(),
            run_wall_ms_total: 0.0,
            points: Vec::new(),
            grid: header.grid.as_deref().map(GridCells::new),
        }
    }

    /// Adds one row.
    pub fn add(&mut self, r: &RunRow) {
        self.runs_done += 1;
        if r.success {
            self.successes += 1;
        } else {
            let reason = if !r.error.is_empty() {
                r.error.clone()
            } else {
                format!(
                    "final error {} above tolerance {}",
                    r.final_error.unwrap_or(f64::NAN),
                    self.header.tolerance
                )
            };
            self.failures.push(Failure {
                index: r.index,
                reason,
            });
        }
        match r.final_error {
            Some(e) => {
                self.final_errors.push(e);
                self.points.push(SweepPoint {
                    mismatch: r.mismatch,
                    final_error: e,
                    success: r.success,
                });
            }
            None => self.errors += 1,
        }
        self.solve_median.extend(r.solve_ms_median);
        self.solve_max.extend(r.solve_ms_max);
        self.by.iteration_limit += r.fallbacks_iteration_limit.unwrap_or(0);
        self.by.time_limit += r.fallbacks_time_limit.unwrap_or(0);
        self.by.stalled += r.fallbacks_stalled.unwrap_or(0);
        self.by.numerical_failure += r.fallbacks_numerical_failure.unwrap_or(0);
        let f = r.fallbacks.unwrap_or(0);
        self.fallbacks.total += f;
        self.fallbacks.runs_with_fallbacks += usize::from(f > 0);
        self.fallbacks.failed_solves += r.failed_solves.unwrap_or(0);
        self.run_wall_ms_total += r.wall_ms;
        if let Some(g) = &mut self.grid {
            g.add(r);
        }
    }

    /// The summary (and the data of the figures).
    pub fn finish(self, shard: Option<Shard>, session: SessionTiming) -> Outputs {
        let n = self.runs_done;
        let per_core = match session.jobs {
            Some(j) if session.runs_run > 0 && session.wall_ms > 0.0 => {
                Some(session.runs_run as f64 / (session.wall_ms / 1e3) / j as f64)
            }
            _ => None,
        };
        let summary = SweepSummary {
            sweep: self.header.clone(),
            shard,
            runs_done: n,
            successes: self.successes,
            success_rate: if n == 0 {
                0.0
            } else {
                self.successes as f64 / n as f64
            },
            errors: self.errors,
            final_error: Quantiles::of(self.final_errors),
            fallbacks: FallbackTotals {
                iteration_limit: self.by.iteration_limit,
                time_limit: self.by.time_limit,
                stalled: self.by.stalled,
                numerical_failure: self.by.numerical_failure,
                ..self.fallbacks
            },
            failures: self.failures,
            grid: self.grid.as_ref().map(GridCells::summary),
            timing: Timing {
                solve_ms_median: Quantiles::of(self.solve_median),
                solve_ms_max: Quantiles::of(self.solve_max),
                run_wall_ms_total: self.run_wall_ms_total,
                sweep_wall_ms: session.wall_ms,
                jobs: session.jobs,
                runs_resumed: session.runs_resumed,
                runs_per_core_second: per_core,
                rss: session.rss,
            },
        };
        Outputs {
            summary,
            points: self.points,
        }
    }
}

/// A finished summary and the points of `sweep.png`.
#[derive(Debug, Clone)]
pub struct Outputs {
    /// `sweep.json`.
    pub summary: SweepSummary,
    /// One point per run that finished.
    pub points: Vec<SweepPoint>,
}

/// A source of rows in index order: calls its argument with each row.
pub type RowSource<'a> =
    &'a mut dyn FnMut(&mut dyn FnMut(RunRow) -> Result<(), SweepError>) -> Result<(), SweepError>;

/// Writes `runs.csv` (streamed from `rows`, which must come in index order), `sweep.png` (when at
/// least one run finished), `grid.png` (for a grid sweep) and `sweep.json` (last) under `out`.
pub fn write_outputs(
    out: &Path,
    header: &SweepHeader,
    shard: Option<Shard>,
    rows: RowSource<'_>,
    session: SessionTiming,
) -> Result<SweepSummary, SweepError> {
    create_output_dir(out)?;
    remove_summary(out)?;
    let mut builder = SummaryBuilder::new(header);
    let mut failed: Option<SweepError> = None;
    write_atomic(&out.join("runs.csv"), |w| {
        let mut csv = csv::Writer::from_writer(w);
        let streamed = rows(&mut |row| {
            csv.serialize(&row)
                .map_err(|e| SweepError::Options(format!("runs.csv: {e}")))?;
            builder.add(&row);
            Ok(())
        });
        if let Err(e) = streamed {
            failed = Some(e);
            return Err(std::io::Error::other("reading the rows failed"));
        }
        csv.flush()
    })
    .map_err(|e| failed.take().unwrap_or(SweepError::Report(e)))?;
    let Outputs { summary, points } = builder.finish(shard, session);
    if !points.is_empty() {
        let title = match summary.errors {
            0 => header.name.clone(),
            e => format!("{} ({e} runs ended with an error, not shown)", header.name),
        };
        let data = SweepPlotData {
            title,
            points,
            tolerance: Some(header.tolerance),
        };
        write_sweep_plot(&out.join("sweep.png"), &data)?;
    }
    if let (Some(axes), Some(grid)) = (&header.grid, &summary.grid) {
        let data = grid.plot_data(&header.name, axes, header.tolerance);
        write_grid_plot(&out.join("grid.png"), &data)?;
    }
    write_json(&out.join("sweep.json"), &summary)?;
    Ok(summary)
}

/// Removes a stale `sweep.json`: it would make a half-written folder look complete.
pub(crate) fn remove_summary(out: &Path) -> Result<(), SweepError> {
    let json = out.join("sweep.json");
    match std::fs::remove_file(&json) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(ReportError::Io {
            path: json,
            source: e,
        }
        .into()),
        _ => Ok(()),
    }
}
