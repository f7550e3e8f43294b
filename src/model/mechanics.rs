//! Contact mechanics of any wheel set (MODEL.md §1 generalised by §8), pure and generic over the
//! scalar (`f64` or a `num-dual` number), writing into caller-provided buffers: no allocation per
//! call (the plant's and the OCP's hot loops call these).
//!
//! # The equations
//!
//! Generalised velocity `ν = [vx, vy, ω, w_1 … w_D]`, `M = diag(m, m, I, I_s1 … I_sD)`:
//!
//! ```text
//! M ν' = h(ν) + B τ + Σ_i J_iᵀ F_i,   h = [m ω vy, −m ω vx, 0, …],   (B τ)_{3+d} = τ_d
//! v_ri = J_i ν = R(β_i)ᵀ [vx − ω b_i, vy + ω a_i] + [r_i w_d(i), 0]
//! ```
//!
//! `J_i` (2 × nv, [`contact_rows`]) is constant: `R(β)ᵀ = [[cos β, sin β], [−sin β, cos β]]`, so its
//! rows are `[cos β, sin β, a sin β − b cos β | r_i at w_d(i)]` and `[−sin β, cos β, b sin β + a cos β]`.
//! Forces and slips are in the wheel's frame (longitudinal, lateral). Casters have no rows. Power:
//! `d/dt ½ νᵀMν = Σ_d τ_d w_d + Σ_i F_i·v_ri` (`νᵀ h = 0`).
//!
//! * **Sliding** (Eq. 4): `F_i = −μ_d N_i v_ri/|v_ri|` along the contact's *free* slip directions.
//!   When some contacts are stuck, a sliding contact's slip may be confined: the paper's robot with
//!   one wheel rolling has `vy = 0`, so the other slides only longitudinally. The free directions
//!   are those of the 2 × 2 matrix `K_j = J_j M⁻¹ J_jᵀ − J_j M⁻¹ J_aᵀ G⁺ J_a M⁻¹ J_jᵀ` (the
//!   contact's inverse mass on the stuck manifold, a Schur complement): rank 2, the planar law;
//!   rank 1, the law along its eigenvector `u`, `F = −μ_d N sgn(u·v) u`; rank 0, no friction
//!   (the stuck contacts carry it). At zero slip the direction comes from a hint (the hold force
//!   that was lost), as in [`super::contact`].
//! * **Smooth** (MODEL.md §3): `F_i = −μ_d N_i v_ri / sqrt(|v_ri|² + ε²)` on every wheel.
//! * **Stuck** (rolling) contacts `a`: the constraint force keeps `v_ra = 0`. With `J̇ = 0`,
//!   `G λ = −J_a M⁻¹ (h + B τ + Σ_sliding J_jᵀ F_j)`, `G = J_a M⁻¹ J_aᵀ` (2|a| square). `G` depends
//!   only on the robot and the stuck set; it is singular whenever the stuck constraints are
//!   redundant (both wheels of the paper's robot: rank 3 of 4; four wheels of a skid-steer rolling
//!   straight: rank 4 of 8). The **minimum-norm** `λ = G⁺ rhs` ([`super::linalg`], Jacobi with a
//!   relative rank tolerance) is the rigid limit of equal contact compliances (MODEL.md §8); for
//!   the paper's robot it splits the lateral force equally, as MODEL.md §1 pins.
//! * **Cone margins**: `|F_i| − μ_s N_i` (slip starts when it rises through zero).
//! * **Mode selection** ([`select_modes`], memoryless, η(z, u) of the paper): contacts slipping
//!   faster than a tolerance slide; all others are tried stuck (the most-rolling set first); while
//!   a stuck force leaves its cone, the worst violator is released, its friction along the hold
//!   force it lost.

use super::contact::{Mode, ZERO_SLIP};
use super::linalg::{SymEigen, CAP};
use super::robot::{Robot, MAX_CONTACTS, MAX_DOFS, MAX_NV};
use super::Scalar;

