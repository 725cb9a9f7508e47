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
        if self.all_discs {
            b.disc_centres.push_row(origins.iter().copied());
        } else {
            b.disc_centres
                .push_row((0..n).filter(|&k| is_disc(k)).map(|k| origins[k]));
            b.outlines.push_row(
                (0..n)
                    .filter(|&k| !is_disc(k))
                    .map(|k| ring(&scene::outline(&footprint(k), position(k), r.heading[k]))),
            );
        }
        b.heading_origins.push_row(origins.iter().copied());
        b.heading_vectors
            .push_row((r.heading.iter().zip(&r.id)).map(|(&h, &id)| self.headings.arrow(id as usize, h)));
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
        let ids = &frame.robots.id;
        self.trails.add(frame.step, ids, positions);
        if frame.step.is_multiple_of(TRAIL_EVERY) {
            // The kept points go again only when a trail has changed, which
            // grows rarer as the trails thin; each robot's tip, from its last
            // kept point to where it is now, goes every time. Together they
            // draw one strip from the start to the robot.
            if self.trails.take_change() {
                self.log_strips(
                    "world/trails",
                    ids.iter().map(|&id| self.trails.kept(id).iter().copied()),
                )?;
            }
            let tips = ids.iter().zip(positions).map(|(&id, &now)| self.trails.tip(id, now));
            self.log_strips("world/trail_tips", tips)?;
        }
        Ok(())
    }

    /// One strip per robot, in the trails' colour and width.
    fn log_strips(&self, path: &str, strips: impl IntoIterator<Item = impl IntoIterator<Item = Vec2>>) -> Result<()> {
        let strips = rerun::LineStrips2D {
            strips: Some(columns::strips_batch(strips, rerun::LineStrips2D::descriptor_strips())),
            ..rerun::LineStrips2D::update_fields()
        };
        self.rec
            .log(path, &strips.with_colors([[60u8, 140, 230, 110]]).with_radii([0.01]))
            .map_err(rerun_error)
    }
}

/// Each robot's heading arrow, by id, with the heading it was worked out
/// for: a robot that has not turned since keeps its arrow. In a jammed swarm
/// nearly every robot keeps it, and working the arrows out again was a fifth
/// of the logger's time.
pub(super) struct HeadingArrows {
    length: Vec<f32>,
    heading_bits: Vec<u64>,
    arrow: Vec<Vec2>,
}

impl HeadingArrows {
    /// `lengths`: each robot's arrow length, m, by id.
    pub(super) fn new(lengths: impl Iterator<Item = f32>) -> Self {
        let length: Vec<f32> = lengths.collect();
        let n = length.len();
        // A NaN heading's arrow is NaN, so the cache starts out true.
        Self {
            length,
            heading_bits: vec![f64::NAN.to_bits(); n],
            arrow: vec![Vec2::NAN; n],
        }
    }

    /// The arrow of robot `id` at `heading`.
    pub(super) fn arrow(&mut self, id: usize, heading: f64) -> Vec2 {
        let bits = heading.to_bits();
        if self.heading_bits[id] != bits {
            self.heading_bits[id] = bits;
            self.arrow[id] = direction(heading) * self.length[id];
        }
        self.arrow[id]
    }
}

/// A heading's unit vector to a picture's (`f32`) precision: a polynomial on
/// the heading's nearest quarter turn, a few times cheaper than the `f64`
/// sine and cosine, and the same bits on every machine.
fn direction(heading: f64) -> Vec2 {
    use std::f64::consts::FRAC_PI_2;
    if !heading.is_finite() {
        return Vec2::NAN;
    }
    let quarter = swarmsim_core::math::round(heading / FRAC_PI_2);
    // Within an eighth of a turn of zero, where the series below are good to 3e-8.
    let r = (heading - quarter * FRAC_PI_2) as f32;
    let r2 = r * r;
    let s = r * (1.0 + r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 / 362_880.0))));
    let c = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 / 40320.0)));
    // Turned by the quarter turns with selects, not a branch: neighbouring
    // robots' quarters differ at random, and a mispredicted branch cost more
    // than the series.
    let q = (quarter as i64).rem_euclid(4);
    let (x, y) = if q & 1 == 0 { (c, s) } else { (-s, c) };
    let half_turn = if q & 2 == 0 { 1.0 } else { -1.0 };
    Vec2::new(x * half_turn, y * half_turn)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pictures_direction_is_the_headings_unit_vector_to_f32_precision() {
        for k in -20_000..=20_000 {
            let heading = f64::from(k) * 0.000_314_159 * 7.3;
            let exact = swarmsim_core::geometry::unit(heading);
            let d = direction(heading);
            assert!(
                (f64::from(d.x) - exact.x).abs() < 3e-7 && (f64::from(d.y) - exact.y).abs() < 3e-7,
                "{heading}: {d} against {exact}"
            );
        }
        assert!(direction(f64::NAN).is_nan());
    }

    #[test]
    fn a_kept_arrow_is_the_one_its_heading_gives() {
        let mut arrows = HeadingArrows::new([0.5f32, 2.0].into_iter());
        for (id, heading) in [(0, 0.3), (0, 0.3), (1, 0.3), (0, 1.2), (0, 0.3), (1, -2.5), (1, -2.5)] {
            let expected = direction(heading) * [0.5f32, 2.0][id];
            assert_eq!(arrows.arrow(id, heading), expected, "robot {id} at {heading}");
        }
        assert!(arrows.arrow(1, f64::NAN).is_nan());
        assert!(arrows.arrow(1, f64::NAN).is_nan());
        assert_eq!(arrows.arrow(1, 0.0), Vec2::new(2.0, 0.0));
    }
}
