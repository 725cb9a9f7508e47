//! The MCAP recorder: the full-fidelity record of a run.
//!
//! Channels:
//! - `/world/state` (CBOR, schemaless): every step's [`StepFrame`]. CBOR keeps
//!   every f64 bit-exact, is self-describing (Python's `cbor2` reads it with no
//!   schema file) and costs one pass to write. Between keyframe steps a
//!   frame's robot columns are stored as a difference from the previous
//!   step's (`xor_base` names that step): only the robots that changed, their
//!   values XORed with the step before's.
//! - `/world/keyframe` (CBOR): the restorable state every `keyframe_every` steps.
//! - `/scene` (`foxglove.SceneUpdate`, protobuf): arena, obstacles, goals,
//!   robot bodies and headings, and behaviours' layers.
//! - `/tf` (`foxglove.FrameTransforms`, protobuf): `world` -> `robot_<id>`.
//! - `/events` (`foxglove.Log`, protobuf): goal reached, collisions, mode switches.
//!
//! The protobuf schemas are the descriptor sets Foxglove's SDK ships.
//!
//! Log times are simulation time (step x dt), never the wall clock, and the
//! writer runs zstd single-threaded, so the bytes depend only on the run.
//! Writing happens on a thread of its own; the file is written as
//! `<name>.mcap.partial` and renamed when finalised.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};

use super::foxglove::{self as fg, MESSAGE_ENCODING};
use super::scene::SceneInfo;
use crate::SharedFrame;
use crate::error::{RecordError, Result};
use crate::worker::{Messages, Worker};
use swarmsim_core::capture::difference::Differences;
use swarmsim_core::capture::frame::StoredFrame;
use swarmsim_core::capture::keyframe::Keyframe;

/// Channel of every step's [`StepFrame`] (CBOR).
pub const STATE_TOPIC: &str = "/world/state";
/// Channel of the restorable keyframes (CBOR).
pub const KEYFRAME_TOPIC: &str = "/world/keyframe";
/// Channel of the scene drawing (`foxglove.SceneUpdate`).
pub const SCENE_TOPIC: &str = "/scene";
/// Channel of the robot frame transforms (`foxglove.FrameTransforms`).
pub const TF_TOPIC: &str = "/tf";
/// Channel of the run's events (`foxglove.Log`).
pub const EVENTS_TOPIC: &str = "/events";
/// Metadata record names.
pub const RUN_METADATA: &str = "swarmsim.run";
/// The metadata record written at finish: whether the run completed, its steps and its final state hash.
pub const RESULT_METADATA: &str = "swarmsim.result";
/// The recording format this build writes: the layout of every channel and
/// record, and what the state hash covers. It changes whenever that layout
/// does; [`OLDEST_READ_FORMAT`] says how far back this build still reads. The
/// engine version (`engine_version`) is recorded beside it for information only.
pub const FORMAT_VERSION: u32 = 3;
/// The oldest recording format this build still reads and replays. A
/// format-1 file lists every robot in a difference, which the same reading undoes.
pub const OLDEST_READ_FORMAT: u32 = 1;
/// Attachment holding the exact scenario text.
pub const SCENARIO_ATTACHMENT: &str = "scenario.toml";

/// Run facts stored in the `swarmsim.run` metadata record.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunInfo {
    /// The scenario's name.
    pub scenario_name: String,
    /// The scenario file name as given.
    pub scenario_file: String,
    /// The run's seed.
    pub seed: u64,
    /// The scenario's step limit.
    pub max_steps: u64,
    /// Set when this recording continues another from a step.
    pub resumed_from: Option<crate::Resumed>,
}

impl RunInfo {
    fn metadata(&self, dt: f64, keyframe_every: u64) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("format_version".into(), FORMAT_VERSION.to_string());
        m.insert("engine_version".into(), env!("CARGO_PKG_VERSION").into());
        m.insert("scenario_name".into(), self.scenario_name.clone());
        m.insert("scenario_file".into(), self.scenario_file.clone());
        m.insert("seed".into(), self.seed.to_string());
        m.insert("max_steps".into(), self.max_steps.to_string());
        m.insert("dt".into(), format!("{dt:?}"));
        m.insert("keyframe_every".into(), keyframe_every.to_string());
        if let Some(resumed) = &self.resumed_from {
            m.insert("resumed_from".into(), resumed.step.to_string());
            if let Some(parent) = &resumed.parent {
                m.insert("parent_recording".into(), parent.clone());
            }
        }
        m
    }
}

