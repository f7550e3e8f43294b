//! The side-by-side comparison with CasADi + IPOPT: runs `bench/ipopt_reference.py` (an independent
//! implementation of exactly the NLP of MODEL.md §3), reads its JSON and sets its objectives and
//! times against slipmpc's ([`compare`]).
//!
//! The reference script times the cold scheme of tasks 1 and 2 and the warm hard-stage solve of the
//! task-1 problem shifted by one interval, the same cases as `cold/task1`, `cold/task2` and
//! `warm_shifted/task1` of [`super::run_benchmarks`]. Objectives must agree to
//! [`OBJECTIVE_TOLERANCE`] (relative).

use super::BenchReport;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// Largest relative difference of two objectives that counts as agreement.
pub const OBJECTIVE_TOLERANCE: f64 = 1e-4;

/// Why the reference could not be run.
#[derive(Debug, thiserror::Error)]
pub enum IpoptError {
    /// The interpreter could not be started.
    #[error("cannot run `{python}`: {source} (install Python 3, or name another interpreter)")]
    Python {
        /// The interpreter tried.
        python: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Python runs but `import casadi` fails.
    #[error("`{python}` cannot import casadi: {stderr} (install it with `{python} -m pip install casadi`)")]
    Casadi {
        /// The interpreter tried.
        python: String,
        /// What Python said.
        stderr: String,
    },
    /// The script is not where it should be.
    #[error("reference script {0} not found")]
    Script(PathBuf),
    /// The script failed.
    #[error("the reference script failed ({status}): {stderr}")]
    Failed {
        /// Its exit status.
        status: String,
        /// The end of its standard error.
        stderr: String,
    },
    /// Its output is not the expected JSON.
    #[error("cannot read the reference script's JSON: {0}")]
    Parse(#[from] serde_json::Error),
}

/// Wall times of one reference case (ms).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IpoptTiming {
    /// Median.
    pub median: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// Number of timed runs.
    pub samples: usize,
}

/// One case of the reference script.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IpoptCase {
    /// `task1`, `task2` or `warm_shifted_task1`.
    pub name: String,
    /// Number of intervals.
    pub intervals: usize,
    /// Objective `J` (no penalty term).
    pub objective: f64,
    /// Largest defect at the solution.
    pub max_defect: f64,
    /// IPOPT reported success on the (last) hard stage.
    pub converged: bool,
    /// IPOPT iterations (all stages).
    pub iterations: usize,
    /// Wall times of the solver calls.
    pub ms: IpoptTiming,
    /// Per-stage reports of the cold schemes (c4, iterations, IPOPT status, ms), as the script
    /// wrote them; empty for the warm case.
    #[serde(default)]
    pub stages: Vec<serde_json::Value>,
}

/// The reference script's output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IpoptReport {
    /// CasADi's version.
    pub casadi: String,
    /// IPOPT's linear solver.
    pub linear_solver: String,
    /// The cold schemes of tasks 1 and 2.
    pub cold: Vec<IpoptCase>,
    /// The shifted warm hard-stage solve of task 1.
    pub warm: IpoptCase,
}

/// The default location of the reference script: `bench/ipopt_reference.py` in the source tree this
/// binary was built from.
pub fn default_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/ipopt_reference.py")
}

/// Checks that `python` can import casadi.
pub fn check_casadi(python: &str) -> Result<(), IpoptError> {
    let out = Command::new(python)
        .args(["-c", "import casadi"])
        .output()
        .map_err(|source| IpoptError::Python {
            python: python.to_owned(),
            source,
        })?;
    if out.status.success() {
        Ok(())
    } else {
        Err(IpoptError::Casadi {
            python: python.to_owned(),
            stderr: last_line(&out.stderr),
        })
    }
}

fn last_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .trim()
        .to_owned()
}

/// Runs the reference script with `repeat` cold and `warm_repeat` warm repetitions; its progress
/// goes to this process's standard error.
pub fn run_reference(
    python: &str,
    script: &Path,
    repeat: usize,
    warm_repeat: usize,
) -> Result<IpoptReport, IpoptError> {
    if !script.is_file() {
        return Err(IpoptError::Script(script.to_owned()));
    }
    check_casadi(python)?;
    let out = Command::new(python)
        .arg(script)
        .args(["--repeat", &repeat.max(1).to_string()])
        .args(["--warm-repeat", &warm_repeat.max(1).to_string()])
        .stderr(Stdio::inherit())
        .output()
        .map_err(|source| IpoptError::Python {
            python: python.to_owned(),
            source,
        })?;
    if !out.status.success() {
        return Err(IpoptError::Failed {
            status: out.status.to_string(),
            stderr: last_line(&out.stdout),
        });
    }
    Ok(serde_json::from_slice(&out.stdout)?)
}

