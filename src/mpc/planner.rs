//! The open-loop planner: one embedded OCP (transcription) and the solver memory for it.
//!
//! A cold plan is the paper's scheme from the zero guess (penalty stages `c4 = 1 … 1e4`, then the hard
//! stage); a warm plan is the hard stage alone from a given guess (the shifted previous solution).
//!
//! **Rescue.** When the paper's scheme ends without a converged hard stage, [`Planner::solve_cold`]
//! runs the brake-gain continuation where the brake is stiff for the interval (before the paper's
//! scheme where [`Planner::brake_continuation_first`])
//! ([`Planner::solve_brake_continuation`], module `brake_continuation`: the scheme with the brake
//! softened to `h K_0/I_s = 2`, `α` lifted to the same brake torque, the hard stage with the real
//! brake), then the schemes of [`PlannerSettings::rescue`] in turn from the zero guess, until one
//! converges; the plan reports the iterations of every attempt. The paper's robot never needs them;
//! robots whose motors are strong for their grip and whose brake is stiff for the interval (the
//! TurtleBot3s of `scenarios/robots/`) do on some floors: the TurtleBot3 Waffle's dry point and wet
//! line cases of `slipmpc zoo` stall in the paper's scheme and converge in a rescue (`tests/zoo.rs`).
//!
//! **Defect tolerance in robot units.** The solver works in the robot's units
//! ([`crate::ocp::scaling`]), where the velocity rows of the defects are momentum balances
//! relative to the paper's robot: a wheel's row is the rate defect times `r_w = Î_s/I_s,0` (1/32
//! on a TurtleBot3 Burger, 1/270 on a Jackal). Every hard solve tightens its constraint tolerance
//! so that the largest defect in robot units, the rate form `(ẑ_{j+1} − ẑ_j)/ĥ − f̂` (state units
//! per `τ`), is at most [`PlannerSettings::defect_tol`] (default 1e-9, the solver's own
//! `constraint_tol` on the paper's robot): the tolerance is `min(constraint_tol, defect_tol ·
//! min_i r_i)`. It is scale-free: geometrically similar robots solve the same problem to the same
//! tolerance, and every robot's plan is as accurate in its units as the paper robot's in SI (whose
//! factors are all 1, so its solves are unchanged).
//!
//! It was 1e-8 in SI rate units, which is 1e-9 robot units within ±40 % on the Burger, Kobuki
//! and Waffle (their wheel rows carry 400–1200 SI per robot unit), so their solves are nearly
//! unchanged. *Measured* (`cargo run --release --example defect_tolerance -- kobuki burger
//! waffle`): loosening the tolerance to 1e-8, 1e-7 or 1e-6 robot units (1e-7 and 1e-6 leave the
//! solver's own 1e-9 on the momentum rows in charge) does not make their warm steps cheaper: the
//! median warm iterations go from 20–34 to 23–36, the sums by −10…+40 %. A plan converged less
//! tightly is a worse warm start for the next step. So the tolerance is not what keeps the small
//! robots' warm steps at 20–30 iterations against the paper robot's 4; that gap is open.

mod brake_continuation;

pub use brake_continuation::BrakeContinuation;

use crate::model::NX;
use crate::ocp::InitialStateStep;
use crate::ocp::{
    BrakePoint, ComplementarityTranscription, ConfigError, CostTerms, OcpConfig,
    PulseTranscription, RollingTranscription, SmoothTranscription, Transcription,
};
use crate::solver::{
    Continuation, ContinuationResult, ContinuationSettings, Deadline, FeedbackInfo, FeedbackPoint,
    Observer, ParameterStep, Preparation, Settings, SolverError, SolverStatus,
};

