//! The online friction estimator (issue 8) on data of the exact plant.

use slipmpc::model::{Mode, Params, NX};
use slipmpc::mpc::friction::{
    EstimatorSettings, FrictionEstimate, FrictionEstimator, IntervalObservation, Skip,
};
use slipmpc::sim::{Phase, Plant, Sample, Settings};

const H: f64 = 0.1;

/// The "real" ground of issue 8: 20 % below the model.
fn plant_params() -> Params {
    Params {
        mu_dynamic: 0.48,
        mu_static: 0.56,
        ..Params::default()
    }
}

/// Seeded Gaussian noise: xorshift64* and Box–Muller.
struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    fn new(seed: u64) -> Self {
        Self {
            state: seed.max(1),
            spare: None,
        }
    }

    fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        let x = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn gauss(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let a = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }

    /// Adds noise of standard deviation `sigma` to the velocities `[vx, vy, ω, w1, w2]`.
    fn measure(&mut self, z: &[f64; NX], sigma: f64) -> [f64; NX] {
        let mut m = *z;
        if sigma > 0.0 {
            for v in &mut m[3..] {
                *v += sigma * self.gauss();
            }
        }
        m
    }
}

/// How the loop passes its data to the estimator.
#[derive(Clone, Copy)]
struct Feed {
    /// Measurement noise on the velocities.
    sigma: f64,
    /// Pass the plant's samples (with the same noise) as intermediate states.
    samples: bool,
    /// Pass the plant's reported modes.
    modes: bool,
}

/// Runs the plant over `intervals` (each a list of phases of total length `H`) and feeds the
/// estimator after every interval, as the MPC loop would.
fn run(
    z0: [f64; NX],
    intervals: &[Vec<Phase>],
    feed: Feed,
    seed: u64,
) -> (FrictionEstimator, Vec<bool>) {
    let settings = EstimatorSettings {
        velocity_noise: feed.sigma,
        ..EstimatorSettings::default()
    };
    let mut est = FrictionEstimator::new(&Params::default(), settings).unwrap();
    let mut plant = Plant::new(plant_params(), z0, Settings::default()).unwrap();
    let mut noise = Noise::new(seed);
    let mut measured = noise.measure(&plant.state(), feed.sigma);
    let mut used = Vec::new();
    for phases in intervals {
        let t0 = plant.time();
        let modes0 = plant.modes();
        let n0 = plant.samples().len();
        plant.run(phases).unwrap();
        let end = noise.measure(&plant.state(), feed.sigma);
        let samples: Vec<Sample> = plant.samples()[n0..]
            .iter()
            .map(|s| Sample {
                z: noise.measure(&s.z, feed.sigma),
                ..*s
            })
            .collect();
        let obs = IntervalObservation {
            start: measured,
            end,
            phases,
            modes_start: feed.modes.then_some(modes0),
            modes_end: feed.modes.then_some(plant.modes()),
            t_start: t0,
            samples: if feed.samples { &samples } else { &[] },
        };
        let rep = est.observe(&obs);
        used.push(rep.dynamic.is_some());
        measured = end;
    }
    (est, used)
}

/// Wheels spinning forward at 3 rad/s, body at rest; large positive torques keep both wheels sliding
/// (both slip speeds grow), with torques varied from interval to interval.
fn sliding_ss(n: usize) -> ([f64; NX], Vec<Vec<Phase>>) {
    let z0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 3.0];
    let intervals = (0..n)
        .map(|k| {
            let a = 24.0 + 6.0 * ((k as f64) * 0.7).sin().abs();
            let b = 24.0 + 6.0 * ((k as f64) * 1.3).cos().abs();
            vec![Phase::motor(H, [a, b])]
        })
        .collect();
    (z0, intervals)
}

/// A 2-D slip: lateral velocity and yaw rate, opposite wheel spins and torques (both wheels slide with
/// turning slip directions).
fn sliding_2d(n: usize) -> ([f64; NX], Vec<Vec<Phase>>) {
    let z0 = [0.0, 0.0, 0.0, 0.5, 1.5, 0.3, 4.0, -4.0];
    let intervals = (0..n)
        .map(|k| {
            let a = 30.0 - 4.0 * ((k as f64) * 0.9).sin().abs();
            vec![Phase::motor(H, [a, -a])]
        })
        .collect();
    (z0, intervals)
}

/// PWM intervals with the brake: motor for 60 % of the interval, brake for the rest.
fn sliding_pwm(n: usize) -> ([f64; NX], Vec<Vec<Phase>>) {
    let z0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 6.0, 5.0];
    let intervals = (0..n)
        .map(|k| {
            let on = if k % 2 == 0 { 0.8 } else { 0.9 } * H;
            vec![Phase::motor(on, [30.0, 30.0]), Phase::brake(H - on)]
        })
        .collect();
    (z0, intervals)
}

