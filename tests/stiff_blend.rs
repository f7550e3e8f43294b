//! The blend predictor with the brake at the fitted point (`ocp::stiff_brake`, `[mpc] brake_model
//! = "stiff_blend"`) against the averaged fast-PWM plant (`sim::Phase::fast_pwm`, averaged: the
//! blend of Eq. 20 applied exactly) over one interval with the TurtleBot3 Burger's shorted-winding
//! brake, sliding and rolling; and the plain midpoint blend there (issue 23's last gap).
//!
//! Every prediction is the transcription's own: the interval's defects solved by Newton's method
//! for the states with the controls fixed (the helpers of `tests/pulse.rs`). Errors are ∞-norms
//! over the 8 state components in the robot's units.
//!
//! # The bounds
//!
//! * **Sliding, no event.** Both wheels spin forward on ice under a body at rest, with a drive
//!   share that keeps them sliding for the whole interval (the slip keeps its sign, checked on the
//!   plant's end state). Then each wheel's rate obeys the affine law `I_s w' = α u + (1 − α)(−K_b
//!   w) − μ_d N r`, the body's velocity grows linearly under the constant friction and the motion
//!   is straight (`ω = 0`). The fitted rule is exact for the affine decay (its factor is
//!   `e^{−x}`), the midpoint rule for the linear body velocity and the position: what is left is
//!   the smooth friction's deviation from Coulomb's, `μ_d N ε²/(2 v_r²)` relative to the force,
//!   over the interval, and the plant's tolerance (1e-8 relative). The bound is `10 (ε/v_min)² ·
//!   |Δz| + 1e-7` with the smallest slip `v_min` and the largest change `|Δz|` of the interval.
//!   The plain midpoint blend decays by `(1 − x/2)/(1 + x/2)` instead of `e^{−x}`: off by that
//!   difference times the wheel's distance from its equilibrium rate, which it must be (within a
//!   factor 2).
//! * **Rolling.** A robot rolling forward brakes gently (α = 0.9, no drive: the brake force stays
//!   inside the friction cone). Through the rolling contact the brake acts on
//!   `I_eff = I_s + m r²/2` per wheel, a decay `x_eff = x I_s/I_eff`; the fitted rule then behaves
//!   as the θ-method with `θ(x)` on that decay, first order: its factor
//!   `(1 − (1 − θ) x_eff)/(1 + θ x_eff)` against `e^{−x_eff}`. The bound is 1.5 times that
//!   difference times the initial rate, plus `2 ε` (a rolling wheel's creep under smooth
//!   friction, as in `tests/pulse.rs`).

mod common;

use common::defects::{dist, one_interval_config, predict};

/// The Burger with its shorted XL430 winding on the floor `(μ_s, μ_d)`.
fn burger(mu: (f64, f64)) -> Params {
    Params {
        mu_static: mu.0,
        mu_dynamic: mu.1,
        ..common::burger(common::BURGER_SHORTED_GAIN)
    }
}
use slipmpc::model::{Params, Units, NX};
use slipmpc::ocp::{BrakePoint, SmoothTranscription};
use slipmpc::sim::{self, Phase, Plant};

/// One interval of the blend predictor with the brake at `point`.
fn one_interval(point: BrakePoint, p: Params, h: f64, z0: &[f64; NX], u: [f64; 3]) -> [f64; NX] {
    let cfg = one_interval_config(p, h, z0);
    let t = SmoothTranscription::with_brake_point(cfg, point).unwrap();
    predict(Box::new(t), z0, &[u])[1]
}

/// The averaged fast-PWM plant over one interval.
fn plant(p: Params, h: f64, z0: &[f64; NX], u: [f64; 3]) -> [f64; NX] {
    let mut plant = Plant::new(p, *z0, sim::Settings::default()).unwrap();
    plant
        .run(&[Phase::fast_pwm(h, [u[1], u[2]], u[0], 20_000.0)])
        .unwrap();
    plant.state()
}

/// `θ(x) = 1/(1 − e^{−x}) − 1/x` (the module's, written out independently).
fn theta(x: f64) -> f64 {
    1.0 / (1.0 - (-x).exp()) - 1.0 / x
}

