//! Golden state hashes: the state hash of shipped scenes at fixed steps,
//! pinned here. A change that alters any simulated result fails this test; the
//! commit that updates a value must say why the result changed. The values
//! were produced by `swarmsim run <scene> --steps <K>` (and a full run for the
//! last step), which prints the final state hash.

use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::{SimOptions, Simulation};

/// (scene, [(step, hash)] at checkpoints, (last step, hash at it)).
type Golden = (&'static str, &'static [(u64, u64)], (u64, u64));

const GOLDEN: &[Golden] = &[
    // GOLDEN-TABLE
];

/// The hash at every checkpoint of a full run of `name`, and the last step's.
fn run(name: &str, checkpoints: &[(u64, u64)]) -> (Vec<(u64, u64)>, (u64, u64)) {
    let engine = swarmsim_runner::engine();
    let path = swarmsim_runner::catalogue::resolve(name).expect("shipped scene");
    let scenario = engine.load(&path, Overrides::default()).expect("shipped scene loads");
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).expect("simulation starts");
    let mut seen = Vec::new();
    while !sim.is_finished() {
        sim.step();
        if checkpoints.iter().any(|&(step, _)| step == sim.step_count()) {
            seen.push((sim.step_count(), sim.state_hash()));
        }
    }
    (seen, (sim.step_count(), sim.state_hash()))
}

#[test]
fn shipped_scenes_reach_their_pinned_hashes() {
    assert!(GOLDEN.len() >= 8, "the table pins at least eight scenes");
    let mut wrong = Vec::new();
    for &(name, checkpoints, last) in GOLDEN {
        let (seen, end) = run(name, checkpoints);
        for (&(step, want), &(_, got)) in checkpoints.iter().zip(&seen) {
            if want != got {
                wrong.push(format!("{name} step {step}: pinned {want:016x}, got {got:016x}"));
            }
        }
        if seen.len() != checkpoints.len() {
            wrong.push(format!("{name}: ended at step {} before a checkpoint", end.0));
        }
        if end != last {
            wrong.push(format!(
                "{name}: pinned last step {} hash {:016x}, got step {} hash {:016x}",
                last.0, last.1, end.0, end.1
            ));
        }
    }
    assert!(wrong.is_empty(), "results changed:\n{}", wrong.join("\n"));
}

#[test]
fn every_behaviour_is_pinned() {
    // Each behaviour's scenes are in the table, so changing any one behaviour's
    // code or constants moves a pinned hash.
    let engine = swarmsim_runner::engine();
    let mut covered = std::collections::BTreeSet::new();
    for &(name, _, _) in GOLDEN {
        let path = swarmsim_runner::catalogue::resolve(name).unwrap();
        for robot in engine.load(&path, Overrides::default()).unwrap().robots {
            covered.insert(robot.behaviour);
        }
    }
    let missing: Vec<&str> = engine
        .registry()
        .names()
        .map(|(name, _)| name)
        .filter(|name| !covered.contains(*name) && *name != "go_to_goal")
        .collect();
    assert!(missing.is_empty(), "behaviours with no pinned scene: {missing:?}");
}
