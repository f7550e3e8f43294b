//! Helpers shared by the integration tests: the source tree, scratch folders, a sweep folder's
//! outputs without their timings (what must be equal between two executions of one sweep), a
//! small deterministic random generator, a robot far from the paper's in size, and rolling states.

// Each test crate uses its own subset.
#![allow(dead_code)]

pub mod defects;
pub mod derivatives;
pub mod robots;

use std::path::{Path, PathBuf};

/// The source tree.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh, empty scratch folder named after the test, `kind` and this process.
pub fn tmp(kind: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("slipmpc-{kind}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `runs.csv` without its timing columns (the last ones).
pub fn csv_without_timings(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let timing = slipmpc::sweep::TIMING_COLUMNS;
    let header = text.lines().next().unwrap();
    assert!(header.ends_with(&timing.join(",")), "{header}");
    text.lines()
        .map(|l| l.rsplitn(timing.len() + 1, ',').last().unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

/// `sweep.json` up to its `timing` block (the last key).
pub fn json_without_timings(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("sweep.json")).unwrap();
    let at = text.find("\"timing\"").expect("timing block");
    text[..at].to_owned()
}

/// Small deterministic generator for random-input tests (xorshift64*).
pub struct Rng(pub u64);

impl Rng {
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// A Pioneer-3DX-sized robot (`scenarios/robots/pioneer-3dx.toml`) on a wet floor: units far from
/// the paper's robot's.
pub fn pioneer() -> slipmpc::model::Params {
    slipmpc::model::Params {
        body_mass: 8.0,
        wheel_mass: 0.5,
        half_track: 0.165,
        wheel_radius: 0.0975,
        body_inertia: 0.235,
        wheel_inertia: 0.0024,
        torque_limit: 5.0,
        brake_gain: 0.41,
        mu_static: 0.4,
        mu_dynamic: 0.3,
        ..slipmpc::model::Params::default()
    }
}

/// A state with both wheels rolling: pose, body speed `vx`, yaw rate `om`, wheels matching
/// (`v_r = 0`).
pub fn rolling(
    p: &slipmpc::model::Params,
    pose: [f64; 3],
    vx: f64,
    om: f64,
) -> [f64; slipmpc::model::NX] {
    let (l, r) = (p.half_track, p.wheel_radius);
    [
        pose[0],
        pose[1],
        pose[2],
        vx,
        0.0,
        om,
        -(vx + l * om) / r,
        -(vx - l * om) / r,
    ]
}

/// The TurtleBot3 Burger of `scenarios/robots/turtlebot3-burger.toml` with the brake gain
/// `brake_gain` on the paper's floor (μ_s 0.7, μ_d 0.6). Its motor's shorted winding is
/// [`BURGER_SHORTED_GAIN`].
pub fn burger(brake_gain: f64) -> slipmpc::model::Params {
    slipmpc::model::Params {
        body_mass: 0.826,
        wheel_mass: 0.0285,
        half_track: 0.08,
        wheel_radius: 0.033,
        body_inertia: 0.00201,
        wheel_inertia: 2.07e-5,
        gear_ratio: 258.5,
        rotor_inertia: 5e-9,
        torque_limit: 1.4,
        brake_gain,
        mu_static: 0.7,
        mu_dynamic: 0.6,
        ..slipmpc::model::Params::default()
    }
}

/// The XL430-W250's shorted-winding gain, stall torque / no-load speed = 1.4 N m / 57 rpm
/// (MODEL.md §7): 0.2345 N m s.
pub const BURGER_SHORTED_GAIN: f64 = 1.4 / (57.0 * std::f64::consts::PI / 30.0);
