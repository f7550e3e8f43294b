//! Reference trajectories for tracking: a CSV file or a built-in shape, sampled in time.
//!
//! A reference is a list of samples `(t, x, y, θ, vx, ω)` with strictly increasing `t`, linearly
//! interpolated in between and held constant outside `[t_first, t_last]`. `θ` is unwrapped (no jumps
//! of more than π between samples), so a reference that turns several times is continuous.
//!
//! # CSV (`[task] reference = "file.csv"`)
//! A header row naming the columns `t,x,y,theta` (any order, extra columns ignored) and optionally
//! `vx,omega`. Without `vx` (`omega`) the forward speed (turn rate) is taken from the pose by finite
//! differences between consecutive samples, `vx = (Δx cos θ + Δy sin θ)/Δt`, `ω = Δθ/Δt` (forward
//! differences, the last sample repeating the previous value).
//!
//! # Built-in shapes (`[task] reference = { shape = "…", … }`)
//! Each starts at the origin, at `t = 0`, heading along `+x` unless said otherwise, and is sampled
//! every [`SHAPE_SAMPLE`] seconds from its analytic position `p(t)`, with `θ = atan2(ẏ, ẋ)`,
//! `vx = |ṗ|`, `ω = (ẋ ÿ − ẏ ẍ)/|ṗ|²`:
//! * `circle`: `radius` (m, default 2), `speed` (m/s, default 1); counter-clockwise about
//!   `(0, radius)`; lateral acceleration `speed²/radius`;
//! * `figure8`: `size` (m, default 2) and `period` (s, default 20): `x = size sin(2πt/P)`,
//!   `y = (size/2) sin(4πt/P)` (the lemniscate of Gerono scaled, heading 45° at the start);
//! * `curvature_eight`: `length` (m, default 60, the lap length `P`) and `speed` (m/s, default 1):
//!   a figure-eight at constant speed `v` whose curvature is sinusoidal in arc length,
//!   `κ(s) = κ̂ sin(2πs/P)`, `κ̂ = 2π j₀/P` with `j₀ = 2.404825…` the first zero of the Bessel
//!   function `J₀`. The heading is `θ(s) = j₀ (1 − cos φ)`, `φ = 2πs/P`, and by Jacobi–Anger
//!   `p(s) = ∫ e^{iθ} ds = (P/π) e^{i j₀} Σ_{n≥1} (−i)ⁿ Jₙ(j₀) sin(nφ)/n` (the `J₀(j₀) φ` term
//!   vanishes: each lobe closes at the centre, `p(P/2) = p(P) = 0`; it turns by `2 j₀ = 276°`). The
//!   lateral acceleration `v² κ̂ sin φ` and the yaw acceleration `v² κ̂ (2π/P) cos φ` are in
//!   quadrature: a robot needs at most `max(m/2, I/(2L) · 2π/P) · v² κ̂` of friction per wheel, so
//!   unlike `figure8` (whose changing speed adds longitudinal and yaw demands to a lateral one that
//!   is still large) the shape can run close to a floor's grip;
//! * `lane_change`: `speed` (m/s, default 1), `offset` (m, default 1), `length` (m, default 4),
//!   `start` (m, default 2): straight along `+x`, with `y` rising as `offset (1 − cos(π s))/2`,
//!   `s = (x − start)/length` over `[0, 1]`.
//!
//! A shape is sampled up to its `until` time, which the scenario sets to the run's duration plus
//! the prediction horizon.

use crate::model::{Params, NX};
use serde::Deserialize;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Sample spacing of the built-in shapes (s).
pub const SHAPE_SAMPLE: f64 = 0.01;

