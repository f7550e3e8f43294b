//! Normal loads of the contacts from statics (MODEL.md §8).
//!
//! # Algorithm
//!
//! Contact `i` at `(a_i, b_i)` relative to the CoM carries `N_i`. Vertical force balance and the
//! pitch and roll moments about the CoM (CoM at height `h`, horizontal acceleration
//! `(a_x, a_y)`, so the ground's friction `m a` acts `h` below the CoM) are three linear equations:
//!
//! ```text
//! A N = r,   A = [1 … 1; a_1 … a_W; b_1 … b_W],   r = [m g, −m a_x h, −m a_y h]
//! ```
//!
//! With three non-collinear contacts `A` is square and invertible: statics decides. With more, the
//! chassis is statically indeterminate; the rigid limit of equal suspension springs is the
//! minimum-norm solution `N = Aᵀ (A Aᵀ)⁻¹ r` (affine in the positions; a rectangle gives
//! `N_i = m g/4 ± m g x_c/(2ℓ) ± m g y_c/(2B)`). With two contacts (the paper's robot) `A Aᵀ` has
//! rank 2 and the equations are consistent only if the CoM is on the line through them: the
//! pseudo-inverse gives the loads then. `A Aᵀ` is solved by [`super::linalg`]'s rank-revealing
//! eigendecomposition, and the residual `|A N − r|` is checked.
//!
//! A layout statics cannot carry is an error ([`LoadError`]): a single contact, contacts on one
//! line with the CoM off it (the robot tips), a CoM outside the support polygon (a negative load:
//! that contact would lift off).
//!
//! [`LoadMap`] keeps `Aᵀ (A Aᵀ)⁺` so that the loads under an acceleration (load transfer with a
//! known CoM height) are `N(a) = N_0 + m h (−a_x c_i − a_y d_i)`, generic over the scalar.

use super::linalg::{SymEigen, CAP};
use super::Scalar;

/// A contact layout whose loads statics cannot give.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadError {
    /// Fewer than two contacts.
    #[error("{count} contact(s): a chassis needs at least two contacts with the ground to stand")]
    TooFewContacts {
        /// How many there are.
        count: usize,
    },
    /// The contacts lie on one line and the CoM is off it.
    #[error(
        "the contacts lie on one line and the centre of mass is {distance:.4} m off it: the robot tips over"
    )]
    Tips {
        /// Distance of the CoM from the line (m).
        distance: f64,
    },
    /// A contact's load would be negative or zero: the CoM is outside (or on the edge of) the
    /// support polygon.
    #[error("contact `{contact}` would carry {load:.6} N: the centre of mass lies outside the support polygon, so it lifts off")]
    LiftsOff {
        /// The contact's name.
        contact: String,
        /// The load statics gives it (N).
        load: f64,
    },
}

/// The affine map from the chassis acceleration to the contact loads (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct LoadMap {
    /// Static loads `N_0` (N).
    pub statics: Vec<f64>,
    /// Per contact, the coefficients `(c_i, d_i)` of the pitch and roll moments: `N_i` changes by
    /// `c_i M_pitch + d_i M_roll` for moments `M_pitch = −m a_x h`, `M_roll = −m a_y h`.
    pub moment_coefficients: Vec<[f64; 2]>,
}