/// One line of the comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ComparisonRow {
    /// slipmpc's case.
    pub case: String,
    /// The reference case it is compared with.
    pub reference: String,
    /// slipmpc's objective (for the solve cases).
    pub slipmpc_objective: Option<f64>,
    /// IPOPT's objective.
    pub ipopt_objective: f64,
    /// `|J_slipmpc − J_ipopt| / |J_ipopt|`.
    pub relative_difference: Option<f64>,
    /// Whether the objectives agree to [`OBJECTIVE_TOLERANCE`].
    pub agree: Option<bool>,
    /// slipmpc's iterations.
    pub slipmpc_iterations: Option<usize>,
    /// IPOPT's iterations.
    pub ipopt_iterations: usize,
    /// slipmpc's median (ms).
    pub slipmpc_ms: f64,
    /// IPOPT's median (ms).
    pub ipopt_ms: f64,
    /// `ipopt_ms / slipmpc_ms`: how many times faster slipmpc is.
    pub speedup: f64,
}

/// slipmpc against the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The reference's raw output.
    pub ipopt: IpoptReport,
    /// One row per compared case.
    pub rows: Vec<ComparisonRow>,
    /// Every compared objective agrees.
    pub objectives_agree: bool,
}

/// Compares slipmpc's report with the reference's: the cold schemes, the shifted warm solve (the
/// same problem on both sides) and, for the warm step, also the closed loop's median warm step and
/// the advanced-step feedback's feedback and preparation (a real-time step's two phases).
pub fn compare(ours: &BenchReport, ipopt: IpoptReport) -> Comparison {
    let mut rows = Vec::new();
    let mut pair = |case: &str, reference: &IpoptCase, with_objective: bool| {
        let Some(c) = ours.case(case) else { return };
        let obj = c.objective.filter(|_| with_objective);
        let rel = obj.map(|o| (o - reference.objective).abs() / reference.objective.abs());
        rows.push(ComparisonRow {
            case: case.to_owned(),
            reference: reference.name.clone(),
            slipmpc_objective: obj,
            ipopt_objective: reference.objective,
            relative_difference: rel,
            agree: rel.map(|r| r <= OBJECTIVE_TOLERANCE),
            slipmpc_iterations: c.iterations,
            ipopt_iterations: reference.iterations,
            slipmpc_ms: c.ms.median,
            ipopt_ms: reference.ms.median,
            speedup: reference.ms.median / c.ms.median,
        });
    };
    for r in &ipopt.cold {
        pair(&format!("cold/{}", r.name), r, true);
    }
    pair("warm_shifted/task1", &ipopt.warm, true);
    pair("warm_step/closed_loop", &ipopt.warm, false);
    pair("feedback/task1", &ipopt.warm, false);
    pair("prepare/task1", &ipopt.warm, false);
    pair("rti_feedback/closed_loop", &ipopt.warm, false);
    pair("rti_prepare/closed_loop", &ipopt.warm, false);
    pair("step/budget_5ms", &ipopt.warm, false);
    let objectives_agree =
        rows.iter().all(|r| r.agree != Some(false)) && rows.iter().any(|r| r.agree == Some(true));
    Comparison {
        ipopt,
        rows,
        objectives_agree,
    }
}

/// The comparison as a plain-text table.
pub fn format_comparison(c: &Comparison) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "side by side with CasADi {} + IPOPT ({}), same machine, same invocation (medians, ms):",
        c.ipopt.casadi, c.ipopt.linear_solver
    );
    let _ = writeln!(
        s,
        "{:<22} {:>13} {:>13} {:>9} {:>6} {:>9} {:>6} {:>9} {:>9}",
        "case", "J slipmpc", "J ipopt", "rel diff", "iter", "ms", "iter", "ms", "speedup"
    );
    let _ = writeln!(
        s,
        "{:<22} {:>13} {:>13} {:>9} {:>16} {:>16} {:>9}",
        "", "", "", "", "slipmpc", "ipopt", ""
    );
    for r in &c.rows {
        let _ = writeln!(
            s,
            "{:<22} {:>13} {:>13.6} {:>9} {:>6} {:>9.3} {:>6} {:>9.3} {:>8.1}×",
            r.case,
            r.slipmpc_objective
                .map_or("-".to_owned(), |o| format!("{o:.6}")),
            r.ipopt_objective,
            r.relative_difference
                .map_or("-".to_owned(), |d| format!("{d:.1e}")),
            r.slipmpc_iterations
                .map_or("-".to_owned(), |i| i.to_string()),
            r.slipmpc_ms,
            r.ipopt_iterations,
            r.ipopt_ms,
            r.speedup
        );
    }
    let _ = writeln!(
        s,
        "objectives {} to {:.0e} relative",
        if c.objectives_agree {
            "agree"
        } else {
            "DISAGREE"
        },
        OBJECTIVE_TOLERANCE
    );
    s
}
