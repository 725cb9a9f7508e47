//! Command-line arguments (clap) and dispatch.

use std::path::PathBuf;

use clap::builder::TypedValueParser as _;
use clap::{Args, Parser, Subcommand};
use swarmsim_engine::Result;
use swarmsim_engine::scenario::Overrides;

use crate::bench::{BenchResult, BenchScene, default_steps, measure};
use crate::{catalogue, engine, recordings, run};

#[derive(Parser, Debug)]
#[command(name = "swarmsim", version, about = "Deterministic multi-robot simulation", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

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
        file: PathBuf,
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
        threads: u64,
    },
    /// Restore the recorded state at a step and continue the run from there.
    Resume {
        file: PathBuf,
        /// The step to continue from (0 is the start).
        #[arg(long)]
        from_step: u64,
        /// Folder for the continuation's recordings.
        #[arg(long, default_value = "recordings")]
        out: PathBuf,
        #[command(flatten)]
        record: RecordArgs,
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=256))]
        threads: u64,
        #[arg(long, short)]
        quiet: bool,
    },
    /// Write a Rerun .rrd from an MCAP recording.
    ExportRerun {
        file: PathBuf,
        /// The .rrd to write (default: beside the MCAP).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print what a recording holds: scenario, seed, steps, channels, size.
    Info { file: PathBuf },
    /// Measure step throughput (robot-steps per second) on generated scenes.
    Bench(BenchArgs),
    /// Tune F2's (k, P, Q, c, rho0) with PSO or MOPSO, each evaluation a whole headless run.
    Tune(TuneArgs),
}

/// The optimiser `tune` uses.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TuneMethod {
    /// Particle swarm on the report's fitness f1 + f2.
    Pso,
    /// Multi-objective particle swarm: the Pareto front of (f1, f2).
    Mopso,
}

#[derive(Args, Debug, Clone)]
pub struct TuneArgs {
    /// Scenario files or shipped names; the objectives are averaged over them.
    #[arg(required = true)]
    pub scenarios: Vec<String>,
    #[arg(long, value_enum, default_value_t = TuneMethod::Pso)]
    pub method: TuneMethod,
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u32).range(1..=100_000).map(|v| v as usize))]
    pub particles: usize,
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
    #[arg(long, short)]
    pub quiet: bool,
    #[command(flatten)]
    pub record: RecordArgs,
}

/// Every core the machine has.
fn default_threads() -> u64 {
    std::thread::available_parallelism().map_or(1, |n| n.get() as u64)
}

#[derive(Args, Debug, Clone)]
pub struct BenchArgs {
    /// Robot counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [100u32, 1_000, 10_000, 100_000])]
    pub robots: Vec<u32>,
    /// Disc obstacles in every scene.
    #[arg(long, default_value_t = 1000)]
    pub obstacles: u32,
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
    #[arg(long, default_value_t = swarmsim_engine::recording::DEFAULT_KEYFRAME_EVERY, value_parser = clap::value_parser!(u64).range(1..))]
    pub keyframe_every: u64,
}

impl RunArgs {
    pub fn sim_options(&self) -> swarmsim_engine::sim::SimOptions {
        swarmsim_engine::sim::SimOptions::with_threads(self.threads as usize)
    }

    pub fn overrides(&self) -> Overrides {
        Overrides {
            seed: self.seed,
            max_steps: self.steps,
        }
    }
}

impl Default for RunArgs {
    fn default() -> Self {
        match Cli::parse_from(["swarmsim", "run"]).command {
            Some(Command::Run(args)) => args,
            _ => unreachable!("`swarmsim run` parses as the run command"),
        }
    }
}

pub fn dispatch(cli: Cli) -> Result<()> {
    match cli.command.unwrap_or_else(|| Command::Run(RunArgs::default())) {
        Command::Run(args) => run::run(&args).map(|_| ()),
        Command::Validate { scenarios } => validate(&scenarios),
        Command::List => {
            list();
            Ok(())
        }
        Command::Bench(args) => bench(&args),
        Command::Tune(args) => crate::tune::tune(&args).map(|_| ()),
        Command::Replay { file, threads } => match recordings::replay(&file, threads as usize)? {
            recordings::Verdict::Matches { .. } => Ok(()),
            _ => Err(swarmsim_engine::EngineError::Recording(
                "the replay does not match the recording".into(),
            )),
        },
        Command::Resume {
            file,
            from_step,
            out,
            record,
            threads,
            quiet,
        } => recordings::resume(&file, from_step, &out, &record, threads as usize, quiet).map(|_| ()),
        Command::ExportRerun { file, out } => recordings::export_rerun(&file, out.as_deref()).map(|_| ()),
        Command::Info { file } => recordings::info(&file),
    }
}

