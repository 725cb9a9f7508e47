//! The maintained crates swarmsim's spatial index and sonar were checked
//! against, measured on the engine's own workloads (docs/benchmarks.md):
//!
//! - the robot index's job, a rebuild over every robot each step and one disc
//!   query per robot: swarmsim's `UniformGrid` against an `rstar` R-tree;
//! - the sonar stress scene's rays (1,000 P3-DX robots x 16 sonars x 5 rays
//!   among 1,000 discs): a `parry2d-f64` BVH, rebuilt each step as robots move,
//!   with one best-first cast per ray; compare with
//!   `swarmsim bench --robots 1000 --preset p3dx` (the sonar system alone).
//!
//! Run: `cargo run --release --manifest-path engine/benches/alternatives/Cargo.toml`

use std::time::Instant;

use glam::DVec2;
use parry2d_f64::bounding_volume::Aabb as ParryAabb;
use parry2d_f64::math::{Pose, Rot2, Vector};
use parry2d_f64::partitioning::{Bvh, BvhBuildStrategy};
use parry2d_f64::query::{Ray, RayCast};
use parry2d_f64::shape::{Ball, Cuboid};
use rand::{Rng, SeedableRng};
use rstar::{RTree, primitives::GeomWithData};
use swarmsim_core::components::RobotModel;
use swarmsim_core::geometry::{Aabb, Footprint};
use swarmsim_core::scenario::preset;
use swarmsim_core::spatial::UniformGrid;

fn main() {
    grid_against_rstar();
    sonar_rays_with_parry();
}

/// One robot per 4 m^2 moving a little each step; every step rebuilds the
/// index and asks, for every robot, which robots lie within 1.4 m (the
/// contact sweep's reach: horizon 1 m plus two radii).
fn grid_against_rstar() {
    for n in [1_000usize, 10_000, 100_000] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let side = (4.0 * n as f64).sqrt();
        let start: Vec<DVec2> = (0..n)
            .map(|_| DVec2::new(rng.random_range(0.0..side), rng.random_range(0.0..side)))
            .collect();
        let reach = 1.4;
        let steps = (2_000_000 / n).max(10);
        let step = |pts: &mut Vec<DVec2>| pts.iter_mut().for_each(|p| p.x = (p.x + 0.01) % side);

        let mut pts = start.clone();
        let arena = Aabb {
            min: DVec2::ZERO,
            max: DVec2::splat(side),
        }
        .expanded(1.0);
        let mut grid = UniformGrid::new(arena, 2.0);
        let mut found_by_grid = 0u64;
        let t = Instant::now();
        for _ in 0..steps {
            step(&mut pts);
            grid.rebuild_points(&pts);
            for p in &pts {
                grid.for_each_slot_within(*p, reach, |_, _| found_by_grid += 1);
            }
        }
        let ours = t.elapsed().as_secs_f64() / (steps * n) as f64 * 1e9;

        let mut pts = start.clone();
        let mut found_by_rstar = 0u64;
        let t = Instant::now();
        for _ in 0..steps {
            step(&mut pts);
            let tree = RTree::bulk_load(
                pts.iter()
                    .enumerate()
                    .map(|(i, p)| GeomWithData::new([p.x, p.y], i as u32))
                    .collect(),
            );
            for p in &pts {
                found_by_rstar += tree.locate_within_distance([p.x, p.y], reach * reach).count() as u64;
            }
        }
        let theirs = t.elapsed().as_secs_f64() / (steps * n) as f64 * 1e9;
        assert_eq!(found_by_grid, found_by_rstar, "both must find the same neighbours");
        println!(
            "{n:>7} robots: UniformGrid {ours:6.1} ns, rstar 0.12 {theirs:6.1} ns per robot-step (rebuild + one query): {:.1}x",
            theirs / ours
        );
    }
}

/// The sonar stress scene's density (`swarmsim bench --preset p3dx`): 1,000
/// discs of radius 0.2-0.5 m and 1,000 P3-DX boxes in a 64 m square, every
/// robot's 16 sonars casting 5 rays over a 15 degree cone to 5 m, each ray the
/// nearest hit but the robot's own body.
fn sonar_rays_with_parry() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let (side, n_obs, n_rob) = (64.0, 1000, 1000);
    // The engine's own P3-DX: body and sonar ring.
    let p3dx = preset(RobotModel::P3dx);
    let Footprint::Rect {
        front,
        back,
        half_width,
    } = p3dx.footprint
    else {
        unreachable!("the P3-DX is a box")
    };
    let balls: Vec<(Vector, f64)> = (0..n_obs)
        .map(|_| {
            let c = Vector::new(rng.random_range(0.0..side), rng.random_range(0.0..side));
            (c, rng.random_range(0.2..0.5))
        })
        .collect();
    let mut robots: Vec<(Vector, f64)> = (0..n_rob)
        .map(|_| {
            let p = Vector::new(rng.random_range(0.5..side - 0.5), rng.random_range(0.5..side - 0.5));
            (p, rng.random_range(-3.14..3.14))
        })
        .collect();
    let body = Cuboid::new(Vector::new((front + back) / 2.0, half_width));
    let centre_offset = Vector::new((front - back) / 2.0, 0.0);
    let (cone, rays, max_range) = (15f64.to_radians(), 5, 5.0);
    let steps = 40;
    let (mut cast, mut readings, mut building) = (0u64, 0.0, 0.0);
    let start = Instant::now();
    for _ in 0..steps {
        // Robots move a little every step, as in the simulation: the tree is rebuilt.
        for r in robots.iter_mut() {
            r.0 += Rot2::from_angle(r.1) * Vector::new(0.01, 0.0);
            r.1 += 0.01;
        }
        let t = Instant::now();
        let poses: Vec<Pose> = robots
            .iter()
            .map(|r| {
                let turn = Rot2::from_angle(r.1);
                Pose::from_parts(r.0 + turn * centre_offset, turn)
            })
            .collect();
        let mut leaves: Vec<ParryAabb> = balls
            .iter()
            .map(|(c, r)| Ball::new(*r).aabb(&Pose::from_translation(*c)))
            .collect();
        leaves.extend(poses.iter().map(|p| body.aabb(p)));
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves);
        building += t.elapsed().as_secs_f64();
        for (k, r) in robots.iter().enumerate() {
            let turn = Rot2::from_angle(r.1);
            let own = (n_obs + k) as u32;
            for mount in &p3dx.sonar {
                let origin = r.0 + turn * Vector::new(mount.offset.x, mount.offset.y);
                let mut best = max_range;
                for j in 0..rays {
                    let share = j as f64 / (rays - 1) as f64 - 0.5;
                    let dir = Rot2::from_angle(r.1 + mount.heading + cone * share) * Vector::new(1.0, 0.0);
                    let ray = Ray::new(origin, dir);
                    let hit = bvh.cast_ray(&ray, best, |leaf, so_far| {
                        let l = leaf as usize;
                        if leaf == own {
                            None
                        } else if l < n_obs {
                            Ball::new(balls[l].1).cast_ray(&Pose::from_translation(balls[l].0), &ray, so_far, true)
                        } else {
                            body.cast_ray(&poses[l - n_obs], &ray, so_far, true)
                        }
                    });
                    if let Some((_, toi)) = hit {
                        best = best.min(toi);
                    }
                    cast += 1;
                }
                readings += best;
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "sonar stress scene: parry2d-f64 0.31 BVH {:.2} M rays/s, rebuilds included ({:.1}% of the time); mean reading {:.3} m",
        cast as f64 / secs / 1e6,
        100.0 * building / secs,
        readings / (steps * n_rob * 16) as f64
    );
}
