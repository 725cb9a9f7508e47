//! Goals re-drawn on arrival (`on_arrival = "redraw"`): robots keep arriving,
//! every new goal lies in its box clear of obstacles, the draws do not depend
//! on the thread count, and recordings carry the goals as they move.

mod common;

use std::collections::BTreeMap;

use swarmsim_core::components::{Goal, GoalRef, RobotId};
use swarmsim_core::events::{EventKind, StepEvents};
use swarmsim_core::goals::GoalRedraw;
use swarmsim_core::index::ObstacleIndex;
use swarmsim_core::measures::RobotMeasures;
use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_record::reader::RecordingFile;

/// The shipped roaming scene, cut to `steps` steps.
fn roaming(steps: u64) -> String {
    let path = swarmsim_runner::catalogue::resolve("roaming_200").unwrap();
    std::fs::read_to_string(path)
        .unwrap()
        .replace("max_steps = 600", &format!("max_steps = {steps}"))
}

/// Every robot's goal now, by robot id.
fn goals(sim: &mut Simulation) -> BTreeMap<u32, (Goal, Option<GoalRedraw>)> {
    let world = sim.world_mut();
    let links: Vec<(u32, bevy_ecs::entity::Entity)> = world
        .query::<(&RobotId, &GoalRef)>()
        .iter(world)
        .map(|(id, g)| (id.0, g.0))
        .collect();
    links
        .into_iter()
        .map(|(id, e)| {
            (
                id,
                (*world.get::<Goal>(e).unwrap(), world.get::<GoalRedraw>(e).copied()),
            )
        })
        .collect()
}

/// Runs `text` on `threads` threads; returns the arrivals per robot, the state hashes and the simulation.
fn run(text: &str, threads: usize) -> (BTreeMap<u32, u32>, Vec<u64>, Simulation) {
    let engine = common::engine();
    let scenario = common::parse(text);
    let mut sim = Simulation::new(
        &engine,
        &scenario,
        SimOptions {
            threads,
            ..SimOptions::default()
        },
    )
    .unwrap();
    let mut arrivals = BTreeMap::new();
    let mut hashes = Vec::new();
    while !sim.is_finished() {
        sim.step();
        hashes.push(sim.state_hash());
        for e in &sim.world().resource::<StepEvents>().0 {
            if e.kind == EventKind::GoalReached {
                *arrivals.entry(e.robot.0).or_insert(0) += 1;
            }
        }
    }
    (arrivals, hashes, sim)
}

#[test]
fn robots_keep_arriving_at_new_goals_clear_of_obstacles() {
    let text = roaming(600);
    let scenario = common::parse(&text);
    let (arrivals, _, mut sim) = run(&text, 1);
    let total: u32 = arrivals.values().sum();
    let robots = scenario.robots.len() as u32;
    let twice = arrivals.values().filter(|&&n| n >= 2).count();
    println!("{robots} robots, {total} arrivals, {twice} robots arrived twice or more");
    // 60 s at up to 1 m/s in a 25 m box: a robot that only ever had one goal
    // would arrive at most once, so this fails if goals stay.
    assert!(total >= 2 * robots, "only {total} arrivals for {robots} robots");
    assert!(twice as u32 >= robots / 2, "only {twice} robots arrived more than once");
    let now = goals(&mut sim);
    let obstacles = sim.world().resource::<ObstacleIndex>().clone();
    let mut moved = 0;
    for robot in &scenario.robots {
        let first = robot.goal.unwrap();
        let (goal, redraw) = now[&robot.id];
        let redraw = redraw.unwrap();
        let n = arrivals.get(&robot.id).copied().unwrap_or(0);
        // A robot may still be on the goal it drew last: draws trail arrivals by none.
        assert_eq!(redraw.draws, n, "robot {}: draws vs arrivals", robot.id);
        if n > 0 {
            moved += 1;
            assert_ne!(goal.position, first.position, "robot {}", robot.id);
        }
        assert!(
            redraw.area.contains(goal.position),
            "robot {}: goal {} outside its box",
            robot.id,
            goal.position
        );
        obstacles.for_each_within(goal.position, redraw.clearance, |k, shape| {
            assert!(
                shape.distance_to_point(goal.position) > redraw.clearance,
                "robot {}: goal {} within {} m of obstacle {k:?}",
                robot.id,
                goal.position,
                redraw.clearance
            );
        });
    }
    assert_eq!(moved, arrivals.len());
    // The straight line sums every leg; the first arrival stays the reached step.
    let world = sim.world_mut();
    for (id, m) in world.query::<(&RobotId, &RobotMeasures)>().iter(world) {
        let start = scenario.robots[id.0 as usize].start.position;
        let first_leg = (scenario.robots[id.0 as usize].goal.unwrap().position - start).length();
        if arrivals.contains_key(&id.0) {
            assert!(m.reached && m.steps_to_goal.is_some());
            assert!(m.straight_line > first_leg, "robot {}: legs not summed", id.0);
        } else {
            assert_eq!(m.straight_line, first_leg);
        }
    }
}