fn validate(scenarios: &[String]) -> Result<()> {
    let engine = engine();
    let mut first_error = None;
    for arg in scenarios {
        match catalogue::resolve(arg).and_then(|path| engine.load(&path, Overrides::default())) {
            Ok(s) => println!(
                "{}: ok ({} robots, {} obstacles, {} steps at most)",
                s.source.file,
                s.robots.len(),
                s.obstacles.len(),
                s.max_steps
            ),
            Err(e) => {
                eprintln!("{e}");
                first_error.get_or_insert(e);
            }
        }
    }
    first_error.map_or(Ok(()), Err)
}

fn list() {
    let engine = engine();
    println!("Shipped scenarios ({}):", catalogue::shipped_dir().display());
    for path in catalogue::shipped() {
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let line = match engine.load(&path, Overrides::default()) {
            Ok(s) => format!(
                "{} robots: {}",
                s.robots.len(),
                s.description.lines().next().unwrap_or("")
            ),
            Err(_) => "INVALID (run `swarmsim validate` on it)".to_owned(),
        };
        println!("  {name:<28} {line}");
    }
    println!("\nBehaviours:");
    for (name, summary) in engine.registry().names() {
        println!("  {name:<28} {summary}");
    }
}

/// One recorded run of `scene` into a scratch folder, removed afterwards.
fn measure_recorded(
    scene: &BenchScene,
    args: &BenchArgs,
    steps: u64,
    sinks: crate::bench::Sinks,
) -> Result<BenchResult> {
    let dir = std::env::temp_dir().join(format!("swarmsim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| swarmsim_engine::EngineError::Recording(e.to_string()))?;
    let recorded = measure(scene, args.warmup, steps, args.threads as usize, Some((&dir, sinks)));
    let _ = std::fs::remove_dir_all(&dir);
    recorded
}

fn bench(args: &BenchArgs) -> Result<()> {
    println!(
        "threads {}, behaviour {}, {} obstacles, preset {}{}",
        args.threads,
        args.behaviour,
        args.obstacles,
        args.preset,
        if args.repeat > 1 {
            format!(", fastest of {} runs each", args.repeat)
        } else {
            String::new()
        }
    );
    let mut header = format!(
        "{:>8}  {:>6}  {:>9}  {:>14}",
        "robots", "steps", "seconds", "robot-steps/s"
    );
    if args.record.is_some() {
        header += &format!(
            "  {:>11}  {:>9}  {:>12}  {:>12}",
            "rec seconds", "overhead", "mcap B/r-step", "rrd B/r-step"
        );
    }
    println!("{header}");
    for &robots in &args.robots {
        let scene = BenchScene {
            robots,
            obstacles: args.obstacles,
            behaviour: args.behaviour.clone(),
            collisions: args.collisions.clone(),
            preset: args.preset.clone(),
        };
        let steps = args.steps.unwrap_or_else(|| default_steps(robots));
        let sinks = args.record.as_deref().map(|sinks| crate::bench::Sinks {
            mcap: sinks != "rerun",
            rerun: sinks != "mcap",
        });
        let fastest = |best: Option<BenchResult>, next: BenchResult| match best {
            Some(b) if b.seconds <= next.seconds => Some(b),
            _ => Some(next),
        };
        let (mut plain, mut recorded) = (None, None);
        for _ in 0..args.repeat {
            plain = fastest(plain, measure(&scene, args.warmup, steps, args.threads as usize, None)?);
            if let Some(sinks) = sinks {
                recorded = fastest(recorded, measure_recorded(&scene, args, steps, sinks)?);
            }
        }
        let plain = plain.expect("at least one run");
        let mut line = format!(
            "{:>8}  {:>6}  {:>9.3}  {:>14.0}",
            robots,
            plain.steps,
            plain.seconds,
            plain.robot_steps_per_second()
        );
        if plain.rays_per_step > 0 {
            line += &format!(
                "  {:>12.0} rays/s (sonar system alone: {:.0} rays/s)",
                plain.rays_per_second(),
                plain.sonar_rays_per_second()
            );
        }
        if let Some(recorded) = recorded {
            let robot_steps = f64::from(robots) * steps as f64;
            line += &format!(
                "  {:>11.3}  {:>8.2}x  {:>12.1}  {:>12.1}",
                recorded.seconds,
                recorded.seconds / plain.seconds,
                recorded.mcap_bytes as f64 / robot_steps,
                recorded.rrd_bytes as f64 / robot_steps
            );
        }
        println!("{line}");
    }
    Ok(())
}
