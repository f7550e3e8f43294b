//! The nondimensionalisation (`model::units`, `ocp::scaling`): a robot and its geometrically similar
//! copies give the same nondimensional problem, hence the same solver iterates, and the paper's robot
//! is its own nondimensional form.

mod common;

use slipmpc::jobs::{ocp_config, planner_settings};
use slipmpc::model::{Params, Units, NX};
use slipmpc::mpc::Planner;
use slipmpc::scenario::Scenario;
use slipmpc::solver::Silent;
use std::path::Path;

/// A robot with its task (SI), as scenario text without `[cost]` (the weights in robot units).
struct Case {
    robot: Params,
    z0: [f64; NX],
    horizon: f64,
}

impl Case {
    /// The copy scaled by `kl` in length and `km` in mass, same gravity: time scales as `sqrt(kl)`
    /// (Froude), torques as `km kl`, the brake gain as `km kl^1.5`, inertias as `km kl²`.
    fn similar(&self, kl: f64, km: f64) -> Case {
        let kt = kl.sqrt();
        let p = &self.robot;
        let robot = Params {
            body_mass: p.body_mass * km,
            wheel_mass: p.wheel_mass * km,
            half_track: p.half_track * kl,
            wheel_radius: p.wheel_radius * kl,
            body_inertia: p.body_inertia * km * kl * kl,
            wheel_inertia: p.wheel_inertia * km * kl * kl,
            rotor_inertia: p.rotor_inertia * km * kl * kl,
            torque_limit: p.torque_limit * km * kl,
            brake_gain: p.brake_gain * km * kl * kt,
            ..*p
        };
        let s = [kl, kl, 1.0, kl / kt, kl / kt, 1.0 / kt, 1.0 / kt, 1.0 / kt];
        Case {
            robot,
            z0: std::array::from_fn(|i| self.z0[i] * s[i]),
            horizon: self.horizon * kt,
        }
    }

    fn scenario(&self) -> Scenario {
        let p = &self.robot;
        let text = format!(
            "[robot]\nbody_mass = {:?}\nwheel_mass = {:?}\nhalf_track = {:?}\nwheel_radius = {:?}\n\
             body_inertia = {:?}\nwheel_inertia = {:?}\ngear_ratio = {:?}\nrotor_inertia = {:?}\n\
             torque_limit = {:?}\nbrake_gain = {:?}\nmu_static = {:?}\nmu_dynamic = {:?}\n\
             [task]\ninitial_state = {:?}\ntarget = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
             horizon = {:?}\nintervals = 80\n",
            p.body_mass,
            p.wheel_mass,
            p.half_track,
            p.wheel_radius,
            p.body_inertia,
            p.wheel_inertia,
            p.gear_ratio,
            p.rotor_inertia,
            p.torque_limit,
            p.brake_gain,
            p.mu_static,
            p.mu_dynamic,
            self.z0,
            self.horizon
        );
        Scenario::from_toml(&text, Path::new("similar.toml")).unwrap()
    }
}

/// Status, iterations, the nondimensional solution vector and the objective of the cold scheme.
///
/// The planner's defect tolerance (`PlannerSettings::defect_tol`) is in robot units, so it is
/// scale-free too; but on the Pioneer its default asks 5e-12 of the momentum rows, where the
/// copies' 1-ulp differences of the parameters decide the last iterations (the solutions then
/// differ by 7e-6). It is loosened here so that the solver's own tolerance decides, as it does for
/// the paper's robot.
///
/// The brake model is the blend: the Pioneer-sized robot's brake (`I_s/K_b` = 5.9 ms against
/// h = 41 ms) makes `auto` choose the pulse form, whose cold scheme is not reproducible to the
/// iteration under 1-ulp changes of the parameters (measured: 130 against 140 iterations for the
/// copy 100× as long), a sensitivity of that form's solves, not of the scaling.
fn solve(case: &Case) -> (bool, usize, Vec<f64>, f64) {
    let s = case.scenario();
    let mut settings = planner_settings(&s);
    settings.defect_tol = 1e3;
    settings.brake_model = slipmpc::mpc::BrakeModel::Blend;
    let mut planner = Planner::new(ocp_config(&s), &settings).unwrap();
    let plan = planner.solve_cold(&settings, &mut Silent).unwrap();
    (
        plan.status() == slipmpc::solver::SolverStatus::Converged,
        plan.result.iterations,
        plan.x,
        plan.objective,
    )
}