/// Why a plan could not be attempted (bad input; a plan that did not converge is a status).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    #[error(transparent)]
    /// The problem is not solvable as configured.
    Config(#[from] ConfigError),
    #[error(transparent)]
    /// The solver refused the problem or its settings.
    Solver(#[from] SolverError),
    /// `brake_model = "pulse"` with a predictor other than the smooth hybrid one.
    #[error("brake_model = \"pulse\" needs the smooth hybrid predictor ([cost] friction = \"smooth\", [mpc] predictor = \"hybrid\")")]
    PulseNeedsSmooth,
}

/// The friction law inside the predictor (MODEL.md §3).
#[derive(Debug, Clone, PartialEq)]
pub enum Predictor {
    /// Smooth Coulomb friction with the transcription's `ε` (default).
    Smooth,
    /// Contact forces as variables with relaxed complementarity; the cold plan runs the scheme at
    /// the first `τ`, then re-solves the hard stage at each further `τ` from the previous solution.
    Complementarity {
        /// Relaxations `τ`, decreasing. Default `[1e-2, 1e-4, 1e-6]`.
        tau_schedule: Vec<f64>,
    },
    /// The slip-unaware baseline: the pure-rolling unicycle with the same actuators
    /// ([`RollingTranscription`]).
    Rolling,
}

impl Predictor {
    /// The complementarity predictor with its default `τ` schedule.
    pub fn complementarity() -> Self {
        Predictor::Complementarity {
            tau_schedule: vec![1e-2, 1e-4, 1e-6],
        }
    }
}

/// How the predictor models the brake within an interval (`[mpc] brake_model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BrakeModel {
    /// The embedded torque of Eq. 20 over the whole interval, `α u + (1 − α) u_brake(w)`: what a
    /// fast PWM driver applies on average (MODEL.md §7). The paper's (default).
    #[default]
    Blend,
    /// A motor phase of `α h`, then a brake phase of `(1 − α) h` ([`PulseTranscription`]): what
    /// the once-per-interval realisations (`pwm`, `round`, `sur`) apply. Smooth friction only.
    Pulse,
    /// [`BrakeModel::Pulse`] when the brake is stiff for the interval, its time constant
    /// `t_b = I_s/K_b` shorter than `h/2`, else [`BrakeModel::Blend`] ([`BrakeModel::resolve`]).
    /// At `h/t_b > 2` the blend's midpoint rule turns a braked wheel's decay into a ringing one
    /// (its amplification `(1 − x/2)/(1 + x/2)`, `x = h/t_b`, is negative) while the brake phase of
    /// a `pwm` interval stops the wheel. For
    /// realisations that switch once per interval; a driver that switches within the interval
    /// (fast PWM) makes the blend exact, and a scenario's `auto` resolves to
    /// [`BrakeModel::StiffBlend`] under `realization = "fast_pwm"` (`scenario::planner_settings`).
    Auto,
    /// The blend with the brake torque at the fitted, L-stable point of each interval
    /// ([`crate::ocp::stiff_brake`]) when the brake is stiff for the interval (`I_s/K_b < h/2`, as
    /// for `Auto`, [`BrakeModel::stiff`]), else the plain [`BrakeModel::Blend`]: for a driver that applies the blend
    /// (fast PWM) with a stiff brake, where the midpoint rule lets the wheel rates ring. What a
    /// scenario's `auto` resolves to under `realization = "fast_pwm"`. Smooth friction only (the
    /// other predictors keep the blend).
    #[serde(rename = "stiff_blend")]
    StiffBlend,
}

impl BrakeModel {
    /// The model used for `config`: `Auto` decided by the brake's stiffness (see
    /// [`BrakeModel::Auto`]), the others as they are.
    ///
    /// Measured (`cargo run --release --example brake_models`, realisation `pwm`): with shorted
    /// windings (brake time constants 1–2.4 ms against h = 28–77 ms, `h/t_b` = 19–77) the blend
    /// fails the
    /// TurtleBot3-Burger skid (final error 0.21 in robot units) and the Pioneer-sized ice case
    /// (0.11), the pulse form succeeds on all three cases (0.005, 0.0003, 0.0005) at 5–30× the
    /// warm step time; with the paper's brake (0.4 s against 0.1 s) both succeed and the blend is
    /// 25× faster per step, so `Auto` keeps it there.
    pub fn resolve(self, config: &OcpConfig) -> BrakeModel {
        match (self, Self::stiff(config)) {
            (BrakeModel::Auto, true) => BrakeModel::Pulse,
            (BrakeModel::Auto | BrakeModel::StiffBlend, false) => BrakeModel::Blend,
            (other, _) => other,
        }
    }

