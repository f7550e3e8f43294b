//! The paper's claim, measured: the embedded (relaxed) problem against combinatorial search over
//! brake schedules.
//!
//! The paper's central claim is that embedding the discrete brake input `α ∈ {0, 1}` into
//! `α ∈ [0, 1]` (Eq. 20) turns a problem of combinatorial complexity into one smooth NLP, and that
//! the embedded optimum can be approached by switched solutions. [`run_compare`] measures this on
//! one task for a list of grid sizes `N` (horizon `T` fixed, `h = T/N`), with four methods:
//!
//! 1. **Relaxed** ([`Method::Relaxed`]): the embedded NLP, `α_j ∈ [0, 1]`, solved by the paper's
//!    cold scheme (penalty stages `c4 = 1 … 1e4` from the zero guess, then the hard stage). One NLP.
//! 2. **SUR + re-solve** ([`Method::Sur`]): [sum-up rounding](sur) of the relaxed `α` to a binary
//!    schedule `β` (running integral deviation at most `h/2`), then the NLP with `α` fixed to `β`
//!    and the torques `u` re-optimised, started as [`CompareConfig::resolve_start`] says (by default
//!    the warm hard stage from the relaxed solution, the cold scheme only if that fails). Its wall time
//!    and NLP count include the relaxed solve it starts from.
//! 3. **Enumeration** ([`Method::Enumeration`]): every schedule `α ∈ {0, 1}^N`, each a smooth NLP
//!    with `α` fixed, solved in parallel on a rayon pool with one planner (the smooth
//!    transcription and the scheme's solver memory, as in [`Planner`](crate::mpc::Planner)) per
//!    worker thread, allocated once per worker and `N` and reused for all its NLPs. The best
//!    converged objective is the *reference optimum* of the hybrid problem on that grid. Skipped
//!    above [`CompareConfig::max_enumeration_intervals`] (`2^N` NLPs).
//! 4. **Branch and bound** ([`Method::BranchAndBound`]): best-first search over partial schedules.
//!    A node fixes some `α_j` (tight bounds) and leaves the others in `[0, 1]`; its bound is the
//!    embedded solve of that node (warm from its parent's solution and/or cold, per
//!    [`CompareConfig::node_start`]). Nodes are taken in increasing order of their parent's bound;
//!    a node is pruned when its bound is not below the incumbent by more than
//!    [`CompareConfig::bnb_relative_tolerance`]. A node whose relaxed `α` are all within
//!    [`CompareConfig::integrality_tolerance`] of 0 or 1 is a binary solution: it updates the
//!    incumbent and is not branched. Otherwise it branches on the most fractional free `α_j`
//!    (largest `min(α_j, 1 − α_j)`), the child nearer to the relaxed value first on ties.
//!
//!    **Non-converged nodes.** A relaxed solve that does not converge gives no valid bound, so it
//!    is never pruned on its own objective: the node keeps the bound it inherited from its parent
//!    (the parent's relaxation contains the node's problem, so that bound is still a relaxation
//!    bound) and is branched, on the most fractional free `α` of the non-converged point if it is
//!    finite, otherwise on the first free interval; its children are warm-started from the parent's
//!    solution, not from the failed point. A non-converged solve of a fully fixed node (a leaf) gives
//!    no incumbent, exactly as a non-converged NLP of the enumeration is not a candidate. Such nodes
//!    are counted ([`BnbStats::unconverged_nodes`]). The search stops at
//!    [`CompareConfig::max_bnb_nodes`] node solves ([`BnbStats::complete`] is then `false`).
//!
//!    **Multi-start nodes** ([`CompareConfig::bnb_starts`] `= K > 1`). After the node's single
//!    solve, the node's problem (its fixed `α_j` bounded to `[0, δ]` or `[1 − δ, 1]`, the free
//!    ones `[0, 1]`) is solved by a `K`-start multi-start
//!    ([`multistart::solve_bounded`](crate::mpc::multistart::solve_bounded), every start's `α`
//!    projected into the bounds). The lower converged objective of the two is the node's bound,
//!    its solution the children's warm start and the point the node branches on. A lower bound
//!    makes fewer prunes wrong: a local solve above the node's true relaxed optimum can prune
//!    the subtree of a better schedule. The nodes where the multi-start was lower are listed
//!    ([`BnbMultiStart::improved`]): where the single solve's bound was only local.
//!
//! # Local optima
//!
//! Every NLP here is nonconvex and an interior-point solve returns a *local* optimum. The
//! enumeration's "optimum" is therefore the best over schedules of *local* solves, not a certified
//! global optimum; the relaxed objective is a lower bound of it only up to that caveat (a local
//! solve of the relaxation may land above a schedule's local solve); and branch and bound, whose
//! bounds are local solves too, can prune the subtree of the reference schedule. The outputs say
//! so ([`CompareReport::note`]); the gaps measure exactly this.
//!
//! ## Measured on task 1 (T = 8 s, N = 4…12)
//!
//! The paper's cold scheme from the zero guess lands in a local optimum of the relaxation that is
//! *above* the best schedule's local solve for N ≥ 6 (e.g. N = 8: relaxed 673.6, best schedule
//! 579.2); the relaxed NLP warm-started from the best schedule's solution descends to 492.9, below
//! it, as a relaxation should ([`IntervalsReport::relaxed_from_reference`]). The relaxed `α` are
//! nearly bang-bang there, so SUR barely changes them, and branch and bound stops at its root (the
//! root relaxation is already binary): both return the scheme's local optimum, not the
//! enumeration's.
//!
//! # Fixing `α`
//!
//! The solver requires `lower < upper` strictly. A fixed `α_j = a ∈ {0, 1}` gets the bounds
//! `[a − δ, a + δ] ∩ [0, 1]`, i.e. `[0, δ]` or `[1 − δ, 1]` with `δ` = [`FIX_WIDTH`] `= 1e-7`,
//! set through [`SmoothTranscription::set_alpha_bounds`](crate::ocp::SmoothTranscription::set_alpha_bounds)
//! (IPOPT's `bound_relax_factor` treats fixed variables the same way). The objective then differs
//! from the exactly fixed one by `O(δ)`.
//!
//! # Outputs
//!
//! [`write_compare`] writes `compare.json` (the whole [`CompareReport`]), `compare.csv` (one row per
//! `N` and method) and `compare.png` (wall time against `N` on a log scale; objective gap to the
//! reference against `N`).

