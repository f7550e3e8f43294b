//! The pulse predictor's interval against the plant's (`sim::Plant` under the same two phases:
//! motor for `α h`, then the brake for `(1 − α) h`), with a stiff (shorted-winding) and a soft brake,
//! from states where both wheels slide and where both roll; and the blend's error under a stiff brake
//! for comparison (the bug of issue 23).
//!
//! Every prediction here is the transcription's own: the interval's defects solved by Newton's
//! method for the states with the controls fixed, through the public `Nlp` interface. Errors are
//! ∞-norms over the 8 state components in the robot's units (`ℓ`, rad, `ℓ/τ`, `1/τ`).
//!
//! # The tolerances
//!
//! * **Model.** The predictor's smooth friction differs from the plant's Coulomb law where a slip is
//!   of the order of `ε` (1e-3 `ℓ/τ`): a rolling wheel creeps at `ε |F|/(μ_d N)`, up to `ε`. Over an
//!   interval of `h = 0.1 τ` this moves the state by `O(ε)`; we allow `2 ε` plus the plant's own
//!   integration tolerance (1e-8 relative). The same two phases integrated finely (each phase split
//!   into 64 steps) must agree with the plant to that: this checks the *model* of the pulse form.
//! * **One step.** The pulse form integrates the motor phase with one midpoint step (local error
//!   `(α h)³/12 |z'''|`) and the brake phase with one implicit-Euler step, `h_b = (1 − α) h`.
//!   With the soft brake and no event inside the interval (rolling), implicit Euler's
//!   `½ h_b² |x''|` on the position dominates: the bound is `1.5 · ½ h_b² |a|` with the plant's
//!   deceleration `a = Δv_x/h_b`, plus the model's `2 ε`, and halving `h` must divide the
//!   integration error (pulse against the finely integrated phases) by at least 3 (4 at order 2
//!   locally). With the shorted brake (`x = h_b/t_b ≈ 9` at `h = 0.1 τ`), implicit Euler leaves
//!   `1/(1 + x)` of the wheel-rate decay (its stability function against `e^{−x}`): the bound is
//!   `1.5 · Δw/(1 + x)` with the decay `Δw` of the finely integrated brake phase, plus `2 ε`; the
//!   blend, which predicts no stop, must be off by more than twice that.
//!

mod common;

use common::burger;
use common::defects::{dist, one_interval_config, predict};
use slipmpc::model::{Params, Units, NX};
use slipmpc::ocp::{OcpConfig, PulseTranscription, SmoothTranscription, Transcription};
use slipmpc::sim::{self, Phase, Plant};

/// Shorted XL430 winding: stall torque / no-load speed, 1.4 N m / 5.97 rad/s.
const SHORTED: f64 = 0.2345;
/// The robot file's soft gain, `I_s/K_b = 0.4 τ`.
const SOFT: f64 = 0.003136;

/// The blend (smooth) or pulse predictor of one interval.
fn one_interval(pulse: bool, p: Params, h: f64, z0: &[f64; NX], u: [f64; 3]) -> [f64; NX] {
    let cfg = one_interval_config(p, h, z0);
    let t: Box<dyn Transcription> = if pulse {
        Box::new(PulseTranscription::new(cfg).unwrap())
    } else {
        Box::new(SmoothTranscription::new(cfg).unwrap())
    };
    predict(t, z0, &[u])[1]
}

