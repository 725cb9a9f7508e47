//! Every robot's separation from its nearest neighbour, and the robots it
//! touches, for all robots at once. When every robot is a disc of one
//! radius, one sweep over close pairs measures each pair once and gives
//! the answer to both robots, where asking robot by robot measured it
//! twice (and read lanes past the ends of short runs). The answers are the
//! same bit for bit: a squared centre distance is the same either way
//! round, and a minimum does not depend on the order it is taken in.

use super::{NearestFound, RobotIndex};
use crate::components::RobotId;
use crate::parallel::map_stripes;
use crate::spatial::{count_to_ends, place_from_ends};
use rayon::prelude::*;
use std::ops::Range;

/// Each robot's separation and touching robots, from [`RobotIndex::separations`].
#[derive(Default, Debug)]
pub struct Separations {
    /// The horizon the separations were measured to, m.
    horizon: f64,
    /// What the sweep found, when every robot is a disc of one radius;
    /// otherwise each robot asks the index itself.
    swept: Option<DiscSweep>,
}

/// The pair sweep's answers, by slot of [`RobotIndex::by_slot`].
#[derive(Default, Debug)]
struct DiscSweep {
    /// Every robot's radius, m.
    radius: f64,
    /// The sweep's reach: every pair within it was measured (and some farther).
    near: f64,
    /// The least squared centre distance from each slot's robot to another
    /// the sweep measured, else infinity: the true least whenever it is within `near`.
    nearest2: Vec<f64>,
    /// `touching[starts[s]..starts[s + 1]]`: the robots slot `s` touches.
    starts: Vec<u32>,
    touching: Vec<RobotId>,
    /// Scratch: a list per stripe, each touch of a robot in the stripe's own
    /// slots, as (slot counted from the stripe's first own slot, the robot touched), in the order found.
    touches: Vec<Vec<(u32, RobotId)>>,
}

/// What one stripe of grid rows found: the least squared distances of the
/// slots its pairs name (its `window`), and its touching pairs.
struct StripeFound {
    /// The slots of the stripe's own rows: the stripes' own slots tile every slot.
    own: Range<usize>,
    /// The slots its pairs name: its own and those of the next stripe's first rows.
    window: Range<usize>,
    /// By slot of `window`, until the merge takes them.
    nearest2: Vec<f64>,
    touching: Vec<(u32, u32)>,
}

impl RobotIndex {
    /// Measures every robot's separation up to `horizon` into `into`
    /// (its buffers are reused); [`Separations::of`] then reads each robot's.
    pub fn separations(&self, horizon: f64, into: &mut Separations) {
        self.check_fresh();
        into.horizon = horizon;
        let Some(radius) = self.equal_discs else {
            into.swept = None;
            return;
        };
        let sweep = into.swept.get_or_insert_with(DiscSweep::default);
        sweep.radius = radius;
        // Every touching pair lies within `near`; the cells within one cell
        // width nearly always hold a robot's nearest (about one robot a cell).
        let reach = horizon + 2.0 * radius;
        sweep.near = (self.grid.cell_size() * (1.0 - 1e-9))
            .max(2.0 * radius * (1.0 + 1e-6))
            .min(reach);
        let near = sweep.near;
        let touch2 = touch_distance2(radius);
        let slots = self.grid.entries().len();
        let mut stripes = map_stripes(self.grid.rows(), slots, |rows| {
            let own = self.grid.slots_of_rows(rows.clone());
            let window = self.grid.slots_paired_with_rows(near, rows.clone());
            let first = window.start;
            let mut found = StripeFound {
                own,
                nearest2: vec![f64::INFINITY; window.len()],
                window,
                touching: Vec::new(),
            };
            let mut close = Vec::new();
            self.grid
                .least_pair_distances2(near, rows, &mut found.nearest2, first, touch2, &mut close);
            found.touching.extend(
                close
                    .iter()
                    .filter(|&&(_, _, d2)| touches(d2, radius))
                    .map(|&(a, b, _)| (a, b)),
            );
            found
        });
        let merge_minima = match &mut stripes[..] {
            [only] if only.window == (0..slots) => {
                // One stripe's minima are the whole answer: taken, not copied.
                sweep.nearest2 = std::mem::take(&mut only.nearest2);
                false
            }
            _ => {
                sweep.nearest2.resize(slots, f64::INFINITY);
                true
            }
        };
        self.merge_stripes(&stripes, sweep, merge_minima);
    }

