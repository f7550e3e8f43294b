//! Multi-start: the embedded OCP solved from several diverse starts in parallel, the best converged
//! plan kept.
//!
//! The embedded problem is non-convex and the local optimum a cold solve lands in depends on the
//! path (MODEL.md §5: task 2 has a feasible plan at J = 62.206 below the paper's scheme's 99.27).
//! [`solve`] runs `K` cold solves, each on a planner of its own, and keeps the best:
//!
//! 1. **Starts.** The first `K` of [`StartKind::sequence`]: the paper's scheme from the zero guess
//!    ([`Planner::solve_cold`], with its rescues: start 0, always), the same scheme with the penalty
//!    rows rescaled ([`StartKind::Rescaled`]), a guess along a rolling-kinematics path to the
//!    target, the zero guess with all-motor, all-brake and half `α`, the straight line to the
//!    target, then the 80 bang-bang torque patterns over the two halves of the horizon
//!    ([`StartKind::Torques`]) alternating with seeded random controls ([`StartKind::Perturbed`],
//!    reproducible from [`MultiStartSettings::seed`]). Every start but the first runs the paper's scheme
//!    ([`Planner::solve_scheme_from`]) from its guess.
//! 2. **Parallel.** The starts are solved on the current rayon pool (`par_iter`), each on a fresh
//!    planner, and collected in start order: a start's result depends neither on the others nor
//!    on the number of threads (a cold solve carries nothing from a planner's history; see
//!    `tests/determinism.rs`).
//! 3. **Budget.** With [`MultiStartSettings::budget`], every start but the first solves under a
//!    [`Deadline`] at `begin + budget` (its solves end `TimeLimit` before an iteration predicted to
//!    end after it), and a start that would begin after the deadline is not run
//!    ([`Candidate::skipped`]). Start 0 is never cut, so the result is never worse than the
//!    single start's. When the budget is hit the answer depends on timing
//!    ([`MultiStartResult::budget_hit`] says so); when it is not, it does not.
//! 4. **Duplicates.** A start whose guess (projected into the bounds) is the zero guess itself and
//!    whose rows keep their weights (in practice [`StartKind::Brake`] without bounds: the zero
//!    guess already has `α = 0`) would solve the paper's scheme from the paper's start, the first
//!    attempt of start 0 (bit for bit: `tests/multistart.rs`). Its plan would equal start 0's
//!    when that attempt converged, and is not converged otherwise, so it can never win; it is not
//!    run ([`Candidate::duplicate`]; measured: 28 of task 1's 282 iterations of 8 starts, 39 of
//!    task 2's 393).
//! 5. **Choice.** Among the converged plans (each within the planner's defect tolerance), the
//!    lowest objective wins; a later start must beat an earlier one by more than
//!    a relative [`TIE_TOLERANCE`] (ties go to the lower start index, so the same optimum found
//!    twice keeps the earlier plan bit for bit). With no converged start, start 0's plan is kept.
//!
//! `K = 1` is [`Planner::solve_cold`] itself, bit for bit.
//!
//! **Bounded `α`.** [`solve_bounded`] solves the problem with `α_j ∈ [l_j, u_j]` per interval
//! (a branch-and-bound node's fixed or bounded brake inputs, `crate::compare`): every start's
//! planner gets the bounds ([`Transcription::set_alpha_bounds`]) and every guess's `α_j` is
//! projected into them (clamped; the solver then pushes it strictly inside by its bound push).
//! The paper's start keeps the zero guess, whose `α = 0` the solver pushes into the bounds, as
//! the branch and bound's single cold solve of the node does.

use super::planner::{Plan, PlanError, Planner, PlannerSettings};
use crate::model::{NU, NX};
use crate::ocp::smooth::AlphaBoundsError;
use crate::ocp::{OcpConfig, Transcription};
use crate::solver::{Deadline, Silent, SolverStatus};
use rayon::prelude::*;
use serde::Serialize;
use std::time::{Duration, Instant};

/// A later start replaces an earlier one only when its objective is lower by more than this
/// relative amount.
pub const TIE_TOLERANCE: f64 = 1e-6;

