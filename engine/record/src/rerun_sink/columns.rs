//! Column buffers: rows of a block of steps, sent to Rerun as columns.

use glam::Vec2;
use rerun::{RecordingStream, TimeColumn};

use super::*;

/// The steps of a block of buffered rows, as Rerun time columns.
#[derive(Default)]
pub(super) struct Timeline {
    pub(super) steps: Vec<i64>,
    pub(super) times: Vec<f64>,
}

impl Timeline {
    pub(super) fn push(&mut self, frame: &StepFrame) {
        self.steps.push(frame.step as i64);
        self.times.push(frame.time);
    }

    pub(super) fn len(&self) -> usize {
        self.steps.len()
    }

    pub(super) fn columns(&self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_sequence("step", self.steps.iter().copied()),
            TimeColumn::new_duration_secs("sim_time", self.times.iter().copied()),
        ]
    }

    pub(super) fn clear(&mut self) {
        self.steps.clear();
        self.times.clear();
    }
}

/// One component's instances, row after row, with each row's length.
pub(super) struct Rows<T> {
    pub(super) lengths: Vec<usize>,
    pub(super) values: Vec<T>,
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
    pub(super) fn push_row(&mut self, row: impl IntoIterator<Item = T>) {
        let before = self.values.len();
        self.values.extend(row);
        self.lengths.push(self.values.len() - before);
    }

    /// The buffered values and their row lengths, leaving the buffer empty
    /// with room for as many again (blocks are all about the same size, and
    /// growing one from nothing reallocates it a dozen times).
    pub(super) fn take(&mut self) -> (Vec<T>, Vec<usize>) {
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
pub(super) struct BodyBlock {
    pub(super) steps: Timeline,
    pub(super) disc_centres: Rows<Vec2>,
    pub(super) outlines: Rows<Vec<Vec2>>,
    pub(super) heading_origins: Rows<Vec2>,
    pub(super) heading_vectors: Rows<Vec2>,
    pub(super) colour_steps: Timeline,
    pub(super) disc_colours: Rows<[u8; 4]>,
    pub(super) outline_colours: Rows<[u8; 4]>,
    pub(super) heading_colours: Rows<[u8; 4]>,
}

impl BodyBlock {
    pub(super) fn send(&mut self, rec: &RecordingStream) -> Result<()> {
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

/// The events of the last few steps, a row each (rows of one step share its
/// time), sent as one chunk: a crowded swarm has hundreds of contacts a
/// step, and a row apiece through Rerun's batcher cost more than the bodies.
#[derive(Default)]
pub(super) struct EventBlock {
    steps: Timeline,
    texts: Vec<String>,
    levels: Vec<rerun::components::TextLogLevel>,
}

impl EventBlock {
    pub(super) fn push(&mut self, frame: &StepFrame) {
        for event in &frame.events {
            self.steps.push(frame);
            self.texts.push(event.text.clone());
            self.levels.push(if scene::is_warning(event) {
                rerun::TextLogLevel::WARN.into()
            } else {
                rerun::TextLogLevel::INFO.into()
            });
        }
    }

    pub(super) fn send(&mut self, rec: &RecordingStream) -> Result<()> {
        if self.texts.is_empty() {
            return Ok(());
        }
        let log = rerun::TextLog::update_fields()
            .with_many_text(self.texts.drain(..))
            .with_many_level(self.levels.drain(..));
        send_block(rec, EVENTS, &self.steps.columns(), log.columns_of_unit_batches())?;
        self.steps.clear();
        Ok(())
    }
}

/// Sends one block of columns for `path`, rows at `times`.
pub(super) fn send_block(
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
pub(super) fn vec2_batch(points: &[Vec2], descriptor: rerun::ComponentDescriptor) -> rerun::SerializedComponentBatch {
    let array = vec2_array(points.iter().flat_map(|p| [p.x, p.y]).collect());
    rerun::SerializedComponentBatch::new(Arc::new(array), descriptor)
}

/// Interleaved x, y floats as Rerun's 2D-vector arrow array.
fn vec2_array(xy: Vec<f32>) -> rerun::external::arrow::array::FixedSizeListArray {
    use rerun::external::arrow::array::{FixedSizeListArray, Float32Array};
    use rerun::external::arrow::datatypes::DataType;
    let DataType::FixedSizeList(field, 2) = <rerun::components::Position2D as rerun::Loggable>::arrow_datatype() else {
        unreachable!("Rerun's 2D vectors are fixed-size lists of two floats");
    };
    FixedSizeListArray::new(field, 2, Arc::new(Float32Array::from(xy)), None)
}

/// Line strips (each a run of points) as a Rerun strips component, built
/// straight from the floats like [`vec2_batch`]: Rerun's own conversion of a
/// swarm's trails cost about a fifth of our logger's time.
pub(super) fn strips_batch(
    strips: impl IntoIterator<Item = impl IntoIterator<Item = Vec2>>,
    descriptor: rerun::ComponentDescriptor,
) -> rerun::SerializedComponentBatch {
    use rerun::external::arrow::array::ListArray;
    use rerun::external::arrow::buffer::OffsetBuffer;
    use rerun::external::arrow::datatypes::DataType;
    let DataType::List(strip) = <rerun::components::LineStrip2D as rerun::Loggable>::arrow_datatype() else {
        unreachable!("Rerun's line strips are lists of 2D vectors");
    };
    let mut values = Vec::new();
    let mut ends = vec![0i32];
    for points in strips {
        values.extend(points.into_iter().flat_map(|p| [p.x, p.y]));
        ends.push((values.len() / 2) as i32);
    }
    let array = ListArray::new(
        strip,
        OffsetBuffer::new(ends.into()),
        Arc::new(vec2_array(values)),
        None,
    );
    rerun::SerializedComponentBatch::new(Arc::new(array), descriptor)
}
