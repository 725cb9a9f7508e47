//! `swarmsim bench`: throughput of whole simulation steps on generated scenes,
//! in robot-steps per second. Timing lives here, not in tests.

use std::time::Instant;

use crate::error::Result;
use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_record::{DEFAULT_KEYFRAME_EVERY, RecordConfig, Recorder, RerunTarget};

use crate::config::{BenchConfig, Sinks};
use crate::engine;
use crate::thread_cpu::ThreadTimes;

/// One benchmark scene.
#[derive(Clone, Debug)]
pub struct BenchScene {
    /// Number of robots.
    pub robots: u32,
    /// Number of random disc obstacles.
    pub obstacles: u32,
    /// Behaviour table, e.g. `{ type = "go_to_goal" }`.
    pub behaviour: String,
    /// `collision_response`: "block" (robots jam, as real ones would) or "ignore"
    /// (collisions are still detected and counted, robots pass through).
    pub collisions: String,
    /// Robot preset: `disc` (r = 0.2 m, no sonar), `p3dx` (16 sonars) or `amigo` (8).
    pub preset: String,
    /// Which scene the numbers build.
    pub kind: SceneKind,
    /// The scenario's `proximity_horizon` (default: the scenario default, 1 m).
    pub horizon: Option<f64>,
}

/// The layouts `bench` can build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// One robot per 4 m^2 among obstacles of 0.2-0.5 m, dt 0.05 s: with
    /// collisions blocked the swarm jams, the hard case for the response.
    Jammed,
    /// The workload of the hand-written loop in `../shared/anchor-soa`: the
    /// arena side sqrt(N pi / 5) (about 5 robots within 1 m), obstacles of
    /// 0.3 m, robots of 0.18 m at v_max 1 m/s and omega_max 5.236 rad/s,
    /// dt 0.1 s, goal tolerance 0.2 m, a new goal on arrival, no walls.
    Anchor,
}

impl BenchScene {
    /// Scenario text of this scene for `steps` steps.
    pub fn scenario_text(&self, steps: u64) -> String {
        let shape = match self.kind {
            // One robot per 4 m^2 (with at least as many robots as obstacles),
            // obstacles of 0.2 to 0.5 m, robots 0.5 m in from the walls.
            SceneKind::Jammed => Shape {
                prefix: "bench",
                dt: 0.05,
                side: (4.0 * f64::from(self.robots.max(self.obstacles)))
                    .sqrt()
                    .max(10.0)
                    .ceil(),
                walls: true,
                margin: 0.5,
                obstacle_radius: (0.2, 0.5),
                disc_radius: 0.2,
                limits: "",
                redraw_goals: false,
            },
            // Sized for max(robots, 10 x obstacles) robots, so the sonar case
            // (1,000 robots among 1,000 obstacles) keeps the others' obstacle density.
            SceneKind::Anchor => Shape {
                prefix: "anchor",
                dt: 0.1,
                side: (f64::from(self.robots.max(self.obstacles.saturating_mul(10))) * std::f64::consts::PI / 5.0)
                    .sqrt()
                    .max(5.0),
                walls: false,
                margin: 0.0,
                obstacle_radius: (0.3, 0.3),
                disc_radius: 0.18,
                limits: "v_max = 1.0\nomega_max = 5.236\ngoal_tolerance = 0.2\n",
                redraw_goals: true,
            },
        };
        shape.text(self, steps)
    }
}

/// What the scene kinds differ in.
struct Shape {
    prefix: &'static str,
    dt: f64,
    side: f64,
    walls: bool,
    /// Starts and goals keep this far from the arena's edge, m.
    margin: f64,
    /// Obstacle radii are drawn from this range, m.
    obstacle_radius: (f64, f64),
    /// The `disc` preset's radius here, m.
    disc_radius: f64,
    /// More `[defaults]` lines.
    limits: &'static str,
    /// Robots take a new goal on arrival, so the swarm keeps moving.
    redraw_goals: bool,
}