/// A planar vector in a wheel's frame: `[longitudinal, lateral]`.
pub type Vec2<T> = [T; 2];

/// The two rows of a wheel contact's Jacobian (module docs), sparse: the body part on
/// `(vx, vy, ω)` and the radius on the wheel's DOF (row 0 only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRows {
    /// `[row 0, row 1]` on `(vx, vy, ω)`.
    pub body: [[f64; 3]; 2],
    /// Index of the wheel's DOF (`ν[3 + dof]`).
    pub dof: usize,
    /// Radius `r_i`: row 0's entry on the DOF.
    pub radius: f64,
}

impl ContactRows {
    /// Row `k` (0 or 1) applied to `ν`.
    fn apply<T: Scalar>(&self, k: usize, nu: &[T]) -> T {
        let b = &self.body[k];
        let mut s = nu[0] * b[0] + nu[1] * b[1] + nu[2] * b[2];
        if k == 0 {
            s += nu[3 + self.dof] * self.radius;
        }
        s
    }

    /// Row `k` as a dense vector entry `j` of `ν`.
    fn entry(&self, k: usize, j: usize) -> f64 {
        match j {
            0..=2 => self.body[k][j],
            _ if k == 0 && j == 3 + self.dof => self.radius,
            _ => 0.0,
        }
    }
}

/// The Jacobian rows of contact `i`, `None` for a caster.
pub fn contact_rows(robot: &Robot, i: usize) -> Option<ContactRows> {
    let c = &robot.contacts[i];
    let w = c.wheel()?;
    let (s, co) = w.heading.angle().sin_cos();
    let [a, b] = c.position;
    Some(ContactRows {
        body: [[co, s, a * s - b * co], [-s, co, b * s + a * co]],
        dof: w.dof,
        radius: w.radius,
    })
}

/// `J_i` of contact `i` written densely into `out[..2 nv]` (row-major; zeros for a caster).
pub fn jacobian(robot: &Robot, i: usize, out: &mut [f64]) {
    let nv = robot.nv();
    let rows = contact_rows(robot, i);
    for k in 0..2 {
        for j in 0..nv {
            out[k * nv + j] = rows.map_or(0.0, |r| r.entry(k, j));
        }
    }
}

/// The generalised velocity `ν = z[3..]`.
fn velocity<T: Scalar>(z: &[T]) -> &[T] {
    &z[3..]
}

/// Slip velocity of contact `i` (`[0, 0]` for a caster) at state `z`.
pub fn slip_velocity<T: Scalar>(robot: &Robot, z: &[T], i: usize) -> Vec2<T> {
    match contact_rows(robot, i) {
        Some(r) => [r.apply(0, velocity(z)), r.apply(1, velocity(z))],
        None => [T::from(0.0); 2],
    }
}

/// Slip velocities of all contacts into `out[..contacts]`.
pub fn slip_velocities<T: Scalar>(robot: &Robot, z: &[T], out: &mut [Vec2<T>]) {
    for (i, o) in out.iter_mut().enumerate().take(robot.contacts.len()) {
        *o = slip_velocity(robot, z, i);
    }
}

/// Generalised accelerations `ν' = M⁻¹ (h + B τ + Σ J_iᵀ F_i)` into `out[..nv]`, from the
/// generalised velocity `nu`, the DOF torques and the contact forces (one per contact; casters'
/// are ignored).
pub fn accelerations<T: Scalar>(
    robot: &Robot,
    nu: &[T],
    torque: &[T],
    forces: &[Vec2<T>],
    out: &mut [T],
) {
    let m = robot.mass;
    let nv = robot.nv();
    let (vx, vy, om) = (nu[0], nu[1], nu[2]);
    out[0] = om * vy * m;
    out[1] = -(om * vx * m);
    out[2] = T::from(0.0);
    let nd = robot.dof_count();
    out[3..3 + nd].copy_from_slice(&torque[..nd]);
    for (i, f) in forces.iter().enumerate().take(robot.contacts.len()) {
        if let Some(r) = contact_rows(robot, i) {
            for j in 0..3 {
                out[j] += f[0] * r.body[0][j] + f[1] * r.body[1][j];
            }
            out[3 + r.dof] += f[0] * r.radius;
        }
    }
    let mut md = [0.0; MAX_NV];
    robot.mass_diagonal(&mut md);
    for j in 0..nv {
        out[j] *= 1.0 / md[j];
    }
}

