//! Consecutive steps' robot columns stored as their difference: only the
//! robots whose values changed, each value XORed bit for bit with the step
//! before's. A robot at rest costs nothing, and a moving one's XORed values
//! share their high bytes with zero, which zstd packs tightly.

use super::frame::RobotColumns;

/// The difference between two steps' columns, with buffers kept from call to
/// call (the MCAP writer takes one every step).
#[derive(Debug, Default)]
pub struct Differences {
    columns: RobotColumns,
    changed: Vec<u64>,
    rows: Vec<usize>,
    /// Where each robot's sonar readings start, worked out once a step.
    sonar_starts: Vec<usize>,
}

impl Differences {
    /// `now` as a difference from `base`: the columns of the robots whose
    /// values differ in any bit, ids and sonar counts as they are, every
    /// other value XORed with the base's. `None` when the two hold other
    /// robots or other sonar rings, which are never differenced.
    pub fn between(&mut self, now: &RobotColumns, base: &RobotColumns) -> Option<&RobotColumns> {
        self.difference(now, base, None)
    }

    /// [`Self::between`], when every row outside `candidates` (places,
    /// ascending) is known to be the same in both steps: only those rows are
    /// compared. The result is the same.
    pub fn between_rows(
        &mut self,
        now: &RobotColumns,
        base: &RobotColumns,
        candidates: &[u32],
    ) -> Option<&RobotColumns> {
        self.difference(now, base, Some(candidates))
    }

    fn difference(
        &mut self,
        now: &RobotColumns,
        base: &RobotColumns,
        candidates: Option<&[u32]>,
    ) -> Option<&RobotColumns> {
        if now.id != base.id
            || now.sonar_counts != base.sonar_counts
            || now.goal_x.len() != base.goal_x.len()
            || now.check().is_err()
            || base.check().is_err()
        {
            return None;
        }
        // Only the candidates compared, when there are no sonar rings to span.
        if let Some(candidates) = candidates.filter(|_| now.sonar_ranges.is_empty()) {
            self.rows.clear();
            let n = now.len();
            let rows = candidates.iter().map(|&i| i as usize);
            // A place past the robots (candidates of other columns) is not theirs to compare.
            self.rows.extend(rows.filter(|&i| i < n && row_differs(now, base, i)));
            return Some(self.gather(now, base));
        }
        // First the robots that changed, reading both steps and writing only
        // the marks; then only their rows are XORed out. In a jammed swarm
        // few robots change, and XORing every row before keeping the changed
        // ones wrote and read every column a second time.
        let changed = &mut self.changed;
        changed.clear();
        changed.resize(now.len(), 0);
        for (a, b) in now.reals().into_iter().zip(base.reals()) {
            for ((&x, &y), c) in a.iter().zip(b).zip(changed.iter_mut()) {
                *c |= x.to_bits() ^ y.to_bits();
            }
        }
        for ((&x, &y), c) in now.collisions.iter().zip(&base.collisions).zip(changed.iter_mut()) {
            *c |= u64::from(x ^ y);
        }
        for (a, b) in [(&now.reached, &base.reached), (&now.halted, &base.halted)] {
            for ((&x, &y), c) in a.iter().zip(b).zip(changed.iter_mut()) {
                *c |= u64::from(x != y);
            }
        }
        self.sonar_starts.clear();
        if !now.sonar_ranges.is_empty() {
            self.sonar_starts = now.sonar_starts();
            for (i, c) in changed.iter_mut().enumerate() {
                let span = self.sonar_starts[i]..self.sonar_starts[i] + now.sonar_counts[i] as usize;
                let pairs = now.sonar_ranges[span.clone()].iter().zip(&base.sonar_ranges[span]);
                *c |= pairs.fold(0, |acc, (x, y)| acc | (x.to_bits() ^ y.to_bits()));
            }
        }
        self.rows.clear();
        (self.rows).extend(changed.iter().enumerate().filter(|(_, c)| **c != 0).map(|(i, _)| i));
        Some(self.gather(now, base))
    }

