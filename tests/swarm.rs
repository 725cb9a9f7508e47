//! The swarm behaviours of report 001 (III.A-D) on their shipped scenarios:
//! coverage, convergence, GRITS formation and the figure-eight platoon.

mod common;

use std::collections::BTreeMap;

use glam::DVec2;
use swarmsim_behaviours::formation::stroke_font::text_points;
use swarmsim_core::components::{Pose, RobotId};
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
    run_watching(scenario, options, |_| {})
}

/// As [`run`], calling `watch` once before the first step and after every step.
fn run_watching(scenario: &Scenario, options: SimOptions, mut watch: impl FnMut(&mut Simulation)) -> Run {
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, scenario, options).unwrap();
    let mut metrics = Vec::new();
    let mut events = Vec::new();
    watch(&mut sim);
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
        watch(&mut sim);
    }
    Run { metrics, events, sim }
}

/// Every robot's position, in id order.
fn robot_positions(sim: &mut Simulation) -> Vec<DVec2> {
    let mut q = sim.world_mut().query::<(&RobotId, &Pose)>();
    let mut rows: Vec<(RobotId, DVec2)> = q.iter(sim.world()).map(|(id, pose)| (*id, pose.position)).collect();
    rows.sort_unstable_by_key(|r| r.0);
    rows.into_iter().map(|r| r.1).collect()
}

/// The formation table the swarm's plan comes from: the lowest-id formation
/// robot's (docs/scenarios.md, `formation`), as the scenario file gives it.
fn formation_table(scenario: &Scenario) -> &toml::Table {
    &scenario
        .robots
        .iter()
        .find(|r| r.behaviour == "formation")
        .expect("a formation robot")
        .behaviour_params
}

fn toml_number(v: &toml::Value) -> f64 {
    v.as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .unwrap_or_else(|| panic!("{v} is not a number"))
}

fn toml_point(v: &toml::Value) -> DVec2 {
    let xy = v.as_array().unwrap_or_else(|| panic!("{v} is not [x, y]"));
    assert_eq!(xy.len(), 2, "{v} is not [x, y]");
    DVec2::new(toml_number(&xy[0]), toml_number(&xy[1]))
}

/// The formation's arrival tolerance: the table's `tolerance`, else the documented 0.1 m.
fn formation_tolerance(scenario: &Scenario) -> f64 {
    formation_table(scenario).get("tolerance").map_or(0.1, toml_number)
}

/// The target points of formation shape `shape` (`points`, or one character
/// of `text`), worked out from the scenario's formation table as the docs
/// describe them, not read from the behaviour's plan: `points` offset by
/// `centre`; or the character drawn `height` tall (default 6 m) with one
/// target per formation robot (or `targets`) by the stroke font, centred on
/// `centre`. The font's glyph table is the only definition of the letters,
/// so text targets share `text_points` with the behaviour.
fn formation_targets(scenario: &Scenario, shape: &str) -> Vec<DVec2> {
    let table = formation_table(scenario);
    let centre = table.get("centre").map_or(DVec2::ZERO, toml_point);
    if let Some(points) = table.get("points") {
        assert_eq!(shape, "points", "a points formation has one shape");
        let points = points.as_array().expect("points is a list");
        return points.iter().map(|p| toml_point(p) + centre).collect();
    }
    let height = table.get("height").map_or(6.0, toml_number);
    let robots = scenario.robots.iter().filter(|r| r.behaviour == "formation").count();
    let n = table
        .get("targets")
        .and_then(toml::Value::as_integer)
        .map_or(robots, |t| t as usize);
    text_points(shape, height, n)
        .unwrap_or_else(|e| panic!("shape {shape:?}: {e}"))
        .into_iter()
        .map(|(x, y)| DVec2::new(x, y) + centre)
        .collect()
}