#[test]
fn sliding_under_a_stiff_brake_the_fitted_blend_is_exact_and_the_midpoint_rings() {
    let p = burger((0.15, 0.1));
    let units = Units::of(&p);
    let h = 0.1 * units.time;
    let (alpha, kb, is) = (0.5, p.brake_gain, p.spin_inertia());
    let x = h * (1.0 - alpha) * kb / is;
    assert!(x > 5.0, "a stiff brake for the interval: x = {x}");
    // Drive torque putting each wheel's equilibrium rate at 2 rad/s of forward spin.
    let friction_torque = p.sliding_force() * p.wheel_radius;
    let w_eq = 2.0;
    let u = ((1.0 - alpha) * kb * w_eq + friction_torque) / alpha;
    let z0 = [0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 5.0, 5.0];
    let ctrl = [alpha, u, u];
    let real = plant(p, h, &z0, ctrl);
    // Still sliding at the end (the slip kept its sign): v_r = vx + r w > 0.
    let slip_end = real[3] + p.wheel_radius * real[6];
    assert!(slip_end > 0.0, "the wheel stuck: {slip_end}");
    // The plant's wheel rate is the affine decay's.
    let exact_w = w_eq + (z0[6] - w_eq) * (-x).exp();
    assert!((real[6] - exact_w).abs() < 1e-6, "{} vs {exact_w}", real[6]);

    let fitted = one_interval(BrakePoint::Fitted, p, h, &z0, ctrl);
    let midpoint = one_interval(BrakePoint::Midpoint, p, h, &z0, ctrl);
    let (e_fit, e_mid) = (dist(&units, &fitted, &real), dist(&units, &midpoint, &real));
    let eps = 1e-3 * units.velocity();
    let v_min = slip_end.min(p.wheel_radius * z0[6]);
    let change = dist(&units, &real, &z0);
    let bound = 10.0 * (eps / v_min).powi(2) * change + 1e-7;
    let r_mid = (1.0 - x / 2.0) / (1.0 + x / 2.0);
    let ring = (r_mid - (-x).exp()).abs() * (z0[6] - w_eq) / units.rate();
    eprintln!(
        "x = {x:.1}: fitted {e_fit:.2e} (bound {bound:.1e}), midpoint {e_mid:.2e} (predicted \
         {ring:.2e}); wheel rate plant {:.4}, fitted {:.4}, midpoint {:.4}",
        real[6], fitted[6], midpoint[6]
    );
    assert!(e_fit <= bound, "fitted {e_fit:e} > {bound:e}");
    assert!(
        e_mid > 0.5 * ring && e_mid < 2.0 * ring,
        "midpoint {e_mid:e}, predicted {ring:e}"
    );
    assert!(e_mid > 1e4 * e_fit, "midpoint {e_mid:e}, fitted {e_fit:e}");
}

#[test]
fn rolling_under_a_stiff_brake_the_fitted_blend_is_first_order_on_the_robots_inertia() {
    let p = burger((0.7, 0.6));
    let units = Units::of(&p);
    let h = 0.1 * units.time;
    let (kb, is, r) = (p.brake_gain, p.spin_inertia(), p.wheel_radius);
    let i_eff = is + p.total_mass() * r * r / 2.0;
    // The brake force at the ground, m r K_b (1 − α)|w| / (2 I_eff), must stay below μ_s N for
    // the wheels to keep rolling: a gentle brake (α = 0.9) from 5 rad/s, and the full short
    // (α = 0) from 0.5 rad/s, where the robot stops within the interval.
    for (alpha, w0) in [(0.9, -5.0), (0.0, -0.5)] {
        let x = h * (1.0 - alpha) * kb / is;
        let x_eff = x * is / i_eff;
        let force = p.total_mass() * r * (1.0 - alpha) * kb * f64::abs(w0) / (2.0 * i_eff);
        assert!(
            force < p.mu_static * p.normal_load(),
            "the wheels would slip: {force}"
        );
        let z0 = [0.0, 0.0, 0.4, -r * w0, 0.0, 0.0, w0, w0];
        let ctrl = [alpha, 0.0, 0.0];
        let real = plant(p, h, &z0, ctrl);
        // Still rolling (no slip event in the plant): the wheel's rate decayed as e^{−x_eff}.
        let exact_w = w0 * (-x_eff).exp();
        assert!(
            (real[6] - exact_w).abs() < 1e-3 * w0.abs(),
            "{} vs {exact_w}",
            real[6]
        );

        let fitted = one_interval(BrakePoint::Fitted, p, h, &z0, ctrl);
        let midpoint = one_interval(BrakePoint::Midpoint, p, h, &z0, ctrl);
        let (e_fit, e_mid) = (dist(&units, &fitted, &real), dist(&units, &midpoint, &real));
        let t = theta(x);
        let r_theta = (1.0 - (1.0 - t) * x_eff) / (1.0 + t * x_eff);
        let first_order = (r_theta - (-x_eff).exp()).abs() * w0.abs() / units.rate();
        let bound = 1.5 * first_order + 2e-3;
        let r_mid = (1.0 - x_eff / 2.0) / (1.0 + x_eff / 2.0);
        let ring = (r_mid - (-x_eff).exp()).abs() * w0.abs() / units.rate();
        eprintln!(
            "α = {alpha}, x = {x:.2}, x_eff = {x_eff:.2}: fitted {e_fit:.2e} (bound {bound:.2e}), \
             midpoint {e_mid:.2e} (its factor's error {ring:.2e})"
        );
        assert!(e_fit <= bound, "fitted {e_fit:e} > {bound:e}");
        if x_eff > 4.0 {
            // The midpoint rule rings on the robot's own decay too.
            assert!(
                e_mid > 0.5 * ring && e_mid > 3.0 * e_fit,
                "midpoint {e_mid:e}, fitted {e_fit:e}"
            );
        }
    }
}