    /// Whether the brake is stiff for the interval: its time constant `I_s/K_b` below `h/2`,
    /// where the blend's midpoint rule turns a braked wheel's decay into ringing (its factor
    /// `(1 − x/2)/(1 + x/2)`, `x = h K_b/I_s`, is negative for `x > 2`).
    pub fn stiff(config: &OcpConfig) -> bool {
        let p = &config.params;
        2.0 * p.spin_inertia() < p.brake_gain * config.step()
    }
}

/// Settings of the planner.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerSettings {
    /// Friction law of the predictor. Default smooth.
    pub predictor: Predictor,
    /// The cold scheme (penalty schedule, stage tolerances).
    pub scheme: ContinuationSettings,
    /// The hard solve of a warm-started plan. Default: [`Settings::default`] with `μ_0 = 1e-4` and a
    /// bound push of 1e-6, so a good guess is not pushed away from its active bounds.
    pub warm: Settings,
    /// Schemes tried in turn when the cold scheme does not converge. Default: the scheme with
    /// `warm_mu = 0.01` (a smaller barrier between stages keeps the hard stage nearer the last
    /// penalty solution), then the scheme with the penalty stages solved to 1e-4 (a penalty path
    /// tracked closely). Empty: no rescue.
    pub rescue: Vec<ContinuationSettings>,
    /// Largest midpoint defect of a converged plan in robot units (the rate form, state units per
    /// `τ`; see the module docs). Default 1e-9.
    pub defect_tol: f64,
    /// The predictor's brake within an interval. Default [`BrakeModel::Blend`] (the paper's; a
    /// scenario's default is `Auto`, see `[mpc] brake_model`). With `Auto`, a predictor other
    /// than the smooth one keeps the blend.
    pub brake_model: BrakeModel,
    /// The brake-gain continuation, the first rescue of a cold plan when the brake is stiff
    /// ([`BrakeContinuation`], module `brake_continuation`). Default on; `None`: off.
    pub brake_continuation: Option<BrakeContinuation>,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            predictor: Predictor::Smooth,
            scheme: ContinuationSettings::default(),
            warm: Settings {
                mu_init: 1e-4,
                bound_push: 1e-6,
                max_iterations: 100,
                ..Settings::default()
            },
            rescue: default_rescue(),
            defect_tol: 1e-9,
            brake_model: BrakeModel::Blend,
            brake_continuation: Some(BrakeContinuation::default()),
        }
    }
}

impl PlannerSettings {
    /// Whether the planner of `config` uses the pulse form: [`BrakeModel::resolve`], `Auto`
    /// keeping the blend for a predictor other than the smooth one.
    pub fn pulse(&self, config: &OcpConfig) -> bool {
        let auto_ok = self.brake_model != BrakeModel::Auto || self.predictor == Predictor::Smooth;
        auto_ok && self.brake_model.resolve(config) == BrakeModel::Pulse
    }

    /// These settings with `brake_model` decided for `config` (`Blend`, `Pulse` or `StiffBlend`, never `Auto`):
    /// what a controller gives all its planners, so that every horizon length of one closed loop
    /// uses the same form (their steps `h m / m` may differ in the last bit).
    pub fn resolved(&self, config: &OcpConfig) -> Self {
        Self {
            brake_model: match (self.pulse(config), self.brake_model.resolve(config)) {
                (true, _) => BrakeModel::Pulse,
                (false, BrakeModel::StiffBlend) => BrakeModel::StiffBlend,
                _ => BrakeModel::Blend,
            },
            ..self.clone()
        }
    }

    /// Where the smooth blend of `config` evaluates the brake torque: the fitted point when
    /// [`BrakeModel::StiffBlend`] resolves to itself (a stiff brake), else the midpoint.
    pub fn brake_point(&self, config: &OcpConfig) -> BrakePoint {
        if self.brake_model.resolve(config) == BrakeModel::StiffBlend {
            BrakePoint::Fitted
        } else {
            BrakePoint::Midpoint
        }
    }
}