/// Whether every target has a robot of its own within `tolerance`, from the
/// positions alone. Each target's nearest robot must be within the tolerance;
/// then the robots within it must cover the targets one to one (a bipartite
/// matching by augmenting paths), so one robot never counts for two targets.
/// Where targets lie more than twice the tolerance apart a robot is within
/// tolerance of at most one target, and the nearest robots are the matching.
/// No use of the behaviour's assignment.
fn all_targets_held(targets: &[DVec2], robots: &[DVec2], tolerance: f64) -> Result<(), String> {
    let mut within: Vec<Vec<usize>> = Vec::with_capacity(targets.len());
    for (j, t) in targets.iter().enumerate() {
        let nearest = robots.iter().map(|r| (*r - *t).length()).fold(f64::INFINITY, f64::min);
        if nearest > tolerance {
            return Err(format!(
                "target {j} at ({:.3}, {:.3}) has its nearest robot {nearest:.3} m away (tolerance {tolerance} m)",
                t.x, t.y
            ));
        }
        within.push(
            robots
                .iter()
                .enumerate()
                .filter(|(_, r)| (**r - *t).length() <= tolerance)
                .map(|(i, _)| i)
                .collect(),
        );
    }
    let mut holder: Vec<Option<usize>> = vec![None; robots.len()];
    for (j, t) in targets.iter().enumerate() {
        let mut tried = vec![false; robots.len()];
        if !take_target(j, &within, &mut holder, &mut tried) {
            return Err(format!(
                "target {j} at ({:.3}, {:.3}): every robot within {tolerance} m of it is needed by another target",
                t.x, t.y
            ));
        }
    }
    Ok(())
}

/// Kuhn's augmenting path: gives target `j` a robot within tolerance, moving
/// other targets to other robots of theirs if need be.
fn take_target(j: usize, within: &[Vec<usize>], holder: &mut [Option<usize>], tried: &mut [bool]) -> bool {
    for &i in &within[j] {
        if tried[i] {
            continue;
        }
        tried[i] = true;
        let free = match holder[i] {
            None => true,
            Some(other) => take_target(other, within, holder, tried),
        };
        if free {
            holder[i] = Some(j);
            return true;
        }
    }
    false
}

/// The shape named by a formation note that says it has formed.
fn formed_shape(note: &str) -> Option<&str> {
    // "formation: shape '<name>' formed in <t> s"
    if !note.contains("formed") {
        return None;
    }
    note.split('\'').nth(1)
}

/// A run with every formation "formed" note checked against the robots' poses.
struct FormedRun {
    run: Run,
    /// (step, shape) of every "formed" note.
    notes: Vec<(u64, String)>,
    /// Every robot's position (id order) before the first step, then after each step.
    positions: Vec<Vec<DVec2>>,
}

