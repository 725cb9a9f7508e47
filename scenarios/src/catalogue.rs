//! The shipped scenarios: where they live and how a name on the command line finds one.

use std::path::{Path, PathBuf};

use swarmsim_engine::{EngineError, Result};

/// The scenario `swarmsim` runs with no arguments.
pub const DEFAULT_SCENARIO: &str = "showcase";

/// The folder of shipped scenarios (this crate's `scenarios/`).
pub fn shipped_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")
}

/// Resolves what the user typed: a path to a file, or the name of a shipped scenario.
pub fn resolve(arg: &str) -> Result<PathBuf> {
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
