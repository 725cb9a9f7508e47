use swarmsim_core::prelude::*;
use swarmsim_core::schedule::SimClock;

use super::law::{Law, Neighbourhood, step};
use super::measures::{CoverageGrid, nearest_neighbour_spread};
use super::{Convergence, Coverage};
use crate::point_control::{command_for_point_velocity, hold_off};

/// Registers `coverage` and `convergence`, their stepping and their swarm measures.
pub struct DispersionPlugin;

impl SimPlugin for DispersionPlugin {
    fn build(&self, sim: &mut SimBuilder<'_>) {
        sim.behaviour::<Coverage>()
            .behaviour::<Convergence>()
            .add_systems(Phase::Act, (disperse::<Coverage>, disperse::<Convergence>).chain())
            .add_systems(
                Phase::Measure,
                (measure_coverage, measure_convergence)
                    .chain()
                    .after(CoreSystems::Measure),
            );
    }
}

/// Distance to the nearest other robot's centre this step (capped at the sensing reach).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct NearestNeighbour(pub f64);

/// A behaviour that follows the dispersion law.
pub trait Dispersing: Component {
    fn law(&self) -> Law;
    fn lookahead(&self) -> f64;
}

impl Dispersing for Coverage {
    fn law(&self) -> Law {
        Coverage::law(self)
    }
    fn lookahead(&self) -> f64 {
        self.lookahead
    }
}

impl Dispersing for Convergence {
    fn law(&self) -> Law {
        Convergence::law(self)
    }
    fn lookahead(&self) -> f64 {
        self.lookahead
    }
}

/// Every robot under law `B` steps by the law, as a point-velocity command.
#[allow(clippy::too_many_arguments)]
pub fn disperse<B: Dispersing>(
    clock: Res<SimClock>,
    arena: Res<Arena>,
    obstacles: Res<ObstacleIndex>,
    index: Res<RobotIndex>,
    mut robots: Query<(
        &RobotId,
        &B,
        &Pose,
        &Body,
        &KinematicLimits,
        &mut VelocityCommand,
        &mut NearestNeighbour,
    )>,
) {
    // Only the global kernels (and rendezvous) need every position; the local
    // one reads neighbours from the index, so it skips the gather and the sort.
    let global = robots.iter().any(|(_, b, ..)| {
        let law = b.law();
        law.phi != super::Phi::InverseSquare || law.rendezvous.is_some()
    });
    // Sums in id order, so the result does not depend on spawn order.
    let all: Vec<DVec2> = match global {
        true => index.order_by_id(robots.iter().map(|(id, _, pose, ..)| (*id, pose.position)).collect()),
        false => Vec::new(),
    };
    let all_sum: DVec2 = all.iter().copied().sum();
    let walls = arena.walls.then_some(arena.bounds);
    let dt = clock.dt;
    for_each_item(
        robots.iter_mut(),
        |(id, behaviour, pose, body, limits, mut command, mut nearest)| {
            let law = behaviour.law();
            let radius = body.0.circumradius();
            let reach = law.sensing_radius.max(law.separation + radius + index.max_radius());
            let p = pose.position;
            NEAR.with_borrow_mut(|near| {
                near.clear();
                // Squared distances: a square root only for the few that are close.
                let reach2 = reach * reach;
                let mut closest2 = reach2;
                let mut close = Vec::new();
                index.for_each_within(p, reach, |other, d2| {
                    if other.id == *id {
                        return;
                    }
                    closest2 = closest2.min(d2);
                    near.push((other.pose.position, other.radius));
                    let touch = law.separation + radius + other.radius;
                    if d2 < touch * touch && d2 > 0.0 {
                        close.push((p - other.pose.position) / d2.sqrt());
                    }
                });
                let closest = closest2.sqrt();
                let mut obstacle_points = Vec::new();
                obstacles.for_each_within(p, reach, |_, shape| {
                    if let Some(q) = shape.nearest_point(p)
                        && (q - p).length() <= reach
                    {
                        obstacle_points.push(q);
                    }
                });
                let nb = Neighbourhood {
                    position: p,
                    radius,
                    all: &all,
                    all_sum,
                    near,
                    obstacle_points: &obstacle_points,
                    walls,
                };
                let delta = step(&law, &nb, limits.v_max * dt);
                nearest.0 = closest;
                let u = delta / dt;
                let mut next = if delta.length() < 1e-6 {
                    VelocityCommand::default()
                } else {
                    command_for_point_velocity(pose, u, behaviour.lookahead(), limits)
                };
                hold_off(&mut next, pose, &close);
                *command = next;
            });
        },
    );
}

