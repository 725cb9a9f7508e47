//! Recordings: byte-identical MCAP on any thread count, read back with the
//! mcap crate, replay and resume, interruption, and corrupt files.

mod common;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use swarmsim_core::capture::StepFrame;
use swarmsim_core::capture::frame::RobotColumns;
use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_record::reader::RecordingFile;
use swarmsim_record::{RecordConfig, RerunTarget};
use swarmsim_runner::config::{RecordOptions, RerunOutput, ResumeConfig};
use swarmsim_runner::recordings::{Verdict, compare};
use swarmsim_runner::run::drive_until;

fn temp_dir(name: &str) -> common::Scratch {
    common::temp_dir("recording", name)
}

fn mcap_only(path: &Path) -> RecordConfig {
    RecordConfig {
        mcap: Some(path.to_owned()),
        rerun: None,
        keyframe_every: 25,
        resumed_from: None,
    }
}

/// Runs `text` to the end with recording; returns the per-step hashes seen live.
fn record(text: &str, config: &RecordConfig, threads: usize) -> Vec<u64> {
    let scenario = common::parse(text);
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::with_threads(threads)).unwrap();
    let mut recorder = swarmsim_record::Recorder::start(&mut sim, config).unwrap();
    let mut hashes = Vec::new();
    while !sim.is_finished() {
        sim.step();
        recorder.record(&mut sim).unwrap();
        hashes.push(sim.state_hash());
    }
    recorder.finish(&mut sim, true).unwrap();
    hashes
}

#[test]
fn mcap_bytes_are_identical_on_one_and_four_threads() {
    let dir = temp_dir("bytes");
    let text = common::crowd(2500, 30);
    let (a, b, c) = (dir.join("a.mcap"), dir.join("b.mcap"), dir.join("c.mcap"));
    record(&text, &mcap_only(&a), 1);
    record(&text, &mcap_only(&b), 4);
    record(&text, &mcap_only(&c), 1);
    let (a, b, c) = (
        std::fs::read(a).unwrap(),
        std::fs::read(b).unwrap(),
        std::fs::read(c).unwrap(),
    );
    assert!(a.len() > 10_000);
    assert!(a == c, "two single-thread runs wrote different bytes");
    assert!(a == b, "1 and 4 threads wrote different bytes");
}

#[test]
fn the_mcap_crate_reads_every_step_back() {
    let dir = temp_dir("read");
    let path = dir.join("run.mcap");
    let text = common::crowd(60, 80);
    let live = record(&text, &mcap_only(&path), 1);
    let bytes = std::fs::read(&path).unwrap();
    // Independent of our reader: the mcap crate's own summary and stream.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let topics: std::collections::BTreeSet<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
    for topic in ["/world/state", "/world/keyframe", "/scene", "/tf", "/events"] {
        assert!(topics.contains(topic), "missing channel {topic}");
    }
    let scene_schema = summary
        .channels
        .values()
        .find(|c| c.topic == "/scene")
        .unwrap()
        .schema
        .clone()
        .unwrap();
    assert_eq!(scene_schema.name, "foxglove.SceneUpdate");
    let mut steps = Vec::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == "/world/state" {
            let frame: StepFrame = ciborium::from_reader(&message.data[..]).unwrap();
            assert_eq!(message.log_time, (frame.step as f64 * 0.05 * 1e9).round() as u64);
            // A difference lists only the robots that changed since the step before.
            match frame.xor_base {
                None => assert_eq!(frame.robots.len(), 60),
                Some(_) => assert!(frame.robots.len() <= 60 && frame.robots.id.is_sorted()),
            }
            assert_eq!(frame.hash, live[frame.step as usize - 1], "step {}", frame.step);
            steps.push(frame.step);
        }
    }
    assert_eq!(steps, (1..=80).collect::<Vec<u64>>());
    let file = RecordingFile::open(&path).unwrap();
    assert_eq!(file.scenario_text().unwrap(), text);
    assert_eq!(file.run_number("seed").unwrap(), 11);
    assert_eq!(file.result_metadata().unwrap().unwrap()["complete"], "true");
}

