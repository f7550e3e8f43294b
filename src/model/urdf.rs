//! A [`RobotSpec`] read from a URDF (text; the caller reads the file) and a mapping that says which
//! joints are wheels, how they group into spin DOFs, which are casters, and the channels.
//!
//! # Algorithm
//!
//! 1. Parse with `urdf-rs`. The base frame is the root link (the link that is no joint's child),
//!    or the mapping's `base`.
//! 2. Pose every link in the base frame by composing the joints' origins from the root
//!    (`R = R_z(yaw) R_y(pitch) R_x(roll)`). Every joint is taken at its zero position; the
//!    joints the mapping does not name (a caster's swivel, sensor mounts) are rigid.
//! 3. **Bodies**: every link with an `<inertial>` mass: its CoM in the base frame, its inertia
//!    tensor rotated to the base frame (`R I Rᵀ`); the yaw inertia about its own CoM is the
//!    tensor's `zz` entry; [`RobotSpec::build`] shifts all of them to the robot's CoM (parallel
//!    axis).
//! 4. **Wheels**: each joint of a mapping DOF (`continuous` or `revolute`). Centre: the joint's
//!    origin. Axis: the joint's axis in the base frame, which must be horizontal (within 1e-3);
//!    the wheel's heading is its plane's direction nearest the body's forward axis (the axis's sign
//!    is ignored: the DOF's rate keeps the paper's sign, `w = −v/r` rolling forward). Radius: the
//!    mapping's `radius` for that joint, else the first `cylinder` or `sphere` collision of the
//!    child link (a mesh or box needs the key). Spin inertia: `aᵀ I a` of the child link's tensor
//!    about the axis `a`. The ground is `z = centre − r`; all wheels must agree on it within 1 mm.
//! 5. **Casters**: each mapping caster joint; the contact is below its child link's origin.
//! 6. **Heights** above that ground for every body (load transfer).

use super::build::{Body, BrakeSpec, CasterSpec, MotorSpec, RobotSpec, WheelSpec};
use super::robot::Floor;
use std::collections::BTreeMap;

/// A spin DOF of the mapping: the wheel joints chained onto it.
#[derive(Debug, Clone, PartialEq)]
pub struct DofMap {
    /// The DOF's name (motors and brakes name it).
    pub name: String,
    /// The wheel joints on it.
    pub joints: Vec<String>,
}

/// Which URDF joints are what (module docs).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct UrdfMapping {
    /// The base link; default the root link.
    pub base: Option<String>,
    /// The spin DOFs and their wheel joints.
    pub dofs: Vec<DofMap>,
    /// The caster joints (their child link touches the ground).
    pub casters: Vec<String>,
    /// Wheel radii by joint name (m), for wheels whose collision is not a cylinder or sphere.
    pub radius: BTreeMap<String, f64>,
    /// Motor channels (their `dof` names a mapping DOF).
    pub motors: Vec<MotorSpec>,
    /// Brake channels.
    pub brakes: Vec<BrakeSpec>,
}

/// A URDF that cannot be read as the mapping says, naming the element.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{element}: {message}")]
pub struct UrdfError {
    /// The element, e.g. ``joint `front_left_wheel` `` or `the URDF`.
    pub element: String,
    /// What is wrong.
    pub message: String,
}

fn fail<T>(element: impl Into<String>, message: impl Into<String>) -> Result<T, UrdfError> {
    Err(UrdfError {
        element: element.into(),
        message: message.into(),
    })
}

type Mat3 = [[f64; 3]; 3];

/// A rigid transform: rotation and translation.
#[derive(Debug, Clone, Copy)]
struct Pose {
    rot: Mat3,
    pos: [f64; 3],
}