mod bnb;
mod enumeration;
mod output;
pub mod sur;
mod worker;

use std::time::Instant;

use serde::Serialize;

pub use output::{compare_data, format_table, write_compare, CSV_HEADER};
pub use sur::{deviation_bound, integral_deviation, sum_up_rounding, SurError};
pub use worker::{fixed_alpha_bounds, StatusTally};

use crate::mpc::{PlanError, PlannerSettings, Predictor};
use crate::ocp::smooth::AlphaBoundsError;
use crate::ocp::{ConfigError, OcpConfig};
use worker::{Schedule, Worker};

/// Half-width `δ` of the bounds that fix a binary `α` (see the [module docs](self#fixing-α)).
pub const FIX_WIDTH: f64 = 1e-7;

/// What the outputs say about local optima.
///
/// (With [`CompareConfig::bnb_starts`] `> 1` the bounds are the best of several local solves: still
/// local, less often above the node's relaxed optimum.)
pub const LOCAL_OPTIMA_NOTE: &str = "Every NLP is nonconvex and solved to a local optimum. The \
enumeration's optimum is the best over all brake schedules of local solves (not a certified global \
optimum); the relaxed objective bounds it from below only up to that caveat; branch and bound uses \
local relaxed solves as bounds.";

/// How an NLP with (partly) fixed `α` is started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// The paper's cold scheme from the zero guess (penalty stages, then the hard stage).
    Cold,
    /// The hard stage alone from a warm guess: the relaxed (or parent node's) solution with the
    /// fixed `α` replaced by their values. Cheap, but often stalls (measured on task 1).
    Warm,
    /// Warm; if that does not converge, cold.
    WarmThenCold,
    /// Both warm and cold; the better converged result is kept (two NLPs).
    Best,
}

impl Start {
    /// `snake_case` name, as in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            Start::Cold => "cold",
            Start::Warm => "warm",
            Start::WarmThenCold => "warm_then_cold",
            Start::Best => "best",
        }
    }
}