fn paper() -> Case {
    Case {
        robot: Params::default(),
        z0: [0.0, 4.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0],
        horizon: 8.0,
    }
}

fn pioneer() -> Case {
    // Pioneer-3DX-sized (scenarios/robots/pioneer-3dx.toml) on a wet floor.
    let robot = common::pioneer();
    let u = Units::of(&robot);
    Case {
        robot,
        z0: [0.0, 4.0 * u.length, 1.0, 0.0, 0.0, 0.0, u.rate(), u.rate()],
        horizon: 8.0 * u.time,
    }
}

/// The largest difference of two nondimensional solutions relative to their largest entry.
fn solution_gap(a: &[f64], b: &[f64]) -> f64 {
    let scale = a.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / scale
}

#[test]
fn geometrically_similar_robots_give_the_same_nondimensional_solution() {
    // Scaled by 100 in length or in mass: the nondimensional parameters agree to rounding (1 ulp),
    // so do the solutions and the iteration counts.
    for (name, base) in [("paper", paper()), ("pioneer", pioneer())] {
        let reference = solve(&base);
        assert!(reference.0, "{name}: not converged");
        for (kl, km) in [(100.0, 1.0), (1.0, 100.0)] {
            let copy = solve(&base.similar(kl, km));
            let what = format!("{name} × (length {kl}, mass {km})");
            assert!(copy.0, "{what}: not converged");
            let gap = solution_gap(&reference.2, &copy.2);
            assert!(
                gap <= 1e-8,
                "{what}: nondimensional solutions differ by {gap:e}"
            );
            assert!(
                reference.1.abs_diff(copy.1) <= 1,
                "{what}: {} vs {} iterations",
                reference.1,
                copy.1
            );
            // One unit of cost on every copy (the weights are in robot units).
            assert!(
                (reference.3 - copy.3).abs() <= 1e-8 * reference.3.abs().max(1.0),
                "{what}: J {} vs {}",
                reference.3,
                copy.3
            );
        }
    }
}

#[test]
fn copies_scaled_by_powers_of_two_are_the_same_problem_to_the_bit() {
    // With factors 2^k every unit conversion is exact, so any error in the exponents of the units
    // (a torque scaled like a force, a rate like a time) would show as a different problem: the
    // iterates, their number and the solution must be identical.
    for (name, base) in [("paper", paper()), ("pioneer", pioneer())] {
        let reference = solve(&base);
        for (kl, km) in [(64.0, 1.0), (1.0 / 16.0, 128.0)] {
            let copy = solve(&base.similar(kl, km));
            assert_eq!(reference.1, copy.1, "{name} × ({kl}, {km}): iterations");
            assert_eq!(reference.2, copy.2, "{name} × ({kl}, {km}): solution");
        }
    }
}

#[test]
fn the_paper_robot_is_its_own_nondimensional_form() {
    // Every unit is exactly 1, so the solver's vector is the SI solution.
    let case = paper();
    let s = case.scenario();
    let settings = planner_settings(&s);
    let mut planner = Planner::new(ocp_config(&s), &settings).unwrap();
    let plan = planner.solve_cold(&settings, &mut Silent).unwrap();
    let (nodes, controls) = planner.transcription().unpack(&plan.x);
    let layout = planner.transcription().layout();
    for (j, node) in nodes.iter().enumerate().skip(1) {
        let o = layout.node(j).unwrap();
        assert_eq!(&plan.x[o..o + NX], &node[..]);
    }
    let o = layout.control(0);
    assert_eq!(&plan.x[o..o + 3], &controls[0][..]);
}

