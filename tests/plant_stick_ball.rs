//! The stick check inside the δ-ball (`sim::events`, "Sticking inside the δ-ball"): a wheel that starts
//! to slide and whose slip stays within δ of zero sticks again as soon as static friction can hold it,
//! at a restart or through the hold-margin witness in mid-phase. Floors with μ_d just below μ_s.

mod common;
use common::rolling;

use approx::assert_abs_diff_eq;
use slipmpc::model::contact::contact_forces;
use slipmpc::model::{slip_velocities, Mode, Params, NX};
use slipmpc::sim::{Event, Phase, Plant, Settings};

const RR: [Mode; 2] = [Mode::Rolling, Mode::Rolling];
const SS: [Mode; 2] = [Mode::Sliding, Mode::Sliding];

/// The paper's pair test in closed form (MODEL.md §1): with the longitudinal forces fixed, the
/// lateral total fits iff `|F_1y + F_2y| ≤ c_1 + c_2`, `c_i = sqrt((μ_s N)² − F_ix²)`.
fn pair_margin(p: &Params, forces: &[[f64; 2]; 2]) -> f64 {
    let lim = p.static_limit();
    let cap = |fx: f64| (lim * lim - fx * fx).max(0.0).sqrt();
    let s = forces[0][1] + forces[1][1];
    let m = s.abs() - cap(forces[0][0]) - cap(forces[1][0]);
    m.max(forces[0][0].abs() - lim)
        .max(forces[1][0].abs() - lim)
}

/// The paper's robot on ice: μ_s N = 1.078 N, μ_d N = 1.029 N.
fn ice() -> Params {
    Params {
        mu_static: 0.11,
        mu_dynamic: 0.105,
        ..Params::default()
    }
}

/// Both wheels start to slide at t = 0 and stick again together at `t_stick` (within `tol`).
fn slide_then_stick(ev: &[Event], t_stick: f64, tol: f64) {
    assert_eq!(ev.len(), 4, "{ev:?}");
    for e in &ev[..2] {
        assert_eq!((e.t, e.from, e.to), (0.0, Mode::Rolling, Mode::Sliding));
    }
    for e in &ev[2..] {
        assert_eq!((e.from, e.to), (Mode::Sliding, Mode::Rolling));
        assert_abs_diff_eq!(e.t, t_stick, epsilon = tol);
    }
}

fn slip_speed(p: &Params, z: &[f64; NX]) -> f64 {
    slip_velocities(p, z)
        .iter()
        .map(|v| v[0].hypot(v[1]))
        .fold(0.0, f64::max)
}

/// The situation that stopped the plant on `track-circle-ice` (t = 1.6 s): rolling on a circle of
/// radius 4 m, a brake pulse of 55 ns (an α a hair below 1) pushes both hold forces out of the static
/// cone, both wheels slide (a 2-D slip, δ₂ = 1e-6), the motors come back with tiny torques. The slip
/// after the pulse is at most |a| τ ≈ 3e-8 m/s, inside the ball, and the lateral demand `m v²/R` split
/// over both wheels fits the static cone: the wheels must stick at the start of the motor phase.
///
/// Two lateral demands per wheel: below μ_d N (exact Coulomb friction would also stop the slip, after
/// `|v|/a` ≈ 1e-6 s) and between μ_d N and μ_s N (exact Coulomb friction would keep sliding; inside the
/// ball static friction holds it).
#[test]
fn a_slip_onset_inside_the_ball_sticks_at_the_next_restart() {
    let p = ice();
    let (radius, tau, u) = (4.0f64, 5.55e-8, [0.0054, -0.0153]);
    // Per-wheel lateral force m v²/(2R): 0.978 N (< μ_d N = 1.029) and 1.05 N (between μ_d N and μ_s N).
    for a_lat in [0.9776f64, 1.05] {
        let v = (a_lat * radius).sqrt();
        let mut plant = Plant::new(
            p,
            rolling(&p, [2.8, 1.2, 0.79], v, v / radius),
            Settings::default(),
        )
        .unwrap();
        assert_eq!(plant.modes(), RR);
        plant.advance(&Phase::brake(tau)).unwrap();
        assert_eq!(plant.modes(), SS, "a_lat {a_lat}: the pulse starts a slip");
        let slip = slip_speed(&p, &plant.state());
        assert!(
            slip > 0.0 && slip < 0.2 * Settings::default().stick_delta_2d,
            "a_lat {a_lat}: slip {slip} after the pulse"
        );
        // The hold forces of the motor phase at this state fit the static cone (best split).
        let hold = contact_forces(&p, &plant.state(), u, RR, [[0.0; 2]; 2]).forces;
        assert!(pair_margin(&p, &hold) < 0.0, "{hold:?}");
        plant.advance(&Phase::motor(0.05, u)).unwrap();
        slide_then_stick(plant.events(), tau, 1e-15);
        assert_eq!(plant.modes(), RR);
        assert_eq!(slip_speed(&p, &plant.state()), 0.0);
        let ke = plant.kinetic_energy();
        assert!(
            plant.energy_residual().abs() < 1e-12 * ke,
            "a_lat {a_lat}: energy residual {}",
            plant.energy_residual()
        );
    }
}