/// What [`run_compare`] does.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareConfig {
    /// Title of the figure and the report (e.g. the scenario's name).
    pub title: String,
    /// The base problem; its `intervals` is replaced by each entry of
    /// [`intervals`](Self::intervals), the horizon `T` is kept.
    pub ocp: OcpConfig,
    /// The numbers of intervals `N` to compare, in the order given.
    pub intervals: Vec<usize>,
    /// Settings of every NLP solve (cold scheme and warm hard stage). The predictor must be
    /// [`Predictor::Smooth`]: `α` is fixed through
    /// [`SmoothTranscription::set_alpha_bounds`](crate::ocp::SmoothTranscription::set_alpha_bounds).
    pub planner: PlannerSettings,
    /// Threads of the enumeration's rayon pool; `None` for rayon's default (one per core).
    pub threads: Option<std::num::NonZeroUsize>,
    /// Start of the SUR re-solve. Default [`Start::WarmThenCold`]: measured on task 1,
    /// N = 4…14, the warm hard stage from the relaxed solution converged in 6 of 6 cases, the cold
    /// scheme in 5 of 6 (stalled at N = 12), with the same objective where both converged.
    pub resolve_start: Start,
    /// Start of each enumerated NLP (warm from the relaxed solution). Default [`Start::Cold`], one
    /// NLP per schedule (task 1, N = 8: 29 of 256 schedules without a converged solve;
    /// [`Start::WarmThenCold`] leaves 12 at about 1.4 times the NLPs and the same optimum).
    pub enumeration_start: Start,
    /// Start of each branch-and-bound node (warm from the parent's solution). Default
    /// [`Start::Cold`].
    pub node_start: Start,
    /// Largest `N` that is enumerated (`2^N` NLPs). Default 14.
    pub max_enumeration_intervals: usize,
    /// Largest `N` that branch and bound is run for (at most 64). Default 64.
    pub max_bnb_intervals: usize,
    /// Largest number of node solves of one branch and bound. Default 65536.
    pub max_bnb_nodes: usize,
    /// Branch and bound prunes a node whose bound `b` satisfies `b ≥ J_inc − tol·|J_inc|` for the
    /// incumbent `J_inc`. Default 1e-6.
    pub bnb_relative_tolerance: f64,
    /// A relaxed `α` within this distance of 0 or 1 counts as binary. Default 1e-6.
    pub integrality_tolerance: f64,
    /// Rebuild the solver memory before every NLP. Default `true`. Since the solver carries
    /// nothing from one solve to the next (the inertia correction's `δw`, the filter and the stall
    /// counter start afresh; `tests/determinism.rs`), a reused solver gives bit-identical results
    /// (`worker::tests::reused_solves_repeat`), so the enumeration's results do not depend on the
    /// order in which rayon hands schedules to the workers either way. (Before that fix, task 1 at
    /// N = 12 alternated between J = 315.456 and 310.089 on one reused solver.) A rebuild costs one
    /// allocation of the solver's workspace (small against a solve); `false` reuses it
    /// (allocation once per worker).
    pub fresh_solver: bool,
    /// Starts of the multi-start relaxation ([`IntervalsReport::multistart`],
    /// [`crate::mpc::multistart`]); 1 for none. Default 32 (the scenarios' `[solver] starts`).
    pub relaxed_starts: usize,
    /// Starts of each branch-and-bound node's multi-start relaxation (module docs, *multi-start
    /// nodes*; `compare --bnb-starts K`); 1 for the node's single solve alone. Default 1: a node
    /// then costs one NLP instead of `K + 1` (task 1 with `K = 8`: see the README's multi-start
    /// section for the measured gain and cost).
    pub bnb_starts: usize,
}

impl Default for CompareConfig {
    /// Task 1 (`OcpConfig::default()`), `N = 4, 6, …, 14`.
    fn default() -> Self {
        Self {
            title: "task 1".to_string(),
            ocp: OcpConfig::default(),
            intervals: vec![4, 6, 8, 10, 12, 14],
            planner: PlannerSettings::default(),
            threads: None,
            resolve_start: Start::WarmThenCold,
            enumeration_start: Start::Cold,
            node_start: Start::Cold,
            max_enumeration_intervals: 14,
            max_bnb_intervals: 64,
            max_bnb_nodes: 1 << 16,
            bnb_relative_tolerance: 1e-6,
            integrality_tolerance: 1e-6,
            fresh_solver: true,
            relaxed_starts: crate::scenario::solver::DEFAULT_STARTS,
            bnb_starts: 1,
        }
    }
}

