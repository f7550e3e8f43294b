//! The multi-start's cost: `multistart8/task1`, `multistart8/task2`, the first 8 starts of
//! [`crate::mpc::multistart`] on the current rayon pool (one thread per core), against the single
//! cold solve of `cold/task1`, `cold/task2` (issue target: at most 4 times its wall time on 2
//! cores). Each run builds its planners (one per start) inside the timing, as a `solve --starts 8`
//! does; the iterations are those of all starts.

use super::{time_repeated, BenchError, CaseResult, Timing};
use crate::mpc::multistart::{self, MultiStartError, MultiStartSettings};
use crate::mpc::PlannerSettings;
use crate::ocp::OcpConfig;

/// Starts of the benchmark row.
pub const STARTS: usize = 8;

/// The multi-start of `cfg` with [`STARTS`] starts, timed over `repeat` runs.
pub fn multistart_row(name: &str, cfg: OcpConfig, repeat: usize) -> Result<CaseResult, BenchError> {
    let settings = PlannerSettings::default();
    let multi = MultiStartSettings {
        starts: STARTS,
        ..MultiStartSettings::default()
    };
    let mut last = None;
    let mut error = None;
    let ms = time_repeated(repeat, || match multistart::solve(cfg, &settings, &multi) {
        Ok(m) => last = Some(m),
        Err(e) => error = Some(e),
    });
    match error {
        Some(MultiStartError::Plan(e)) => return Err(e.into()),
        Some(e @ (MultiStartError::Settings { .. } | MultiStartError::AlphaBounds(_))) => {
            return Err(BenchError::Scenario(e.to_string()))
        }
        None => {}
    }
    let m = last.expect("at least the warm-up run");
    super::converged(name, &m.plan)?;
    Ok(CaseResult {
        case: name.to_owned(),
        iterations: Some(m.candidates.iter().map(|c| c.iterations).sum()),
        ms: Timing::of(&ms),
        objective: Some(m.plan.objective),
    })
}
