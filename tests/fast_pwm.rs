//! Fast PWM on the plant (MODEL.md §7): the averaged plant against the pulsed one at 20 kHz with
//! a stiff (shorted-winding) brake, over whole intervals, and the energy balance of both.
//!
//! **The tolerance.** In a period `1/f` the drive (torque `u`) is on for `D/f` and the brake
//! (`u_b = −K_b w`) for the rest; the wheel rate of the pulsed plant is the averaged plant's plus
//! a triangle wave of height
//!
//! ```text
//! Δw = |u − u_b| D (1 − D) / (f I_s)
//! ```
//!
//! (its rise during the drive, `(u − ū) D/(f I_s)` with `ū = D u + (1 − D) u_b`). The wave has zero
//! mean, and with the centre-aligned pulses its value at a period boundary is its mean, so the
//! two plants differ at whole intervals only by what the ripple does nonlinearly: a wheel whose
//! grip the brake pulse exceeds slips in that pulse and sticks in the next (friction work the
//! averaged plant does not do), and the brake's saturation. Each such effect is bounded by the
//! ripple itself: the pulsed state stays within one ripple height `Δw` (in robot units, per
//! component, the wheel's rim ripple `r Δw` bounding the body's velocity and its `h`-integral
//! the pose) of the averaged one, and the difference vanishes like `1/f` (first order: the
//! slip of a pulse is proportional to its length). Both are checked, with `Δw` at the largest
//! `|u − u_b|` of the run. The energy balance `ΔKE = W_torque + W_friction` holds for both plants
//! to the integrator's tolerance.

mod common;

use slipmpc::model::{Params, Units, NX};
use slipmpc::sim::{Phase, Plant, PwmIntegration, Settings};

/// A TurtleBot3-Burger-sized robot (scenarios/robots/turtlebot3-burger.toml) with the XL430's
/// shorted-winding gain K_b = 1.4 N m / 5.969 rad/s = 0.2345 N m s: I_s = 3.548e-4 kg m², brake
/// time constant I_s/K_b = 1.5 ms, 15 periods of 20 kHz.
fn burger(mu: f64) -> Params {
    Params {
        mu_static: mu + 0.1,
        mu_dynamic: mu,
        ..common::burger(common::BURGER_SHORTED_GAIN)
    }
}

fn plant(p: Params, z0: [f64; NX], how: PwmIntegration) -> Plant {
    let settings = Settings {
        fast_pwm: how,
        ..Settings::default()
    };
    Plant::new(p, z0, settings).unwrap()
}

/// A case: the floor's μ_d, the start, the drive torques and the duty.
struct Case {
    name: &'static str,
    mu: f64,
    z0: [f64; NX],
    torque: [f64; 2],
    duty: f64,
}

const H: f64 = 0.1;
const INTERVALS: usize = 3;

/// The largest difference per component (robot units) between the averaged and the pulsed plant at
/// the ends of the intervals, the ripple height Δw (robot units) at the largest |u − u_b| met
/// there, and the two plants.
fn compare(c: &Case, f: f64) -> ([f64; NX], f64, Plant, Plant) {
    let p = burger(c.mu);
    let mut a = plant(p, c.z0, PwmIntegration::Averaged);
    let mut b = plant(p, c.z0, PwmIntegration::Pulsed);
    let unit = Units::of(&p).state();
    let mut diff = [0.0f64; NX];
    let mut ripple = 0.0f64;
    for _ in 0..INTERVALS {
        let phase = Phase::fast_pwm(H, c.torque, c.duty, f);
        for z in [a.state(), b.state()] {
            for i in 0..2 {
                let ub = slipmpc::model::brake_torque(&p, z[6 + i]);
                let dw =
                    (c.torque[i] - ub).abs() * c.duty * (1.0 - c.duty) / (f * p.spin_inertia());
                ripple = ripple.max(dw / unit[6]);
            }
        }
        a.advance(&phase).unwrap();
        b.advance(&phase).unwrap();
        let (za, zb) = (a.state(), b.state());
        for i in 0..NX {
            diff[i] = diff[i].max((za[i] - zb[i]).abs() / unit[i]);
        }
    }
    (diff, ripple, a, b)
}