/// Why a comparison could not be run (bad input, or a solver that refused the problem). A solve
/// that does not converge is not an error: it is counted in the [`StatusTally`].
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The list of `N` is empty.
    #[error("no numbers of intervals to compare")]
    NoIntervals,
    /// A setting is out of range.
    #[error("compare setting `{field}`: {reason}")]
    Setting {
        /// The setting.
        field: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// The OCP with some `N` is not a valid problem.
    #[error("N = {intervals}: {source}")]
    Config {
        /// The offending `N`.
        intervals: usize,
        /// Why.
        #[source]
        source: ConfigError,
    },
    /// The planner or the solver rejected the problem.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// Bounds of `α` were rejected (a bug if it happens).
    #[error(transparent)]
    AlphaBounds(#[from] AlphaBoundsError),
    /// The rayon pool could not be built.
    #[error("cannot build the thread pool: {0}")]
    ThreadPool(String),
}

/// The four methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The embedded NLP, `α ∈ [0, 1]`.
    Relaxed,
    /// Sum-up rounding of the relaxed `α`, then a re-solve with `α` fixed.
    Sur,
    /// All `2^N` schedules.
    Enumeration,
    /// Branch and bound over `α` with the relaxed problem as the bound.
    BranchAndBound,
}

impl Method {
    /// All methods, in output order.
    pub const ALL: [Method; 4] = [
        Method::Relaxed,
        Method::Sur,
        Method::Enumeration,
        Method::BranchAndBound,
    ];

    /// `snake_case` name, as in `compare.json` and `compare.csv`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Relaxed => "relaxed",
            Method::Sur => "sur_resolve",
            Method::Enumeration => "enumeration",
            Method::BranchAndBound => "branch_and_bound",
        }
    }

    /// Name in the figure's legend.
    pub fn label(self) -> &'static str {
        match self {
            Method::Relaxed => "embedded (relaxed)",
            Method::Sur => "embedded + SUR + re-solve",
            Method::Enumeration => "enumeration (2^N)",
            Method::BranchAndBound => "branch and bound",
        }
    }
}

/// Where the reference optimum of one `N` comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSource {
    /// The enumeration (the best local solve over all schedules).
    Enumeration,
    /// A complete branch and bound (the enumeration was skipped).
    BranchAndBound,
    /// The best binary solution any method found (neither of the above available).
    BestFound,
}

/// One method's result at one `N`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodOutcome {
    /// The method.
    pub method: Method,
    /// Why the method was not run (`None` if it was).
    pub skipped: Option<String>,
    /// The method's objective `J`: the relaxed optimum, or the best converged binary schedule's.
    /// `None` if skipped or if no solve converged.
    pub objective: Option<f64>,
    /// `(J − J_ref) / |J_ref|` against the reference optimum of this `N`.
    pub gap: Option<f64>,
    /// `J − J_ref`.
    pub abs_gap: Option<f64>,
    /// Wall time of the method's solves in ms (workspace allocation excluded).
    pub wall_ms: f64,
    /// Number of NLPs solved (a cold scheme or a warm hard stage counts as one).
    pub nlps: usize,
    /// Solver iterations over all of them.
    pub iterations: usize,
    /// Their statuses; `statuses.failed()` is the number of non-converged NLPs.
    pub statuses: StatusTally,
    /// The schedule `α_j` found: relaxed values for [`Method::Relaxed`], 0/1 otherwise; empty if
    /// none.
    pub schedule: Vec<f64>,
}

impl MethodOutcome {
    fn skipped(method: Method, reason: String) -> Self {
        Self {
            method,
            skipped: Some(reason),
            objective: None,
            gap: None,
            abs_gap: None,
            wall_ms: 0.0,
            nlps: 0,
            iterations: 0,
            statuses: StatusTally::default(),
            schedule: Vec::new(),
        }
    }

    /// Whether the method ran.
    pub fn ran(&self) -> bool {
        self.skipped.is_none()
    }
}