impl Shape {
    fn text(&self, scene: &BenchScene, steps: u64) -> String {
        let side = self.side;
        let obstacles = if scene.obstacles > 0 {
            format!(
                "[[obstacle_groups]]\ntype = \"random_discs\"\ncount = {}\nradius = [{:?}, {:?}]\nmin = [0.0, 0.0]\nmax = [{side}, {side}]\n",
                scene.obstacles, self.obstacle_radius.0, self.obstacle_radius.1
            )
        } else {
            String::new()
        };
        let (low, high) = (self.margin, side - self.margin);
        format!(
            r#"name = "{prefix}_{robots}x{obs}"
seed = 1
dt = {dt:?}
max_steps = {steps}
end_when = "max_steps"
collision_response = "{collisions}"
{horizon}
[arena]
min = [0.0, 0.0]
max = [{side}, {side}]
{walls}
[defaults]
preset = "{preset}"
{radius}{limits}behaviour = {behaviour}

[[robot_groups]]
count = {robots}
layout = {{ type = "random", min = [{low:?}, {low:?}], max = [{high}, {high}] }}
goals = {{ type = "random", min = [{low:?}, {low:?}], max = [{high}, {high}]{on_arrival} }}

{obstacles}"#,
            prefix = self.prefix,
            robots = scene.robots,
            obs = scene.obstacles,
            dt = self.dt,
            behaviour = scene.behaviour,
            collisions = scene.collisions,
            preset = scene.preset,
            radius = if scene.preset == "disc" {
                format!("radius = {:?}\n", self.disc_radius)
            } else {
                String::new()
            },
            limits = self.limits,
            on_arrival = if self.redraw_goals {
                ", on_arrival = \"redraw\""
            } else {
                ""
            },
            walls = if self.walls { "" } else { "walls = false\n" },
            horizon = scene
                .horizon
                .map_or_else(String::new, |h| format!("proximity_horizon = {h:?}\n")),
        )
    }
}

/// Measured throughput of one scene.
#[derive(Clone, Debug)]
pub struct BenchResult {
    /// Number of robots in the scene.
    pub robots: u32,
    /// Steps timed (after the warm-up).
    pub steps: u64,
    /// Wall-clock time of the timed steps, recording included, s.
    pub seconds: f64,
    /// Sizes of the recordings written (0 when not recording).
    pub mcap_bytes: u64,
    /// Size of the Rerun `.rrd` file written, bytes (0 when not recording one).
    pub rrd_bytes: u64,
    /// Sonar rays cast per step (every sonar's every ray; 0 without sonar).
    pub rays_per_step: u64,
    /// Time of the sonar system alone over the same number of steps, s (0 without sonar).
    pub sonar_seconds: f64,
    /// With recording, CPU seconds of the recorder's own threads (its writers)
    /// over those of the threads that step the simulation, up to finishing;
    /// `None` without recording or where the system does not tell.
    pub writer_cpu_share: Option<f64>,
}

impl BenchResult {
    /// Throughput: robots times steps per wall-clock second.
    pub fn robot_steps_per_second(&self) -> f64 {
        f64::from(self.robots) * self.steps as f64 / self.seconds
    }

    /// Sonar rays per second of whole steps (the rest of the step included).
    pub fn rays_per_second(&self) -> f64 {
        self.rays_per_step as f64 * self.steps as f64 / self.seconds
    }

    /// Sonar rays per second of the sonar system alone.
    pub fn sonar_rays_per_second(&self) -> f64 {
        self.rays_per_step as f64 * self.steps as f64 / self.sonar_seconds.max(1e-12)
    }
}

/// Runs `warmup` untimed steps, then times `steps` steps. With `record`, every
/// step also goes to the chosen recordings in that folder (the time includes
/// finalising them), and their sizes are reported.
pub fn measure(
    scene: &BenchScene,
    warmup: u64,
    steps: u64,
    threads: usize,
    record: Option<(&std::path::Path, Sinks)>,
) -> Result<BenchResult> {
    let engine = engine();
    let text = scene.scenario_text(warmup + steps);
    let scenario = engine.parse(&text, "bench", Overrides::default())?;
    let rays_per_step = scenario
        .robots
        .iter()
        .map(|r| r.sonar.len() as u64 * u64::from(r.sonar_model.rays) / u64::from(r.sonar_model.period.max(1)))
        .sum();
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::with_threads(threads))?;
    for _ in 0..warmup {
        sim.step();
    }
    let config = record.map(|(dir, sinks)| RecordConfig {
        mcap: sinks.mcap.then(|| dir.join("bench.mcap")),
        rerun: sinks.rerun.then(|| RerunTarget::Save(dir.join("bench.rrd"))),
        keyframe_every: DEFAULT_KEYFRAME_EVERY,
        resumed_from: None,
    });
    let cpu_before = config.as_ref().and_then(|_| ThreadTimes::now());
    let started = Instant::now();
    let mut recorder = config.as_ref().map(|c| Recorder::start(&mut sim, c)).transpose()?;
    for _ in 0..steps {
        sim.step();
        if let Some(r) = &mut recorder {
            r.record(&mut sim)?;
        }
    }
    let stepping = started.elapsed();
    // Before finishing, while the writers' threads are still there to read,
    // and outside the timed span.
    let writer_cpu_share = cpu_before.and_then(|before| {
        let (simulation, writers) = ThreadTimes::now()?.since(&before);
        (simulation > 0.0).then(|| writers / simulation)
    });
    let finishing = Instant::now();
    let files = recorder.map(|r| r.finish(&mut sim, true)).transpose()?;
    let seconds = (stepping + finishing.elapsed()).as_secs_f64();
    let size = |p: &Option<std::path::PathBuf>| {
        p.as_ref()
            .and_then(|p| std::fs::metadata(p).ok())
            .map_or(0, |m| m.len())
    };
    let (mcap_bytes, rrd_bytes) = files.map_or((0, 0), |f| (size(&f.mcap), size(&f.rrd)));
    // The sonar system alone, on the final state, as many times as steps were timed.
    let mut sonar_seconds = 0.0;
    if rays_per_step > 0 {
        let started = Instant::now();
        for _ in 0..steps {
            sim.world_mut().run_system_cached(swarmsim_core::sensing::read_sonars)?;
        }
        sonar_seconds = started.elapsed().as_secs_f64();
    }
    Ok(BenchResult {
        robots: scene.robots,
        steps,
        seconds,
        mcap_bytes,
        rrd_bytes,
        rays_per_step,
        sonar_seconds,
        writer_cpu_share,
    })
}

