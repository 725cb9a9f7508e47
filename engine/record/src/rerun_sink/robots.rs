//! The robots every step: bodies, headings and colours, and their trails.

use glam::Vec2;

use super::*;

impl Logger {
    pub(super) fn log_frame(&mut self, frame: &StepFrame) -> Result<()> {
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
        b.heading_vectors.push_row(
            (0..n).map(|k| v2(swarmsim_core::geometry::unit(r.heading[k]) * footprint(k).circumradius() * 1.3)),
        );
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
        // Goals that move on arrival: logged when one moves (and on the first frame).
        let goals_now = (&r.goal_x, &r.goal_y);
        if !r.goal_x.is_empty() && self.goals_sent.as_ref().map(|(x, y)| (x, y)) != Some(goals_now) {
            let goals = (r.goal_x.iter().zip(&r.goal_y))
                .filter(|(x, _)| x.is_finite())
                .map(|(&x, &y)| v2(DVec2::new(x, y)));
            rec.log(
                "world/goals",
                &rerun::Points2D::new(goals)
                    .with_radii([0.06])
                    .with_colors([scene::GOAL_COLOR]),
            )
            .map_err(rerun_error)?;
            self.goals_sent = Some((r.goal_x.clone(), r.goal_y.clone()));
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
        self.events.push(frame);
        self.buffer_series(frame);
        if self.bodies.steps.len() >= self.body_steps {
            self.send_columns(false)?;
        }
        Ok(())
    }

    pub(super) fn log_trails(&mut self, frame: &StepFrame, positions: &[Vec2]) -> Result<()> {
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
}