/// Statistics of one branch and bound.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct BnbStats {
    /// Nodes whose relaxation was solved.
    pub nodes: usize,
    /// Nodes pruned (before or after their solve).
    pub pruned: usize,
    /// Nodes whose relaxed solution was binary (incumbent candidates).
    pub integral: usize,
    /// Nodes whose relaxed solve did not converge (branched on the inherited bound).
    pub unconverged_nodes: usize,
    /// Nodes whose converged relaxed objective lies below the bound they inherited by more than
    /// [`CompareConfig::bnb_relative_tolerance`]: the node's problem is a restriction of its
    /// parent's, so this proves the parent's bound was only a local solve's.
    pub below_parent: usize,
    /// Whether the search finished (did not hit the node limit).
    pub complete: bool,
}

/// Branch and bound's multi-start nodes ([`CompareConfig::bnb_starts`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BnbMultiStart {
    /// Starts per node.
    pub starts: usize,
    /// The root's bound (the lower of its single solve and its multi-start; `None` if neither
    /// converged).
    pub root_bound: Option<f64>,
    /// The nodes whose multi-start relaxation was lower than their single solve (by more than
    /// [`CompareConfig::bnb_relative_tolerance`], or converged where it did not), in solve order.
    pub improved: Vec<ImprovedNode>,
}

/// A branch-and-bound node whose relaxation the multi-start improved.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImprovedNode {
    /// Its schedule, interval by interval: `1` motor, `0` brake (fixed), `-` free.
    pub schedule: String,
    /// Its depth (fixed intervals).
    pub depth: usize,
    /// The single solve's objective (`None` if it did not converge).
    pub single: Option<f64>,
    /// The multi-start's.
    pub multistart: f64,
    /// The start that found it.
    pub start: String,
}

/// Everything measured at one `N`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntervalsReport {
    /// Number of intervals `N`.
    pub intervals: usize,
    /// Step `h = T/N`.
    pub step: f64,
    /// The reference optimum `J_ref` the gaps are measured against, if any binary solution
    /// converged.
    pub reference: Option<f64>,
    /// Where it comes from.
    pub reference_source: Option<ReferenceSource>,
    /// The relaxed (embedded) solve.
    pub relaxed: MethodOutcome,
    /// Sum-up rounding and the re-solve.
    pub sur: MethodOutcome,
    /// `max_k |Σ_{j≤k} (α_j − β_j) h|` of the rounding (`None` if SUR was skipped).
    pub sur_deviation: Option<f64>,
    /// Its guaranteed bound `h/2`.
    pub sur_bound: f64,
    /// The enumeration.
    pub enumeration: MethodOutcome,
    /// Schedules of the enumeration without any converged solve (not candidates for its optimum).
    pub unsolved_schedules: usize,
    /// Branch and bound.
    pub branch_and_bound: MethodOutcome,
    /// Branch-and-bound statistics.
    pub bnb: BnbStats,
    /// Its multi-start nodes (`None` with one start per node).
    pub bnb_multistart: Option<BnbMultiStart>,
    /// Diagnostic of the relaxation's local optima (not a method, not timed): the relaxed NLP
    /// (`α ∈ [0, 1]`) solved by the warm hard stage from the solution of the enumeration's best
    /// schedule. A local solve of the relaxation started at the best binary point; when it is below
    /// the cold relaxed objective, the paper's scheme from the zero guess ended in a worse local
    /// optimum of the relaxation. `None` without an enumeration or if it did not converge.
    pub relaxed_from_reference: Option<f64>,
    /// The embedded NLP by a multi-start of [`CompareConfig::relaxed_starts`] cold starts
    /// (`None` for one start): a better local optimum of the relaxation than the paper's scheme's.
    pub multistart: Option<MultiStartRelaxation>,
}