/// Which start a candidate plan came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StartKind {
    /// The paper's scheme from the zero guess, with the planner's rescues.
    Paper,
    /// The paper's scheme from the zero guess with each velocity row's penalty weight multiplied
    /// by the square of the robot's nondimensional mass-matrix entry (momentum rows in absolute
    /// units instead of relative to the paper's robot): another penalty path.
    Rescaled,
    /// Nodes along a rolling-kinematics path from the initial pose to the target's (pose
    /// interpolated linearly, body velocities of that motion, wheels rolling), motors on, zero
    /// torque.
    Rolling,
    /// Nodes on the straight line from the initial state to the target (every component
    /// interpolated linearly; free components keep their initial value), motors on, zero torque.
    Straight,
    /// The zero guess with `α = 1` everywhere.
    Motor,
    /// The zero guess with `α = 1/2` everywhere.
    HalfAlpha,
    /// The zero guess with `α = 0` everywhere.
    Brake,
    /// The zero guess's nodes with random controls from the seeded stream `n`: `α` uniform in
    /// `[0, 1]`, torques uniform within `±a u_max`, the amplitude `a` cycling through 0.1, 0.3, 1
    /// with `n` (measured on task 2: random controls reach optima the paper's scheme misses, where
    /// perturbed node paths stall).
    Perturbed(u64),
    /// The zero guess's nodes, motors on, with bang-bang torques `u = s u_max` constant over each
    /// half of the horizon: the signs `s = (s1, s2)` of the first half and `(s3, s4)` of the
    /// second, each in `{−1, 0, 1}`, as the digits of the pattern `0 ≤ p < 81` in base 3
    /// (digit − 1), first half first. Measured: the paper's zero guess misses the maneuvers these
    /// reach (task 2: `[+, 0 | 0, −]` converges to J = 53.37 against the paper scheme's 99.27;
    /// task 1 at N = 10: 386.8 against 438.7, below the enumeration's best schedule).
    Torques(u8),
}

impl StartKind {
    /// The first `k` starts, in the order they are taken: paper, rescaled, rolling, motor, brake,
    /// half α; then the 80 torque patterns ([`StartKind::Torques`], two nonzero signs first, then
    /// three, four and one: [`TORQUE_ORDER`]) alternating with the perturbed starts 0, 1, …, a
    /// torque pattern first, with the straight line after the first pair (9th: the costliest
    /// start, 1192 iterations on task 1 against the paper's 28, kept out of the first 8); the
    /// perturbed starts alone after the last pattern. Measured with `slipmpc best`: each family finds optima the others miss (task 2:
    /// the torque pattern `[+, 0 | 0, −]`, J = 53.37; the paper's robot on a dry floor, line task:
    /// `perturbed-22` reaches 79.56, the best torque pattern 98.16; the Waffle's offset ice
    /// figure-eight: the straight line, 932, the best torque pattern 2946).
    pub fn sequence(k: usize) -> Vec<StartKind> {
        use StartKind::*;
        let mut all = vec![Paper, Rescaled, Rolling, Motor, Brake, HalfAlpha];
        let torques = torque_order();
        for (i, &p) in torques.iter().enumerate() {
            all.push(Torques(p));
            all.push(Perturbed(i as u64));
            if i == 0 {
                all.push(Straight);
            }
        }
        let (fixed, perturbed) = (all.len(), torques.len());
        (0..k)
            .map(|i| match all.get(i) {
                Some(&s) => s,
                None => Perturbed((perturbed + i - fixed) as u64),
            })
            .collect()
    }

    /// The signs `(s1, s2, s3, s4)` of torque pattern `p` ([`StartKind::Torques`]).
    pub fn torque_signs(p: u8) -> [i8; 4] {
        let p = p as i32;
        [p % 3, p / 3 % 3, p / 9 % 3, p / 27 % 3].map(|d| (d - 1) as i8)
    }

    /// The start's name (`paper`, `rescaled`, …, `perturbed-3`).
    pub fn name(&self) -> String {
        match self {
            StartKind::Paper => "paper".into(),
            StartKind::Rescaled => "rescaled".into(),
            StartKind::Rolling => "rolling".into(),
            StartKind::Straight => "straight".into(),
            StartKind::Motor => "motor".into(),
            StartKind::HalfAlpha => "half-alpha".into(),
            StartKind::Brake => "brake".into(),
            StartKind::Perturbed(n) => format!("perturbed-{n}"),
            StartKind::Torques(p) => {
                let c = |v: i8| match v {
                    1 => '+',
                    -1 => '-',
                    _ => '0',
                };
                let t = StartKind::torque_signs(*p);
                format!("torques{}{}|{}{}", c(t[0]), c(t[1]), c(t[2]), c(t[3]))
            }
        }
    }
}