/// Why a reference could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    /// The file could not be read or is not CSV.
    #[error("reference {}: {message}", file.display())]
    File {
        /// The file.
        file: PathBuf,
        /// The reader's message.
        message: String,
    },
    /// A required column is missing from the header.
    #[error("reference {}: missing column `{column}` (the header needs t,x,y,theta; vx,omega optional)", file.display())]
    MissingColumn {
        /// The file.
        file: PathBuf,
        /// The column.
        column: &'static str,
    },
    /// A value is not a finite number, or the times are not strictly increasing.
    #[error("reference {}: row {row} (line {}), column `{column}`: {reason}", file.display(), row + 1)]
    Value {
        /// The file.
        file: PathBuf,
        /// Data row, 1-based (the header is line 1).
        row: usize,
        /// The column.
        column: &'static str,
        /// What is wrong with the value.
        reason: String,
    },
    /// Fewer than two samples.
    #[error("reference {}: needs at least two samples", file.display())]
    TooShort {
        /// The file.
        file: PathBuf,
    },
    /// A shape parameter is out of range.
    #[error("reference shape `{shape}`: `{field}` = {value}: {reason}")]
    Shape {
        /// The shape.
        shape: &'static str,
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: f64,
        /// Why it was rejected.
        reason: &'static str,
    },
}

/// A built-in shape as written in a scenario.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A circle from the origin heading along `x`, turning left: `(R sin(vt/R), R (1 − cos(vt/R)))`.
    Circle {
        /// Radius (m); default 2.
        #[serde(default = "two")]
        radius: f64,
        /// Speed along it (m/s); default 1.
        #[serde(default = "one")]
        speed: f64,
    },
    /// A figure eight `(a sin ωt, (a/2) sin 2ωt)`, `ω = 2π / period`.
    #[serde(rename = "figure8")]
    Figure8 {
        /// `a` (m); default 2.
        #[serde(default = "two")]
        size: f64,
        /// Period of one eight (s); default 20.
        #[serde(default = "twenty")]
        period: f64,
    },
    /// A figure-eight at constant speed whose curvature is sinusoidal in arc length (see the
    /// module docs).
    CurvatureEight {
        /// Lap length (m); default 60.
        #[serde(default = "sixty")]
        length: f64,
        /// Speed along it (m/s); default 1.
        #[serde(default = "one")]
        speed: f64,
    },
    /// A lane change at constant speed along `x`: `y` rises by a half cosine from 0 to `offset`
    /// over `x ∈ [start, start + length]`.
    LaneChange {
        /// Speed (m/s); default 1.
        #[serde(default = "one")]
        speed: f64,
        /// Lateral offset of the new lane (m); default 1.
        #[serde(default = "one")]
        offset: f64,
        /// Length of the change along the road (m); default 4.
        #[serde(default = "four")]
        length: f64,
        /// Where the change starts along the road (m); default 2.
        #[serde(default = "two")]
        start: f64,
    },
}

fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn four() -> f64 {
    4.0
}
fn twenty() -> f64 {
    20.0
}
fn sixty() -> f64 {
    60.0
}

/// The first zero of the Bessel function `J₀`.
pub const J0_FIRST_ZERO: f64 = 2.404_825_557_695_773;

/// `Jₙ(x)` by its power series `Σ_k (−1)^k (x/2)^{2k+n} / (k! (k+n)!)` (accurate to roundoff for
/// `|x| ≲ 5`, the range used here).
fn bessel_j(n: u32, x: f64) -> f64 {
    let h = 0.5 * x;
    let mut term = (1..=n).fold(1.0, |t, k| t * h / f64::from(k));
    let mut sum = term;
    for k in 1..60 {
        term *= -h * h / (f64::from(k) * f64::from(k + n));
        sum += term;
        if term.abs() < 1e-18 * sum.abs() {
            break;
        }
    }
    sum
}

/// Position, velocity and acceleration of a curve at time `t`.
type Kinematics = ([f64; 2], [f64; 2], [f64; 2]);