/// The state derivative `z' = [vx cos θ − vy sin θ, vx sin θ + vy cos θ, ω, ν']` into `out[..nx]`.
pub fn state_derivative<T: Scalar>(
    robot: &Robot,
    z: &[T],
    torque: &[T],
    forces: &[Vec2<T>],
    out: &mut [T],
) {
    let (s, c) = z[2].sin_cos();
    let (vx, vy) = (z[3], z[4]);
    out[0] = vx * c - vy * s;
    out[1] = vx * s + vy * c;
    out[2] = z[5];
    accelerations(robot, velocity(z), torque, forces, &mut out[3..]);
}

/// Kinetic energy `½ νᵀ M ν`.
pub fn kinetic_energy(robot: &Robot, z: &[f64]) -> f64 {
    let mut md = [0.0; MAX_NV];
    robot.mass_diagonal(&mut md);
    0.5 * (0..robot.nv())
        .map(|j| md[j] * z[3 + j] * z[3 + j])
        .sum::<f64>()
}

/// Smoothed Coulomb friction of contact `i`: `−μ_d N_i v / sqrt(|v|² + ε²)` (zero for a caster).
pub fn smooth_friction<T: Scalar>(robot: &Robot, i: usize, v: Vec2<T>, eps: f64) -> Vec2<T> {
    if robot.contacts[i].wheel().is_none() {
        return [T::from(0.0); 2];
    }
    let fd = robot.floor.mu_dynamic * robot.loads[i];
    let scale = (v[0] * v[0] + v[1] * v[1] + eps * eps).sqrt().recip() * (-fd);
    [v[0] * scale, v[1] * scale]
}

/// The optimiser's vector field: the smooth law on every wheel and the embedded DOF torques of
/// the controls `[α_1 … α_B, u_1 … u_M]`, into `out[..nx]`.
pub fn smooth_dynamics<T: Scalar>(robot: &Robot, z: &[T], controls: &[T], eps: f64, out: &mut [T]) {
    let mut torque = [T::from(0.0); MAX_DOFS];
    robot.dof_torques(z, controls, &mut torque);
    let mut forces = [[T::from(0.0); 2]; MAX_CONTACTS];
    for (i, f) in forces.iter_mut().enumerate().take(robot.contacts.len()) {
        *f = smooth_friction(robot, i, slip_velocity(robot, z, i), eps);
    }
    state_derivative(robot, z, &torque, &forces[..robot.contacts.len()], out);
}

/// The stuck set's constraint rows and the eigendecomposition of `G = J_a M⁻¹ J_aᵀ` (module docs).
/// Depends on the robot and the modes only, never on the state.
#[derive(Debug, Clone, Copy)]
pub struct StuckSet {
    /// `(contact, row)` of each constraint row.
    rows: [(usize, usize); CAP],
    /// Jacobian rows of each stuck contact, in the order of `rows` (two per contact).
    jac: [ContactRows; CAP / 2],
    /// Number of constraint rows `2 |a|`.
    count: usize,
    /// `M⁻¹` diagonal.
    minv: [f64; MAX_NV],
    /// `G = V Λ Vᵀ`.
    eig: SymEigen,
}

