//! Laying out the shipped plans: the run counts, distinct parameter sets and
//! unique run ids the plans promise, the same on every layout; and a run's
//! final hash equal to the one `Simulation` gives for the parameterised scenario.

use std::collections::HashSet;
use std::path::Path;

use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_sweep::Sweep;
use swarmsim_sweep::execute::execute;

fn plan(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/plans")
        .join(name)
}

#[test]
fn the_benchmark_plan_is_200_runs_of_20_latin_hypercube_sets() {
    let sweep = Sweep::prepare(&plan("seed_case_1_200.toml"), Some(Path::new("unused")), None).unwrap();
    assert_eq!(sweep.runs.len(), 200);
    assert_eq!(sweep.repeated, 0);
    let sets: HashSet<String> = sweep
        .runs
        .iter()
        .map(|r| serde_json::to_string(&r.params).unwrap())
        .collect();
    assert_eq!(sets.len(), 20);
    let ids: HashSet<&str> = sweep.runs.iter().map(|r| r.run_id.as_str()).collect();
    assert_eq!(ids.len(), 200);
    // Every q lies in its stratum of [0.5, 6.0] exactly once.
    let mut strata: Vec<usize> = sweep
        .runs
        .iter()
        .step_by(10)
        .map(|r| {
            let q = r
                .params
                .iter()
                .find(|p| p.path == "defaults.behaviour.q")
                .unwrap()
                .value
                .as_f64()
                .unwrap();
            ((q - 0.5) / 5.5 * 20.0) as usize
        })
        .collect();
    strata.sort();
    assert_eq!(strata, (0..20).collect::<Vec<_>>());
    let again = Sweep::prepare(&plan("seed_case_1_200.toml"), Some(Path::new("unused")), None).unwrap();
    assert_eq!(again.runs, sweep.runs, "a plan lays out the same runs every time");
}

#[test]
fn a_row_holds_the_hash_the_parameterised_scenario_reaches() {
    let sweep = Sweep::prepare(&plan("convergence_gain.toml"), Some(Path::new("unused")), None).unwrap();
    let spec = &sweep.runs[17];
    let row = execute(spec, Path::new("unused"));
    assert!(row.error.is_none(), "{:?}", row.error);
    // The shipped scenario with the row's parameters set, built independently of the sweep.
    let engine = swarmsim_runner::engine();
    let path = swarmsim_runner::catalogue::resolve("convergence_50").unwrap();
    let text = std::fs::read_to_string(path).unwrap();
    let params: Vec<(String, toml::Value)> = spec
        .params
        .iter()
        .map(|p| (p.path.clone(), toml::Value::Float(p.value.as_f64().unwrap())))
        .collect();
    let overrides = Overrides {
        seed: Some(spec.seed),
        max_steps: None,
    };
    let scenario = engine
        .parse_with_parameters(&text, "convergence_50.toml", overrides, &params)
        .unwrap();
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
    while !sim.is_finished() {
        sim.step();
    }
    assert_eq!(row.final_hash, format!("{:016x}", sim.state_hash()));
    assert_eq!(row.steps, sim.step_count());
    assert_eq!(row.seed, 2);
}

#[test]
fn a_draw_that_repeats_a_parameter_set_lays_its_runs_out_once() {
    let dir = std::env::temp_dir().join(format!("swarmsim-repeat-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("draw.toml");
    std::fs::write(
        &path,
        "name = \"draw\"\nscenarios = [\"seed_case_1\"]\nseeds = 2\n[design]\nkind = \"random\"\nsamples = 10\n[axes]\n\"defaults.behaviour.q\" = [1.0, 2.0]\n",
    )
    .unwrap();
    let sweep = Sweep::prepare(&path, Some(&dir), None).unwrap();
    assert_eq!(sweep.runs.len(), 4, "two values x two seeds");
    assert_eq!(sweep.repeated, 16);
    let indexes: Vec<usize> = sweep.runs.iter().map(|r| r.index).collect();
    assert_eq!(indexes, vec![0, 1, 2, 3]);
    std::fs::remove_dir_all(&dir).unwrap();
}
