//! The robot zoo (`scenarios/robots/`): every robot's plant against the analytic stick time and the
//! energy balance at its own scale, and a CI-sized subset of `slipmpc zoo`.

mod common;
use common::Rng;

use slipmpc::jobs::zoo::{cases, load_robots, run_case, FLOORS};
use slipmpc::model::{slip_velocities, Mode, Params, Units};
use slipmpc::scenario::Scenario;
use slipmpc::sim::{Phase, Plant, Settings};
use std::path::PathBuf;

fn robots() -> Vec<(String, Scenario)> {
    load_robots(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/robots")).unwrap()
}

#[test]
fn the_zoo_has_the_platforms_the_robots_issue_names() {
    let names: Vec<String> = robots().into_iter().map(|(n, _)| n).collect();
    for want in [
        "paper",
        "turtlebot3-burger",
        "turtlebot3-waffle",
        "kobuki",
        "pioneer-3dx",
        "jackal",
        "husky",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} missing: {names:?}");
    }
    // Robots span two decades of size and three of spin inertia.
    let units: Vec<Units> = robots().iter().map(|(_, s)| Units::of(&s.robot)).collect();
    let (lo, hi) = units.iter().fold((f64::MAX, 0.0f64), |(a, b), u| {
        (a.min(u.mass), b.max(u.mass))
    });
    assert!(hi / lo > 50.0, "mass units {lo} … {hi}");
}

#[test]
fn every_robot_sticks_at_its_analytic_time_on_every_floor() {
    // From rest with both wheels spinning at w0 and no torque, both wheels slide backwards-spinning
    // against the floor: vx' = −2 μ_d N/m, w' = −μ_d N r/I_s, so the slip r w0 + vx falls at
    // μ_d N (2/m + r²/I_s) and stops at t* = r w0 / (μ_d N (2/m + r²/I_s)), when both wheels roll.
    for (name, s) in robots() {
        for floor in FLOORS {
            let p = Params {
                mu_static: floor.mu_static,
                mu_dynamic: floor.mu_dynamic,
                ..s.robot
            };
            let u = Units::of(&p);
            let w0 = u.rate();
            let z0 = [0.0, 0.0, 0.3, 0.0, 0.0, 0.0, w0, w0];
            let mut plant = Plant::new(p, z0, Settings::default()).unwrap();
            let rate = p.sliding_force()
                * (2.0 / p.total_mass() + p.wheel_radius.powi(2) / p.spin_inertia());
            let t_star = p.wheel_radius * w0 / rate;
            plant
                .advance(&Phase::motor(3.0 * t_star, [0.0; 2]))
                .unwrap();
            let ev = plant.events();
            assert_eq!(ev.len(), 2, "{name} {}: {ev:?}", floor.name);
            for e in ev {
                assert_eq!((e.from, e.to), (Mode::Sliding, Mode::Rolling));
                // The witness fires δ/rate early (δ = 1e-10 in velocity units), localised to 1e-12 τ.
                assert!(
                    (e.t - t_star).abs() < 1e-9 * u.time,
                    "{name} {}: stick at {} s, analytic {t_star} s",
                    floor.name,
                    e.t
                );
            }
            let z = plant.state();
            let vx = -2.0 * p.sliding_force() / p.total_mass() * t_star;
            assert!(
                (z[3] - vx).abs() < 1e-9 * u.velocity(),
                "{name}: vx {} vs {vx}",
                z[3]
            );
        }
    }
}

