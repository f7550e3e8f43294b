//! The `slipmpc` command-line tool. Each subcommand is a thin shell around the library: parse the
//! arguments, call the library, write the outputs, print a short report.

use clap::{Args, Parser, Subcommand};
use slipmpc::model::{Mode, STATE_NAMES};
use slipmpc::scenario::Scenario;
use slipmpc::sim::record::{write_run, Summary};
use slipmpc::sim::{Phase, Plant, Settings};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `println!` that ignores a closed stdout (e.g. `slipmpc run … | head -1`) instead of panicking.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `print!` that ignores a closed stdout.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

/// Hybrid model predictive control of a differential-drive robot whose wheels roll or slide.
///
/// Scenario files (TOML) describe the robot, the task, the cost and the real plant; see
/// `scenarios/paper-point.toml`. Outputs go to `out/<scenario name>/` unless `--out` says otherwise.
#[derive(Debug, Parser)]
#[command(name = "slipmpc", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Simulate the exact hybrid plant under a constant input.
    ///
    /// Starts from the scenario's initial state with the `[plant]` parameters and applies either
    /// constant motor torques (`--torque U1,U2`) or the regenerative brake (`--brake`) for
    /// `--duration` seconds. Writes `trajectory.csv` (t, the 8 states, each wheel's mode, the applied
    /// torques, brake flag; 100 rows per second plus one at every event), `events.csv` (t, wheel, from,
    /// to) and `summary.json` (final state, events, energy residual, running integrals).
    Simulate(SimulateArgs),
    /// Solve the open-loop embedded optimal control problem (the paper's scheme).
    ///
    /// From the scenario's initial state: zero initial guess, the penalty stages of
    /// `[cost] penalty_schedule`, then the hard-constrained stage. Writes `solution.json` (status,
    /// objective J without the penalty term, its terms, max defect, final error, per-stage
    /// iterations and times) and `solution.csv` (per node t and the 8 states; per interval α, u1, u2
    /// and the embedded torques).
    Solve(SolveArgs),
    /// Run the shrinking-horizon hybrid MPC on the exact plant: the main job.
    ///
    /// Each of the N steps solves the embedded problem on the remaining horizon from the plant's
    /// state (predictor: `[robot]`, plant: `[robot]` overridden by `[plant]`) and applies the first
    /// interval's control, with α realised as an on/off brake (`[mpc] realization`). With
    /// `[task] reference` (tracking) a receding window rolls forward for `[task] duration`. Writes
    /// `summary.json`, `trajectory.csv`, `events.csv`, `plans.csv` (each step's predicted path),
    /// `reference.csv` (tracking), `figure.png` and `figure.svg`. Exits non-zero only on bad input
    /// or unwritable output; an unsuccessful run is reported in `summary.json`.
    Run(RunArgs),
    /// Measure the paper's claim: the embedded problem against combinatorial search over brake
    /// schedules.
    ///
    /// For each N of `--intervals` (horizon as in the scenario): the embedded solve (α relaxed),
    /// sum-up rounding plus a re-solve with α fixed, exhaustive enumeration of α ∈ {0,1}^N (each a
    /// smooth NLP, in parallel; skipped above N = 14), and branch-and-bound with the relaxed problem
    /// as the bound. Writes `compare.json`, `compare.csv` and `compare.png` (wall time and objective
    /// gap against N) and prints the table.
    Compare(CompareArgs),
    /// Monte Carlo sweep of closed loops over a base scenario.
    ///
    /// The sweep file (TOML; see `sweeps/ci.toml` and the `sweep` module's docs) names a base
    /// scenario and how each run departs from it: ranges of initial states, of the plant's friction
    /// (μ_d, μ_s = μ_d + offset), noise seeds and pushes, all derived from (seed, run index), so the
    /// outputs do not depend on --jobs. Writes `runs.csv` (one row per run), `sweep.json` (success
    /// rate, quantiles of the final error and solve time, fallbacks, failures) and `sweep.png`
    /// (final error against friction mismatch). A run that fails is a failed row, never an abort.
    Sweep(SweepArgs),
    /// Merge the output folders of the shards of one sweep (`sweep --shard K/M`).
    ///
    /// Writes the same `runs.csv`, `sweep.json` and `sweep.png` as an unsharded sweep (timings
    /// aside). Every run must be present exactly once.
    Merge(MergeArgs),
    /// Write one self-contained interactive `report.html` from a folder of outputs.
    ///
    /// For a run's folder (`summary.json`, `trajectory.csv`; `events.csv`, `plans.csv` and
    /// `reference.csv` when present): an animated, to-scale top view of the robot (wheels coloured
    /// by contact mode, slip arrows, brake, path, plan in force, reference) with play/pause, speed
    /// and a time slider, plots with a cursor and the summary. For a folder with `zoo.json` or
    /// `sweep.json`: a sortable table of the runs and scatter plots, each row linked to its run's
    /// report when its outputs were kept (those reports are written too). No network needed to
    /// view it; it opens from file://.
    Report(ReportArgs),
    /// Measure the solver's speed (release build only); optionally side by side with CasADi + IPOPT.
    ///
    /// Times, over repeated runs after one untimed warm-up, and prints median, min and max wall time
    /// (ms) with iteration counts: one evaluation of all derivatives of the task-1 NLP (N = 80); one
    /// KKT factorisation plus solve (N = 80); the cold scheme (five penalty stages and the hard stage)
    /// of task 1 (N = 80) and task 2 (N = 50); the warm hard-stage solve of task 1 shifted by one
    /// interval; the advanced-step feedback's preparation and feedback at the task-1 solution; the
    /// warm steps of task-1 closed loops (from the steps' records, cold steps
    /// excluded) and the loops' wall time; the N-scaling series of one KKT factorisation plus solve
    /// at N = 20 … 640 (h = 0.1) with t(640)/t(80). The machine may be shared: quote medians.
    /// With --ipopt, also runs `bench/ipopt_reference.py` (needs python3 with casadi) and prints
    /// both objectives (agreement to 1e-4 relative) and the speed-ups (IPOPT time / slipmpc time).
    Bench(BenchArgs),
    /// Run the robot zoo: every robot of `scenarios/robots/` on a dry, a wet and an icy floor, on the
    /// paper's two tasks in the robot's own units, open loop and closed loop.
    ///
    /// Writes `zoo.csv` and `zoo.json` (one row per case: open-loop status, iterations, cold-scheme
    /// ms and largest SI defect; closed-loop success — the final error in the robot's units at most
    /// 0.05 —, final error, first roll, fallbacks, solve ms median / warm median / max), `zoo.png`
    /// (solve times per robot) and each case's run outputs under `<out>/<case>/`. Prints the table.
    /// Cases run one at a time by default so that their timings compare.
    Zoo(ZooArgs),
}