fn cases() -> [Case; 2] {
    [
        // On ice (μ_d 0.1), body at rest, wheels spinning at 4 and 3 rad/s: both slide, then stick.
        Case {
            name: "sliding, then sticking",
            mu: 0.1,
            z0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 3.0],
            torque: [0.2, 0.3],
            duty: 0.6,
        },
        // Dry (μ_d 0.6), rolling backwards at 0.1 m/s: the averaged torque keeps the grip, each
        // brake pulse (K_b w ≈ 0.7 N m, 21 N at the rim) exceeds it.
        Case {
            name: "rolling",
            mu: 0.6,
            z0: [0.0, 0.0, 0.0, 0.1, 0.0, 0.0, -0.1 / 0.033, -0.1 / 0.033],
            torque: [-0.05, -0.04],
            duty: 0.9,
        },
    ]
}

#[test]
fn averaged_plant_is_the_pulsed_one_within_the_ripple_at_20_khz() {
    for c in cases() {
        let (d20, ripple20, a, b) = compare(&c, 20_000.0);
        let (d40, ripple40, _, _) = compare(&c, 40_000.0);
        let worst = d20.iter().fold(0.0f64, |m, x| m.max(*x));
        println!(
            "{}: max |Δz| = {worst:.2e} robot units at 20 kHz (ripple Δw = {ripple20:.2e}), \
             {:.2e} at 40 kHz; pulse mode changes {}, events {} / {}",
            c.name,
            d40.iter().fold(0.0f64, |m, x| m.max(*x)),
            b.pulse_mode_changes(),
            a.events().len(),
            b.events().len()
        );
        for (i, d) in d20.iter().enumerate() {
            assert!(
                *d <= ripple20,
                "{}: component {i} differs by {d:e} > ripple {ripple20:e}",
                c.name
            );
        }
        // First order in 1/f: doubling the frequency halves the difference (and the ripple).
        assert!((ripple40 / ripple20 - 0.5).abs() < 0.05);
        assert!(
            worst > 0.0 && d40.iter().fold(0.0f64, |m, x| m.max(*x)) <= 0.6 * worst,
            "{}: no first-order convergence: {d40:?} against {d20:?}",
            c.name
        );
        // The energy balance holds for both (to the integrator's tolerance of the run's energy).
        let scale = a.quadratures().motor_work.abs().max(1e-3);
        for (how, pl) in [("averaged", &a), ("pulsed", &b)] {
            assert!(
                pl.energy_residual().abs() <= 1e-8 * scale,
                "{}: {how} energy residual {:e}",
                c.name,
                pl.energy_residual()
            );
        }
        // The pulses' brake on/off are not mode changes: the event log stays at the period's
        // resolution (a handful per run), while the pulses' own slips are counted apart.
        assert!(b.events().len() <= 4 * INTERVALS, "{:?}", b.events());
    }
}

#[test]
fn fast_pwm_at_the_duty_bounds_is_the_motor_or_the_brake() {
    let p = burger(0.6);
    let z0 = [0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.05 / -0.033, 0.05 / -0.033];
    for how in [PwmIntegration::Averaged, PwmIntegration::Pulsed] {
        for (duty, plain) in [(1.0, Phase::motor(H, [0.01, 0.02])), (0.0, Phase::brake(H))] {
            let mut a = plant(p, z0, how);
            let mut b = plant(p, z0, how);
            a.advance(&Phase::fast_pwm(H, [0.01, 0.02], duty, 20_000.0))
                .unwrap();
            b.advance(&plain).unwrap();
            assert_eq!(a.state(), b.state(), "{how:?} duty {duty}");
        }
    }
}

#[test]
fn bad_fast_pwm_phases_are_errors() {
    let p = burger(0.6);
    let mut a = plant(p, [0.0; NX], PwmIntegration::Averaged);
    for ph in [
        Phase::fast_pwm(H, [0.0; 2], 1.5, 20_000.0),
        Phase::fast_pwm(H, [0.0; 2], f64::NAN, 20_000.0),
        Phase::fast_pwm(H, [0.0; 2], 0.5, 0.0),
        Phase::fast_pwm(H, [0.0; 2], 0.5, f64::INFINITY),
    ] {
        let e = a.advance(&ph).unwrap_err().to_string();
        assert!(e.contains("fast PWM"), "{e}");
    }
}
