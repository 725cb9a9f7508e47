//! Sonar readings against geometry with known answers.

mod common;

use swarmsim_core::sensing::SonarReadings;
use swarmsim_core::sim::{SimOptions, Simulation};

/// One disc robot at (2, 5) facing +x with a single forward sonar, and `extra` TOML.
fn scene(model: &str, extra: &str) -> String {
    format!(
        r#"
dt = 0.05
max_steps = 3
end_when = "max_steps"

[arena]
min = [0.0, 0.0]
max = [20.0, 10.0]
walls = false

[[robots]]
name = "probe"
preset = "disc"
radius = 0.2
start = [2.0, 5.0]
heading = 0.0
behaviour = {{ type = "go_to_goal" }}
v_max = 0.0001
sonar_model = {{ ring = [[0.2, 0.0, 0.0]], {model} }}
{extra}
"#
    )
}

fn readings(text: &str, steps: u64) -> Vec<Vec<f64>> {
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, &common::parse(text), SimOptions::default()).unwrap();
    let mut out = Vec::new();
    for _ in 0..steps {
        sim.step();
        let mut q = sim.world_mut().query::<&SonarReadings>();
        out.push(q.single(sim.world()).unwrap().ranges.clone());
    }
    out
}

const WALL_AT_X5: &str = r#"
[[obstacles]]
type = "wall"
from = [5.0, 0.0]
to = [5.0, 10.0]
"#;

#[test]
fn a_sonar_facing_a_wall_reads_its_distance_exactly_without_noise() {
    // Mount at x = 2.2, wall at x = 5: 2.8 m (robot stands still: v_max is tiny).
    let r = readings(&scene("rays = 5", WALL_AT_X5), 2);
    assert!((r[0][0] - 2.8).abs() < 1e-9, "{:?}", r[0]);
}

#[test]
fn with_noise_the_reading_scatters_around_the_distance() {
    let text = scene("rays = 1, noise = 0.02", WALL_AT_X5).replace("max_steps = 3", "max_steps = 400");
    let r = readings(&text, 400);
    let values: Vec<f64> = r.iter().map(|v| v[0]).collect();
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / values.len() as f64).sqrt();
    assert!((mean - 2.8).abs() < 0.01, "mean {mean}");
    assert!((sd - 0.02).abs() < 0.005, "sd {sd}");
    assert!(
        values.iter().all(|v| (v - 2.8).abs() < 0.12),
        "a reading beyond 6 sigma"
    );
}

#[test]
fn nothing_in_range_reads_max_range() {
    let r = readings(&scene("max_range = 3.0", WALL_AT_X5.replace("5.0", "9.0").as_str()), 1);
    assert_eq!(r[0][0], 3.0);
}

#[test]
fn the_cone_catches_an_obstacle_the_centre_ray_misses() {
    // A small disc 2 m ahead, 0.13 m to the side: 2.3 to 5.2 deg off axis, inside a 15 deg cone
    // (its 5 rays are 3.75 deg apart) and clear of the centre ray.
    let disc = r#"
[[obstacles]]
type = "disc"
centre = [4.2, 5.13]
radius = 0.05
"#;
    let centre_only = readings(&scene("rays = 1, max_range = 5.0", disc), 1);
    let cone = readings(&scene("rays = 5, max_range = 5.0", disc), 1);
    assert_eq!(centre_only[0][0], 5.0, "the centre ray alone must miss");
    assert!(cone[0][0] < 2.1 && cone[0][0] > 1.9, "cone reading {}", cone[0][0]);
}

#[test]
fn sonar_sees_other_robots_but_not_its_own_body() {
    let other = r#"
[[robots]]
name = "other"
preset = "disc"
radius = 0.3
start = [4.0, 5.0]
behaviour = { type = "go_to_goal" }
sonar = false
"#;
    let r = readings(&scene("rays = 3", other), 1);
    // The mount sits on the probe's own rim (x = 2.2) and reads the other's near side (x = 3.7).
    assert!((r[0][0] - 1.5).abs() < 1e-9, "{:?}", r[0]);
}

#[test]
fn readings_refresh_only_every_period_steps_and_dropout_reads_max() {
    let text = scene("rays = 1, period = 3, dropout = 0.5", WALL_AT_X5).replace("max_steps = 3", "max_steps = 300");
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, &common::parse(&text), SimOptions::default()).unwrap();
    let mut updated_steps = Vec::new();
    let mut dropped = 0;
    for _ in 0..300 {
        sim.step();
        let mut q = sim.world_mut().query::<&SonarReadings>();
        let r = q.single(sim.world()).unwrap();
        if r.step == sim.step_count() {
            updated_steps.push(r.step);
            dropped += usize::from(r.ranges[0] == 5.0);
        }
    }
    assert_eq!(updated_steps.len(), 100);
    assert!(updated_steps.iter().all(|s| (s - 1) % 3 == 0));
    assert!((30..70).contains(&dropped), "dropout 0.5 lost {dropped} of 100");
}