impl Shape {
    /// The shape's name in scenarios.
    pub fn name(&self) -> &'static str {
        match self {
            Shape::Circle { .. } => "circle",
            Shape::Figure8 { .. } => "figure8",
            Shape::CurvatureEight { .. } => "curvature_eight",
            Shape::LaneChange { .. } => "lane_change",
        }
    }

    fn check(&self) -> Result<(), ReferenceError> {
        let shape = self.name();
        let fields: &[(&'static str, f64, bool)] = match *self {
            Shape::Circle { radius, speed } => &[("radius", radius, true), ("speed", speed, true)],
            Shape::Figure8 { size, period } => &[("size", size, true), ("period", period, true)],
            Shape::CurvatureEight { length, speed } => {
                &[("length", length, true), ("speed", speed, true)]
            }
            Shape::LaneChange {
                speed,
                offset,
                length,
                start,
            } => &[
                ("speed", speed, true),
                ("offset", offset, false),
                ("length", length, true),
                ("start", start, false),
            ],
        };
        for &(field, value, positive) in fields {
            if !value.is_finite() || (positive && value <= 0.0) {
                let reason = if positive {
                    "must be a positive finite number"
                } else {
                    "must be a finite number"
                };
                return Err(ReferenceError::Shape {
                    shape,
                    field,
                    value,
                    reason,
                });
            }
        }
        Ok(())
    }

    /// `p(t)`, `ṗ(t)`, `p̈(t)`.
    fn kinematics(&self, t: f64) -> Kinematics {
        match *self {
            Shape::Circle { radius, speed } => {
                let (s, c) = (speed * t / radius).sin_cos();
                let w = speed / radius;
                (
                    [radius * s, radius * (1.0 - c)],
                    [speed * c, speed * s],
                    [-speed * w * s, speed * w * c],
                )
            }
            Shape::Figure8 { size, period } => {
                let w = 2.0 * PI / period;
                let (s1, c1) = (w * t).sin_cos();
                let (s2, c2) = (2.0 * w * t).sin_cos();
                (
                    [size * s1, 0.5 * size * s2],
                    [size * w * c1, size * w * c2],
                    [-size * w * w * s1, -2.0 * size * w * w * s2],
                )
            }
            Shape::CurvatureEight { length, speed } => {
                let phi = 2.0 * PI * speed * t / length;
                let theta = J0_FIRST_ZERO * (1.0 - phi.cos());
                let kappa = 2.0 * PI * J0_FIRST_ZERO / length * phi.sin();
                // p = (P/π) e^{i j₀} Σ (−i)ⁿ Jₙ(j₀) sin(nφ)/n; (−i)ⁿ cycles 1 → −i → −1 → i.
                let (mut re, mut im) = (0.0, 0.0);
                for n in 1..=30u32 {
                    let c = bessel_j(n, J0_FIRST_ZERO) * (f64::from(n) * phi).sin() / f64::from(n);
                    match n % 4 {
                        0 => re += c,
                        1 => im -= c,
                        2 => re -= c,
                        _ => im += c,
                    }
                }
                let (sa, ca) = J0_FIRST_ZERO.sin_cos();
                let k = length / PI;
                let (st, ct) = theta.sin_cos();
                let a = speed * speed * kappa;
                (
                    [k * (ca * re - sa * im), k * (sa * re + ca * im)],
                    [speed * ct, speed * st],
                    [-a * st, a * ct],
                )
            }
            Shape::LaneChange {
                speed,
                offset,
                length,
                start,
            } => {
                let x = speed * t;
                let s = (x - start) / length;
                let (y, dy, ddy) = if (0.0..=1.0).contains(&s) {
                    let k = PI / length;
                    let (sn, cs) = (PI * s).sin_cos();
                    (
                        0.5 * offset * (1.0 - cs),
                        0.5 * offset * k * sn * speed,
                        0.5 * offset * k * k * cs * speed * speed,
                    )
                } else if s > 1.0 {
                    (offset, 0.0, 0.0)
                } else {
                    (0.0, 0.0, 0.0)
                };
                ([x, y], [speed, dy], [0.0, ddy])
            }
        }
    }
}

/// A reference trajectory: samples `(t, [x, y, θ, vx, ω])`, `t` strictly increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    t: Vec<f64>,
    q: Vec<[f64; 5]>,
}

