//! The sonar behaviours on their shipped scenes: the threshold switch in the
//! room and the doorway, the master-slave platoon in both modes, and the
//! readings' place in the MCAP.

mod common;

use swarmsim_core::events::{EventKind, StepEvents};
use swarmsim_core::scenario::{Overrides, Scenario};
use swarmsim_core::sim::{RobotSummary, SimOptions, Simulation};
use swarmsim_core::swarm_metrics::SwarmMetrics;
use swarmsim_record::RecordConfig;
use swarmsim_record::reader::RecordingFile;

fn shipped(name: &str) -> Scenario {
    let path = swarmsim_runner::catalogue::resolve(name).unwrap();
    common::engine().load(&path, Overrides::default()).unwrap()
}

/// Runs to the end; returns the summaries, the mode switches and the last swarm metrics.
fn run(scenario: &Scenario) -> (Vec<RobotSummary>, usize, SwarmMetrics) {
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, scenario, SimOptions::default()).unwrap();
    let mut switches = 0;
    let mut metrics = SwarmMetrics::default();
    while !sim.is_finished() {
        sim.step();
        switches += sim
            .world()
            .resource::<StepEvents>()
            .0
            .iter()
            .filter(|e| matches!(e.kind, EventKind::ModeSwitch { .. }))
            .count();
        let m = sim.world().resource::<SwarmMetrics>();
        if !m.0.is_empty() {
            metrics = m.clone();
        }
    }
    (sim.summaries(), switches, metrics)
}

#[test]
fn the_threshold_robot_crosses_the_room_and_the_doorway_without_a_collision() {
    for name in ["sonar_room", "sonar_doorway"] {
        let (rows, switches, _) = run(&shipped(name));
        let m = &rows[0].measures;
        println!(
            "{name}: reached {} in {:?} steps, path {:.2} m, {switches} switches",
            m.reached, m.steps_to_goal, m.path_length
        );
        assert!(m.reached, "{name}: goal not reached");
        assert_eq!(m.collisions, 0, "{name}");
        assert!(switches >= 2, "{name}: it never had to avoid");
    }
}

#[test]
fn braitenberg_is_a_drop_in_avoider_on_the_same_room() {
    let mut scenario = shipped("sonar_room");
    scenario.robots[0]
        .behaviour_params
        .insert("avoider".into(), toml::Value::String("braitenberg".into()));
    let (rows, _, _) = run(&scenario);
    let m = &rows[0].measures;
    println!(
        "sonar_room with braitenberg: reached {}, path {:.2} m",
        m.reached, m.path_length
    );
    assert!(m.reached && m.collisions == 0);
}

#[test]
fn the_rigid_platoon_holds_its_slots_within_20_cm_rms_and_reaches_the_goal() {
    let (rows, switches, metrics) = run(&shipped("sonar_platoon_rigid"));
    let rms = metrics.get("sonar_platoon_slot_error_rms_run").unwrap();
    println!("rigid platoon: run RMS slot error {rms:.3} m, {switches} master switches");
    assert!(rows[0].measures.reached, "the master did not reach the goal");
    assert!(rms < 0.2, "rigid RMS slot error {rms}");
    assert_eq!(rows.iter().map(|r| r.measures.collisions).sum::<u32>(), 0);
}

#[test]
fn the_copy_platoon_drifts_and_its_error_is_measured() {
    // The report's mode: the formation holds only while driving straight. Not
    // a pass mark: the figure is printed for the note, and must be far worse
    // than the rigid mode's.
    let (rows, _, metrics) = run(&shipped("sonar_platoon_copy"));
    let rms = metrics.get("sonar_platoon_slot_error_rms_run").unwrap();
    let collisions: u32 = rows.iter().map(|r| r.measures.collisions).sum();
    println!(
        "copy platoon: run RMS slot error {rms:.3} m, master reached {}, {collisions} collisions",
        rows[0].measures.reached
    );
    assert!(
        rms > 0.3,
        "copying (v, omega) through turns should break the formation ({rms})"
    );
}

#[test]
fn every_robot_s_readings_are_in_the_mcap_at_every_update_step() {
    let scenario = shipped("sonar_platoon_rigid");
    let dir = std::env::temp_dir().join(format!("swarmsim-sonar-mcap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let engine = common::engine();
    let config = RecordConfig {
        mcap: Some(dir.join("run.mcap")),
        rerun: None,
        keyframe_every: 100,
        resumed_from: None,
    };
    let mut short = scenario.clone();
    short.max_steps = 60;
    let report = swarmsim_runner::run::drive(
        &mut Simulation::new(&engine, &short, SimOptions::default()).unwrap(),
        &config,
        true,
    )
    .unwrap();
    let file = RecordingFile::open(report.files.mcap.as_ref().unwrap()).unwrap();
    let frames: Vec<_> = file.frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 60);
    for frame in &frames {
        let r = &frame.robots;
        assert_eq!(r.sonar_counts, vec![16; 5], "step {}", frame.step);
        assert_eq!(r.sonar_ranges.len(), 80);
        assert!(r.sonar_ranges.iter().all(|v| (0.1..=5.0).contains(v)));
    }
    // Readings change as the platoon moves: they are live, not a constant.
    assert_ne!(frames[0].robots.sonar_ranges, frames[59].robots.sonar_ranges);
    let _ = std::fs::remove_dir_all(&dir);
}
