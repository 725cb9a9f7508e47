//! The `.rrd` of an optimisation: every iteration's particles in parameter
//! space and in objective space, the current front, and the best values as
//! time series, on an `iteration` timeline.

use std::path::Path;

use crate::error::Result;
use swarmsim_optimise::IterationView;
use swarmsim_record::RecordError;

use super::problem::PARAMETERS;

pub struct OptimisationRecord {
    rec: rerun::RecordingStream,
    /// Whether objective vectors start with the scalar fitness (PSO).
    scalar: bool,
}

fn rerun_error(e: impl std::error::Error + Send + Sync + 'static) -> RecordError {
    RecordError::rerun(e)
}

impl OptimisationRecord {
    pub fn create(path: &Path, recording_id: String, scalar: bool) -> Result<Self> {
        let rec = rerun::RecordingStreamBuilder::new("swarmsim_tune")
            .recording_id(recording_id)
            .recording_started(0_i64)
            // Chunks close on row counts, never on a timer, so two identical
            // tunes write the same chunks whatever the machine's pace.
            .batcher_config(rerun::log::ChunkBatcherConfig {
                flush_tick: std::time::Duration::MAX,
                flush_num_rows: 4096,
                ..rerun::log::ChunkBatcherConfig::DEFAULT
            })
            .save(path)
            .map_err(rerun_error)?;
        rec.set_log_time_enabled(false);
        let record = Self { rec, scalar };
        record.log_static()?;
        Ok(record)
    }

    fn log_static(&self) -> Result<()> {
        for series in ["best/f1_path", "best/f2_danger", "best/fitness"] {
            self.rec
                .log_static(
                    series,
                    &rerun::SeriesLines::new().with_names([series.trim_start_matches("best/")]),
                )
                .map_err(rerun_error)?;
            self.rec.flush_blocking().map_err(rerun_error)?;
        }
        self.rec
            .log_static(
                "parameters",
                &rerun::TextDocument::new(format!(
                    "Particles in parameter space: 3-D axes (k, p, q), 2-D axes (c, rho0).\nSearch box: {}",
                    PARAMETERS
                        .iter()
                        .map(|(n, lo, hi)| format!("{n} in [{lo}, {hi}]"))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
            )
            .map_err(rerun_error)?;
        // One flush per entity, as in `put`.
        Ok(self.rec.flush_blocking().map_err(rerun_error)?)
    }

    /// Logs one iteration.
    pub fn log(&self, view: &IterationView) -> Result<()> {
        let rec = &self.rec;
        rec.set_time_sequence("iteration", view.iteration as i64);
        let offset = usize::from(self.scalar);
        let objective_point = |f: &[f64]| -> Option<[f32; 2]> {
            let (a, b) = (f.get(offset)?, f.get(offset + 1)?);
            (a.is_finite() && b.is_finite()).then_some([*a as f32, *b as f32])
        };
        let swarm: Vec<[f32; 2]> = view.objectives.iter().filter_map(|f| objective_point(f)).collect();
        self.put(
            "objective_space/particles",
            &rerun::Points2D::new(swarm)
                .with_radii([rerun::Radius::new_ui_points(3.0)])
                .with_colors([rerun::Color::from_rgb(90, 140, 220)]),
        )?;
        let k_p_q: Vec<[f32; 3]> = view
            .positions
            .iter()
            .map(|x| [x[0] as f32, x[1] as f32, x[2] as f32])
            .collect();
        self.put(
            "parameter_space/k_p_q",
            &rerun::Points3D::new(k_p_q).with_radii([rerun::Radius::new_ui_points(3.0)]),
        )?;
        let c_rho0: Vec<[f32; 2]> = view.positions.iter().map(|x| [x[3] as f32, x[4] as f32]).collect();
        self.put(
            "parameter_space/c_rho0",
            &rerun::Points2D::new(c_rho0).with_radii([rerun::Radius::new_ui_points(3.0)]),
        )?;
        if !self.scalar {
            let mut front: Vec<[f32; 2]> = view.best.iter().filter_map(|s| objective_point(&s.f)).collect();
            front.sort_by(|a, b| a[0].total_cmp(&b[0]));
            self.put(
                "objective_space/front",
                &rerun::Points2D::new(front.clone())
                    .with_radii([rerun::Radius::new_ui_points(4.0)])
                    .with_colors([rerun::Color::from_rgb(230, 80, 60)]),
            )?;
            self.put(
                "objective_space/front_line",
                &rerun::LineStrips2D::new([front]).with_colors([rerun::Color::from_rgb(230, 80, 60)]),
            )?;
        }
        // Best values: PSO's best point; for MOPSO the front's lowest f1 + f2.
        let best = view
            .best
            .iter()
            .filter_map(|s| objective_point(&s.f))
            .min_by(|a, b| (a[0] + a[1]).total_cmp(&(b[0] + b[1])));
        if let Some([f1, f2]) = best.map(|p| [f64::from(p[0]), f64::from(p[1])]) {
            self.put("best/f1_path", &rerun::Scalars::single(f1))?;
            self.put("best/f2_danger", &rerun::Scalars::single(f2))?;
            self.put("best/fitness", &rerun::Scalars::single(f1 + f2))?;
        }
        Ok(())
    }

    /// Logs one entity's rows and flushes them: each becomes a chunk of its
    /// own at once, so the file's chunks come in log order on every run (the
    /// batcher would otherwise emit several entities' chunks in its own order).
    fn put(&self, path: &str, archetype: &impl rerun::AsComponents) -> Result<()> {
        self.rec.log(path, archetype).map_err(rerun_error)?;
        Ok(self.rec.flush_blocking().map_err(rerun_error)?)
    }

    pub fn finish(self) -> Result<()> {
        Ok(self.rec.flush_blocking().map_err(rerun_error)?)
    }
}
