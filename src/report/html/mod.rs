//! `slipmpc report`: one self-contained, interactive `report.html` from a folder of outputs.
//!
//! * A **run** (`summary.json` + `trajectory.csv`, optionally `events.csv`, `plans.csv`,
//!   `reference.csv`): a to-scale top view of the robot animated over the run (body, wheels
//!   coloured by contact mode, slip velocity arrows at the contacts, the brake, the path so far,
//!   the plan of the step in force, the reference), play/pause, speed and a time slider; velocity,
//!   slip, mode, torque (and friction-estimate) plots with a cursor tied to the slider; the
//!   summary's figures.
//! * A **sweep** (`sweep.json` + `runs.csv`) or a **zoo** (`zoo.json`): a sortable table of the
//!   runs and scatter plots of any two columns; a row whose `out` folder holds a run's outputs gets
//!   its own report, linked from the row.
//!
//! The page is plain SVG drawn by a little vanilla JavaScript (no library, no build step): the
//! script, style and data are inlined ([`page`]), and a Content-Security-Policy forbids every
//! request, so it works from `file://` offline and can be attached to a review as one file.
//!
//! **Drawing.** The top view maps world metres to pixels with one scale for both axes (y up).
//! At time `t` the robot is drawn at the pose linearly interpolated between the two samples of
//! `trajectory.csv` around `t` (modes and brake of the sample at or before `t`); the slip velocity
//! of wheel `i` at its contact `(0, ∓L)` in the body frame is
//! `v_ri = [vx ± L ω + r w_i, vy]` (MODEL.md §1), drawn as an arrow in the body frame. The plan in
//! force at `t` is the one of the last step starting at or before `t`.
//!
//! Every input error names the file (and the line and column of a bad value); the page is
//! written to a temporary name and renamed, so a failed report leaves no `report.html`.

pub mod input;
pub mod page;
pub mod run_page;
pub mod table_page;

use crate::report::{write_bytes, ReportError};
use input::input_err;
use page::{render, PageKind};
use std::path::{Path, PathBuf};
use table_page::{read_table, TableKind};

/// What [`write_report`] wrote.
#[derive(Debug)]
pub enum Written {
    /// A run's page.
    Run(PathBuf),
    /// A table page and the reports of the runs whose outputs were kept.
    Table {
        /// The table page.
        page: PathBuf,
        /// The runs' reports written.
        run_reports: Vec<PathBuf>,
        /// Kept outputs that could not be reported (left unlinked), with the reason.
        skipped: Vec<ReportError>,
    },
}

/// The run page of the outputs in `dir`, as HTML text.
pub fn run_report_html(dir: &Path) -> Result<String, ReportError> {
    let run = run_page::read_run(dir)?;
    let page = serde_json::to_string(&run.page)
        .map_err(|e| input_err(&dir.join("trajectory.csv"), e.to_string()))?;
    let data = format!("{{\"page\":{page},\"summary\":{}}}", run.summary_json);
    Ok(render(PageKind::Run, &run.page.title, &data))
}

/// Writes the run page of the outputs in `dir` to `out` (atomically).
pub fn write_run_report(dir: &Path, out: &Path) -> Result<(), ReportError> {
    let html = run_report_html(dir)?;
    write_bytes(out, html.as_bytes())
}

/// The link from a page in `page_dir` to the report in `run_dir` (relative when `run_dir` lies
/// under `page_dir`, else an absolute path).
fn link(page_dir: &Path, run_dir: &Path) -> String {
    let target = run_dir.join("report.html");
    let rel = std::fs::canonicalize(page_dir).ok().and_then(|base| {
        let abs = std::fs::canonicalize(run_dir).ok()?;
        abs.strip_prefix(&base).ok().map(|r| r.join("report.html"))
    });
    match rel {
        Some(r) => r.to_string_lossy().replace('\\', "/"),
        None => std::fs::canonicalize(&target)
            .unwrap_or(target)
            .to_string_lossy()
            .into_owned(),
    }
}

/// Writes the table page of a sweep or zoo in `dir` to `out`, and the reports of its kept runs.
fn write_table_report(dir: &Path, kind: TableKind, out: &Path) -> Result<Written, ReportError> {
    let mut table = read_table(dir, kind)?;
    let page_dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let (mut run_reports, mut skipped) = (Vec::new(), Vec::new());
    for (i, run_dir) in table.run_dirs.iter().enumerate() {
        let Some(d) = run_dir else { continue };
        let report = d.join("report.html");
        match write_run_report(d, &report) {
            Ok(()) => {
                table.page.links[i] = Some(link(page_dir, d));
                run_reports.push(report);
            }
            Err(e) => skipped.push(e),
        }
    }
    let page = serde_json::to_string(&table.page).map_err(|e| input_err(dir, e.to_string()))?;
    let data = format!(
        "{{\"page\":{page},\"source\":{},\"summary\":{}}}",
        table.source_json, table.summary_json
    );
    write_bytes(
        out,
        render(PageKind::Table, &table.page.title, &data).as_bytes(),
    )?;
    Ok(Written::Table {
        page: out.to_path_buf(),
        run_reports,
        skipped,
    })
}

/// Writes the report of the outputs in `dir` to `out` (default `dir/report.html`): the table
/// page if `dir` holds a `zoo.json` or a `sweep.json`, else the run page.
pub fn write_report(dir: &Path, out: Option<&Path>) -> Result<Written, ReportError> {
    if !dir.is_dir() {
        return Err(input_err(dir, "no such folder"));
    }
    let out = out.map_or_else(|| dir.join("report.html"), Path::to_path_buf);
    if dir.join("zoo.json").is_file() {
        write_table_report(dir, TableKind::Zoo, &out)
    } else if dir.join("sweep.json").is_file() {
        write_table_report(dir, TableKind::Sweep, &out)
    } else {
        write_run_report(dir, &out)?;
        Ok(Written::Run(out))
    }
}