#[test]
fn replay_matches_and_names_the_first_differing_step() {
    let dir = temp_dir("replay");
    let path = dir.join("run.mcap");
    let text = common::crowd(40, 60);
    record(&text, &mcap_only(&path), 1);
    let file = RecordingFile::open(&path).unwrap();
    let engine = common::engine();
    let same = common::parse(&text);
    let mut sim = Simulation::new(&engine, &same, SimOptions::default()).unwrap();
    assert_eq!(compare(&mut sim, &file, 0).unwrap(), Verdict::Matches { steps: 60 });
    // A scenario that drives differently diverges at its first step.
    let other = common::parse(&text.replace("type = \"go_to_goal\"", "type = \"go_to_goal\", k_omega = 2.0"));
    let mut sim = Simulation::new(&engine, &other, SimOptions::default()).unwrap();
    assert!(matches!(
        compare(&mut sim, &file, 0).unwrap(),
        Verdict::Differs { step: 1, .. }
    ));
    assert_eq!(
        swarmsim_runner::recordings::replay(&path, 2).unwrap(),
        Verdict::Matches { steps: 60 }
    );
}

#[test]
fn a_recording_that_starts_after_a_warm_up_replays_from_the_start() {
    let dir = temp_dir("warm_up");
    let path = dir.join("run.mcap");
    let text = common::crowd(40, 60);
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, &common::parse(&text), SimOptions::default()).unwrap();
    for _ in 0..20 {
        sim.step();
    }
    let mut recorder = swarmsim_record::Recorder::start(&mut sim, &mcap_only(&path)).unwrap();
    while !sim.is_finished() {
        sim.step();
        recorder.record(&mut sim).unwrap();
    }
    recorder.finish(&mut sim, true).unwrap();
    let file = RecordingFile::open(&path).unwrap();
    assert_eq!(file.frames().next().unwrap().unwrap().step, 21);
    let mut fresh = Simulation::new(&engine, &common::parse(&text), SimOptions::default()).unwrap();
    assert_eq!(compare(&mut fresh, &file, 0).unwrap(), Verdict::Matches { steps: 40 });
    assert_eq!(
        swarmsim_runner::recordings::replay(&path, 2).unwrap(),
        Verdict::Matches { steps: 40 }
    );
}

fn check_resume(name: &str, text: &str) {
    check_resume_from(name, text, &[0, 37, 50, 119]);
}

fn check_resume_from(name: &str, text: &str, steps: &[u64]) {
    let dir = temp_dir(name);
    let path = dir.join("run.mcap");
    let original = record(text, &mcap_only(&path), 1);
    let record = RecordOptions {
        rerun: RerunOutput::Off,
        mcap: true,
        keyframe_every: 25,
    };
    for &from in steps.iter().filter(|&&s| (s as usize) < original.len()) {
        let out = dir.join(format!("from{from}"));
        let report = swarmsim_runner::recordings::resume(&ResumeConfig {
            file: path.clone(),
            from_step: Some(from),
            out,
            record: record.clone(),
            threads: 1,
            quiet: true,
        })
        .unwrap();
        assert_eq!(
            report.final_hash,
            *original.last().unwrap(),
            "{name}: resume from {from}"
        );
        let continuation = RecordingFile::open(report.files.mcap.as_ref().unwrap()).unwrap();
        let hashes: Vec<u64> = continuation.frames().map(|f| f.unwrap().hash).collect();
        assert_eq!(hashes, original[from as usize..], "{name}: resume from {from}");
        // The swarm metrics too (running sums, "formed after"): the state hash does not cover them.
        let metrics = |file: &RecordingFile| -> Vec<String> {
            file.frames()
                .map(|f| f.unwrap())
                .filter(|f| f.step > from)
                .map(|f| format!("{}: {:?}", f.step, f.metrics))
                .collect()
        };
        let whole = RecordingFile::open(&path).unwrap();
        let (theirs, mine) = (metrics(&whole), metrics(&continuation));
        if let Some(i) = (0..theirs.len()).find(|&i| theirs.get(i) != mine.get(i)) {
            panic!(
                "{name}: resumed from {from}, the metrics differ first at\n  original {}\n  resumed  {}",
                theirs[i],
                mine.get(i).map_or("(none)", String::as_str)
            );
        }
    }
}

#[test]
fn resume_continues_exactly_as_the_original() {
    let go_to_goal = common::crowd(80, 120).replace("collision_response = \"block\"", "collision_response = \"stop\"");
    check_resume("resume-stop", &go_to_goal);
    // F2 reads the robot index and carries its own fields: resume must restore both paths.
    let f2 = common::crowd(300, 120).replace("type = \"go_to_goal\"", "type = \"f2\"");
    check_resume("resume-f2-block", &f2);
}

