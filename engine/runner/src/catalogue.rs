//! The shipped scenarios: where they live and how a name on the command line finds one.

use std::path::{Path, PathBuf};

use crate::error::{Result, RunError};
use swarmsim_core::EngineError;
use swarmsim_core::scenario::Overrides;

use crate::engine;

/// The scenario `swarmsim` runs with no arguments.
pub const DEFAULT_SCENARIO: &str = "showcase";

/// The folder of shipped scenarios: `$SWARMSIM_SCENARIOS` when set (an
/// installed Python package or binary away from the repository), else the
/// workspace's `scenarios/`.
pub fn shipped_dir() -> PathBuf {
    if let Some(dir) = std::env::var_os("SWARMSIM_SCENARIOS").filter(|d| !d.is_empty()) {
        return PathBuf::from(dir);
    }
    let runner = Path::new(env!("CARGO_MANIFEST_DIR"));
    runner
        .parent()
        .and_then(Path::parent)
        .unwrap_or(runner)
        .join("scenarios")
}

/// Resolves what the user typed: a path to a file, or the name of a shipped scenario.
pub fn resolve(arg: &str) -> Result<PathBuf, EngineError> {
    let direct = PathBuf::from(arg);
    if direct.is_file() {
        return Ok(direct);
    }
    let dir = shipped_dir();
    for candidate in [dir.join(arg), dir.join(format!("{arg}.toml"))] {
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    Err(EngineError::Read {
        file: arg.to_owned(),
        source: std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!(
                "no such file, and no shipped scenario of that name (see `swarmsim list`; shipped ones are in {})",
                dir.display()
            ),
        ),
    })
}

/// The shipped scenario files, sorted by name.
pub fn shipped() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(shipped_dir())
        .map(|entries| {
            entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// Checks scenario files (or shipped names), printing one line each and every problem found.
pub fn validate(scenarios: &[String]) -> Result<()> {
    let engine = engine();
    let (mut failed, mut bad_input) = (0, true);
    for arg in scenarios {
        match resolve(arg).and_then(|path| engine.load(&path, Overrides::default())) {
            Ok(s) => println!(
                "{}: ok ({} robots, {} obstacles, {} steps at most)",
                s.source.file,
                s.robots.len(),
                s.obstacles.len(),
                s.max_steps
            ),
            Err(e) => {
                eprintln!("{e}");
                if failed == 0 {
                    bad_input = e.is_bad_input();
                }
                failed += 1;
            }
        }
    }
    if failed == 0 {
        return Ok(());
    }
    Err(RunError::Invalid {
        failed,
        checked: scenarios.len(),
        bad_input,
    })
}

/// Prints the shipped scenarios and the registered behaviours.
pub fn list() {
    let engine = engine();
    println!("Shipped scenarios ({}):", shipped_dir().display());
    for path in shipped() {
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
