//! The scene drawn once: arena, obstacles, goals and robot sizes.

use glam::Vec2;

use super::*;

impl Logger {
    pub(super) fn log_static(&self) -> Result<()> {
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
        // One line per series robot in each measure's plot, named after the robot.
        let names = (self.scene.robots.iter().take(self.series_robots)).map(|r| r.name.clone());
        let lines = rerun::SeriesLines::new().with_names(names);
        for name in METRICS {
            rec.log_static(format!("metrics/{name}"), &lines).map_err(rerun_error)?;
        }
        // Body sizes and line widths never change: static, so no step repeats them.
        let half_sizes: Vec<Vec2> = (self.scene.robots.iter())
            .filter_map(|r| match r.footprint {
                swarmsim_core::components::Footprint::Disc { radius } => Some(Vec2::splat(radius as f32)),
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
}
