//! Every behaviour, on a scene large enough for the parallel path, gives the
//! same state hash after every step on one thread and on two.
//!
//! `swarmsim_core::parallel` runs items (`for_each_item`) and table rows
//! (`for_each_row` and its kin) in parallel only from 2,048 of them
//! (`MIN_PARALLEL`) and only on a pool of more than one thread
//! (`SimOptions::with_threads(2)`); smaller scenes never leave the sequential
//! path, whatever the thread count. Its call sites, and so what each scene
//! below must have at least 2,048 of:
//!
//! - every scene: `integrate_unicycles` (core/src/kinematics.rs),
//!   `index_robots` (core/src/index.rs), `detect_contacts` and
//!   `respond_to_collisions` (core/src/collision.rs), `update_measures`
//!   (core/src/measures.rs) and the state hash (core/src/state_hash.rs), over all robots;
//! - scenes with sonar: `read_sonars` (core/src/sensing/sonar.rs), over the
//!   robots that carry a ring;
//! - `steer_to_goal` (go_to_goal), `steer_by_f2` (f2),
//!   `steer_by_potential_field` (potential_field), `disperse` (coverage and
//!   convergence), `drive_formation` (formation) and `apply_external_commands`
//!   (external), over the robots running that behaviour.
//!
//! `threshold`, `platoon` and `sonar_platoon` decide and steer in plain
//! sequential loops (their plugin.rs files call no `for_each_item`): their
//! scenes take the parallel path in the engine's loops and, for the two sonar
//! behaviours, in the sonar reading, which is where their noise is drawn.
//!
//! The state hash mixes in the step number, so it changes every step even in
//! a frozen world; each test therefore also checks that most robots moved and
//! that the final poses agree bit for bit.
//!
//! Breaking it on purpose (to see a test fail): give a parallel loop state
//! that depends on which robots one worker thread happened to handle. In
//! behaviours/src/go_to_goal/plugin.rs, for instance:
//!
//! ```text
//! thread_local! {
//!     static LAST_V: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
//! }
//! // in steer_to_goal's row closure, instead of `*command = match ... ;`
//! let mut next = match goals.get(goal.0) {
//!     Ok(goal) => command_towards(params, limits, pose, goal),
//!     Err(_) => VelocityCommand::default(),
//! };
//! next.v = 0.5 * (next.v + LAST_V.with(|l| l.replace(next.v)));
//! *command = next;
//! ```
//!
//! On one thread every robot sees the robot before it in query order; on two,
//! the first robot of each chunk a worker takes sees whatever that worker did
//! last, so `go_to_goal_is_the_same_on_one_two_and_three_threads` fails at
//! step 1. The same edit in any other behaviour's loop breaks that
//! behaviour's test; in `integrate_unicycles` it breaks them all.

mod common;

use bevy_ecs::prelude::Component;
use swarmsim_behaviours::dispersion::{Convergence, Coverage};
use swarmsim_behaviours::external::{External, ExternalCommand};
use swarmsim_behaviours::f2::F2;
use swarmsim_behaviours::formation::Formation;
use swarmsim_behaviours::go_to_goal::GoToGoal;
use swarmsim_behaviours::platoon::Platoon;
use swarmsim_behaviours::potential_field::PotentialField;
use swarmsim_behaviours::sonar_platoon::SonarPlatoon;
use swarmsim_behaviours::threshold::Threshold;
use swarmsim_core::components::{Pose, RobotId};
use swarmsim_core::events::{EventKind, StepEvents};
use swarmsim_core::scenario::Scenario;
use swarmsim_core::sensing::{SonarModel, SonarRing};
use swarmsim_core::sim::{SimOptions, Simulation};

/// `MIN_PARALLEL` in engine/core/src/parallel.rs (private there): a loop over
/// fewer items runs sequentially even on a pool of several threads.
const MIN_PARALLEL: usize = 2048;

/// One run: the state hash after every step, and every robot's pose (by id)
/// before the first step and after the last.
struct Trace {
    sim: Simulation,
    hashes: Vec<u64>,
    start: Vec<(u32, Pose)>,
    end: Vec<(u32, Pose)>,
    mode_switches: usize,
}