#[derive(Debug, Args)]
struct ZooArgs {
    /// Output folder (created if needed).
    #[arg(long, value_name = "DIR", default_value = "out/zoo")]
    out: PathBuf,
    /// Folder of robot scenarios (one `*.toml` per robot).
    #[arg(long, value_name = "DIR", default_value = "scenarios/robots")]
    robots: PathBuf,
    /// Only the robots whose file name contains one of these (comma-separated).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    only: Vec<String>,
    /// Cases run in parallel (more than 1 disturbs the timings on a small machine).
    #[arg(long, value_name = "N", default_value_t = 1)]
    jobs: usize,
    /// Also write each case's closed-loop figure.
    #[arg(long)]
    plots: bool,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct BenchArgs {
    /// Print one JSON document on stdout instead of the table (progress stays on stderr).
    #[arg(long)]
    json: bool,
    /// Also run the CasADi + IPOPT reference and compare.
    #[arg(long)]
    ipopt: bool,
    /// Repetitions of every case [default: 20 for the small cases, 5 for the cold schemes and
    /// closed loops].
    #[arg(long, value_name = "K")]
    repeat: Option<usize>,
    /// Python interpreter for --ipopt.
    #[arg(long, value_name = "PATH", default_value = "python3")]
    python: String,
    /// The reference script for --ipopt [default: bench/ipopt_reference.py of the source tree].
    #[arg(long, value_name = "PATH")]
    ipopt_script: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct SweepArgs {
    /// Sweep file (TOML).
    sweep: PathBuf,
    /// Output folder (created if needed) [default: out/<sweep name>/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Worker threads [default: the number of CPUs].
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Run only the runs with index ≡ K (mod M), 0 ≤ K < M (e.g. one Slurm array task each).
    #[arg(long, value_name = "K/M")]
    shard: Option<String>,
    /// Continue the sweep recorded in the output folder's journal: keep its runs, run the rest
    /// (starts afresh when there is no journal; refuses a journal of another sweep or shard).
    #[arg(long)]
    resume: bool,
    /// No progress bar (it is hidden anyway when stderr is not a terminal).
    #[arg(long)]
    quiet: bool,
}

#[derive(Debug, Args)]
struct MergeArgs {
    /// The shards' output folders.
    #[arg(required = true, num_args = 1..)]
    dirs: Vec<PathBuf>,
    /// Output folder of the merged files (created if needed).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

#[derive(Debug, Args)]
struct SolveArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Output folder (created if needed) [default: out/<scenario name>/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct CompareArgs {
    /// Scenario file (TOML); its task, horizon and cost define the problem.
    scenario: PathBuf,
    /// Numbers of intervals to compare, comma-separated, e.g. `4,6,8,10,12,14`.
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        default_value = "4,6,8,10,12"
    )]
    intervals: Vec<usize>,
    /// Largest N that is enumerated exhaustively (2^N NLPs).
    #[arg(long, value_name = "N", default_value_t = 14)]
    max_enumeration: usize,
    /// Worker threads for the enumeration [default: all cores].
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Output folder (created if needed) [default: out/<scenario name>/compare/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
struct RunArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Output folder (created if needed) [default: out/<scenario name>/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Do not draw figure.png and figure.svg.
    #[arg(long)]
    no_plots: bool,
    /// No progress line per step on stderr.
    #[arg(long)]
    quiet: bool,
    /// Also write the interactive report.html (as `slipmpc report DIR`).
    #[arg(long)]
    html: bool,
}

#[derive(Debug, Args)]
struct ReportArgs {
    /// The outputs' folder (of `run`, `sweep` or `zoo`).
    dir: PathBuf,
    /// The page to write [default: DIR/report.html].
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["torque", "brake"])))]
struct SimulateArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Constant motor torques of wheel 1 and wheel 2 [N m], e.g. `--torque 0,0` or
    /// `--torque=-5,5`; each within ±torque_limit of the plant.
    #[arg(long, value_name = "U1,U2", value_parser = parse_torque, allow_hyphen_values = true)]
    torque: Option<[f64; 2]>,
    /// Apply the regenerative brake instead of motor torques (u_i = −K_b clip(w_i, ±u_max/K_b)).
    #[arg(long)]
    brake: bool,
    /// Simulated time (s), positive.
    #[arg(long, value_name = "T", value_parser = parse_duration)]
    duration: f64,
    /// Output folder (created if needed) [default: out/<scenario name>/].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

fn parse_torque(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 2 {
        return Err(format!(
            "expected two comma-separated numbers U1,U2, got `{s}`"
        ));
    }
    let mut out = [0.0; 2];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .map_err(|e| format!("`{p}` is not a number: {e}"))?;
        if !o.is_finite() {
            return Err(format!("`{p}` is not a finite number"));
        }
    }
    Ok(out)
}

