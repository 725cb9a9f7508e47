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
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use glam::{DVec2, Vec2};
use rerun::{RecordingStream, RecordingStreamBuilder, TimeColumn};

use super::frame::StepFrame;
use super::scene::{self, SceneInfo};
use crate::error::{EngineError, Result};
use crate::geometry::ObstacleShape;
use crate::hashing::{StableHasher, hash_str};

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
/// Trails are re-sent every this many steps.
const TRAIL_EVERY: u64 = 20;
/// Longest trail kept per robot (older points are thinned out, never dropped at the start).
const TRAIL_POINTS: usize = 128;
/// Trail points re-sent per update across the whole swarm: big swarms get
/// shorter (coarser) trails, so trails cost about as much as the bodies.
const TRAIL_BUDGET: usize = 32_000;
/// Shortest trail a robot gets, however big the swarm.
const MIN_TRAIL_POINTS: usize = 16;
/// Scalar columns are flushed after this many steps.
const SERIES_BLOCK: usize = 256;
/// Robot bodies are sent as columns of about this many instances (a few
/// steps of a big swarm, more of a small one), at most [`MAX_BODY_STEPS`] steps.
const BODY_BLOCK_INSTANCES: usize = 65_536;
const MAX_BODY_STEPS: usize = 64;

const METRICS: [&str; 4] = ["distance_travelled", "clearance", "danger_index", "speed"];

enum Message {
    Frame(Arc<StepFrame>),
    Finish,
}

pub struct RerunSink {
    sender: Option<SyncSender<Message>>,
    worker: Option<JoinHandle<Result<()>>>,
}

/// A stable recording id: the same scenario text and seed give the same id.
pub fn recording_id(scenario_text: &str, seed: u64) -> String {
    let h = StableHasher::new(seed).write_u64(hash_str(scenario_text)).finish();
    format!("swarmsim-{h:016x}")
}

fn rerun_error(e: impl std::fmt::Display) -> EngineError {
    EngineError::Recording(format!("rerun: {e}"))
}

impl RerunSink {
    pub fn create(target: &RerunTarget, scene: Arc<SceneInfo>, recording_id: String, horizon: f64) -> Result<Self> {
        let builder = RecordingStreamBuilder::new("swarmsim")
            .recording_id(recording_id)
            // A fixed start time keeps the properties chunk the same on every run.
            .recording_name(scene.name.clone())
            .send_properties(true)
            .recording_started(0_i64)
            .with_blueprint(default_blueprint())
            .batcher_config(rerun::log::ChunkBatcherConfig {
                flush_tick: std::time::Duration::MAX,
                flush_num_rows: 4096,
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            });
        let rec = match target {
            RerunTarget::Save(path) => builder.save(path),
            RerunTarget::Spawn => builder.spawn(),
            RerunTarget::Connect(url) => builder.connect_grpc_opts(url.clone()),
        }
        .map_err(rerun_error)?;
        rec.set_log_time_enabled(false);
        let (sender, receiver) = sync_channel(32);
        let worker = std::thread::Builder::new()
            .name("rerun-writer".into())
            .spawn(move || {
                let result = Logger::new(rec.clone(), scene, horizon).run(receiver);
                // Dropping the last handle writes the file's footer.
                rec.disconnect();
                result
            })
            .map_err(|e| EngineError::Recording(format!("cannot start the Rerun writer: {e}")))?;
        Ok(Self {
            sender: Some(sender),
            worker: Some(worker),
        })
    }

    pub fn write_frame(&mut self, frame: Arc<StepFrame>) -> Result<()> {
        let delivered = self
            .sender
            .as_ref()
            .is_some_and(|s| s.send(Message::Frame(frame)).is_ok());
        if delivered {
            Ok(())
        } else {
            self.join()
                .and(Err(EngineError::Recording("the Rerun writer stopped".into())))
        }
    }

    fn join(&mut self) -> Result<()> {
        if let Some(sender) = self.sender.take() {
            let _ = sender.send(Message::Finish);
        }
        match self.worker.take() {
            Some(w) => w
                .join()
                .map_err(|_| EngineError::Recording("the Rerun writer panicked".into()))?,
            None => Ok(()),
        }
    }