    /// The rows in `self.rows` of `now`, XORed with `base`'s.
    fn gather(&mut self, now: &RobotColumns, base: &RobotColumns) -> &RobotColumns {
        let (rows, out) = (&self.rows, &mut self.columns);
        fn pick<T: Copy, U>(rows: &[usize], a: &[T], b: &[T], out: &mut Vec<U>, f: impl Fn(T, T) -> U) {
            out.clear();
            // An absent column (no moving goals, no sonar) stays absent.
            if !a.is_empty() {
                out.extend(rows.iter().map(|&i| f(a[i], b[i])));
            }
        }
        let xor = |x: f64, y: f64| f64::from_bits(x.to_bits() ^ y.to_bits());
        for ((a, b), out) in now.reals().into_iter().zip(base.reals()).zip(out.reals_mut()) {
            pick(rows, a, b, out, xor);
        }
        pick(rows, &now.id, &now.id, &mut out.id, |x, _| x);
        pick(
            rows,
            &now.sonar_counts,
            &now.sonar_counts,
            &mut out.sonar_counts,
            |x, _| x,
        );
        pick(rows, &now.collisions, &base.collisions, &mut out.collisions, |x, y| {
            x ^ y
        });
        pick(rows, &now.reached, &base.reached, &mut out.reached, |x, y| x != y);
        pick(rows, &now.halted, &base.halted, &mut out.halted, |x, y| x != y);
        out.sonar_ranges.clear();
        for &i in rows.iter().filter(|_| !now.sonar_ranges.is_empty()) {
            let span = self.sonar_starts[i]..self.sonar_starts[i] + now.sonar_counts[i] as usize;
            let pairs = now.sonar_ranges[span.clone()].iter().zip(&base.sonar_ranges[span]);
            out.sonar_ranges.extend(pairs.map(|(&x, &y)| xor(x, y)));
        }
        &self.columns
    }
}

/// Whether row `i` differs in any bit between the two steps (sonar aside).
fn row_differs(now: &RobotColumns, base: &RobotColumns, i: usize) -> bool {
    let reals = (now.reals().into_iter().zip(base.reals()))
        .filter(|(a, _)| !a.is_empty())
        .fold(0, |acc, (a, b)| acc | (a[i].to_bits() ^ b[i].to_bits()));
    reals != 0
        || now.collisions[i] != base.collisions[i]
        || now.reached[i] != base.reached[i]
        || now.halted[i] != base.halted[i]
}

