//! The Rerun recorder: the viewing record of a run.
//!
//! Timelines `step` (sequence) and `sim_time` (duration) only; the wall-clock
//! `log_time` is switched off and the recording id comes from the scenario and
//! seed, so two runs of one seed compare equal with `rerun rrd compare`.
//! Everything is logged from one background thread (Rerun's time cursor is
//! per thread), a whole swarm per archetype per step; per-robot scalar series
//! are buffered and sent as columns.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DVec2, Vec2};
use rerun::{RecordingStream, RecordingStreamBuilder};
use rrd_file::{RrdFile, RrdFileSink};

use crate::SharedFrame;
use crate::error::{RecordError, Result};
use crate::scene::{self, SceneInfo};
use crate::worker::{Messages, Worker};
use swarmsim_core::capture::frame::StepFrame;

mod blueprint;
mod columns;
mod layers;
mod robots;
mod rrd_file;
mod series;
mod static_scene;
mod trails;

use blueprint::default_blueprint;
use columns::{BodyBlock, EventBlock, Timeline};
use swarmsim_core::geometry::ObstacleShape;
use swarmsim_core::hashing::{StableHasher, hash_str};
use trails::{TRAIL_EVERY, Trails};

/// Where the Rerun record goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RerunTarget {
    /// Write an `.rrd` file.
    Save(PathBuf),
    /// Start a viewer (the `rerun` binary on PATH) and stream to it.
    Spawn,
    /// Stream to a running viewer at this URL (`rerun+http://127.0.0.1:9876/proxy` by default).
    Connect(String),
}

/// Per-robot scalar series are logged for at most this many robots; swarm aggregates always.
pub const MAX_ROBOT_SERIES: usize = 64;
/// Scalar columns are flushed after this many steps.
const SERIES_BLOCK: usize = 256;
/// Robot bodies are sent as columns of about this many instances (a few
/// steps of a big swarm, more of a small one), at most [`MAX_BODY_STEPS`] steps.
const BODY_BLOCK_INSTANCES: usize = 65_536;
const MAX_BODY_STEPS: usize = 64;

/// Runs of up to this many steps end their `.rrd` with Rerun's footer, a
/// manifest of every chunk that the encoder keeps in memory until the end
/// (about 1.5 KB a step at 200 robots). Longer runs leave it out, so a long
/// recording's memory stays flat; the viewer reads the file either way.
pub const FOOTER_MAX_STEPS: u64 = 20_000;

const METRICS: [&str; 4] = ["distance_travelled", "clearance", "danger_index", "speed"];

enum Message {
    Frame(Arc<SharedFrame>),
}

/// Logs one run to Rerun on a background thread.
pub struct RerunSink {
    worker: Worker<Message>,
}

/// A stable recording id: the same scenario text and seed give the same id.
pub fn recording_id(scenario_text: &str, seed: u64) -> String {
    let h = StableHasher::new(seed).write_u64(hash_str(scenario_text)).finish();
    format!("swarmsim-{h:016x}")
}

fn rerun_error(e: impl std::error::Error + Send + Sync + 'static) -> RecordError {
    RecordError::rerun(e)
}

impl RerunSink {
    /// Opens the Rerun stream to `target` as `recording_id` and starts its logging thread;
    /// clearances with nothing within `horizon` (m) are logged as `horizon`.
    pub fn create(target: &RerunTarget, scene: Arc<SceneInfo>, recording_id: String, horizon: f64) -> Result<Self> {
        let builder = RecordingStreamBuilder::new("swarmsim")
            .recording_id(recording_id)
            // A fixed start time keeps the properties chunk the same on every run.
            .recording_name(scene.name.clone())
            .send_properties(true)
            .recording_started(0_i64)
            .with_blueprint(default_blueprint())
            // Chunks end only where the logger flushes (every body block) or at
            // 4,096 rows: never on a clock, and never on Rerun's estimate of a
            // row's bytes, which differs between runs of one seed.
            .batcher_config(rerun::log::ChunkBatcherConfig {
                flush_tick: std::time::Duration::MAX,
                flush_num_rows: 4096,
                flush_num_bytes: u64::MAX,
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            });
        let (rec, file) = match target {
            RerunTarget::Save(path) => {
                let file = RrdFile::create(path, scene.max_steps <= FOOTER_MAX_STEPS)?;
                let rec = builder.buffered().map_err(rerun_error)?;
                rec.set_sink(Box::new(RrdFileSink(file.clone())));
                (rec, Some(file))
            }
            RerunTarget::Spawn => (builder.spawn().map_err(rerun_error)?, None),
            RerunTarget::Connect(url) => (builder.connect_grpc_opts(url.clone()).map_err(rerun_error)?, None),
        };
        rec.set_log_time_enabled(false);
        let worker = Worker::start("Rerun", move |receiver| {
            let result = Logger::new(rec.clone(), scene, horizon, file).run(receiver);
            // Dropping the last handle writes the file's footer.
            rec.disconnect();
            result
        })?;
        Ok(Self { worker })
    }

    /// Queues a step for logging.
    pub fn write_frame(&mut self, frame: Arc<SharedFrame>) -> Result<()> {
        self.worker.send(Message::Frame(frame))
    }