/// The same two phases integrated finely: the blend form at α = 1 over `K` intervals of the motor
/// phase, then at α = 0 over `K` of the brake phase (midpoint steps of at most 1/64 of a phase:
/// well inside a stiff brake's time constant). Returns every node of both phases (SI).
fn fine(p: Params, h: f64, z0: &[f64; NX], u: [f64; 3]) -> (Vec<[f64; NX]>, Vec<[f64; NX]>) {
    const K: usize = 64;
    let phase = |len: f64, z: &[f64; NX], c: [f64; 3]| {
        if len <= 0.0 {
            return vec![*z; K + 1];
        }
        let cfg = OcpConfig {
            params: p,
            horizon: len,
            intervals: K,
            initial_state: *z,
            friction_smoothing: 1e-3 * Units::of(&p).velocity(),
            ..OcpConfig::default()
        };
        // One step at a time, each from the last one's end.
        let mut nodes = vec![*z];
        for _ in 0..K {
            let cfg = OcpConfig {
                horizon: len / K as f64,
                intervals: 1,
                initial_state: *nodes.last().unwrap(),
                ..cfg
            };
            let next = predict(
                Box::new(SmoothTranscription::new(cfg).unwrap()),
                &cfg.initial_state,
                &[c],
            )[1];
            nodes.push(next);
        }
        nodes
    };
    let motor = phase(u[0] * h, z0, [1.0, u[1], u[2]]);
    let brake = phase((1.0 - u[0]) * h, &motor[K], [0.0, 0.0, 0.0]);
    (motor, brake)
}

fn plant(p: Params, h: f64, z0: &[f64; NX], u: [f64; 3]) -> [f64; NX] {
    let mut plant = Plant::new(p, *z0, sim::Settings::default()).unwrap();
    let mut phases = Vec::new();
    if u[0] > 0.0 {
        phases.push(Phase::motor(u[0] * h, [u[1], u[2]]));
    }
    if u[0] < 1.0 {
        phases.push(Phase::brake((1.0 - u[0]) * h));
    }
    plant.run(&phases).unwrap();
    plant.state()
}

struct Start {
    name: &'static str,
    z: [f64; NX],
    u: [f64; 3],
}

/// A skid (both wheels spinning under a body at rest: both slide) and a rolling run (both roll).
fn starts(p: &Params) -> [Start; 2] {
    let u = Units::of(p);
    let v = 0.5 * u.velocity();
    let roll = -v / p.wheel_radius;
    [
        Start {
            name: "sliding",
            z: [0.0, 4.0 * u.length, 1.0, 0.0, 0.0, 0.0, u.rate(), u.rate()],
            u: [0.5, -0.3 * p.torque_limit, 0.2 * p.torque_limit],
        },
        Start {
            name: "rolling",
            z: [0.0, 0.0, 0.3, v, 0.0, 0.0, roll, roll],
            u: [0.6, -0.01 * p.torque_limit, -0.01 * p.torque_limit],
        },
    ]
}

#[test]
fn the_pulse_form_models_the_plants_two_phases() {
    for gain in [SHORTED, SOFT] {
        let p = burger(gain);
        let units = Units::of(&p);
        let h = 0.1 * units.time;
        for s in starts(&p) {
            let (motor, brake) = fine(p, h, &s.z, s.u);
            let plant = plant(p, h, &s.z, s.u);
            let e = dist(&units, brake.last().unwrap(), &plant);
            eprintln!("K_b {gain}, {}: fine two phases vs plant {e:.2e}", s.name);
            assert!(e <= 2e-3 + 1e-6, "K_b {gain}, {}: {e:e}", s.name);
            assert!(dist(&units, &motor[0], &s.z) == 0.0);
        }
    }
}