/// The default rescue schemes (see [`PlannerSettings::rescue`]).
fn default_rescue() -> Vec<ContinuationSettings> {
    let scheme = ContinuationSettings::default();
    vec![
        ContinuationSettings {
            warm_mu: 0.01,
            ..scheme.clone()
        },
        ContinuationSettings {
            penalty: Settings {
                max_iterations: 200,
                ..Settings::loose(1e-4)
            },
            ..scheme
        },
    ]
}

/// A solved (or attempted) open-loop plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Number of intervals.
    pub intervals: usize,
    /// The NLP solution `[u_0, z_1, …, u_{N−1}, z_N]`.
    pub x: Vec<f64>,
    /// The objective `J` without any penalty term.
    pub objective: f64,
    /// Its terms.
    pub terms: CostTerms,
    /// `‖c‖∞` of the midpoint defects (SI rate units).
    pub max_defect: f64,
    /// `‖c‖∞` of the midpoint defects in robot units (what `defect_tol` bounds).
    pub unit_defect: f64,
    /// 2-norm of `z_N − z_f` over the non-free components.
    pub final_error: f64,
    /// Solver report, per stage.
    pub result: ContinuationResult,
    /// Constraint multipliers at the solution (for warm starts).
    pub lambda: Vec<f64>,
    /// Lower- and upper-bound multipliers at the solution (for warm starts).
    pub bound_duals: (Vec<f64>, Vec<f64>),
}

/// A primal-dual warm start: the shifted previous solution and, when known, its multipliers.
#[derive(Debug, Clone, PartialEq)]
pub struct WarmStart {
    /// The solution vector (the transcription's variables).
    pub x: Vec<f64>,
    /// `(λ, z_L, z_U)` shifted like `x`.
    pub duals: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
}

impl Plan {
    /// The warm start for the problem with `intervals` (≤ this plan's) intervals that begins this
    /// many intervals later: each vector keeps its tail (the stage-wise layout puts the dropped
    /// intervals first).
    pub fn shifted(&self, intervals: usize) -> WarmStart {
        let mut start = WarmStart {
            x: Vec::new(),
            duals: Some((Vec::new(), Vec::new(), Vec::new())),
        };
        self.shift_into(intervals, &mut start);
        start
    }

    /// [`Plan::shifted`] into `out`, reusing its memory (no allocation once `out` has held a start
    /// of at least this size).
    pub fn shift_into(&self, intervals: usize, out: &mut WarmStart) {
        let tail = |v: &[f64], out: &mut Vec<f64>| {
            let keep = v.len() * intervals / self.intervals.max(1);
            out.clear();
            out.extend_from_slice(&v[v.len() - keep..]);
        };
        tail(&self.x, &mut out.x);
        let (l, zl, zu) = out.duals.get_or_insert_with(Default::default);
        tail(&self.lambda, l);
        tail(&self.bound_duals.0, zl);
        tail(&self.bound_duals.1, zu);
    }

    /// The receding-horizon warm start into `out`: this plan moved one interval forward in time,
    /// with its last interval repeated at the end (same length). Each vector (primal, constraint and
    /// bound multipliers) is stage-wise, so it drops its first interval's share and repeats its
    /// last one's. No allocation once `out` has held a start of this size.
    pub fn roll_into(&self, out: &mut WarmStart) {
        let roll = |v: &[f64], out: &mut Vec<f64>| {
            let per = v.len() / self.intervals.max(1);
            out.clear();
            out.extend_from_slice(&v[per..]);
            out.extend_from_slice(&v[v.len() - per..]);
        };
        roll(&self.x, &mut out.x);
        let (l, zl, zu) = out.duals.get_or_insert_with(Default::default);
        roll(&self.lambda, l);
        roll(&self.bound_duals.0, zl);
        roll(&self.bound_duals.1, zu);
    }

    /// A plan with no intervals and empty vectors: a buffer for [`Planner::solve_warm_start_into`].
    pub fn empty() -> Self {
        Self {
            intervals: 0,
            x: Vec::new(),
            objective: f64::NAN,
            terms: CostTerms::default(),
            max_defect: f64::NAN,
            unit_defect: f64::NAN,
            final_error: f64::NAN,
            result: ContinuationResult {
                status: SolverStatus::NumericalFailure,
                stages: Vec::new(),
                iterations: 0,
                time: std::time::Duration::ZERO,
            },
            lambda: Vec::new(),
            bound_duals: (Vec::new(), Vec::new()),
        }
    }
}