    /// Merges the stripes' answers into `sweep`, in parallel when there are
    /// several, a stripe's own slots to a task: each slot's touches listed
    /// in the stripes' order, and with `merge_minima` its least distance as
    /// the least over the stripes that measured it (a minimum, the same in
    /// any order).
    // Out of line: inlined into `separations`, it made the one-stripe
    // sweep that every one-thread step runs about 6% slower.
    #[inline(never)]
    fn merge_stripes(&self, stripes: &[StripeFound], sweep: &mut DiscSweep, merge_minima: bool) {
        let slots = sweep.nearest2.len();
        sweep.touches.resize_with(stripes.len(), Vec::new);
        sweep.starts.resize(slots + 1, 0);
        let mut nearest2 = &mut sweep.nearest2[..];
        let (mut starts, last) = sweep.starts.split_at_mut(slots);
        let mut tasks = Vec::with_capacity(stripes.len());
        for (stripe, touches) in stripes.iter().zip(&mut sweep.touches) {
            let (least, nearest_rest) = std::mem::take(&mut nearest2).split_at_mut(stripe.own.len());
            let (own_starts, starts_rest) = std::mem::take(&mut starts).split_at_mut(stripe.own.len());
            (nearest2, starts) = (nearest_rest, starts_rest);
            tasks.push((stripe.own.clone(), least, own_starts, touches));
        }
        debug_assert!(nearest2.is_empty(), "the stripes' own slots tile every slot");
        let totals: Vec<u32> = tasks
            .par_iter_mut()
            .map(|(own, least, own_starts, touches)| {
                if merge_minima {
                    least.fill(f64::INFINITY);
                }
                touches.clear();
                // A stripe's pairs name only slots of its window.
                for stripe in stripes {
                    let window = &stripe.window;
                    let Some(both) = overlap(window, own) else {
                        continue;
                    };
                    if merge_minima {
                        let measured = &stripe.nearest2[both.start - window.start..both.end - window.start];
                        for (l, &d2) in least[both.start - own.start..both.end - own.start]
                            .iter_mut()
                            .zip(measured)
                        {
                            *l = l.min(d2);
                        }
                    }
                    for &(a, b) in &stripe.touching {
                        let (a, b) = (a as usize, b as usize);
                        if own.contains(&a) {
                            touches.push(((a - own.start) as u32, self.id_in_slot(b)));
                        }
                        if own.contains(&b) {
                            touches.push(((b - own.start) as u32, self.id_in_slot(a)));
                        }
                    }
                }
                // Each own slot's end within the stripe's list.
                count_to_ends(touches.iter().map(|&(slot, _)| slot), own_starts)
            })
            .collect();
        let total: u32 = totals.iter().sum();
        last[0] = total;
        sweep.touching.resize(total as usize, RobotId(0));
        let mut touching = &mut sweep.touching[..];
        let mut before = 0;
        let mut places = Vec::with_capacity(tasks.len());
        for ((_, _, own_starts, touches), count) in tasks.into_iter().zip(totals) {
            let (mine, rest) = std::mem::take(&mut touching).split_at_mut(count as usize);
            touching = rest;
            places.push((own_starts, &touches[..], mine, before));
            before += count;
        }
        places.into_par_iter().for_each(|(own_starts, touches, mine, before)| {
            place_from_ends(own_starts, touches.iter().copied(), before, |at, id| mine[at] = id);
        });
    }

    /// The id of the robot in `slot` of the grid.
    fn id_in_slot(&self, slot: usize) -> RobotId {
        self.ids_by_rank[self.grid.entries()[slot] as usize]
    }
}

/// The slots in both ranges, if any.
fn overlap(a: &Range<usize>, b: &Range<usize>) -> Option<Range<usize>> {
    let both = a.start.max(b.start)..a.end.min(b.end);
    (!both.is_empty()).then_some(both)
}

impl Separations {
    /// The body distance from the robot in `slot` to the nearest other robot,
    /// if that lies within the horizon (else infinity), calling `touching(id)`
    /// for every robot it touches: what [`RobotIndex::nearest_and_touching`]
    /// answers. `index` is the one measured.
    pub fn of(&self, index: &RobotIndex, slot: usize, mut touching: impl FnMut(RobotId)) -> f64 {
        let Some(sweep) = &self.swept else {
            return index.nearest_and_touching(slot, self.horizon, touching);
        };
        let (from, to) = (sweep.starts[slot] as usize, sweep.starts[slot + 1] as usize);
        sweep.touching[from..to].iter().for_each(|&id| touching(id));
        let p = index.grid.point_in_slot(slot);
        let found = NearestFound {
            nearest2: sweep.nearest2[slot],
            near: sweep.near,
            whole_box: false,
        };
        index.disc_separation(slot, p, sweep.radius, self.horizon, found)
    }
}