#[test]
fn an_interrupted_run_leaves_a_finalised_readable_recording() {
    let dir = temp_dir("interrupt");
    let config = RecordConfig {
        mcap: Some(dir.join("cut.mcap")),
        rerun: Some(RerunTarget::Save(dir.join("cut.rrd"))),
        keyframe_every: 100,
        resumed_from: None,
    };
    // Long enough that only the stop ends it; the timer stops it in any case.
    let scenario = common::parse(&common::crowd(500, 200_000));
    let engine = common::engine();
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::default()).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let setter = stop.clone();
    let partial = dir.join("cut.mcap.partial");
    let timer = std::thread::spawn(move || {
        // Stop once the run is well under way, however loaded the machine is,
        // and after 30 s at the latest.
        let started = std::time::Instant::now();
        while !partial.exists() && started.elapsed() < std::time::Duration::from_secs(30) {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        std::thread::sleep(std::time::Duration::from_millis(300));
        setter.store(true, std::sync::atomic::Ordering::SeqCst);
    });
    let report = drive_until(&mut sim, &config, true, &stop).unwrap();
    timer.join().unwrap();
    assert!(report.interrupted && report.steps > 0 && report.steps < 200_000);
    let file = RecordingFile::open(&dir.join("cut.mcap")).unwrap();
    let result = file.result_metadata().unwrap().unwrap();
    assert_eq!(result["complete"], "false");
    assert_eq!(result["steps"], report.steps.to_string());
    assert_eq!(file.frames().count() as u64, report.steps);
    assert!(std::fs::metadata(dir.join("cut.rrd")).unwrap().len() > 1000);
}

#[test]
fn corrupt_and_truncated_recordings_give_errors_not_panics() {
    let dir = temp_dir("corrupt");
    let path = dir.join("good.mcap");
    record(&common::crowd(30, 40), &mcap_only(&path), 1);
    let good = std::fs::read(&path).unwrap();
    let bad = dir.join("bad.mcap");
    let try_all = |bytes: &[u8]| {
        std::fs::write(&bad, bytes).unwrap();
        let outcome = std::panic::catch_unwind(|| match RecordingFile::open(&bad) {
            Err(e) => Err(e.to_string()),
            Ok(file) => {
                let frames: Result<Vec<_>, _> = file.frames().collect();
                let text = file.scenario_text();
                frames.map(|_| ()).and(text.map(|_| ())).map_err(|e| e.to_string())
            }
        });
        outcome.expect("reading a damaged recording must not panic")
    };
    let mut rejected = 0;
    for cut in (0..good.len()).step_by(997) {
        if try_all(&good[..cut]).is_err() {
            rejected += 1;
        }
    }
    assert!(rejected > 0);
    for (i, position) in (64..good.len()).step_by((good.len() / 400).max(1)).enumerate() {
        let mut flipped = good.clone();
        flipped[position] ^= 0x5a ^ (i as u8);
        let _ = try_all(&flipped);
    }
    let err = try_all(b"definitely not an mcap").unwrap_err();
    assert!(err.contains("not an MCAP"), "{err}");
}