fn parse_duration(s: &str) -> Result<f64, String> {
    let t: f64 = s
        .trim()
        .parse()
        .map_err(|e| format!("`{s}` is not a number: {e}"))?;
    if !(t.is_finite() && t > 0.0) {
        return Err(format!(
            "must be a positive finite number of seconds, got `{s}`"
        ));
    }
    Ok(t)
}

type CliResult = Result<(), Box<dyn std::error::Error>>;

fn default_out(name: &str) -> PathBuf {
    Path::new("out").join(name)
}

fn simulate(args: &SimulateArgs) -> CliResult {
    let scenario = Scenario::load(&args.scenario)?;
    let params = scenario.plant;
    let (phase, input) = match args.torque {
        Some(u) => {
            if let Some(x) = u.iter().find(|x| x.abs() > params.torque_limit) {
                return Err(format!(
                    "--torque {x} exceeds the plant's torque_limit {}",
                    params.torque_limit
                )
                .into());
            }
            (
                Phase::motor(args.duration, u),
                format!("torque {},{}", u[0], u[1]),
            )
        }
        None => (Phase::brake(args.duration), "brake".to_owned()),
    };
    let mut plant = Plant::new(params, scenario.task.initial_state, Settings::default())?;
    plant.advance(&phase)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&scenario.name));
    let summary = Summary::of(&plant, &scenario.name, &input);
    write_run(&dir, &plant, &summary)
        .map_err(|e| format!("cannot write outputs to {}: {e}", dir.display()))?;

    outln!(
        "scenario {} ({}), {input} for {} s",
        scenario.name,
        args.scenario.display(),
        args.duration
    );
    let initial = plant
        .samples()
        .first()
        .map(|s| s.modes)
        .unwrap_or(plant.modes());
    outln!("initial modes: {}", modes_text(initial));
    for e in plant.events() {
        outln!(
            "  t = {:.6} s  wheel {}: {} -> {}",
            e.t,
            e.wheel,
            e.from.name(),
            e.to.name()
        );
    }
    if plant.events().is_empty() {
        outln!("  no mode changes");
    }
    let z = plant.state();
    let named: Vec<String> = STATE_NAMES
        .iter()
        .zip(z)
        .map(|(n, v)| format!("{n}={v:.6}"))
        .collect();
    outln!("final state at t = {}: {}", plant.time(), named.join(" "));
    outln!("final modes: {}", modes_text(plant.modes()));
    outln!("energy_residual = {:.3e} J", plant.energy_residual());
    outln!(
        "wrote {}/{{trajectory.csv, events.csv, summary.json}}",
        dir.display()
    );
    Ok(())
}

