//! Property-based fuzzing on the stable toolchain: shipped scenarios and a
//! real recording, mutated (random bytes, truncation, spliced ranges, absurd
//! numbers, deep nesting), fed to the validator and the recording reader.
//! Neither may panic; the binary exits 0 or 2 on every one. CI runs a few
//! thousand cases from a fixed seed (`PROPTEST_RNG_SEED` in `.ci/run`);
//! `PROPTEST_CASES=100000 cargo test --release -p swarmsim --test fuzz` runs
//! a longer campaign.

mod common;

use std::process::Command;
use std::sync::OnceLock;

use proptest::prelude::*;
use swarmsim_core::scenario::Overrides;
use swarmsim_record::reader::RecordingFile;
use swarmsim_record::{RecordConfig, Recorder};

/// Every shipped scenario's text.
fn shipped() -> &'static [String] {
    static TEXTS: OnceLock<Vec<String>> = OnceLock::new();
    TEXTS.get_or_init(|| {
        swarmsim_runner::catalogue::shipped()
            .iter()
            .map(|p| std::fs::read_to_string(p).unwrap())
            .collect()
    })
}

/// A real recording: 30 robots, 120 steps, keyframes every 25.
fn recording() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let dir = common::temp_dir("fuzz", "seed");
        let path = dir.join("seed.mcap");
        let scenario = common::parse(&common::crowd(30, 120));
        let engine = common::engine();
        let mut sim = swarmsim_core::sim::Simulation::new(&engine, &scenario, Default::default()).unwrap();
        let config = RecordConfig {
            mcap: Some(path.clone()),
            rerun: None,
            keyframe_every: 25,
            resumed_from: None,
        };
        let mut recorder = Recorder::start(&mut sim, &config).unwrap();
        while !sim.is_finished() {
            sim.step();
            recorder.record(&mut sim).unwrap();
        }
        recorder.finish(&mut sim, true).unwrap();
        std::fs::read(path).unwrap()
    })
}

/// Cases per property: `PROPTEST_CASES` when set, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Numbers that break naive code: the edges of f64 and the integer types.
const ABSURD: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-0.0",
    "-1",
    "4294967296",
    "18446744073709551615",
    "-9223372036854775808",
    "1e9",
    "0.0000001",
];

