//! The swarm behaviours of report 001 (III.A-D) on their shipped scenarios:
//! coverage, convergence, GRITS formation and the figure-eight platoon.

mod common;

use std::collections::BTreeMap;

use swarmsim_core::events::{EventKind, StepEvents};
use swarmsim_core::scenario::{Overrides, Scenario};
use swarmsim_core::sim::{SimOptions, Simulation, SpawnOrder};
use swarmsim_core::swarm_metrics::SwarmMetrics;

/// Every step's swarm metrics and the run's events, and the final summaries.
struct Run {
    metrics: Vec<BTreeMap<String, f64>>,
    events: Vec<(u64, EventKind)>,
    sim: Simulation,
}

impl Run {
    fn metric(&self, name: &str) -> Vec<f64> {
        self.metrics
            .iter()
            .map(|m| m.get(name).copied().unwrap_or(f64::NAN))
            .collect()
    }

    fn collisions(&mut self) -> u32 {
        self.sim.summaries().iter().map(|r| r.measures.collisions).sum()
    }
}

fn shipped(name: &str) -> Scenario {
    let path = swarmsim_runner::catalogue::resolve(name).unwrap();
    common::engine().load(&path, Overrides::default()).unwrap()
}

fn run(scenario: &Scenario, options: SimOptions) -> Run {
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, scenario, options).unwrap();
    let mut metrics = Vec::new();
    let mut events = Vec::new();
    while !sim.is_finished() {
        sim.step();
        metrics.push(sim.world().resource::<SwarmMetrics>().0.clone());
        let step = sim.step_count();
        events.extend(
            sim.world()
                .resource::<StepEvents>()
                .0
                .iter()
                .map(|e| (step, e.kind.clone())),
        );
    }
    Run { metrics, events, sim }
}

#[test]
fn coverage_rises_from_the_cluster_to_90_percent_of_the_best_with_no_overlap() {
    for name in ["coverage_empty", "coverage_obstacles"] {
        let mut r = run(&shipped(name), SimOptions::default());
        let covered = r.metric("covered_fraction");
        let best = r.metric("covered_fraction_best");
        let (first, last) = (covered[0], *covered.last().unwrap());
        println!("{name}: covered {first:.3} -> {last:.3} (best possible {:.3})", best[0]);
        assert!(first < 0.5 * best[0], "{name}: the start is not clustered ({first})");
        assert!(
            last >= 0.9 * *best.last().unwrap(),
            "{name}: {last} < 0.9 x {}",
            best[0]
        );
        assert_eq!(r.collisions(), 0, "{name}: robots touched");
        let spread = r.metric("nearest_neighbour_std");
        assert!(spread.iter().all(|s| s.is_finite()));
    }
}

#[test]
fn convergence_gathers_50_robots_within_2_diameters_of_their_neighbours_with_no_overlap() {
    let scenario = shipped("convergence_50");
    let diameter = 2.0 * scenario.robots[0].footprint.circumradius();
    let mut r = run(&scenario, SimOptions::default());
    let nn = r.metric("nearest_neighbour_mean");
    let largest = r.metric("max_distance_to_centre");
    let (nn_end, largest_end) = (*nn.last().unwrap(), *largest.last().unwrap());
    println!(
        "convergence: mean nearest neighbour {:.3} -> {nn_end:.3} m, largest distance to centroid {:.2} -> {largest_end:.2} m",
        nn[0], largest[0]
    );
    assert!(
        nn_end < 2.0 * diameter,
        "nearest-neighbour spread {nn_end} >= 2 diameters"
    );
    // 50 discs packed with their separation fill a disc of radius ~1.3 m: the swarm is that tight.
    assert!(
        largest_end < 2.0 && largest_end < largest[0] / 5.0,
        "largest distance {largest_end}"
    );
    assert_eq!(r.collisions(), 0);
}

#[test]
fn grits_forms_every_letter_within_its_time_budget() {
    let scenario = shipped("grits_60");
    let mut r = run(&scenario, SimOptions::default());
    let formed: Vec<(u64, String)> = r
        .events
        .iter()
        .filter_map(|(step, kind)| match kind {
            EventKind::Note(text) if text.contains("formed") => Some((*step, text.clone())),
            _ => None,
        })
        .collect();
    for (k, letter) in "GRITS".chars().enumerate() {
        // Shape k is up from 30 k s (steps 600 k + 1 ..): it must form before the next one starts.
        let window = (600 * k as u64 + 1)..=(600 * (k as u64 + 1));
        let hit = formed
            .iter()
            .find(|(step, text)| window.contains(step) && text.contains(&format!("'{letter}'")));
        assert!(hit.is_some(), "letter {letter} did not form in its 30 s: {formed:?}");
    }
    assert_eq!(r.collisions(), 0);
}