/// Mid-phase: braking straight ahead on ice. Rolling, the brake torque `u = −K_b w` needs the
/// longitudinal force `F = −u/5 = 2w` per wheel (`f (2/m + r²/I_w) = −r u / I_w`); from `w0 = −0.54`
/// that is 1.08 N > μ_s N = 1.078 N, so both wheels slide at once (a 1-D slip, `vy = 0`). Sliding,
/// `I_w w' = −K_b w − r μ_d N`, so `w = w∞ + (w0 − w∞) e^{−k t}` with `w∞ = −r μ_d N / K_b`,
/// `k = K_b / I_w`, and the slip grows at `v_r' = −5 μ_d N − K_b w ≈ 0.25 m/s²`. The stick impulse
/// (the M-orthogonal projection onto `v_r = 0`) takes `v_r/5` off `vx` and off each `w`, so the hold
/// force just after a stick would be `2 (|w| + v_r/5)`: it re-enters the static cone at t* ≈ 3.7 ms,
/// when the slip is ≈ 9e-4 m/s. With a ball of δ = 2e-3 the hold-margin witness sticks the wheels
/// there (exact Coulomb friction would slide on for ≈ 0.18 s; the old plant did).
#[test]
fn the_hold_margin_witness_sticks_a_slip_inside_the_ball_at_the_analytic_time() {
    let p = ice();
    let settings = Settings {
        stick_delta: 2e-3,
        stick_tol: 4e-3,
        ..Settings::default()
    };
    let w0 = -0.54;
    let vx0 = -p.wheel_radius * w0;
    let mut plant = Plant::new(p, rolling(&p, [0.0; 3], vx0, 0.0), settings).unwrap();
    plant.advance(&Phase::brake(0.1)).unwrap();
    let (fs, fd) = (p.static_limit(), p.sliding_force());
    let (r, kb, iw, m) = (
        p.wheel_radius,
        p.brake_gain,
        p.spin_inertia(),
        p.total_mass(),
    );
    let k = kb / iw;
    let w_inf = -r * fd / kb;
    let w = |t: f64| w_inf + (w0 - w_inf) * (-k * t).exp();
    let slip =
        |t: f64| -5.0 * fd * t - kb * (w_inf * t + (w0 - w_inf) * (1.0 - (-k * t).exp()) / k);
    let margin = |t: f64| 2.0 * (-w(t) + slip(t) / 5.0) - fs;
    let (mut lo, mut hi) = (0.0, 0.1);
    assert!(margin(lo) > 0.0 && margin(hi) < 0.0);
    while hi - lo > 1e-15 {
        let mid = 0.5 * (lo + hi);
        if margin(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t_star = hi;
    assert!(slip(t_star) > 0.25 * settings.stick_delta && slip(t_star) < settings.stick_delta);
    let ev = plant.events();
    slide_then_stick(ev, t_star, 1e-10);
    // Just after the stick: the sliding motion (body decelerating at 2 μ_d N / m) minus the impulse.
    let s = plant
        .samples()
        .iter()
        .find(|s| s.t == ev[2].t && s.modes == RR)
        .unwrap();
    let dv = slip(t_star) / 5.0;
    assert_abs_diff_eq!(s.z[3], vx0 - 2.0 * fd / m * t_star - dv, epsilon = 1e-9);
    assert_abs_diff_eq!(s.z[6], w(t_star) - dv, epsilon = 1e-9);
    assert_abs_diff_eq!(s.z[7], w(t_star) - dv, epsilon = 1e-9);
    assert_eq!(plant.modes(), RR);
    // The stick is a plastic impulse: its kinetic-energy loss (here ≈ 1e-7 J) is booked as friction work.
    let ke = plant.initial_kinetic_energy();
    assert!(
        plant.energy_residual().abs() < 1e-12 * ke,
        "energy residual {}",
        plant.energy_residual()
    );
}
