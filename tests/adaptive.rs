//! Friction-adaptive MPC (issue 8) and the sum-up-rounding realisation (issue 7) in closed loop.

use slipmpc::jobs::run::{run_closed_loop, summarize};
use slipmpc::scenario::Scenario;
use slipmpc::solver::Silent;

fn load(name: &str) -> Scenario {
    Scenario::load(format!(
        "{}/scenarios/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

#[test]
fn adaptation_recovers_the_slippery_floor() {
    // Plant μ_d = 0.48, μ_s = 0.56; the model believes 0.6 / 0.7.
    let adaptive = load("paper-point-slippery-adaptive");
    assert!(adaptive.mpc.adapt_friction);
    assert_eq!(
        (adaptive.plant.mu_dynamic, adaptive.plant.mu_static),
        (0.48, 0.56)
    );
    let run = run_closed_loop(&adaptive, &mut Silent).unwrap();
    let a = summarize(&adaptive, &run);
    // The reference: a model that knows the true friction.
    let known = load("paper-point-slippery-known");
    assert_eq!(
        (known.robot.mu_dynamic, known.robot.mu_static),
        (0.48, 0.56)
    );
    let k = summarize(&known, &run_closed_loop(&known, &mut Silent).unwrap());
    for w in 0..2 {
        let t = a.first_rolling_time[w].expect("wheel rolls");
        assert!(t < 0.3, "wheel {} first rolls at {t} s", w + 1);
    }
    assert!(
        a.motor_energy <= 1.3 * k.motor_energy,
        "energy {} vs known {}",
        a.motor_energy,
        k.motor_energy
    );
    assert!(a.final_error <= 0.01, "final error {}", a.final_error);
    // The estimate converges to the plant's μ_d within 2 %.
    let last = run.friction.last().expect("estimates recorded");
    assert!(
        (last.mu_dynamic - 0.48).abs() <= 0.02 * 0.48,
        "μ_d estimate {}",
        last.mu_dynamic
    );
    assert!(last.mu_static_low <= 0.56 + 1e-9 && 0.56 <= last.mu_static_high + 1e-9);
}

#[test]
fn with_matched_friction_adaptation_changes_nothing() {
    let plain = load("paper-point");
    let mut adaptive = plain.clone();
    adaptive.mpc.adapt_friction = true;
    let p = summarize(&plain, &run_closed_loop(&plain, &mut Silent).unwrap());
    let a = summarize(&adaptive, &run_closed_loop(&adaptive, &mut Silent).unwrap());
    for i in 0..8 {
        assert!(
            (p.final_state[i] - a.final_state[i]).abs() < 1e-6,
            "state {i}: {} vs {}",
            p.final_state[i],
            a.final_state[i]
        );
    }
    assert!((p.motor_energy - a.motor_energy).abs() < 1e-6 * p.motor_energy);
    assert_eq!(
        p.first_rolling_time.map(|t| t.map(|t| (t * 1e6).round())),
        a.first_rolling_time.map(|t| t.map(|t| (t * 1e6).round()))
    );
}

#[test]
fn sum_up_rounding_realisation_keeps_the_brake_integral_within_half_a_step() {
    let mut s = load("paper-line");
    s.mpc.realization = slipmpc::mpc::Realization::Sur;
    let run = run_closed_loop(&s, &mut Silent).unwrap();
    let sum = summarize(&s, &run);
    assert!(sum.success, "final error {}", sum.final_error);
    let h = s.task.step();
    let mut deviation = 0.0_f64;
    for step in &run.steps {
        let inside: Vec<_> = run
            .plant
            .samples()
            .iter()
            .filter(|x| x.t > step.t + 1e-9 && x.t < step.t + h - 1e-9)
            .collect();
        let braking = inside.iter().filter(|x| x.brake_on).count();
        // A binary realisation: the whole interval is motor or brake.
        assert!(
            braking == 0 || braking == inside.len(),
            "step {} mixes motor and brake",
            step.k
        );
        let beta = if braking == 0 { 1.0 } else { 0.0 };
        deviation += (step.alpha - beta) * h;
        assert!(
            deviation.abs() <= 0.5 * h + 1e-12,
            "step {}: ∫(α − β) = {deviation}",
            step.k
        );
    }
}

/// The estimator under fast PWM: it reads a fast-PWM interval with its mean torque
/// `α u + (1 − α) u_brake(w)` (what the averaged plant applies), so it learns the slippery floor's
/// μ_d = 0.48 as under the one-pulse PWM, and the closed loop still reaches the target.
#[test]
fn adaptation_learns_the_floor_under_fast_pwm() {
    let mut s = load("paper-point-slippery-adaptive");
    s.mpc.realization = slipmpc::mpc::Realization::FastPwm;
    let run = run_closed_loop(&s, &mut Silent).unwrap();
    let sum = summarize(&s, &run);
    // Some interval must actually mix drive and brake, or this tests nothing new.
    assert!(run.steps.iter().any(|r| r.alpha > 0.0 && r.alpha < 1.0));
    let last = run.friction.last().expect("estimates");
    assert!(
        (last.mu_dynamic - 0.48).abs() < 0.01,
        "μ_d estimate {}",
        last.mu_dynamic
    );
    assert!(sum.success, "final error {}", sum.final_error);
}