#[test]
fn explicit_si_weights_override_the_robot_unit_defaults() {
    let base = pioneer();
    let with_defaults = base.scenario();
    let u = Units::of(&base.robot);
    // The defaults are the paper's weights in robot units, converted to SI.
    let motor = 0.3 / (u.time * u.torque() * u.torque());
    assert!((with_defaults.cost.motor[0] - motor).abs() <= 1e-12 * motor);
    assert!((with_defaults.cost.friction_smoothing - 1e-3 * u.velocity()).abs() < 1e-15);
    for (i, s) in u.state().iter().enumerate() {
        let w = with_defaults.cost.terminal_weights[i] * s * s;
        assert!((w - 1.0).abs() < 1e-12, "terminal weight {i}: {w}");
    }
    // Written keys are SI and kept.
    let text = "[robot]\nhalf_track = 0.08\n[task]\ninitial_state = [0,0,0,0,0,0,0,0]\n\
                target = [0,0,0,0,0,0,0,0]\nhorizon = 1.0\nintervals = 4\n\
                [cost]\nterminal = 5.0\nmotor = [0.3, 0.3]\n";
    let s = Scenario::from_toml(text, Path::new("si.toml")).unwrap();
    assert_eq!(s.cost.terminal, 5.0);
    assert_eq!(s.cost.terminal_weights, [1.0; NX]);
    assert_eq!(s.cost.motor, [0.3, 0.3]);
}

#[test]
fn reflected_rotor_inertia_adds_to_the_spin_and_is_validated() {
    let p = Params {
        wheel_inertia: 1e-4,
        gear_ratio: 50.0,
        rotor_inertia: 2e-7,
        ..Params::default()
    };
    assert!((p.spin_inertia() - (1e-4 + 2500.0 * 2e-7)).abs() < 1e-18);
    assert_eq!(p.mass_diagonal()[3], p.spin_inertia());
    // The yaw inertia (Eq. 1) does not carry the rotors.
    assert_eq!(p.yaw_inertia(), p.body_inertia + 2.0 * p.wheel_inertia);
    for (key, value) in [
        ("gear_ratio", "0.0"),
        ("rotor_inertia", "-1e-6"),
        ("gear_ratio", "nan"),
    ] {
        let text = format!(
            "[robot]\n{key} = {value}\n[task]\ninitial_state = [0,0,0,0,0,0,0,0]\n\
             target = [0,0,0,0,0,0,0,0]\nhorizon = 1.0\nintervals = 4\n"
        );
        let e = Scenario::from_toml(&text, Path::new("bad.toml")).unwrap_err();
        assert_eq!(e.key(), Some(format!("robot.{key}").as_str()), "{e}");
    }
}

/// Success is judged in the robot's units (`LoopMetrics::success`, `summary.json`'s
/// `final_error_units`): the closed loop of task 1 and its geometrically similar copies (factors
/// 2^k, so every conversion is exact) end in the same nondimensional state, so their errors in
/// robot units and their successes agree, while the SI error (metres, radians and rad/s mixed)
/// grows with the length scale and would fail the 64× copy under the old SI criterion.
#[test]
fn success_in_robot_units_is_invariant_under_scaling() {
    use slipmpc::jobs::{closed_loop_problem, mpc_settings};
    use slipmpc::mpc::{self, LoopMetrics};
    let run = |case: &Case| {
        let s = case.scenario();
        let mut settings = mpc_settings(&s);
        // As in `solve`: the SI defect tolerance is the one setting that is not scale-free.
        settings.controller.planner.defect_tol = 1e3;
        let problem = closed_loop_problem(&s);
        let r = mpc::run(&problem, &settings, &mut Silent).unwrap();
        let m = LoopMetrics::of(&r, &problem.ocp);
        (m, m.success(s.task.tolerance), s.task.tolerance)
    };
    let base = paper();
    let (m0, ok0, tol) = run(&base);
    assert!(ok0, "task 1 fails: {}", m0.final_error_units);
    // The paper's robot: robot units are SI.
    assert_eq!(m0.final_error_units, m0.final_error);
    let mut si_would_fail = false;
    for (kl, km) in [(64.0, 1.0), (1.0 / 16.0, 128.0)] {
        let (m, ok, _) = run(&base.similar(kl, km));
        let gap = (m.final_error_units - m0.final_error_units).abs();
        assert!(
            gap <= 1e-6 * m0.final_error_units,
            "× ({kl}, {km}): {} against {} in robot units",
            m.final_error_units,
            m0.final_error_units
        );
        assert_eq!(ok, ok0, "× ({kl}, {km}): success differs");
        si_would_fail |= m.final_error > tol;
    }
    assert!(si_would_fail, "the SI error should depend on the scale");
}