/// Wheel 1 rolls (from rest), wheel 2 spins and slides (mode RS for the first 14 intervals).
fn sliding_rs(n: usize) -> ([f64; NX], Vec<Vec<Phase>>) {
    let z0 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0];
    let intervals = (0..n)
        .map(|k| vec![Phase::motor(H, [2.0 - 0.5 * (k % 3) as f64, 30.0])])
        .collect();
    (z0, intervals)
}

fn rel_err(e: &FrictionEstimate) -> f64 {
    (e.mu_dynamic - 0.48).abs() / 0.48
}

const EXACT: Feed = Feed {
    sigma: 0.0,
    samples: false,
    modes: false,
};

#[test]
fn exact_data_recovers_mu_dynamic_in_every_sliding_regime() {
    for (name, (z0, iv)) in [
        ("ss", sliding_ss(12)),
        ("2d", sliding_2d(12)),
        ("pwm", sliding_pwm(12)),
        ("rs", sliding_rs(12)),
    ] {
        for feed in [
            EXACT,
            Feed {
                samples: true,
                ..EXACT
            },
            Feed {
                modes: true,
                ..EXACT
            },
        ] {
            let (est, used) = run(z0, &iv, feed, 1);
            let e = est.estimate();
            eprintln!(
                "{name} samples={} modes={}: mu_d = {:.6} ± {:.2e} ({} intervals, rel err {:.2e})",
                feed.samples,
                feed.modes,
                e.mu_dynamic,
                e.mu_dynamic_std,
                e.samples,
                rel_err(&e)
            );
            assert!(used.iter().filter(|u| **u).count() >= 6, "{name}: {used:?}");
            assert!(rel_err(&e) < 0.02, "{name}: {e:?}");
            // The reported uncertainty covers the error.
            assert!(
                (e.mu_dynamic - 0.48).abs() <= 4.0 * e.mu_dynamic_std + 1e-9,
                "{name}: {e:?}"
            );
        }
    }
    // The 1-D cases (SS straight, PWM) are exact up to the plant's tolerances.
    let (z0, iv) = sliding_ss(12);
    assert!(rel_err(&run(z0, &iv, EXACT, 1).0.estimate()) < 1e-6);
    let (z0, iv) = sliding_pwm(12);
    assert!(rel_err(&run(z0, &iv, EXACT, 1).0.estimate()) < 1e-6);
}

#[test]
fn noisy_data_recovers_mu_dynamic_within_two_percent() {
    for sigma in [1e-3, 3e-3, 1e-2] {
        for (name, (z0, iv)) in [
            ("ss", sliding_ss(30)),
            ("2d", sliding_2d(30)),
            ("pwm", sliding_pwm(30)),
            ("rs", sliding_rs(14)),
        ] {
            for samples in [false, true] {
                let mut worst = 0.0f64;
                let mut covered = 0;
                let seeds = 10;
                for seed in 1..=seeds {
                    let feed = Feed {
                        sigma,
                        samples,
                        modes: true,
                    };
                    let (est, _) = run(z0, &iv, feed, seed);
                    let e = est.estimate();
                    worst = worst.max(rel_err(&e));
                    if (e.mu_dynamic - 0.48).abs() <= 3.0 * e.mu_dynamic_std {
                        covered += 1;
                    }
                }
                eprintln!("{name} sigma={sigma:e} samples={samples}: worst rel err {worst:.2e}, 3σ coverage {covered}/{seeds}");
                assert!(worst < 0.02, "{name} σ={sigma}: {worst}");
                assert!(covered >= 8, "{name} σ={sigma}: coverage {covered}/{seeds}");
            }
        }
    }
}

#[test]
fn noisy_data_without_reported_modes() {
    let (z0, iv) = sliding_ss(30);
    for seed in 1..=5 {
        let (est, used) = run(
            z0,
            &iv,
            Feed {
                sigma: 1e-2,
                samples: false,
                modes: false,
            },
            seed,
        );
        let e = est.estimate();
        assert!(used.iter().all(|u| *u), "{used:?}");
        assert!(rel_err(&e) < 0.02, "{e:?}");
    }
}