/// Nanoseconds of simulation time at the end of `step`.
pub fn sim_nanos(step: u64, dt: f64) -> u64 {
    (step as f64 * dt * 1e9).round() as u64
}

enum Message {
    Frame(Arc<SharedFrame>),
    Keyframe(Box<Keyframe>),
    Finish {
        complete: bool,
        steps: u64,
        final_hash: u64,
    },
}

/// How every swarmsim MCAP is written (a recovered file too): zstd chunks of
/// 1 MiB, compressed on the writer's own thread so the bytes depend only on
/// the run.
pub(crate) fn write_options() -> WriteOptions {
    WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .compression_threads(0)
        // zstd level 1: twice the speed of the default for a few per cent more bytes.
        .compression_level(1)
        .chunk_size(Some(1 << 20))
        .library(concat!("swarmsim/", env!("CARGO_PKG_VERSION")))
}

/// Writes one run's MCAP on a background thread.
pub struct McapSink {
    worker: Worker<Message>,
    partial: PathBuf,
    path: PathBuf,
}

impl McapSink {
    /// Creates `path` (as `path.partial` until finished) and writes the header,
    /// metadata and scenario attachment.
    pub fn create(
        path: &Path,
        scene: Arc<SceneInfo>,
        run: RunInfo,
        scenario_text: String,
        keyframe_every: u64,
    ) -> Result<Self> {
        let partial = path.with_extension("mcap.partial");
        let file = File::create(&partial).map_err(|e| io_error(&partial, e))?;
        let mut writer = write_options()
            .create(BufWriter::new(file))
            .map_err(|e| mcap_error(&partial, e))?;
        let channels = Channels::add(&mut writer).map_err(|e| mcap_error(&partial, e))?;
        writer
            .write_metadata(&Metadata {
                name: RUN_METADATA.into(),
                metadata: run.metadata(scene.dt, keyframe_every),
            })
            .map_err(|e| mcap_error(&partial, e))?;
        writer
            .attach(&Attachment {
                log_time: 0,
                create_time: 0,
                name: SCENARIO_ATTACHMENT.into(),
                media_type: "application/toml".into(),
                data: std::borrow::Cow::Owned(scenario_text.into_bytes()),
            })
            .map_err(|e| mcap_error(&partial, e))?;
        let worker_path = partial.clone();
        let worker = Worker::start("MCAP", move |receiver| {
            write_loop(writer, channels, scene, receiver, &worker_path, keyframe_every)
        })?;
        Ok(Self {
            worker,
            partial,
            path: path.to_owned(),
        })
    }

    /// Queues one step's frame for writing.
    pub fn write_frame(&mut self, frame: Arc<SharedFrame>) -> Result<()> {
        self.worker.send(Message::Frame(frame))
    }

    /// Hands every queued message to the writer now.
    pub fn flush(&mut self) -> Result<()> {
        self.worker.flush()
    }

    /// Queues a keyframe for writing and hands it over at once: a killed run
    /// keeps what the writer has written through at its last keyframe.
    pub fn write_keyframe(&mut self, keyframe: Keyframe) -> Result<()> {
        self.worker.send(Message::Keyframe(Box::new(keyframe)))?;
        self.worker.flush()
    }

    /// Writes the result record and the summary, and renames the file into place.
    pub fn finish(mut self, complete: bool, steps: u64, final_hash: u64) -> Result<PathBuf> {
        self.worker.send(Message::Finish {
            complete,
            steps,
            final_hash,
        })?;
        self.worker.join()?;
        std::fs::rename(&self.partial, &self.path).map_err(|e| io_error(&self.path, e))?;
        Ok(self.path.clone())
    }
}

impl Drop for McapSink {
    /// A sink dropped without `finish` (an error elsewhere) still closes a readable file.
    fn drop(&mut self) {
        // Joining twice is a no-op, so a finished sink's drop does nothing.
        let _ = self.worker.join();
    }
}

fn io_error(path: &Path, source: std::io::Error) -> RecordError {
    RecordError::Io {
        path: path.to_owned(),
        source,
    }
}

fn mcap_error(path: &Path, source: mcap::McapError) -> RecordError {
    match source {
        // The file system's own words ("No space left on device"), not the crate's summary.
        mcap::McapError::Io(source) => io_error(path, source),
        source => RecordError::Mcap {
            path: path.to_owned(),
            source,
        },
    }
}

struct Channels {
    state: u16,
    keyframe: u16,
    scene: u16,
    tf: u16,
    events: u16,
}

