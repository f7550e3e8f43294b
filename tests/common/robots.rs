//! Hand-built test robots: massless wheels of radius 0.1 m and spin inertia 0.01 kg m² on two spin
//! DOFs (one motor each, one brake over both, K_b = 1, saturation 10 N m), a chassis of yaw inertia
//! 1 kg m², the paper's floor (μ_s 0.7, μ_d 0.6, g 9.8).

use slipmpc::model::build::{Body, BrakeSpec, CasterSpec, MotorSpec, RobotSpec, WheelSpec};
use slipmpc::model::robot::{Floor, Robot};

/// A test wheel at `centre` (base frame) on spin DOF `dof`.
pub fn wheel(name: &str, centre: [f64; 2], dof: &str) -> WheelSpec {
    WheelSpec {
        name: name.to_owned(),
        centre,
        radius: 0.1,
        heading: 0.0,
        spin_inertia: 0.01,
        dof: dof.to_owned(),
        body: None,
    }
}

/// A ball caster touching the ground at `contact`.
pub fn caster(name: &str, contact: [f64; 2]) -> CasterSpec {
    CasterSpec {
        name: name.to_owned(),
        contact,
        body: None,
    }
}

/// The chassis and the contacts of a test robot.
pub struct TestRobot<'a> {
    /// Name.
    pub name: &'a str,
    /// Chassis mass (kg).
    pub mass: f64,
    /// Chassis CoM in the base frame (m).
    pub com: [f64; 2],
    /// Chassis CoM height (m), if any.
    pub height: Option<f64>,
    /// The wheels.
    pub wheels: Vec<WheelSpec>,
    /// The casters.
    pub casters: Vec<CasterSpec>,
    /// The two spin DOFs' names.
    pub dofs: [&'a str; 2],
    /// Both motors' torque limit (N m).
    pub torque_limit: f64,
}

impl TestRobot<'_> {
    /// The robot (module docs for the fixed parts).
    pub fn build(self) -> Robot {
        let motor = |dof: &str| MotorSpec {
            name: dof.to_owned(),
            dof: dof.to_owned(),
            torque_limit: self.torque_limit,
            gear_ratio: 1.0,
            rotor_inertia: 0.0,
        };
        RobotSpec {
            name: self.name.to_owned(),
            bodies: vec![Body {
                name: "chassis".to_owned(),
                mass: self.mass,
                position: self.com,
                height: self.height,
                yaw_inertia: 1.0,
            }],
            motors: vec![motor(self.dofs[0]), motor(self.dofs[1])],
            brakes: vec![BrakeSpec {
                name: "brake".to_owned(),
                dofs: self.dofs.iter().map(|d| d.to_string()).collect(),
                gain: 1.0,
                saturation: 10.0,
            }],
            wheels: self.wheels,
            casters: self.casters,
            floor: Floor {
                mu_static: 0.7,
                mu_dynamic: 0.6,
                gravity: 9.8,
            },
        }
        .build()
        .unwrap()
    }
}