/// From rest, both wheels rolling under growing equal torques; the hold force is `u/5` per wheel, so
/// the wheels slip once `u > 5 μ_s N = 27.44`.
fn torque_ramp() -> ([f64; NX], Vec<Vec<Phase>>) {
    let z0 = [0.0; NX];
    let mut iv: Vec<Vec<Phase>> = (0..8)
        .map(|k| vec![Phase::motor(H, [20.0 + k as f64, 20.0 + k as f64])])
        .collect();
    iv.push(vec![Phase::motor(H, [28.0, 28.0])]);
    (z0, iv)
}

#[test]
fn static_bounds_bracket_the_true_mu_static() {
    for feed in [
        EXACT,
        Feed {
            sigma: 3e-3,
            samples: false,
            modes: false,
        },
        Feed {
            sigma: 3e-3,
            samples: true,
            modes: true,
        },
    ] {
        let (z0, iv) = torque_ramp();
        let (est, _) = run(z0, &iv, feed, 7);
        let e = est.estimate();
        eprintln!(
            "sigma={}: mu_s in [{:.4}, {:.4}]",
            feed.sigma, e.mu_static_low, e.mu_static_high
        );
        assert!(e.mu_static_low <= 0.56 && 0.56 <= e.mu_static_high, "{e:?}");
        // Tight: the last rolling torque 27 and the slipping torque 28 give 27/49 and 28/49.
        assert!(e.mu_static_low > 0.54 && e.mu_static_high < 0.58, "{e:?}");
        // No sliding interval: μ_d stays at the prior, μ_s inside the bounds.
        assert_eq!(e.samples, 0);
        let prior = Params::default();
        let mp = est.model_params(&prior);
        assert_eq!(mp.mu_dynamic, prior.mu_dynamic.min(mp.mu_static));
        assert!(mp.mu_static >= e.mu_static_low && mp.mu_static <= e.mu_static_high);
        assert!(mp.validate().is_ok());
    }
}

#[test]
fn rolling_only_keeps_the_prior_mu_dynamic() {
    let z0 = [0.0; NX];
    let iv: Vec<Vec<Phase>> = (0..10)
        .map(|k| vec![Phase::motor(H, [5.0, 3.0 + 0.2 * k as f64])])
        .collect();
    let (est, used) = run(
        z0,
        &iv,
        Feed {
            sigma: 1e-3,
            samples: true,
            modes: true,
        },
        3,
    );
    assert!(used.iter().all(|u| !u));
    let e = est.estimate();
    assert_eq!(e.samples, 0);
    assert_eq!(e.mu_dynamic, Params::default().mu_dynamic);
    assert!(e.mu_dynamic_std.is_infinite());
    assert!(e.mu_static_low > 0.0 && e.mu_static_low < 0.56 && e.mu_static_high.is_infinite());
    let prior = Params::default();
    // Bounds below the prior μ_s: the prior is unchanged.
    assert_eq!(est.model_params(&prior), prior);
}

#[test]
fn model_params_after_sliding() {
    let (z0, iv) = sliding_ss(10);
    let (est, _) = run(z0, &iv, EXACT, 1);
    let prior = Params::default();
    let mp = est.model_params(&prior);
    assert!((mp.mu_dynamic - 0.48).abs() < 1e-6);
    // No μ_s information beyond μ_s ≥ μ_d: the prior's μ_s is kept.
    assert_eq!(mp.mu_static, prior.mu_static);
    assert_eq!(
        Params {
            mu_dynamic: prior.mu_dynamic,
            ..mp
        },
        prior
    );
    // Without data the prior comes back unchanged.
    let fresh = FrictionEstimator::new(&prior, EstimatorSettings::default()).unwrap();
    assert_eq!(fresh.model_params(&prior), prior);
}

/// Synthetic exact data: states built from the integrated equations with a known μ_d (mode SS,
/// 1-D slip, constant torques), no plant involved.
#[test]
fn regression_on_synthetic_exact_data() {
    let p = Params::default();
    let mu = 0.37;
    let mut est = FrictionEstimator::new(&p, EstimatorSettings::default()).unwrap();
    let (m, iw, r, n) = (
        p.total_mass(),
        p.wheel_inertia,
        p.wheel_radius,
        p.normal_load(),
    );
    // Straight motion: vx, w1 = w2 = w; slip vx + r w > 0 throughout, F = −μ N on each wheel.
    let mut z = [0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 2.0, 2.0];
    for k in 0..5 {
        let u = 25.0 + k as f64;
        let mut z1 = z;
        z1[3] += H * 2.0 * (-mu * n) / m;
        z1[6] += H * (u - r * mu * n) / iw;
        z1[7] = z1[6];
        z1[0] += H * 0.5 * (z[3] + z1[3]);
        let phases = [Phase::motor(H, [u, u])];
        let rep = est.observe(&IntervalObservation::new(z, z1, &phases));
        let (local, _) = rep.dynamic.expect("a sliding interval");
        assert!((local - mu).abs() < 1e-12, "{local}");
        z = z1;
    }
    let e = est.estimate();
    assert_eq!(e.samples, 5);
    assert!((e.mu_dynamic - mu).abs() < 1e-12);
    assert!(e.mu_dynamic_std < 1e-10);
    assert!(e.mu_static_low >= mu && e.mu_static_high.is_infinite());
}