#[test]
fn a_state_stored_against_a_missing_step_is_an_error_and_the_rest_decode_exactly() {
    let dir = temp_dir("xor-gap");
    let path = dir.join("good.mcap");
    let live = record(&common::crowd(30, 40), &mcap_only(&path), 1);
    let good = std::fs::read(&path).unwrap();
    let file = RecordingFile::open(&path).unwrap();
    let frames: Vec<_> = file.frames().collect::<Result<_, _>>().unwrap();
    // Restored columns are the run's: every frame's hash is the live one, and
    // most frames were stored as differences (keyframes every 25 steps).
    assert_eq!(frames.iter().map(|f| f.hash).collect::<Vec<_>>(), live);
    assert!(frames.iter().all(|f| f.xor_base.is_none()));
    let mut sim = Simulation::new(
        &common::engine(),
        &common::parse(&common::crowd(30, 40)),
        SimOptions::default(),
    )
    .unwrap();
    while !sim.is_finished() {
        sim.step();
    }
    let end = swarmsim_core::capture::FrameCapture::new(sim.world_mut()).capture(sim.world());
    assert_eq!(
        frames.last().unwrap().robots,
        end.robots,
        "the last state's columns, restored"
    );
    let mut differenced = 0;
    // The same file without the state of step 7: step 8 was stored against it.
    let gap = dir.join("gap.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&gap).unwrap())).unwrap();
        let mut channels = std::collections::BTreeMap::new();
        for message in mcap::MessageStream::new(&good).unwrap() {
            let message = message.unwrap();
            let ch = &message.channel;
            if ch.topic == "/world/state" {
                let frame: StepFrame = ciborium::from_reader(&message.data[..]).unwrap();
                differenced += usize::from(frame.xor_base.is_some());
                if frame.step == 40 {
                    assert_eq!(
                        frame.xor_base,
                        Some(39),
                        "the last state (compared above) was stored as a difference"
                    );
                }
                if frame.step == 7 {
                    continue;
                }
            }
            let id = *channels.entry(ch.id).or_insert_with(|| {
                let schema = ch
                    .schema
                    .as_ref()
                    .map_or(0, |s| w.add_schema(&s.name, &s.encoding, &s.data).unwrap());
                w.add_channel(schema, &ch.topic, &ch.message_encoding, &ch.metadata)
                    .unwrap()
            });
            let header = mcap::records::MessageHeader {
                channel_id: id,
                sequence: message.sequence,
                log_time: message.log_time,
                publish_time: message.publish_time,
            };
            w.write_to_known_channel(&header, &message.data).unwrap();
        }
        w.finish().unwrap();
    }
    assert!(
        differenced > frames.len() / 2,
        "{differenced} of {} differenced",
        frames.len()
    );
    let file = RecordingFile::open(&gap).unwrap();
    let decoded: Vec<_> = file.frames().collect();
    assert_eq!(decoded.iter().take_while(|f| f.is_ok()).count(), 6);
    let err = decoded[6].as_ref().unwrap_err().to_string();
    assert!(err.contains("step 8") && err.contains("from step 7"), "{err}");
}

/// A copy of the recording at `from` whose `swarmsim.run` record is edited by `edit`.
fn rewrite_run_metadata(from: &Path, to: &Path, edit: impl Fn(&mut std::collections::BTreeMap<String, String>)) {
    rewrite(from, to, edit, |_| {});
}

/// A copy of the recording at `from`, its `swarmsim.run` record edited by
/// `edit_run` and each message by `edit_message`.
fn rewrite(
    from: &Path,
    to: &Path,
    edit_run: impl Fn(&mut std::collections::BTreeMap<String, String>),
    edit_message: impl Fn(&mut mcap::Message<'_>),
) {
    let bytes = std::fs::read(from).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(to).unwrap())).unwrap();
    for index in &summary.metadata_indexes {
        let mut record = mcap::read::metadata(&bytes, index).unwrap();
        if record.name == "swarmsim.run" {
            edit_run(&mut record.metadata);
        }
        w.write_metadata(&record).unwrap();
    }
    for index in &summary.attachment_indexes {
        w.attach(&mcap::read::attachment(&bytes, index).unwrap()).unwrap();
    }
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let mut message = message.unwrap();
        edit_message(&mut message);
        w.write(&message).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn replay_and_resume_refuse_another_format_version_and_name_both() {
    let dir = temp_dir("format");
    let path = dir.join("run.mcap");
    record(&common::crowd(30, 40), &mcap_only(&path), 1);
    // The file as written replays: the copying itself changes nothing that matters.
    let same = dir.join("same.mcap");
    rewrite_run_metadata(&path, &same, |_| {});
    assert_eq!(swarmsim(&["replay", same.to_str().unwrap()]).0, Some(0));

    let older = dir.join("older.mcap");
    rewrite_run_metadata(&path, &older, |m| {
        m.insert("format_version".into(), "0".into());
    });
    let unversioned = dir.join("unversioned.mcap");
    rewrite_run_metadata(&path, &unversioned, |m| {
        m.remove("format_version");
    });
    for file in [&older, &unversioned] {
        let name = file.to_str().unwrap();
        let out = dir.join("resumed");
        for args in [
            vec!["replay", name],
            vec!["resume", name, "--from-step", "25", "--out", out.to_str().unwrap()],
        ] {
            let (code, stderr) = swarmsim(&args);
            assert_eq!(code, Some(2), "{args:?}: {stderr}");
            assert!(
                stderr.contains("format version 0") && stderr.contains("versions 1 to 3"),
                "{args:?} should name both versions: {stderr}"
            );
            assert!(!stderr.contains("panicked") && !stderr.contains("hash"), "{stderr}");
            assert!(!out.exists(), "a refused resume writes nothing");
        }
        // `info` still describes the file.
        let (code, _) = swarmsim(&["info", name]);
        assert_eq!(code, Some(0));
    }
}