impl Channels {
    fn add(w: &mut Writer<BufWriter<File>>) -> mcap::McapResult<Self> {
        let none = BTreeMap::new();
        let mut add_schema = |s: foxglove::Schema| w.add_schema(&s.name, &s.encoding, &s.data);
        let scene_schema = add_schema(fg::schema::<fg::SceneUpdate>())?;
        let tf_schema = add_schema(fg::schema::<fg::FrameTransforms>())?;
        let log_schema = add_schema(fg::schema::<fg::Log>())?;
        Ok(Self {
            state: w.add_channel(0, STATE_TOPIC, "cbor", &none)?,
            keyframe: w.add_channel(0, KEYFRAME_TOPIC, "cbor", &none)?,
            scene: w.add_channel(scene_schema, SCENE_TOPIC, MESSAGE_ENCODING, &none)?,
            tf: w.add_channel(tf_schema, TF_TOPIC, MESSAGE_ENCODING, &none)?,
            events: w.add_channel(log_schema, EVENTS_TOPIC, MESSAGE_ENCODING, &none)?,
        })
    }
}

/// Picture bytes held before they are written out even without a keyframe.
const HELD_PICTURE_BYTES: usize = 4 << 20;

/// The picture messages (`/scene`, `/tf`) since the last keyframe, held to be
/// written together in chunks of their own. Interleaved with the state
/// messages, each scene update sits about a chunk away from the one before
/// it, out of zstd's reach: at 1,000 robots the two kinds mixed took 1.7
/// times as long to compress, into twice the bytes, as each kind on its own.
#[derive(Default)]
struct HeldPictures {
    messages: Vec<(u16, u64, Vec<u8>)>,
    bytes: usize,
    /// The longest message held so far on each channel: a new one is
    /// encoded into that much room, so it is neither grown nor copied.
    longest: BTreeMap<u16, usize>,
}

impl HeldPictures {
    /// Holds the message `encode` writes.
    fn hold(&mut self, channel: u16, time: u64, encode: impl FnOnce(&mut Vec<u8>)) {
        let longest = self.longest.entry(channel).or_default();
        let mut data = Vec::with_capacity(*longest);
        encode(&mut data);
        *longest = (*longest).max(data.len());
        self.hold_once(channel, time, data);
    }

    /// Holds a message sent once (the static scene), whose length does not
    /// set the room of the channel's later messages.
    fn hold_once(&mut self, channel: u16, time: u64, data: Vec<u8>) {
        self.bytes += data.len();
        self.messages.push((channel, time, data));
    }

    /// Closes the chunk in progress and writes the held messages after it.
    fn write<W: std::io::Write + std::io::Seek>(
        &mut self,
        w: &mut Writer<W>,
        put: &mut impl FnMut(&mut Writer<W>, u16, u64, &[u8]) -> mcap::McapResult<()>,
    ) -> mcap::McapResult<()> {
        if self.messages.is_empty() {
            return Ok(());
        }
        w.flush()?;
        for (channel, time, data) in self.messages.drain(..) {
            put(w, channel, time, &data)?;
        }
        self.bytes = 0;
        Ok(())
    }
}

/// How far the writer got, for the error that stops it.
#[derive(Default)]
struct Progress {
    /// The step being written.
    step: u64,
    /// The last keyframe written through to the file.
    flushed: Option<u64>,
}

/// Writes every message it receives; a failure (a full disk, say) stops it
/// with an error naming the file, the step and what is safely written.
fn write_loop(
    w: Writer<BufWriter<File>>,
    ch: Channels,
    scene: Arc<SceneInfo>,
    receiver: Messages<Message>,
    path: &Path,
    keyframe_every: u64,
) -> Result<()> {
    let mut progress = Progress::default();
    write_messages(w, ch, scene, receiver, path, keyframe_every, &mut progress).map_err(|source| RecordError::Stopped {
        path: path.to_owned(),
        step: progress.step,
        flushed: progress.flushed,
        source: Box::new(source),
    })
}