/// The squared centre distance within which two discs of `radius` may
/// touch, with a margin so rounding cannot put a touching pair outside.
pub(super) fn touch_distance2(radius: f64) -> f64 {
    4.0 * radius * radius * (1.0 + 1e-9)
}

/// Whether two discs of `radius`, `d2` apart (squared), touch.
#[inline]
pub(super) fn touches(d2: f64, radius: f64) -> bool {
    d2.sqrt() - radius - radius <= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::{Footprint, Pose};
    use crate::geometry::Aabb;
    use crate::index::RobotEntry;
    use bevy_ecs::entity::Entity;
    use glam::DVec2;
    use rand::{Rng, SeedableRng};

    /// Each robot's answer from `ask(slot, touching)`, as (separation bits, sorted touching ids).
    fn answers(
        index: &RobotIndex,
        robots: &[RobotEntry],
        ask: impl Fn(usize, &mut dyn FnMut(RobotId)) -> f64,
    ) -> Vec<(u64, Vec<u32>)> {
        robots
            .iter()
            .map(|r| {
                let mut touching = Vec::new();
                let d = ask(index.slot_of(r.id).unwrap(), &mut |id| touching.push(id.0));
                touching.sort();
                (d.to_bits(), touching)
            })
            .collect()
    }

    /// Each robot's answer from the sweep.
    fn swept(index: &RobotIndex, robots: &[RobotEntry], horizon: f64) -> Vec<(u64, Vec<u32>)> {
        let mut separations = Separations::default();
        index.separations(horizon, &mut separations);
        answers(index, robots, |slot, touching| separations.of(index, slot, touching))
    }

    #[test]
    fn the_sweep_answers_what_each_robot_asking_answers_bit_for_bit_on_any_number_of_threads() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let arena = Aabb::around(DVec2::splat(20.0), 20.0);
        // Enough robots for the sweep to cut stripes on a pool; crowded
        // enough that many touch, and some outside the arena (edge cells).
        for (count, radius) in [(3000, 0.25), (2500, 0.1)] {
            let robots: Vec<RobotEntry> = (0..count)
                .map(|i| {
                    let pose = Pose {
                        position: DVec2::new(rng.random_range(-0.5..40.5), rng.random_range(-0.5..40.5)),
                        heading: rng.random_range(-3.0..3.0),
                    };
                    let entity = Entity::from_raw_u32(i + 1).unwrap();
                    RobotEntry::new(entity, RobotId(i), pose, Footprint::Disc { radius }, false)
                })
                .collect();
            let mut index = RobotIndex::new(&arena, count as usize, radius);
            let mut arrival = robots.clone();
            arrival.reverse();
            index.rebuild(arrival.into_iter());
            assert_eq!(index.equal_discs, Some(radius));
            for horizon in [0.0, 0.05, 0.5, 2.0] {
                let asked = answers(&index, &robots, |slot, touching| {
                    index.nearest_and_touching(slot, horizon, touching)
                });
                let one = crate::parallel::sequentially(|| swept(&index, &robots, horizon));
                assert_eq!(one, asked, "{count} robots, horizon {horizon}, one stripe");
                let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
                let striped = pool.install(|| swept(&index, &robots, horizon));
                assert_eq!(striped, asked, "{count} robots, horizon {horizon}, three stripes");
                // Each robot's touches come in one order however many stripes found them.
                let in_order = |index: &RobotIndex| {
                    let mut separations = Separations::default();
                    index.separations(horizon, &mut separations);
                    let mut lists = Vec::new();
                    for r in &robots {
                        let mut touching = Vec::new();
                        separations.of(index, index.slot_of(r.id).unwrap(), |id| touching.push(id.0));
                        lists.push(touching);
                    }
                    lists
                };
                let one = crate::parallel::sequentially(|| in_order(&index));
                assert_eq!(
                    pool.install(|| in_order(&index)),
                    one,
                    "{count} robots, horizon {horizon}"
                );
                let touches: usize = asked.iter().map(|a| a.1.len()).sum();
                assert!(touches > 50, "the crowd touches ({touches})");
            }
        }
    }
}