#[test]
fn goals_that_stay_are_reached_once() {
    let text = roaming(600).replace(", on_arrival = \"redraw\"", "");
    let (arrivals, _, mut sim) = run(&text, 1);
    assert!(!arrivals.is_empty());
    assert!(arrivals.values().all(|&n| n == 1), "{arrivals:?}");
    let scenario = common::parse(&text);
    for robot in &scenario.robots {
        assert_eq!(goals(&mut sim)[&robot.id].0, robot.goal.unwrap());
    }
}

#[test]
fn moving_goals_are_the_same_on_one_and_two_threads() {
    // Enough robots for the parallel paths (measures among them), and 1,000 arrivals or more.
    let text = roaming(300)
        .replace("count = 200", "count = 2400")
        .replace("max = [25.0, 25.0]", "max = [70.0, 70.0]")
        .replace("max = [24.5, 24.5]", "max = [69.5, 69.5]")
        .replace("max = [24.0, 24.0]", "max = [30.0, 30.0]")
        .replace("count = 25", "count = 200")
        .replace("collision_response = \"block\"", "collision_response = \"ignore\"")
        .replace(
            "type = \"f2\", k = 3.0, p = 5.0, q = 5.0, c = 1.5, rho0 = 0.2, fmax = 100.0",
            "type = \"go_to_goal\"",
        );
    let (one_arrivals, one, mut one_sim) = run(&text, 1);
    let (two_arrivals, two, mut two_sim) = run(&text, 2);
    let total: u32 = one_arrivals.values().sum();
    println!("2,400 robots, {total} arrivals");
    assert!(
        total >= 1000,
        "only {total} arrivals: too few goals move to test anything"
    );
    assert_eq!(common::first_difference(&one, &two), None, "1 and 2 threads differ");
    assert_eq!(one_arrivals, two_arrivals);
    assert_eq!(goals(&mut one_sim), goals(&mut two_sim));
}

#[test]
fn recordings_carry_the_goals_as_they_move_and_resume_exactly() {
    let dir = common::temp_dir("moving_goals", "record");
    let scenario = dir.join("roaming.toml");
    std::fs::write(&scenario, roaming(150)).unwrap();
    let bin = env!("CARGO_BIN_EXE_swarmsim");
    let status = std::process::Command::new(bin)
        .args(["run", scenario.to_str().unwrap(), "--out"])
        .arg(dir.as_os_str())
        .args(["--rerun", "save", "--keyframe-every", "40", "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());
    let mcap = dir.join("roaming_200_seed21.mcap");
    let file = RecordingFile::open(&mcap).unwrap();
    let (_, hashes, mut sim) = run(&roaming(150), 1);
    let frames: Vec<_> = file.frames().map(|f| f.unwrap()).collect();
    assert_eq!(frames.iter().map(|f| f.hash).collect::<Vec<_>>(), hashes);
    // Goal columns in every frame, and the last frame's are the world's goals.
    let last = frames.last().unwrap();
    let now = goals(&mut sim);
    for (k, id) in last.robots.id.iter().enumerate() {
        let g = now[id].0.position;
        assert_eq!((last.robots.goal_x[k], last.robots.goal_y[k]), (g.x, g.y), "robot {id}");
    }
    let changes = frames
        .windows(2)
        .filter(|w| w[0].robots.goal_x != w[1].robots.goal_x)
        .count();
    assert!(changes >= 10, "goals moved in only {changes} steps");
    // Resumed from a keyframe after goals have moved, the run continues to the bit.
    let out = dir.join("resumed");
    let resumed = std::process::Command::new(bin)
        .args(["resume", mcap.to_str().unwrap(), "--from-step", "120", "--out"])
        .arg(&out)
        .args(["--quiet", "--rerun", "off"])
        .status()
        .unwrap();
    assert!(resumed.success());
    let continuation = RecordingFile::open(&out.join("roaming_200_seed21_from120.mcap")).unwrap();
    let tail: Vec<u64> = continuation.frames().map(|f| f.unwrap().hash).collect();
    assert_eq!(tail, hashes[120..]);
}
