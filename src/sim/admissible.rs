//! Admissibility of a stuck set: can *some* constraint force that produces the stuck motion keep
//! every stuck contact inside its friction cone?
//!
//! With the stuck contacts `a` the motion fixes only `J_aᵀ λ`; every force `λ = λ_mn + N s`,
//! `N` an orthonormal basis of the null space of `G = J_a M⁻¹ J_aᵀ` (= that of `J_aᵀ`,
//! [`StuckSet::null_space`]), gives the same motion. Rigid Coulomb contact admits any of them that
//! fits the cones. The plant integrates with the minimum-norm force `λ_mn` (MODEL.md §8: the rigid
//! limit of equal compliances) and accepts the stuck set if some `s` fits:
//!
//! ```text
//! margin = min_s max_{i ∈ a} ( |F_i(s)| − μ_s N_i ),   F_i(s) = λ_mn,i + N_i s
//! ```
//!
//! a convex function of `s` (a maximum of norms of affine maps), continuous in the state, `≤ 0`
//! iff the set is admissible: the witness of a stuck set and the test of the mode map. For the
//! paper's robot with both wheels rolling the null space is the unequal split of the lateral
//! force and this is the pair test of MODEL.md §1 in another form (same sign).
//!
//! # Algorithm
//!
//! 1. The minimum-norm margin `m_mn = max_i |λ_mn,i| − μ_s N_i`. If it is negative, or the null
//!    space is trivial, it is returned: the set is admissible (resp. the margin is exact). It is an
//!    upper bound of `margin`, so the sign is right; the value jumps only where both are negative.
//! 2. Otherwise the second-order-cone program `min t s.t. |F_i(s)| ≤ μ_s N_i + t` is solved by a
//!    log-barrier method: minimise `t/μ − Σ_i log((μ_s N_i + t)² − |F_i(s)|²)` by damped Newton
//!    (backtracking that keeps every cone strictly feasible), `μ` from 1 down by 10 per round until
//!    the duality gap `|a| μ` is below `1e-13` of the force scale; start `s = 0`, `t = m_mn + 1`
//!    (strictly feasible). Everything in units of the force scale `max(|λ_mn|, μ_s N)`. The
//!    returned `t` exceeds the optimum by at most that gap. Sizes: at most 8 stuck wheels, a null
//!    space of at most 12 (a six-wheeler rolling straight: 8), so the Newton systems are at most
//!    13 × 13, solved by Cholesky on the stack.

use crate::model::mechanics::{StuckSet, Vec2};
use crate::model::robot::Robot;

/// Capacity of the stuck rows (two per stuck wheel).
const CAP: usize = crate::model::linalg::CAP;
/// Largest Newton system: the null space plus `t`.
const NMAX: usize = CAP + 1;

/// The admissibility margin of the stuck set `stuck` with minimum-norm forces `forces` (one per
/// contact of `robot`; only the stuck ones are read), see the module docs. `−∞` for an empty set.
pub fn stuck_margin(robot: &Robot, stuck: &StuckSet, forces: &[Vec2<f64>]) -> f64 {
    let mut ids = [0usize; CAP / 2];
    let na = stuck.contacts(&mut ids);
    if na == 0 {
        return f64::NEG_INFINITY;
    }
    let mut cap = [0.0; CAP / 2];
    let mut f = [[0.0; 2]; CAP / 2];
    let mut m_mn = f64::NEG_INFINITY;
    let mut scale = 0.0f64;
    for k in 0..na {
        let i = ids[k];
        cap[k] = robot.floor.mu_static * robot.loads[i];
        f[k] = forces[i];
        let n = norm(f[k]);
        m_mn = m_mn.max(n - cap[k]);
        scale = scale.max(n).max(cap[k]);
    }
    if m_mn < 0.0 || !m_mn.is_finite() {
        return m_mn;
    }
    let mut basis = [[0.0; CAP]; CAP];
    let dim = stuck.null_space(&mut basis);
    if dim == 0 || scale == 0.0 {
        return m_mn;
    }
    let problem = Cones {
        na,
        dim,
        f: f.map(|v| [v[0] / scale, v[1] / scale]),
        cap: cap.map(|c| c / scale),
        basis,
    };
    problem.solve(m_mn / scale) * scale
}

fn norm(v: Vec2<f64>) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// `min t s.t. |f_k + A_k s| ≤ cap_k + t`, `A_k` rows `2k, 2k + 1` of `basis` (scaled units).
struct Cones {
    na: usize,
    dim: usize,
    f: [Vec2<f64>; CAP / 2],
    cap: [f64; CAP / 2],
    basis: [[f64; CAP]; CAP],
}

impl Cones {
    /// `F_k(s)`.
    fn force(&self, k: usize, s: &[f64; NMAX]) -> Vec2<f64> {
        let mut out = self.f[k];
        for r in 0..2 {
            for j in 0..self.dim {
                out[r] += self.basis[2 * k + r][j] * s[j];
            }
        }
        out
    }

    /// The barrier objective `t/μ − Σ log D_k` at `x = [s, t]`, `None` outside the cones.
    fn objective(&self, x: &[f64; NMAX], mu: f64) -> Option<f64> {
        let t = x[self.dim];
        let mut v = t / mu;
        for k in 0..self.na {
            let u = self.cap[k] + t;
            let fk = self.force(k, x);
            let d = u * u - fk[0] * fk[0] - fk[1] * fk[1];
            if !(u > 0.0 && d > 0.0) {
                return None;
            }
            v -= d.ln();
        }
        Some(v)
    }

