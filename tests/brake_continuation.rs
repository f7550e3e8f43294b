//! The brake-gain continuation (`mpc::planner::brake_continuation`): the cold plan of a robot whose
//! shorted-winding brake is stiff for the interval, from a state where the paper's scheme fails.

use slipmpc::jobs::zoo::{cases, load_robots, ZooCase};
use slipmpc::jobs::{ocp_config, planner_settings};
use slipmpc::mpc::{BrakeModel, Planner};
use slipmpc::solver::{Silent, SolverStatus};
use std::path::PathBuf;

fn case(name: &str) -> ZooCase {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/robots");
    let robots = load_robots(&dir).unwrap();
    cases(&robots)
        .into_iter()
        .find(|c| c.name() == name)
        .unwrap_or_else(|| panic!("no zoo case {name}"))
}

#[test]
fn the_turtlebot_skid_that_stalls_the_papers_scheme_converges_by_continuation() {
    // `slipmpc zoo`'s TurtleBot3 Burger icy point task (μ 0.15/0.1; from a skid: body at rest,
    // wheels spinning at 1/τ), its datasheet brake under fast PWM (stiff_blend): the brake's
    // stiffness for the interval h K_b/I_s is 18.7 (the paper's robot: 0.25).
    let c = case("turtlebot3-burger-icy-point");
    let s = &c.scenario;
    let settings = planner_settings(s);
    let config = ocp_config(s);
    assert_eq!(
        settings.brake_model.resolve(&config),
        BrakeModel::StiffBlend
    );
    let stiffness = config.step() * s.robot.brake_gain / s.robot.spin_inertia();
    assert!(stiffness > 10.0, "h K_b / I_s = {stiffness}");

    // The paper's scheme from the zero guess: measured stalled after 380 iterations (and its rescue
    // schemes after 1701 in all, before the continuation existed).
    let mut planner = Planner::new(config, &settings).unwrap();
    // Stiffer than `first_above` (10): the cold plans run the continuation before the paper's scheme.
    assert!(planner.brake_continuation_first(&settings));
    let paper = planner.solve_scheme(&settings.scheme, &mut Silent).unwrap();

    // The continuation: the scheme with the brake softened to h K_0/I_s = 2, α lifted, the hard
    // stage with the datasheet brake. Measured 77 iterations (50 + 27).
    let plan = planner
        .solve_brake_continuation(&settings, &mut Silent)
        .unwrap()
        .expect("the continuation applies to a stiff brake");
    assert_eq!(plan.status(), SolverStatus::Converged);
    assert!(
        plan.result.iterations <= 200,
        "{} iterations",
        plan.result.iterations
    );
    // A plan of the real robot (the solver's tolerance on the defects, robot units) …
    assert!(plan.unit_defect <= 1e-9, "defect {:e}", plan.unit_defect);
    // … that reaches the target: the objective bounds the terminal error in robot units,
    // J ≥ c0 e² with c0 = 1e4 (the weights are in robot units), and e is measured directly.
    let (nodes, _) = planner.transcription().unpack(&plan.x);
    let units = slipmpc::model::Units::of(&s.robot);
    let e = slipmpc::model::distance_in_units(
        nodes.last().unwrap(),
        &s.task.target,
        &s.task.free,
        &units,
    );
    assert!(e < 0.01, "final error {e} robot units");
    assert!(
        1e4 * e * e <= plan.objective * (1.0 + 1e-9),
        "J {} e {e}",
        plan.objective
    );
    // … at a cost no worse than where the paper's scheme stopped when that did not converge.
    if paper.status() != SolverStatus::Converged {
        assert!(
            plan.objective <= paper.objective,
            "{} > {}",
            plan.objective,
            paper.objective
        );
    }
    // The planner's problem has the datasheet brake again afterwards.
    assert_eq!(
        planner.transcription().config().params.brake_gain,
        s.robot.brake_gain
    );
}

#[test]
fn the_continuation_leaves_a_soft_brake_alone() {
    // The paper's robot (h K_b/I_s = 0.25): not stiff, nothing to continue, so its cold plans (and
    // J = 89.146829 / 99.274912) are those of the paper's scheme and rescues as before.
    let c = case("paper-dry-point");
    let s = &c.scenario;
    let settings = planner_settings(s);
    let mut planner = Planner::new(ocp_config(s), &settings).unwrap();
    let none = planner
        .solve_brake_continuation(&settings, &mut Silent)
        .unwrap();
    assert!(none.is_none());
    assert!(!planner.brake_continuation_first(&settings));
    // Off when the settings say so, on the stiff Burger too.
    let c = case("turtlebot3-burger-dry-point");
    let mut off = planner_settings(&c.scenario);
    off.brake_continuation = None;
    let mut planner = Planner::new(ocp_config(&c.scenario), &off).unwrap();
    assert!(planner
        .solve_brake_continuation(&off, &mut Silent)
        .unwrap()
        .is_none());
}
