//! Disturbances of the closed loop, applied to the plant only (the controller's model never knows):
//!
//! * **measurement noise**: the state fed to the controller at each step is the plant's state plus
//!   independent Gaussian noise, `σ_i` per state component ([`Disturbance::noise`]);
//! * **a lateral push**: at a given time the body's lateral velocity `vy` (body frame, positive to
//!   the robot's left) jumps by a given amount ([`Push`]); the input phase that contains the push
//!   time is split there, so the push lands exactly on time, and the plant reselects its modes
//!   (a rolling wheel starts to slide);
//! * **a friction patch**: `μ_s` and `μ_d` scaled inside a rectangle of the plane
//!   ([`FrictionPatch`], handled exactly by the plant as a boundary witness).
//!
//! Everything random is drawn from [`Rng`], seeded by [`Disturbance::seed`], so a
//! run is reproducible bit for bit from its seed.

use super::rng::Rng;
use super::{FrictionPatch, Phase, Plant, SimError};
use crate::model::NX;
use serde::{Deserialize, Serialize};

/// A lateral push: a jump of the body's lateral velocity at a given time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Push {
    /// When (s), in `[0, T)`.
    pub time: f64,
    /// Change of `vy` (body frame, positive to the robot's left) [m/s].
    pub lateral: f64,
}

/// The disturbances of one run (the `[disturbance]` table of a scenario). Default: none.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Disturbance {
    /// Seed of the noise ([`Rng::new`](super::rng::Rng::new)).
    pub seed: u64,
    /// Standard deviation of the measurement noise per state `[x, y, θ, vx, vy, ω, w1, w2]` (in the
    /// state's units); all zero: no noise.
    pub noise: [f64; NX],
    /// A lateral push, if any.
    pub push: Option<Push>,
    /// A friction patch, if any.
    pub patch: Option<FrictionPatch>,
}

/// Why a disturbance is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("disturbance `{field}` = {value}: {reason}")]
pub struct DisturbanceError {
    /// Dotted field, e.g. `push.time`.
    pub field: String,
    /// The value, formatted.
    pub value: String,
    /// Why it was rejected.
    pub reason: String,
}

impl Disturbance {
    /// No disturbance at all.
    pub fn none() -> Self {
        Self::default()
    }

    /// Whether the state fed to the controller is noisy.
    pub fn has_noise(&self) -> bool {
        self.noise.iter().any(|s| *s != 0.0)
    }

    /// Checks every value; `horizon` is the run's `T` (the push must come before it).
    pub fn validate(&self, horizon: f64) -> Result<(), DisturbanceError> {
        let err = |field: String, value: String, reason: &str| DisturbanceError {
            field,
            value,
            reason: reason.to_owned(),
        };
        for (i, s) in self.noise.iter().enumerate() {
            if !(s.is_finite() && *s >= 0.0) {
                return Err(err(
                    format!("noise[{i}] ({})", crate::model::STATE_NAMES[i]),
                    format!("{s}"),
                    "must be a finite number ≥ 0",
                ));
            }
        }
        if let Some(p) = &self.push {
            if !(p.time.is_finite() && p.time >= 0.0 && p.time < horizon) {
                return Err(err(
                    "push.time".into(),
                    format!("{}", p.time),
                    "must be in [0, horizon)",
                ));
            }
            if !p.lateral.is_finite() {
                return Err(err(
                    "push.lateral".into(),
                    format!("{}", p.lateral),
                    "must be a finite number",
                ));
            }
        }
        if let Some(p) = &self.patch {
            for (field, [lo, hi]) in [("patch.x", p.x), ("patch.y", p.y)] {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(err(
                        field.into(),
                        format!("[{lo}, {hi}]"),
                        "must be two finite numbers [min, max] with min < max",
                    ));
                }
            }
            if !(p.scale.is_finite() && p.scale > 0.0) {
                return Err(err(
                    "patch.scale".into(),
                    format!("{}", p.scale),
                    "must be a positive finite number",
                ));
            }
        }
        Ok(())
    }
}

/// What the disturbances did in one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct DisturbanceLog {
    /// Time the push was applied (s) (`None`: no push, or the run ended first).
    pub push_applied_at: Option<f64>,
    /// Noisy measurements fed to the controller.
    pub noisy_measurements: usize,
}

/// The disturbances of a running loop: the noise generator and whether the push has happened.
#[derive(Debug, Clone)]
pub(crate) struct Disturber {
    config: Disturbance,
    rng: Rng,
    log: DisturbanceLog,
}

impl Disturber {
    /// The disturbances of `config`; installs its friction patch on `plant`.
    pub(crate) fn new(config: &Disturbance, plant: &mut Plant) -> Result<Self, SimError> {
        if config.patch.is_some() {
            plant.set_friction_patch(config.patch)?;
        }
        Ok(Self {
            config: config.clone(),
            rng: Rng::new(config.seed),
            log: DisturbanceLog::default(),
        })
    }

    /// The state the controller sees: `z` plus noise (`z` itself without noise; no draws then).
    pub(crate) fn measure(&mut self, z: &[f64; NX]) -> [f64; NX] {
        if !self.config.has_noise() {
            return *z;
        }
        self.log.noisy_measurements += 1;
        let mut out = *z;
        for (o, s) in out.iter_mut().zip(self.config.noise) {
            // Always draw, so that the stream does not depend on which σ are zero.
            let n = self.rng.normal();
            *o += s * n;
        }
        out
    }

    /// Applies `phase` to the plant, with the push at its time if it falls inside the phase
    /// (the phase is split there).
    pub(crate) fn advance(&mut self, plant: &mut Plant, phase: &Phase) -> Result<(), SimError> {
        let Some(push) = self
            .config
            .push
            .filter(|_| self.log.push_applied_at.is_none())
        else {
            return plant.advance(phase);
        };
        let t = plant.time();
        let before = push.time - t;
        if before < 0.0 || before >= phase.duration {
            // Not in this phase (a push at exactly the phase end is applied with the next phase).
            if before <= 0.0 {
                self.push(plant, push)?;
            }
            return plant.advance(phase);
        }
        if before > 0.0 {
            plant.advance(&Phase {
                duration: before,
                ..*phase
            })?;
        }
        self.push(plant, push)?;
        plant.advance(&Phase {
            duration: phase.duration - before,
            ..*phase
        })
    }

    fn push(&mut self, plant: &mut Plant, push: Push) -> Result<(), SimError> {
        plant.apply_velocity_change([0.0, push.lateral, 0.0, 0.0, 0.0])?;
        self.log.push_applied_at = Some(plant.time());
        Ok(())
    }

    /// What happened.
    pub(crate) fn log(&self) -> &DisturbanceLog {
        &self.log
    }
}
