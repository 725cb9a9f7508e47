//! Checks across robots: overlapping starts and repeated names.

use super::*;

impl Checker<'_> {
    pub(super) fn check_overlaps(&mut self, robots: &[(RobotSetup, FieldPath)]) {
        if robots.is_empty() {
            return;
        }
        let max_r = robots
            .iter()
            .map(|(r, _)| r.footprint.circumradius())
            .fold(0.0, f64::max);
        let bounds = Aabb::of_points(&robots.iter().map(|(r, _)| r.start.position).collect::<Vec<_>>());
        let mut grid = UniformGrid::new(bounds.expanded(1.0), (2.0 * max_r).max(1e-3));
        grid.rebuild(robots.iter().map(|(r, _)| Aabb::around(r.start.position, 0.0)));
        let mut reported = 0;
        for (i, (a, path)) in robots.iter().enumerate() {
            let mut clash = None;
            grid.for_each_in(Aabb::around(a.start.position, 2.0 * max_r), |j| {
                let b = &robots[j as usize].0;
                if (j as usize) < i
                    && clash.is_none()
                    && a.footprint.distance_to_body(
                        a.start.position,
                        a.start.heading,
                        &b.footprint,
                        b.start.position,
                        b.start.heading,
                    ) <= 0.0
                {
                    clash = Some(b.name.clone());
                }
            });
            if let Some(other) = clash {
                let in_group = path.0.first() == Some(&crate::scenario::Seg::Key("robot_groups".into()));
                let field = if in_group {
                    path.key("layout")
                } else {
                    path.key("start")
                };
                self.fail(
                    &field,
                    format!("robot `{}` overlaps robot `{other}` at the start", a.name),
                );
                reported += 1;
                if reported == 10 {
                    break;
                }
            }
        }
    }

    pub(super) fn check_names(&mut self, robots: &[(RobotSetup, FieldPath)]) {
        let mut seen = std::collections::BTreeMap::new();
        for (r, path) in robots {
            if let Some(first) = seen.insert(r.name.as_str(), r.id) {
                self.fail(
                    &path.key("name"),
                    format!("the name `{}` is already used by robot {first}", r.name),
                );
            }
        }
    }
}