impl Plan {
    /// The scheme's status (the hard stage's).
    pub fn status(&self) -> SolverStatus {
        self.result.status
    }
}

/// One OCP and the solver memory for it, reused across solves of the same horizon length.
#[derive(Debug)]
pub struct Planner {
    transcription: Box<dyn Transcription>,
    scheme: Continuation,
    taus: Vec<f64>,
    /// Constraint tolerance of every hard solve in the robot's units (see the module docs).
    defect_tol: f64,
    /// The advanced-step feedback's right-hand side `(r_x, r_c)` ([`Planner::feedback`]).
    feedback_rhs: (Vec<f64>, Vec<f64>),
}

impl Planner {
    /// Builds the transcription and allocates the solver for it.
    pub fn new(config: OcpConfig, settings: &PlannerSettings) -> Result<Self, PlanError> {
        let (mut transcription, taus): (Box<dyn Transcription>, Vec<f64>) =
            match (&settings.predictor, settings.pulse(&config)) {
                (Predictor::Smooth, true) => {
                    (Box::new(PulseTranscription::new(config)?), Vec::new())
                }
                (_, true) => return Err(PlanError::PulseNeedsSmooth),
                (Predictor::Smooth, false) => (
                    Box::new(SmoothTranscription::with_brake_point(
                        config,
                        settings.brake_point(&config),
                    )?),
                    Vec::new(),
                ),
                (Predictor::Rolling, _) => {
                    (Box::new(RollingTranscription::new(config)?), Vec::new())
                }
                (Predictor::Complementarity { tau_schedule }, _) => {
                    let bad = tau_schedule.iter().find(|t| !(t.is_finite() && **t > 0.0));
                    if tau_schedule.is_empty() || bad.is_some() {
                        return Err(PlanError::Solver(SolverError::Settings(
                            crate::solver::SettingsError {
                                field: "tau_schedule",
                                value: bad.copied().unwrap_or(f64::NAN),
                                reason: "needs at least one positive finite relaxation",
                            },
                        )));
                    }
                    (
                        Box::new(ComplementarityTranscription::new(config, tau_schedule[0])?),
                        tau_schedule.clone(),
                    )
                }
            };
        let scheme = Continuation::new(transcription.as_mut(), settings.scheme.hessian)?;
        if !(settings.defect_tol.is_finite() && settings.defect_tol > 0.0) {
            return Err(PlanError::Solver(SolverError::Settings(
                crate::solver::SettingsError {
                    field: "defect_tol",
                    value: settings.defect_tol,
                    reason: "must be a positive finite number",
                },
            )));
        }
        let defect_tol = transcription
            .scaling()
            .defect_tolerance(settings.defect_tol);
        let feedback_rhs = (
            vec![0.0; transcription.num_variables()],
            vec![0.0; transcription.num_constraints()],
        );
        Ok(Self {
            transcription,
            scheme,
            taus,
            defect_tol,
            feedback_rhs,
        })
    }

    /// The transcription (to change the initial state or the model's parameters in place).
    pub fn transcription_mut(&mut self) -> &mut dyn Transcription {
        self.transcription.as_mut()
    }

    /// The transcription.
    pub fn transcription(&self) -> &dyn Transcription {
        self.transcription.as_ref()
    }

    /// Sets (or clears) the deadline of every later solve ([`crate::solver::deadline`]).
    pub fn set_deadline(&mut self, deadline: Option<Deadline>) {
        self.scheme.set_deadline(deadline);
    }

    /// The deadline, with the iterations observed under it.
    pub fn deadline(&self) -> Option<Deadline> {
        self.scheme.deadline()
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.transcription.config().intervals
    }

    fn finish(&mut self, result: ContinuationResult) -> Plan {
        let mut plan = Plan::empty();
        self.finish_into(result, &mut plan);
        plan
    }