impl LoadMap {
    /// Loads of contacts at `positions` (relative to the CoM) under weight `weight = m g`.
    /// `names` name the contacts in errors.
    pub fn new(positions: &[[f64; 2]], weight: f64, names: &[&str]) -> Result<Self, LoadError> {
        let w = positions.len();
        if w < 2 {
            return Err(LoadError::TooFewContacts { count: w });
        }
        // A Aᵀ, 3 × 3.
        let mut g = [[0.0; CAP]; CAP];
        let row = |k: usize, i: usize| match k {
            0 => 1.0,
            1 => positions[i][0],
            _ => positions[i][1],
        };
        for (k, gk) in g.iter_mut().enumerate().take(3) {
            for (l, gkl) in gk.iter_mut().enumerate().take(3) {
                *gkl = (0..w).map(|i| row(k, i) * row(l, i)).sum();
            }
        }
        let eig = SymEigen::new(&g, 3);
        // Columns of Aᵀ (A Aᵀ)⁺: solve for the three unit right-hand sides.
        let mut cols = [[0.0; 3]; 3];
        for (e, col) in cols.iter_mut().enumerate() {
            let mut unit = [0.0; 3];
            unit[e] = 1.0;
            eig.solve_min_norm(&unit, col);
        }
        let coef = |i: usize, e: usize| (0..3).map(|k| row(k, i) * cols[e][k]).sum::<f64>();
        let statics: Vec<f64> = (0..w).map(|i| weight * coef(i, 0)).collect();
        // Residual of the moment equations: nonzero when the CoM is off the contacts' line.
        let moment = |k: usize| (0..w).map(|i| row(k, i) * statics[i]).sum::<f64>();
        let (mx, my) = (moment(1), moment(2));
        let scale = positions
            .iter()
            .fold(0.0_f64, |s, p| s.max(p[0].abs()).max(p[1].abs()));
        if (mx * mx + my * my).sqrt() > 1e-9 * weight * scale.max(1e-300) {
            return Err(LoadError::Tips {
                distance: (mx * mx + my * my).sqrt() / weight,
            });
        }
        if let Some((i, &n)) = statics
            .iter()
            .enumerate()
            .find(|(_, n)| **n <= 1e-12 * weight)
        {
            return Err(LoadError::LiftsOff {
                contact: names.get(i).unwrap_or(&"?").to_string(),
                load: n,
            });
        }
        let moment_coefficients = (0..w).map(|i| [coef(i, 1), coef(i, 2)]).collect();
        Ok(Self {
            statics,
            moment_coefficients,
        })
    }

    /// Loads under the chassis acceleration `(a_x, a_y)` (body frame) with the CoM `h` above the
    /// ground and mass `m`, into `out` (module docs). Not clipped at zero: a negative entry means
    /// that contact lifts off under this acceleration.
    pub fn with_transfer<T: Scalar>(&self, mass: f64, height: f64, accel: [T; 2], out: &mut [T]) {
        let pitch = accel[0] * (-mass * height);
        let roll = accel[1] * (-mass * height);
        for ((o, n0), c) in out
            .iter_mut()
            .zip(&self.statics)
            .zip(&self.moment_coefficients)
        {
            *o = pitch * c[0] + roll * c[1] + *n0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_contacts_are_statically_determinate() {
        // Two wheels at (0, ±c) and a caster at (−d, 0), CoM at the origin: the caster carries
        // nothing only if the CoM is on the axle; shift the contacts so the CoM is e ahead of the
        // caster's share: wheels at (e, ±c), caster at (e − d, 0) ⇒ caster N = m g e / d.
        let (c, d, e, mg) = (0.08, 0.081, 0.032, 9.0);
        let pos = [[e, -c], [e, c], [e - d, 0.0]];
        let l = LoadMap::new(&pos, mg, &["r", "l", "caster"]).unwrap();
        let caster = mg * e / d;
        assert!((l.statics[2] - caster).abs() < 1e-12);
        assert!((l.statics[0] - (mg - caster) / 2.0).abs() < 1e-12);
        assert!((l.statics[1] - (mg - caster) / 2.0).abs() < 1e-12);
    }

    #[test]
    fn untenable_layouts_are_errors() {
        assert!(matches!(
            LoadMap::new(&[[0.0, 0.0]], 1.0, &["a"]),
            Err(LoadError::TooFewContacts { .. })
        ));
        assert!(matches!(
            LoadMap::new(&[[0.1, -1.0], [0.1, 1.0]], 1.0, &["a", "b"]),
            Err(LoadError::Tips { .. })
        ));
        let err = LoadMap::new(
            &[[0.1, -1.0], [0.1, 1.0], [0.5, 0.0]],
            1.0,
            &["a", "b", "c"],
        );
        assert!(
            matches!(&err, Err(LoadError::LiftsOff { contact, .. }) if contact == "c"),
            "{err:?}"
        );
    }
}
