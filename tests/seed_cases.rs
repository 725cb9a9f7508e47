//! The F2 acceptance cases from report 000 (../shared/SPEC.md, "Seed cases")
//! and the multi-robot F2 scenes, run from the shipped scenario files.

mod common;

use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::{RobotSummary, SimOptions, Simulation};

fn run_shipped(name: &str) -> Vec<RobotSummary> {
    let engine = common::engine();
    let path = swarmsim_runner::catalogue::resolve(name).expect("shipped scenario");
    let scenario = engine
        .load(&path, Overrides::default())
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
    while !sim.is_finished() {
        sim.step();
    }
    sim.summaries()
}

fn assert_all_arrive_cleanly(name: &str, max_ratio: Option<f64>) {
    let rows = run_shipped(name);
    assert!(!rows.is_empty());
    for r in &rows {
        let m = &r.measures;
        assert!(
            m.reached,
            "{name}: {} did not reach its goal ({:.2} m short)",
            r.name, m.distance_to_goal
        );
        assert_eq!(m.collisions, 0, "{name}: {} collided", r.name);
        if let Some(max) = max_ratio {
            assert!(
                m.path_ratio() <= max,
                "{name}: {} path ratio {:.3} > {max}",
                r.name,
                m.path_ratio()
            );
        }
    }
}

#[test]
fn seed_cases_reach_their_goals_without_collision_and_nearly_straight() {
    for case in [
        "seed_case_1",
        "seed_case_2",
        "seed_case_2_figure",
        "seed_case_3",
        "seed_case_3_figure",
    ] {
        assert_all_arrive_cleanly(case, Some(1.15));
    }
}

#[test]
fn seed_case_4_both_robots_arrive() {
    let rows = run_shipped("seed_case_4");
    assert_eq!(rows.len(), 2);
    assert_all_arrive_cleanly("seed_case_4", Some(1.15));
}

#[test]
fn twenty_robot_circle_swap_arrives_without_collision() {
    let rows = run_shipped("circle_swap_20");
    assert_eq!(rows.len(), 20);
    assert_all_arrive_cleanly("circle_swap_20", None);
}

#[test]
fn head_on_swap_and_showcase_arrive() {
    assert_all_arrive_cleanly("head_on_swap", None);
    assert_all_arrive_cleanly("showcase", None);
}

#[test]
fn every_shipped_scenario_validates() {
    let engine = common::engine();
    let files = swarmsim_runner::catalogue::shipped();
    assert!(files.len() >= 9);
    for path in files {
        engine
            .load(&path, Overrides::default())
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}

fn run_text(text: &str) -> Vec<RobotSummary> {
    let engine = common::engine();
    let scenario = common::parse(text);
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
    while !sim.is_finished() {
        sim.step();
    }
    sim.summaries()
}

#[test]
fn u_trap_stalls_the_plain_field_and_the_escape_gets_out() {
    let path = swarmsim_runner::catalogue::resolve("u_trap").unwrap();
    let text = std::fs::read_to_string(path).unwrap();
    let plain = run_text(&text.replace("escape = true", "escape = false"));
    let m = &plain[0].measures;
    assert!(!m.reached, "the plain potential field should stall in the U");
    // Stalled at the U's back wall (x = 6, goal at x = 10): about 4.5 m short.
    assert!(m.distance_to_goal > 4.0 && m.distance_to_goal < 5.0, "{m:?}");
    let escaped = run_text(&text);
    assert!(
        escaped[0].measures.reached,
        "the escape should get out: {:?}",
        escaped[0].measures
    );
    assert_eq!(escaped[0].measures.collisions, 0);
}

#[test]
fn in_the_head_on_swap_the_lower_priority_robot_gives_way_more() {
    use swarmsim_core::components::{Pose, RobotId};
    let engine = common::engine();
    let path = swarmsim_runner::catalogue::resolve("head_on_swap").unwrap();
    let scenario = engine.load(&path, Overrides::default()).unwrap();
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
    let starts: Vec<f64> = scenario.robots.iter().map(|r| r.start.position.y).collect();
    let mut deviation = [0.0f64; 2];
    while !sim.is_finished() {
        sim.step();
        let mut q = sim.world_mut().query::<(&RobotId, &Pose)>();
        for (id, pose) in q.iter(sim.world()) {
            let i = id.0 as usize;
            deviation[i] = deviation[i].max((pose.position.y - starts[i]).abs());
        }
    }
    eprintln!("head-on lateral deviations (priority 2, priority 1): {deviation:?}");
    // Robot 0 has priority 2, robot 1 priority 1.
    assert!(deviation[1] > 1.1 * deviation[0], "deviations {deviation:?}");
    assert!(
        deviation[1] > 0.2,
        "the yielding robot should step aside: {deviation:?}"
    );
}

#[test]
fn the_seed_table_shows_the_shipped_tuned_parameters_own_run() {
    // The tuned parameters are read here from their file and set by hand in
    // the case's text, independently of the runner's reading of them.
    let file = swarmsim_runner::catalogue::shipped_dir().join("tuned/seed_cases.toml");
    let tuned: toml::Table = std::fs::read_to_string(file).unwrap().parse().unwrap();
    for case in ["seed_case_1", "seed_case_3"] {
        let path = swarmsim_runner::catalogue::resolve(case).unwrap();
        let mut doc: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let behaviour = doc["defaults"]["behaviour"].as_table().unwrap().clone();
        let mut changed = behaviour.clone();
        for (k, v) in tuned[case].as_table().unwrap() {
            changed.insert(k.clone(), v.clone());
        }
        assert_ne!(changed, behaviour, "{case}: its tuned parameters are its defaults");
        doc["defaults"].as_table_mut().unwrap()["behaviour"] = toml::Value::Table(changed);
        let engine = common::engine();
        let scenario = engine
            .parse(&toml::to_string(&doc).unwrap(), case, Overrides::default())
            .unwrap();
        let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
        while !sim.is_finished() {
            sim.step();
        }
        let expected = format!("{:.3}", sim.summaries()[0].measures.path_length);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmsim"))
            .args(["run", case, "--compare-seed-table", "--rerun", "off", "--no-mcap", "-q"])
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let stdout = String::from_utf8_lossy(&out.stdout);
        let row = stdout
            .lines()
            .find(|l| l.contains("distance with PSO-tuned F2"))
            .unwrap_or_else(|| panic!("{case}: no tuned row in\n{stdout}"));
        assert_eq!(row.split_whitespace().last(), Some(expected.as_str()), "{case}: {row}");
    }
}
