//! The embedded optimal control problem (MODEL.md §3) and its direct-collocation transcriptions.
//!
//! # The problem
//!
//! On the horizon `[0, T]`, split into `N` intervals of length `h = T/N`, find nodes `z_1..z_N`
//! (`z_0` is the measured state, a parameter) and per-interval controls `u_j = (α_j, u1_j, u2_j)`,
//! `α ∈ [0, 1]`, `u1, u2 ∈ [−u_max, u_max]`, that minimise (Eq. 25)
//!
//! ```text
//! J = c0 Σ_{i non-free} (z_N,i − z_f,i)²                      terminal
//!   + Σ_j h (c1 α_j u1_j² + c2 α_j u2_j²)                      motor
//!   + c3 Σ_j h (S(z_j) + S(z_{j+1}))/2,  S = Σ_i |v_ri|²        slip (trapezoid over the nodes)
//! ```
//!
//! subject to the midpoint defects, 8 per interval, in interval order,
//!
//! ```text
//! c_j = (z_{j+1} − z_j)/h − f(z_mid, u_j) = 0,    z_mid = (z_j + z_{j+1})/2,
//! ```
//!
//! where `f` is Eq. 1 with the embedded torque of Eq. 20, `τ_d = α u_d + (1 − α) u_brake(w_d,mid)`.
//!
//! # Any wheel set
//!
//! The robot is the paper's two-wheeler or a wheel set of the same sizes ([`crate::model::WheelSet`]:
//! two spin DOFs, a motor on each, one brake channel; `nx = 8`, `nu = 3`). Every value routine
//! evaluates the vector field, the slip cost and their derivatives through one loop over the wheel
//! contacts `i` (`v_ri = J_i ν`, `F_i = −μ_d N_i v_ri / sqrt(|v_ri|² + ε²)`, `M ν' = h + B τ +
//! Σ_i J_iᵀ F_i`, MODEL.md §8), on the `Copy` fixed-capacity view [`crate::model::Field`] kept in the
//! transcription's shared data and rebuilt by `set_params` (casters carry load and no tangential
//! force, so they do not appear). The paper's robot is the same loop over its two contacts, its sums
//! in the order of the two-wheel formulas: its problem is unchanged to the bit.
//! The solver's penalty stages minimise `J + c4 Σ_j h |c_j|²`, so every constraint has the weight `h`
//! ([`Nlp::constraint_weights`](crate::solver::Nlp::constraint_weights)).
//!
//! The friction inside the predictor is a choice ([`OcpConfig`] is shared):
//!
//! * [`SmoothTranscription`] (default): `F_i = −μ_d N v_ri / sqrt(|v_ri|² + ε²)` at `z_mid`, i.e.
//!   `f =` [`Field::smooth_dynamics`](crate::model::Field::smooth_dynamics).
//!   Variables `x = [u_0, z_1, u_1, z_2, …, u_{N−1}, z_N]`, `n = 11 N`, `m = 8 N`.
//!   With [`BrakePoint::Fitted`] ([`SmoothTranscription::with_brake_point`], `[mpc] brake_model
//!   = "stiff_blend"`) the brake torque of each interval is evaluated at a fitted point between
//!   `w_j` and `w_{j+1}` instead of `w_mid`, which is exact for a free wheel's decay and L-stable
//!   under a stiff brake (module [`stiff_brake`]); same variables, patterns and sizes.
//! * [`ComplementarityTranscription`]: the contact forces of each interval are variables, with
//!   slacks and a relaxed complementarity, per interval `j` and wheel `i`:
//!
//!   ```text
//!   v_ri(z_mid) + s_i F_i = 0            (2 rows: the force opposes the slip, or v_ri = 0 when s_i = 0)
//!   q_i − (μ_d N_i)² + |F_i|² = 0        (inside the friction cone, q_i ≥ 0)
//!   s_i q_i + p_i − τ = 0                (s_i q_i ≤ τ: sliding only on the cone's boundary)
//!   F_i ∈ R²,  s_i, q_i, p_i ≥ 0
//!   ```
//!
//!   and the defects use `f = ` [`Field::state_derivative`](crate::model::Field::state_derivative)`(z_mid,
//!   τ, [F_1, F_2])`. Variables per interval `[u_j, F_1, s_1, q_1, p_1, F_2, s_2, q_2, p_2, z_{j+1}]`
//!   (21), constraints per interval `[c_j (8), wheel 1 (4), wheel 2 (4)]` (16). `τ` is set by the
//!   caller's schedule ([`ComplementarityTranscription::set_tau`]). The stage layout holds two
//!   wheels' forces: a robot with two wheel contacts (casters allowed) fits, others are refused
//!   ([`ConfigError::WheelCount`]).
//!
//! * [`PulseTranscription`] (`[mpc] brake_model = "pulse"`): smooth friction, each interval split
//!   into a motor phase of length `α_j h` (midpoint rule) and a brake phase of `(1 − α_j) h`
//!   (implicit Euler), with the switch node `z_a,j` as the interval's algebraic block: what the
//!   once-per-interval realisations (`pwm`, `round`, `sur`) apply (module [`pulse`]). Variables
//!   per interval `[u_j, z_a,j, z_{j+1}]` (19), constraints 16.
//!
//! # Units
//!
//! Everything above is written in SI, and so are [`OcpConfig`] and every accessor that leaves a
//! transcription; the NLP the solver sees is the same problem in the robot's own units, with the
//! velocity rows of the defects in momentum form ([`scaling`]). For the paper's robot every unit
//! is 1 and the two are the same to the bit.
//!
//! # Ordering and derivatives
//!
//! The variables are ordered stage-wise ([`Layout`]): interval `j` owns the contiguous slice
//! `[u_j, w_j, z_{j+1}]`, so the Jacobian is block-bidiagonal and the Hessian block-tridiagonal in the
//! stages, which the solver's linear algebra exploits. The patterns are fixed at construction and
//! grouped per interval; the Hessian pattern is the deduplicated lower triangle and always contains
//! the whole diagonal. Exact first and second derivatives come from the generic model code evaluated
//! with `num-dual` numbers, once per interval and call, through scratch allocated at construction.

mod assembly;
pub mod complementarity;
pub mod config;
mod curvature;
mod dual;
pub mod layout;
pub mod pulse;
pub mod rolling;
pub mod scaling;
pub mod sensitivity;
pub mod smooth;
pub(crate) mod stages;
pub mod stiff_brake;
pub mod transcription;

pub use complementarity::{ComplementarityTranscription, WheelContact};
pub use config::{ConfigError, OcpConfig};
pub use layout::Layout;
pub use pulse::PulseTranscription;
pub use rolling::RollingTranscription;
pub use scaling::Scaling;
pub use sensitivity::InitialStateStep;
pub use smooth::SmoothTranscription;
pub use stages::CostTerms;
pub use stiff_brake::BrakePoint;
pub use transcription::Transcription;