fn solve(args: &SolveArgs) -> CliResult {
    let scenario = Scenario::load(&args.scenario)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&scenario.name));
    let s = slipmpc::jobs::solve::solve(&scenario, &dir, &mut slipmpc::solver::Silent)?;
    outln!(
        "{}: {} in {} iterations, {:.1} ms; J = {:.6} (terminal {:.4}, motor {:.4}, slip {:.4}); max defect {:.2e}; final error {:.4}",
        s.scenario, s.status, s.iterations, s.total_ms, s.objective, s.terms.terminal, s.terms.motor, s.terms.slip,
        s.max_defect, s.final_error
    );
    for st in &s.stages {
        outln!(
            "  stage c4 = {:>6}: {:>4} iterations, {:<15} {:8.1} ms",
            // A JSON string ("hard") without its quotes, a number as it is.
            st.c4
                .as_str()
                .map_or_else(|| st.c4.to_string(), str::to_owned),
            st.iterations,
            st.status,
            st.ms
        );
    }
    outln!("wrote {}/{{solution.json, solution.csv}}", dir.display());
    Ok(())
}

/// Prints one line per MPC step on stderr.
struct Progress;

impl slipmpc::mpc::StepObserver for Progress {
    fn step(&mut self, r: &slipmpc::mpc::StepRecord, total: usize) {
        eprintln!(
            "step {:>3}/{total}  t = {:5.2} s  {:<15} {:>4} it {:8.1} ms{}{}  alpha = {:.3}  u = [{:6.2}, {:6.2}]",
            r.k + 1,
            r.t,
            r.status.name(),
            r.iterations,
            r.solve_ms,
            if r.cold { "  cold" } else { "" },
            if r.fallback { "  FALLBACK" } else { "" },
            r.alpha,
            r.torque[0],
            r.torque[1]
        );
    }
}