fn write_messages(
    mut w: Writer<BufWriter<File>>,
    ch: Channels,
    scene: Arc<SceneInfo>,
    receiver: Messages<Message>,
    path: &Path,
    keyframe_every: u64,
    progress: &mut Progress,
) -> Result<()> {
    let err = |e: mcap::McapError| mcap_error(path, e);
    let mut sequence = 0u32;
    let mut put = |w: &mut Writer<BufWriter<File>>, channel: u16, time: u64, data: &[u8]| {
        sequence = sequence.wrapping_add(1);
        w.write_to_known_channel(
            &MessageHeader {
                channel_id: channel,
                sequence,
                log_time: time,
                publish_time: time,
            },
            data,
        )
    };
    let mut buffer = Vec::with_capacity(1 << 16);
    let mut pictures = HeldPictures::default();
    let mut bodies = fg::PrimitiveFields::default();
    let mut wrote_static = false;
    let visual_every = scene.visual_every();
    let mut last_step = 0;
    let mut previous: Option<Arc<SharedFrame>> = None;
    // The stored differences, one step's at a time, in buffers kept between steps.
    let mut differences = Differences::default();
    for message in receiver {
        match message {
            Message::Frame(frame) => {
                let time = sim_nanos(frame.step, scene.dt);
                last_step = frame.step;
                progress.step = frame.step;
                // Stored whole at keyframe steps, so a reader can start there.
                let difference = previous
                    .as_ref()
                    .filter(|p| p.step + 1 == frame.step && !frame.step.is_multiple_of(keyframe_every))
                    .and_then(|p| {
                        let robots = match frame.changed_since(p.step) {
                            Some(rows) => differences.between_rows(&frame.robots, &p.robots, rows),
                            None => differences.between(&frame.robots, &p.robots),
                        };
                        Some((robots?, p.step))
                    });
                let stored = match difference {
                    Some((robots, base)) => StoredFrame::new(&frame, robots, Some(base)),
                    None => StoredFrame::new(&frame, &frame.robots, None),
                };
                buffer.clear();
                ciborium::into_writer(&stored, &mut buffer)
                    .map_err(|source| RecordError::Encode { what: "state", source })?;
                put(&mut w, ch.state, time, &buffer).map_err(err)?;
                let stamp = fg::time_from_nanos(time);
                if !wrote_static {
                    let mut data = Vec::new();
                    fg::encode_scene_update(scene.static_update(stamp), &mut data);
                    pictures.hold_once(ch.scene, time, data);
                    wrote_static = true;
                }
                if frame.step.is_multiple_of(visual_every) {
                    pictures.hold(ch.scene, time, |data| {
                        scene.encode_dynamic_update(&frame, stamp, &mut bodies, data);
                    });
                    let tf = scene.transforms(&frame, stamp);
                    pictures.hold(ch.tf, time, |data| {
                        fg::encode(&tf, data);
                    });
                }
                if pictures.bytes >= HELD_PICTURE_BYTES {
                    pictures.write(&mut w, &mut put).map_err(err)?;
                }
                for event in &frame.events {
                    let log = fg::Log {
                        timestamp: Some(stamp),
                        level: if super::scene::is_warning(event) {
                            fg::LogLevel::Warning
                        } else {
                            fg::LogLevel::Info
                        } as i32,
                        message: event.text.clone(),
                        name: format!("robot_{}", event.robot),
                        file: String::new(),
                        line: 0,
                    };
                    put(&mut w, ch.events, time, fg::encode(&log, &mut buffer)).map_err(err)?;
                }
                previous = Some(frame);
            }
            Message::Keyframe(keyframe) => {
                pictures.write(&mut w, &mut put).map_err(err)?;
                buffer.clear();
                ciborium::into_writer(&*keyframe, &mut buffer).map_err(|source| RecordError::Encode {
                    what: "keyframe",
                    source,
                })?;
                put(&mut w, ch.keyframe, sim_nanos(keyframe.step, scene.dt), &buffer).map_err(err)?;
                // The chunk ends with the keyframe and goes to the file: a
                // killed run loses at most the steps since its last keyframe.
                w.flush().map_err(err)?;
                progress.flushed = Some(keyframe.step);
            }
            Message::Finish {
                complete,
                steps,
                final_hash,
            } => {
                pictures.write(&mut w, &mut put).map_err(err)?;
                let mut m = BTreeMap::new();
                m.insert("complete".into(), complete.to_string());
                m.insert("steps".into(), steps.max(last_step).to_string());
                m.insert("final_hash".into(), format!("{final_hash:016x}"));
                w.write_metadata(&Metadata {
                    name: RESULT_METADATA.into(),
                    metadata: m,
                })
                .map_err(err)?;
                break;
            }
        }
    }
    // Reached on Finish, or when the sink was dropped: either way close a valid file.
    pictures.write(&mut w, &mut put).map_err(err)?;
    w.finish().map_err(err)?;
    let mut inner = w.into_inner();
    std::io::Write::flush(&mut inner).map_err(|e| io_error(path, e))?;
    Ok(())
}
