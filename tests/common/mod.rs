//! Helpers shared by the integration tests.
#![allow(dead_code)]

use swarmsim_core::scenario::{Overrides, Scenario};
use swarmsim_core::sim::{Engine, SimOptions, Simulation};

pub fn engine() -> Engine {
    swarmsim_runner::engine()
}

pub fn parse(text: &str) -> Scenario {
    engine()
        .parse(text, "test.toml", Overrides::default())
        .unwrap_or_else(|e| panic!("scenario should parse:\n{e}"))
}

/// The state hash after every step of a full run.
pub fn step_hashes(scenario: &Scenario, options: SimOptions) -> Vec<u64> {
    let engine = engine();
    let mut sim = Simulation::new(&engine, scenario, options).expect("simulation starts");
    let mut hashes = Vec::new();
    while !sim.is_finished() {
        sim.step();
        hashes.push(sim.state_hash());
    }
    hashes
}

/// A crowded scene: enough robots that systems take their parallel path.
pub fn crowd(robots: u32, steps: u64) -> String {
    format!(
        r#"
name = "crowd"
seed = 11
dt = 0.05
max_steps = {steps}
end_when = "max_steps"
collision_response = "block"

[arena]
min = [0.0, 0.0]
max = [120.0, 120.0]

[defaults]
preset = "disc"
radius = 0.25
behaviour = {{ type = "go_to_goal" }}

[[robot_groups]]
count = {robots}
layout = {{ type = "random", min = [1.0, 1.0], max = [119.0, 119.0] }}
goals = {{ type = "random", min = [5.0, 5.0], max = [115.0, 115.0] }}

[[obstacle_groups]]
type = "random_discs"
count = 300
radius = [0.2, 0.6]
min = [0.0, 0.0]
max = [120.0, 120.0]
"#
    )
}

/// Index of the first differing step, if any.
pub fn first_difference(a: &[u64], b: &[u64]) -> Option<usize> {
    a.iter()
        .zip(b)
        .position(|(x, y)| x != y)
        .or((a.len() != b.len()).then(|| a.len().min(b.len())))
}

/// A fresh, empty scratch folder `swarmsim-<kind>-<name>-<pid>` in the temp dir.
pub fn temp_dir(kind: &str, name: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("swarmsim-{kind}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

/// A test's scratch folder, removed when the test is done with it. A failing
/// test (a panicking thread) keeps it, and says where, so its files can be read.
pub struct Scratch(std::path::PathBuf);

impl std::ops::Deref for Scratch {
    type Target = std::path::Path;

    fn deref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::path::Path> for Scratch {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept for the failing test: {}", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