impl Reference {
    /// A reference from samples (θ is unwrapped here).
    fn from_samples(t: Vec<f64>, mut q: Vec<[f64; 5]>) -> Self {
        for i in 1..q.len() {
            let d = q[i][2] - q[i - 1][2];
            q[i][2] = q[i - 1][2] + (d + PI).rem_euclid(2.0 * PI) - PI;
        }
        Self { t, q }
    }

    /// A built-in shape sampled on `[0, until]`.
    pub fn shape(shape: &Shape, until: f64) -> Result<Self, ReferenceError> {
        shape.check()?;
        let n = (until.max(0.0) / SHAPE_SAMPLE).ceil() as usize + 1;
        let (mut t, mut q) = (Vec::with_capacity(n + 1), Vec::with_capacity(n + 1));
        for i in 0..=n.max(1) {
            let ti = i as f64 * SHAPE_SAMPLE;
            let (p, v, a) = shape.kinematics(ti);
            let speed = v[0].hypot(v[1]);
            let omega = (v[0] * a[1] - v[1] * a[0]) / (speed * speed);
            t.push(ti);
            q.push([p[0], p[1], v[1].atan2(v[0]), speed, omega]);
        }
        Ok(Self::from_samples(t, q))
    }

    /// Reads a CSV reference (see the module documentation).
    pub fn from_csv(file: &Path) -> Result<Self, ReferenceError> {
        let text = std::fs::read_to_string(file).map_err(|e| ReferenceError::File {
            file: file.to_owned(),
            message: e.to_string(),
        })?;
        Self::parse_csv(&text, file)
    }

    /// Parses CSV text; `file` names it in errors.
    pub fn parse_csv(text: &str, file: &Path) -> Result<Self, ReferenceError> {
        let csv_err = |e: csv::Error| ReferenceError::File {
            file: file.to_owned(),
            message: e.to_string(),
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let header = reader.headers().map_err(csv_err)?.clone();
        let find = |name: &str| header.iter().position(|h| h == name);
        const NAMES: [&str; 6] = ["t", "x", "y", "theta", "vx", "omega"];
        let mut cols = [None; 6];
        for (i, name) in NAMES.iter().enumerate() {
            cols[i] = find(name);
            if i < 4 && cols[i].is_none() {
                return Err(ReferenceError::MissingColumn {
                    file: file.to_owned(),
                    column: NAMES[i],
                });
            }
        }
        let (mut t, mut q) = (Vec::new(), Vec::new());
        for (r, record) in reader.records().enumerate() {
            let record = record.map_err(csv_err)?;
            let row = r + 1;
            let mut v = [f64::NAN; 6];
            for (i, col) in cols.iter().enumerate() {
                let Some(c) = *col else { continue };
                let bad = |reason: String| ReferenceError::Value {
                    file: file.to_owned(),
                    row,
                    column: NAMES[i],
                    reason,
                };
                let cell = record.get(c).unwrap_or("");
                v[i] = cell
                    .parse::<f64>()
                    .map_err(|_| bad(format!("`{cell}` is not a number")))?;
                if !v[i].is_finite() {
                    return Err(bad(format!("{} is not finite", v[i])));
                }
            }
            if let Some(&last) = t.last() {
                if v[0] <= last {
                    return Err(ReferenceError::Value {
                        file: file.to_owned(),
                        row,
                        column: "t",
                        reason: format!("{} does not increase (previous row: {last})", v[0]),
                    });
                }
            }
            t.push(v[0]);
            q.push([v[1], v[2], v[3], v[4], v[5]]);
        }
        if t.len() < 2 {
            return Err(ReferenceError::TooShort {
                file: file.to_owned(),
            });
        }
        let mut reference = Self::from_samples(t, q);
        reference.fill_velocities(cols[4].is_none(), cols[5].is_none());
        Ok(reference)
    }

    /// Finite-difference `vx` and/or `ω` from the (unwrapped) pose.
    fn fill_velocities(&mut self, vx: bool, omega: bool) {
        let n = self.t.len();
        for i in 0..n {
            let (a, b) = if i + 1 < n { (i, i + 1) } else { (i - 1, i) };
            let dt = self.t[b] - self.t[a];
            let (qa, qb) = (self.q[a], self.q[b]);
            if vx {
                let (s, c) = qa[2].sin_cos();
                self.q[i][3] = ((qb[0] - qa[0]) * c + (qb[1] - qa[1]) * s) / dt;
            }
            if omega {
                self.q[i][4] = (qb[2] - qa[2]) / dt;
            }
        }
    }

    /// First and last sample times (s).
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }

    /// `[x, y, θ, vx, ω]` at `t`, linearly interpolated (held at the ends). Does not allocate.
    pub fn at(&self, t: f64) -> [f64; 5] {
        let n = self.t.len();
        if t.is_nan() || t <= self.t[0] {
            return self.q[0];
        }
        if t >= self.t[n - 1] {
            return self.q[n - 1];
        }
        let i = self.t.partition_point(|&s| s <= t) - 1;
        let w = (t - self.t[i]) / (self.t[i + 1] - self.t[i]);
        std::array::from_fn(|k| self.q[i][k] + w * (self.q[i + 1][k] - self.q[i][k]))
    }

    /// The full rolling state of the reference at `t` for the robot `params`: `vy = 0` and the
    /// wheel speeds of pure rolling, `w1 = −(vx + L ω)/r`, `w2 = −(vx − L ω)/r`.
    pub fn state(&self, t: f64, params: &Params) -> [f64; NX] {
        let [x, y, th, vx, om] = self.at(t);
        let (l, r) = (params.half_track, params.wheel_radius);
        [
            x,
            y,
            th,
            vx,
            0.0,
            om,
            -(vx + l * om) / r,
            -(vx - l * om) / r,
        ]
    }

    /// The largest lateral acceleration `|vx ω|` over the samples (m/s²).
    pub fn peak_lateral_acceleration(&self) -> f64 {
        self.q
            .iter()
            .map(|q| (q[3] * q[4]).abs())
            .fold(0.0, f64::max)
    }

    /// The samples, as `(t, [x, y, θ, vx, ω])`.
    pub fn samples(&self) -> impl Iterator<Item = (f64, [f64; 5])> + '_ {
        self.t.iter().copied().zip(self.q.iter().copied())
    }
}

/// Cross-track (lateral) error of the pose `(x, y)` against the reference pose `(x_r, y_r, θ_r)`:
/// the offset along the reference's left normal, `−sin θ_r (x − x_r) + cos θ_r (y − y_r)`.
pub fn lateral_error(x: f64, y: f64, reference: &[f64; 5]) -> f64 {
    let (s, c) = reference[2].sin_cos();
    -s * (x - reference[0]) + c * (y - reference[1])
}