    /// Gradient and Hessian of the barrier objective at `x` (strictly feasible).
    fn derivatives(&self, x: &[f64; NMAX], mu: f64) -> ([f64; NMAX], [[f64; NMAX]; NMAX]) {
        let n = self.dim + 1;
        let t = x[self.dim];
        let mut g = [0.0; NMAX];
        let mut h = [[0.0; NMAX]; NMAX];
        g[self.dim] = 1.0 / mu;
        for k in 0..self.na {
            let u = self.cap[k] + t;
            let fk = self.force(k, x);
            let d = u * u - fk[0] * fk[0] - fk[1] * fk[1];
            // ∇D = [−2 A_kᵀ F_k, 2u], ∇²D = [−2 A_kᵀ A_k, 0; 0, 2].
            let mut dd = [0.0; NMAX];
            for j in 0..self.dim {
                dd[j] = -2.0 * (self.basis[2 * k][j] * fk[0] + self.basis[2 * k + 1][j] * fk[1]);
            }
            dd[self.dim] = 2.0 * u;
            for a in 0..n {
                g[a] -= dd[a] / d;
                for b in 0..n {
                    let hess_d = if a < self.dim && b < self.dim {
                        -2.0 * (self.basis[2 * k][a] * self.basis[2 * k][b]
                            + self.basis[2 * k + 1][a] * self.basis[2 * k + 1][b])
                    } else if a == self.dim && b == self.dim {
                        2.0
                    } else {
                        0.0
                    };
                    h[a][b] += dd[a] * dd[b] / (d * d) - hess_d / d;
                }
            }
        }
        (g, h)
    }

    /// The barrier method of the module docs from `t = t0 + 1`; returns the final `t`.
    fn solve(&self, t0: f64) -> f64 {
        let n = self.dim + 1;
        let mut x = [0.0; NMAX];
        x[self.dim] = t0 + 1.0;
        let mut mu = 1.0;
        while self.na as f64 * mu > 1e-13 {
            for _newton in 0..50 {
                let (g, h) = self.derivatives(&x, mu);
                let Some(dx) = cholesky_solve(&h, &g, n) else {
                    break;
                };
                let decrement: f64 = (0..n).map(|a| g[a] * dx[a]).sum();
                if decrement < 1e-14 {
                    break;
                }
                let Some(f0) = self.objective(&x, mu) else {
                    break;
                };
                let mut step = 1.0;
                let mut moved = false;
                for _ in 0..60 {
                    let mut xn = x;
                    for a in 0..n {
                        xn[a] -= step * dx[a];
                    }
                    if let Some(f1) = self.objective(&xn, mu) {
                        if f1 <= f0 - 0.25 * step * decrement {
                            x = xn;
                            moved = true;
                            break;
                        }
                    }
                    step *= 0.5;
                }
                if !moved {
                    break;
                }
            }
            mu *= 0.1;
        }
        x[self.dim]
    }
}

/// Solves `H x = g` for symmetric positive definite `H` (order `n`); `None` if it is not.
fn cholesky_solve(h: &[[f64; NMAX]; NMAX], g: &[f64; NMAX], n: usize) -> Option<[f64; NMAX]> {
    let mut l = [[0.0; NMAX]; NMAX];
    for i in 0..n {
        for j in 0..=i {
            let mut s = h[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut y = [0.0; NMAX];
    for i in 0..n {
        let mut s = g[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; NMAX];
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mechanics::StuckSet;
    use crate::model::{Mode, Params};

    /// The paper's pair test (MODEL.md §1): with the longitudinal forces fixed, the lateral total
    /// `S` fits iff `|S| ≤ c_1 + c_2`, `c_i = sqrt((μ_s N)² − F_ix²)`; the optimum of the convex
    /// program is where that closes, so its sign is the pair test's, and on the boundary both vanish.
    #[test]
    fn the_pair_margin_of_the_paper_robot_has_the_sign_of_the_closed_form() {
        let p = Params::default();
        let robot = Robot::from(&p);
        let stuck = StuckSet::new(&robot, &[Mode::Rolling; 2]);
        let lim = p.static_limit();
        for (fx1, fx2, s) in [
            (1.0f64, -2.0f64, 10.0f64),
            (3.0, 3.0, 11.0),
            (6.0, -6.5, 1.0),
            (0.0, 0.0, 13.0),
            (0.0, 0.0, 14.0),
            (5.0, 1.0, 4.0),
        ] {
            let forces = [[fx1, 0.5 * s], [fx2, 0.5 * s]];
            let c = |fx: f64| (lim * lim - fx * fx).max(0.0).sqrt();
            let closed = (s.abs() - c(fx1) - c(fx2))
                .max(fx1.abs() - lim)
                .max(fx2.abs() - lim);
            let m = stuck_margin(&robot, &stuck, &forces);
            assert!(
                m.signum() == closed.signum(),
                "{fx1} {fx2} {s}: margin {m}, closed form {closed}"
            );
        }
        // The optimum of the symmetric case: both forces equal, |F| = sqrt(fx² + (S/2)²).
        let forces = [[2.0, 7.0], [2.0, 7.0]];
        let m = stuck_margin(&robot, &stuck, &forces);
        assert!((m - ((4.0f64 + 49.0).sqrt() - lim)).abs() < 1e-10, "{m}");
    }
}