/// The relaxation by multi-start, against the cold relaxed solve and the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MultiStartRelaxation {
    /// Its objective (`None` if no start converged).
    pub objective: Option<f64>,
    /// The start that found it.
    pub start: String,
    /// Number of starts.
    pub starts: usize,
    /// Wall time (ms).
    pub wall_ms: f64,
    /// `(J_ms − J_ref)/|J_ref|`: the multi-start embedding's gap to the reference optimum.
    pub gap: Option<f64>,
    /// `(J_relaxed − J_ms)/|J_ms|`: how far above the multi-start relaxation the paper's scheme
    /// ends.
    pub relaxed_gap: Option<f64>,
    /// Whether branch and bound's root bound (the cold relaxed objective, or
    /// [`BnbMultiStart::root_bound`] with multi-start nodes) lies above this multi-start
    /// relaxation by more than [`CompareConfig::bnb_relative_tolerance`]: the bound is then only a
    /// local solve's, and branch and bound may have pruned better schedules.
    pub bnb_bound_is_local: bool,
}

impl IntervalsReport {
    /// The four outcomes in [`Method::ALL`] order.
    pub fn outcomes(&self) -> [&MethodOutcome; 4] {
        [
            &self.relaxed,
            &self.sur,
            &self.enumeration,
            &self.branch_and_bound,
        ]
    }

    /// The outcome of `method`.
    pub fn outcome(&self, method: Method) -> &MethodOutcome {
        match method {
            Method::Relaxed => &self.relaxed,
            Method::Sur => &self.sur,
            Method::Enumeration => &self.enumeration,
            Method::BranchAndBound => &self.branch_and_bound,
        }
    }
}

/// The whole comparison.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// Title (the scenario).
    pub title: String,
    /// Horizon `T` in s.
    pub horizon: f64,
    /// Threads of the enumeration's pool.
    pub threads: usize,
    /// Start of the SUR re-solve.
    pub resolve_start: Start,
    /// Start of each enumerated NLP.
    pub enumeration_start: Start,
    /// Start of each branch-and-bound node.
    pub node_start: Start,
    /// The caveat about local optima ([`LOCAL_OPTIMA_NOTE`]).
    pub note: String,
    /// One entry per `N`, in the order of [`CompareConfig::intervals`].
    pub rows: Vec<IntervalsReport>,
}

fn validate(config: &CompareConfig) -> Result<(), CompareError> {
    if config.intervals.is_empty() {
        return Err(CompareError::NoIntervals);
    }
    for &n in &config.intervals {
        OcpConfig {
            intervals: n,
            ..config.ocp
        }
        .validate()
        .map_err(|source| CompareError::Config {
            intervals: n,
            source,
        })?;
    }
    if config.planner.predictor != Predictor::Smooth {
        return Err(CompareError::Setting {
            field: "planner.predictor",
            reason: "the comparison fixes α through the smooth transcription's bounds: use the smooth predictor",
        });
    }
    if config.bnb_starts == 0 {
        return Err(CompareError::Setting {
            field: "bnb_starts",
            reason: "must be at least 1 (1: the node's single solve alone)",
        });
    }
    if config.max_bnb_nodes == 0 {
        return Err(CompareError::Setting {
            field: "max_bnb_nodes",
            reason: "must be at least 1",
        });
    }
    for (field, v) in [
        ("bnb_relative_tolerance", config.bnb_relative_tolerance),
        ("integrality_tolerance", config.integrality_tolerance),
    ] {
        if !(v.is_finite() && (0.0..0.5).contains(&v)) {
            return Err(CompareError::Setting {
                field,
                reason: "must be a finite number in [0, 0.5)",
            });
        }
    }
    Ok(())
}

/// Runs the comparison of the [module docs](self) for every `N` of `config`.
pub fn run_compare(config: &CompareConfig) -> Result<CompareReport, CompareError> {
    run_compare_with(config, &mut |_| {})
}

