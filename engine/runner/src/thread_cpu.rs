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

    /// This thread's CPU time so far, s.
    fn own_cpu() -> f64 {
        let text = std::fs::read_to_string("/proc/thread-self/schedstat").expect("/proc is there");
        text.split_whitespace()
            .next()
            .and_then(|s| s.parse::<u64>().ok())
            .expect("a count") as f64
            * 1e-9
    }

    /// Spins until this thread has used `seconds` more of CPU time, however
    /// busy the machine (the tests beside this one share it).
    fn spin(seconds: f64) {
        let start = own_cpu();
        let mut x = 0u64;
        while own_cpu() - start < seconds {
            for _ in 0..10_000 {
                x = std::hint::black_box(x.wrapping_add(1));
            }
        }
    }

    #[test]
    fn a_busy_new_thread_counts_as_new_and_this_one_as_old() {
        let Some(before) = ThreadTimes::now() else {
            return; // no /proc here
        };
        let (sender, receiver) = std::sync::mpsc::channel();
        let (spun, done) = std::sync::mpsc::channel();
        let worker = std::thread::spawn(move || {
            spin(0.05);
            spun.send(()).unwrap();
            // Stay alive until sampled, as a recorder's writers do.
            receiver.recv().ok();
        });
        spin(0.02);
        done.recv().unwrap();
        let after = ThreadTimes::now().expect("read before");
        sender.send(()).unwrap();
        worker.join().unwrap();
        let (old, new) = after.since(&before);
        assert!(new >= 0.05, "the new thread spun 0.05 s, counted {new}");
        assert!(old >= 0.02, "this thread spun 0.02 s, counted {old}");
    }
}