    pub fn finish(mut self) -> Result<()> {
        self.join()
    }
}

impl Drop for RerunSink {
    fn drop(&mut self) {
        let _ = self.join();
    }
}

/// The layout a recording opens with: the world large on the left (rooted at
/// `/` so the y-up flip on `world` applies), plots and the event log on the
/// right, and the time cursor following the newest step.
fn default_blueprint() -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, TextLogView, TimePanel, TimeSeriesView, Vertical};
    let plots = Vertical::new([
        TimeSeriesView::new("swarm").with_origin("/metrics/swarm").into(),
        TimeSeriesView::new("clearance (m)")
            .with_origin("/metrics/clearance")
            .into(),
        TimeSeriesView::new("speed (m/s)").with_origin("/metrics/speed").into(),
        TextLogView::new("events").with_origin("/events").into(),
    ]);
    let root = Horizontal::new([
        Spatial2DView::new("world")
            .with_origin("/")
            .with_contents(["/world/**"])
            .into(),
        plots.into(),
    ])
    .with_column_shares([2.5, 1.0]);
    Blueprint::new(root).with_auto_views(false).with_time_panel(
        TimePanel::new()
            .with_timeline("step")
            .with_play_state(rerun::blueprint::components::PlayState::Following),
    )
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
    scene: Arc<SceneInfo>,
    horizon: f64,
    trails: Vec<Vec<Vec2>>,
    trail_stride: Vec<u64>,
    /// Points per trail before it is thinned.
    trail_points: usize,
    /// Steps of the buffered scalar series.
    series_times: Timeline,
    /// series[metric][robot] values for the current block.
    series: Vec<Vec<Vec<f64>>>,
    aggregates: Vec<(String, Vec<f64>)>,
    bodies: BodyBlock,
    /// Steps per body block.
    body_steps: usize,
    /// Robot colours as last sent (they change only when a robot arrives or halts).
    colours_sent: Option<Vec<[u8; 4]>>,
    /// By robot id: drawn as a disc (else as an outline). Footprints never change.
    is_disc: Vec<bool>,
}

/// The steps of a block of buffered rows, as Rerun time columns.
#[derive(Default)]
struct Timeline {
    steps: Vec<i64>,
    times: Vec<f64>,
}

impl Timeline {
    fn push(&mut self, frame: &StepFrame) {
        self.steps.push(frame.step as i64);
        self.times.push(frame.time);
    }

    fn len(&self) -> usize {
        self.steps.len()
    }

    fn columns(&self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_sequence("step", self.steps.iter().copied()),
            TimeColumn::new_duration_secs("sim_time", self.times.iter().copied()),
        ]
    }

    fn clear(&mut self) {
        self.steps.clear();
        self.times.clear();
    }
}

/// One component's instances, row after row, with each row's length.
struct Rows<T> {
    lengths: Vec<usize>,
    values: Vec<T>,
}

impl<T> Default for Rows<T> {
    fn default() -> Self {
        Self {
            lengths: Vec::new(),
            values: Vec::new(),
        }
    }
}

impl<T> Rows<T> {
    fn push_row(&mut self, row: impl IntoIterator<Item = T>) {
        let before = self.values.len();
        self.values.extend(row);
        self.lengths.push(self.values.len() - before);
    }

    /// The buffered values and their row lengths, leaving the buffer empty
    /// with room for as many again (blocks are all about the same size, and
    /// growing one from nothing reallocates it a dozen times).
    fn take(&mut self) -> (Vec<T>, Vec<usize>) {
        let values = Vec::with_capacity(self.values.len());
        let lengths = Vec::with_capacity(self.lengths.len());
        (
            std::mem::replace(&mut self.values, values),
            std::mem::replace(&mut self.lengths, lengths),
        )
    }
}

/// Robot bodies and headings of the last few steps, sent together as one
/// chunk per entity: no batcher row per step, and the colour column only at
/// the steps where a colour changed (sizes never change: they are static).
#[derive(Default)]
struct BodyBlock {
    steps: Timeline,
    disc_centres: Rows<Vec2>,
    outlines: Rows<Vec<Vec2>>,
    heading_origins: Rows<Vec2>,
    heading_vectors: Rows<Vec2>,
    colour_steps: Timeline,
    disc_colours: Rows<[u8; 4]>,
    outline_colours: Rows<[u8; 4]>,
    heading_colours: Rows<[u8; 4]>,
}