#[test]
fn a_blocked_robot_is_reassigned_and_the_shape_still_forms() {
    // Robot `a` is nearest the target, but a wall lies between them; the spare
    // robot `c` must take the target over once `a` is found blocked.
    let text = r#"
dt = 0.05
max_steps = 1200
collision_response = "block"

[arena]
min = [0.0, 0.0]
max = [12.0, 8.0]

[defaults]
preset = "disc"
radius = 0.15
v_max = 0.6
reverse = true
behaviour = { type = "formation", points = [[6.0, 6.0], [2.0, 1.0]], block_after = 3.0, shape_time = 1000.0 }

[[robots]]
name = "a"
start = [6.0, 3.0]

[[robots]]
name = "b"
start = [2.0, 2.0]

[[robots]]
name = "c"
start = [10.0, 6.5]

[[obstacles]]
type = "rect"
min = [3.0, 4.0]
max = [9.0, 4.5]
"#;
    let r = run(&common::parse(text), SimOptions::default());
    let switched = r
        .events
        .iter()
        .any(|(_, k)| matches!(k, EventKind::ModeSwitch { to, .. } if to.contains("blocked")));
    let formed = r
        .events
        .iter()
        .any(|(_, k)| matches!(k, EventKind::Note(t) if t.contains("formed")));
    assert!(switched, "no reassignment: {:?}", r.events);
    assert!(formed, "the shape never formed: {:?}", r.events);
    assert!(r.metric("formation_reassignments").last().copied().unwrap() >= 1.0);
}

#[test]
fn platoon_holds_its_slots_within_10_cm_rms_on_the_straights() {
    let mut r = run(&shipped("platoon_figure_eight"), SimOptions::default());
    let rms = r.metric("platoon_slot_error_rms");
    let turn = r.metric("platoon_leader_turn_rate");
    // After the first 20 s (forming up), straights are where the leader barely turns.
    let straight: Vec<f64> = rms
        .iter()
        .zip(&turn)
        .skip(400)
        .filter(|(_, w)| **w < 0.02)
        .map(|(e, _)| *e)
        .collect();
    let curves: Vec<f64> = rms
        .iter()
        .zip(&turn)
        .skip(400)
        .filter(|(_, w)| **w >= 0.02)
        .map(|(e, _)| *e)
        .collect();
    let rms_of = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt();
    println!(
        "platoon: slot RMS {:.4} m on straights ({} steps), {:.4} m in turns ({} steps)",
        rms_of(&straight),
        straight.len(),
        rms_of(&curves),
        curves.len()
    );
    assert!(
        straight.len() > 200 && curves.len() > 200,
        "the route has both straights and turns"
    );
    assert!(
        straight.iter().all(|e| *e < 0.1),
        "worst straight error {}",
        straight.iter().fold(0.0_f64, |a, b| a.max(*b))
    );
    assert_eq!(r.collisions(), 0);
}

#[test]
fn swarm_behaviours_repeat_on_any_thread_count_and_spawn_order() {
    // 3000 coverage robots take the parallel path; formation and platoon depend on id order only.
    let crowd = common::crowd(3000, 40).replace("{ type = \"go_to_goal\" }", "{ type = \"coverage\" }");
    for scenario in [
        common::parse(&crowd),
        shipped("grits_60"),
        shipped("platoon_figure_eight"),
    ] {
        let mut short = scenario.clone();
        short.max_steps = short.max_steps.min(300);
        let base = common::step_hashes(&short, SimOptions::default());
        for options in [
            SimOptions::with_threads(4),
            SimOptions {
                threads: 2,
                spawn_order: SpawnOrder::Shuffled(5),
            },
        ] {
            let other = common::step_hashes(&short, options);
            assert_eq!(
                common::first_difference(&base, &other),
                None,
                "{}: {options:?} differs",
                short.name
            );
        }
    }
}
