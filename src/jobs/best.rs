//! `slipmpc best`: the best-known objectives of every open-loop problem the repository ships, the
//! table `docs/best-known.csv`.
//!
//! The cases ([`cases`]): every scenario file of `scenarios/` and of `scenarios/robots/`, every
//! case of the zoo ([`super::zoo::cases`]: robot × floor × task), and the embedded problems of
//! `compare` (tasks 1 and 2, `N = 4, 6, …, 14`). For each case [`best`] solves
//!
//! 1. the **default** solve: the case's `[solver]` settings ([`super::solve::plan`]; one start
//!    unless the file says otherwise), and
//! 2. a **multi-start** with `K` starts ([`crate::mpc::multistart`], seed 0),
//!
//! and the table's row keeps the lower converged objective of the two and of the previous table's
//! row (a best known is never forgotten by a worse run): the objective, the start that found it
//! and the number of starts `K*` (its index + 1) that reaches it with seed 0, its largest defect
//! (SI rate units), and the default solve's objective and number of starts. The test
//! `tests/best_known.rs` holds every case's default solve to within 1 % of its best known, and the
//! cases whose file pins the paper's single start to their multi-start with `K*` starts.

use super::JobError;
use crate::mpc::multistart::{self, MultiStartSettings, StartKind};
use crate::report::write_csv;
use crate::scenario::{InputError, Scenario};
use crate::solver::{Silent, SolverStatus};
use rayon::prelude::*;
use std::path::Path;

/// One problem of the table.
#[derive(Debug, Clone)]
pub struct Case {
    /// The row's name: the scenario's name, `zoo-<case>`, or `compare-<task>-n<N>`.
    pub name: String,
    /// The problem (its `[solver]` is the default solve's).
    pub scenario: Scenario,
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Row {
    /// The case's name.
    pub case: String,
    /// The best converged objective known (NaN when none converged).
    pub best_objective: f64,
    /// The start that found it (`paper`, `perturbed-3`, …).
    pub best_start: String,
    /// The number of starts (seed 0) that reaches it: the start's index + 1.
    pub starts_needed: usize,
    /// Its largest defect (SI rate units).
    pub best_max_defect: f64,
    /// The default solve's objective (NaN when it did not converge).
    pub default_objective: f64,
    /// The default solve's number of starts.
    pub default_starts: usize,
}

/// The table's header.
pub const HEADER: [&str; 7] = [
    "case",
    "best_objective",
    "best_start",
    "starts_needed",
    "best_max_defect",
    "default_objective",
    "default_starts",
];

/// Every case: the scenario files of `dir` and `dir/robots` (those of a layout the optimiser
/// takes: the paper's two-wheeler), the zoo's cases and compare's N.
pub fn cases(dir: &Path) -> Result<Vec<Case>, JobError> {
    let mut out = Vec::new();
    for folder in [dir.to_path_buf(), dir.join("robots")] {
        let mut files: Vec<_> = std::fs::read_dir(&folder)
            .map_err(InputError::io("scenario folder", &folder))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        for f in files {
            let scenario = Scenario::load(&f)?;
            // A wheel-set scenario (e.g. `husky-simulate.toml`, for `simulate`) is not a problem
            // the optimiser takes yet (`Scenario::require_two_wheeler`).
            if scenario.require_two_wheeler("best").is_err() {
                continue;
            }
            out.push(Case {
                name: scenario.name.clone(),
                scenario,
            });
        }
    }
    let robots = super::zoo::load_robots(&dir.join("robots"))?;
    for case in super::zoo::cases(&robots) {
        out.push(Case {
            name: format!("zoo-{}", case.name()),
            scenario: case.scenario,
        });
    }
    for (task, file) in [("task1", "paper-point.toml"), ("task2", "paper-line.toml")] {
        let base = Scenario::load(dir.join(file))?;
        for n in (4..=14).step_by(2) {
            let mut scenario = base.clone();
            scenario.task.intervals = n;
            scenario.solver = Default::default();
            out.push(Case {
                name: format!("compare-{task}-n{n}"),
                scenario,
            });
        }
    }
    Ok(out)
}

/// Reads a table written by [`write()`] (rows by case name; an absent file is an empty table).
pub fn read(path: &Path) -> Result<Vec<Row>, JobError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let io = InputError::io("best-known table", path);
    let mut reader = csv::Reader::from_path(path).map_err(|e| io(std::io::Error::other(e)))?;
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let r = record.map_err(|e| io(std::io::Error::other(e)))?;
        let field = |k: usize| r.get(k).unwrap_or("");
        let bad = |k: usize| JobError::Invalid {
            field: HEADER[k],
            value: field(k).to_string(),
            reason: format!("{}: row {} is not a number", path.display(), i + 2),
        };
        let num = |k: usize| field(k).parse::<f64>().map_err(|_| bad(k));
        let int = |k: usize| field(k).parse::<usize>().map_err(|_| bad(k));
        rows.push(Row {
            case: field(0).to_string(),
            best_objective: num(1)?,
            best_start: field(2).to_string(),
            starts_needed: int(3)?,
            best_max_defect: num(4)?,
            default_objective: num(5)?,
            default_starts: int(6)?,
        });
    }
    Ok(rows)
}

