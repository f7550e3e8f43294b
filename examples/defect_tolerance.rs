//! Warm-step iterations of zoo cases under the planner's defect tolerance (`PlannerSettings::defect_tol`,
//! robot units): the old SI tolerance 1e-8 expressed in robot units, then 1e-8, 1e-7 and 1e-6.
//! Median and sum of the iterations of the steps after step 0 of each closed loop.
//!
//! ```sh
//! cargo run --release --example defect_tolerance -- kobuki burger waffle   # case-name filters
//! ```

use slipmpc::jobs::zoo::{cases, load_robots};
use slipmpc::jobs::{controller_settings, ocp_config};
use slipmpc::mpc::Controller;
use slipmpc::ocp::Scaling;
use slipmpc::sim::{self, Plant};
fn main() {
    // The robot files' zoo cases whose name contains one of the arguments.
    let robots = load_robots(std::path::Path::new("scenarios/robots")).unwrap();
    let filt: Vec<String> = std::env::args().skip(1).collect();
    for case in cases(&robots) {
        if !filt.iter().any(|f| case.name().contains(f.as_str())) {
            continue;
        }
        let s = &case.scenario;
        let sc = Scaling::of(&s.robot);
        let minrow = sc.rows.iter().copied().fold(f64::INFINITY, f64::min);
        let old = (0..8)
            .map(|i| 1e-8 / sc.defect_to_si(i, 1.0))
            .fold(f64::INFINITY, f64::min);
        let mut line = format!("{:32}", case.name());
        for tol in [old / minrow, 1e-8, 1e-7, 1e-6] {
            let mut cs = controller_settings(s);
            cs.planner.defect_tol = tol;
            let mut c = Controller::new(&ocp_config(s), &cs).unwrap();
            let mut robot =
                Plant::new(s.plant, s.task.initial_state, sim::Settings::default()).unwrap();
            let mut its = Vec::new();
            for _ in 0..c.steps().unwrap() {
                let cmd = c.step(robot.time(), &robot.state()).unwrap();
                its.push(cmd.iterations);
                robot.run(cmd.phases()).unwrap();
            }
            let mut w = its[1..].to_vec();
            w.sort();
            line += &format!(
                " tol {:.1e}: med {:3} sum {:5} |",
                tol,
                w[w.len() / 2],
                w.iter().sum::<usize>()
            );
        }
        println!("{line}");
    }
}