impl RobotColumns {
    /// `self` with a stored [`Differences`] applied: each of its rows XORed
    /// into the row of the same id (XOR is its own inverse), the robots it
    /// does not list left as they are. `Err` says why the difference cannot
    /// be of these columns.
    pub fn with_difference(&self, difference: &RobotColumns) -> Result<RobotColumns, String> {
        self.check()?;
        difference.check()?;
        let rows = difference.len();
        if rows > 0
            && (difference.goal_x.is_empty() != self.goal_x.is_empty()
                || difference.sonar_counts.is_empty() != self.sonar_counts.is_empty())
        {
            return Err("the difference and its base do not have the same goal and sonar columns".into());
        }
        let mut out = self.clone();
        let starts = self.sonar_starts();
        let mut reading = 0;
        let mut at = 0;
        for (j, &id) in difference.id.iter().enumerate() {
            // Both id columns ascend, so one walk finds every row.
            while at < self.id.len() && self.id[at] < id {
                at += 1;
            }
            if self.id.get(at) != Some(&id) {
                return Err(format!(
                    "robot {id} is not in the state the difference is taken from, or is listed twice"
                ));
            }
            for (to, from) in out.reals_mut().into_iter().zip(difference.reals()) {
                if let (Some(to), Some(&from)) = (to.get_mut(at), from.get(j)) {
                    *to = f64::from_bits(to.to_bits() ^ from.to_bits());
                }
            }
            out.collisions[at] ^= difference.collisions[j];
            out.reached[at] ^= difference.reached[j];
            out.halted[at] ^= difference.halted[j];
            if let Some(&count) = difference.sonar_counts.get(j) {
                if count != self.sonar_counts[at] {
                    return Err(format!("robot {id} has another sonar count than in the state before"));
                }
                let count = count as usize;
                let to = &mut out.sonar_ranges[starts[at]..starts[at] + count];
                for (to, from) in to.iter_mut().zip(&difference.sonar_ranges[reading..reading + count]) {
                    *to = f64::from_bits(to.to_bits() ^ from.to_bits());
                }
                reading += count;
            }
            at += 1;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::frame::sample_columns as columns;

    fn bits(c: &RobotColumns) -> String {
        let reals: Vec<Vec<u64>> = c
            .reals()
            .iter()
            .map(|r| r.iter().map(|v| v.to_bits()).collect())
            .collect();
        let sonar: Vec<u64> = c.sonar_ranges.iter().map(|v| v.to_bits()).collect();
        format!(
            "{:?}",
            (
                &c.id,
                reals,
                &c.collisions,
                &c.reached,
                &c.halted,
                &c.sonar_counts,
                sonar
            )
        )
    }

    #[test]
    fn a_difference_lists_only_changed_robots_and_is_undone_exactly() {
        let before = columns(6, 0.0);
        let mut after = before.clone();
        after.x[1] += 0.25;
        after.clearance[1] = f64::INFINITY;
        after.halted[4] = !after.halted[4];
        after.sonar_ranges[9] = f64::NAN; // robot 4's second reading
        let mut d = Differences::default();
        let stored = d.between(&after, &before).unwrap().clone();
        assert_eq!(stored.id, vec![2, 8], "robots 1 and 4 (ids 2 and 8) changed");
        assert_eq!(stored.sonar_counts, vec![2, 2]);
        assert_eq!(
            stored.y,
            vec![0.0, 0.0],
            "unchanged values of a changed robot XOR to zero"
        );
        assert_eq!(bits(&before.with_difference(&stored).unwrap()), bits(&after));
        // At rest, nothing is stored, and the empty difference survives CBOR.
        let none = d.between(&before, &before).unwrap();
        assert!(none.is_empty() && none.sonar_ranges.is_empty());
        let mut bytes = Vec::new();
        ciborium::into_writer(none, &mut bytes).unwrap();
        let none: RobotColumns = ciborium::from_reader(&bytes[..]).unwrap();
        assert_eq!(bits(&before.with_difference(&none).unwrap()), bits(&before));
    }

    #[test]
    fn a_moved_goal_is_differenced_with_its_robot_alone() {
        let mut before = columns(4, 0.0);
        before.goal_x = vec![1.0, 2.0, 3.0, 4.0];
        before.goal_y = vec![f64::NAN; 4];
        let mut after = before.clone();
        after.goal_x[2] = 9.5;
        let stored = Differences::default().between(&after, &before).unwrap().clone();
        assert_eq!((stored.id.as_slice(), stored.goal_x.len()), (&[4][..], 1));
        assert_eq!(bits(&before.with_difference(&stored).unwrap()), bits(&after));
    }

    #[test]
    fn a_difference_of_candidate_rows_is_the_whole_comparisons() {
        let before = columns(6, 0.0);
        let mut after = before.clone();
        after.sonar_ranges.clear();
        after.sonar_counts.clear();
        let mut before = before;
        before.sonar_ranges.clear();
        before.sonar_counts.clear();
        after.x[1] += 0.5;
        after.halted[4] = !after.halted[4];
        after.clearance[5] = -0.0;
        let mut d = Differences::default();
        let whole = bits(d.between(&after, &before).unwrap());
        // Candidates that hold every changed row, and some that did not change.
        let some = bits(d.between_rows(&after, &before, &[0, 1, 3, 4, 5, 9]).unwrap());
        assert_eq!(some, whole);
        assert_eq!(d.between(&after, &before).unwrap().id, vec![2, 8, 10]);
    }

    #[test]
    fn a_difference_of_every_robot_is_undone_too() {
        // Every robot moved: the stored difference lists them all.
        let (before, after) = (columns(5, 0.0), columns(5, 1.0));
        let stored = Differences::default().between(&after, &before).unwrap().clone();
        assert_eq!(stored.id, after.id, "ids stay readable");
        assert_ne!(stored.x, after.x);
        assert_eq!(bits(&before.with_difference(&stored).unwrap()), bits(&after));
        let mut goals = (before.clone(), after.clone());
        for (c, shift) in [(&mut goals.0, 0.0), (&mut goals.1, 2.0)] {
            c.goal_x = c.x.iter().map(|x| x + shift).collect();
            c.goal_y = vec![f64::NAN; 5];
        }
        let stored = Differences::default().between(&goals.1, &goals.0).unwrap().clone();
        assert_eq!(bits(&goals.0.with_difference(&stored).unwrap()), bits(&goals.1));
    }

    #[test]
    fn other_robots_are_never_differenced_and_a_foreign_difference_is_refused() {
        let before = columns(5, 0.0);
        let mut d = Differences::default();
        assert!(d.between(&columns(4, 1.0), &before).is_none());
        let mut other_ids = columns(5, 1.0);
        other_ids.id[2] = 99;
        assert!(d.between(&other_ids, &before).is_none());
        let mut rings = columns(5, 1.0);
        rings.sonar_counts[0] = 3;
        rings.sonar_ranges.push(0.5);
        assert!(d.between(&rings, &before).is_none());
        let stored = d.between(&columns(5, 1.0), &before).unwrap().clone();
        let err = other_ids.with_difference(&stored).unwrap_err();
        assert!(err.contains("robot 4 is not in the state"), "{err}");
        let mut twice = stored.clone();
        twice.id[1] = twice.id[0];
        assert!(before.with_difference(&twice).unwrap_err().contains("listed twice"));
        let mut ragged = stored.clone();
        ragged.x.pop();
        assert!(before.with_difference(&ragged).unwrap_err().contains("unequal length"));
        let mut ringless = stored;
        (ringless.sonar_counts, ringless.sonar_ranges) = (Vec::new(), Vec::new());
        assert!(
            before
                .with_difference(&ringless)
                .unwrap_err()
                .contains("same goal and sonar")
        );
    }
}
