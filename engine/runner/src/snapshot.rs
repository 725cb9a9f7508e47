//! Snapshots: a running simulation's whole state as bytes (its scenario text,
//! seed and last keyframe), to branch from later, perhaps with changed
//! parameters. Built on the keyframe machinery `resume` uses.

use serde::{Deserialize, Serialize};
use swarmsim_core::capture::{Keyframe, capture_keyframe};
use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_record::mcap_sink::{FORMAT_VERSION, OLDEST_READ_FORMAT};

use crate::engine;
use crate::error::{Result, RunError};

/// What the bytes open with, so other data is refused by name.
const MAGIC: &str = "swarmsim-snapshot";

/// A simulation's restorable state and where it came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    magic: String,
    /// The recording format version the keyframe follows.
    pub format_version: u32,
    /// The scenario's exact text.
    pub scenario_text: String,
    /// The scenario's file name, for messages.
    pub scenario_file: String,
    /// The run's seed.
    pub seed: u64,
    /// The run's step limit.
    pub max_steps: u64,
    /// The state after the last step.
    pub keyframe: Keyframe,
    /// The recording of the run the snapshot was taken from, if it was recorded.
    pub parent_recording: Option<String>,
}

impl Snapshot {
    /// The state of `sim` now.
    pub fn capture(sim: &mut Simulation, parent_recording: Option<String>) -> Self {
        let scenario = sim.scenario();
        let (scenario_text, scenario_file) = (scenario.source.text.clone(), scenario.source.file.clone());
        let (seed, max_steps) = (scenario.seed, scenario.max_steps);
        Self {
            magic: MAGIC.to_owned(),
            format_version: FORMAT_VERSION,
            scenario_text,
            scenario_file,
            seed,
            max_steps,
            keyframe: capture_keyframe(sim.world_mut()),
            parent_recording,
        }
    }

    /// The snapshot as bytes (CBOR).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        ciborium::into_writer(self, &mut bytes).expect("writing CBOR to memory cannot fail");
        bytes
    }

    /// Reads bytes written by [`Snapshot::to_bytes`], refusing anything else.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        let snapshot: Snapshot = ciborium::from_reader(bytes)
            .ok()
            .filter(|s: &Snapshot| s.magic == MAGIC)
            .ok_or_else(|| RunError::BadSnapshot("these bytes are not a swarmsim snapshot".into()))?;
        // A snapshot is a keyframe, whose layout every format this build reads shares.
        if !(OLDEST_READ_FORMAT..=FORMAT_VERSION).contains(&snapshot.format_version) {
            return Err(RunError::BadSnapshot(format!(
                "the snapshot is of format version {}, this engine reads versions {OLDEST_READ_FORMAT} to {FORMAT_VERSION}",
                snapshot.format_version
            )));
        }
        Ok(snapshot)
    }

    /// The step the snapshot was taken after.
    pub fn step(&self) -> u64 {
        self.keyframe.step
    }

    /// A simulation that continues from the snapshot, with `params` (dotted
    /// scenario paths and values) applied to its scenario first.
    pub fn branch(&self, params: &[(String, toml::Value)], options: SimOptions) -> Result<Simulation> {
        let engine = engine();
        let overrides = Overrides {
            seed: Some(self.seed),
            max_steps: Some(self.max_steps),
        };
        let scenario = engine.parse_with_parameters(&self.scenario_text, &self.scenario_file, overrides, params)?;
        let mut sim = Simulation::new(&engine, &scenario, options)?;
        sim.restore(&self.keyframe)?;
        Ok(sim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn showcase(steps: u64) -> Simulation {
        let engine = engine();
        let path = crate::catalogue::resolve("seed_case_1").unwrap();
        let scenario = engine.load(&path, Overrides::default()).unwrap();
        let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
        for _ in 0..steps {
            sim.step();
        }
        sim
    }

    #[test]
    fn a_branch_without_parameters_goes_on_exactly_as_the_run_would() {
        let mut run = showcase(40);
        let snapshot = Snapshot::from_bytes(&Snapshot::capture(&mut run, None).to_bytes()).unwrap();
        let mut branch = snapshot.branch(&[], SimOptions::default()).unwrap();
        assert_eq!(branch.step_count(), 40);
        for _ in 0..60 {
            run.step();
            branch.step();
            assert_eq!(run.state_hash(), branch.state_hash());
        }
    }

    #[test]
    fn changed_parameters_change_the_branch_and_bad_bytes_are_refused_by_name() {
        let mut run = showcase(40);
        let snapshot = Snapshot::capture(&mut run, None);
        let params = [("defaults.behaviour.q".to_owned(), toml::Value::Float(1.0))];
        let mut branch = snapshot.branch(&params, SimOptions::default()).unwrap();
        for _ in 0..400 {
            run.step();
            branch.step();
        }
        assert_ne!(
            run.state_hash(),
            branch.state_hash(),
            "F2's attraction q changes the path"
        );
        let unknown = [("defaults.behaviour.k_attract".to_owned(), toml::Value::Float(4.0))];
        let err = snapshot.branch(&unknown, SimOptions::default()).err().unwrap();
        assert!(err.is_bad_input() && err.to_string().contains("k_attract"), "{err}");
        let err = Snapshot::from_bytes(b"not a snapshot").unwrap_err();
        assert!(err.is_bad_input() && err.to_string().contains("not a swarmsim snapshot"));
    }
}