fn run(args: &RunArgs) -> CliResult {
    let scenario = Scenario::load(&args.scenario)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&scenario.name));
    let options = slipmpc::jobs::run::RunOptions {
        plots: !args.no_plots,
    };
    let s = if args.quiet {
        slipmpc::jobs::run::run(&scenario, &dir, options, &mut slipmpc::solver::Silent)?
    } else {
        slipmpc::jobs::run::run(&scenario, &dir, options, &mut Progress)?
    };
    if args.html {
        slipmpc::report::html::write_run_report(&dir, &dir.join("report.html"))?;
    }
    let roll = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.4} s"));
    if let Some(t) = &s.tracking {
        outln!(
            "{}: {}; in band (±{} m) {:.1} % of the time (needs {:.1} %), {} fallbacks; RMS lateral error {:.4} m, max {:.4} m; sliding {:.2} s; motor energy {:.1}",
            s.scenario,
            if s.success { "tracked the reference" } else { "FAILED to track the reference" },
            t.band,
            100.0 * t.in_band_fraction,
            100.0 * t.min_in_band,
            t.fallbacks,
            t.rms_lateral_error,
            t.max_lateral_error,
            t.sliding_time,
            s.motor_energy
        );
    } else {
        outln!(
            "{}: {}; final error {:.4} (tolerance {}); wheels first roll at {} / {}; motor energy {:.1}; closed-loop cost {:.2}",
            s.scenario,
            if s.success { "success" } else { "FAILED to reach the target" },
            s.final_error,
            s.tolerance,
            roll(s.first_rolling_time[0]),
            roll(s.first_rolling_time[1]),
            s.motor_energy,
            s.closed_loop_cost
        );
    }
    outln!(
        "solve time per step: median {:.2} ms, max {:.1} ms; {} cold steps, {} fallbacks; wall {:.0} ms",
        s.solve_ms.median, s.solve_ms.max, s.cold_steps, s.fallbacks, s.wall_ms
    );
    outln!(
        "wrote {}/{{summary.json, trajectory.csv, events.csv, plans.csv{}{}}}",
        dir.display(),
        if s.tracking.is_some() {
            ", reference.csv"
        } else {
            ""
        },
        if args.no_plots {
            ""
        } else {
            ", figure.png, figure.svg"
        }
    );
    if args.html {
        outln!("wrote {}", dir.join("report.html").display());
    }
    Ok(())
}

fn report(args: &ReportArgs) -> CliResult {
    use slipmpc::report::html::{write_report, Written};
    match write_report(&args.dir, args.out.as_deref())? {
        Written::Run(page) => outln!("wrote {}", page.display()),
        Written::Table {
            page,
            run_reports,
            skipped,
        } => {
            for e in &skipped {
                eprintln!("warning: run not linked: {e}");
            }
            outln!(
                "wrote {} ({} run reports linked)",
                page.display(),
                run_reports.len()
            );
        }
    }
    Ok(())
}

