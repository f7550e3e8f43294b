//! How well a run tracked its reference, and when a tracking task counts as a success.
//!
//! **Errors.** Each plant sample at time `t` is compared with the reference pose at the same `t`
//! ([`Reference::at`]): the cross-track error `e = −sin θ_r (x − x_r) + cos θ_r (y − y_r)`
//! ([`lateral_error`]), the heading error wrapped to `(−π, π]` ([`heading_error`]). The RMS values
//! and the in-band share are time-weighted by the trapezoid rule between samples (the indicator
//! `|e| ≤ band` averaged at both ends of a sample interval), so uneven sampling (extra rows at
//! events and phase starts) does not bias them.
//!
//! **Success.** A tracking task has no terminal target, so `|z(T) − z_f| ≤ tolerance` means nothing
//! there. A tracking run succeeds iff
//!
//! * the robot was within the band (`|e| ≤ [task] band`) for at least `[task] min_in_band` of the
//!   run's time (default 0.9: the share the tracking targets ask for), and
//! * no step applied the fallback plan (a run that only stayed near the path because it replayed
//!   old plans is not a controller that tracks).
//!
//! The final position error `|p(T) − p_r(T)|` is reported beside it (as the run's `final_error`,
//! with the band as its tolerance) but is not part of the criterion: one sample says little about a
//! run that is judged over its whole length.

use super::reference::{heading_error, lateral_error, Reference};
use crate::model::Mode;
use crate::sim::Sample;

/// Errors of a run against its reference (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingErrors {
    /// RMS cross-track error (m).
    pub rms_lateral: f64,
    /// Largest `|cross-track error|` (m).
    pub max_lateral: f64,
    /// RMS heading error (rad).
    pub rms_heading: f64,
    /// Share of the time with `|cross-track error| ≤ band`.
    pub in_band_fraction: f64,
    /// Time with at least one wheel sliding (s).
    pub sliding_time: f64,
    /// `|p(T) − p_r(T)|` at the last sample (m).
    pub final_position_error: f64,
}

impl TrackingErrors {
    /// The errors of the samples `samples` (times strictly increasing, at least two) against
    /// `reference`, with the in-band threshold `band` (m).
    pub fn of(samples: &[Sample], reference: &Reference, band: f64) -> Self {
        let err = |s: &Sample| {
            let q = reference.at(s.t);
            (lateral_error(s.z[0], s.z[1], &q), heading_error(s.z[2], &q))
        };
        let inside = |e: f64| f64::from(u8::from(e.abs() <= band));
        let (mut e2, mut h2, mut within, mut sliding, mut total, mut max) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0_f64);
        for w in samples.windows(2) {
            let dt = w[1].t - w[0].t;
            let ((la, ha), (lb, hb)) = (err(&w[0]), err(&w[1]));
            e2 += 0.5 * dt * (la * la + lb * lb);
            h2 += 0.5 * dt * (ha * ha + hb * hb);
            within += 0.5 * dt * (inside(la) + inside(lb));
            if w[0].modes.contains(&Mode::Sliding) {
                sliding += dt;
            }
            total += dt;
            max = max.max(la.abs()).max(lb.abs());
        }
        let final_position_error = samples.last().map_or(f64::NAN, |s| {
            let q = reference.at(s.t);
            (s.z[0] - q[0]).hypot(s.z[1] - q[1])
        });
        Self {
            rms_lateral: (e2 / total).sqrt(),
            max_lateral: max,
            rms_heading: (h2 / total).sqrt(),
            in_band_fraction: within / total,
            sliding_time: sliding,
            final_position_error,
        }
    }
}

/// The success criterion of a tracking task (module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrackingCriterion {
    /// In-band threshold on the cross-track error (m) (`[task] band`, default 0.05).
    pub band: f64,
    /// Smallest share of the time within the band (`[task] min_in_band`, default 0.9).
    pub min_in_band: f64,
}

impl TrackingCriterion {
    /// Whether a run with these errors and `fallbacks` fallback steps tracked its reference.
    pub fn met(&self, errors: &TrackingErrors, fallbacks: usize) -> bool {
        errors.in_band_fraction >= self.min_in_band && fallbacks == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpc::reference::Shape;

    /// Samples of a robot that runs parallel to a straight reference at lateral offset `off(t)`.
    fn offset_run(reference: &Reference, off: impl Fn(f64) -> f64, n: usize) -> Vec<Sample> {
        (0..=n)
            .map(|k| {
                let t = 10.0 * k as f64 / n as f64;
                let q = reference.at(t);
                let (s, c) = q[2].sin_cos();
                let d = off(t);
                Sample {
                    t,
                    z: [q[0] - s * d, q[1] + c * d, q[2], 0.0, 0.0, 0.0, 0.0, 0.0],
                    modes: [Mode::Rolling; 2],
                    contact_modes: crate::sim::ContactModes::all(2, Mode::Rolling),
                    torque: [0.0; 2],
                    brake_on: false,
                }
            })
            .collect()
    }

    #[test]
    fn errors_of_a_known_offset_are_its_moments() {
        let circle = Shape::Circle {
            radius: 3.0,
            speed: 1.0,
        };
        let reference = Reference::shape(&circle, 12.0).unwrap();
        // A constant offset 0.02: RMS = max = final = 0.02, all in a 0.05 band, none in a 0.01 one.
        let s = offset_run(&reference, |_| 0.02, 2000);
        let e = TrackingErrors::of(&s, &reference, 0.05);
        assert!((e.rms_lateral - 0.02).abs() < 1e-9, "{e:?}");
        assert!((e.max_lateral - 0.02).abs() < 1e-9);
        assert!((e.final_position_error - 0.02).abs() < 1e-9);
        assert_eq!(e.in_band_fraction, 1.0);
        assert_eq!(
            TrackingErrors::of(&s, &reference, 0.01).in_band_fraction,
            0.0
        );
        // A linear offset 0.01 t over [0, 10]: RMS = 0.1/√3, in a 0.05 band half the time.
        let s = offset_run(&reference, |t| 0.01 * t, 2000);
        let e = TrackingErrors::of(&s, &reference, 0.05);
        assert!((e.rms_lateral - 0.1 / 3f64.sqrt()).abs() < 1e-6, "{e:?}");
        assert!((e.in_band_fraction - 0.5).abs() < 1e-3, "{e:?}");
        let c = TrackingCriterion {
            band: 0.05,
            min_in_band: 0.9,
        };
        assert!(!c.met(&e, 0));
        let on_path = TrackingErrors::of(&offset_run(&reference, |_| 0.0, 100), &reference, 0.05);
        assert!(c.met(&on_path, 0));
        assert!(!c.met(&on_path, 1), "a fallback fails the run");
    }
}