#[test]
fn the_pulse_predictor_matches_the_plant_to_its_integration_error_and_beats_the_blend() {
    for gain in [SHORTED, SOFT] {
        let p = burger(gain);
        let units = Units::of(&p);
        // The brake's time constant in units of τ.
        let t_b = p.spin_inertia() / gain / units.time;
        for s in starts(&p) {
            let at = |hf: f64| {
                let h = hf * units.time;
                let plant = plant(p, h, &s.z, s.u);
                let (_, brake) = fine(p, h, &s.z, s.u);
                let pulse = one_interval(true, p, h, &s.z, s.u);
                let blend = one_interval(false, p, h, &s.z, s.u);
                let (sw, end) = (units.state_to_unit(&brake[0]), units.state_to_unit(&plant));
                let gap = (6..8).map(|i| (sw[i] - end[i]).abs()).fold(0.0, f64::max);
                let dv = (end[3] - units.state_to_unit(&s.z)[3]).abs();
                (
                    dist(&units, &pulse, &plant),
                    dist(&units, &pulse, brake.last().unwrap()),
                    dist(&units, &blend, &plant),
                    gap,
                    dv,
                )
            };
            for hf in [0.1, 0.05] {
                let (pulse, integration, blend, gap, dv) = at(hf);
                let hb = (1.0 - s.u[0]) * hf;
                let x = hb / t_b;
                eprintln!(
                    "K_b {gain}, {}, h = {hf} τ (x = {x:.2}): pulse {pulse:.2e} (integration \
                     {integration:.2e}), blend {blend:.2e}, wheel-rate decay {gap:.2e}",
                    s.name
                );
                match (gain == SHORTED, s.name) {
                    (false, "rolling") => {
                        // No event inside the interval: implicit Euler's local error on the
                        // position, ½ h_b² |a| with the plant's deceleration a = Δv_x/h_b (the
                        // motor phase coasts), dominates; a factor 1.5 of margin, plus 2 ε.
                        let bound = 1.5 * 0.5 * hb * dv + 2e-3;
                        assert!(pulse <= bound, "soft rolling {hf}: {pulse:e} > {bound:e}");
                        if hf == 0.1 {
                            let (_, half, ..) = at(0.05);
                            // Second order locally: halving h divides the error by about 4.
                            assert!(integration > 3.0 * half, "{integration:e} vs {half:e}");
                        }
                    }
                    (true, _) => {
                        // The shorted brake stops the wheels within milliseconds: implicit Euler
                        // leaves 1/(1 + x) of the wheel-rate decay (a fraction that grows as h
                        // shrinks), with a factor 1.5 of margin for the friction's share, plus 2 ε.
                        let bound = 1.5 * gap / (1.0 + x) + 2e-3;
                        assert!(
                            pulse <= bound,
                            "stiff {} {hf}: {pulse:e} > {bound:e}",
                            s.name
                        );
                    }
                    _ => {}
                }
                if gain == SHORTED && hf == 0.1 {
                    // The blend predicts no stop within the interval: its error is of the order
                    // of the whole decay; the pulse form's is 1/(1 + x) ≈ 0.1 of it at the
                    // zoo's interval (x ≈ 9). (At h = 0.05 τ, x ≈ 4, the two are comparable on
                    // the rolling start: implicit Euler's residual is a known limit.)
                    assert!(
                        blend > 2.0 * pulse,
                        "{}: blend {blend:e}, pulse {pulse:e}",
                        s.name
                    );
                }
            }
        }
    }
}

#[test]
fn auto_decides_once_per_controller_even_at_its_threshold() {
    // h/t_b = 2 exactly (paper robot, h = 0.4 s, K_b = 20): the shrinking horizon's steps
    // `h m / m` differ from h in the last bit, so a per-planner decision would mix the blend's
    // and the pulse form's layouts within one loop (a plan of one shifted into the other).
    use slipmpc::mpc::{BrakeModel, Controller, ControllerSettings, PlannerSettings};
    let mut cfg = OcpConfig {
        horizon: 4.0,
        intervals: 10,
        initial_state: [0.0, 1.0, 0.5, 0.0, 0.0, 0.0, 0.5, 0.5],
        ..OcpConfig::default()
    };
    cfg.params.brake_gain = 20.0;
    let settings = ControllerSettings {
        planner: PlannerSettings {
            brake_model: BrakeModel::Auto,
            ..PlannerSettings::default()
        },
        ..ControllerSettings::default()
    };
    let mut controller = Controller::new(&cfg, &settings).unwrap();
    let mut robot = Plant::new(cfg.params, cfg.initial_state, sim::Settings::default()).unwrap();
    for _ in 0..cfg.intervals {
        let cmd = controller.step(robot.time(), &robot.state()).unwrap();
        robot.run(cmd.phases()).unwrap();
    }
}