impl BodyBlock {
    fn send(&mut self, rec: &RecordingStream) -> Result<()> {
        if self.steps.len() > 0 {
            let times = self.steps.columns();
            let (centres, lengths) = self.disc_centres.take();
            if !centres.is_empty() {
                let discs = rerun::Ellipses2D {
                    centers: Some(vec2_batch(&centres, rerun::Ellipses2D::descriptor_centers())),
                    ..rerun::Ellipses2D::update_fields()
                };
                send_block(rec, DISCS, &times, discs.columns(lengths))?;
            }
            let (strips, lengths) = self.outlines.take();
            if !strips.is_empty() {
                let outlines = rerun::LineStrips2D::update_fields().with_strips(strips);
                send_block(rec, BODIES, &times, outlines.columns(lengths))?;
            }
            let (origins, lengths) = self.heading_origins.take();
            let (vectors, _) = self.heading_vectors.take();
            let headings = rerun::Arrows2D {
                origins: Some(vec2_batch(&origins, rerun::Arrows2D::descriptor_origins())),
                vectors: Some(vec2_batch(&vectors, rerun::Arrows2D::descriptor_vectors())),
                ..rerun::Arrows2D::update_fields()
            };
            send_block(rec, HEADINGS, &times, headings.columns(lengths))?;
            self.steps.clear();
        }
        if self.colour_steps.len() > 0 {
            let times = self.colour_steps.columns();
            // Each archetype's own colour component, so its visualiser finds it.
            let (colours, lengths) = self.disc_colours.take();
            if !colours.is_empty() {
                let discs = rerun::Ellipses2D::update_fields().with_colors(colours);
                send_block(rec, DISCS, &times, discs.columns(lengths))?;
            }
            let (colours, lengths) = self.outline_colours.take();
            if !colours.is_empty() {
                let outlines = rerun::LineStrips2D::update_fields().with_colors(colours);
                send_block(rec, BODIES, &times, outlines.columns(lengths))?;
            }
            let (colours, lengths) = self.heading_colours.take();
            let headings = rerun::Arrows2D::update_fields().with_colors(colours);
            send_block(rec, HEADINGS, &times, headings.columns(lengths))?;
            self.colour_steps.clear();
        }
        Ok(())
    }
}

/// Sends one block of columns for `path`, rows at `times`.
fn send_block(
    rec: &RecordingStream,
    path: &str,
    times: &[TimeColumn; 2],
    columns: rerun::SerializationResult<impl Iterator<Item = rerun::SerializedComponentColumn>>,
) -> Result<()> {
    rec.send_columns(path, times.clone(), columns.map_err(rerun_error)?)
        .map_err(rerun_error)
}

/// `points` as a Rerun 2D-vector component, built straight from the floats
/// (Rerun's own conversion goes point by point through options, which is most
/// of the cost of logging a big swarm's bodies).
fn vec2_batch(points: &[Vec2], descriptor: rerun::ComponentDescriptor) -> rerun::SerializedComponentBatch {
    use rerun::external::arrow::array::{FixedSizeListArray, Float32Array};
    use rerun::external::arrow::datatypes::DataType;
    let DataType::FixedSizeList(field, 2) = <rerun::components::Position2D as rerun::Loggable>::arrow_datatype() else {
        unreachable!("Rerun's 2D vectors are fixed-size lists of two floats");
    };
    let values = Float32Array::from_iter_values(points.iter().flat_map(|p| [p.x, p.y]));
    let array = FixedSizeListArray::new(field, 2, Arc::new(values), None);
    rerun::SerializedComponentBatch::new(Arc::new(array), descriptor)
}

const DISCS: &str = "world/robots/discs";
const BODIES: &str = "world/robots/bodies";
const HEADINGS: &str = "world/robots/headings";

