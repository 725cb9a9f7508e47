//! Command-line arguments (clap) and dispatch.

use std::path::PathBuf;

use clap::builder::TypedValueParser as _;
use clap::{Args, Parser, Subcommand};
use swarmsim_runner::config::Sinks;
use swarmsim_runner::config::{
    BenchConfig, RecordOptions, RerunOutput, ResumeConfig, RunConfig, TuneConfig, TuneMethod as Method,
};
use swarmsim_runner::{RunError, bench, catalogue, recordings, run, tune};
use swarmsim_sweep::local::{LocalOptions, run_local};
use swarmsim_sweep::{Shard, Sweep, SweepError};

/// What can stop a command: the runner's errors and the sweep's.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A run, replay, recording, bench or tuning.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A sweep, merge or plot.
    #[error(transparent)]
    Sweep(#[from] SweepError),
}

impl Error {
    /// Whether the error is the user's input (exit code 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Run(e) => e.is_bad_input(),
            Error::Sweep(e) => e.is_bad_input(),
        }
    }
}

/// The command line's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// The `swarmsim` command line.
#[derive(Parser, Debug)]
#[command(name = "swarmsim", version, about = "Deterministic multi-robot simulation", long_about = None)]
pub struct Cli {
    /// The subcommand to run (none: `run` with its defaults).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands of `swarmsim`.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scenario (the showcase when none is given) and print a per-robot summary.
    Run(RunArgs),
    /// Check scenario files and report every problem with file, line and field.
    Validate {
        /// Scenario files or shipped scenario names.
        #[arg(required = true)]
        scenarios: Vec<String>,
    },
    /// List the shipped scenarios and the behaviours they can use.
    List,
    /// Re-run the scenario recorded in an MCAP and check every step's state hash against it.
    Replay {
        /// The MCAP recording to replay.
        file: PathBuf,
        /// Worker threads for the simulation's systems.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
        threads: u64,
    },
    /// Restore the recorded state at a step and continue the run from there.
    Resume {
        /// The MCAP recording to continue.
        file: PathBuf,
        /// The step to continue from (0 is the start; default: the recording's last keyframe).
        #[arg(long)]
        from_step: Option<u64>,
        /// Folder for the continuation's recordings.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
        /// How the continuation is recorded.
        #[command(flatten)]
        record: RecordArgs,
        /// Worker threads for the simulation's systems.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
        threads: u64,
        /// Print nothing but errors.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Write a finalised MCAP from an unfinished one (a killed run's .mcap.partial).
    Recover {
        /// The unfinished MCAP.
        file: PathBuf,
        /// The MCAP to write (default: the input without `.partial`).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write a Rerun .rrd from an MCAP recording.
    ExportRerun {
        /// The MCAP recording to convert.
        file: PathBuf,
        /// The .rrd to write (default: beside the MCAP).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print what a recording holds: scenario, seed, steps, channels, size.
    Info {
        /// The recording to describe, an .mcap or an .rrd.
        file: PathBuf,
    },
    /// Measure step throughput (robot-steps per second) on generated scenes.
    Bench(BenchArgs),
    /// Tune F2's (k, P, Q, c, rho0) with PSO or MOPSO, each evaluation a whole headless run.
    Tune(TuneArgs),
    /// Run a sweep plan (scenarios x parameters x seeds) into a provenance table; `merge` and `plot` it.
    Sweep(SweepArgs),
}

/// The flags of `swarmsim sweep`.
#[derive(Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// What to do with the plan's table other than running it.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The plan file (TOML; see docs/sweeps.md).
    #[arg(required = true)]
    pub plan: Option<PathBuf>,
    /// Folder for the table and recordings (default: sweeps/<plan name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Runs at once (each run is single-threaded).
    #[arg(long, default_value_t = default_threads(), value_parser = clap::value_parser!(u64).range(1..=1024))]
    pub threads: u64,
    /// Run only shard i of n (1-based, runs i, i+n, ...): one Slurm array task's share.
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Run again the runs whose row holds an error.
    #[arg(long)]
    pub retry_errors: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_shard(s: &str) -> std::result::Result<Shard, String> {
    s.parse()
}

/// `swarmsim sweep merge` and `swarmsim sweep plot`.
#[derive(Subcommand, Debug, Clone)]
pub enum SweepAction {
    /// Join shard tables into the plan's table; report runs missing or present twice (exit 1).
    Merge {
        /// The plan the shards ran.
        plan: PathBuf,
        /// Shard tables (default: every `<name>.shard-I-of-N` table in the plan's folder).
        tables: Vec<PathBuf>,
        /// The plan's folder (default: sweeps/<plan name>).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Draw a measure against a parameter, seed spread as bands, to PNG.
    Plot {
        /// The table (its .parquet, .csv or .jsonl).
        table: PathBuf,
        /// The measure on the y axis.
        #[arg(long, default_value = "mean_path_ratio")]
        measure: String,
        /// The parameter on the x axis (default: the first that varies).
        #[arg(long)]
        x: Option<String>,
        /// One line per value of this parameter (default: one per scenario).
        #[arg(long)]
        by: Option<String>,
        /// The PNG to write (default: beside the table).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The optimiser `tune` uses.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TuneMethod {
    /// Particle swarm on the report's fitness f1 + f2.
    Pso,
    /// Multi-objective particle swarm: the Pareto front of (f1, f2).
    Mopso,
}

/// The flags of `swarmsim tune`.
#[derive(Args, Debug, Clone)]
pub struct TuneArgs {
    /// Scenario files or shipped names; the objectives are averaged over them.
    #[arg(required = true)]
    pub scenarios: Vec<String>,
    /// The optimiser to use.
    #[arg(long, value_enum, default_value_t = TuneMethod::Pso)]
    pub method: TuneMethod,
    /// Particles in the swarm.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=100_000).map(|v| v as usize))]
    pub particles: usize,
    /// Iterations after the initial swarm (each evaluates every particle once).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(0..=1_000_000).map(|v| v as usize))]
    pub iterations: usize,
    /// Seed of the optimiser (the scenarios keep their own).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads for the evaluations (the result does not depend on it).
    #[arg(long, default_value_t = default_threads(), value_parser = clap::value_parser!(u64).range(1..=256))]
    pub threads: u64,
    /// Folder for the front CSV, the optimisation .rrd and the best run's recordings.
    #[arg(long, default_value = "recordings")]
    pub out: PathBuf,
    /// Also record this many front members, spread along the front.
    #[arg(long, default_value_t = 0)]
    pub record_front: usize,
    /// Write no files: print the table only.
    #[arg(long)]
    pub no_files: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// How the tuned runs (and front members) are recorded.
    #[command(flatten)]
    pub record: RecordArgs,
}

/// Every core the machine has.
fn default_threads() -> u64 {
    std::thread::available_parallelism().map_or(1, |n| n.get() as u64)
}

/// The flags of `swarmsim bench`.
#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Robot counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [100u32, 1_000, 10_000, 100_000])]
    pub robots: Vec<u32>,
    /// Disc obstacles in every scene (default: 1,000 in the jammed scene, robots / 10 in the anchor's).
    #[arg(long)]
    pub obstacles: Option<u32>,
    /// The scene: `jammed` (one robot per 4 m^2, dt 0.05 s; blocked collisions jam it) or
    /// `anchor` (the workload of ../shared/anchor-soa: about 5 robots within 1 m, dt 0.1 s).
    #[arg(long, default_value = "jammed", value_parser = ["jammed", "anchor"])]
    pub scene: String,
    /// The scenes' proximity horizon, m: clearances and separations are measured up to it
    /// (default: the scenario default, 1 m).
    #[arg(long)]
    pub horizon: Option<f64>,
    /// The behaviour table every robot runs.
    #[arg(long, default_value = "{ type = \"go_to_goal\" }")]
    pub behaviour: String,
    /// Timed steps per scene (default: about two million robot-steps).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Untimed steps first.
    #[arg(long, default_value_t = 20)]
    pub warmup: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub threads: u64,
    /// Collision response in the scenes: block (robots jam) or ignore (detected and counted only).
    #[arg(long, default_value = "block", value_parser = ["block", "ignore", "stop"])]
    pub collisions: String,
    /// Robot preset: disc (no sonar), p3dx (16 sonars x 5 rays) or amigo (8 sonars).
    #[arg(long, default_value = "disc", value_parser = ["disc", "p3dx", "amigo"])]
    pub preset: String,
    /// Also time each scene with recording on (both files, or only `mcap` or
    /// `rerun`), and report the overhead and sizes.
    #[arg(long, num_args = 0..=1, default_missing_value = "both", value_parser = ["both", "mcap", "rerun"])]
    pub record: Option<String>,
    /// Time every scene this many times (plain and recorded runs taking
    /// turns) and report the fastest of each: on a shared machine the
    /// fastest run is the one least disturbed by others.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub repeat: u64,
}

/// The flags of `swarmsim run`.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// A scenario file, or the name of a shipped scenario.
    #[arg(default_value = catalogue::DEFAULT_SCENARIO)]
    pub scenario: String,
    /// Seed for the run (overrides the file's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Most steps to run (overrides the file's max_steps).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: Option<u64>,
    /// Folder for the run's recordings.
    #[arg(long, default_value = "recordings")]
    pub out: PathBuf,
    /// Worker threads for the simulation's systems.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
    pub threads: u64,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// On a seed case, print our figures beside the report's Table 6.1.
    #[arg(long)]
    pub compare_seed_table: bool,
    /// How the run is recorded.
    #[command(flatten)]
    pub record: RecordArgs,
}

/// Where the Rerun record goes.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RerunMode {
    /// Write an .rrd beside the .mcap.
    Save,
    /// Start a Rerun viewer and stream to it.
    Spawn,
    /// Stream to a running viewer (see --connect-url).
    Connect,
    /// No Rerun record.
    Off,
}

/// Recording flags shared by `run`, `resume` and `tune`.
#[derive(Args, Debug, Clone)]
pub struct RecordArgs {
    /// The Rerun record: save an .rrd, spawn a viewer, connect to one, or off.
    #[arg(long, value_enum, default_value_t = RerunMode::Save)]
    pub rerun: RerunMode,
    /// Viewer address for --rerun connect.
    #[arg(long, default_value = "rerun+http://127.0.0.1:9876/proxy")]
    pub connect_url: String,
    /// Do not write the MCAP.
    #[arg(long)]
    pub no_mcap: bool,
    /// Steps between keyframes (restorable state, for `resume`).
    #[arg(long, default_value_t = swarmsim_runner::config::RecordOptions::default().keyframe_every, value_parser = clap::value_parser!(u64).range(1..))]
    pub keyframe_every: u64,
}

impl Default for RunArgs {
    /// What `swarmsim run` with no flags means (also what `swarmsim` alone runs).
    fn default() -> Self {
        match Cli::parse_from(["swarmsim", "run"]).command {
            Some(Command::Run(args)) => args,
            _ => unreachable!("`swarmsim run` parses as the run command"),
        }
    }
}

impl RecordArgs {
    fn options(&self) -> RecordOptions {
        RecordOptions {
            rerun: match self.rerun {
                RerunMode::Save => RerunOutput::Save,
                RerunMode::Spawn => RerunOutput::Spawn,
                RerunMode::Connect => RerunOutput::Connect(self.connect_url.clone()),
                RerunMode::Off => RerunOutput::Off,
            },
            mcap: !self.no_mcap,
            keyframe_every: self.keyframe_every,
        }
    }
}

impl RunArgs {
    /// The run these flags ask for.
    pub fn config(&self) -> RunConfig {
        RunConfig {
            scenario: self.scenario.clone(),
            seed: self.seed,
            steps: self.steps,
            out: self.out.clone(),
            threads: self.threads as usize,
            quiet: self.quiet,
            compare_seed_table: self.compare_seed_table,
            record: self.record.options(),
        }
    }
}

impl TuneArgs {
    /// The tuning these flags ask for.
    pub fn config(&self) -> TuneConfig {
        TuneConfig {
            scenarios: self.scenarios.clone(),
            method: match self.method {
                TuneMethod::Pso => Method::Pso,
                TuneMethod::Mopso => Method::Mopso,
            },
            particles: self.particles,
            iterations: self.iterations,
            seed: self.seed,
            threads: self.threads as usize,
            out: self.out.clone(),
            record_front: self.record_front,
            no_files: self.no_files,
            quiet: self.quiet,
            record: self.record.options(),
        }
    }
}

impl BenchArgs {
    /// The benchmark these flags ask for.
    pub fn config(&self) -> BenchConfig {
        BenchConfig {
            robots: self.robots.clone(),
            obstacles: self.obstacles,
            scene: match self.scene.as_str() {
                "anchor" => swarmsim_runner::bench::SceneKind::Anchor,
                _ => swarmsim_runner::bench::SceneKind::Jammed,
            },
            horizon: self.horizon,
            behaviour: self.behaviour.clone(),
            steps: self.steps,
            warmup: self.warmup,
            threads: self.threads as usize,
            collisions: self.collisions.clone(),
            preset: self.preset.clone(),
            record: self.record.as_deref().map(|sinks| Sinks {
                mcap: sinks != "rerun",
                rerun: sinks != "mcap",
            }),
            repeat: self.repeat,
        }
    }
}

/// Runs the command `cli` asks for (`run` with its defaults when none is given).
pub fn dispatch(cli: Cli) -> Result<()> {
    match cli.command.unwrap_or_else(|| Command::Run(RunArgs::default())) {
        Command::Run(args) => Ok(run::run(&args.config()).map(|_| ())?),
        Command::Validate { scenarios } => Ok(catalogue::validate(&scenarios)?),
        Command::List => {
            catalogue::list();
            Ok(())
        }
        Command::Bench(args) => Ok(bench::run(&args.config())?),
        Command::Tune(args) => Ok(tune::tune(&args.config()).map(|_| ())?),
        Command::Sweep(args) => sweep(args),
        Command::Replay { file, threads } => match recordings::replay(&file, threads as usize)? {
            recordings::Verdict::Matches { .. } => Ok(()),
            _ => Err(RunError::ReplayDiffers.into()),
        },
        Command::Resume {
            file,
            from_step,
            out,
            record,
            threads,
            quiet,
        } => Ok(recordings::resume(&ResumeConfig {
            file,
            from_step,
            out,
            record: record.options(),
            threads: threads as usize,
            quiet,
        })
        .map(|_| ())?),
        Command::Recover { file, out } => Ok(recordings::recover(&file, out.as_deref()).map(|_| ())?),
        Command::ExportRerun { file, out } => Ok(recordings::export_rerun(&file, out.as_deref()).map(|_| ())?),
        Command::Info { file } => Ok(recordings::info(&file)?),
    }
}

/// `swarmsim sweep`: run a plan, or merge or plot its table.
fn sweep(args: SweepArgs) -> Result<()> {
    match args.action {
        Some(SweepAction::Merge { plan, tables, out }) => {
            let sweep = Sweep::prepare(&plan, out.as_deref(), None)?;
            let report = swarmsim_sweep::merge::merge(&sweep, &tables)?;
            println!("{}", swarmsim_sweep::merge::describe(&report, &sweep));
            if let Some(files) = &report.files {
                for file in [&files.parquet, &files.csv, &files.journal] {
                    println!("wrote {}", file.display());
                }
            }
            match report.is_complete() {
                true => Ok(()),
                false => Err(SweepError::Incomplete(format!(
                    "the merged table is incomplete: {} missing, {} present twice",
                    report.missing.len(),
                    report.duplicates.len()
                ))
                .into()),
            }
        }
        Some(SweepAction::Plot {
            table,
            measure,
            x,
            by,
            out,
        }) => {
            let png = swarmsim_sweep::plot::plot(&swarmsim_sweep::plot::PlotConfig {
                table,
                measure,
                x,
                by,
                out,
            })?;
            println!("wrote {}", png.display());
            Ok(())
        }
        None => {
            let plan = args.plan.expect("clap requires the plan without a subcommand");
            let sweep = Sweep::prepare(&plan, args.out.as_deref(), args.shard)?;
            let report = run_local(
                &sweep,
                &LocalOptions {
                    threads: args.threads as usize,
                    retry_errors: args.retry_errors,
                    quiet: args.quiet,
                },
            )?;
            match report.errors {
                0 => Ok(()),
                n => Err(SweepError::Incomplete(format!(
                    "{n} runs failed; their rows hold the error (`--retry-errors` runs them again)"
                ))
                .into()),
            }
        }
    }
}