thread_local! {
    /// Each worker's neighbour list, reused robot after robot.
    static NEAR: std::cell::RefCell<Vec<(DVec2, f64)>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Grids with more cells than this are not drawn (the picture would cost more than the step).
const MAX_DRAWN_CELLS: usize = 20_000;

const CENTROID_COLOUR: [u8; 4] = [250, 200, 60, 255];

/// Covered fraction, its best possible value, and the nearest-neighbour
/// spread; draws the uncovered cells and the centroid.
#[allow(clippy::too_many_arguments)]
pub fn measure_coverage(
    mut grid: Local<Option<CoverageGrid>>,
    mut metrics: ResMut<SwarmMetrics>,
    wanted: Res<LayersWanted>,
    mut layers: ResMut<VisualLayers>,
    arena: Res<Arena>,
    obstacles: Res<ObstacleIndex>,
    index: Res<RobotIndex>,
    robots: Query<(&RobotId, &Coverage, &Pose, &NearestNeighbour)>,
) {
    // In id order, so sums do not depend on spawn order.
    let rows = index.order_by_id(
        robots
            .iter()
            .map(|(id, c, p, nn)| (*id, (c.sensing_radius, p.position, nn.0)))
            .collect(),
    );
    let Some(&(radius, _, _)) = rows.first() else {
        return;
    };
    let grid = grid.get_or_insert_with(|| CoverageGrid::new(&arena.bounds, &obstacles, radius));
    let fraction = grid.covered_fraction(rows.iter().map(|r| r.1));
    let nn: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let (mean, spread) = nearest_neighbour_spread(&nn);
    if wanted.0 {
        if grid.cells() <= MAX_DRAWN_CELLS {
            let radius = grid.cell() * 0.2;
            for centre in grid.uncovered_cells() {
                layers.point("coverage/uncovered", centre, radius, [200, 70, 70, 160]);
            }
        }
        let centroid = rows.iter().map(|r| r.1).sum::<DVec2>() / rows.len() as f64;
        layers.point("dispersion/centroid", centroid, 0.2, CENTROID_COLOUR);
    }
    metrics.set("covered_fraction", fraction);
    metrics.set("covered_fraction_best", grid.best_fraction(rows.len()));
    metrics.set("nearest_neighbour_mean", mean);
    metrics.set("nearest_neighbour_std", spread);
}

/// The largest distance to the centroid (or rendezvous point) and the nearest-neighbour mean.
pub fn measure_convergence(
    mut metrics: ResMut<SwarmMetrics>,
    wanted: Res<LayersWanted>,
    mut layers: ResMut<VisualLayers>,
    index: Res<RobotIndex>,
    robots: Query<(&RobotId, &Convergence, &Pose, &NearestNeighbour)>,
) {
    // In id order, so sums do not depend on spawn order.
    let rows = index.order_by_id(
        robots
            .iter()
            .map(|(id, c, p, nn)| (*id, (c.rendezvous, p.position, nn.0)))
            .collect(),
    );
    let Some(&(rendezvous, _, _)) = rows.first() else {
        return;
    };
    let n = rows.len() as f64;
    let centre = rendezvous.map_or_else(
        || rows.iter().map(|r| r.1).sum::<DVec2>() / n,
        |p| DVec2::new(p[0], p[1]),
    );
    let largest = rows.iter().map(|r| (r.1 - centre).length()).fold(0.0, f64::max);
    if wanted.0 {
        layers.point("dispersion/centroid", centre, 0.2, CENTROID_COLOUR);
    }
    let nn: Vec<f64> = rows.iter().map(|r| r.2).collect();
    let (mean, spread) = nearest_neighbour_spread(&nn);
    metrics.set("max_distance_to_centre", largest);
    metrics.set("nearest_neighbour_mean", mean);
    metrics.set("nearest_neighbour_std", spread);
}