/// Steps to time for `robots`: about two million robot-steps, at least 20 steps.
pub fn default_steps(robots: u32) -> u64 {
    (2_000_000 / u64::from(robots.max(1))).clamp(20, 2000)
}

/// One recorded run of `scene` into a scratch folder, removed afterwards.
fn measure_recorded(scene: &BenchScene, config: &BenchConfig, steps: u64, sinks: Sinks) -> Result<BenchResult> {
    let dir = std::env::temp_dir().join(format!("swarmsim-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| crate::error::RunError::output(&dir, e))?;
    let recorded = measure(scene, config.warmup, steps, config.threads, Some((&dir, sinks)));
    let _ = std::fs::remove_dir_all(&dir);
    recorded
}

/// Times every configured scene and prints one table row each.
pub fn run(config: &BenchConfig) -> Result<()> {
    println!(
        "{} scene, threads {}, behaviour {}, {} obstacles, preset {}, collisions {}{}",
        match config.scene {
            SceneKind::Jammed => "jammed",
            SceneKind::Anchor => "anchor",
        },
        config.threads,
        config.behaviour,
        config.obstacles.map_or_else(
            || match config.scene {
                SceneKind::Jammed => "1000".to_owned(),
                SceneKind::Anchor => "robots / 10".to_owned(),
            },
            |n| n.to_string()
        ),
        config.preset,
        config.collisions,
        if config.repeat > 1 {
            format!(", fastest of {} runs each", config.repeat)
        } else {
            String::new()
        }
    );
    let mut header = format!(
        "{:>8}  {:>6}  {:>9}  {:>14}",
        "robots", "steps", "seconds", "robot-steps/s"
    );
    if config.record.is_some() {
        header += &format!(
            "  {:>11}  {:>9}  {:>10}  {:>10}  {:>12}  {:>12}",
            "rec seconds", "overhead", "pair ratio", "writer CPU", "mcap B/r-step", "rrd B/r-step"
        );
    }
    println!("{header}");
    for &robots in &config.robots {
        let obstacles = config.obstacles.unwrap_or(match config.scene {
            SceneKind::Jammed => 1000,
            SceneKind::Anchor => robots / 10,
        });
        let scene = BenchScene {
            robots,
            obstacles,
            behaviour: config.behaviour.clone(),
            collisions: config.collisions.clone(),
            preset: config.preset.clone(),
            kind: config.scene,
            horizon: config.horizon,
        };
        let steps = config.steps.unwrap_or_else(|| default_steps(robots));
        let sinks = config.record;
        let fastest = |best: Option<BenchResult>, next: BenchResult| match best {
            Some(b) if b.seconds <= next.seconds => Some(b),
            _ => Some(next),
        };
        let (mut plain, mut recorded) = (None, None);
        // Each round's recorded time over its own plain one, run just
        // before it: beside the fastest-of ratio, it shows whether the two
        // fastest runs came from minutes of the same host speed.
        let mut pair_ratios = Vec::new();
        let mut writer_shares = Vec::new();
        for _ in 0..config.repeat {
            let this = measure(&scene, config.warmup, steps, config.threads, None)?;
            let plain_seconds = this.seconds;
            plain = fastest(plain, this);
            if let Some(sinks) = sinks {
                let this = measure_recorded(&scene, config, steps, sinks)?;
                pair_ratios.push(this.seconds / plain_seconds.max(1e-12));
                writer_shares.extend(this.writer_cpu_share);
                recorded = fastest(recorded, this);
            }
        }
        let plain = plain.expect("at least one run");
        let mut line = format!(
            "{:>8}  {:>6}  {:>9.3}  {:>14.0}",
            robots,
            plain.steps,
            plain.seconds,
            plain.robot_steps_per_second()
        );
        if plain.rays_per_step > 0 {
            line += &format!(
                "  {:>12.0} rays/s (sonar system alone: {:.0} rays/s)",
                plain.rays_per_second(),
                plain.sonar_rays_per_second()
            );
        }
        if let Some(recorded) = recorded {
            let robot_steps = f64::from(robots) * steps as f64;
            let writer_cpu = if writer_shares.is_empty() {
                "-".to_owned()
            } else {
                format!("{:.2}", median(&mut writer_shares))
            };
            line += &format!(
                "  {:>11.3}  {:>8.2}x  {:>9.2}x  {:>10}  {:>12.1}  {:>12.1}",
                recorded.seconds,
                recorded.seconds / plain.seconds,
                median(&mut pair_ratios),
                writer_cpu,
                recorded.mcap_bytes as f64 / robot_steps,
                recorded.rrd_bytes as f64 / robot_steps
            );
        }
        println!("{line}");
    }
    Ok(())
}

/// The median of `values` (the mean of the middle two when even); NaN when empty.
fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    match values.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => values[n / 2],
        n => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_is_the_middle_value() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    fn scene(kind: SceneKind, robots: u32, obstacles: u32, preset: &str) -> BenchScene {
        BenchScene {
            robots,
            obstacles,
            behaviour: "{ type = \"go_to_goal\" }".into(),
            collisions: "ignore".into(),
            preset: preset.into(),
            kind,
            horizon: Some(0.3),
        }
    }

    #[test]
    fn the_anchor_scene_is_the_anchor_workload() {
        let text = scene(SceneKind::Anchor, 10_000, 1_000, "disc").scenario_text(100);
        // sqrt(10,000 pi / 5) m: about 5 robots within 1 m.
        let side = (10_000.0 * std::f64::consts::PI / 5.0_f64).sqrt();
        assert!((side - 79.266).abs() < 1e-3);
        for line in [
            "dt = 0.1\n".to_owned(),
            "proximity_horizon = 0.3\n".to_owned(),
            format!("max = [{side}, {side}]\nwalls = false\n"),
            "radius = 0.18\nv_max = 1.0\nomega_max = 5.236\ngoal_tolerance = 0.2\n".to_owned(),
            "count = 1000\nradius = [0.3, 0.3]\n".to_owned(),
            format!("layout = {{ type = \"random\", min = [0.0, 0.0], max = [{side}, {side}] }}"),
        ] {
            assert!(text.contains(&line), "missing {line:?} in\n{text}");
        }
        let engine = crate::engine();
        let scenario = engine.parse(&text, "anchor", Default::default()).unwrap();
        assert_eq!(scenario.robots.len(), 10_000);
        // Goals are re-drawn on arrival over the whole arena, so the swarm keeps moving.
        assert!(text.contains("on_arrival = \"redraw\""), "{text}");
        let redraw = scenario.robots[0].goal_redraw.expect("a goal that moves on");
        assert!((redraw.area.max.x - side).abs() < 1e-9 && redraw.area.min.x == 0.0);
        // The sonar case keeps the others' obstacle density: 1,000 robots in the 10,000-robot arena.
        let sonar = scene(SceneKind::Anchor, 1_000, 1_000, "p3dx").scenario_text(100);
        assert!(sonar.contains(&format!("max = [{side}, {side}]")), "{sonar}");
        assert!(!sonar.contains("radius = 0.18"), "the p3dx preset keeps its own body");
    }

    #[test]
    fn the_jammed_scene_has_one_robot_per_4_square_metres_and_walls() {
        let text = scene(SceneKind::Jammed, 10_000, 1_000, "disc").scenario_text(100);
        for line in [
            "dt = 0.05\n",
            "max = [200, 200]\n\n[defaults]",
            "radius = 0.2\nbehaviour",
            "radius = [0.2, 0.5]",
            "min = [0.5, 0.5], max = [199.5, 199.5]",
        ] {
            assert!(text.contains(line), "missing {line:?} in\n{text}");
        }
    }
}