/// Writes the table.
pub fn write(path: &Path, rows: &[Row]) -> Result<(), JobError> {
    let lines = rows.iter().map(|r| {
        vec![
            r.case.clone(),
            format!("{}", r.best_objective),
            r.best_start.clone(),
            r.starts_needed.to_string(),
            format!("{:e}", r.best_max_defect),
            format!("{}", r.default_objective),
            r.default_starts.to_string(),
        ]
    });
    write_csv(path, &HEADER, lines)?;
    Ok(())
}

/// The default solve of a case: its objective (NaN unless converged) and number of starts.
pub fn default_solve(case: &Case) -> Result<(f64, usize, f64), JobError> {
    let (_, plan, _) = super::solve::plan(&case.scenario, &mut Silent)?;
    let j = if plan.status() == SolverStatus::Converged {
        plan.objective
    } else {
        f64::NAN
    };
    Ok((j, case.scenario.solver.starts, plan.max_defect))
}

/// One case's row: the default solve, a multi-start with `starts` starts, and the previous row.
pub fn row(case: &Case, starts: usize, previous: Option<&Row>) -> Result<Row, JobError> {
    let config = super::ocp_config(&case.scenario);
    let settings = super::planner_settings(&case.scenario);
    let multi = MultiStartSettings {
        starts,
        ..MultiStartSettings::default()
    };
    let m = multistart::solve(config, &settings, &multi)?;
    let winner = &m.candidates[m.winner];
    // The default solve is this multi-start when the case's settings are these (no second solve).
    let (default_objective, default_starts, default_defect) =
        if case.scenario.solver.multistart() == multi {
            let j = if winner.status == Some(SolverStatus::Converged) {
                winner.objective
            } else {
                f64::NAN
            };
            (j, starts, winner.max_defect)
        } else {
            default_solve(case)?
        };
    let mut row = Row {
        case: case.name.clone(),
        best_objective: f64::NAN,
        best_start: String::new(),
        starts_needed: 0,
        best_max_defect: f64::NAN,
        default_objective,
        default_starts,
    };
    if winner.status == Some(SolverStatus::Converged) {
        let name = winner.name.clone();
        offer(
            &mut row,
            winner.objective,
            name,
            m.winner + 1,
            winner.max_defect,
        );
    }
    let name = if default_starts == 1 {
        StartKind::Paper.name()
    } else {
        "default".to_string()
    };
    offer(
        &mut row,
        default_objective,
        name,
        default_starts,
        default_defect,
    );
    if let Some(p) = previous {
        let start = p.best_start.clone();
        offer(
            &mut row,
            p.best_objective,
            start,
            p.starts_needed,
            p.best_max_defect,
        );
    }
    Ok(row)
}

/// Takes `j` as the row's best when it is finite and below the best so far by more than the
/// multi-start's relative tie tolerance (so an equal objective keeps the earlier, cheaper origin).
fn offer(row: &mut Row, j: f64, start: String, needed: usize, defect: f64) {
    let best = row.best_objective;
    if j.is_finite() && (best.is_nan() || j < best - multistart::TIE_TOLERANCE * best.abs()) {
        row.best_objective = j;
        row.best_start = start;
        row.starts_needed = needed;
        row.best_max_defect = defect;
    }
}

/// Regenerates the table at `table` over the cases of `dir` with `starts` starts each, the cases
/// in parallel on the current rayon pool (each multi-start then runs its starts in turn).
pub fn best(dir: &Path, table: &Path, starts: usize) -> Result<Vec<Row>, JobError> {
    let previous = read(table)?;
    let cases = cases(dir)?;
    let rows: Vec<Row> = cases
        .par_iter()
        .map(|c| row(c, starts, previous.iter().find(|r| r.case == c.name)))
        .collect::<Result<_, _>>()?;
    write(table, &rows)?;
    Ok(rows)
}