/// The order of the torque patterns (module docs of [`StartKind::sequence`]): by the number of
/// nonzero signs, 2, 3, 4, then 1 (the zero pattern is the motor start), then by pattern.
pub const TORQUE_ORDER: [usize; 4] = [2, 3, 4, 1];

fn torque_order() -> Vec<u8> {
    let nonzero = |p: u8| {
        StartKind::torque_signs(p)
            .iter()
            .filter(|s| **s != 0)
            .count()
    };
    TORQUE_ORDER
        .iter()
        .flat_map(|&k| (0..81u8).filter(move |&p| nonzero(p) == k))
        .collect()
}

/// Settings of a multi-start solve.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiStartSettings {
    /// Number of starts `K ≥ 1`. Default 1 (the paper's single start).
    pub starts: usize,
    /// Wall-clock budget of the starts after the first; `None` for none. Default none.
    pub budget: Option<Duration>,
    /// Seed of the perturbed starts (stream `n` of start `Perturbed(n)` is seeded with
    /// `seed + n`). Default 0.
    pub seed: u64,
}

impl Default for MultiStartSettings {
    fn default() -> Self {
        Self {
            starts: 1,
            budget: None,
            seed: 0,
        }
    }
}

/// One start's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Candidate {
    /// The start.
    pub start: StartKind,
    /// Its name (as [`StartKind::name`]).
    pub name: String,
    /// The plan's status (`None` when skipped).
    pub status: Option<SolverStatus>,
    /// Its objective (NaN when skipped).
    pub objective: f64,
    /// Its largest defect in SI rate units (NaN when skipped).
    pub max_defect: f64,
    /// Solver iterations over every stage.
    pub iterations: usize,
    /// Wall time of the start (ms).
    pub ms: f64,
    /// Whether the start was not run because the budget had passed.
    pub skipped: bool,
    /// Whether the start was not run because its solve is the first attempt of start 0's (module
    /// docs, step 4).
    pub duplicate: bool,
}

/// The result of a multi-start solve.
#[derive(Debug, Clone)]
pub struct MultiStartResult {
    /// The best plan (start 0's when none converged).
    pub plan: Plan,
    /// Index of the winning start in [`MultiStartResult::candidates`].
    pub winner: usize,
    /// Every start's outcome, in start order.
    pub candidates: Vec<Candidate>,
    /// Whether the budget cut or skipped a start (the result may then depend on timing).
    pub budget_hit: bool,
    /// Wall time of the whole multi-start (ms).
    pub ms: f64,
}

impl MultiStartResult {
    /// The winning start.
    pub fn winning_start(&self) -> StartKind {
        self.candidates[self.winner].start
    }
}

/// Why a multi-start could not be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MultiStartError {
    /// A bad setting.
    #[error("multi-start setting `{field}` = {value}: {reason}")]
    Settings {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// A planner could not be built or refused a start.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The bounds of `α` were rejected (not one pair per interval, not `0 ≤ l < u ≤ 1`, or a
    /// transcription that keeps `α ∈ [0, 1]`).
    #[error("multi-start bounds of α: {0}")]
    AlphaBounds(#[from] AlphaBoundsError),
}

impl MultiStartSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), MultiStartError> {
        if self.starts == 0 {
            return Err(MultiStartError::Settings {
                field: "starts",
                value: "0".into(),
                reason: "at least one start is needed",
            });
        }
        if self.budget == Some(Duration::ZERO) {
            return Err(MultiStartError::Settings {
                field: "starts_budget_ms",
                value: "0".into(),
                reason: "a budget must be positive (leave it out for none)",
            });
        }
        Ok(())
    }
}

/// Solves `config` from the starts of `multi` on the current rayon pool and keeps the best plan
/// (module docs).
pub fn solve(
    config: OcpConfig,
    settings: &PlannerSettings,
    multi: &MultiStartSettings,
) -> Result<MultiStartResult, MultiStartError> {
    solve_bounded(config, settings, multi, &[])
}

