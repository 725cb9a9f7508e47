//! The plotted series: per-robot measures and swarm aggregates, sent as columns.
//! Each per-robot measure is one entity whose rows hold a value per robot
//! (one line each, named by `SeriesLines`): a block is one chunk per measure,
//! not one per robot and measure, and Rerun's encoder pays per chunk.

use super::*;

impl Logger {
    pub(super) fn buffer_series(&mut self, frame: &StepFrame) {
        let r = &frame.robots;
        self.series_times.push(frame);
        let clamp = |c: f64| if c.is_finite() { c } else { self.horizon };
        for k in 0..self.series_robots.min(r.len()) {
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
            for (series, value) in self.series.iter_mut().zip(values) {
                series.push(value);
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

    pub(super) fn flush_series(&mut self) -> Result<()> {
        if self.series_times.len() == 0 {
            return Ok(());
        }
        let time_columns = || self.series_times.columns();
        let rows = self.series_times.len();
        for (metric, values) in METRICS.iter().zip(&mut self.series) {
            if values.len() != rows * self.series_robots || values.is_empty() {
                // Robots are never removed, so every row holds a value per
                // series robot; a block that does not is dropped, not misdrawn.
                values.clear();
                continue;
            }
            let columns = rerun::Scalars::new(values.drain(..))
                .columns(std::iter::repeat_n(self.series_robots, rows))
                .map_err(rerun_error)?;
            self.rec
                .send_columns(format!("metrics/{metric}"), time_columns(), columns)
                .map_err(rerun_error)?;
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
