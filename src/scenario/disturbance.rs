//! `[disturbance]`: disturbances of the plant (README: Robustness), reproducible from `seed`.
//!
//! ```toml
//! [disturbance]
//! seed = 7                                        # noise seed, integer ≥ 0; default 0
//! noise = [0.01, 0.01, 0.005, 0.0, 0.0, 0.0, 0.0, 0.0]   # σ per state x y θ vx vy ω w1 w2; default 0
//! [disturbance.push]                              # optional: a lateral velocity impulse
//! time = 2.0                                      # (s), in [0, horizon)
//! lateral = 0.5                                   # Δvy (body frame, + to the left) [m/s]
//! [disturbance.patch]                             # optional: a friction patch
//! x = [-1.0, 1.0]                                 # [x_min, x_max] (m)
//! y = [1.0, 2.0]                                  # [y_min, y_max] (m)
//! scale = 0.5                                     # μ_s and μ_d multiplied by this inside
//! ```
//!
//! The table is optional (no disturbance). Unknown keys are rejected.

use super::Invalid;
use crate::model::{NX, STATE_NAMES};
use crate::sim::disturbance::{Disturbance, Push};
use crate::sim::FrictionPatch;
use serde::Deserialize;

/// `[disturbance.patch]` as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPatch {
    x: Vec<f64>,
    y: Vec<f64>,
    scale: f64,
}

/// `[disturbance]` as written (before validation).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawDisturbance {
    #[serde(default)]
    seed: i64,
    #[serde(default)]
    noise: Option<Vec<f64>>,
    #[serde(default)]
    push: Option<Push>,
    #[serde(default)]
    patch: Option<RawPatch>,
}

fn pair(key: &str, v: &[f64]) -> Result<[f64; 2], Invalid> {
    if v.len() != 2 {
        return Err(Invalid::new(key, v, "must be two numbers [min, max]"));
    }
    Ok([v[0], v[1]])
}

impl RawDisturbance {
    /// Checks every value; `horizon` is the task's `T`.
    pub fn validate(&self, horizon: f64) -> Result<Disturbance, Invalid> {
        if self.seed < 0 {
            return Err(Invalid::new(
                "disturbance.seed",
                self.seed,
                "must be an integer ≥ 0",
            ));
        }
        let mut noise = [0.0; NX];
        if let Some(v) = &self.noise {
            if v.len() != NX {
                return Err(Invalid::new(
                    "disturbance.noise",
                    v,
                    format!("must have {NX} components ({})", STATE_NAMES.join(" ")),
                ));
            }
            noise.copy_from_slice(v);
        }
        let patch = match &self.patch {
            Some(p) => Some(FrictionPatch {
                x: pair("disturbance.patch.x", &p.x)?,
                y: pair("disturbance.patch.y", &p.y)?,
                scale: p.scale,
            }),
            None => None,
        };
        let d = Disturbance {
            seed: self.seed as u64,
            noise,
            push: self.push,
            patch,
        };
        d.validate(horizon).map_err(|e| Invalid {
            key: format!("disturbance.{}", e.field),
            value: e.value,
            reason: e.reason,
        })?;
        Ok(d)
    }
}
