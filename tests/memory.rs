//! Recording memory stays bounded: both writers' queues apply back-pressure
//! instead of growing, and a run this long writes its `.rrd` without Rerun's
//! in-memory chunk manifest, so a long recorded run's resident memory at its
//! end is about what it was early on. One test in its own binary, so that no other
//! test shares the process whose memory it reads.

mod common;

use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_record::{RecordConfig, Recorder};

/// This process's resident set, KiB (Linux).
fn rss_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("Linux /proc");
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .expect("VmRSS in /proc/self/status")
}

#[test]
fn fifty_thousand_recorded_steps_keep_memory_flat() {
    let dir = std::env::temp_dir().join(format!("swarmsim-memory-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = common::parse(&common::crowd(200, 50_000));
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
    let config = RecordConfig {
        mcap: Some(dir.join("long.mcap")),
        rerun: Some(swarmsim_record::RerunTarget::Save(dir.join("long.rrd"))),
        keyframe_every: 100,
        resumed_from: None,
    };
    let mut recorder = Recorder::start(&mut sim, &config).unwrap();
    let mut early = 0;
    while !sim.is_finished() {
        sim.step();
        recorder.record(&mut sim).unwrap();
        if sim.step_count() == 5_000 {
            early = rss_kib();
        }
    }
    let late = rss_kib();
    recorder.finish(&mut sim, true).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(sim.step_count(), 50_000);
    println!("resident memory: {early} KiB at step 5,000, {late} KiB at step 50,000");
    assert!(
        late as f64 <= 1.2 * early as f64,
        "resident memory grew from {early} KiB at step 5,000 to {late} KiB at step 50,000"
    );
}