fn sweep(args: &SweepArgs) -> CliResult {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    use slipmpc::sweep::{Progress, Shard, SweepOptions, SweepSpec};
    use std::io::IsTerminal;
    let spec = SweepSpec::load(&args.sweep)?;
    let mut options = SweepOptions::default();
    if let Some(j) = args.jobs {
        options.jobs = j;
    }
    if let Some(s) = &args.shard {
        options.shard = Shard::parse(s)?;
    }
    options.resume = args.resume;
    let dir = args.out.clone().unwrap_or_else(|| default_out(&spec.name));
    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {per_sec}, ETA {eta} ({msg} failed)",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message("0");
    let failed = std::sync::atomic::AtomicUsize::new(0);
    let s = slipmpc::sweep::sweep(&spec, &options, &dir, &|event| match event {
        Progress::Started {
            resumed,
            resumed_failed,
            total,
        } => {
            failed.store(resumed_failed, std::sync::atomic::Ordering::Relaxed);
            bar.set_message(resumed_failed.to_string());
            bar.set_length(total as u64);
            // The rate and ETA count this process's runs only.
            bar.set_position(resumed as u64);
            bar.reset_eta();
        }
        Progress::Finished(row) => {
            if !row.success {
                let n = failed.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                bar.set_message(n.to_string());
            }
            bar.inc(1);
        }
    })?;
    bar.finish_and_clear();
    print_sweep(&s, &dir);
    Ok(())
}

fn print_sweep(s: &slipmpc::sweep::SweepSummary, dir: &Path) {
    use std::io::Write;
    let fmt = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.4}"));
    let mut out = std::io::stdout().lock();
    // Write errors (a closed pipe) are ignored: the files are what counts.
    let _ = writeln!(
        out,
        "{}: {}/{} runs succeeded ({:.1} %), {} with errors; final error median {}, max {}",
        s.sweep.name,
        s.successes,
        s.runs_done,
        100.0 * s.success_rate,
        s.errors,
        fmt(s.final_error.median),
        fmt(s.final_error.max)
    );
    let _ = writeln!(
        out,
        "fallbacks: {} steps in {} runs; solve ms per step: median of run medians {}, max {}; wall {:.1} s",
        s.fallbacks.total,
        s.fallbacks.runs_with_fallbacks,
        fmt(s.timing.solve_ms_median.median),
        fmt(s.timing.solve_ms_max.max),
        s.timing.sweep_wall_ms / 1e3
    );
    if let Some(rate) = s.timing.runs_per_core_second {
        let rss = |k: usize| {
            s.timing.rss.get(k).map_or("-".to_owned(), |r| {
                format!("{:.1} MiB after {} runs", r.rss_kib as f64 / 1024.0, r.runs)
            })
        };
        let _ = writeln!(
            out,
            "throughput: {rate:.1} runs/s per core ({} runs resumed from the journal); resident memory {}, {}",
            s.timing.runs_resumed,
            rss(1.min(s.timing.rss.len().saturating_sub(1))),
            rss(s.timing.rss.len().saturating_sub(1))
        );
    }
    for f in s.failures.iter().take(20) {
        let _ = writeln!(out, "  run {}: {}", f.index, f.reason);
    }
    if s.failures.len() > 20 {
        let _ = writeln!(out, "  … {} more in sweep.json", s.failures.len() - 20);
    }
    let _ = writeln!(
        out,
        "wrote {}/{{runs.csv, sweep.json, sweep.png{}}}",
        dir.display(),
        if s.grid.is_some() { ", grid.png" } else { "" }
    );
}

fn merge(args: &MergeArgs) -> CliResult {
    let s = slipmpc::sweep::merge(&args.dirs, &args.out)?;
    print_sweep(&s, &args.out);
    Ok(())
}

fn compare(args: &CompareArgs) -> CliResult {
    let scenario = Scenario::load(&args.scenario)?;
    if args.intervals.is_empty() || args.intervals.contains(&0) {
        return Err("--intervals needs a list of positive numbers, e.g. 4,6,8".into());
    }
    if args.jobs == Some(0) {
        return Err("--jobs must be at least 1".into());
    }
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&scenario.name).join("compare"));
    let config = slipmpc::compare::CompareConfig {
        title: scenario.name.clone(),
        ocp: slipmpc::jobs::ocp_config(&scenario),
        intervals: args.intervals.clone(),
        planner: slipmpc::jobs::planner_settings(&scenario),
        threads: args.jobs,
        max_enumeration_intervals: args.max_enumeration,
        ..slipmpc::compare::CompareConfig::default()
    };
    let report = slipmpc::compare::run_compare_with(&config, &mut |row| {
        eprintln!("N = {} done", row.intervals);
    })?;
    slipmpc::compare::write_compare(&dir, &report)?;
    out!("{}", slipmpc::compare::format_table(&report));
    outln!(
        "wrote {}/{{compare.json, compare.csv, compare.png}}",
        dir.display()
    );
    Ok(())
}