fn poses(sim: &mut Simulation) -> Vec<(u32, Pose)> {
    let mut q = sim.world_mut().query::<(&RobotId, &Pose)>();
    let mut rows: Vec<(u32, Pose)> = q.iter(sim.world()).map(|(id, pose)| (id.0, *pose)).collect();
    rows.sort_unstable_by_key(|r| r.0);
    rows
}

/// Runs `scenario` for `steps` steps on `threads` threads, `setup` applied first.
fn trace(scenario: &Scenario, threads: usize, steps: u64, setup: fn(&mut Simulation)) -> Trace {
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, scenario, SimOptions::with_threads(threads)).expect("simulation starts");
    setup(&mut sim);
    let start = poses(&mut sim);
    let mut hashes = Vec::with_capacity(steps as usize);
    let mut mode_switches = 0;
    for _ in 0..steps {
        sim.step();
        hashes.push(sim.state_hash());
        mode_switches += sim
            .world()
            .resource::<StepEvents>()
            .0
            .iter()
            .filter(|e| matches!(e.kind, EventKind::ModeSwitch { .. }))
            .count();
    }
    let end = poses(&mut sim);
    Trace {
        sim,
        hashes,
        start,
        end,
        mode_switches,
    }
}

/// The state hash after every one of `steps` steps of `text` on `threads` threads.
fn hashes(text: &str, threads: usize, steps: u64) -> Vec<u64> {
    trace(&common::parse(text), threads, steps, no_setup).hashes
}

fn no_setup(_: &mut Simulation) {}

/// How many robots carry component `C`: the items of a loop over `C`'s robots.
fn count<C: Component>(sim: &mut Simulation) -> usize {
    let mut q = sim.world_mut().query::<&C>();
    q.iter(sim.world()).count()
}

/// Robots with a sonar ring whose model has noise switched on.
fn noisy_sonars(sim: &mut Simulation) -> usize {
    let mut q = sim.world_mut().query::<(&SonarRing, &SonarModel)>();
    q.iter(sim.world()).filter(|(_, model)| model.noise > 0.0).count()
}

fn same_bits(a: &Pose, b: &Pose) -> bool {
    a.position.x.to_bits() == b.position.x.to_bits()
        && a.position.y.to_bits() == b.position.y.to_bits()
        && a.heading.to_bits() == b.heading.to_bits()
}