impl StuckSet {
    /// The stuck set of `modes` (one entry per contact; a caster's is ignored).
    pub fn new(robot: &Robot, modes: &[Mode]) -> Self {
        let empty = ContactRows {
            body: [[0.0; 3]; 2],
            dof: 0,
            radius: 0.0,
        };
        let mut rows = [(0, 0); CAP];
        let mut jac = [empty; CAP / 2];
        let mut count = 0;
        for (i, m) in modes.iter().enumerate().take(robot.contacts.len()) {
            if let (Mode::Rolling, Some(r)) = (m, contact_rows(robot, i)) {
                jac[count / 2] = r;
                rows[count] = (i, 0);
                rows[count + 1] = (i, 1);
                count += 2;
            }
        }
        let mut md = [1.0; MAX_NV];
        robot.mass_diagonal(&mut md);
        let minv = md.map(|x| 1.0 / x);
        let mut g = [[0.0; CAP]; CAP];
        for k in 0..count {
            for l in 0..count {
                g[k][l] = (0..robot.nv())
                    .map(|j| jac[k / 2].entry(k % 2, j) * minv[j] * jac[l / 2].entry(l % 2, j))
                    .sum();
            }
        }
        Self {
            rows,
            jac,
            count,
            minv,
            eig: SymEigen::new(&g, count),
        }
    }

    /// Whether this is the stuck set of `modes` on `robot`.
    pub fn matches(&self, robot: &Robot, modes: &[Mode]) -> bool {
        let mut k = 0;
        for (i, m) in modes.iter().enumerate().take(robot.contacts.len()) {
            if *m == Mode::Rolling && robot.contacts[i].wheel().is_some() {
                if k >= self.count || self.rows[k].0 != i {
                    return false;
                }
                k += 2;
            }
        }
        k == self.count
    }

    /// Number of constraint rows, `2 |a|`.
    pub fn row_count(&self) -> usize {
        self.count
    }

    /// Rank of `G`: the independent constraints.
    pub fn rank(&self) -> usize {
        self.eig.rank()
    }

    /// `λ = G⁺ rhs` for `rhs = −J_a a0`, `a0` the accelerations without the stuck forces.
    fn multipliers<T: Scalar>(&self, a0: &[T], out: &mut [T; CAP]) {
        let mut rhs = [T::from(0.0); CAP];
        for (k, r) in rhs.iter_mut().enumerate().take(self.count) {
            *r = -self.jac[k / 2].apply(k % 2, a0);
        }
        self.eig.solve_min_norm(&rhs, out);
    }

    /// `K_j` of a (sliding) contact with rows `r`: its inverse mass on the stuck manifold.
    fn confined_inverse_mass(&self, nv: usize, r: &ContactRows) -> [[f64; 2]; 2] {
        let mut k = [[0.0; 2]; 2];
        // c[p][row] = J_a,row M⁻¹ J_j,pᵀ
        let mut c = [[0.0; CAP]; 2];
        for p in 0..2 {
            for q in 0..2 {
                k[p][q] = (0..nv)
                    .map(|j| r.entry(p, j) * self.minv[j] * r.entry(q, j))
                    .sum();
            }
            for (row, cr) in c[p].iter_mut().enumerate().take(self.count) {
                *cr = (0..nv)
                    .map(|j| self.jac[row / 2].entry(row % 2, j) * self.minv[j] * r.entry(p, j))
                    .sum();
            }
        }
        if self.count == 0 {
            return k;
        }
        for q in 0..2 {
            let mut x = [0.0; CAP];
            self.eig.solve_min_norm(&c[q], &mut x);
            for p in 0..2 {
                k[p][q] -= (0..self.count).map(|row| c[p][row] * x[row]).sum::<f64>();
            }
        }
        k
    }
}

/// Constraint forces of the stuck contacts for given sliding forces (`sliding[i]`, used where
/// `modes[i]` is sliding), written with the sliding ones into `out[..contacts]` (casters zero).
/// Returns the stuck set (its rank says how redundant the constraints were). DOF torques `torque`
/// include the brake. [`constraint_forces_with`] takes a stuck set built once for the modes.
pub fn constraint_forces<T: Scalar>(
    robot: &Robot,
    z: &[T],
    torque: &[T],
    modes: &[Mode],
    sliding: &[Vec2<T>],
    out: &mut [Vec2<T>],
) -> StuckSet {
    let stuck = StuckSet::new(robot, modes);
    constraint_forces_with(robot, &stuck, z, torque, modes, sliding, out);
    stuck
}