/// [`solve`] with `α_j ∈ [bounds[j].0, bounds[j].1]` (module docs, *Bounded `α`*); `bounds` holds
/// one pair per interval, or none for `[0, 1]` everywhere.
pub fn solve_bounded(
    config: OcpConfig,
    settings: &PlannerSettings,
    multi: &MultiStartSettings,
    bounds: &[(f64, f64)],
) -> Result<MultiStartResult, MultiStartError> {
    multi.validate()?;
    if !bounds.is_empty() && bounds.len() != config.intervals {
        return Err(AlphaBoundsError::NoSuchInterval {
            interval: bounds.len() - 1,
            intervals: config.intervals,
        }
        .into());
    }
    let begin = Instant::now();
    let kinds = StartKind::sequence(multi.starts);
    let deadline = multi
        .budget
        .map(|b| Deadline::new(begin + b, Duration::ZERO));
    let outcomes: Vec<Outcome> = kinds
        .par_iter()
        .enumerate()
        .map(|(i, &kind)| {
            let start = Start {
                seed: multi.seed,
                kind,
                deadline: deadline.filter(|_| i > 0),
                bounds,
            };
            run_start(config, settings, &start)
        })
        .collect::<Result<_, MultiStartError>>()?;
    let candidates: Vec<Candidate> = kinds
        .iter()
        .zip(&outcomes)
        .map(|(&kind, outcome)| candidate(kind, outcome))
        .collect();
    let winner = choose(&candidates);
    let budget_hit = candidates
        .iter()
        .any(|c| c.skipped || c.status == Some(SolverStatus::TimeLimit));
    let Some(Outcome::Ran(plan)) = outcomes.into_iter().nth(winner) else {
        unreachable!("start 0 always runs and the winner ran");
    };
    let plan = *plan;
    Ok(MultiStartResult {
        plan,
        winner,
        candidates,
        budget_hit,
        ms: begin.elapsed().as_secs_f64() * 1e3,
    })
}

/// What one start runs.
struct Start<'a> {
    /// [`MultiStartSettings::seed`].
    seed: u64,
    kind: StartKind,
    deadline: Option<Deadline>,
    /// The bounds of `α` ([`solve_bounded`]; empty for `[0, 1]`).
    bounds: &'a [(f64, f64)],
}

/// What became of one start.
enum Outcome {
    /// It ran and ended with this plan (boxed: the other outcomes carry nothing).
    Ran(Box<Plan>),
    /// The deadline had passed before it began.
    Skipped,
    /// Its solve is start 0's first attempt (module docs, step 4).
    Duplicate,
}

/// One start on a planner of its own.
fn run_start(
    config: OcpConfig,
    settings: &PlannerSettings,
    start: &Start<'_>,
) -> Result<Outcome, MultiStartError> {
    let Start {
        seed,
        kind,
        deadline,
        bounds,
    } = *start;
    if deadline.is_some_and(|d| d.passed(Instant::now())) {
        return Ok(Outcome::Skipped);
    }
    let mut planner = Planner::new(config, settings)?;
    for (j, &(lo, hi)) in bounds.iter().enumerate() {
        planner.transcription_mut().set_alpha_bounds(j, lo, hi)?;
    }
    planner.set_deadline(deadline);
    let observer = &mut Silent;
    let plan = match kind {
        StartKind::Paper => planner.solve_cold(settings, observer)?,
        StartKind::Rescaled => {
            let t = planner.transcription();
            let mut x0 = t.zero_guess();
            project_alphas(t, bounds, &mut x0);
            let factors = rescaled_rows(t);
            planner.solve_scheme_from(&settings.scheme, &x0, &factors, observer)?
        }
        _ => {
            let t = planner.transcription();
            let mut x0 = guess(t, kind, seed);
            project_alphas(t, bounds, &mut x0);
            let zero = t.zero_guess();
            if x0
                .iter()
                .zip(&zero)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            {
                return Ok(Outcome::Duplicate);
            }
            planner.solve_scheme_from(&settings.scheme, &x0, &[], observer)?
        }
    };
    Ok(Outcome::Ran(Box::new(plan)))
}

/// Clamps every `α_j` of the guess `x` into `bounds[j]` (nothing for empty bounds).
fn project_alphas(t: &dyn Transcription, bounds: &[(f64, f64)], x: &mut [f64]) {
    let layout = t.layout();
    for (j, &(lo, hi)) in bounds.iter().enumerate() {
        let c = layout.control(j);
        x[c] = x[c].clamp(lo, hi);
    }
}

/// A start's summary.
fn candidate(start: StartKind, outcome: &Outcome) -> Candidate {
    match outcome {
        Outcome::Ran(p) => Candidate {
            start,
            name: start.name(),
            status: Some(p.status()),
            objective: p.objective,
            max_defect: p.max_defect,
            iterations: p.result.iterations,
            ms: p.result.time.as_secs_f64() * 1e3,
            skipped: false,
            duplicate: false,
        },
        Outcome::Skipped | Outcome::Duplicate => Candidate {
            start,
            name: start.name(),
            status: None,
            objective: f64::NAN,
            max_defect: f64::NAN,
            iterations: 0,
            ms: 0.0,
            skipped: matches!(outcome, Outcome::Skipped),
            duplicate: matches!(outcome, Outcome::Duplicate),
        },
    }
}

