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
    (
        "seed_case_1",
        &[
            (1, 0xc05cf848eb7eae1e),
            (100, 0x5938924e80971844),
            (500, 0x19388048c4e71cca),
        ],
        (565, 0xd5b1033ecae81d88),
    ),
    (
        "seed_case_4",
        &[
            (1, 0x88cf52d8d3049998),
            (100, 0x84f9984b8c3232c9),
            (500, 0xa6431a5669874026),
        ],
        (525, 0x39c315222a75e019),
    ),
    (
        "showcase",
        &[(1, 0x88d7ccd10fd57f97), (100, 0xdbf01eec20a8b72c)],
        (243, 0xaa35ab5ed353fa2a),
    ),
    (
        "circle_swap_20",
        &[
            (1, 0xe1658212d9211379),
            (100, 0xb7904c309777933f),
            (500, 0x717bab1ab3315ff7),
        ],
        (957, 0x52cad83896959769),
    ),
    (
        "u_trap",
        &[
            (1, 0xaa4faeeb670fd75f),
            (100, 0x859bdff4bcf9385b),
            (500, 0x82bd0fe1ee84c747),
        ],
        (812, 0x26512a5f3d20911c),
    ),
    (
        "sonar_room",
        &[
            (1, 0x58e5a606332ccc7c),
            (100, 0x6fdead776c585f8e),
            (500, 0x8f8e9a39647aafbf),
        ],
        (572, 0xa5a7fee9b32b3a43),
    ),
    (
        "sonar_platoon_copy",
        &[
            (1, 0x2a08ce34b8a5e2fc),
            (100, 0x4b11c8386f995178),
            (500, 0xa95afcf9aaa45a5a),
        ],
        (2400, 0xbc353280de99566b),
    ),
    (
        "sonar_platoon_rigid",
        &[
            (1, 0x08fad37beae82718),
            (100, 0x4046ac0303a220e3),
            (500, 0xa748f93b1b9f0086),
        ],
        (1854, 0xe75910e06c29e2c7),
    ),
    (
        "grits_60",
        &[
            (1, 0xd88b368c07ce120c),
            (100, 0x6b627a215544faaa),
            (500, 0x166d4678e45e2f06),
        ],
        (3000, 0xa078dc25a562f2b4),
    ),
    (
        "coverage_obstacles",
        &[
            (1, 0x9f942893927ed12d),
            (100, 0xf7c770612389978b),
            (500, 0xc983cabbc8fe6410),
        ],
        (2000, 0x201767b54901409f),
    ),
    (
        "convergence_50",
        &[
            (1, 0xa3251d2b68e4310e),
            (100, 0xecaa5a94077dbd52),
            (500, 0x301f592158834d58),
        ],
        (1600, 0xe3817549851d8f6c),
    ),
    (
        "platoon_figure_eight",
        &[
            (1, 0xf10668f7cd84f89e),
            (100, 0xf445b7b122911de5),
            (500, 0xfda330cb900ee524),
        ],
        (2400, 0xad7691a77f734773),
    ),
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
        // go_to_goal is in no shipped scene; external robots stand still until
        // driven from outside (engine/envs's and python/tests' tests drive them).
        .filter(|name| !covered.contains(*name) && !["go_to_goal", "external"].contains(name))
        .collect();
    assert!(missing.is_empty(), "behaviours with no pinned scene: {missing:?}");
}