/// The CLI's exit code and standard error for `args`.
fn swarmsim(args: &[&str]) -> (Option<i32>, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(args)
        .output()
        .unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The columns' CBOR: equal exactly when every value is, bit for bit (NaN too).
fn cbor_of(c: &RobotColumns) -> Vec<u8> {
    let mut bytes = Vec::new();
    ciborium::into_writer(c, &mut bytes).unwrap();
    bytes
}

/// `now`'s columns XORed with `base`'s as format 1 stores a difference: every
/// robot listed, ids and sonar counts as they are.
fn format_1_difference(now: &RobotColumns, base: &RobotColumns) -> ciborium::Value {
    let map = |c: &RobotColumns| match ciborium::Value::serialized(c).unwrap() {
        ciborium::Value::Map(entries) => entries,
        other => panic!("columns are a map, not {other:?}"),
    };
    let base = map(base);
    let entries = (map(now).into_iter().zip(base))
        .map(|((key, value), (_, before))| {
            let kept = matches!(key.as_text(), Some("id" | "sonar_counts"));
            let value = match (value, before) {
                (ciborium::Value::Bytes(a), ciborium::Value::Bytes(b)) if !kept => {
                    ciborium::Value::Bytes(a.iter().zip(&b).map(|(x, y)| x ^ y).collect())
                }
                (value, _) => value,
            };
            (key, value)
        })
        .collect();
    ciborium::Value::Map(entries)
}

#[test]
fn a_format_1_recording_reads_and_replays_and_a_newer_format_is_refused() {
    let dir = temp_dir("format-1");
    let path = dir.join("run.mcap");
    record(&halting_crowd_with_sonar(120), &mcap_only(&path), 1);
    let truth: std::collections::BTreeMap<u64, RobotColumns> = RecordingFile::open(&path)
        .unwrap()
        .frames()
        .map(|f| f.map(|f| (f.step, f.robots)).unwrap())
        .collect();
    // The same run as format 1 wrote it: each difference lists every robot.
    let v1 = dir.join("v1.mcap");
    rewrite(
        &path,
        &v1,
        |m| {
            m.insert("format_version".into(), "1".into());
        },
        |message| {
            if message.channel.topic != "/world/state" {
                return;
            }
            let frame: StepFrame = ciborium::from_reader(&message.data[..]).unwrap();
            if let Some(base) = frame.xor_base {
                let mut stored = ciborium::Value::serialized(&frame).unwrap();
                if let ciborium::Value::Map(entries) = &mut stored {
                    for (key, value) in entries.iter_mut() {
                        if key.as_text() == Some("robots") {
                            *value = format_1_difference(&truth[&frame.step], &truth[&base]);
                        }
                    }
                }
                let mut bytes = Vec::new();
                ciborium::into_writer(&stored, &mut bytes).unwrap();
                message.data = std::borrow::Cow::Owned(bytes);
            }
        },
    );
    let listed = |file: &Path| -> Vec<usize> {
        let bytes = std::fs::read(file).unwrap();
        (mcap::MessageStream::new(&bytes).unwrap().map(Result::unwrap))
            .filter(|m| m.channel.topic == "/world/state")
            .map(|m| ciborium::from_reader::<StepFrame, _>(&m.data[..]).unwrap())
            .filter(|f| f.xor_base.is_some())
            .map(|f| f.robots.len())
            .collect()
    };
    assert!(listed(&v1).iter().all(|&n| n == 80), "format 1 lists every robot");
    assert!(
        listed(&path).iter().any(|&n| n < 80),
        "the current format leaves robots at rest out"
    );
    let decoded: Vec<_> = RecordingFile::open(&v1).unwrap().frames().map(Result::unwrap).collect();
    assert_eq!(decoded.len(), truth.len());
    for frame in &decoded {
        assert!(
            cbor_of(&frame.robots) == cbor_of(&truth[&frame.step]),
            "step {}",
            frame.step
        );
    }
    let (code, stderr) = swarmsim(&["replay", v1.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{stderr}");
    let resumed = dir.join("resumed");
    let args = [
        "resume",
        v1.to_str().unwrap(),
        "--from-step",
        "100",
        "--out",
        resumed.to_str().unwrap(),
    ];
    let (code, stderr) = swarmsim(&args);
    assert_eq!(code, Some(0), "{stderr}");
    // A version this build does not know yet is refused.
    let v4 = dir.join("v4.mcap");
    rewrite_run_metadata(&path, &v4, |m| {
        m.insert("format_version".into(), "4".into());
    });
    let (code, stderr) = swarmsim(&["replay", v4.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("format version 4") && stderr.contains("versions 1 to 3"),
        "{stderr}"
    );
}

#[test]
fn replay_names_exactly_the_first_step_that_diverges_late_in_a_run() {
    let dir = temp_dir("late");
    let path = dir.join("run.mcap");
    record(&common::crowd(60, 120), &mcap_only(&path), 1);
    // The same recording with one state's hash changed, well into the run.
    const LATE: u64 = 97;
    let altered = dir.join("altered.mcap");
    rewrite(
        &path,
        &altered,
        |_| {},
        |message| {
            if message.channel.topic != "/world/state" {
                return;
            }
            let mut value: ciborium::Value = ciborium::from_reader(&message.data[..]).unwrap();
            let map = value.as_map_mut().unwrap();
            let step = map.iter().find(|(k, _)| k.as_text() == Some("step")).unwrap().1.clone();
            if step == ciborium::Value::from(LATE) {
                let hash = map.iter_mut().find(|(k, _)| k.as_text() == Some("hash")).unwrap();
                hash.1 = ciborium::Value::from(0x0123_4567_89ab_cdef_u64);
                let mut data = Vec::new();
                ciborium::into_writer(&value, &mut data).unwrap();
                message.data = std::borrow::Cow::Owned(data);
            }
        },
    );
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(["replay", altered.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "a replay that differs fails: {stdout}");
    assert!(
        stdout.contains(&format!("differs first at step {LATE} (recorded hash 0123456789abcdef")),
        "{stdout}"
    );
    // And the unaltered copy replays clean.
    let same = std::process::Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(["replay", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(same.status.code(), Some(0));
}

#[test]
fn every_behaviour_resumes_exactly_from_several_steps() {
    // One shipped scene per behaviour that has state beyond the engine's:
    // sonar readings and modes, escape state, plans and assignments, routes.
    for name in [
        "u_trap",
        "sonar_room",
        "sonar_platoon_copy",
        "sonar_platoon_rigid",
        "coverage_obstacles",
        "convergence_50",
        "platoon_figure_eight",
        "grits_60",
    ] {
        let path = swarmsim_runner::catalogue::resolve(name).unwrap();
        let text = std::fs::read_to_string(path).unwrap();
        check_resume_from(name, &text, &[37, 50, 119, 600, 601, 1450]);
    }
}

/// Disc robots that stop for good at a collision, and sonar robots: robots
/// at rest and moving, with and without rings, in several tables.
fn halting_crowd_with_sonar(steps: u64) -> String {
    common::crowd(60, steps)
        .replace(r#"collision_response = "block""#, r#"collision_response = "stop""#)
        .replace("radius = 0.25\n", "")
        + r#"
[[robot_groups]]
count = 20
robot = { preset = "p3dx" }
layout = { type = "random", min = [1.0, 1.0], max = [119.0, 119.0] }
goals = { type = "random", min = [5.0, 5.0], max = [115.0, 115.0] }
"#
}

#[test]
fn every_stored_difference_decodes_to_the_live_frame_bit_for_bit() {
    let dir = temp_dir("differences");
    let path = dir.join("run.mcap");
    let text = halting_crowd_with_sonar(150);
    record(&text, &mcap_only(&path), 1);
    // The stored form: how many robots each difference lists.
    let mut listed = Vec::new();
    for message in mcap::MessageStream::new(&std::fs::read(&path).unwrap()).unwrap() {
        let message = message.unwrap();
        if message.channel.topic == "/world/state" {
            let frame: StepFrame = ciborium::from_reader(&message.data[..]).unwrap();
            if frame.xor_base.is_some() {
                listed.push((frame.robots.len(), frame.robots.sonar_ranges.len()));
            }
        }
    }
    assert!(
        listed.iter().any(|&(n, _)| n < 80),
        "robots at rest are left out: {listed:?}"
    );
    assert!(
        listed.iter().any(|&(_, sonars)| sonars > 0),
        "sonar readings are differenced"
    );
    // The same run again, live: every decoded step's columns are the live
    // ones, byte for byte in CBOR (NaN and infinity included).
    let mut sim = Simulation::new(&common::engine(), &common::parse(&text), SimOptions::default()).unwrap();
    let mut capture = swarmsim_core::capture::FrameCapture::new(sim.world_mut());
    let file = RecordingFile::open(&path).unwrap();
    let mut decoded = 0;
    for stored in file.frames() {
        sim.step();
        let (live, stored) = (capture.capture(sim.world()), stored.unwrap());
        assert_eq!((stored.step, stored.hash), (live.step, live.hash));
        assert!(
            cbor_of(&stored.robots) == cbor_of(&live.robots),
            "step {}: other columns",
            live.step
        );
        decoded += 1;
    }
    assert_eq!(decoded, 150);
}

#[test]
fn a_frame_lists_every_robot_in_id_order_whichever_table_it_is_stored_in() {
    // Sonar robots, disc robots and robots halted by a collision sit in
    // different tables; the index has put storage in spatial order.
    let text = halting_crowd_with_sonar(200);
    let mut sim = Simulation::new(&common::engine(), &common::parse(&text), SimOptions::default()).unwrap();
    let mut capture = swarmsim_core::capture::FrameCapture::new(sim.world_mut());
    let mut tables_seen = 0;
    for _ in 0..120 {
        sim.step();
        let frame = capture.capture(sim.world());
        // Worked out from the frame's copies, and again here from the world.
        assert_eq!(frame.hash, sim.state_hash(), "the frame's hash is the world's");
        let r = &frame.robots;
        assert!(r.id.windows(2).all(|w| w[0] < w[1]), "ids ascending");
        let world = sim.world_mut();
        tables_seen = tables_seen.max(world.archetypes().len());
        let mut robots = world.query::<(
            &swarmsim_core::components::RobotId,
            &swarmsim_core::components::Pose,
            &swarmsim_core::components::Twist,
            &swarmsim_core::components::VelocityCommand,
            &swarmsim_core::measures::RobotMeasures,
            &swarmsim_core::measures::Proximity,
            swarmsim_core::prelude::Has<swarmsim_core::components::Halted>,
            Option<&swarmsim_core::sensing::SonarReadings>,
        )>();
        let mut ranges = Vec::new();
        for (id, pose, twist, command, measures, proximity, halted, sonar) in robots.iter(world) {
            let k = r.id.binary_search(&id.0).expect("every robot is in the frame");
            // Every column, bit for bit, from the robot's own components.
            let columns = [
                (r.x[k], pose.position.x),
                (r.y[k], pose.position.y),
                (r.heading[k], pose.heading),
                (r.v[k], twist.v),
                (r.omega[k], twist.omega),
                (r.command_v[k], command.v),
                (r.command_omega[k], command.omega),
                (r.path_length[k], measures.path_length),
                (r.distance_to_goal[k], measures.distance_to_goal),
                (r.clearance[k], proximity.clearance),
                (r.min_clearance[k], measures.min_clearance),
            ];
            for (column, (stored, own)) in columns.into_iter().enumerate() {
                assert_eq!(stored.to_bits(), own.to_bits(), "robot {}, column {column}", id.0);
            }
            assert_eq!(r.collisions[k], measures.collisions);
            assert_eq!((r.reached[k], r.halted[k]), (measures.reached, halted));
            let own = sonar.map_or(&[][..], |s| &s.ranges[..]);
            assert_eq!(r.sonar_counts[k] as usize, own.len());
            ranges.push((id.0, own.to_vec()));
        }
        ranges.sort_by_key(|(id, _)| *id);
        let concatenated: Vec<f64> = ranges.into_iter().flat_map(|(_, r)| r).collect();
        assert_eq!(
            r.sonar_ranges.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            concatenated.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
    let last = capture.capture(sim.world());
    assert!(last.robots.halted.iter().any(|&h| h), "collisions halted robots");
    assert!(tables_seen >= 3, "robots spread over several tables");
}
