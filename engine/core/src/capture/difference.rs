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
        if now.id != base.id
            || now.sonar_counts != base.sonar_counts
            || now.goal_x.len() != base.goal_x.len()
            || now.check().is_err()
            || base.check().is_err()
        {
            return None;
        }
        // Every value XORed in one pass over both steps, each robot's XORed
        // bits ORed together on the way: nonzero where the robot changed.
        let (out, changed) = (&mut self.columns, &mut self.changed);
        changed.clear();
        changed.resize(now.len(), 0);
        for ((a, b), out) in now.reals().into_iter().zip(base.reals()).zip(out.reals_mut()) {
            out.clear();
            out.extend(a.iter().zip(b).zip(changed.iter_mut()).map(|((&x, &y), c)| {
                let d = x.to_bits() ^ y.to_bits();
                *c |= d;
                f64::from_bits(d)
            }));
        }
        out.id.clone_from(&now.id);
        out.sonar_counts.clone_from(&now.sonar_counts);
        out.collisions.clear();
        let pairs = now.collisions.iter().zip(&base.collisions).zip(changed.iter_mut());
        out.collisions.extend(pairs.map(|((&x, &y), c)| {
            *c |= u64::from(x ^ y);
            x ^ y
        }));
        let flags = |a: &[bool], b: &[bool], out: &mut Vec<bool>, changed: &mut [u64]| {
            out.clear();
            out.extend(a.iter().zip(b).zip(changed.iter_mut()).map(|((&x, &y), c)| {
                *c |= u64::from(x != y);
                x != y
            }));
        };
        flags(&now.reached, &base.reached, &mut out.reached, changed);
        flags(&now.halted, &base.halted, &mut out.halted, changed);
        out.sonar_ranges.clear();
        let pairs = now.sonar_ranges.iter().zip(&base.sonar_ranges);
        out.sonar_ranges
            .extend(pairs.map(|(&x, &y)| f64::from_bits(x.to_bits() ^ y.to_bits())));
        self.sonar_starts.clear();
        if !out.sonar_ranges.is_empty() {
            self.sonar_starts = out.sonar_starts();
            let starts = &self.sonar_starts;
            for (i, changed) in changed.iter_mut().enumerate() {
                let span = starts[i]..starts[i] + out.sonar_counts[i] as usize;
                *changed |= out.sonar_ranges[span].iter().fold(0, |acc, v| acc | v.to_bits());
            }
        }
        self.rows.clear();
        self.rows
            .extend(changed.iter().enumerate().filter(|(_, c)| **c != 0).map(|(i, _)| i));
        if self.rows.len() < now.len() {
            self.keep_changed_rows();
        }
        Some(&self.columns)
    }

    /// Cuts every column down to the robots in `rows`, in place.
    fn keep_changed_rows(&mut self) {
        let (c, rows, starts) = (&mut self.columns, &self.rows, &self.sonar_starts);
        fn keep<T: Copy>(rows: &[usize], column: &mut Vec<T>) {
            if column.is_empty() {
                return;
            }
            // Rows ascend, so each value moves down or stays.
            for (to, &from) in rows.iter().enumerate() {
                column[to] = column[from];
            }
            column.truncate(rows.len());
        }
        if !c.sonar_ranges.is_empty() {
            let mut to = 0;
            for &i in rows {
                let count = c.sonar_counts[i] as usize;
                c.sonar_ranges.copy_within(starts[i]..starts[i] + count, to);
                to += count;
            }
            c.sonar_ranges.truncate(to);
        }
        for column in c.reals_mut() {
            keep(rows, column);
        }
        keep(rows, &mut c.id);
        keep(rows, &mut c.sonar_counts);
        keep(rows, &mut c.collisions);
        keep(rows, &mut c.reached);
        keep(rows, &mut c.halted);
    }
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
