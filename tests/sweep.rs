//! `swarmsim sweep` through the real binary: the shipped plan runs, writes
//! its tables and a plot, and does no work the second time; shards merge
//! into the unsharded table run for run; a killed sweep resumes without
//! losing or repeating rows; a failing run is a row; bad plans exit 2 with a
//! located message and no rows.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn swarmsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary starts")
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn plan_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, body).unwrap();
    path
}

/// The journal's rows as JSON, without wall time and host (where and when a run ran).
fn identities(journal: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(journal)
        .unwrap()
        .lines()
        .map(|line| {
            let mut row: serde_json::Value = serde_json::from_str(line).unwrap();
            let map = row.as_object_mut().unwrap();
            map.remove("wall_time_s");
            map.remove("host");
            row
        })
        .collect()
}

/// The CSV's lines without the wall-time and host columns.
fn csv_without_timing(path: &Path) -> Vec<String> {
    let content = std::fs::read_to_string(path).unwrap();
    let mut lines = content.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let drop: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| **h == "wall_time_s" || **h == "host")
        .map(|(i, _)| i)
        .collect();
    std::iter::once(content.lines().next().unwrap())
        .chain(lines)
        .map(|line| {
            line.split(',')
                .enumerate()
                .filter(|(i, _)| !drop.contains(i))
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

const SMALL: &str = r#"name = "small"
scenarios = ["seed_case_1"]
seeds = [1, 2]
recordings = { first = 1 }

[set]
max_steps = 300

[axes]
"defaults.behaviour.q" = [1.0, 3.0, 5.0]
"defaults.behaviour.rho0" = { min = 0.2, max = 0.6, steps = 2 }
"#;

#[test]
fn the_shipped_plan_runs_writes_a_table_and_a_plot_and_then_does_no_work() {
    let dir = common::temp_dir("sweep", "shipped");
    let plan = repo().join("scenarios/plans/convergence_gain.toml");
    let out = dir.join("convergence_gain");
    let (plan, out) = (plan.to_str().unwrap(), out.to_str().unwrap());
    let first = swarmsim(&["sweep", plan, "--out", out, "--threads", "2"]);
    assert!(first.status.success(), "{}", text(&first));
    assert!(text(&first).contains("40 runs: 40 ran"), "{}", text(&first));
    let journal = dir.join("convergence_gain/convergence_gain.jsonl");
    let rows = identities(&journal);
    assert_eq!(rows.len(), 40);
    // Plan order: the gain slowest, then the separation, then the seed.
    assert_eq!(rows[0]["params"][0]["value"], 0.005);
    assert_eq!(rows[1]["seed"], 2);
    assert_eq!(rows[4]["params"][1]["value"], 0.2);
    assert_eq!(rows[8]["params"][0]["value"], 0.01);
    for row in &rows {
        assert!(row["error"].is_null(), "{row}");
        assert!(row["recording"].is_null(), "{row}");
        assert_eq!(row["final_hash"].as_str().unwrap().len(), 16);
        assert_eq!(row["run_id"].as_str().unwrap().len(), 32);
    }
    // Each seed scatters the robots anew: the seeds of one cell end apart.
    assert_ne!(rows[0]["final_hash"], rows[1]["final_hash"]);
    let csv = std::fs::read_to_string(dir.join("convergence_gain/convergence_gain.csv")).unwrap();
    assert_eq!(csv.lines().count(), 41);
    assert!(csv.starts_with(
        "run_id,scenario,scenario_hash,seed,param.defaults.behaviour.gain,param.defaults.behaviour.separation,\
         engine_version,format_version,steps,final_hash,collisions,sim_time,metric."
    ));
    let parquet = std::fs::read(dir.join("convergence_gain/convergence_gain.parquet")).unwrap();
    assert!(parquet.starts_with(b"PAR1") && parquet.ends_with(b"PAR1"));

    let plot = swarmsim(&[
        "sweep",
        "plot",
        dir.join("convergence_gain/convergence_gain.parquet").to_str().unwrap(),
        "--measure",
        "metric.max_distance_to_centre",
        "--by",
        "defaults.behaviour.separation",
    ]);
    assert!(plot.status.success(), "{}", text(&plot));
    let png =
        dir.join("convergence_gain/convergence_gain_metric.max_distance_to_centre_vs_defaults_behaviour_gain_by_defaults_behaviour_separation.png");
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));

    let before = std::fs::read(&journal).unwrap();
    let second = swarmsim(&["sweep", plan, "--out", out]);
    assert!(second.status.success(), "{}", text(&second));
    assert!(text(&second).contains("40 runs: 0 ran"), "{}", text(&second));
    assert_eq!(std::fs::read(&journal).unwrap(), before, "a second run changes no row");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn three_shards_merged_equal_the_unsharded_table_run_for_run() {
    let dir = common::temp_dir("sweep", "shards");
    let plan = plan_file(&dir, "small", SMALL);
    let plan = plan.to_str().unwrap();
    let whole = dir.join("whole");
    let sharded = dir.join("sharded");
    let run = swarmsim(&["sweep", plan, "--out", whole.to_str().unwrap(), "--threads", "2"]);
    assert!(run.status.success(), "{}", text(&run));
    for shard in ["1/3", "2/3", "3/3"] {
        let run = swarmsim(&["sweep", plan, "--out", sharded.to_str().unwrap(), "--shard", shard]);
        assert!(run.status.success(), "{}", text(&run));
        assert!(text(&run).contains("this shard's 4 of 12"), "{}", text(&run));
    }
    let merge = swarmsim(&["sweep", "merge", plan, "--out", sharded.to_str().unwrap()]);
    assert!(merge.status.success(), "{}", text(&merge));
    assert!(
        text(&merge).contains("merged 3 shard tables: 12 of 12 runs"),
        "{}",
        text(&merge)
    );
    assert_eq!(
        identities(&whole.join("small.jsonl")),
        identities(&sharded.join("small.jsonl"))
    );
    assert_eq!(
        csv_without_timing(&whole.join("small.csv")),
        csv_without_timing(&sharded.join("small.csv"))
    );

    // A shard lost, and a shard's table given twice: both are reported, exit 1.
    let incomplete = swarmsim(&[
        "sweep",
        "merge",
        plan,
        sharded.join("small.shard-1-of-3.jsonl").to_str().unwrap(),
        sharded.join("small.shard-1-of-3.csv").to_str().unwrap(),
        sharded.join("small.shard-2-of-3.parquet").to_str().unwrap(),
        "--out",
        sharded.to_str().unwrap(),
    ]);
    assert_eq!(incomplete.status.code(), Some(1), "{}", text(&incomplete));
    let said = text(&incomplete);
    assert!(said.contains("4 runs missing"), "{said}");
    assert!(said.contains("4 runs present twice"), "{said}");
    assert!(!said.contains("different outcomes"), "{said}");
    // ... and leaves the complete table from the first merge as it was.
    assert_eq!(
        identities(&whole.join("small.jsonl")),
        identities(&sharded.join("small.jsonl"))
    );
    // A shard past the plan's runs holds none, and says so.
    let empty = swarmsim(&["sweep", plan, "--out", sharded.to_str().unwrap(), "--shard", "13/13"]);
    assert!(empty.status.success(), "{}", text(&empty));
    assert!(text(&empty).contains("0 ran"), "{}", text(&empty));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_killed_sweep_resumes_without_losing_or_repeating_a_row() {
    let dir = common::temp_dir("sweep", "killed");
    let plan = plan_file(
        &dir,
        "long",
        &SMALL
            .replace("name = \"small\"", "name = \"long\"")
            .replace("max_steps = 300", "max_steps = 3000\nend_when = \"max_steps\"")
            .replace("seeds = [1, 2]", "seeds = 20"),
    );
    let out = dir.join("out");
    let args = [
        "sweep",
        plan.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let journal = out.join("long.jsonl");
    let started = std::time::Instant::now();
    // Kill once some rows are in, bounded in time whatever happens.
    while started.elapsed() < std::time::Duration::from_secs(60) {
        let rows = std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count());
        if rows >= 5 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    let _ = child.wait();
    let partial = std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count());
    assert!((5..120).contains(&partial), "killed with {partial} of 120 rows");
    let resumed = swarmsim(&args);
    assert!(resumed.status.success(), "{}", text(&resumed));
    assert!(
        text(&resumed).contains(&format!("{} ran", 120 - partial)),
        "{}",
        text(&resumed)
    );
    let uninterrupted = dir.join("uninterrupted");
    let whole = swarmsim(&[
        "sweep",
        plan.to_str().unwrap(),
        "--out",
        uninterrupted.to_str().unwrap(),
    ]);
    assert!(whole.status.success(), "{}", text(&whole));
    assert_eq!(identities(&journal), identities(&uninterrupted.join("long.jsonl")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_run_is_a_row_with_its_error_and_the_sweep_goes_on() {
    let dir = common::temp_dir("sweep", "failing");
    let plan = plan_file(&dir, "small", SMALL);
    let out = dir.join("out");
    // The recordings folder is a file: runs that keep a recording fail, the others do not.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("recordings"), b"not a folder").unwrap();
    let args = ["sweep", plan.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let run = swarmsim(&args);
    assert_eq!(run.status.code(), Some(1), "{}", text(&run));
    assert!(text(&run).contains("6 runs failed"), "{}", text(&run));
    let rows = identities(&out.join("small.jsonl"));
    assert_eq!(rows.len(), 12);
    for row in &rows {
        let failed = row["seed"] == 1;
        assert_eq!(row["error"].is_string(), failed, "{row}");
        assert_eq!(row["final_hash"].as_str().unwrap().is_empty(), failed, "{row}");
    }
    // Once the folder can be made, --retry-errors runs exactly the failed ones.
    std::fs::remove_file(out.join("recordings")).unwrap();
    let again = swarmsim(&[&args[..], &["--retry-errors"]].concat());
    assert!(again.status.success(), "{}", text(&again));
    assert!(text(&again).contains("6 ran"), "{}", text(&again));
    let rows = identities(&out.join("small.jsonl"));
    assert_eq!(rows.len(), 12);
    assert!(rows.iter().all(|r| r["error"].is_null()));
    // The first seed of each cell kept its recording, and it replays.
    let kept: Vec<&str> = rows.iter().filter_map(|r| r["recording"].as_str()).collect();
    assert_eq!(kept.len(), 6);
    let replay = swarmsim(&["replay", out.join(kept[0]).to_str().unwrap()]);
    assert!(replay.status.success(), "{}", text(&replay));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// 1-based (line, column) of the first `needle` in `text`, found by reading the text itself.
fn position_of(text: &str, needle: &str) -> (usize, usize) {
    let offset = text.find(needle).unwrap_or_else(|| panic!("`{needle}` is in the plan"));
    let line = text[..offset].matches('\n').count() + 1;
    let column = offset - text[..offset].rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, column)
}

#[test]
fn a_bad_plan_gets_a_located_error_exit_2_and_no_rows() {
    let dir = common::temp_dir("sweep", "bad");
    let cases = [
        // An unknown path: no such field in F2's parameters.
        (
            SMALL.replace("\"defaults.behaviour.q\"", "\"defaults.behaviour.qq\""),
            "\"defaults.behaviour.qq\"",
            "qq",
        ),
        // A wrong type: q is a number.
        (
            SMALL.replace("[1.0, 3.0, 5.0]", "[1.0, \"three\"]"),
            "\"defaults.behaviour.q\"",
            "three",
        ),
        // An empty axis.
        (
            SMALL.replace("[1.0, 3.0, 5.0]", "[]"),
            "\"defaults.behaviour.q\"",
            "empty",
        ),
        // An unknown scenario.
        (
            SMALL.replace("[\"seed_case_1\"]", "[\"no_such_scene\"]"),
            "\"no_such_scene\"",
            "no_such_scene",
        ),
        // An unknown measure.
        (
            SMALL.replace("recordings =", "measures = [\"speed\"]\nrecordings ="),
            "\"speed\"",
            "unknown measure",
        ),
        // A syntax error.
        (
            SMALL.replace("seeds = [1, 2]", "seeds = [1, 2"),
            "\nrecordings",
            "array",
        ),
    ];
    for (i, (body, at, says)) in cases.iter().enumerate() {
        let plan = plan_file(&dir, &format!("bad{i}"), body);
        let out = dir.join(format!("out{i}"));
        let run = swarmsim(&["sweep", plan.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let said = text(&run);
        assert_eq!(run.status.code(), Some(2), "case {i}: {said}");
        assert!(!said.contains("panicked"), "case {i}: {said}");
        let (line, column) = position_of(body, at);
        let (line, column) = if at.starts_with('\n') {
            (line + 1, 1)
        } else {
            (line, column)
        };
        let location = format!("{}:{line}:{column}: ", plan.display());
        assert!(said.contains(&location), "case {i}: expected {location} in {said}");
        assert!(said.contains(says), "case {i}: expected `{says}` in {said}");
        assert!(!out.exists(), "case {i}: no rows, no folder");
    }
    let shard = swarmsim(&["sweep", "x.toml", "--shard", "4/3"]);
    assert_eq!(shard.status.code(), Some(2), "{}", text(&shard));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_plan_asking_for_a_measure_or_recording_its_rows_lack_runs_them_again() {
    let dir = common::temp_dir("sweep", "stale");
    let out = dir.join("out");
    let base = SMALL.replace("recordings = { first = 1 }\n", "measures = [\"collisions\"]\n");
    let plan = plan_file(&dir, "small", &base);
    let args = ["sweep", plan.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let first = swarmsim(&args);
    assert!(first.status.success(), "{}", text(&first));
    let more = base.replace(
        "measures = [\"collisions\"]",
        "measures = [\"collisions\", \"sim_time\"]",
    );
    std::fs::write(&plan, &more).unwrap();
    let again = swarmsim(&args);
    assert!(text(&again).contains("12 ran"), "{}", text(&again));
    let kept = more.replace("measures =", "recordings = { first = 1 }\nmeasures =");
    std::fs::write(&plan, kept).unwrap();
    let recorded = swarmsim(&args);
    assert!(text(&recorded).contains("6 ran"), "{}", text(&recorded));
    let rows = identities(&out.join("small.jsonl"));
    assert_eq!(rows.len(), 12);
    assert_eq!(rows.iter().filter(|r| r["recording"].is_string()).count(), 6);
    assert!(rows.iter().all(|r| r["measures"].as_array().unwrap().len() == 2));
    std::fs::remove_dir_all(&dir).unwrap();
}
