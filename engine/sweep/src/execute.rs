//! One run of a plan, start to end, as a provenance row. A run that fails,
//! or panics, is a row with its error: the sweep goes on.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::{Engine, SimOptions, Simulation};
use swarmsim_core::swarm_metrics::SwarmMetrics;
use swarmsim_runner::config::{RecordOptions, RerunOutput};
use swarmsim_runner::error::panic_message;

use crate::measures::{Measure, collect};
use crate::runs::{ENGINE_VERSION, Param, RunSpec};

/// What one run left: who it was, what it measured, where and how long.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The run's id (see [`RunSpec::run_id`]).
    pub run_id: String,
    /// The scenario's name.
    pub scenario: String,
    /// SHA-256 (16 hex digits) of the parameterised scenario text.
    pub scenario_hash: String,
    /// The run's seed.
    pub seed: u64,
    /// The parameters set.
    pub params: Vec<Param>,
    /// The engine's version.
    pub engine_version: String,
    /// The recording format's version.
    pub format_version: u32,
    /// Steps simulated.
    pub steps: u64,
    /// The state hash after the last step (16 hex digits; empty when the run failed).
    pub final_hash: String,
    /// The measures the plan keeps.
    pub measures: Vec<Measure>,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
    /// The machine it ran on.
    pub host: String,
    /// The MCAP recording, relative to the sweep's folder, when kept.
    pub recording: Option<String>,
    /// Why the run failed (`None`: it ran to its end).
    pub error: Option<String>,
}

impl Row {
    /// The row without what depends on where and when it ran (wall time, host):
    /// two executors' rows of one run compare equal through it.
    pub fn identity(&self) -> Row {
        Row {
            wall_time_s: 0.0,
            host: String::new(),
            ..self.clone()
        }
    }
}

/// Runs `spec` to its end, recording under `out` when it keeps a recording.
pub fn execute(spec: &RunSpec, out: &Path) -> Row {
    let started = Instant::now();
    let outcome = catch_unwind(AssertUnwindSafe(|| simulate(spec, out))).unwrap_or_else(|panic| {
        let message = panic_message(panic.as_ref()).unwrap_or_else(|| "(no message)".into());
        Err(format!("the run panicked: {message}"))
    });
    let (steps, final_hash, measures, error) = match outcome {
        Ok((steps, hash, measures)) => (steps, format!("{hash:016x}"), measures, None),
        Err(e) => (0, String::new(), Vec::new(), Some(e)),
    };
    Row {
        run_id: spec.run_id.clone(),
        scenario: spec.scenario.clone(),
        scenario_hash: spec.scenario_hash(),
        seed: spec.seed,
        params: spec.params.clone(),
        engine_version: ENGINE_VERSION.to_owned(),
        format_version: swarmsim_record::mcap_sink::FORMAT_VERSION,
        steps,
        final_hash,
        measures,
        wall_time_s: started.elapsed().as_secs_f64(),
        host: host(),
        recording: if error.is_none() { spec.recording() } else { None },
        error,
    }
}

fn simulate(spec: &RunSpec, out: &Path) -> Result<(u64, u64, Vec<Measure>), String> {
    let engine = engine();
    let overrides = Overrides {
        seed: Some(spec.seed),
        max_steps: None,
    };
    let scenario = engine
        .parse(&spec.text, &spec.scenario_file, overrides)
        .map_err(|e| e.to_string())?;
    let mut sim = Simulation::new(engine, &scenario, SimOptions::with_threads(1)).map_err(|e| e.to_string())?;
    match spec.recording() {
        Some(relative) => {
            let file = out.join(relative);
            let folder = file.parent().unwrap_or(out);
            let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("run");
            let options = RecordOptions {
                rerun: RerunOutput::Off,
                ..RecordOptions::default()
            };
            let config = options.config(folder, stem);
            swarmsim_runner::run::prepare_out(folder, &config).map_err(|e| e.to_string())?;
            // A sweep's runs are never interrupted one by one: Ctrl-C ends the sweep.
            swarmsim_runner::run::drive_until(&mut sim, &config, true, &AtomicBool::new(false))
                .map_err(|e| e.to_string())?;
        }
        None => {
            while !sim.is_finished() {
                sim.step();
            }
        }
    }
    let summaries = sim.summaries();
    let metrics = sim.world().get_resource::<SwarmMetrics>().cloned().unwrap_or_default();
    let measures = collect(&spec.measures, &summaries, &metrics, sim.time());
    Ok((sim.step_count(), sim.state_hash(), measures))
}

/// The engine every run builds its simulation with, made once: making one
/// builds every plugin on a scratch world, a real share of a short run.
fn engine() -> &'static Engine {
    static ENGINE: std::sync::OnceLock<Engine> = std::sync::OnceLock::new();
    ENGINE.get_or_init(swarmsim_runner::engine)
}

/// This machine's name (read once: every row asks).
pub fn host() -> String {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(read_host).clone()
}

fn read_host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .map(|h| h.trim().to_owned())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into())
}
