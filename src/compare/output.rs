//! `compare.json`, `compare.csv` and `compare.png`, written atomically through [`crate::report`].

use std::path::Path;

use serde::Serialize;

use super::{CompareReport, Method, MethodOutcome};
use crate::report::{self, CompareData, MethodSeries, ReportError};

/// Columns of `compare.csv`, one row per `N` and method. Empty fields are values that do not exist
/// (a skipped method, no converged solve, no reference). `gap` is relative, `abs_gap` absolute,
/// both against `reference` (the enumeration's best local solve when it ran); `non_converged` is
/// the number of NLPs that did not converge; `schedule` lists `α_j` separated by spaces.
pub const CSV_HEADER: [&str; 19] = [
    "intervals",
    "method",
    "skipped",
    "objective",
    "reference",
    "reference_source",
    "gap",
    "abs_gap",
    "wall_ms",
    "nlps",
    "non_converged",
    "converged",
    "iteration_limit",
    "time_limit",
    "stalled",
    "numerical_failure",
    "iterations",
    "sur_deviation",
    "schedule",
];

#[derive(Serialize)]
struct CsvRow<'a> {
    intervals: usize,
    method: &'static str,
    skipped: &'a str,
    objective: Option<f64>,
    reference: Option<f64>,
    reference_source: &'static str,
    gap: Option<f64>,
    abs_gap: Option<f64>,
    wall_ms: f64,
    nlps: usize,
    non_converged: usize,
    converged: usize,
    iteration_limit: usize,
    time_limit: usize,
    stalled: usize,
    numerical_failure: usize,
    iterations: usize,
    sur_deviation: Option<f64>,
    schedule: String,
}

fn schedule_text(o: &MethodOutcome) -> String {
    let mut s = String::new();
    for (k, a) in o.schedule.iter().enumerate() {
        if k > 0 {
            s.push(' ');
        }
        if o.method == Method::Relaxed {
            s.push_str(&format!("{a:.4}"));
        } else {
            s.push_str(&format!("{a}"));
        }
    }
    s
}

/// The figure's data: per method, the `N` it ran at with its wall time and its absolute gap to the
/// reference (points without a reference or without a converged objective are left out).
pub fn compare_data(report: &CompareReport) -> CompareData {
    let methods = Method::ALL
        .iter()
        .map(|&m| {
            let mut s = MethodSeries {
                name: m.label().to_string(),
                ..MethodSeries::default()
            };
            for row in &report.rows {
                let o = row.outcome(m);
                if let (true, Some(g)) = (o.ran(), o.abs_gap.filter(|g| g.is_finite())) {
                    s.n.push(row.intervals);
                    s.wall_ms.push(o.wall_ms.max(0.0));
                    s.gap.push(g);
                }
            }
            s
        })
        .collect();
    CompareData {
        title: format!(
            "{}: embedding vs. combinatorial search (T = {} s, {} threads)",
            report.title, report.horizon, report.threads
        ),
        methods,
    }
}

/// Writes `dir/compare.json` (the whole report), `dir/compare.csv` (columns [`CSV_HEADER`]) and
/// `dir/compare.png` (wall time against `N`, log scale; absolute objective gap against `N`),
/// creating `dir` if needed. Each file is written atomically. The figure is skipped (no error)
/// only if no method has a single point with a reference; JSON and CSV are always written.
pub fn write_compare(dir: &Path, report: &CompareReport) -> Result<(), ReportError> {
    report::create_output_dir(dir)?;
    report::write_json(&dir.join("compare.json"), report)?;
    let rows = report.rows.iter().flat_map(|row| {
        row.outcomes().into_iter().map(move |o| CsvRow {
            intervals: row.intervals,
            method: o.method.name(),
            skipped: o.skipped.as_deref().unwrap_or(""),
            objective: o.objective,
            reference: row.reference,
            reference_source: match row.reference_source {
                Some(super::ReferenceSource::Enumeration) => "enumeration",
                Some(super::ReferenceSource::BranchAndBound) => "branch_and_bound",
                Some(super::ReferenceSource::BestFound) => "best_found",
                None => "",
            },
            gap: o.gap,
            abs_gap: o.abs_gap,
            wall_ms: o.wall_ms,
            nlps: o.nlps,
            non_converged: o.statuses.failed(),
            converged: o.statuses.converged,
            iteration_limit: o.statuses.iteration_limit,
            time_limit: o.statuses.time_limit,
            stalled: o.statuses.stalled,
            numerical_failure: o.statuses.numerical_failure,
            iterations: o.iterations,
            sur_deviation: if o.method == Method::Sur {
                row.sur_deviation
            } else {
                None
            },
            schedule: schedule_text(o),
        })
    });
    report::write_csv(&dir.join("compare.csv"), &CSV_HEADER, rows)?;
    let data = compare_data(report);
    if data.methods.iter().any(|m| !m.n.is_empty()) {
        report::write_compare_plot(&dir.join("compare.png"), &data)?;
    }
    Ok(())
}

