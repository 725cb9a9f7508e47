//! Robot-on-robot pushes for every F2 robot at once, from one sweep over
//! close pairs. Each pair is measured once (one square root, one body
//! distance), and each robot's field is evaluated once at the other: a
//! robot's field seeing a neighbour and that field pushing the neighbour are
//! the same number, so a pair costs two field evaluations where querying
//! around each robot cost four.

use rayon::prelude::*;
use swarmsim_core::index::RobotEntry;
use swarmsim_core::parallel::{map_rows, map_stripes, stripe_count};
use swarmsim_core::prelude::*;
use swarmsim_core::spatial::counting_sort;

use super::field::Field;
use super::plugin::F2Fields;

/// The pushes of one step, by robot index slot ([`RobotIndex::by_slot`]).
#[derive(Default)]
pub struct NeighbourPushes {
    /// Each slot's field (`None` for robots that do not run F2).
    fields: Vec<Option<Field>>,
    /// The sum of the pushes on each slot's robot.
    totals: Vec<DVec2>,
    /// Each slot's squared reach: a little more than the distance between
    /// centres at which its field can still feel another robot (-1 without a field).
    reaches2: Vec<f64>,
    /// Each push as found, when layers want them: the slot pushed, and (neighbour, force).
    found_slots: Vec<u32>,
    found: Vec<(DVec2, DVec2)>,
    /// `by_robot[starts[s]..starts[s + 1]]`: the pushes on slot `s`, in the order found.
    starts: Vec<u32>,
    by_robot: Vec<(DVec2, DVec2)>,
    /// Each stripe's pushes on robots that another stripe may also push, in the order found.
    shared: Vec<Vec<(u32, DVec2)>>,
}

impl NeighbourPushes {
    /// Works out every push between robots of `index` whose fields reach each other.
    pub fn sweep(&mut self, index: &RobotIndex, fields: &F2Fields, keep_detail: bool) {
        self.fields.clear();
        self.totals.clear();
        self.reaches2.clear();
        self.found_slots.clear();
        self.found.clear();
        self.starts.clear();
        self.by_robot.clear();
        if fields.count() == 0 {
            return;
        }
        let robots = index.by_slot();
        // Fields are read by id, all over the list: on the pool when there is one.
        map_rows(&mut self.fields, robots.par_iter(), |r| fields.of(r.id).copied());
        self.totals.resize(robots.len(), DVec2::ZERO);
        let reach = 2.0 * index.max_radius() + fields.max_reach;
        // A pair is felt when its centres are nearer than the larger field's
        // reach plus both radii; each slot's own reach plus its radius and the
        // largest radius bounds that, with a margin for rounding.
        map_rows(
            &mut self.reaches2,
            (robots, &self.fields[..]).into_par_iter(),
            |(r, f)| {
                f.map_or(-1.0, |f| {
                    let centres = (f.reach() + r.radius + index.max_radius()) * (1.0 + 1e-9);
                    centres * centres
                })
            },
        );
        let (slot_fields, reaches2) = (&self.fields, &self.reaches2);
        let rows = index.grid_rows();
        let (totals, found_slots, found) = (&mut self.totals, &mut self.found_slots, &mut self.found);
        let mut add = |slot: usize, from: DVec2, force: DVec2| {
            totals[slot] += force;
            if keep_detail {
                found_slots.push(slot as u32);
                found.push((from, force));
            }
        };
        let stripes = stripe_count(rows, robots.len());
        if stripes == 1 {
            index.for_each_pair_within_reaches_rows(reach, reaches2, 0..rows, |a, b, d2| {
                pair_pushes(robots, slot_fields, a, b, d2, &mut add)
            });
        } else if !keep_detail {
            let shared = &mut self.shared;
            sum_in_stripes(index, robots, slot_fields, reaches2, reach, stripes, totals, shared);
        } else {
            // Stripes of grid rows find their pushes in parallel; laid end to
            // end they are the whole sweep's pushes in its order, so each
            // robot's total adds the same terms in the same order as one sweep.
            let stripes = map_stripes(rows, robots.len(), |rows| {
                let mut pushes: Vec<(usize, DVec2, DVec2)> = Vec::new();
                index.for_each_pair_within_reaches_rows(reach, reaches2, rows, |a, b, d2| {
                    pair_pushes(robots, slot_fields, a, b, d2, |slot, from, force| {
                        pushes.push((slot, from, force));
                    });
                });
                pushes
            });
            for &(slot, from, force) in stripes.iter().flatten() {
                add(slot, from, force);
            }
        }
        if keep_detail {
            self.by_robot.resize(self.found.len(), (DVec2::ZERO, DVec2::ZERO));
            let (by_robot, found) = (&mut self.by_robot, &self.found);
            counting_sort(&self.found_slots, robots.len(), &mut self.starts, |i, at| {
                by_robot[at] = found[i];
            });
        }
    }

    /// The sum of the pushes on the robot in `slot`.
    pub fn total(&self, slot: usize) -> DVec2 {
        self.totals.get(slot).copied().unwrap_or(DVec2::ZERO)
    }