impl Logger {
    fn new(rec: RecordingStream, scene: Arc<SceneInfo>, horizon: f64) -> Self {
        let n = scene.robots.len();
        let per_robot = n.min(MAX_ROBOT_SERIES);
        Self {
            rec,
            horizon,
            trails: vec![Vec::new(); n],
            trail_stride: vec![1; n],
            trail_points: (TRAIL_BUDGET / n.max(1)).clamp(MIN_TRAIL_POINTS, TRAIL_POINTS),
            series_times: Timeline::default(),
            series: vec![vec![Vec::new(); per_robot]; METRICS.len()],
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
            body_steps: (BODY_BLOCK_INSTANCES / n.max(1)).clamp(1, MAX_BODY_STEPS),
            colours_sent: None,
            is_disc: (scene.robots.iter())
                .map(|r| matches!(r.footprint, crate::components::Footprint::Disc { .. }))
                .collect(),
            scene,
        }
    }

    fn run(mut self, receiver: Receiver<Message>) -> Result<()> {
        self.log_static()?;
        for message in receiver {
            match message {
                Message::Frame(frame) => self.log_frame(&frame)?,
                Message::Finish => break,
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
        if at_end || self.series_times.len() >= SERIES_BLOCK {
            self.flush_series()?;
        }
        Ok(())
    }

    fn log_static(&self) -> Result<()> {
        let rec = &self.rec;
        // Rerun's 2D views draw +y downwards; flip the world so it reads like a map.
        rec.log_static("world", &rerun::Transform3D::from_scale((1.0, -1.0, 1.0)))
            .map_err(rerun_error)?;
        rec.log_static(
            "world/arena",
            &rerun::LineStrips2D::new([ring(&self.scene.arena_ring())])
                .with_colors([scene::ARENA_COLOR])
                .with_radii([0.02]),
        )
        .map_err(rerun_error)?;
        let mut points = Vec::new();
        let mut discs = (Vec::new(), Vec::new());
        let mut outlines = Vec::new();
        for shape in &self.scene.obstacles {
            match shape {
                ObstacleShape::Point(p) => points.push(v2(*p)),
                ObstacleShape::Disc { centre, radius } => {
                    discs.0.push(v2(*centre));
                    discs.1.push(Vec2::splat(*radius as f32));
                }
                ObstacleShape::Polygon(r) => outlines.push(ring(r)),
                ObstacleShape::Segment(a, b) => outlines.push(vec![v2(*a), v2(*b)]),
            }
        }
        let gray = [scene::OBSTACLE_COLOR];
        if !points.is_empty() {
            rec.log_static(
                "world/obstacles/points",
                &rerun::Points2D::new(points).with_radii([0.05]).with_colors(gray),
            )
            .map_err(rerun_error)?;
        }
        if !discs.0.is_empty() {
            rec.log_static(
                "world/obstacles/discs",
                &rerun::Ellipses2D::from_centers_and_half_sizes(discs.0, discs.1)
                    .with_colors(gray)
                    .with_line_radii([0.03]),
            )
            .map_err(rerun_error)?;
        }
        if !outlines.is_empty() {
            rec.log_static(
                "world/obstacles/shapes",
                &rerun::LineStrips2D::new(outlines).with_colors(gray).with_radii([0.03]),
            )
            .map_err(rerun_error)?;
        }
        // Goals are unlabelled: a robot's name label sits on its goal once it arrives.
        let goals: Vec<Vec2> = self.scene.robots.iter().filter_map(|r| r.goal.map(v2)).collect();
        if !goals.is_empty() {
            let g = rerun::Points2D::new(goals)
                .with_radii([0.06])
                .with_colors([scene::GOAL_COLOR]);
            rec.log_static("world/goals", &g).map_err(rerun_error)?;
        }
        for name in METRICS {
            rec.log_static(format!("metrics/{name}"), &rerun::SeriesLines::new())
                .map_err(rerun_error)?;
        }
        // Body sizes and line widths never change: static, so no step repeats them.
        let half_sizes: Vec<Vec2> = (self.scene.robots.iter())
            .filter_map(|r| match r.footprint {
                crate::components::Footprint::Disc { radius } => Some(Vec2::splat(radius as f32)),
                _ => None,
            })
            .collect();
        if !half_sizes.is_empty() {
            let sizes = rerun::Ellipses2D::update_fields()
                .with_half_sizes(half_sizes)
                .with_line_radii([0.02]);
            rec.log_static(DISCS, &sizes).map_err(rerun_error)?;
        }
        rec.log_static(BODIES, &rerun::LineStrips2D::update_fields().with_radii([0.02]))
            .map_err(rerun_error)?;
        Ok(())
    }

    fn log_frame(&mut self, frame: &StepFrame) -> Result<()> {
        let rec = &self.rec;
        rec.set_time_sequence("step", frame.step as i64);
        rec.set_duration_secs("sim_time", frame.time);
        let r = &frame.robots;
        let n = r.len();
        let footprint = |k: usize| self.scene.robots[r.id[k] as usize].footprint;
        let is_disc = |k: usize| self.is_disc[r.id[k] as usize];
        let position = |k: usize| DVec2::new(r.x[k], r.y[k]);
        let origins: Vec<Vec2> = (0..n).map(|k| v2(position(k))).collect();
        // Discs as ellipses (centre; the sizes are static), rectangles as closed outlines.
        let b = &mut self.bodies;
        b.steps.push(frame);
        b.disc_centres
            .push_row((0..n).filter(|&k| is_disc(k)).map(|k| origins[k]));
        b.outlines.push_row(
            (0..n)
                .filter(|&k| !is_disc(k))
                .map(|k| ring(&scene::outline(&footprint(k), position(k), r.heading[k]))),
        );
        b.heading_origins.push_row(origins.iter().copied());
        b.heading_vectors
            .push_row((0..n).map(|k| v2(crate::geometry::unit(r.heading[k]) * footprint(k).circumradius() * 1.3)));
        let colours: Vec<[u8; 4]> = (0..n).map(|k| SceneInfo::robot_color(frame, k)).collect();
        if self.colours_sent.as_ref() != Some(&colours) {
            b.colour_steps.push(frame);
            b.disc_colours
                .push_row((0..n).filter(|&k| is_disc(k)).map(|k| colours[k]));
            b.outline_colours
                .push_row((0..n).filter(|&k| !is_disc(k)).map(|k| colours[k]));
            b.heading_colours.push_row(colours.iter().copied());
            self.colours_sent = Some(colours);
        }
        if n <= 20 {
            let labels = r.id.iter().map(|&id| self.scene.robots[id as usize].name.clone());
            rec.log(
                "world/robots/names",
                &rerun::Points2D::new(origins.clone())
                    .with_radii([0.01])
                    .with_labels(labels),
            )
            .map_err(rerun_error)?;
        }
        self.log_trails(frame, &origins)?;
        self.log_layers(frame)?;
        for (name, value) in &frame.metrics {
            if value.is_finite() {
                self.rec
                    .log(format!("metrics/swarm/{name}"), &rerun::Scalars::single(*value))
                    .map_err(rerun_error)?;
            }
        }
        for event in &frame.events {
            let level = if event.kind == "collision" {
                rerun::TextLogLevel::WARN
            } else {
                rerun::TextLogLevel::INFO
            };
            self.rec
                .log("events", &rerun::TextLog::new(event.text.clone()).with_level(level))
                .map_err(rerun_error)?;
        }
        self.buffer_series(frame);
        if self.bodies.steps.len() >= self.body_steps {
            self.send_columns(false)?;
        }
        Ok(())
    }

    fn log_trails(&mut self, frame: &StepFrame, positions: &[Vec2]) -> Result<()> {
        for (k, &id) in frame.robots.id.iter().enumerate() {
            let i = id as usize;
            if frame.step.is_multiple_of(self.trail_stride[i]) {
                self.trails[i].push(positions[k]);
                if self.trails[i].len() >= self.trail_points {
                    // Thin to every other point and halve the sampling rate from now on.
                    let thinned: Vec<Vec2> = self.trails[i].iter().step_by(2).copied().collect();
                    self.trails[i] = thinned;
                    self.trail_stride[i] *= 2;
                }
            }
        }
        if frame.step.is_multiple_of(TRAIL_EVERY) {
            let strips = frame.robots.id.iter().enumerate().map(|(k, &id)| {
                let mut t = self.trails[id as usize].clone();
                t.push(positions[k]);
                t
            });
            self.rec
                .log(
                    "world/trails",
                    &rerun::LineStrips2D::new(strips)
                        .with_colors([[60u8, 140, 230, 110]])
                        .with_radii([0.01]),
                )
                .map_err(rerun_error)?;
        }
        Ok(())
    }

    fn log_layers(&self, frame: &StepFrame) -> Result<()> {
        for (name, layer) in &frame.layers.0 {
            let base = format!("world/layers/{name}");
            let (o, v, c): (Vec<Vec2>, Vec<Vec2>, Vec<[u8; 4]>) = layer
                .arrows
                .iter()
                .map(|(o, v, c)| (v2(*o), v2(*v), *c))
                .fold((vec![], vec![], vec![]), |mut acc, x| {
                    acc.0.push(x.0);
                    acc.1.push(x.1);
                    acc.2.push(x.2);
                    acc
                });
            self.rec
                .log(
                    format!("{base}/arrows"),
                    &rerun::Arrows2D::from_vectors(v).with_origins(o).with_colors(c),
                )
                .map_err(rerun_error)?;
            let strips = layer.strips.iter().map(|(p, closed, _)| {
                if *closed {
                    ring(p)
                } else {
                    p.iter().map(|x| v2(*x)).collect()
                }
            });
            let colors = layer.strips.iter().map(|(_, _, c)| *c);
            self.rec
                .log(
                    format!("{base}/lines"),
                    &rerun::LineStrips2D::new(strips).with_colors(colors).with_radii([0.01]),
                )
                .map_err(rerun_error)?;
            let points = rerun::Points2D::new(layer.points.iter().map(|(p, _, _)| v2(*p)))
                .with_radii(layer.points.iter().map(|(_, r, _)| *r as f32))
                .with_colors(layer.points.iter().map(|(_, _, c)| *c));
            self.rec.log(format!("{base}/points"), &points).map_err(rerun_error)?;
        }
        Ok(())
    }

    fn buffer_series(&mut self, frame: &StepFrame) {
        let r = &frame.robots;
        self.series_times.push(frame);
        let clamp = |c: f64| if c.is_finite() { c } else { self.horizon };
        for k in 0..r.len().min(MAX_ROBOT_SERIES) {
            let values = [
                r.path_length[k],
                clamp(r.clearance[k]),
                if r.min_clearance[k].is_finite() {
                    1.0 / r.min_clearance[k].max(1e-6)
                } else {
                    0.0
                },
                r.v[k].abs(),
            ];
            for (m, value) in values.into_iter().enumerate() {
                self.series[m][k].push(value);
            }
        }
        let n = r.len().max(1) as f64;
        let aggregates = [
            r.v.iter().map(|v| v.abs()).sum::<f64>() / n,
            r.reached.iter().filter(|x| **x).count() as f64,
            r.collisions.iter().map(|c| f64::from(*c)).sum(),
            r.clearance.iter().map(|c| clamp(*c)).fold(self.horizon, f64::min),
        ];
        for (slot, value) in self.aggregates.iter_mut().zip(aggregates) {
            slot.1.push(value);
        }
    }

    fn flush_series(&mut self) -> Result<()> {
        if self.series_times.len() == 0 {
            return Ok(());
        }
        let time_columns = || self.series_times.columns();
        for (m, metric) in METRICS.iter().enumerate() {
            for (k, values) in self.series[m].iter_mut().enumerate() {
                let path = format!("metrics/{metric}/{}", self.scene.robots[k].name);
                let columns = rerun::Scalars::new(values.drain(..))
                    .columns_of_unit_batches()
                    .map_err(rerun_error)?;
                self.rec
                    .send_columns(path, time_columns(), columns)
                    .map_err(rerun_error)?;
            }
        }
        for (name, values) in &mut self.aggregates {
            let columns = rerun::Scalars::new(values.drain(..))
                .columns_of_unit_batches()
                .map_err(rerun_error)?;
            self.rec
                .send_columns(format!("metrics/{name}"), time_columns(), columns)
                .map_err(rerun_error)?;
        }
        self.series_times.clear();
        Ok(())
    }
}

/// Default `.rrd` path beside an `.mcap`.
pub fn rrd_beside(mcap: &Path) -> PathBuf {
    mcap.with_extension("rrd")
}
