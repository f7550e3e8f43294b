//! `slipmpc solve`: the open-loop embedded OCP from the scenario's initial state by the paper's
//! scheme (zero guess, penalty stages, hard stage), written to `solution.json` and `solution.csv`.
//!
//! With `[solver] starts = K > 1` (or `solve --starts K`) the problem is solved from `K` diverse
//! starts in parallel and the best converged plan is kept ([`crate::mpc::multistart`]);
//! `solution.json` then lists every start's outcome and names the winner.

use super::{ocp_config, planner_settings, JobError};
use crate::model::{Field, NX, STATE_NAMES};
use crate::mpc::multistart::{self, Candidate};
use crate::mpc::{Plan, Planner};
use crate::ocp::CostTerms;
use crate::report::{create_output_dir, write_csv, write_json};
use crate::scenario::Scenario;
use crate::solver::{Observer, StageLabel};
use serde::Serialize;
use std::path::Path;

/// One stage of the scheme in `solution.json`.
#[derive(Debug, Clone, Serialize)]
pub struct StageSummary {
    /// The penalty weight, or `"hard"`.
    pub c4: serde_json::Value,
    /// Solver iterations of the stage.
    pub iterations: usize,
    /// The stage's solver status.
    pub status: &'static str,
    /// Wall time of the stage (ms).
    pub ms: f64,
}

/// The contents of `solution.json`.
#[derive(Debug, Clone, Serialize)]
pub struct SolutionSummary {
    /// Scenario name.
    pub scenario: String,
    /// Status of the hard stage (the solve's outcome).
    pub status: &'static str,
    /// `J` without the penalty term.
    pub objective: f64,
    /// The terms of `J`.
    pub terms: Terms,
    /// Largest collocation defect of the solution (SI rate units).
    pub max_defect: f64,
    /// `|z_N − z_f|` of the plan over the non-free components.
    pub final_error: f64,
    /// Solver iterations over all stages.
    pub iterations: usize,
    /// The stages of the scheme, in order.
    pub stages: Vec<StageSummary>,
    /// Wall time of the whole scheme (ms; the winning start's under multi-start).
    pub total_ms: f64,
    /// The multi-start's outcome (`None` for the paper's single start).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub multistart: Option<MultiStartSummary>,
}

/// The multi-start part of `solution.json`.
#[derive(Debug, Clone, Serialize)]
pub struct MultiStartSummary {
    /// The winning start's name.
    pub winner: String,
    /// Every start's outcome, in start order.
    pub candidates: Vec<Candidate>,
    /// Whether the budget cut or skipped a start (the result may then depend on timing).
    pub budget_hit: bool,
    /// Wall time of all starts (ms).
    pub wall_ms: f64,
}

/// The cost terms of Eq. 25.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Terms {
    /// `c0 |z_N − z_f|²` (weighted per component).
    pub terminal: f64,
    /// `∫ α (c1 u1² + c2 u2²) dt`.
    pub motor: f64,
    /// `c3 ∫ slip dt`.
    pub slip: f64,
}

impl From<CostTerms> for Terms {
    fn from(t: CostTerms) -> Self {
        Self {
            terminal: t.terminal,
            motor: t.motor,
            slip: t.slip,
        }
    }
}

/// Summary of a plan, as in `solution.json`.
pub fn summarize(scenario: &Scenario, plan: &Plan) -> SolutionSummary {
    SolutionSummary {
        scenario: scenario.name.clone(),
        status: plan.status().name(),
        objective: plan.objective,
        terms: plan.terms.into(),
        max_defect: plan.max_defect,
        final_error: plan.final_error,
        iterations: plan.result.iterations,
        stages: plan
            .result
            .stages
            .iter()
            .map(|s| StageSummary {
                c4: match s.label {
                    StageLabel::Penalty(c4) => serde_json::json!(c4),
                    StageLabel::Hard => serde_json::json!("hard"),
                },
                iterations: s.info.iterations,
                status: s.info.status.name(),
                ms: s.info.time.as_secs_f64() * 1e3,
            })
            .collect(),
        total_ms: plan.result.time.as_secs_f64() * 1e3,
        multistart: None,
    }
}

/// The scenario's plan by its `[solver]` settings: the paper's cold scheme (with the planner's
/// rescues) for one start, else the multi-start; the planner holds the plan's problem.
pub fn plan(
    scenario: &Scenario,
    observer: &mut dyn Observer,
) -> Result<(Planner, Plan, Option<MultiStartSummary>), JobError> {
    let config = ocp_config(scenario);
    let settings = planner_settings(scenario);
    let mut planner = Planner::new(config, &settings)?;
    let multi = scenario.solver.multistart();
    if multi.starts <= 1 {
        let plan = planner.solve_cold(&settings, observer)?;
        return Ok((planner, plan, None));
    }
    let result = multistart::solve(config, &settings, &multi)?;
    let summary = MultiStartSummary {
        winner: result.candidates[result.winner].name.clone(),
        candidates: result.candidates,
        budget_hit: result.budget_hit,
        wall_ms: result.ms,
    };
    Ok((planner, result.plan, Some(summary)))
}

/// Solves the scenario's open-loop problem and writes `solution.json` and `solution.csv` under `out`.
pub fn solve(
    scenario: &Scenario,
    out: &Path,
    observer: &mut dyn Observer,
) -> Result<SolutionSummary, JobError> {
    let config = ocp_config(scenario);
    let (planner, plan, multi) = plan(scenario, observer)?;
    let mut summary = summarize(scenario, &plan);
    summary.multistart = multi;
    create_output_dir(out)?;
    // Per node: t and the state; per interval (on the row of its first node): α, u1, u2 and the
    // embedded torques at the interval's midpoint.
    let (nodes, controls) = planner.transcription().unpack(&plan.x);
    let h = config.step();
    let mut header: Vec<&str> = vec!["t"];
    header.extend(STATE_NAMES);
    header.extend(["alpha", "u1", "u2", "torque1", "torque2"]);
    let field = Field::of(&config.params);
    let rows = (0..nodes.len()).map(|j| {
        let mut row: Vec<String> = vec![format!("{}", j as f64 * h)];
        row.extend(nodes[j].iter().map(|v| format!("{v}")));
        if let Some(c) = controls.get(j) {
            let mid: [f64; NX] = std::array::from_fn(|i| 0.5 * (nodes[j][i] + nodes[j + 1][i]));
            let [t1, t2] = field.torques(&mid, c);
            row.extend([c[0], c[1], c[2], t1, t2].iter().map(|v| format!("{v}")));
        } else {
            row.extend(std::iter::repeat_n(String::new(), 5));
        }
        row
    });
    write_csv(&out.join("solution.csv"), &header, rows)?;
    write_json(&out.join("solution.json"), &summary)?;
    Ok(summary)
}