#[test]
fn degenerate_observations_are_ignored() {
    let p = Params::default();
    let mut est = FrictionEstimator::new(&p, EstimatorSettings::default()).unwrap();
    let z = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0, 3.0];
    let mut bad = z;
    bad[6] = f64::NAN;
    let ok = [Phase::motor(H, [30.0, 30.0])];
    let cases: [(&[f64; NX], &[Phase]); 5] = [
        (&bad, &ok),
        (&z, &[]),
        (&z, &[Phase::motor(0.0, [1.0, 1.0])]),
        (&z, &[Phase::motor(f64::NAN, [1.0, 1.0])]),
        (&z, &[Phase::motor(H, [f64::INFINITY, 1.0])]),
    ];
    for (zz, ph) in cases {
        let rep = est.observe(&IntervalObservation::new(*zz, z, ph));
        assert_eq!(rep.skipped, Some(Skip::Invalid));
        let rep = est.observe(&IntervalObservation::new(z, *zz, ph));
        assert!(rep.dynamic.is_none());
    }
    // Identical start and end (no deceleration) of sliding wheels under zero torque: a local estimate
    // μ_d = 0, rejected as implausible.
    let rep = est.observe(&IntervalObservation::new(
        z,
        z,
        &[Phase::motor(H, [0.0, 0.0])],
    ));
    assert_eq!(rep.skipped, Some(Skip::Implausible));
    let e = est.estimate();
    assert_eq!(e.samples, 0);
    assert_eq!(e.mu_dynamic, p.mu_dynamic);
    // Reported modes that contradict the measured slip: no regression.
    let mut z1 = z;
    z1[6] = 3.1;
    z1[7] = 3.1;
    let obs = IntervalObservation {
        modes_end: Some([Mode::Rolling, Mode::Rolling]),
        ..IntervalObservation::new(z, z1, &ok)
    };
    let mut fresh = FrictionEstimator::new(&p, EstimatorSettings::default()).unwrap();
    assert!(fresh.observe(&obs).dynamic.is_none());
    // Invalid settings are rejected.
    let s = EstimatorSettings {
        forgetting: 1.5,
        ..EstimatorSettings::default()
    };
    assert!(FrictionEstimator::new(&p, s).is_err());
    let s = EstimatorSettings {
        velocity_noise: f64::NAN,
        ..EstimatorSettings::default()
    };
    assert!(FrictionEstimator::new(&p, s).is_err());
}

/// Both wheels roll from rest under constant torques until the hold force leaves the cone in the
/// middle of an interval; afterwards both slide.
#[test]
fn mid_interval_onsets_are_bracketed() {
    for u in [[5.0, 20.0], [0.0, 15.0], [10.0, 25.0]] {
        let iv: Vec<Vec<Phase>> = (0..30).map(|_| vec![Phase::motor(H, u)]).collect();
        let feeds = [
            EXACT,
            Feed {
                samples: true,
                ..EXACT
            },
            Feed {
                sigma: 3e-3,
                samples: false,
                modes: false,
            },
            Feed {
                sigma: 3e-3,
                samples: true,
                modes: true,
            },
        ];
        for feed in feeds {
            let (est, _) = run([0.0; NX], &iv, feed, 5);
            let e = est.estimate();
            eprintln!(
                "u={u:?} samples={} sigma={}: mu_s in [{:.4}, {:.4}], mu_d {:.5}",
                feed.samples, feed.sigma, e.mu_static_low, e.mu_static_high, e.mu_dynamic
            );
            assert!(
                e.mu_static_low <= 0.56 && 0.56 <= e.mu_static_high,
                "{u:?}: {e:?}"
            );
            assert!(
                e.mu_static_high < 0.65 && e.mu_static_low > 0.5,
                "{u:?}: {e:?}"
            );
            if feed.samples && feed.sigma == 0.0 {
                // The plant records a sample at the onset: the bracket is tight.
                assert!(
                    e.mu_static_high - 0.56 < 5e-3 && 0.56 - e.mu_static_low < 0.03,
                    "{u:?}: {e:?}"
                );
            }
        }
    }
}