/// [`constraint_forces`] with the stuck set of `modes` given ([`StuckSet::new`] depends on the
/// robot and the modes only: a plant or an optimiser builds it once per mode, not per call).
///
/// # Panics
/// In debug builds, if `stuck` was built for other modes.
pub fn constraint_forces_with<T: Scalar>(
    robot: &Robot,
    stuck: &StuckSet,
    z: &[T],
    torque: &[T],
    modes: &[Mode],
    sliding: &[Vec2<T>],
    out: &mut [Vec2<T>],
) {
    debug_assert!(
        stuck.matches(robot, modes),
        "stuck set built for other modes"
    );
    let n = robot.contacts.len();
    for i in 0..n {
        let is_sliding_wheel = modes[i] == Mode::Sliding && robot.contacts[i].wheel().is_some();
        out[i] = if is_sliding_wheel {
            sliding[i]
        } else {
            [T::from(0.0); 2]
        };
    }
    if stuck.count == 0 {
        return;
    }
    let mut a0 = [T::from(0.0); MAX_NV];
    accelerations(robot, velocity(z), torque, &out[..n], &mut a0);
    let mut lambda = [T::from(0.0); CAP];
    stuck.multipliers(&a0, &mut lambda);
    for k in 0..stuck.count {
        let (i, row) = stuck.rows[k];
        out[i][row] = lambda[k];
    }
}

/// Coulomb friction of sliding contact `i` along its free directions (module docs), `hint` the
/// force direction at zero slip.
fn coulomb_force<T: Scalar>(
    robot: &Robot,
    stuck: &StuckSet,
    i: usize,
    v: Vec2<T>,
    hint: Vec2<f64>,
) -> Vec2<T> {
    let Some(rows) = contact_rows(robot, i) else {
        return [T::from(0.0); 2];
    };
    let fd = robot.floor.mu_dynamic * robot.loads[i];
    let k = stuck.confined_inverse_mass(robot.nv(), &rows);
    let (p, q, s) = (k[0][0], k[0][1], k[1][1]);
    let mean = 0.5 * (p + s);
    let dev = (0.25 * (p - s) * (p - s) + q * q).sqrt();
    let scale: f64 = (0..2)
        .flat_map(|p| (0..robot.nv()).map(move |j| (p, j)))
        .map(|(p, j)| rows.entry(p, j) * rows.entry(p, j) * stuck.minv[j])
        .sum();
    let tol = 1e-10 * scale;
    let (big, small) = (mean + dev, mean - dev);
    if small > tol {
        let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
        if speed.re() > ZERO_SLIP {
            let sc = speed.recip() * (-fd);
            return [v[0] * sc, v[1] * sc];
        }
        let n = (hint[0] * hint[0] + hint[1] * hint[1]).sqrt();
        let n = if n > 0.0 { n } else { 1.0 };
        return [T::from(fd * hint[0] / n), T::from(fd * hint[1] / n)];
    }
    if big <= tol {
        return [T::from(0.0); 2];
    }
    let phi = 0.5 * (2.0 * q).atan2(p - s);
    let u = [phi.cos(), phi.sin()];
    let along = v[0].re() * u[0] + v[1].re() * u[1];
    let sign = if along.abs() > ZERO_SLIP {
        -along.signum()
    } else if hint[0] * u[0] + hint[1] * u[1] >= 0.0 {
        1.0
    } else {
        -1.0
    };
    [T::from(fd * sign * u[0]), T::from(fd * sign * u[1])]
}