/// The lines of branch and bound's multi-start nodes: how many node relaxations the multi-start
/// lowered, then the first few of them (schedule `1` motor, `0` brake, `-` free).
fn bnb_multistart_text(n: usize, b: &super::BnbMultiStart, below_parent: usize) -> String {
    const SHOWN: usize = 6;
    let mut s = format!(
        "{n:>3}  {:<18} {} starts per node; {} node relaxation(s) lower by multi-start (the single solve's bound was only local there); {} node(s) below their parent's bound (that bound only local)\n",
        "",
        b.starts,
        b.improved.len(),
        below_parent
    );
    for node in b.improved.iter().take(SHOWN) {
        let single = node
            .single
            .map_or_else(|| "not converged".to_string(), |j| format!("{j:.4}"));
        s.push_str(&format!(
            "{:>3}  {:<18}   node {}: {} -> {:.4} ({})\n",
            "", "", node.schedule, single, node.multistart, node.start
        ));
    }
    if b.improved.len() > SHOWN {
        s.push_str(&format!(
            "{:>3}  {:<18}   … {} more in compare.json\n",
            "",
            "",
            b.improved.len() - SHOWN
        ));
    }
    s
}

/// The report as a plain-text table, one line per `N` and method: objective, relative gap, wall
/// time, NLPs and non-converged NLPs (for terminals and closing notes).
pub fn format_table(report: &CompareReport) -> String {
    let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or_else(|| "-".to_string(), f);
    let mut s = format!(
        "{:>3}  {:<18} {:>12} {:>10} {:>12} {:>7} {:>6}\n",
        "N", "method", "J", "gap", "wall [ms]", "NLPs", "failed"
    );
    for row in &report.rows {
        for o in row.outcomes() {
            if let Some(reason) = &o.skipped {
                s.push_str(&format!(
                    "{:>3}  {:<18} skipped: {reason}\n",
                    row.intervals,
                    o.method.name()
                ));
                continue;
            }
            s.push_str(&format!(
                "{:>3}  {:<18} {:>12} {:>10} {:>12.1} {:>7} {:>6}\n",
                row.intervals,
                o.method.name(),
                opt(o.objective, &|j| format!("{j:.4}")),
                opt(o.gap, &|g| format!("{:+.3}%", 100.0 * g)),
                o.wall_ms,
                o.nlps,
                o.statuses.failed(),
            ));
        }
        if let Some(b) = &row.bnb_multistart {
            s.push_str(&bnb_multistart_text(row.intervals, b, row.bnb.below_parent));
        }
        if let Some(m) = &row.multistart {
            s.push_str(&format!(
                "{:>3}  {:<18} {:>12} {:>10} {:>12.1} {:>7}   best of {} starts: {}; the relaxed solve is {} above it{}\n",
                row.intervals,
                "relaxed_multistart",
                opt(m.objective, &|j| format!("{j:.4}")),
                opt(m.gap, &|g| format!("{:+.3}%", 100.0 * g)),
                m.wall_ms,
                m.starts,
                m.starts,
                m.start,
                opt(m.relaxed_gap, &|g| format!("{:+.3}%", 100.0 * g)),
                if m.bnb_bound_is_local {
                    "; branch and bound's root bound is only local"
                } else {
                    ""
                },
            ));
        }
    }
    s
}