/// [`run_compare`], calling `on_row` with each `N`'s results as soon as they are measured (e.g. to
/// print progress).
pub fn run_compare_with(
    config: &CompareConfig,
    on_row: &mut dyn FnMut(&IntervalsReport),
) -> Result<CompareReport, CompareError> {
    validate(config)?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = config.threads {
        builder = builder.num_threads(t.get());
    }
    let pool = builder
        .build()
        .map_err(|e| CompareError::ThreadPool(e.to_string()))?;
    let mut rows = Vec::with_capacity(config.intervals.len());
    for &n in &config.intervals {
        let row = compare_one(config, n, &pool)?;
        on_row(&row);
        rows.push(row);
    }
    Ok(CompareReport {
        title: config.title.clone(),
        horizon: config.ocp.horizon,
        threads: pool.current_num_threads(),
        resolve_start: config.resolve_start,
        enumeration_start: config.enumeration_start,
        node_start: config.node_start,
        note: LOCAL_OPTIMA_NOTE.to_string(),
        rows,
    })
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The outcome of one [`worker::Attempt`] as a method's result (the schedule read from the plan).
fn outcome_of(
    method: Method,
    worker: &Worker,
    attempt: &worker::Attempt,
    wall_ms: f64,
) -> MethodOutcome {
    let mut schedule = vec![0.0; worker.intervals()];
    worker.alphas(&attempt.plan.x, &mut schedule);
    MethodOutcome {
        method,
        skipped: None,
        objective: (attempt.converged() && attempt.plan.objective.is_finite())
            .then_some(attempt.plan.objective),
        gap: None,
        abs_gap: None,
        wall_ms,
        nlps: attempt.nlps,
        iterations: attempt.iterations,
        statuses: attempt.statuses,
        schedule,
    }
}

fn compare_one(
    config: &CompareConfig,
    n: usize,
    pool: &rayon::ThreadPool,
) -> Result<IntervalsReport, CompareError> {
    let ocp = OcpConfig {
        intervals: n,
        ..config.ocp
    };
    let h = ocp.step();
    let widths = vec![h; n];
    let mut worker = Worker::new(ocp, &config.planner, config.fresh_solver)?;

    // 1. Relaxed.
    let t = Instant::now();
    let relaxed = worker.solve(Schedule::default(), Start::Cold, None, &config.planner)?;
    let relaxed_ms = ms(t);
    let relaxed_out = outcome_of(Method::Relaxed, &worker, &relaxed, relaxed_ms);

    // 2. SUR + re-solve.
    let t = Instant::now();
    let mut alpha = vec![0.0; n];
    worker.alphas(&relaxed.plan.x, &mut alpha);
    let mut beta = vec![0.0; n];
    let (sur_out, sur_deviation) = match sum_up_rounding(&alpha, &widths, &mut beta) {
        Err(e) => (
            MethodOutcome::skipped(Method::Sur, format!("sum-up rounding failed: {e}")),
            None,
        ),
        Ok(()) => {
            let ones = beta
                .iter()
                .enumerate()
                .fold(0u64, |m, (j, &b)| if b == 1.0 { m | 1u64 << j } else { m });
            let deviation = integral_deviation(&alpha, &widths, &beta).ok();
            let attempt = worker.solve(
                Schedule::complete(n, ones),
                config.resolve_start,
                Some(&relaxed.plan.x),
                &config.planner,
            )?;
            let mut out = outcome_of(Method::Sur, &worker, &attempt, relaxed_ms + ms(t));
            out.nlps += relaxed.nlps;
            out.iterations += relaxed.iterations;
            out.statuses.merge(&relaxed.statuses);
            out.schedule.copy_from_slice(&beta);
            (out, deviation)
        }
    };

    // 3. Enumeration.
    let (enumeration, unsolved_schedules) = if n > config.max_enumeration_intervals {
        let skipped = MethodOutcome::skipped(
            Method::Enumeration,
            format!(
                "N = {n} > max_enumeration_intervals = {} (2^N NLPs)",
                config.max_enumeration_intervals
            ),
        );
        (skipped, 0)
    } else {
        enumeration::enumerate(config, ocp, &relaxed.plan.x, pool)?
    };

    // 4. Branch and bound.
    let (branch_and_bound, bnb, bnb_multistart) = if n > config.max_bnb_intervals.min(64) {
        (
            MethodOutcome::skipped(
                Method::BranchAndBound,
                format!(
                    "N = {n} > max_bnb_intervals = {} (at most 64)",
                    config.max_bnb_intervals.min(64)
                ),
            ),
            BnbStats::default(),
            None,
        )
    } else {
        // The nodes' multi-starts run on the comparison's pool.
        pool.install(|| bnb::branch_and_bound(config, &mut worker))?
    };

    let mut row = IntervalsReport {
        intervals: n,
        step: h,
        reference: None,
        reference_source: None,
        relaxed: relaxed_out,
        sur: sur_out,
        sur_deviation,
        sur_bound: deviation_bound(&widths),
        enumeration,
        unsolved_schedules,
        branch_and_bound,
        bnb,
        bnb_multistart,
        relaxed_from_reference: None,
        multistart: None,
    };
    set_gaps(&mut row);
    row.multistart = multistart_relaxation(config, ocp, &row)?;
    if row.enumeration.objective.is_some() {
        let ones = row
            .enumeration
            .schedule
            .iter()
            .enumerate()
            .fold(0u64, |m, (j, &b)| if b == 1.0 { m | 1u64 << j } else { m });
        let best = worker.solve(
            Schedule::complete(n, ones),
            config.enumeration_start,
            Some(&relaxed.plan.x),
            &config.planner,
        )?;
        let polished = worker.solve(
            Schedule::default(),
            Start::Warm,
            Some(&best.plan.x),
            &config.planner,
        )?;
        row.relaxed_from_reference = polished.converged().then_some(polished.plan.objective);
    }
    Ok(row)
}

/// The relaxation by multi-start (see [`MultiStartRelaxation`]); `None` for one start.
fn multistart_relaxation(
    config: &CompareConfig,
    ocp: OcpConfig,
    row: &IntervalsReport,
) -> Result<Option<MultiStartRelaxation>, CompareError> {
    if config.relaxed_starts <= 1 {
        return Ok(None);
    }
    let multi = crate::mpc::multistart::MultiStartSettings {
        starts: config.relaxed_starts,
        ..Default::default()
    };
    let m = crate::mpc::multistart::solve(ocp, &config.planner, &multi).map_err(from_multistart)?;
    let winner = &m.candidates[m.winner];
    let objective =
        (winner.status == Some(crate::solver::SolverStatus::Converged)).then_some(winner.objective);
    let rel = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => Some((a - b) / b.abs().max(f64::MIN_POSITIVE)),
        _ => None,
    };
    let relaxed_gap = rel(row.relaxed.objective, objective);
    let root = match &row.bnb_multistart {
        Some(b) => b.root_bound,
        None => row.relaxed.objective,
    };
    let root_gap = rel(root, objective);
    Ok(Some(MultiStartRelaxation {
        objective,
        start: winner.name.clone(),
        starts: config.relaxed_starts,
        wall_ms: m.ms,
        gap: rel(objective, row.reference),
        relaxed_gap,
        bnb_bound_is_local: root_gap.is_some_and(|g| g > config.bnb_relative_tolerance),
    }))
}