/// Heading error `θ − θ_r` wrapped to `(−π, π]`.
pub fn heading_error(theta: f64, reference: &[f64; 5]) -> f64 {
    let d = (theta - reference[2]).rem_euclid(2.0 * PI);
    if d > PI {
        d - 2.0 * PI
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_samples_lie_on_the_circle_with_constant_turn_rate() {
        let r = Reference::shape(
            &Shape::Circle {
                radius: 2.0,
                speed: 1.0,
            },
            10.0,
        )
        .unwrap();
        for (_, q) in r.samples() {
            assert!((q[0].hypot(q[1] - 2.0) - 2.0).abs() < 1e-12);
            assert!((q[3] - 1.0).abs() < 1e-12 && (q[4] - 0.5).abs() < 1e-12);
        }
        // θ unwrapped: after 10 s it has turned 5 rad, past π.
        assert!((r.at(10.0)[2] - 5.0).abs() < 1e-9);
        assert!((r.peak_lateral_acceleration() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_curvature_eight_closes_runs_at_constant_speed_and_matches_its_heading() {
        // J₀ at its first zero, and J₁(1) against its tabulated value.
        assert!(bessel_j(0, J0_FIRST_ZERO).abs() < 1e-15);
        assert!((bessel_j(1, 1.0) - 0.440_050_585_744_933_5).abs() < 1e-15);
        let (length, speed) = (60.0, 2.0);
        let shape = Shape::CurvatureEight { length, speed };
        let lap = length / speed;
        let r = Reference::shape(&shape, lap).unwrap();
        // Both lobes close at the centre.
        for t in [0.5 * lap, lap] {
            let q = r.at(t);
            assert!(q[0].hypot(q[1]) < 1e-12, "t = {t}: {q:?}");
        }
        // The position's finite differences follow the heading θ = j₀ (1 − cos φ) at speed v.
        let (dt, mut worst) = (1e-5, 0.0_f64);
        for k in 0..300 {
            let t = lap * k as f64 / 300.0;
            let (p0, p1) = (shape.kinematics(t - dt).0, shape.kinematics(t + dt).0);
            let v = [(p1[0] - p0[0]) / (2.0 * dt), (p1[1] - p0[1]) / (2.0 * dt)];
            let theta = J0_FIRST_ZERO * (1.0 - (2.0 * PI * speed * t / length).cos());
            worst = worst.max((v[0] - speed * theta.cos()).abs());
            worst = worst.max((v[1] - speed * theta.sin()).abs());
        }
        assert!(worst < 1e-8, "{worst}");
        let peak = speed * speed * 2.0 * PI * J0_FIRST_ZERO / length;
        assert!((r.peak_lateral_acceleration() - peak).abs() < 1e-3 * peak);
    }

    #[test]
    fn csv_velocities_from_finite_differences_match_a_straight_line() {
        let text = "t,x,y,theta\n0,0,0,0.5\n1,0.8775825619,0.4794255386,0.5\n2,1.7551651238,0.9588510772,0.5\n";
        let r = Reference::parse_csv(text, Path::new("line.csv")).unwrap();
        let q = r.at(0.5);
        assert!((q[3] - 1.0).abs() < 1e-9 && q[4].abs() < 1e-12, "{q:?}");
        assert!((q[0] - 0.5 * 0.8775825619).abs() < 1e-12);
    }

    #[test]
    fn bad_csv_references_name_file_row_and_column() {
        let f = Path::new("ref.csv");
        let e = Reference::parse_csv("t,x,y\n0,0,0\n1,1,0\n", f).unwrap_err();
        assert_eq!(
            e,
            ReferenceError::MissingColumn {
                file: f.into(),
                column: "theta"
            }
        );
        let e = Reference::parse_csv("t,x,y,theta\n0,0,0,0\n1,NaN,0,0\n", f).unwrap_err();
        assert!(
            matches!(
                &e,
                ReferenceError::Value {
                    row: 2,
                    column: "x",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("ref.csv") && e.to_string().contains("line 3"));
        let e = Reference::parse_csv("t,x,y,theta\n0,0,0,0\n1,1,0,0\n1,2,0,0\n", f).unwrap_err();
        assert!(
            matches!(
                &e,
                ReferenceError::Value {
                    row: 3,
                    column: "t",
                    ..
                }
            ),
            "{e}"
        );
        let e = Reference::parse_csv("t,x,y,theta\n0,0,0,0\n1,1,zero,0\n", f).unwrap_err();
        assert!(
            matches!(
                &e,
                ReferenceError::Value {
                    row: 2,
                    column: "y",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn errors_are_measured_in_the_reference_frame() {
        // Reference heading +y at the origin: a point at x = −1 is 1 to the left.
        let q = [0.0, 0.0, PI / 2.0, 1.0, 0.0];
        assert!((lateral_error(-1.0, 0.3, &q) - 1.0).abs() < 1e-12);
        assert!((heading_error(PI / 2.0 + 2.0 * PI + 0.1, &q) - 0.1).abs() < 1e-12);
    }
}