    /// Writes the solver's solution into `plan`, reusing its vectors.
    fn finish_into(&mut self, result: ContinuationResult, plan: &mut Plan) {
        self.fill(plan);
        plan.result = result;
    }

    /// Everything of `plan` but its solver report, from the last solve, reusing its buffers.
    fn fill(&mut self, plan: &mut Plan) {
        let copy = |from: &[f64], to: &mut Vec<f64>| {
            to.clear();
            to.extend_from_slice(from);
        };
        copy(self.scheme.x(), &mut plan.x);
        copy(self.scheme.lambda(), &mut plan.lambda);
        let (zl, zu) = self.scheme.bound_duals();
        copy(zl, &mut plan.bound_duals.0);
        copy(zu, &mut plan.bound_duals.1);
        let t = self.transcription.as_mut();
        let x = &plan.x;
        plan.terms = t.cost_terms(x);
        plan.intervals = t.config().intervals;
        plan.objective = t.objective(x);
        plan.max_defect = t.max_defect(x);
        plan.unit_defect = t.max_unit_defect(x);
        plan.final_error = t.final_error(x);
    }

    /// The paper's cold scheme from the zero guess, then the rescue schemes while it has not
    /// converged (see the [module docs](self)).
    pub fn solve_cold(
        &mut self,
        settings: &PlannerSettings,
        observer: &mut dyn Observer,
    ) -> Result<Plan, PlanError> {
        let first = self.brake_continuation_first(settings);
        let plan = match first {
            true => self.solve_brake_continuation(settings, observer)?,
            false => None,
        };
        let plan = match plan {
            Some(plan) => plan,
            None => self.solve_scheme(&settings.scheme, observer)?,
        };
        if plan.status() == SolverStatus::Converged {
            return Ok(plan);
        }
        Ok(match self.solve_rescue(settings, observer)? {
            Some(mut rescued) => {
                rescued.result.iterations += plan.result.iterations;
                rescued.result.time += plan.result.time;
                rescued
            }
            None => plan,
        })
    }

    /// The rescues of `settings` in turn, until one converges: the brake-gain continuation (when
    /// it applies, [`Planner::solve_brake_continuation`]), then the rescue schemes from the zero
    /// guess. Its plan, or the last attempt's, with the iterations and time of every attempt added
    /// up; `None` when there is nothing to try.
    pub fn solve_rescue(
        &mut self,
        settings: &PlannerSettings,
        observer: &mut dyn Observer,
    ) -> Result<Option<Plan>, PlanError> {
        let mut last = match self.brake_continuation_first(settings) {
            true => None, // it ran before the paper's scheme
            false => self.solve_brake_continuation(settings, observer)?,
        };
        if last
            .as_ref()
            .is_some_and(|p| p.status() == SolverStatus::Converged)
        {
            return Ok(last);
        }
        for scheme in &settings.rescue {
            let mut plan = self.solve_scheme(scheme, observer)?;
            if let Some(prev) = &last {
                plan.result.iterations += prev.result.iterations;
                plan.result.time += prev.result.time;
            }
            let converged = plan.status() == SolverStatus::Converged;
            last = Some(plan);
            if converged {
                break;
            }
        }
        Ok(last)
    }

    /// `settings` with the constraint tolerance tightened so that the defect in robot units stays
    /// within the planner's `defect_tol` (see the [module docs](self)); does not allocate.
    fn tightened(&self, settings: &Settings) -> Settings {
        Settings {
            constraint_tol: settings.constraint_tol.min(self.defect_tol),
            ..settings.clone()
        }
    }

