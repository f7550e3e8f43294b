//! `[solver]`: how the scenario's open-loop problem is solved (`slipmpc solve`, `slipmpc best`, and
//! the closed loop's first plan when `[mpc] multistart_step0` is set).
//!
//! ```toml
//! [solver]
//! starts = 32              # K cold starts, the best converged plan kept (default 32; 1: the paper's)
//! starts_budget_ms = 2000  # wall-clock budget of the starts after the first (default none)
//! seed = 0                 # seed of the perturbed starts (default 0)
//! ```
//!
//! See [`crate::mpc::multistart`] for the starts, the budget and the choice of the plan.
//!
//! **Default `starts = 32`.** Measured with `slipmpc best --starts 32` over the 95 shipped
//! problems (`docs/best-known.csv`): the best of 32 starts is more than 1 % below the paper's
//! single start in 30 of them (task 2: 53.37 against 99.27; the paper's robot on ice, point task:
//! 8.45 against 27.90; compare's task 1 at N = 6: 942.4 against 1306.1; the Waffle's offset ice
//! figure-eight: 932 against 8100) and never above it. The paper's two scenario files pin
//! `starts = 1` (their pinned numbers are the paper scheme's). A solve then costs up to `K/cores`
//! times a single start, more where the alternative starts need more iterations (task 1 on 2
//! shared cores: 3.8 s for 32 starts against 6 ms for one).

use super::input::Invalid;
use crate::mpc::multistart::MultiStartSettings;
use serde::{Deserialize, Serialize};
use std::time::Duration;

/// The default number of starts (module docs).
pub const DEFAULT_STARTS: usize = 32;

/// `[solver]`: every key optional (module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverTable {
    /// Number of cold starts `K ≥ 1` (default 32, module docs; 1 is the paper's single start, bit
    /// for bit).
    pub starts: usize,
    /// Wall-clock budget (ms) of the starts after the first (default none; positive). The first
    /// start (the paper's) is never cut.
    pub starts_budget_ms: Option<f64>,
    /// Seed of the perturbed starts (default 0).
    pub seed: u64,
}

impl Default for SolverTable {
    fn default() -> Self {
        Self {
            starts: DEFAULT_STARTS,
            starts_budget_ms: None,
            seed: 0,
        }
    }
}

impl SolverTable {
    /// Checks the keys' ranges.
    pub fn validate(&self) -> Result<(), Invalid> {
        if self.starts == 0 {
            return Err(Invalid::new(
                "solver.starts",
                self.starts,
                "at least one start is needed",
            ));
        }
        if let Some(ms) = self.starts_budget_ms {
            if !(ms.is_finite() && ms > 0.0) {
                return Err(Invalid::new(
                    "solver.starts_budget_ms",
                    ms,
                    "must be a positive number of milliseconds (leave it out for none)",
                ));
            }
        }
        Ok(())
    }

    /// The multi-start settings of this table.
    pub fn multistart(&self) -> MultiStartSettings {
        MultiStartSettings {
            starts: self.starts,
            budget: self
                .starts_budget_ms
                .map(|ms| Duration::from_secs_f64(ms * 1e-3)),
            seed: self.seed,
        }
    }
}