#[derive(Clone, Debug)]
enum Mutation {
    /// Keep this share of the bytes.
    Truncate(f64),
    /// Set bytes at these relative positions.
    Bytes(Vec<(f64, u8)>),
    /// Copy a range over another (a chunk spliced in twice, a record moved).
    Splice { from: f64, to: f64, len: f64 },
    /// Replace the n-th number with an absurd one (text) or write u64::MAX at a position (binary).
    Absurd { nth: usize, which: usize },
    /// Insert deeply nested brackets.
    Nest { at: f64, depth: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let unit = 0.0..1.0f64;
    prop_oneof![
        unit.clone().prop_map(Mutation::Truncate),
        prop::collection::vec((unit.clone(), any::<u8>()), 1..8).prop_map(Mutation::Bytes),
        (unit.clone(), unit.clone(), 0.0..0.3f64).prop_map(|(from, to, len)| Mutation::Splice { from, to, len }),
        (0usize..200, 0usize..ABSURD.len()).prop_map(|(nth, which)| Mutation::Absurd { nth, which }),
        (unit, 1usize..20_000).prop_map(|(at, depth)| Mutation::Nest { at, depth }),
    ]
}

fn at(len: usize, share: f64) -> usize {
    ((len as f64 * share) as usize).min(len)
}

fn apply(bytes: &[u8], m: &Mutation, text: bool) -> Vec<u8> {
    let mut out = bytes.to_vec();
    let n = out.len();
    match m {
        Mutation::Truncate(share) => out.truncate(at(n, *share)),
        Mutation::Bytes(edits) => {
            for &(share, byte) in edits {
                if n > 0 {
                    out[at(n - 1, share)] = byte;
                }
            }
        }
        Mutation::Splice { from, to, len } => {
            let (from, to) = (at(n, *from), at(n, *to));
            let len = at(n, *len).min(n - from).min(n - to);
            let piece = out[from..from + len].to_vec();
            out[to..to + len].copy_from_slice(&piece);
        }
        Mutation::Absurd { nth, which } if text => {
            let s = String::from_utf8_lossy(bytes).into_owned();
            let numbers: Vec<(usize, usize)> = regex_free_numbers(&s);
            if let Some(&(start, end)) = numbers.get(nth % numbers.len().max(1)) {
                out = format!("{}{}{}", &s[..start], ABSURD[*which], &s[end..]).into_bytes();
            }
        }
        Mutation::Absurd { nth, .. } => {
            let pos = (nth * 8 + 8).min(n.saturating_sub(8));
            if n >= 16 {
                out[pos..pos + 8].copy_from_slice(&u64::MAX.to_le_bytes());
            }
        }
        Mutation::Nest { at: share, depth } => {
            let pos = at(n, *share);
            let nest = if text {
                format!("\nx = {}1{}\n", "[".repeat(*depth), "]".repeat(*depth)).into_bytes()
            } else {
                vec![0x06; (*depth).min(4096)]
            };
            out.splice(pos..pos, nest);
        }
    }
    out
}

/// Byte ranges of the decimal numbers in `s`.
fn regex_free_numbers(s: &str) -> Vec<(usize, usize)> {
    let bytes = s.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || bytes[i] == b'.' || bytes[i] == b'e') {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// Everything a reader of a recording can be asked, on `bytes`.
fn read_everything(bytes: Vec<u8>) {
    let _ = swarmsim_record::salvage::salvage(&bytes, true);
    if let Ok(file) = RecordingFile::from_bytes("fuzzed.mcap".into(), bytes) {
        let _ = file.run_metadata();
        let _ = file.result_metadata();
        let _ = file.format_version();
        let _ = file.scenario_text();
        let _ = file.channels();
        for frame in file.frames().take(10_000) {
            if frame.is_err() {
                break;
            }
        }
        let _ = file.keyframe_at_or_before(u64::MAX);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(1500), ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenarios_give_errors_not_panics(which in any::<prop::sample::Index>(), m in mutation()) {
        let texts = shipped();
        let original = &texts[which.index(texts.len())];
        let mutated = apply(original.as_bytes(), &m, true);
        if let Ok(text) = String::from_utf8(mutated) {
            let engine = common::engine();
            // A result either way; a panic fails the case.
            let _ = engine.parse(&text, "fuzzed.toml", Overrides::default());
        }
    }

    #[test]
    fn mutated_recordings_give_errors_not_panics(m in mutation(), again in mutation()) {
        let once = apply(recording(), &m, false);
        read_everything(once.clone());
        read_everything(apply(&once, &again, false));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48).min(2000), ..ProptestConfig::default() })]

    #[test]
    fn the_binary_exits_0_or_2_on_mutated_files(which in any::<prop::sample::Index>(), m in mutation()) {
        let dir = common::temp_dir("fuzz", "cli");
        let texts = shipped();
        let scenario = dir.join("fuzzed.toml");
        std::fs::write(&scenario, apply(texts[which.index(texts.len())].as_bytes(), &m, true)).unwrap();
        let mcap = dir.join("fuzzed.mcap");
        std::fs::write(&mcap, apply(recording(), &m, false)).unwrap();
        for args in [vec!["validate", scenario.to_str().unwrap()], vec!["info", mcap.to_str().unwrap()]] {
            let out = Command::new(env!("CARGO_BIN_EXE_swarmsim")).args(&args).output().unwrap();
            let code = out.status.code();
            prop_assert!(
                code == Some(0) || code == Some(2),
                "{args:?} exited {code:?}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}
