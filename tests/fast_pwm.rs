//! Fast PWM on the plant (MODEL.md §7): the averaged plant against the pulsed one at 20 kHz with
//! a stiff (shorted-winding) brake, over whole intervals, and the energy balance of both.

use slipmpc::model::{Mode, Params, Units, NX};
use slipmpc::sim::{Phase, Plant, PwmIntegration, Settings};

/// A TurtleBot3-Burger-sized robot (scenarios/robots/turtlebot3-burger.toml) with the XL430's
/// shorted-winding gain K_b = 1.4 N m / 5.969 rad/s = 0.2345 N m s: I_s = 3.548e-4 kg m², brake
/// time constant I_s/K_b = 1.5 ms.
fn burger(mu: f64) -> Params {
    Params {
        body_mass: 0.826,
        wheel_mass: 0.0285,
        half_track: 0.08,
        wheel_radius: 0.033,
        body_inertia: 0.00201,
        wheel_inertia: 2.07e-5,
        gear_ratio: 258.5,
        rotor_inertia: 5e-9,
        torque_limit: 1.4,
        brake_gain: 1.4 / (57.0 * std::f64::consts::PI / 30.0),
        mu_static: mu + 0.1,
        mu_dynamic: mu,
        ..Params::default()
    }
}

fn run(p: Params, z0: [f64; NX], phases: &[Phase], how: PwmIntegration) -> Plant {
    let settings = Settings {
        fast_pwm: how,
        ..Settings::default()
    };
    let mut plant = Plant::new(p, z0, settings).unwrap();
    for ph in phases {
        plant.advance(ph).unwrap();
    }
    plant
}

#[test]
fn explore() {
  for f in [10_000.0, 20_000.0, 40_000.0] {
    println!("f = {f}");
    let h = 0.1;
    for (name, mu, z0, u, duty) in [
        ("slide", 0.1, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0, 3.0], [0.2, 0.3], 0.6),
        ("roll", 0.6, [0.0, 0.0, 0.0, 0.1, 0.0, 0.0, -0.1 / 0.033, -0.1 / 0.033], [-0.05, -0.04], 0.9),
    ] {
        let p = burger(mu);
        let phases: Vec<Phase> = (0..3).map(|_| Phase::fast_pwm(h, u, duty, f)).collect();
        let a = run(p, z0, &phases, PwmIntegration::Averaged);
        let t0 = std::time::Instant::now();
        let b = run(p, z0, &phases, PwmIntegration::Pulsed);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let us = Units::of(&p).state();
        let d: Vec<f64> = (0..NX).map(|i| (a.state()[i] - b.state()[i]) / us[i]).collect();
        println!("{name}: modes {:?} {:?} events {} {} samples {} {}  pulsed {ms:.0} ms", a.modes(), b.modes(), a.events().len(), b.events().len(), a.samples().len(), b.samples().len());
        println!("  za {:?}\n  zb {:?}\n  diff(robot units) {:?}", a.state(), b.state(), d);
        println!("  energy residual {:e} {:e}", a.energy_residual(), b.energy_residual());
        println!("  quad {:?}\n       {:?}", a.quadratures(), b.quadratures());
        let _ = Mode::Rolling;
    }
  }
}
