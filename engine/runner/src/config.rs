//! Plain configuration for every command: what the command line's flags
//! become, and what the Python package builds directly.

use std::path::{Path, PathBuf};

use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::SimOptions;
use swarmsim_record::{DEFAULT_KEYFRAME_EVERY, RecordConfig, RerunTarget};

/// Where the Rerun record of a run goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RerunOutput {
    /// An `.rrd` beside the `.mcap`.
    Save,
    /// A newly started viewer.
    Spawn,
    /// A running viewer at this address.
    Connect(String),
    /// No Rerun record.
    Off,
}

/// Which recordings a run writes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RecordOptions {
    /// The Rerun record.
    pub rerun: RerunOutput,
    /// Whether to write the MCAP.
    pub mcap: bool,
    /// Steps between keyframes (restorable state, for `resume`).
    pub keyframe_every: u64,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            rerun: RerunOutput::Save,
            mcap: true,
            keyframe_every: DEFAULT_KEYFRAME_EVERY,
        }
    }
}

impl RecordOptions {
    /// No files at all.
    pub fn none() -> Self {
        Self {
            rerun: RerunOutput::Off,
            mcap: false,
            keyframe_every: DEFAULT_KEYFRAME_EVERY,
        }
    }

    /// The recorder's configuration for files in `out` named after `stem`.
    pub fn config(&self, out: &Path, stem: &str) -> RecordConfig {
        let mcap = self.mcap.then(|| out.join(format!("{stem}.mcap")));
        let rerun = match &self.rerun {
            RerunOutput::Save => Some(RerunTarget::Save(out.join(format!("{stem}.rrd")))),
            RerunOutput::Spawn => Some(RerunTarget::Spawn),
            RerunOutput::Connect(url) => Some(RerunTarget::Connect(url.clone())),
            RerunOutput::Off => None,
        };
        RecordConfig {
            mcap,
            rerun,
            keyframe_every: self.keyframe_every,
            resumed_from: None,
        }
    }
}

/// `run`: one scenario from start to end.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunConfig {
    /// A scenario file, or the name of a shipped scenario.
    pub scenario: String,
    /// Seed for the run (overrides the file's).
    pub seed: Option<u64>,
    /// Most steps to run (overrides the file's `max_steps`).
    pub steps: Option<u64>,
    /// Folder for the recordings.
    pub out: PathBuf,
    /// Worker threads for the simulation's systems.
    pub threads: usize,
    /// Print nothing but errors.
    pub quiet: bool,
    /// On a seed case, print our figures beside the report's Table 6.1.
    pub compare_seed_table: bool,
    /// Which recordings to write.
    pub record: RecordOptions,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            scenario: crate::catalogue::DEFAULT_SCENARIO.to_owned(),
            seed: None,
            steps: None,
            out: PathBuf::from("recordings"),
            threads: 1,
            quiet: false,
            compare_seed_table: false,
            record: RecordOptions::default(),
        }
    }
}

impl RunConfig {
    /// The simulation options these settings give.
    pub fn sim_options(&self) -> SimOptions {
        SimOptions::with_threads(self.threads)
    }

    /// What the settings override in the scenario file.
    pub fn overrides(&self) -> Overrides {
        Overrides {
            seed: self.seed,
            max_steps: self.steps,
        }
    }
}

/// `resume`: continue a recorded run from one of its steps.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResumeConfig {
    /// The MCAP recording.
    pub file: PathBuf,
    /// The step to continue from (0 is the start; none: the file's last keyframe).
    pub from_step: Option<u64>,
    /// Folder for the continuation's recordings.
    pub out: PathBuf,
    /// Which recordings the continuation writes.
    pub record: RecordOptions,
    /// Worker threads.
    pub threads: usize,
    /// Print nothing but errors.
    pub quiet: bool,
}

/// The optimiser `tune` uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TuneMethod {
    /// Particle swarm on the report's fitness f1 + f2.
    Pso,
    /// Multi-objective particle swarm: the Pareto front of (f1, f2).
    Mopso,
}

/// `tune`: F2's parameters by PSO or MOPSO, each evaluation a whole headless run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TuneConfig {
    /// Scenario files or shipped names; the objectives are averaged over them.
    pub scenarios: Vec<String>,
    /// The optimiser.
    pub method: TuneMethod,
    /// Particles in the swarm.
    pub particles: usize,
    /// Iterations after the first evaluation of every particle.
    pub iterations: usize,
    /// Seed of the optimiser (the scenarios keep their own).
    pub seed: u64,
    /// Worker threads for the evaluations (the result does not depend on it).
    pub threads: usize,
    /// Folder for the front CSV, the optimisation `.rrd` and the best run's recordings.
    pub out: PathBuf,
    /// Also record this many front members, spread along the front.
    pub record_front: usize,
    /// Write no files: return (and print) the table only.
    pub no_files: bool,
    /// Print nothing but errors.
    pub quiet: bool,
    /// Which recordings the best runs write.
    pub record: RecordOptions,
}

/// `bench`: step throughput on generated scenes.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchConfig {
    /// Robot counts to measure.
    pub robots: Vec<u32>,
    /// Disc obstacles in every scene (default: 1,000 in the jammed scene, robots / 10 in the anchor's).
    pub obstacles: Option<u32>,
    /// Which scene to build.
    pub scene: crate::bench::SceneKind,
    /// The scenes' `proximity_horizon`, m (default: the scenario default).
    pub horizon: Option<f64>,
    /// The behaviour table every robot runs.
    pub behaviour: String,
    /// Timed steps per scene (default: about two million robot-steps).
    pub steps: Option<u64>,
    /// Untimed steps first.
    pub warmup: u64,
    /// Worker threads.
    pub threads: usize,
    /// Collision response: `block`, `ignore` or `stop`.
    pub collisions: String,
    /// Robot preset: `disc`, `p3dx` or `amigo`.
    pub preset: String,
    /// Also time each scene recorded: both files, or `mcap` or `rerun` only.
    pub record: Option<Sinks>,
    /// Time every scene this many times and report the fastest of each.
    pub repeat: u64,
}

/// Which recordings a timed run writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Sinks {
    /// The MCAP.
    pub mcap: bool,
    /// The `.rrd`.
    pub rerun: bool,
}