/// A multi-start's error as the comparison's (its settings are `relaxed_starts` or `bnb_starts`,
/// checked by [`validate`] first).
pub(crate) fn from_multistart(e: crate::mpc::multistart::MultiStartError) -> CompareError {
    use crate::mpc::multistart::MultiStartError;
    match e {
        MultiStartError::Plan(p) => CompareError::Plan(p),
        MultiStartError::AlphaBounds(b) => CompareError::AlphaBounds(b),
        MultiStartError::Settings { .. } => CompareError::Setting {
            field: "relaxed_starts / bnb_starts",
            reason: "must be at least 1",
        },
    }
}

/// Chooses the reference optimum and fills in every method's gaps.
fn set_gaps(row: &mut IntervalsReport) {
    let best_found = [&row.sur, &row.enumeration, &row.branch_and_bound]
        .iter()
        .filter_map(|o| o.objective)
        .fold(None, |m: Option<f64>, j| Some(m.map_or(j, |m| m.min(j))));
    let (reference, source) = if let Some(j) = row.enumeration.objective {
        (Some(j), Some(ReferenceSource::Enumeration))
    } else if let (Some(j), true) = (row.branch_and_bound.objective, row.bnb.complete) {
        (Some(j), Some(ReferenceSource::BranchAndBound))
    } else {
        (best_found, best_found.map(|_| ReferenceSource::BestFound))
    };
    row.reference = reference;
    row.reference_source = source;
    for o in [
        &mut row.relaxed,
        &mut row.sur,
        &mut row.enumeration,
        &mut row.branch_and_bound,
    ] {
        if let (Some(j), Some(r)) = (o.objective, reference) {
            o.abs_gap = Some(j - r);
            o.gap = Some((j - r) / r.abs().max(f64::MIN_POSITIVE));
        }
    }
}