/// Contact forces in the given modes with the Coulomb law of Eq. 4 on the sliding wheels (along
/// their free directions) and the minimum-norm constraint forces on the stuck ones, into
/// `out[..contacts]`. `hints[i]`: the friction direction of contact `i` sliding at zero slip.
/// [`contact_forces_with`] takes a stuck set built once for the modes.
pub fn contact_forces<T: Scalar>(
    robot: &Robot,
    z: &[T],
    torque: &[T],
    modes: &[Mode],
    hints: &[Vec2<f64>],
    out: &mut [Vec2<T>],
) -> StuckSet {
    let stuck = StuckSet::new(robot, modes);
    contact_forces_with(robot, &stuck, z, torque, modes, hints, out);
    stuck
}

/// [`contact_forces`] with the stuck set of `modes` given (see [`constraint_forces_with`]).
pub fn contact_forces_with<T: Scalar>(
    robot: &Robot,
    stuck: &StuckSet,
    z: &[T],
    torque: &[T],
    modes: &[Mode],
    hints: &[Vec2<f64>],
    out: &mut [Vec2<T>],
) {
    let mut sliding = [[T::from(0.0); 2]; MAX_CONTACTS];
    for (i, s) in sliding.iter_mut().enumerate().take(robot.contacts.len()) {
        if modes[i] == Mode::Sliding {
            *s = coulomb_force(robot, stuck, i, slip_velocity(robot, z, i), hints[i]);
        }
    }
    constraint_forces_with(robot, stuck, z, torque, modes, &sliding, out);
}

/// Cone margins `|F_i| − μ_s N_i` into `out[..contacts]` (a caster's: `−μ_s N_i`, it has no force).
pub fn cone_margins(robot: &Robot, forces: &[Vec2<f64>], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate().take(robot.contacts.len()) {
        let f = if robot.contacts[i].wheel().is_some() {
            forces[i]
        } else {
            [0.0; 2]
        };
        *o = (f[0] * f[0] + f[1] * f[1]).sqrt() - robot.floor.mu_static * robot.loads[i];
    }
}

/// The memoryless mode map η(z, u) for any wheel set (module docs), into `modes`, `hints` and
/// `forces` (each one entry per contact; a caster's mode is `Rolling` and ignored). `torque`: the
/// DOF torques including the brake. The resulting stuck forces lie inside their cones.
pub fn select_modes(
    robot: &Robot,
    z: &[f64],
    torque: &[f64],
    slip_tol: f64,
    modes: &mut [Mode],
    hints: &mut [Vec2<f64>],
    forces: &mut [Vec2<f64>],
) {
    let n = robot.contacts.len();
    for i in 0..n {
        let v = slip_velocity(robot, z, i);
        let s = (v[0] * v[0] + v[1] * v[1]).sqrt();
        modes[i] = if s <= slip_tol {
            Mode::Rolling
        } else {
            Mode::Sliding
        };
        hints[i] = if s > 0.0 && modes[i] == Mode::Sliding {
            [-v[0] / s, -v[1] / s]
        } else {
            [0.0; 2]
        };
    }
    let mut margins = [0.0; MAX_CONTACTS];
    loop {
        contact_forces(robot, z, torque, &modes[..n], &hints[..n], &mut forces[..n]);
        cone_margins(robot, &forces[..n], &mut margins);
        let worst = (0..n)
            .filter(|&i| modes[i] == Mode::Rolling && robot.contacts[i].wheel().is_some())
            .filter(|&i| margins[i] > 0.0)
            .max_by(|&i, &j| margins[i].total_cmp(&margins[j]));
        let Some(i) = worst else {
            return;
        };
        let f = forces[i];
        let norm = (f[0] * f[0] + f[1] * f[1]).sqrt();
        hints[i] = [f[0] / norm, f[1] / norm];
        modes[i] = Mode::Sliding;
    }
}