/// A scene for the one-versus-two-threads check.
struct Scene {
    name: &'static str,
    text: String,
    steps: u64,
    /// The share of robots that must have moved by the end (more than 1 mm).
    min_moved: f64,
    /// Each parallel loop of interest and how many items it runs over.
    items: fn(&mut Simulation) -> Vec<(&'static str, usize)>,
    /// Applied to the simulation before the first step.
    setup: fn(&mut Simulation),
}

/// Runs the scene on one thread and on two and checks that every step's
/// hash and the final poses agree, that every loop of interest is large
/// enough for the parallel path, and that the robots moved. Returns the
/// one-thread run.
fn check(scene: &Scene) -> Trace {
    let name = scene.name;
    let scenario = common::parse(&scene.text);
    let one = trace(&scenario, 1, scene.steps, scene.setup);
    let mut two = trace(&scenario, 2, scene.steps, scene.setup);
    let items = (scene.items)(&mut two.sim);
    assert!(!items.is_empty());
    for (what, n) in &items {
        assert!(
            *n >= MIN_PARALLEL,
            "{name}: only {n} {what}; below {MIN_PARALLEL} the loop is sequential on any thread count"
        );
    }
    assert_eq!(one.hashes.len() as u64, scene.steps, "{name}: steps run");
    assert_eq!(two.hashes.len(), one.hashes.len(), "{name}: steps run on 2 threads");
    if let Some(k) = common::first_difference(&one.hashes, &two.hashes) {
        panic!(
            "{name}: 1 and 2 threads give different state hashes from step {} of {}",
            k + 1,
            scene.steps
        );
    }
    assert!(
        one.hashes.windows(2).all(|w| w[0] != w[1]),
        "{name}: the state hash stood still between two steps"
    );
    assert_eq!(one.end.len(), two.end.len());
    if let Some((a, b)) = one
        .end
        .iter()
        .zip(&two.end)
        .find(|(a, b)| a.0 != b.0 || !same_bits(&a.1, &b.1))
    {
        panic!("{name}: final poses differ: 1 thread {a:?}, 2 threads {b:?}");
    }
    let robots = one.start.len();
    let moved = one
        .start
        .iter()
        .zip(&one.end)
        .filter(|(a, b)| (a.1.position - b.1.position).length() > 1e-3)
        .count();
    println!(
        "{name}: {robots} robots, {} steps, loops {items:?}, {moved} robots moved, {} mode switches",
        scene.steps, one.mode_switches
    );
    assert!(
        moved as f64 >= scene.min_moved * robots as f64,
        "{name}: only {moved} of {robots} robots moved: the scene is too still to test anything"
    );
    one
}

/// `robots` robots with `defaults` scattered at random over a `side` x `side`
/// arena among `pillars` random discs, each with a random goal.
fn scattered(name: &str, robots: u32, steps: u64, side: f64, pillars: u32, defaults: &str) -> String {
    let inner = side - 1.0;
    let goal_max = side - 2.0;
    format!(
        r#"
name = "{name}"
seed = 41
dt = 0.05
max_steps = {steps}
end_when = "max_steps"
collision_response = "block"

[arena]
min = [0.0, 0.0]
max = [{side:.1}, {side:.1}]

[defaults]
{defaults}

[[robot_groups]]
name = "r"
count = {robots}
layout = {{ type = "random", min = [1.0, 1.0], max = [{inner:.1}, {inner:.1}] }}
goals = {{ type = "random", min = [2.0, 2.0], max = [{goal_max:.1}, {goal_max:.1}] }}

[[obstacle_groups]]
type = "random_discs"
count = {pillars}
radius = [0.2, 0.5]
min = [0.0, 0.0]
max = [{side:.1}, {side:.1}]
"#
    )
}

/// The top of a scene file: name, seed, step and arena.
fn header(name: &str, steps: u64, width: f64, height: f64) -> String {
    format!(
        r#"
name = "{name}"
seed = 43
dt = 0.05
max_steps = {steps}
end_when = "max_steps"
collision_response = "block"

[arena]
min = [0.0, 0.0]
max = [{width:.3}, {height:.3}]
"#
    )
}

/// Disc robots running go-to-goal, as the go-to-goal scenes' defaults.
const GO_TO_GOAL_DISCS: &str = r#"preset = "disc"
radius = 0.2
behaviour = { type = "go_to_goal" }"#;

/// A go-to-goal scene of `text`, whose steering runs over every robot.
fn go_to_goal_scene(name: &'static str, text: String, steps: u64, min_moved: f64) -> Scene {
    Scene {
        name,
        text,
        steps,
        min_moved,
        items: |sim| vec![("go_to_goal robots", count::<GoToGoal>(sim))],
        setup: no_setup,
    }
}

/// Checks `scene` on three threads against its one-thread run `one`:
/// three workers cut the items into other chunks than two do.
fn check_on_three_threads(scene: &Scene, one: &Trace) {
    let three = hashes(&scene.text, 3, scene.steps);
    assert_eq!(
        common::first_difference(&one.hashes, &three),
        None,
        "{}: 1 and 3 threads differ",
        scene.name
    );
}

#[test]
fn go_to_goal_is_the_same_on_one_two_and_three_threads() {
    // 2,400 discs cross a 100 m arena with 400 pillars to random goals
    // (collisions block): steer_to_goal runs over 2,400 robots. About 1 s in release.
    let steps = 60;
    let text = scattered("pp_go_to_goal", 2400, steps, 100.0, 400, GO_TO_GOAL_DISCS);
    let scene = go_to_goal_scene("go_to_goal", text, steps, 0.5);
    let one = check(&scene);
    check_on_three_threads(&scene, &one);
}

#[test]
fn goals_that_move_on_arrival_are_the_same_on_one_two_and_three_threads() {
    // 2,400 discs on a 40 m arena pass through each other (collisions are
    // only counted) to goals that move on when reached: update_measures
    // draws the next goals in its parallel pass, and respond_to_collisions
    // lists a crowd's collisions chunk by chunk.
    let steps = 200;
    let text = scattered("pp_moving_goals", 2400, steps, 40.0, 40, GO_TO_GOAL_DISCS)
        .replace(r#"collision_response = "block""#, r#"collision_response = "ignore""#)
        .replace("max = [38.0, 38.0] }", r#"max = [38.0, 38.0], on_arrival = "redraw" }"#);
    assert!(text.contains("redraw") && text.contains(r#""ignore""#));
    let scene = go_to_goal_scene("moving_goals", text, steps, 0.9);
    let mut one = check(&scene);
    let mut q = one.sim.world_mut().query::<&swarmsim_core::goals::GoalRedraw>();
    let draws: u32 = q.iter(one.sim.world()).map(|r| r.draws).sum();
    println!("moving goals: {draws} goals drawn");
    assert!(
        draws > 200,
        "only {draws} goals moved on: too few arrivals to test the draws"
    );
    let robots = one.end.len() as u32;
    let mut m = one.sim.world_mut().query::<&swarmsim_core::measures::RobotMeasures>();
    let collisions: u32 = m.iter(one.sim.world()).map(|m| m.collisions).sum();
    assert!(
        collisions > robots,
        "only {collisions} collisions among {robots} robots"
    );
    check_on_three_threads(&scene, &one);
}

#[test]
fn f2_is_the_same_on_one_two_and_three_threads() {
    // 2,300 F2 discs among 100 pillars in a 40 m arena, a few robots within
    // each one's field: steer_by_f2 over 2,300 robots, and the pushes between
    // robots summed in two and three stripes of grid rows. About 1 s.
    let steps = 50;
    let defaults = r#"preset = "disc"
radius = 0.2
behaviour = { type = "f2" }"#;
    let scene = Scene {
        name: "f2",
        text: scattered("pp_f2", 2300, steps, 40.0, 100, defaults),
        steps,
        min_moved: 0.5,
        items: |sim| vec![("f2 robots", count::<F2>(sim))],
        setup: no_setup,
    };
    let one = check(&scene);
    check_on_three_threads(&scene, &one);
}

#[test]
fn potential_field_is_the_same_on_one_and_two_threads() {
    // 2,300 potential-field discs among 600 pillars. A 10-step stall window
    // asking for 0.3 m of progress sends robots that start facing away from
    // their goals into the seeded escape. About 1 s.
    let steps = 60;
    let defaults = r#"preset = "disc"
radius = 0.2
behaviour = { type = "potential_field", stall_window = 10, stall_progress = 0.3, escape_steps = 8 }"#;
    let one = check(&Scene {
        name: "potential_field",
        text: scattered("pp_potential_field", 2300, steps, 100.0, 600, defaults),
        steps,
        min_moved: 0.5,
        items: |sim| vec![("potential_field robots", count::<PotentialField>(sim))],
        setup: no_setup,
    });
    assert!(
        one.mode_switches > 0,
        "no robot ever escaped: the seeded path did not run"
    );
}

#[test]
fn threshold_with_sonar_noise_is_the_same_on_one_and_two_threads() {
    // 2,200 P3-DX (16 sonars, 3 rays each, noise 0.02 m and 1% dropout) with
    // the threshold switch among 1,500 pillars: read_sonars runs over 2,200
    // rings and draws every robot's noise from its own stream. About 2 s.
    let steps = 40;
    let defaults = r#"preset = "p3dx"
goal_tolerance = 0.3
sonar_model = { max_range = 4.0, cone = 15.0, rays = 3, noise = 0.02, dropout = 0.01 }
behaviour = { type = "threshold", threshold = 0.6, release = 0.8 }"#;
    let one = check(&Scene {
        name: "threshold",
        text: scattered("pp_threshold", 2200, steps, 90.0, 1500, defaults),
        steps,
        min_moved: 0.5,
        items: |sim| {
            vec![
                ("threshold robots (the engine's loops)", count::<Threshold>(sim)),
                ("sonar rings", count::<SonarRing>(sim)),
                ("sonar rings with noise > 0", noisy_sonars(sim)),
            ]
        },
        setup: no_setup,
    });
    assert!(
        one.mode_switches > 0,
        "no robot ever switched to avoiding: the sonar decided nothing"
    );
}

/// 420 sonar platoons of a P3-DX master and four slaves (2,100 robots, all
/// with the 16-sonar ring, noise on).
///
/// `sonar_platoon` has one master per scene: `master_decides` takes the
/// lowest-id master, reads the watched sonars of every slave in the scene and
/// broadcasts one (v, omega) that every slave follows. So "many platoons" is
/// one deciding platoon (`m0`, id 0, rigid slaves) plus 419 more whose
/// masters stand still and whose copy-mode slaves drive by the broadcast. A
/// wall just ahead of the last column turns the master to `avoid` once the
/// front slaves' sonars read it below the threshold (about step 12).
fn sonar_platoons(steps: u64) -> String {
    let (columns, platoons) = (21usize, 419usize);
    let (pitch_x, pitch_y, s) = (4.0, 3.0, 0.8);
    let (x0, y0) = (2.0, 5.0);
    let rows = platoons.div_ceil(columns);
    let x_last = x0 + (columns - 1) as f64 * pitch_x;
    let y_last = y0 + (rows - 1) as f64 * pitch_y;
    // The front slaves' forward sonars (mount 0.166 m ahead of the slave's
    // origin) start 0.8 m from the wall, their bodies 0.76 m.
    let wall_x = x_last + s + 0.166 + 0.8;
    let (width, height) = (wall_x + 2.0, y_last + s + 2.0);
    let corners = [(1, s, s), (2, -s, s), (3, -s, -s), (4, s, -s)];
    let mut text = header("pp_sonar_platoon", steps, width, height);
    text += &format!(
        r#"
[defaults]
preset = "p3dx"
goal_tolerance = 0.3
sonar_model = {{ max_range = 4.0, cone = 15.0, rays = 3, noise = 0.02, dropout = 0.01 }}

[[robots]]
name = "m0"
start = [2.0, 2.0]
goal = [14.0, 2.0]
behaviour = {{ type = "sonar_platoon", role = "master", spacing = {s}, threshold = 0.6, release = 0.8 }}
"#
    );
    for (slot, dx, dy) in corners {
        text += &format!(
            r#"
[[robots]]
name = "m0_s{slot}"
start = [{:.3}, {:.3}]
behaviour = {{ type = "sonar_platoon", role = "slave", slot = {slot}, mode = "rigid", spacing = {s} }}
"#,
            2.0 + dx,
            2.0 + dy
        );
    }
    let group = |name: &str, dx: f64, dy: f64, behaviour: &str| {
        format!(
            r#"
[[robot_groups]]
name = "{name}"
count = {platoons}
layout = {{ type = "grid", origin = [{:.3}, {:.3}], columns = {columns}, spacing = [{pitch_x:.3}, {pitch_y:.3}] }}
robot = {{ behaviour = {behaviour} }}
"#,
            x0 + dx,
            y0 + dy
        )
    };
    text += &group(
        "m",
        0.0,
        0.0,
        &format!(r#"{{ type = "sonar_platoon", role = "master", spacing = {s}, threshold = 0.6, release = 0.8 }}"#),
    );
    for (slot, dx, dy) in corners {
        text += &group(
            &format!("s{slot}"),
            dx,
            dy,
            &format!(r#"{{ type = "sonar_platoon", role = "slave", slot = {slot}, mode = "copy", spacing = {s} }}"#),
        );
    }
    text += &format!(
        r#"
[[obstacles]]
type = "wall"
from = [{wall_x:.3}, 0.5]
to = [{wall_x:.3}, {:.3}]
"#,
        height - 0.5
    );
    text
}

#[test]
fn sonar_platoons_with_sonar_noise_are_the_same_on_one_and_two_threads() {
    // 2,100 P3-DX with noisy sonar: read_sonars over 2,100 rings. About 2 s.
    let steps = 40;
    let one = check(&Scene {
        name: "sonar_platoon",
        text: sonar_platoons(steps),
        steps,
        // The 419 other masters stand still: 1,681 of 2,100 robots move.
        min_moved: 0.5,
        items: |sim| {
            vec![
                ("sonar_platoon robots (the engine's loops)", count::<SonarPlatoon>(sim)),
                ("sonar rings", count::<SonarRing>(sim)),
                ("sonar rings with noise > 0", noisy_sonars(sim)),
            ]
        },
        setup: no_setup,
    });
    assert!(
        one.mode_switches > 0,
        "the master never switched to avoid: the wall should have turned it"
    );
}

#[test]
fn coverage_is_the_same_on_one_and_two_threads() {
    // 2,200 discs scattered in a 50 x 50 m block spread by the local
    // inverse-square law (index queries and a per-worker neighbour buffer)
    // among 150 pillars: disperse over 2,200 robots. Under 1 s.
    let steps = 40;
    let text = format!(
        r#"{}
[defaults]
preset = "disc"
radius = 0.25
reverse = true
behaviour = {{ type = "coverage", phi = "inverse_square", gain = 0.05, sensing_radius = 3.0 }}

[[robot_groups]]
name = "gas"
count = 2200
layout = {{ type = "random", min = [35.0, 35.0], max = [85.0, 85.0] }}

[[obstacle_groups]]
type = "random_discs"
count = 150
radius = [0.3, 0.8]
min = [0.0, 0.0]
max = [120.0, 120.0]
"#,
        header("pp_coverage", steps, 120.0, 120.0)
    );
    check(&Scene {
        name: "coverage",
        text,
        steps,
        min_moved: 0.5,
        items: |sim| vec![("coverage robots", count::<Coverage>(sim))],
        setup: no_setup,
    });
}

#[test]
fn convergence_is_the_same_on_one_and_two_threads() {
    // 2,100 convergence discs in three groups of 700, one per kernel: the
    // centroid, phi = d (a sum over all 2,100 positions per robot) and a
    // rendezvous point. disperse runs over all 2,100 in one loop. About 1 s.
    let steps = 40;
    let text = format!(
        r#"{}
[defaults]
preset = "disc"
radius = 0.2
reverse = true

[[robot_groups]]
name = "centroid"
count = 700
layout = {{ type = "random", min = [5.0, 5.0], max = [55.0, 55.0] }}
robot = {{ behaviour = {{ type = "convergence", phi = "centroid" }} }}

[[robot_groups]]
name = "linear"
count = 700
layout = {{ type = "random", min = [65.0, 5.0], max = [115.0, 55.0] }}
robot = {{ behaviour = {{ type = "convergence", phi = "linear", gain = 0.001 }} }}

[[robot_groups]]
name = "rendezvous"
count = 700
layout = {{ type = "random", min = [5.0, 65.0], max = [115.0, 115.0] }}
robot = {{ behaviour = {{ type = "convergence", phi = "inverse_square", rendezvous = [60.0, 60.0] }} }}
"#,
        header("pp_convergence", steps, 120.0, 120.0)
    );
    check(&Scene {
        name: "convergence",
        text,
        steps,
        min_moved: 0.5,
        items: |sim| vec![("convergence robots", count::<Convergence>(sim))],
        setup: no_setup,
    });
}

/// 2,100 formation discs: a 50-column block of 2,099 and one more robot, id 0,
/// drive to 2,100 explicit points, a 60 x 35 grid 0.6 m apart turned by 20
/// degrees about `centre`.
///
/// The plan comes from the lowest-id formation robot alone (docs/scenarios.md,
/// `formation`), so only robot 0 carries the 2,100 points; the others carry a
/// one-point placeholder with otherwise the same parameters (a scenario
/// keeps each robot's behaviour table, and 2,100 copies of a 2,100-point list
/// would be 4.4 million TOML values).
fn formation_scene(steps: u64) -> String {
    let (columns, rows, pitch) = (60usize, 35usize, 0.6);
    let (sin, cos) = swarmsim_core::math::sin_cos(20f64.to_radians());
    let points: Vec<String> = (0..columns * rows)
        .map(|k| {
            let x = (k % columns) as f64 * pitch - (columns - 1) as f64 * pitch / 2.0;
            let y = (k / columns) as f64 * pitch - (rows - 1) as f64 * pitch / 2.0;
            format!("[{:.4}, {:.4}]", cos * x - sin * y, sin * x + cos * y)
        })
        .collect();
    let points = points.join(", ");
    format!(
        r#"{}
[defaults]
preset = "disc"
radius = 0.1
v_max = 0.8
reverse = true
behaviour = {{ type = "formation", points = [[0.0, 0.0]], centre = [29.0, 28.5], shape_time = 1000.0 }}

[[robots]]
name = "planner"
start = [2.0, 2.0]
behaviour = {{ type = "formation", points = [{points}], centre = [29.0, 28.5], shape_time = 1000.0 }}

[[robot_groups]]
name = "f"
count = 2099
layout = {{ type = "grid", origin = [12.0, 14.0], columns = 50, spacing = [0.7, 0.7] }}
"#,
        header("pp_formation", steps, 60.0, 60.0)
    )
}

#[test]
fn formation_is_the_same_on_one_and_two_threads() {
    // drive_formation over 2,100 robots. The first step solves a 2,100 x 2,100
    // assignment (tenths of a second); block_after (5 s) is beyond the 50
    // steps, so no re-solve. About 2 s.
    let steps = 50;
    check(&Scene {
        name: "formation",
        text: formation_scene(steps),
        steps,
        min_moved: 0.5,
        items: |sim| vec![("formation robots", count::<Formation>(sim))],
        setup: no_setup,
    });
}

/// 420 platoons of a leader and four followers (2,100 discs), 6 m apart.
/// Even leaders drive to a goal 2.5 m off, odd ones follow a closed triangle
/// route by pure pursuit; each follower group names its leader.
fn platoons(steps: u64) -> String {
    let (columns, count, pitch, s) = (21usize, 420usize, 6.0, 0.6);
    let mut leaders = String::new();
    let mut followers = String::new();
    for k in 0..count {
        let lx = 3.0 + (k % columns) as f64 * pitch;
        let ly = 3.0 + (k / columns) as f64 * pitch;
        let (goal, how) = if k % 2 == 0 {
            (format!("goal = [{:.1}, {:.1}]\n", lx + 2.0, ly + 1.5), String::new())
        } else {
            (
                String::new(),
                format!(
                    ", route = [[{lx:.1}, {ly:.1}], [{:.1}, {:.1}], [{lx:.1}, {:.1}]]",
                    lx + 2.0,
                    ly + 1.5,
                    ly + 3.0
                ),
            )
        };
        leaders += &format!(
            r#"
[[robots]]
name = "lead_{k}"
start = [{lx:.1}, {ly:.1}]
{goal}behaviour = {{ type = "platoon", role = "leader", cruise = 0.3{how} }}
"#
        );
        followers += &format!(
            r#"
[[robot_groups]]
name = "f{k}"
count = 4
layout = {{ type = "grid", origin = [{:.1}, {:.1}], columns = 2, spacing = [{:.1}, {:.1}] }}
robot = {{ behaviour = {{ type = "platoon", role = "follower", leader = "lead_{k}", spacing = {s} }} }}
"#,
            lx - s,
            ly - s,
            2.0 * s,
            2.0 * s
        );
    }
    format!(
        r#"{}
[defaults]
preset = "disc"
radius = 0.18
v_max = 1.0
reverse = true
{leaders}{followers}"#,
        header("pp_platoon", steps, 127.0, 122.0)
    )
}

#[test]
fn platoons_are_the_same_on_one_and_two_threads() {
    // Platoon's own systems are sequential: the 2,100 robots take the
    // parallel path in integrate_unicycles and detect_contacts. Under 1 s.
    let steps = 60;
    check(&Scene {
        name: "platoon",
        text: platoons(steps),
        steps,
        min_moved: 0.5,
        items: |sim| vec![("platoon robots (the engine's loops)", count::<Platoon>(sim))],
        setup: no_setup,
    });
}

/// Gives every external robot a held command: even ids (v, omega), odd ids a point velocity.
fn command_every_robot(sim: &mut Simulation) {
    let world = sim.world_mut();
    let mut q = world.query::<(&RobotId, &mut ExternalCommand)>();
    for (id, mut command) in q.iter_mut(world) {
        let k = f64::from(id.0 % 9);
        *command = if id.0 % 2 == 0 {
            ExternalCommand::Unicycle {
                v: 0.2 + 0.05 * k,
                omega: 0.1 * (k - 4.0),
            }
        } else {
            ExternalCommand::Point {
                ux: 0.1 * (k - 4.0),
                uy: 0.3,
            }
        };
    }
}

#[test]
fn external_commands_are_the_same_on_one_and_two_threads() {
    // 2,100 external discs on a grid, each holding a command set before the
    // first step: apply_external_commands over 2,100 robots. Under 1 s.
    let steps = 40;
    let text = format!(
        r#"{}
[defaults]
preset = "disc"
radius = 0.2
reverse = true
behaviour = {{ type = "external" }}

[[robot_groups]]
name = "x"
count = 2100
layout = {{ type = "grid", origin = [1.5, 1.5], columns = 50, spacing = [1.2, 1.2] }}
"#,
        header("pp_external", steps, 62.0, 52.0)
    );
    check(&Scene {
        name: "external",
        text,
        steps,
        min_moved: 0.5,
        items: |sim| vec![("external robots", count::<External>(sim))],
        setup: command_every_robot,
    });
}

/// Every robot's measures, proximity and contacts, in id order, as plain data.
fn contact_state(sim: &mut Simulation) -> Vec<String> {
    use swarmsim_core::collision::Contacts;
    use swarmsim_core::components::RobotId;
    use swarmsim_core::measures::Proximity;
    let mut rows: Vec<(u32, String)> = sim
        .world_mut()
        .query::<(&RobotId, &Proximity, &Contacts)>()
        .iter(sim.world())
        .map(|(id, p, c)| {
            (
                id.0,
                format!(
                    "{:?} {:?} {:?}",
                    p.clearance.to_bits(),
                    p.separation.to_bits(),
                    c.current
                ),
            )
        })
        .collect();
    rows.sort();
    let measures = sim.summaries();
    let mut state: Vec<String> = rows
        .into_iter()
        .zip(measures)
        .map(|((_, row), m)| {
            format!(
                "{row} {:?} {} {:?} {:?}",
                m.measures.min_separation.to_bits(),
                m.measures.collisions,
                m.measures.path_length.to_bits(),
                m.measures.steps_to_goal
            )
        })
        .collect();
    // The step's events (collisions, goals reached), in the order they are recorded.
    state.push(format!(
        "{:?}",
        sim.world().resource::<swarmsim_core::events::StepEvents>().0
    ));
    state
}

#[test]
fn robot_pairs_are_measured_the_same_on_one_two_and_three_threads() {
    // A dense crowd: thousands of touching pairs and near misses, which the
    // pair sweep finds in stripes of grid rows, and to which robots respond
    // in parallel, on more than one thread. Each collision response once.
    for response in ["ignore", "block", "stop"] {
        let text = common::crowd(4000, 40)
            .replace(
                "collision_response = \"block\"",
                &format!("collision_response = \"{response}\""),
            )
            .replace("max = [120.0, 120.0]\n\n[defaults]", "max = [60.0, 60.0]\n\n[defaults]")
            .replace("max = [119.0, 119.0]", "max = [59.0, 59.0]")
            .replace("max = [115.0, 115.0]", "max = [55.0, 55.0]");
        let scenario = common::parse(&text);
        let engine = common::engine();
        let run = |threads: usize| {
            let mut sim = Simulation::new(&engine, &scenario, SimOptions::with_threads(threads)).unwrap();
            let mut states = Vec::new();
            for _ in 0..40 {
                sim.step();
                states.push(contact_state(&mut sim));
            }
            states
        };
        let one = run(1);
        let touching: usize = one.last().unwrap().iter().filter(|r| r.contains("Robot(")).count();
        // Under `stop` most robots halt at their first contact, so fewer still touch at the end.
        assert!(
            touching > 50,
            "{response}: the crowd is dense enough to touch ({touching} robots touching)"
        );
        for threads in [2, 3] {
            let other = run(threads);
            for (step, (a, b)) in one.iter().zip(&other).enumerate() {
                assert!(
                    a == b,
                    "{response}, step {}: {threads} threads measure robot pairs differently",
                    step + 1
                );
            }
        }
    }
}