    /// Each push on the robot in `slot` as (neighbour's centre, force); empty
    /// unless the sweep kept detail.
    pub fn each(&self, slot: usize) -> &[(DVec2, DVec2)] {
        match (self.starts.get(slot), self.starts.get(slot + 1)) {
            (Some(&from), Some(&to)) => &self.by_robot[from as usize..to as usize],
            _ => &[],
        }
    }
}

/// Sums the pushes of `stripes` stripes of grid rows in parallel into
/// `totals` (by slot), each total adding the same terms in the same order as
/// one sweep of every row.
///
/// The sweep pairs each robot with robots in its own row and the rows above,
/// so a stripe's pairs push robots in its own rows and in the first rows of
/// the stripes after it. A robot that only its own stripe's pairs reach gets
/// its pushes added straight into its total, on the stripe's thread. Those in
/// a stripe's first rows, which an earlier stripe's pairs can also reach, get
/// theirs in the stripes' `shared` lists, which are added after, in stripe
/// order: the order of one sweep.
#[allow(clippy::too_many_arguments)]
fn sum_in_stripes(
    index: &RobotIndex,
    robots: &[RobotEntry],
    slot_fields: &[Option<Field>],
    reaches2: &[f64],
    reach: f64,
    stripes: usize,
    totals: &mut [DVec2],
    shared: &mut Vec<Vec<(u32, DVec2)>>,
) {
    let rows = index.grid_rows();
    shared.resize_with(stripes, Vec::new);
    let mut rest = &mut totals[..];
    let mut tasks = Vec::with_capacity(stripes);
    for (k, shared) in shared.iter_mut().enumerate() {
        let stripe_rows = k * rows / stripes..(k + 1) * rows / stripes;
        let own = index.slots_of_rows(stripe_rows.clone());
        let reached_before = match k {
            0 => own.start,
            _ => index.slots_paired_with_rows(reach, 0..stripe_rows.start).end,
        };
        let (mine, after) = std::mem::take(&mut rest).split_at_mut(own.len());
        rest = after;
        tasks.push((
            stripe_rows,
            reached_before.clamp(own.start, own.end)..own.end,
            own.start,
            mine,
            shared,
        ));
    }
    debug_assert!(rest.is_empty(), "the stripes' rows hold every robot");
    tasks
        .into_par_iter()
        .for_each(|(stripe_rows, alone, first, mine, shared)| {
            shared.clear();
            index.for_each_pair_within_reaches_rows(reach, reaches2, stripe_rows, |a, b, d2| {
                pair_pushes(robots, slot_fields, a, b, d2, |slot, _, force| {
                    if alone.contains(&slot) {
                        mine[slot - first] += force;
                    } else {
                        shared.push((slot as u32, force));
                    }
                });
            });
        });
    for &(slot, force) in shared.iter().flatten() {
        totals[slot as usize] += force;
    }
}