/// Projects the generalised velocity of `z` M-orthogonally onto the stuck contacts' constraints
/// `J_a ν = 0` (the smallest kinetic-energy change that zeroes their slip; redundant constraints
/// are handled by the minimum-norm solve).
pub fn project_onto_stuck(robot: &Robot, z: &mut [f64], modes: &[Mode]) {
    project_onto_stuck_with(robot, &StuckSet::new(robot, modes), z);
}

/// The directions a sliding contact can slip in while the contacts of a [`StuckSet`] stay stuck:
/// the range of its inverse mass on the stuck manifold `K_j` (module docs, "Sliding").
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FreeDirections {
    /// Rank 2: the planar Coulomb law; `k` is `K_j` (symmetric positive definite).
    Planar {
        /// `K_j`.
        k: [[f64; 2]; 2],
    },
    /// Rank 1: the slip (and the friction) lie along the unit vector `u`.
    Line(Vec2<f64>),
    /// Rank 0 (or a caster): the stuck contacts fix the slip; no friction.
    Fixed,
}

/// The free slip directions of contact `i` given the stuck set (the same rank decision as the
/// Coulomb law of [`contact_forces`]). Depends on the robot and the modes only.
pub fn free_directions(robot: &Robot, stuck: &StuckSet, i: usize) -> FreeDirections {
    let Some(rows) = contact_rows(robot, i) else {
        return FreeDirections::Fixed;
    };
    let k = stuck.confined_inverse_mass(robot.nv(), &rows);
    let (p, q, s) = (k[0][0], k[0][1], k[1][1]);
    let mean = 0.5 * (p + s);
    let dev = (0.25 * (p - s) * (p - s) + q * q).sqrt();
    let scale: f64 = (0..2)
        .flat_map(|p| (0..robot.nv()).map(move |j| (p, j)))
        .map(|(p, j)| rows.entry(p, j) * rows.entry(p, j) * stuck.minv[j])
        .sum();
    let tol = 1e-10 * scale;
    if mean - dev > tol {
        return FreeDirections::Planar { k };
    }
    if mean + dev <= tol {
        return FreeDirections::Fixed;
    }
    let phi = 0.5 * (2.0 * q).atan2(p - s);
    FreeDirections::Line([phi.cos(), phi.sin()])
}

impl StuckSet {
    /// The contacts of the stuck set, in order (one per pair of constraint rows), into `out`;
    /// returns how many.
    pub fn contacts(&self, out: &mut [usize; CAP / 2]) -> usize {
        for k in 0..self.count / 2 {
            out[k] = self.rows[2 * k].0;
        }
        self.count / 2
    }

    /// An orthonormal basis of the null space of `G` (equivalently of `J_aᵀ`: the stuck forces
    /// that do not change the motion), as the columns `out[row][col]`; returns its dimension
    /// `2|a| − rank`.
    pub fn null_space(&self, out: &mut [[f64; CAP]; CAP]) -> usize {
        let tol = self.eig.tolerance();
        let mut dim = 0;
        for i in 0..self.count {
            if self.eig.values[i] <= tol {
                for (r, row) in out.iter_mut().enumerate().take(self.count) {
                    row[dim] = self.eig.vectors[r][i];
                }
                dim += 1;
            }
        }
        dim
    }
}

/// [`project_onto_stuck`] with the stuck set of the modes given (built once per mode).
pub fn project_onto_stuck_with(robot: &Robot, stuck: &StuckSet, z: &mut [f64]) {
    if stuck.count == 0 {
        return;
    }
    let mut b = [0.0; CAP];
    for (k, bk) in b.iter_mut().enumerate().take(stuck.count) {
        *bk = stuck.jac[k / 2].apply(k % 2, &z[3..]);
    }
    let mut lambda = [0.0; CAP];
    stuck.eig.solve_min_norm(&b, &mut lambda);
    for k in 0..stuck.count {
        let r = &stuck.jac[k / 2];
        for j in 0..robot.nv() {
            z[3 + j] -= stuck.minv[j] * r.entry(k % 2, j) * lambda[k];
        }
    }
}
