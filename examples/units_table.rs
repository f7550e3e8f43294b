//! Each robot file's parameters in its own units (diagnostics).
use slipmpc::jobs::zoo::load_robots;
use slipmpc::model::Units;
fn main() {
    for (name, s) in load_robots(std::path::Path::new("scenarios/robots")).unwrap() {
        let p = s.robot;
        let u = Units::of(&p);
        let q = u.params_to_unit(&p);
        let is = q.spin_inertia();
        let n = (q.body_mass / 2.0 + q.wheel_mass) * q.gravity;
        let grip = q.mu_dynamic * n * q.wheel_radius;
        let m = q.body_mass + 2.0 * q.wheel_mass;
        println!(
            "{name:20} L {:.3} M {:.3} T {:.3} | r {:.3} Is {:.3e} mr2/Is {:.2} I {:.3e} umax {:.3} grip {:.3} umax/grip {:.1} Kb {:.3e} tb {:.2e} h {:.3}",
            u.length, u.mass, u.time, q.wheel_radius, is, m * q.wheel_radius.powi(2) / is,
            q.body_inertia + 2.0*q.wheel_inertia, q.torque_limit, grip, q.torque_limit / grip,
            q.brake_gain, is / q.brake_gain, s.task.horizon / s.task.intervals as f64 / u.time
        );
    }
}