/// Runs `scenario`. At every "formed" note, checks from the poses the note
/// was decided on (formation decides before anything moves in a step, so
/// those after the step before) that every target of the shape it names has
/// a robot of its own within the formation's tolerance.
fn run_checking_formed_notes(scenario: &Scenario) -> FormedRun {
    let tolerance = formation_tolerance(scenario);
    let mut notes = Vec::new();
    let mut positions: Vec<Vec<DVec2>> = Vec::new();
    let run = run_watching(scenario, SimOptions::default(), |sim| {
        let step = sim.step_count();
        let formed: Vec<String> = sim
            .world()
            .resource::<StepEvents>()
            .0
            .iter()
            .filter_map(|e| match &e.kind {
                EventKind::Note(text) => formed_shape(text).map(str::to_owned),
                _ => None,
            })
            .collect();
        for shape in formed {
            let before = positions.last().expect("a note only comes after a step");
            let targets = formation_targets(scenario, &shape);
            if let Err(why) = all_targets_held(&targets, before, tolerance) {
                panic!("step {step}: the note says shape '{shape}' formed, but on the poses it was decided on {why}");
            }
            notes.push((step, shape));
        }
        positions.push(robot_positions(sim));
    });
    FormedRun { run, notes, positions }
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
    // Each "formed" note is also checked against the poses it was decided on:
    // every letter target (from the scenario's text, height and centre, drawn
    // by the stroke font) has a robot of its own within the 0.1 m tolerance.
    // Letters follow each other, so the end of the run shows only the last.
    let FormedRun { run: mut r, notes, .. } = run_checking_formed_notes(&scenario);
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
        assert!(
            notes.iter().any(|(_, shape)| *shape == letter.to_string()),
            "letter {letter}: no formed note checked against the poses: {notes:?}"
        );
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
    let scenario = common::parse(text);
    // Each "formed" note is checked against the poses it was decided on.
    let FormedRun {
        run: r,
        notes,
        positions,
    } = run_checking_formed_notes(&scenario);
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
    assert!(!notes.is_empty());
    assert!(r.metric("formation_reassignments").last().copied().unwrap() >= 1.0);
    // The two targets are 6.4 m apart, 64 times the tolerance: `b` and `c`
    // hold them at the end, by the poses alone, and `a` (no target) is nowhere near.
    let targets = formation_targets(&scenario, "points");
    assert_eq!(targets, [DVec2::new(6.0, 6.0), DVec2::new(2.0, 1.0)]);
    let end = positions.last().unwrap();
    all_targets_held(&targets, end, formation_tolerance(&scenario)).unwrap_or_else(|why| panic!("at the end, {why}"));
    assert!((end[2] - targets[0]).length() <= 0.1, "`c` should hold (6, 6): {end:?}");
}

#[test]
fn a_ring_of_points_forms_exactly_when_the_poses_say_it_has() {
    // 24 robots in a block at the centre of a ring of 24 points 3 m round
    // (9, 7) spread out to it. The points are 0.78 m apart, nearly 8 times
    // the 0.1 m tolerance: a robot is within tolerance of at most one of them,
    // so the poses alone tell when the ring is held.
    let points: Vec<String> = (0..24u32)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 24.0;
            format!(
                "[{:.6}, {:.6}]",
                3.0 * swarmsim_core::math::cos(a),
                3.0 * swarmsim_core::math::sin(a)
            )
        })
        .collect();
    let text = format!(
        r#"
dt = 0.05
max_steps = 1200
collision_response = "block"

[arena]
min = [0.0, 0.0]
max = [18.0, 14.0]

[defaults]
preset = "disc"
radius = 0.1
v_max = 0.6
reverse = true
behaviour = {{ type = "formation", points = [{}], centre = [9.0, 7.0], shape_time = 1000.0 }}

[[robot_groups]]
name = "r"
count = 24
layout = {{ type = "grid", origin = [7.75, 6.25], columns = 6, spacing = [0.5, 0.5] }}
"#,
        points.join(", ")
    );
    let scenario = common::parse(&text);
    let tolerance = formation_tolerance(&scenario);
    let targets = formation_targets(&scenario, "points");
    assert_eq!(targets.len(), 24);
    assert!((targets[6] - DVec2::new(9.0, 10.0)).length() < 1e-5, "{:?}", targets[6]);
    let FormedRun { notes, positions, .. } = run_checking_formed_notes(&scenario);
    assert_eq!(notes.len(), 1, "one shape, formed once: {notes:?}");
    let (note_step, shape) = &notes[0];
    assert_eq!(shape, "points");
    // The first poses on which every target is held: after step `first`
    // (0 = the start, which must not be formed).
    let first = positions
        .iter()
        .position(|p| all_targets_held(&targets, p, tolerance).is_ok())
        .expect("the poses never hold the ring");
    println!("ring: held from the poses after step {first}, note at step {note_step}");
    assert!(first > 0, "the ring is held at the start");
    // The note is decided on the poses after the step before it: it comes on
    // the very next step, neither earlier (checked inside) nor later.
    assert_eq!(*note_step, first as u64 + 1, "the note came late");
    all_targets_held(&targets, positions.last().unwrap(), tolerance).unwrap_or_else(|why| panic!("at the end, {why}"));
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