/// The index of the best acceptable candidate (module docs, step 4); 0 when none is acceptable.
/// A converged plan meets the planner's defect tolerance (every hard solve is tightened to it), so
/// the status alone decides.
pub fn choose(candidates: &[Candidate]) -> usize {
    let acceptable =
        |c: &Candidate| c.status == Some(SolverStatus::Converged) && c.objective.is_finite();
    let mut best: Option<usize> = None;
    for (i, c) in candidates.iter().enumerate() {
        if !acceptable(c) {
            continue;
        }
        match best {
            None => best = Some(i),
            Some(b) => {
                let jb = candidates[b].objective;
                if c.objective < jb - TIE_TOLERANCE * jb.abs() {
                    best = Some(i);
                }
            }
        }
    }
    best.unwrap_or(0)
}

/// The row factors of [`StartKind::Rescaled`]: 1 for the kinematic rows, the square of the
/// robot's nondimensional mass-matrix entry for each velocity row (empty when the transcription's
/// rows are not the eight state rows of each interval).
fn rescaled_rows(t: &dyn Transcription) -> Vec<f64> {
    let n = t.config().intervals;
    if t.num_constraints() != n * NX {
        return Vec::new();
    }
    let units = t.scaling().units;
    let mass = units.params_to_unit(&t.config().params).mass_diagonal();
    let mut f = vec![1.0; NX];
    for k in 0..5 {
        f[3 + k] = mass[k] * mass[k];
    }
    f
}

/// The SI node path of a start: `nodes[j]` for `j = 0..=N` (`nodes[0]` is the initial state).
fn path(config: &OcpConfig, kind: StartKind) -> Vec<[f64; NX]> {
    let n = config.intervals;
    let z0 = config.initial_state;
    let mut zf = config.target;
    for i in 0..NX {
        if config.free[i] {
            zf[i] = z0[i];
        }
    }
    let lerp = |s: f64| -> [f64; NX] { std::array::from_fn(|i| z0[i] + s * (zf[i] - z0[i])) };
    match kind {
        StartKind::Rolling => {
            let p = &config.params;
            let (dx, dy, dth) = (zf[0] - z0[0], zf[1] - z0[1], zf[2] - z0[2]);
            let t = config.horizon;
            (0..=n)
                .map(|j| {
                    if j == 0 {
                        return z0;
                    }
                    let mut z = lerp(j as f64 / n as f64);
                    let (s, c) = z[2].sin_cos();
                    // Body-frame velocities of the interpolated motion; wheels rolling:
                    // vx ± ω l + w r = 0.
                    let vx = (c * dx + s * dy) / t;
                    let om = dth / t;
                    z[3] = vx;
                    z[4] = 0.0;
                    z[5] = om;
                    z[6] = -(vx + om * p.half_track) / p.wheel_radius;
                    z[7] = -(vx - om * p.half_track) / p.wheel_radius;
                    if j == n {
                        for i in 3..NX {
                            z[i] = if config.free[i] { z[i] } else { zf[i] };
                        }
                    }
                    z
                })
                .collect()
        }
        StartKind::Straight => (0..=n).map(|j| lerp(j as f64 / n as f64)).collect(),
        _ => vec![[0.0; NX]; n + 1],
    }
}

