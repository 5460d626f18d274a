//! `skyrelay`: check and run scenario files; plot and replay runs; generate
//! scenarios, train the LSPI router and compare routers.
//!
//! Exit codes: 0 success, 1 runtime failure (I/O, or a run that overflows
//! double precision), 2 bad input or usage.

/// Writes to standard output like `print!`, and lets a closed pipe end the
/// output quietly (`skyrelay ... | head`) instead of panicking: the command
/// still runs to its end and writes its files; only its printing stops.
/// Any other failure to print is reported on standard error.
macro_rules! say {
    () => {
        $crate::emit(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::emit(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// [`say!`] without the newline.
macro_rules! say_raw {
    ($($arg:tt)*) => {
        $crate::emit(format_args!($($arg)*))
    };
}

/// Prints `args` for [`say!`].
fn emit(args: std::fmt::Arguments<'_>) {
    use std::io::Write as _;
    if let Err(e) = std::io::stdout().write_fmt(args)
        && e.kind() != std::io::ErrorKind::BrokenPipe
    {
        eprintln!("skyrelay: cannot print to standard output: {e}");
    }
}

mod describe;
mod learning;
mod pictures;
mod sweep;
mod training;
mod video;

use clap::{Parser, Subcommand, ValueEnum};
use skyrelay::generate::{Counts, Knobs};
use skyrelay::integrate::Method;
use skyrelay::output::{self, OutputError};
use skyrelay::{Override, Scenario, ScenarioError};
use skyrelay_plot::PlotError;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Simulate a team of ground mobile sensors and an aerial mobile router that
/// keeps them connected (the adaptive potential field of Algorithm 1 and the
/// potential router of "Maintaining Robust Connectivity in Heterogeneous
/// Robotic Networks").
#[derive(Debug, Parser)]
#[command(name = "skyrelay", version, propagate_version = true)]
#[command(after_help = "Start with:  skyrelay run scenarios/paper.toml\n\
Exit codes: 0 ok, 1 runtime failure, 2 bad input or usage.")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run a scenario and write its run directory (trajectory.csv,
    /// events.jsonl, scene.json, summary.json).
    #[command(after_help = "Example:  skyrelay run scenarios/paper.toml --out runs/paper-rk4 --integrator rk4")]
    Run(RunArgs),
    /// Draw a run's figures into its directory: top.png (top view),
    /// view3d.png (3-D view), reward.png and distances.png; or several runs
    /// of one scenario on one figure set (--out DIR).
    #[command(after_help = "Examples:  skyrelay plot runs/paper --at 18.5,40
           skyrelay plot runs/paper-potential runs/paper-lspi --out figures/compare
The top and 3-D views get one panel per instant; by default the time the team
advanced past its first target and the end of the run. With several runs:
top.png shows them side by side at one instant (--at, by default the end of
the shortest run), reward.png and distances.png draw every run's series on
the same axes, the legend naming each run's router.")]
    Plot {
        /// The run directories (written by `skyrelay run`): one, or up to 6
        /// runs of one scenario with --out.
        #[arg(required = true, value_name = "RUN_DIR")]
        run_dirs: Vec<PathBuf>,
        /// Where to write the figures [default: the run directory; required
        /// with several runs]. Created if missing.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Instants (s) of the top and 3-D views, comma-separated (at most 6;
        /// one with several runs).
        #[arg(long, value_name = "T1,T2,...", value_parser = pictures::parse_instants, allow_hyphen_values = true)]
        at: Option<pictures::Instants>,
        /// Image format.
        #[arg(long, value_enum, default_value_t = FormatArg::Png)]
        format: FormatArg,
        /// Figure layout.
        #[arg(long, value_enum, default_value_t = LayoutArg::Page)]
        layout: LayoutArg,
        /// Replace figures that already exist.
        #[arg(long)]
        force: bool,
        /// Print nothing on success.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Make a video of a run: the top view over time with its state line
    /// (time, target, connected, uncovered sensors), as a GIF, or MP4 when
    /// ffmpeg is installed.
    #[command(after_help = "Examples:  skyrelay animate runs/paper
           skyrelay animate runs/paper --out paper.mp4 --fps 25 --speed 2
The extension of --out picks the format: .gif (written by skyrelay itself) or
.mp4 (encoded by an installed ffmpeg, H.264). A GIF holds its last frame 2 s
before it loops.")]
    Animate {
        /// The run directory (written by `skyrelay run`).
        run_dir: PathBuf,
        /// The video file, .gif or .mp4 [default: RUN_DIR/animation.gif].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Frames per second of video (at most 50 for a GIF).
        #[arg(long, default_value_t = 10.0, value_name = "N")]
        fps: f64,
        /// Seconds of the run per second of video (1 = real time).
        #[arg(long, default_value_t = 1.0, value_name = "X")]
        speed: f64,
        /// Replace the file if it exists.
        #[arg(long)]
        force: bool,
        /// Print nothing on success.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Write replay.html: an interactive 3-D replay of a run, one
    /// self-contained file that works offline.
    #[command(after_help = "Example:  skyrelay view runs/paper && xdg-open runs/paper/replay.html")]
    View {
        /// The run directory (written by `skyrelay run`).
        run_dir: PathBuf,
        /// Where to write the page [default: RUN_DIR/replay.html].
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Replace the page if it exists.
        #[arg(long)]
        force: bool,
        /// Print nothing on success.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Validate a scenario file and print what it describes.
    #[command(after_help = "Example:  skyrelay check scenarios/paper.toml\n\
Invalid files get one message FILE:LINE:COL: what is wrong, and exit code 2.")]
    Check {
        /// The scenario file (TOML, see the README for the format).
        scenario: PathBuf,
        #[command(flatten)]
        set: Overrides,
    },
    /// Write random valid scenarios (varied teams, obstacles, targets) for
    /// training and evaluating routers.
    #[command(after_help = "Example:  skyrelay generate --count 200 --seed 1 --out scenarios/train")]
    Generate {
        /// How many scenarios.
        #[arg(long)]
        count: usize,
        /// Seed of the generator; the same seed gives the same files.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Output directory (new or empty, unless --force).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Sensors per scenario, A..B (inclusive) or N.
        #[arg(long, value_name = "A..B", default_value = "2..5", value_parser = learning::parse_range)]
        sensors: RangeInclusive<usize>,
        /// Obstacles per scenario.
        #[arg(long, value_name = "A..B", default_value = "0..6", value_parser = learning::parse_range)]
        obstacles: RangeInclusive<usize>,
        /// Targets per scenario.
        #[arg(long, value_name = "A..B", default_value = "1..3", value_parser = learning::parse_range)]
        targets: RangeInclusive<usize>,
        #[command(flatten)]
        knobs: KnobArgs,
        /// Obstacle layout: "random" (anywhere), or "traps" (a U pocket, a
        /// wall with one passage or a cul-de-sac corridor between the team
        /// and its targets, then --obstacles random ones around; 120 s).
        #[arg(long, default_value = "random")]
        layout: skyrelay::generate::Layout,
        /// Routers per scenario, A..B or N (1 to 16); with --groups or
        /// --comms, a network (docs/network.md).
        #[arg(long, value_name = "A..B", value_parser = learning::parse_range)]
        routers: Option<RangeInclusive<usize>>,
        /// Sensor groups per scenario, A..B or N (1: none).
        #[arg(long, value_name = "A..B", value_parser = learning::parse_range)]
        groups: Option<RangeInclusive<usize>>,
        /// The [comms] table: "disk", "los" (line of sight, base and routers
        /// by range) or "path_loss".
        #[arg(long, value_name = "MODEL")]
        comms: Option<skyrelay::generate::CommsKind>,
        /// Write into a non-empty directory.
        #[arg(long)]
        force: bool,
        /// Print nothing on success.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Train the LSPI router (online LSPI, Algorithm 2) over many episodes and
    /// save the policy and its learning curve.
    #[command(
        after_help = "Example:  skyrelay train scenarios/train --episodes 200 --seed 1 --out policies/lspi-router.json
A directory stands for the .toml files in it. The learner's settings are the documented
defaults, or the [lspi] table of --config FILE (the keys of [router.lspi]); --policy FILE
continues training a policy from its saved statistics. Writes POLICY, its statistics
(POLICY with extension .stats), the learning curve CSV and NAME.learning-curve.png beside it,
and ends with the first and last 20 episodes beside the potential router's."
    )]
    Train {
        /// Scenario files or directories of them.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Episodes (full runs), visiting the scenarios in a seeded random order.
        #[arg(long)]
        episodes: u64,
        /// Where to write the policy (JSON).
        #[arg(long, value_name = "POLICY")]
        out: PathBuf,
        /// Seed of exploration and episode order [default: 0, or the
        /// continued policy's].
        #[arg(long)]
        seed: Option<u64>,
        /// A TOML file with an [lspi] table of learner settings.
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Continue training this policy from its saved statistics.
        #[arg(long, value_name = "POLICY", conflicts_with = "config")]
        policy: Option<PathBuf>,
        /// The learning curve CSV [default: POLICY with extension .curve.csv].
        #[arg(long, value_name = "FILE")]
        curve: Option<PathBuf>,
        #[command(flatten)]
        set: Overrides,
        /// Overwrite an existing policy and curve.
        #[arg(long)]
        force: bool,
        /// No progress bar or report.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Fly a sequence of missions with one LSPI router; with --learn it
    /// keeps learning from mission to mission, and the policy is written
    /// after each.
    #[command(
        after_help = "Example:  skyrelay fly runs/week/*.toml --policy builtin --learn --out runs/week/router.json
The missions fly the scenarios in the order given (--missions N cycles through them).
Learning is online LSPI (Algorithm 2) continuing from the policy's saved statistics
(--policy none: from scratch), with the shield on (--no-shield: the bare Algorithm 2).
Writes the missions' curve (CSV, and NAME.learning-curve.png beside it, with the potential
router's level on the same missions) and, with --learn, the policy and its statistics."
    )]
    Fly {
        /// Scenario files or directories of them, in mission order.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// The starting policy: builtin (the shipped one), none (untrained,
        /// needs --learn) or a policy file.
        #[arg(long, value_name = "POLICY", default_value = "builtin")]
        policy: String,
        /// Keep learning during and across the missions.
        #[arg(long)]
        learn: bool,
        /// Where to write the policy after each mission (with --learn).
        #[arg(long, value_name = "POLICY")]
        out: Option<PathBuf>,
        /// Missions to fly [default: one per scenario].
        #[arg(long)]
        missions: Option<u64>,
        /// Seed of exploration.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Learn without the safe-exploration shield (the bare Algorithm 2).
        #[arg(long)]
        no_shield: bool,
        /// Forgetting factor per transition, in (0, 1]; 1 keeps every sample.
        #[arg(long, default_value_t = 1.0)]
        forgetting: f64,
        /// The curve CSV [default: OUT with extension .curve.csv].
        #[arg(long, value_name = "FILE")]
        curve: Option<PathBuf>,
        #[command(flatten)]
        set: Overrides,
        /// Overwrite existing outputs.
        #[arg(long)]
        force: bool,
        /// No progress bar or report.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run every scenario with every router, in parallel, and tabulate
    /// connectivity, reward and effort per router.
    #[command(
        after_help = "Example:  skyrelay compare scenarios/eval --router potential --router lspi --out runs/compare
Routers: potential; centroid; mec; lambda2; lspi (the shipped policy, frozen, shielded); lspi:POLICY;
lspi-bare[:POLICY] (frozen, no shield); lspi-online (learning from scratch during each run,
shielded); lspi-online:POLICY (learning on from POLICY's statistics, shielded);
lspi-online-bare[:POLICY] (the same without the shield). Every table reports the coverage
bound (the fraction of time the team fits in one coverage disk) and each router's gap to it."
    )]
    Compare {
        /// Scenario files or directories of them.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// A router to compare (repeat the option for each).
        #[arg(long = "router", required = true, value_parser = learning::parse_router)]
        routers: Vec<learning::RouterChoice>,
        /// Parallel runs [default: one per core]; at most one per core and
        /// one per run, since more only add overhead.
        #[arg(long)]
        jobs: Option<usize>,
        /// Directory for compare.csv, compare.md and runs.csv.
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        #[command(flatten)]
        set: Overrides,

        /// Overwrite the results in a non-empty output directory.
        #[arg(long)]
        force: bool,
        /// No progress bar or table.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Run a study: every scenario x router x grid point x seed of a sweep
    /// file, with means, bootstrap confidence intervals and paired
    /// differences; resumable, and shardable across machines.
    #[command(after_help = "Example:  skyrelay sweep sweeps/coverage-radius.toml --out runs/radius
See docs/studies.md for the sweep file, the output files and a Slurm job array.
A killed sweep resumes with --resume and ends with the same files.")]
    Sweep(SweepCommand),
    /// Join the directories of a sharded sweep (`sweep --shard I/N`) into
    /// the files one unsharded sweep writes.
    #[command(
        name = "sweep-merge",
        after_help = "Example:  skyrelay sweep-merge runs/radius-1 runs/radius-2 --out runs/radius"
    )]
    SweepMerge {
        /// The shards' output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Directory for the merged files (new or empty, unless --force).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Write into a non-empty directory.
        #[arg(long)]
        force: bool,
        /// Print nothing on success.
        #[arg(long, short)]
        quiet: bool,
    },
}

/// `skyrelay sweep`'s options.
#[derive(Debug, clap::Args)]
struct SweepCommand {
    /// The sweep file (TOML: [sweep] scenarios, routers, seeds; [set]; [grid]).
    sweep: PathBuf,
    /// Output directory: journal.jsonl, cells.csv, summary.csv, paired.csv,
    /// sweep.png, sweep.svg.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Parallel runs [default: one per core].
    #[arg(long)]
    jobs: Option<usize>,
    /// Run only shard I of N (cells i with i mod N = I - 1), e.g. for a
    /// Slurm job array; join the shards with `skyrelay sweep-merge`.
    #[arg(long, value_name = "I/N", default_value = "1/1")]
    shard: skyrelay::study::journal::Shard,
    /// Continue the sweep recorded in DIR's journal where it stopped.
    #[arg(long)]
    resume: bool,
    #[command(flatten)]
    set: Overrides,
    /// Start over in a non-empty directory (without --resume).
    #[arg(long, conflicts_with = "resume")]
    force: bool,
    /// No progress bar or report.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// Output directory [default: runs/<scenario name>, or
    /// runs/<scenario name>-<router> with --router].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Fly this router instead of the file's controller (the names of
    /// `compare --router`: potential, centroid, mec, lspi[:POLICY], ...).
    #[arg(long, value_name = "NAME[:POLICY]", value_parser = learning::parse_router)]
    router: Option<learning::RouterChoice>,
    #[command(flatten)]
    set: Overrides,
    /// Integrator, overriding the file's [integrator].method.
    #[arg(long, value_enum)]
    integrator: Option<IntegratorArg>,
    /// Simulated duration in seconds, overriding the file's.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// Overwrite the results in a non-empty output directory (they stay
    /// untouched until the new run has finished).
    #[arg(long)]
    force: bool,
    /// Keep every K-th row of trajectory.csv (and the last), for long runs;
    /// events and the summary still see every step.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    record_every: u64,
    /// Draw the run's figures too (as `skyrelay plot` with its defaults).
    #[arg(long)]
    plot: bool,
    /// Print nothing on success.
    #[arg(long, short)]
    quiet: bool,
}

/// `generate`'s ranges of sizes ([`Knobs`]): `A..B` or one value.
#[derive(Debug, Clone, clap::Args)]
struct KnobArgs {
    /// The router's coverage radius (m) [default: 1.0; at least 0.4].
    #[arg(long, value_name = "A..B", value_parser = learning::parse_float_range)]
    coverage_radius: Option<RangeInclusive<f64>>,
    /// Duration (s) [default: 60].
    #[arg(long, value_name = "A..B", value_parser = learning::parse_float_range)]
    duration: Option<RangeInclusive<f64>>,
    /// The workspace's side lengths in x and y (m) [default: 3..5].
    #[arg(long, value_name = "A..B", value_parser = learning::parse_float_range)]
    workspace: Option<RangeInclusive<f64>>,
    /// The sensing distance d_sens (m) [default: 0.5].
    #[arg(long, value_name = "A..B", value_parser = learning::parse_float_range)]
    sensing_distance: Option<RangeInclusive<f64>>,
    /// The sensors' speed limit v_max (m/s) [default: none].
    #[arg(long, value_name = "A..B", value_parser = learning::parse_float_range)]
    v_max: Option<RangeInclusive<f64>>,
}

/// `--set KEY=VALUE`, repeatable: scenario values replaced before
/// validation (docs/studies.md).
#[derive(Debug, Clone, Default, clap::Args)]
struct Overrides {
    /// Replace a scenario value: a dotted key of the file's layout and a
    /// TOML value, e.g. router.coverage_radius=1.2, sensors.beta=[0.3,0.12,0.1],
    /// integrator.method=rk4, sensor.0.speed=0.2 (repeat for several).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<Override>,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum FormatArg {
    /// PNG images.
    Png,
    /// SVG images.
    Svg,
}

impl From<FormatArg> for skyrelay_plot::Format {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Png => skyrelay_plot::Format::Png,
            FormatArg::Svg => skyrelay_plot::Format::Svg,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum LayoutArg {
    /// Panels side by side, the legend on the right: a page or a screen.
    Page,
    /// Narrower panels one above another, the legend under them: to print
    /// one journal column (85 mm) wide.
    Column,
}

impl From<LayoutArg> for skyrelay_plot::Layout {
    fn from(l: LayoutArg) -> Self {
        match l {
            LayoutArg::Page => skyrelay_plot::Layout::Page,
            LayoutArg::Column => skyrelay_plot::Layout::Column,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum IntegratorArg {
    /// Closed-form zero-order-hold solution (default).
    Exact,
    /// Classical Runge-Kutta 4, one step per control step.
    Rk4,
    /// Adaptive Dormand-Prince 5(4), like MATLAB's ode45.
    Dopri5,
}

impl From<IntegratorArg> for Method {
    fn from(a: IntegratorArg) -> Self {
        match a {
            IntegratorArg::Exact => Method::Exact,
            IntegratorArg::Rk4 => Method::Rk4,
            IntegratorArg::Dopri5 => Method::Dopri5,
        }
    }
}

/// How a command failed: bad input (exit 2), a runtime failure (exit 1), or
/// an interruption by Ctrl-C / SIGINT / SIGTERM (exit 130).
enum Failure {
    BadInput(anyhow::Error),
    Runtime(anyhow::Error),
    Interrupted(anyhow::Error),
}

/// A figure, replay or video error as a [`Failure`]: a bad instant, run set
/// or timing is bad input, as is an output path taken by something that is
/// not a file; anything else is a runtime failure.
fn plot_failure(e: PlotError) -> Failure {
    match e {
        PlotError::TimeOutside { .. }
        | PlotError::InstantCount(_)
        | PlotError::RunCount(_)
        | PlotError::Animation(_)
        | PlotError::DifferentScenes { .. } => Failure::BadInput(e.into()),
        // The output path is taken by something that is not a file.
        PlotError::Io { ref error, .. } if error.kind() == std::io::ErrorKind::AlreadyExists => {
            Failure::BadInput(e.into())
        }
        other => Failure::Runtime(other.into()),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run(args),
        Command::Check { scenario, set } => check(&scenario, &set.set),
        Command::Plot { run_dirs, out, at, format, layout, force, quiet } => {
            let figures = pictures::Figures { format: format.into(), layout: layout.into(), force, quiet };
            pictures::plot(&run_dirs, out.as_deref(), at, figures)
        }
        Command::View { run_dir, out, force, quiet } => pictures::view(&run_dir, out, force, quiet),
        Command::Animate { run_dir, out, fps, speed, force, quiet } => {
            pictures::animate(&run_dir, out, (fps, speed), force, quiet)
        }
        Command::Generate {
            count,
            seed,
            out,
            sensors,
            obstacles,
            targets,
            knobs,
            layout,
            routers,
            groups,
            comms,
            force,
            quiet,
        } => {
            let network =
                (routers.is_some() || groups.is_some() || comms.is_some()).then(|| skyrelay::generate::NetworkKnobs {
                    routers: routers.unwrap_or(1..=1),
                    groups: groups.unwrap_or(1..=1),
                    comms: comms.unwrap_or(skyrelay::generate::CommsKind::Disk),
                });
            let knobs = Knobs {
                coverage_radius: knobs.coverage_radius,
                duration: knobs.duration,
                workspace: knobs.workspace,
                sensing_distance: knobs.sensing_distance,
                v_max: knobs.v_max,
            };
            let counts = Counts { sensors, obstacles, targets, knobs, layout, network };
            learning::generate(count, seed, counts, &out, force, quiet)
        }
        Command::Train { scenarios, episodes, out, seed, config, policy, curve, set, force, quiet } => {
            training::train(training::TrainOptions {
                scenarios,
                overrides: set.set,
                episodes,
                out,
                seed,
                config,
                policy,
                curve,
                force,
                quiet,
            })
        }
        Command::Fly {
            scenarios,
            policy,
            learn,
            out,
            missions,
            seed,
            no_shield,
            forgetting,
            curve,
            set,
            force,
            quiet,
        } => training::fly(training::FlyOptions {
            scenarios,
            overrides: set.set,
            policy,
            learn,
            out,
            missions,
            seed,
            no_shield,
            forgetting,
            curve,
            force,
            quiet,
        }),
        Command::Compare { scenarios, routers, jobs, out, set, force, quiet } => {
            learning::compare(learning::CompareOptions {
                scenarios,
                overrides: set.set,
                routers,
                jobs,
                out,
                force,
                quiet,
            })
        }
        Command::Sweep(c) => sweep::sweep(sweep::SweepArgs {
            sweep: c.sweep,
            out: c.out,
            jobs: c.jobs,
            shard: c.shard,
            overrides: c.set.set,
            resume: c.resume,
            force: c.force,
            quiet: c.quiet,
        }),
        Command::SweepMerge { dirs, out, force, quiet } => sweep::merge(&dirs, &out, force, quiet),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::BadInput(e)) => {
            eprintln!("{}", render(&e));
            ExitCode::from(2)
        }
        Err(Failure::Runtime(e)) => {
            eprintln!("skyrelay: error: {e:#}");
            ExitCode::from(1)
        }
        Err(Failure::Interrupted(e)) => {
            eprintln!("skyrelay: {e:#}");
            ExitCode::from(130)
        }
    }
}

/// A bad-input message: a scenario error as `FILE:LINE:COL: message` with the
/// offending line and a caret under the column; others as `skyrelay: error`.
fn render(e: &anyhow::Error) -> String {
    if let Some(ScenarioError::Invalid { column, source_line, .. }) = e.downcast_ref::<ScenarioError>() {
        let caret = " ".repeat(column.saturating_sub(1));
        return format!("{e}\n  | {source_line}\n  | {caret}^");
    }
    if e.downcast_ref::<ScenarioError>().is_some() {
        return e.to_string();
    }
    format!("skyrelay: error: {e:#}")
}

/// A bad-input failure with a plain message.
fn bad(message: impl Into<String>) -> Failure {
    Failure::BadInput(anyhow::anyhow!(message.into()))
}

/// Reads `path` with `overrides` applied; a bad file or override is bad input.
fn load(path: &Path, overrides: &[Override]) -> Result<Scenario, Failure> {
    Scenario::load_with(path, overrides).map_err(|e| Failure::BadInput(e.into()))
}

/// Validates the file, then checks that the sensors can reach its targets
/// (an unreachable one is an error unless the file allows it).
fn check(path: &Path, overrides: &[Override]) -> Result<(), Failure> {
    let (scenario, reach) =
        skyrelay::guidance::load_checked(path, overrides).map_err(|e| Failure::BadInput(e.into()))?;
    say_raw!("{}", describe::describe(path, &scenario));
    for w in scenario.start_warnings() {
        say!("  warning:    {w}");
    }
    for r in reach {
        say!("  warning:    {}", r.message(&scenario));
    }
    Ok(())
}

/// Refuses a run whose `trajectory.csv` would exceed [`MAX_TRAJECTORY`]
/// bytes (estimated at the layout's largest row,
/// [`TrajectoryLayout::max_row_bytes`]), naming the `--record-every` that
/// brings it under [`SUGGESTED_TRAJECTORY`].
fn check_trajectory_size(scenario: &Scenario, record_every: u64) -> Result<(), Failure> {
    const MAX_TRAJECTORY: f64 = 10.0 * (1u64 << 30) as f64;
    const SUGGESTED_TRAJECTORY: f64 = (1u64 << 30) as f64;
    let layout = scenario.trajectory_layout();
    let bytes_per_row = layout.max_row_bytes() as f64;
    let rows = scenario.steps() as f64 / record_every as f64 + 1.0;
    let bytes = rows * bytes_per_row;
    if bytes <= MAX_TRAJECTORY {
        return Ok(());
    }
    let k = (scenario.steps() as f64 * bytes_per_row / SUGGESTED_TRAJECTORY).ceil();
    Err(bad(format!(
        "this run would write about {:.0} GB of trajectory.csv ({rows:.0} rows); pass --record-every {k} (or more) to keep every {k}-th row",
        bytes / 1e9
    )))
}

/// `runs/<name>`, for a name that is one plain path component; with a
/// router, `runs/<name>-<router>` (the router's name with every character
/// but letters, digits, `.`, `_` and `-` replaced by `_`), so that runs of
/// one scenario with two routers never share a directory.
fn default_run_dir(name: &str, router: Option<&str>) -> Result<PathBuf, Failure> {
    let mut parts = Path::new(name).components();
    let dir = match router {
        Some(r) => {
            let safe: String =
                r.chars().map(|c| if c.is_ascii_alphanumeric() || "._-".contains(c) { c } else { '_' }).collect();
            format!("{name}-{safe}")
        }
        None => name.to_string(),
    };
    match (parts.next(), parts.next()) {
        (Some(std::path::Component::Normal(_)), None) => Ok(Path::new("runs").join(dir)),
        _ => Err(Failure::BadInput(anyhow::anyhow!(
            "scenario name {name:?} cannot name a directory under runs/; pass --out DIR"
        ))),
    }
}

fn run(args: RunArgs) -> Result<(), Failure> {
    let mut scenario = load(&args.scenario, &args.set.set)?;
    if let Some(router) = &args.router {
        router.fly_in(&mut scenario);
    }
    if let Some(d) = args.duration {
        scenario.set_duration(d).map_err(|m| Failure::BadInput(anyhow::anyhow!("--duration: {m}")))?;
    }
    if let Some(m) = args.integrator {
        scenario.integrator.method = m.into();
    }
    let out = match args.out {
        Some(dir) => dir,
        None => default_run_dir(&scenario.name, args.router.as_ref().map(|r| r.label.as_str()))?,
    };
    check_trajectory_size(&scenario, args.record_every)?;
    if scenario.sensor_starts.len() >= skyrelay::integrate::PARALLEL_FROM {
        // A large team's step is parallel: step it on one of the pool's
        // threads (the figures drawn after the run use the pool as well).
        // A smaller team steps on one thread and needs no pool at start-up.
        skyrelay::swarm::join_thread_pool();
    }
    // Ctrl-C (SIGINT) and SIGTERM stop the run at the next step; the run
    // directory is then marked incomplete (see output::write_run_with).
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
    // Figures of the run this one replaces would describe another run: the
    // library removes them once the new files are in place.
    let stale = if args.force { pictures::existing_figures(&out) } else { Vec::new() };
    let options = output::RunOptions {
        overwrite: args.force,
        record_every: usize::try_from(args.record_every).unwrap_or(usize::MAX),
        cancel: Some(cancel),
        stale: stale.clone(),
    };
    let summary = output::write_run_with(&scenario, &out, &options).map_err(|e| match e {
        OutputError::NotEmpty(_) | OutputError::NotADirectory(_) | OutputError::Busy(_) => Failure::BadInput(e.into()),
        OutputError::Interrupted { .. } => {
            let what = if out.join(output::INCOMPLETE_FILE).exists() {
                format!("{} is marked INCOMPLETE", out.display())
            } else {
                format!("{}: the earlier run is kept as it was", out.display())
            };
            Failure::Interrupted(anyhow::Error::new(e).context(what))
        }
        OutputError::Io { .. } => Failure::Runtime(anyhow::Error::new(e).context("writing the run directory")),
        OutputError::Simulation(_) => Failure::Runtime(anyhow::Error::new(e).context("no results were written")),
        other => Failure::Runtime(other.into()),
    })?;
    if !args.quiet {
        say_raw!("{}", describe::run_report(&scenario, &summary, &out));
    }
    if !args.quiet && !stale.is_empty() {
        say!("  removed:     the earlier run's {}", stale.join(", "));
    }
    if args.plot {
        let figures = pictures::Figures {
            format: skyrelay_plot::Format::Png,
            layout: skyrelay_plot::Layout::Page,
            force: false,
            quiet: args.quiet,
        };
        pictures::plot(std::slice::from_ref(&out), None, None, figures)?;
    }
    Ok(())
}