    /// The cold scheme from the zero guess with explicit scheme settings (its hard stage's constraint
    /// tolerance tightened as every hard solve's is).
    pub fn solve_scheme(
        &mut self,
        scheme: &ContinuationSettings,
        observer: &mut dyn Observer,
    ) -> Result<Plan, PlanError> {
        let mut tightened = scheme.clone();
        tightened.hard = self.tightened(&scheme.hard);
        let scheme = &tightened;
        if self.taus.is_empty() {
            let x0 = self.transcription.zero_guess();
            let result = self
                .scheme
                .solve(self.transcription.as_mut(), &x0, scheme, observer)?;
            return Ok(self.finish(result));
        }
        // Complementarity: the paper's scheme on the smooth transcription (the homotopy's start),
        // lifted to contact-force variables, then hard solves along the τ schedule. (Run directly
        // from the zero guess, the complementarity scheme ends in an optimum that exploits the
        // midpoint rule: zero midpoint slip admits any static force while the nodes slip.)
        let config = *self.transcription.config();
        let mut smooth = SmoothTranscription::new(config)?;
        let mut smooth_scheme = Continuation::new(&mut smooth, scheme.hessian)?;
        smooth_scheme.set_deadline(self.scheme.deadline());
        let x0 = smooth.zero_guess();
        let mut result = smooth_scheme.solve(&mut smooth, &x0, scheme, observer)?;
        let lifted = self
            .transcription
            .lift_from_smooth(smooth_scheme.x(), config.friction_smoothing)
            .unwrap_or_else(|| self.transcription.zero_guess());
        let mut x = lifted;
        let mut duals: Option<(Vec<f64>, Vec<f64>, Vec<f64>)> = None;
        for &tau in &self.taus {
            self.transcription.set_relaxation(tau);
            // The barrier starts below the relaxation (μ₀ = min(1e-4, τ/10)): a barrier larger than τ
            // pushes the complementarity products away from the τ they must reach (measured with
            // μ₀ = 1e-4: task 2's τ = 1e-6 solve took 451 iterations or stalled; with τ/10, 52).
            let warm = Settings {
                mu_init: (0.1 * tau).min(1e-4),
                bound_push: 1e-8,
                ..scheme.hard.clone()
            };
            let d = duals
                .as_ref()
                .map(|(l, zl, zu)| (l.as_slice(), zl.as_slice(), zu.as_slice()));
            let more =
                self.scheme
                    .solve_hard(self.transcription.as_mut(), &x, d, &warm, observer)?;
            result.status = more.status;
            result.iterations += more.iterations;
            result.time += more.time;
            result.stages.extend(more.stages);
            x = self.scheme.x().to_vec();
            let (zl, zu) = self.scheme.bound_duals();
            duals = Some((self.scheme.lambda().to_vec(), zl.to_vec(), zu.to_vec()));
        }
        Ok(self.finish(result))
    }

    /// The cold scheme from an explicit guess `x0` (the robot's units, as [`Plan::x`]) instead of
    /// the zero guess, with the penalty weights of constraint row `i` multiplied by
    /// `row_factors[i % row_factors.len()]` ([`crate::solver::RowWeighted`]; empty: the
    /// transcription's own weights). The multi-start's alternative starts
    /// ([`crate::mpc::multistart`]); with the zero guess and no factors it is
    /// [`Planner::solve_scheme`] for the smooth and rolling predictors. The complementarity
    /// predictor has no starts of its own: it runs [`Planner::solve_scheme`].
    pub fn solve_scheme_from(
        &mut self,
        scheme: &ContinuationSettings,
        x0: &[f64],
        row_factors: &[f64],
        observer: &mut dyn Observer,
    ) -> Result<Plan, PlanError> {
        if !self.taus.is_empty() {
            return self.solve_scheme(scheme, observer);
        }
        let mut tightened = scheme.clone();
        tightened.hard = self.tightened(&scheme.hard);
        let mut nlp = crate::solver::RowWeighted {
            inner: self.transcription.as_mut(),
            factors: row_factors,
        };
        let result = self.scheme.solve(&mut nlp, x0, &tightened, observer)?;
        Ok(self.finish(result))
    }

    /// The hard stage alone from a primal-dual warm start.
    pub fn solve_warm_start(
        &mut self,
        start: &WarmStart,
        settings: &PlannerSettings,
        observer: &mut dyn Observer,
    ) -> Result<Plan, PlanError> {
        let mut plan = Plan::empty();
        self.solve_warm_start_into(start, settings, observer, &mut plan)?;
        Ok(plan)
    }