fn bench(args: &BenchArgs) -> CliResult {
    use slipmpc::bench::{self, ipopt, BenchSettings};
    if bench::build_profile() != "release" {
        return Err(
            "slipmpc bench measures speed: build it in release mode (cargo run --release -- bench)"
                .into(),
        );
    }
    if args.repeat == Some(0) {
        return Err("--repeat must be at least 1".into());
    }
    let settings = args
        .repeat
        .map_or_else(BenchSettings::default, BenchSettings::uniform);
    let report = bench::run_benchmarks(&settings, &mut |case| eprintln!("bench: {case} …"))?;
    let comparison = if args.ipopt {
        let script = args
            .ipopt_script
            .clone()
            .unwrap_or_else(ipopt::default_script);
        eprintln!("bench: CasADi + IPOPT reference ({}) …", script.display());
        Some(
            ipopt::run_reference(
                &args.python,
                &script,
                settings.repeat_cold,
                settings.repeat_small,
            )
            .map(|r| ipopt::compare(&report, r)),
        )
    } else {
        None
    };
    if args.json {
        let ipopt_json = match &comparison {
            None => serde_json::Value::Null,
            Some(Ok(c)) => serde_json::to_value(c)?,
            Some(Err(e)) => serde_json::json!({ "error": e.to_string() }),
        };
        let doc = serde_json::json!({ "slipmpc": report, "ipopt": ipopt_json });
        outln!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        out!("{}", bench::format_table(&report));
        if let Some(Ok(c)) = &comparison {
            out!("{}", ipopt::format_comparison(c));
        }
    }
    match comparison {
        Some(Err(e)) => Err(format!("--ipopt: {e}").into()),
        Some(Ok(c)) if !c.objectives_agree => {
            Err("--ipopt: the objectives of slipmpc and IPOPT disagree".into())
        }
        _ => Ok(()),
    }
}

struct ZooProgress {
    quiet: bool,
}

impl slipmpc::jobs::zoo::ZooObserver for ZooProgress {
    fn case_done(&self, row: &slipmpc::jobs::zoo::ZooRow, done: usize, total: usize) {
        if !self.quiet {
            eprintln!(
                "zoo: {done}/{total} {}-{}-{}: {}",
                row.robot,
                row.floor,
                row.task,
                if row.success { "success" } else { "FAILED" }
            );
        }
    }
}

fn zoo(args: &ZooArgs) -> CliResult {
    use slipmpc::jobs::zoo::{self, ZooOptions};
    let options = ZooOptions {
        robots: args.robots.clone(),
        only: args.only.clone(),
        jobs: args.jobs,
        plots: args.plots,
    };
    let rows = zoo::zoo(&options, &args.out, &ZooProgress { quiet: args.quiet })?;
    out!("{}", zoo::format_table(&rows));
    outln!(
        "wrote {}/{{zoo.csv, zoo.json, zoo.png}} and one folder per case",
        args.out.display()
    );
    Ok(())
}

fn modes_text(m: [Mode; 2]) -> String {
    format!("wheel 1 {}, wheel 2 {}", m[0].name(), m[1].name())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(args) => simulate(args),
        Command::Solve(args) => solve(args),
        Command::Run(args) => run(args),
        Command::Compare(args) => compare(args),
        Command::Sweep(args) => sweep(args),
        Command::Merge(args) => merge(args),
        Command::Report(args) => report(args),
        Command::Bench(args) => bench(args),
        Command::Zoo(args) => zoo(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // The library's messages already include their causes.
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
