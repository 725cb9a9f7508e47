//! CPU time of this process's threads, read from Linux's `/proc` (nothing
//! elsewhere): the bench splits a recorded run's CPU between the threads the
//! simulation already had and the ones the recorder started.

use std::collections::BTreeMap;

/// Each live thread's CPU time so far, ns, by thread id.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ThreadTimes(BTreeMap<u64, u64>);

impl ThreadTimes {
    /// The process's threads now, or `None` where `/proc` does not tell.
    pub fn now() -> Option<Self> {
        let mut times = BTreeMap::new();
        for entry in std::fs::read_dir("/proc/self/task").ok()? {
            let entry = entry.ok()?;
            let Some(id) = entry.file_name().to_str().and_then(|s| s.parse().ok()) else {
                continue;
            };
            // A thread that ended since the listing has no times left: skip it.
            if let Some(ns) = std::fs::read_to_string(entry.path().join("schedstat"))
                .ok()
                .and_then(|s| s.split_whitespace().next()?.parse().ok())
            {
                times.insert(id, ns);
            }
        }
        Some(Self(times))
    }

    /// CPU seconds from `before` to `self`: of the threads alive at both
    /// (the simulation's), and of those started in between (the recorder's).
    pub fn since(&self, before: &Self) -> (f64, f64) {
        let (mut old, mut new) = (0u64, 0u64);
        for (id, &ns) in &self.0 {
            match before.0.get(id) {
                Some(&was) => old += ns.saturating_sub(was),
                None => new += ns,
            }
        }
        (old as f64 * 1e-9, new as f64 * 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_busy_new_thread_counts_as_new_and_this_one_as_old() {
        let Some(before) = ThreadTimes::now() else {
            return; // no /proc here
        };
        let spin = |seconds: f64| {
            let start = std::time::Instant::now();
            let mut x = 0u64;
            while start.elapsed().as_secs_f64() < seconds {
                x = std::hint::black_box(x.wrapping_add(1));
            }
        };
        let (sender, receiver) = std::sync::mpsc::channel();
        let worker = std::thread::spawn(move || {
            spin(0.05);
            // Stay alive until sampled, as a recorder's writers do.
            receiver.recv().ok();
        });
        spin(0.02);
        std::thread::sleep(std::time::Duration::from_millis(80));
        let after = ThreadTimes::now().expect("read before");
        sender.send(()).unwrap();
        worker.join().unwrap();
        let (old, new) = after.since(&before);
        assert!(new >= 0.04, "the new thread spun 0.05 s, counted {new}");
        assert!(old >= 0.015, "this thread spun 0.02 s, counted {old}");
    }
}