    /// Hands every queued step to the logger now.
    pub fn flush(&mut self) -> Result<()> {
        self.worker.flush()
    }

    /// Logs what is queued, sends the last columns and closes the stream.
    pub fn finish(mut self) -> Result<()> {
        self.worker.join()
    }
}

impl Drop for RerunSink {
    fn drop(&mut self) {
        let _ = self.worker.join();
    }
}

fn v2(p: DVec2) -> Vec2 {
    p.as_vec2()
}

fn ring(points: &[DVec2]) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = points.iter().map(|p| v2(*p)).collect();
    if let Some(first) = out.first().copied() {
        out.push(first);
    }
    out
}

struct Logger {
    rec: RecordingStream,
    /// The `.rrd` being written, when saving to one.
    file: Option<Arc<RrdFile>>,
    /// The last step logged.
    step: u64,
    scene: Arc<SceneInfo>,
    horizon: f64,
    trails: Trails,
    /// Steps of the buffered scalar series.
    series_times: Timeline,
    /// Robots with their own series (the lowest ids, at most [`MAX_ROBOT_SERIES`]).
    series_robots: usize,
    /// series[metric]: the current block's values, step after step, one per series robot.
    series: Vec<Vec<f64>>,
    aggregates: Vec<(String, Vec<f64>)>,
    bodies: BodyBlock,
    /// The events since the last block, sent with the bodies.
    events: EventBlock,
    /// Steps per body block.
    body_steps: usize,
    /// Robot colours as last sent (they change only when a robot arrives or halts).
    colours_sent: Option<Vec<[u8; 4]>>,
    /// The moving goals as last logged.
    goals_sent: Option<(Vec<f64>, Vec<f64>)>,
    /// By robot id: drawn as a disc (else as an outline). Footprints never change.
    is_disc: Vec<bool>,
    /// Whether every robot is a disc (no outlines to sort out).
    all_discs: bool,
    /// By robot id: its heading arrow as last worked out.
    headings: robots::HeadingArrows,
}

const DISCS: &str = "world/robots/discs";
const BODIES: &str = "world/robots/bodies";
const EVENTS: &str = "events";
const HEADINGS: &str = "world/robots/headings";

impl Logger {
    fn new(rec: RecordingStream, scene: Arc<SceneInfo>, horizon: f64, file: Option<Arc<RrdFile>>) -> Self {
        let n = scene.robots.len();
        let per_robot = n.min(MAX_ROBOT_SERIES);
        let is_disc: Vec<bool> = (scene.robots.iter())
            .map(|r| matches!(r.footprint, swarmsim_core::components::Footprint::Disc { .. }))
            .collect();
        Self {
            rec,
            file,
            step: 0,
            horizon,
            trails: Trails::new(n),
            series_times: Timeline::default(),
            series_robots: per_robot,
            series: vec![Vec::new(); METRICS.len()],
            aggregates: [
                "swarm/mean_speed",
                "swarm/reached",
                "swarm/collisions",
                "swarm/min_clearance",
            ]
            .iter()
            .map(|n| (n.to_string(), Vec::new()))
            .collect(),
            bodies: BodyBlock::default(),
            events: EventBlock::default(),
            body_steps: (BODY_BLOCK_INSTANCES / n.max(1)).clamp(1, MAX_BODY_STEPS),
            colours_sent: None,
            goals_sent: None,
            all_discs: is_disc.iter().all(|&d| d),
            is_disc,
            headings: robots::HeadingArrows::new(
                scene.robots.iter().map(|r| (r.footprint.circumradius() * 1.3) as f32),
            ),
            scene,
        }
    }

    fn run(mut self, receiver: Messages<Message>) -> Result<()> {
        let logged = self.log_all(receiver);
        // A failed file write explains any error that follows it.
        if let Some(file) = &self.file {
            file.check(self.step)?;
        }
        logged?;
        match &self.file {
            Some(file) => file.finish(self.step),
            None => Ok(()),
        }
    }

    fn log_all(&mut self, receiver: Messages<Message>) -> Result<()> {
        self.log_static()?;
        // The queue closes when the sink finishes or is dropped.
        for Message::Frame(frame) in receiver {
            self.step = frame.step;
            self.log_frame(&frame)?;
            if let Some(file) = &self.file {
                file.check(frame.step)?;
            }
        }
        self.send_columns(true)?;
        self.rec.flush_blocking().map_err(rerun_error)
    }

    /// Sends the buffered columns (bodies; series too when their block is
    /// full or at the end). Rows logged so far are flushed to the sink first:
    /// columns go straight to the sink while rows pass through Rerun's
    /// batcher thread, so without the flush the two would interleave in the
    /// file by thread timing, and two runs of one seed would differ in order.
    fn send_columns(&mut self, at_end: bool) -> Result<()> {
        self.rec.flush_blocking().map_err(rerun_error)?;
        self.bodies.send(&self.rec)?;
        self.events.send(&self.rec)?;
        if at_end || self.series_times.len() >= SERIES_BLOCK {
            self.flush_series()?;
        }
        Ok(())
    }
}

/// Default `.rrd` path beside an `.mcap`.
pub fn rrd_beside(mcap: &Path) -> PathBuf {
    mcap.with_extension("rrd")
}