/// The pushes between the robots in slots `a` and `b` (`d2` apart, squared):
/// `push(slot, neighbour's centre, force)` for each robot whose field feels the other.
#[inline(always)]
fn pair_pushes(
    robots: &[RobotEntry],
    slot_fields: &[Option<Field>],
    a: usize,
    b: usize,
    d2: f64,
    mut push: impl FnMut(usize, DVec2, DVec2),
) {
    // Read in place: a field is a dozen numbers, and most pairs need only its reach.
    let (fa, fb) = (slot_fields[a].as_ref(), slot_fields[b].as_ref());
    if fa.is_none() && fb.is_none() {
        return;
    }
    let (ra, rb) = (&robots[a], &robots[b]);
    let reach = fa.map_or(0.0, |f| f.reach()).max(fb.map_or(0.0, |f| f.reach()));
    // Centre distance less both radii never exceeds the body distance:
    // skip pairs outside both fields without the exact test.
    let centres = d2.sqrt();
    let bound = centres - ra.radius - rb.radius;
    if bound >= reach || centres == 0.0 {
        return;
    }
    let d = ra.distance_within_bound(&rb.placed(), bound);
    // The unit vector from b to a.
    let away = (ra.pose.position - rb.pose.position) / centres;
    let a_field_at_b = fa.map_or(0.0, |f| f.push_at(d, -away.dot(f.direction)));
    let b_field_at_a = fb.map_or(0.0, |f| f.push_at(d, away.dot(f.direction)));
    // A robot's own field sees lower-priority robots only in proportion to
    // their priority, so it keeps its line and they give way; the robot
    // feels the stronger of that and the other's field. Robots move, so
    // they get no swirl: priorities settle who gives way.
    let felt = |own: &Field, own_sees: f64, other: Option<&Field>, other_pushes: f64| {
        let their_priority = other.map_or(own.priority, |f| f.priority);
        (own_sees * (their_priority / own.priority).min(1.0)).max(other_pushes)
    };
    if let Some(f) = fa {
        let magnitude = felt(f, a_field_at_b, fb, b_field_at_a);
        if magnitude > 0.0 {
            push(a, rb.pose.position, away * magnitude);
        }
    }
    if let Some(f) = fb {
        let magnitude = felt(f, b_field_at_a, fa, a_field_at_b);
        if magnitude > 0.0 {
            push(b, ra.pose.position, -away * magnitude);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use swarmsim_core::geometry::Aabb;
    use swarmsim_core::index::RobotEntry;
    use swarmsim_core::rng::ChaCha8Rng;

    /// Every robot's push from every other, pair by pair from both sides, as
    /// the report states it: the stronger of its own field (scaled by
    /// priority) and the other's.
    fn pushes_by_brute_force(robots: &[RobotEntry], fields: &F2Fields) -> Vec<(RobotId, DVec2, usize)> {
        let field = |r: &RobotEntry| fields.of(r.id).copied();
        let mut out = Vec::new();
        for a in robots {
            let Some(own) = field(a) else { continue };
            let (mut total, mut count) = (DVec2::ZERO, 0);
            for b in robots.iter().filter(|b| b.id != a.id) {
                let theirs = field(b);
                let centres = a.pose.position.distance(b.pose.position);
                let d = a.distance_to(&b.placed());
                let away = (a.pose.position - b.pose.position) / centres;
                let their_priority = theirs.map_or(own.priority, |f| f.priority);
                let mine = own.push_at(d, -away.dot(own.direction)) * (their_priority / own.priority).min(1.0);
                let pushed = theirs.map_or(0.0, |f| f.push_at(d, away.dot(f.direction)));
                let magnitude = mine.max(pushed);
                if magnitude > 0.0 {
                    total += away * magnitude;
                    count += 1;
                }
            }
            out.push((a.id, total, count));
        }
        out
    }

    #[test]
    fn the_pair_sweep_gives_each_robot_the_pushes_of_every_neighbour() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let arena = Aabb {
            min: DVec2::ZERO,
            max: DVec2::splat(8.0),
        };
        // Crowded, mixed bodies and priorities, some robots not running F2.
        let n = 80;
        let mut with_fields = Vec::new();
        let robots: Vec<RobotEntry> = (0..n)
            .map(|i| {
                let pose = Pose {
                    position: DVec2::new(rng.random_range(0.0..8.0), rng.random_range(0.0..8.0)),
                    heading: rng.random_range(-3.1..3.1),
                };
                let body = if i % 3 == 0 {
                    Footprint::Rect {
                        front: 0.2,
                        back: 0.25,
                        half_width: 0.19,
                    }
                } else {
                    Footprint::Disc { radius: 0.2 }
                };
                let field = (i % 7 != 0).then(|| {
                    Field {
                        position: pose.position,
                        direction: unit(pose.heading),
                        scale: rng.random_range(0.2..0.8),
                        priority: rng.random_range(0.5..2.0),
                        er: rng.random_range(0.0..0.85),
                        rho0: 0.2,
                        rest_field: 0.2,
                        p: 5.0,
                        fmax: 100.0,
                        reach: 0.0,
                    }
                    .shaped()
                });
                if let Some(f) = field {
                    with_fields.push((RobotId(i), f));
                }
                RobotEntry::new(Entity::from_raw_u32(i + 1).unwrap(), RobotId(i), pose, body, false)
            })
            .collect();
        // Fields in another order than the ids, as storage order may be.
        with_fields.reverse();
        let mut fields = F2Fields::default();
        let (ids, shaped): (Vec<RobotId>, Vec<Field>) = with_fields.into_iter().unzip();
        fields.set(&ids, shaped);
        assert_eq!(fields.count(), ids.len());
        let mut index = RobotIndex::new(&arena, robots.len(), 0.3);
        // The index's order must not matter: hand it the robots reversed.
        index.rebuild(robots.iter().rev().copied());
        let mut sweep = NeighbourPushes::default();
        sweep.sweep(&index, &fields, true);
        let mut pushed = 0;
        for (id, want, count) in pushes_by_brute_force(&robots, &fields) {
            let slot = index.slot_of(id).unwrap();
            let got = sweep.total(slot);
            assert!(
                (got - want).length() <= 1e-9 * (1.0 + want.length()),
                "robot {id:?}: {got} != {want}"
            );
            assert_eq!(sweep.each(slot).len(), count, "robot {id:?}");
            let summed: DVec2 = sweep.each(slot).iter().map(|p| p.1).sum();
            assert!((summed - got).length() <= 1e-9 * (1.0 + got.length()));
            pushed += usize::from(count > 0);
        }
        assert!(
            pushed > n as usize / 2,
            "a crowd this dense pushes most robots ({pushed})"
        );
        // Without detail the totals are the same and no list is kept.
        let mut lean = NeighbourPushes::default();
        lean.sweep(&index, &fields, false);
        for slot in 0..robots.len() {
            assert_eq!(lean.total(slot), sweep.total(slot));
            assert!(lean.each(slot).is_empty());
        }
    }
}