fn rpy(r: [f64; 3]) -> Mat3 {
    let (sr, cr) = r[0].sin_cos();
    let (sp, cp) = r[1].sin_cos();
    let (sy, cy) = r[2].sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn apply(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

impl Pose {
    const IDENTITY: Pose = Pose {
        rot: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        pos: [0.0; 3],
    };

    fn then(&self, o: &urdf_rs::Pose) -> Pose {
        let t = apply(&self.rot, o.xyz.0);
        Pose {
            rot: mul(&self.rot, &rpy(o.rpy.0)),
            pos: [self.pos[0] + t[0], self.pos[1] + t[1], self.pos[2] + t[2]],
        }
    }
}

/// Poses of every link in the base frame.
fn link_poses(robot: &urdf_rs::Robot, base: &str) -> Result<BTreeMap<String, Pose>, UrdfError> {
    let mut poses = BTreeMap::new();
    poses.insert(base.to_owned(), Pose::IDENTITY);
    // Breadth-first from the base; a joint whose parent is posed poses its child.
    let mut frontier = vec![base.to_owned()];
    while let Some(parent) = frontier.pop() {
        for j in robot.joints.iter().filter(|j| j.parent.link == parent) {
            if poses.contains_key(&j.child.link) {
                return fail(
                    format!("joint `{}`", j.name),
                    format!(
                        "link `{}` is reached twice (the URDF is not a tree)",
                        j.child.link
                    ),
                );
            }
            let p = poses[&parent].then(&j.origin);
            poses.insert(j.child.link.clone(), p);
            frontier.push(j.child.link.clone());
        }
    }
    Ok(poses)
}

/// The root link: no joint's child.
fn root_link(robot: &urdf_rs::Robot) -> Result<String, UrdfError> {
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !robot.joints.iter().any(|j| j.child.link == *n))
        .collect();
    match roots.as_slice() {
        [one] => Ok((*one).to_owned()),
        [] => fail(
            "the URDF",
            "has no root link (every link is some joint's child)",
        ),
        many => fail(
            "the URDF",
            format!(
                "has several root links ({}); name the base with `base`",
                many.join(", ")
            ),
        ),
    }
}

/// The inertial of `link` in the base frame: (mass, CoM, tensor).
fn inertial(link: &urdf_rs::Link, pose: &Pose) -> (f64, [f64; 3], Mat3) {
    let i = &link.inertial;
    let frame = pose.then(&i.origin);
    let t = &i.inertia;
    let local = [
        [t.ixx, t.ixy, t.ixz],
        [t.ixy, t.iyy, t.iyz],
        [t.ixz, t.iyz, t.izz],
    ];
    let r = frame.rot;
    let rt: Mat3 = std::array::from_fn(|a| std::array::from_fn(|b| r[b][a]));
    (i.mass.value, frame.pos, mul(&mul(&r, &local), &rt))
}

/// Reads `text` (a URDF) with `mapping` into a robot description (module docs). `name` names it.
pub fn read(
    text: &str,
    mapping: &UrdfMapping,
    floor: Floor,
    name: &str,
) -> Result<RobotSpec, UrdfError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError {
        element: "the URDF".to_owned(),
        message: format!("malformed: {e}"),
    })?;
    let base = match &mapping.base {
        Some(b) if robot.links.iter().any(|l| &l.name == b) => b.clone(),
        Some(b) => return fail(format!("base `{b}`"), "no such link in the URDF"),
        None => root_link(&robot)?,
    };
    let poses = link_poses(&robot, &base)?;
    let joint = |name: &str| {
        robot
            .joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(|| UrdfError {
                element: format!("joint `{name}`"),
                message: format!(
                    "named in the scenario but not in the URDF (its joints: {})",
                    joint_names(&robot)
                ),
            })
    };
    let link = |name: &str| robot.links.iter().find(|l| l.name == name);
    let pose_of = |j: &urdf_rs::Joint| {
        poses.get(&j.child.link).copied().ok_or_else(|| UrdfError {
            element: format!("joint `{}`", j.name),
            message: format!("is not connected to the base link `{base}`"),
        })
    };
    let mut wheels = Vec::new();
    let mut ground: Option<(String, f64)> = None;
    for dof in &mapping.dofs {
        for jn in &dof.joints {
            let j = joint(jn)?;
            let element = format!("joint `{jn}`");
            if !matches!(
                j.joint_type,
                urdf_rs::JointType::Continuous | urdf_rs::JointType::Revolute
            ) {
                return fail(
                    element,
                    format!(
                        "is a {:?} joint; a wheel joint is continuous or revolute",
                        j.joint_type
                    ),
                );
            }
            let pose = pose_of(j)?;
            let child = link(&j.child.link).ok_or_else(|| UrdfError {
                element: element.clone(),
                message: format!("its child link `{}` is not in the URDF", j.child.link),
            })?;
            let axis = apply(&pose.rot, j.axis.xyz.0);
            let norm = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
            if norm.is_nan() || norm <= 0.0 || (axis[2] / norm).abs() > 1e-3 {
                return fail(element, format!("its axis {axis:?} in the base frame is not horizontal: not a wheel on the ground"));
            }
            let a = axis.map(|x| x / norm);
            let radius = wheel_radius(jn, child, mapping)?;
            let (_, _, tensor) = inertial(child, &pose);
            let spin: f64 = (0..3)
                .map(|p| (0..3).map(|q| a[p] * tensor[p][q] * a[q]).sum::<f64>())
                .sum();
            // Forward direction of the wheel plane: the axis turned −90° about z, folded forward.
            // (+ 0.0: a heading of −0 prints as 0.)
            let mut heading = (-a[0]).atan2(a[1]) + 0.0;
            if heading > std::f64::consts::FRAC_PI_2 {
                heading -= std::f64::consts::PI;
            } else if heading <= -std::f64::consts::FRAC_PI_2 {
                heading += std::f64::consts::PI;
            }
            let z = pose.pos[2] - radius;
            match &ground {
                Some((other, g)) if (z - g).abs() > 1e-3 => {
                    return fail(element, format!("its wheel touches the ground at z = {z:.4} m, joint `{other}`'s at {g:.4} m: the wheels do not stand on one plane"));
                }
                None => ground = Some((jn.clone(), z)),
                _ => {}
            }
            wheels.push(WheelSpec {
                name: jn.clone(),
                centre: [pose.pos[0], pose.pos[1]],
                radius,
                heading,
                spin_inertia: spin,
                dof: dof.name.clone(),
                body: None,
            });
        }
    }
    let ground_z = ground.map_or(0.0, |g| g.1);
    let mut casters = Vec::new();
    for cn in &mapping.casters {
        let pose = pose_of(joint(cn)?)?;
        casters.push(CasterSpec {
            name: cn.clone(),
            contact: [pose.pos[0], pose.pos[1]],
            body: None,
        });
    }
    let mut bodies = Vec::new();
    for l in &robot.links {
        let Some(pose) = poses.get(&l.name) else {
            continue;
        };
        let (mass, com, tensor) = inertial(l, pose);
        if mass != 0.0 {
            bodies.push(Body {
                name: l.name.clone(),
                mass,
                position: [com[0], com[1]],
                height: Some(com[2] - ground_z),
                yaw_inertia: tensor[2][2],
            });
        }
    }
    Ok(RobotSpec {
        name: name.to_owned(),
        bodies,
        wheels,
        casters,
        motors: mapping.motors.clone(),
        brakes: mapping.brakes.clone(),
        floor,
    })
}

fn joint_names(robot: &urdf_rs::Robot) -> String {
    robot
        .joints
        .iter()
        .map(|j| j.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The radius of wheel joint `jn` (module docs, step 4).
fn wheel_radius(jn: &str, child: &urdf_rs::Link, mapping: &UrdfMapping) -> Result<f64, UrdfError> {
    if let Some(r) = mapping.radius.get(jn) {
        return Ok(*r);
    }
    for c in &child.collision {
        match &c.geometry {
            urdf_rs::Geometry::Cylinder { radius, .. } | urdf_rs::Geometry::Sphere { radius } => {
                return Ok(*radius)
            }
            _ => {}
        }
    }
    let what = match child.collision.first().map(|c| &c.geometry) {
        Some(urdf_rs::Geometry::Mesh { filename, .. }) => format!("a mesh (`{filename}`)"),
        Some(_) => "neither a cylinder nor a sphere".to_owned(),
        None => "missing".to_owned(),
    };
    fail(
        format!("joint `{jn}`"),
        format!("the collision of its link `{}` is {what}: give the wheel's radius as `radius.{jn}` in [robot]", child.name),
    )
}