    /// [`Planner::solve_warm_start`] into `plan`, reusing its memory (the MPC controller's steady
    /// state).
    pub fn solve_warm_start_into(
        &mut self,
        start: &WarmStart,
        settings: &PlannerSettings,
        observer: &mut dyn Observer,
        plan: &mut Plan,
    ) -> Result<(), PlanError> {
        if let Some(&tau) = self.taus.last() {
            self.transcription.set_relaxation(tau);
        }
        let duals = start
            .duals
            .as_ref()
            .map(|(l, zl, zu)| (l.as_slice(), zl.as_slice(), zu.as_slice()));
        let warm = self.tightened(&settings.warm);
        self.scheme.solve_hard_into(
            self.transcription.as_mut(),
            &start.x,
            duals,
            &warm,
            observer,
            &mut plan.result,
        )?;
        self.fill(plan);
        Ok(())
    }

    /// Prepares the advanced-step feedback ([`crate::solver::sensitivity`]) at the point of the
    /// last solve (normally its converged plan): derivatives and the KKT factorisation there, with
    /// the hard stage's settings.
    pub fn prepare_feedback(
        &mut self,
        settings: &PlannerSettings,
    ) -> Result<Preparation, PlanError> {
        let warm = self.tightened(&settings.warm);
        Ok(self
            .scheme
            .solver_mut()
            .prepare_feedback(self.transcription.as_mut(), &warm)?)
    }

    /// The real-time iteration's preparation without a solve: `start` becomes the solver's point
    /// and the feedback is prepared there at the barrier parameter `mu`
    /// ([`crate::solver::Ipm::prepare_feedback_at`]; the feedback is then a Newton step).
    pub fn prepare_feedback_from(
        &mut self,
        start: &WarmStart,
        settings: &PlannerSettings,
        mu: f64,
    ) -> Result<Preparation, PlanError> {
        let Some((l, zl, zu)) = start.duals.as_ref() else {
            return Ok(Preparation::Failed);
        };
        let warm = self.tightened(&settings.warm);
        let ipm = self.scheme.solver_mut();
        ipm.set_primal_dual_start(&start.x, l, (zl, zu))?;
        Ok(ipm.prepare_feedback_at(self.transcription.as_mut(), &warm, mu)?)
    }

    /// The barrier parameter at the end of the last solve.
    pub fn barrier_parameter(&self) -> f64 {
        self.scheme.solver().last_barrier_parameter()
    }

    /// The advanced-step feedback for the measured state `z0` (SI): sets it as the problem's `z_0`
    /// and corrects the prepared plan by one back-substitution ([`Planner::feedback_x`]). The
    /// problem's `z_0` must still be the state the prepared plan was solved for. Does not allocate
    /// with the smooth predictor.
    pub fn feedback(&mut self, z0: &[f64; NX]) -> Result<FeedbackInfo, PlanError> {
        let ipm = self.scheme.solver_mut();
        let (rx, rc) = &mut self.feedback_rhs;
        self.transcription.initial_state_step(
            ipm.x(),
            ipm.lambda(),
            z0,
            InitialStateStep {
                primal: rx,
                constraints: rc,
            },
        );
        Ok(ipm.feedback(ParameterStep {
            primal: rx,
            constraints: rc,
        })?)
    }

    /// The primal point of the last [`Planner::feedback`] (the robot's units, as [`Plan::x`]).
    pub fn feedback_x(&self) -> &[f64] {
        self.scheme.solver().feedback_point().x
    }

    /// The primal-dual point of the last [`Planner::feedback`] (a warm start for the next step).
    pub fn feedback_point(&self) -> FeedbackPoint<'_> {
        self.scheme.solver().feedback_point()
    }

    /// The hard stage alone from `guess`.
    pub fn solve_warm(
        &mut self,
        guess: &[f64],
        settings: &PlannerSettings,
        observer: &mut dyn Observer,
    ) -> Result<Plan, PlanError> {
        if let Some(&tau) = self.taus.last() {
            self.transcription.set_relaxation(tau);
        }
        let warm = self.tightened(&settings.warm);
        let result =
            self.scheme
                .solve_hard(self.transcription.as_mut(), guess, None, &warm, observer)?;
        Ok(self.finish(result))
    }
}