#[test]
fn every_robot_balances_energy_over_random_inputs() {
    for (name, s) in robots() {
        let p = Params {
            mu_static: 0.4,
            mu_dynamic: 0.3,
            ..s.robot
        };
        let u = Units::of(&p);
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ name.len() as u64);
        let w = u.rate();
        let mut plant = Plant::new(
            p,
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, w, -2.0 * w],
            Settings::default(),
        )
        .unwrap();
        let mut phases = Vec::new();
        let mut t = 0.0;
        while t < 6.0 * u.time {
            let d = (0.005 + 0.3 * rng.next()) * u.time;
            let umax = p.torque_limit;
            phases.push(if rng.next() < 0.35 {
                Phase::brake(d)
            } else {
                Phase::motor(
                    d,
                    [
                        umax * (2.0 * rng.next() - 1.0),
                        umax * (2.0 * rng.next() - 1.0),
                    ],
                )
            });
            t += d;
        }
        plant.run(&phases).unwrap();
        let q = plant.quadratures();
        let work = q.work_torque.abs() + q.work_friction.abs();
        let scale = work.max(u.torque());
        let res = plant.energy_residual();
        assert!(
            res.abs() < 1e-9 * scale,
            "{name}: residual {res:e} J of |work| {work:e} J"
        );
        let ev = plant.events();
        assert!(
            ev.iter().any(|e| e.to == Mode::Rolling) && ev.iter().any(|e| e.to == Mode::Sliding),
            "{name}: {} events, not both directions",
            ev.len()
        );
        for smp in plant.samples() {
            for i in 0..2 {
                if smp.modes[i] == Mode::Rolling {
                    let v = slip_velocities(&p, &smp.z)[i];
                    assert!(
                        v[0].abs().max(v[1].abs()) < 1e-11 * u.velocity(),
                        "{name} t {}: rolling wheel {i} slips {v:?}",
                        smp.t
                    );
                }
            }
        }
    }
}

#[test]
fn a_ci_sized_zoo_subset_solves_and_succeeds() {
    let all = cases(&robots());
    let out = std::env::temp_dir().join(format!("slipmpc-zoo-test-{}", std::process::id()));
    let pick = [
        "paper-icy-line",
        "turtlebot3-burger-dry-line",
        "pioneer-3dx-wet-point",
        "husky-dry-line",
    ];
    for name in pick {
        let case = all.iter().find(|c| c.name() == name).expect(name);
        let row = run_case(case, &out, false, "as written").unwrap();
        assert!(row.converged, "{name}: open loop did not converge");
        assert!(
            row.open_max_defect <= slipmpc::mpc::PlannerSettings::default().defect_tol,
            "{name}: defect {}",
            row.open_max_defect
        );
        assert!(
            row.success,
            "{name}: final error {} (robot units)",
            row.final_error
        );
        assert_eq!(row.fallbacks, 0, "{name}");
        assert!(out.join(name).join("summary.json").is_file());
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_rescue_schemes_solve_what_the_papers_scheme_does_not() {
    // Zoo cases of the TurtleBot3 Waffle (strong servos for its grip, a brake time constant of
    // 0.005 τ): the hard stage of the paper's scheme stalls; a rescue scheme converges.
    let all = cases(&robots());
    let mut rescued_any = 0;
    for name in ["turtlebot3-waffle-dry-point", "turtlebot3-waffle-wet-line"] {
        let s = &all.iter().find(|c| c.name() == name).expect(name).scenario;
        let cfg = slipmpc::jobs::ocp_config(s);
        // The blend: with the Waffle's shorted-winding brake `auto` picks the pulse form under
        // `pwm`, whose plain scheme converges on these cases (208 and 655 iterations).
        let settings = slipmpc::mpc::PlannerSettings {
            brake_model: slipmpc::mpc::BrakeModel::Blend,
            ..slipmpc::jobs::planner_settings(s)
        };
        let solve = |settings: &slipmpc::mpc::PlannerSettings| {
            // A planner each (one planner would do: a cold solve carries nothing from the
            // planner's history, `tests/determinism.rs`).
            let mut planner = slipmpc::mpc::Planner::new(cfg, settings).unwrap();
            planner
                .solve_cold(settings, &mut slipmpc::solver::Silent)
                .unwrap()
        };
        let rescued = solve(&settings);
        assert_eq!(
            rescued.status(),
            slipmpc::solver::SolverStatus::Converged,
            "{name}"
        );
        assert!(
            rescued.unit_defect <= settings.defect_tol,
            "{name}: {}",
            rescued.unit_defect
        );
        let plain = solve(&slipmpc::mpc::PlannerSettings {
            rescue: Vec::new(),
            ..settings.clone()
        });
        eprintln!(
            "{name}: plain {:?} in {}, with rescue {} iterations",
            plain.status(),
            plain.result.iterations,
            rescued.result.iterations
        );
        if plain.status() != slipmpc::solver::SolverStatus::Converged {
            assert!(rescued.result.iterations > plain.result.iterations);
            rescued_any += 1;
        }
    }
    assert!(rescued_any > 0, "no case needed a rescue");
}