/// The guess of a start in the transcription's variables (the robot's units).
fn guess(t: &dyn Transcription, kind: StartKind, seed: u64) -> Vec<f64> {
    let config = *t.config();
    let layout = *t.layout();
    let scaling = *t.scaling();
    let mut x = t.zero_guess();
    let alpha = match kind {
        StartKind::Brake => 0.0,
        StartKind::HalfAlpha => 0.5,
        _ => 1.0,
    };
    let with_nodes = matches!(kind, StartKind::Rolling | StartKind::Straight);
    let nodes = path(&config, kind);
    let (mut rng, amplitude) = match kind {
        StartKind::Perturbed(n) => (
            Some(SplitMix(seed.wrapping_add(n))),
            [0.1, 0.3, 1.0][(n % 3) as usize],
        ),
        _ => (None, 0.0),
    };
    let n = layout.intervals();
    for j in 0..n {
        let c = layout.control(j);
        x[c] = alpha;
        if let StartKind::Torques(p) = kind {
            let t = StartKind::torque_signs(p);
            let half = if 2 * j < n { 0 } else { 2 };
            for k in 1..NU {
                let limit = config.params.torque_limit / scaling.control[k];
                x[c + k] = f64::from(t[half + k - 1]) * limit;
            }
        }
        if let Some(rng) = rng.as_mut() {
            x[c] = rng.uniform();
            for k in 1..NU {
                let limit = config.params.torque_limit / scaling.control[k];
                x[c + k] = amplitude * limit * (2.0 * rng.uniform() - 1.0);
            }
        }
        let Some(o) = layout.node(j + 1).filter(|_| with_nodes) else {
            continue;
        };
        for i in 0..NX {
            x[o + i] = nodes[j + 1][i] / scaling.state[i];
        }
    }
    x
}

/// SplitMix64 (Steele, Lea & Flood 2014): a small, seedable, portable random stream.
struct SplitMix(u64);

impl SplitMix {
    /// The next number, uniform in `[0, 1)`.
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sequence_starts_with_the_papers_start_and_then_perturbs() {
        let s = StartKind::sequence(170);
        assert_eq!(s[0], StartKind::Paper);
        assert_eq!(s[8], StartKind::Straight);
        // The 80 nonzero torque patterns, each once, two nonzero signs first, alternating with
        // the perturbed starts 0..80, then the perturbed starts alone.
        let at = |i: usize| if i == 0 { 6 } else { 7 + 2 * i };
        let mut patterns: Vec<u8> = (0..80)
            .map(|i| match s[at(i)] {
                StartKind::Torques(p) => p,
                other => panic!("{other:?}"),
            })
            .collect();
        for i in 0..80 {
            assert_eq!(s[at(i) + 1], StartKind::Perturbed(i as u64));
        }
        let first = StartKind::torque_signs(patterns[0]);
        assert_eq!(first.iter().filter(|v| **v != 0).count(), 2);
        patterns.sort();
        patterns.dedup();
        assert_eq!(patterns.len(), 80);
        assert!(!patterns.contains(&40)); // all signs zero: the motor start
        assert_eq!(s[167], StartKind::Perturbed(80));
        assert_eq!(s[169].name(), "perturbed-82");
        assert_eq!(StartKind::Torques(0).name(), "torques--|--");
        assert_eq!(StartKind::torque_signs(80), [1, 1, 1, 1]);
    }

    #[test]
    fn the_rolling_path_rolls_and_ends_on_the_target() {
        let config = OcpConfig::default();
        let nodes = path(&config, StartKind::Rolling);
        let p = config.params;
        for z in &nodes[1..nodes.len() - 1] {
            let [a, b] = crate::model::slip_velocities(&p, z);
            assert!(a[0].abs() < 1e-12 && b[0].abs() < 1e-12, "{z:?}");
        }
        let last = nodes.last().unwrap();
        assert_eq!(last[..3], config.target[..3]);
    }

    #[test]
    fn the_random_stream_is_uniform_and_reproducible() {
        let mut a = SplitMix(7);
        let mut b = SplitMix(7);
        let xs: Vec<f64> = (0..10_000).map(|_| a.uniform()).collect();
        assert!(xs
            .iter()
            .zip((0..10_000).map(|_| b.uniform()))
            .all(|(x, y)| *x == y));
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        // The mean of 10⁴ uniforms has standard deviation 1/sqrt(12·10⁴) ≈ 0.0029.
        assert!((mean - 0.5).abs() < 0.012, "{mean}");
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
    }

    #[test]
    fn ties_go_to_the_earlier_start_and_unconverged_plans_never_win() {
        let c = |objective, status| Candidate {
            start: StartKind::Paper,
            name: String::new(),
            status: Some(status),
            objective,
            max_defect: 0.0,
            iterations: 0,
            ms: 0.0,
            skipped: false,
            duplicate: false,
        };
        use SolverStatus::*;
        let cs = [
            c(10.0, Converged),
            c(10.0 * (1.0 - 1e-12), Converged),
            c(1.0, Stalled),
            c(9.0, Converged),
        ];
        assert_eq!(choose(&cs), 3);
        assert_eq!(choose(&cs[..3]), 0);
        assert_eq!(choose(&[c(5.0, Stalled)]), 0);
    }
}
