//! The guard's cold re-solves with multi-start ([`ControllerSettings::guard_starts`]): when a push
//! raises a later step's cost above the guard, the step also runs a multi-start, and the plan it
//! keeps is the best converged one (no worse than the multi-start's best start, nor than the
//! paper's cold schemes alone on the same history).

use slipmpc::model::NX;
use slipmpc::mpc::{Controller, ControllerSettings};
use slipmpc::ocp::OcpConfig;

/// Steps `0..=push_at` from the measured states `states` (the first call fills them in: the
/// initial state, then the plan's own prediction, node 1, each step, the push added to the
/// velocity components `3..5` (SI) of step `push_at`'s); each step's `(cold, objective)`.
fn drive(
    controller: &mut Controller,
    states: &mut Vec<[f64; NX]>,
    push_at: usize,
    push: [f64; 3],
) -> Vec<(bool, f64)> {
    let h = controller.step_length();
    if states.is_empty() {
        states.push(controller.ocp().initial_state);
    }
    let mut out = Vec::new();
    for k in 0..=push_at {
        let c = controller.step(k as f64 * h, &states[k]).unwrap();
        out.push((c.cold, c.objective));
        if states.len() == k + 1 && k < push_at {
            let mut z = c.plan_states()[1];
            if k + 1 == push_at {
                for i in 0..3 {
                    z[3 + i] += push[i];
                }
            }
            states.push(z);
        }
    }
    out
}

#[test]
fn a_push_fires_the_guards_multistart_and_the_best_converged_plan_is_kept() {
    let ocp = OcpConfig::paper_task2();
    // A lateral push of 0.4 m/s at step 4 (measured: the cold schemes' plan costs 339.5, the
    // multi-start's best, from the rescaled start, 139.3).
    let push_at = 4;
    let push = [0.0, 0.4, 0.0];
    let single = ControllerSettings::default();
    let multi = ControllerSettings {
        guard_starts: 16,
        ..ControllerSettings::default()
    };
    let mut states = Vec::new();
    let mut a = Controller::new(&ocp, &single).unwrap();
    let ra = drive(&mut a, &mut states, push_at, push);
    let mut b = Controller::new(&ocp, &multi).unwrap();
    let rb = drive(&mut b, &mut states, push_at, push);
    // Identical until the push (the guard does not fire on the plan's own predictions).
    for k in 0..push_at {
        assert_eq!(ra[k].1.to_bits(), rb[k].1.to_bits(), "step {k}");
    }
    assert!(a.guard_multistarts().is_empty());
    let fired = b.guard_multistarts();
    assert_eq!(fired.len(), 1, "{fired:?}");
    assert_eq!(fired[0].k, push_at);
    let (cold, j) = rb[push_at];
    assert!(cold);
    let best = fired[0].best.expect("a converged start");
    assert!(
        j <= best * (1.0 + 1e-6),
        "kept {j}, multi-start's best {best}"
    );
    // The multi-start found a better local optimum than the cold schemes on the same history.
    assert!(
        j < ra[push_at].1 * (1.0 - 1e-3),
        "kept {j}, cold schemes {}",
        ra[push_at].1
    );
}

#[test]
fn the_scenario_key_reaches_the_controller_and_zero_starts_is_an_error_naming_it() {
    use slipmpc::scenario::Scenario;
    use std::path::Path;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper-line.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    // The key goes on the line after the file's `[mpc]` header (its comment included).
    let header = text
        .lines()
        .find(|l| l.starts_with("[mpc]"))
        .expect("an [mpc] table");
    let with = |k: usize| text.replacen(header, &format!("{header}\nguard_starts = {k}"), 1);
    let s = Scenario::from_toml(&with(8), &path).unwrap();
    assert_eq!(slipmpc::jobs::mpc_settings(&s).controller.guard_starts, 8);
    let e = Scenario::from_toml(&with(0), &path)
        .unwrap_err()
        .to_string();
    assert!(e.contains("mpc.guard_starts") && e.contains('0'), "{e}");
}
