//! Recordings that survive a crash: the real binary is killed with SIGKILL
//! at seeded moments while it records; each time the unfinished file is
//! described, recovered, replayed to its last step and resumed from its last
//! keyframe, and the resumed run must end on the uninterrupted run's hash.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use swarmsim_core::hashing::mix64;
use swarmsim_record::reader::RecordingFile;

fn swarmsim(args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(args)
        .output()
        .expect("binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn temp_dir(name: &str) -> common::Scratch {
    common::temp_dir("crash", name)
}

/// The final hash a finished recording states.
fn final_hash(mcap: &Path) -> String {
    let file = RecordingFile::open(mcap).unwrap();
    file.result_metadata().unwrap().expect("a result record")["final_hash"].clone()
}

/// The run every kill interrupts: long enough to be killed at many moments.
const STEPS: u64 = 6000;
const KEYFRAME_EVERY: &str = "150";

fn run_args<'a>(scene: &'a str, out: &'a str) -> Vec<&'a str> {
    vec![
        "run",
        scene,
        "--out",
        out,
        "-q",
        "--rerun",
        "off",
        "--keyframe-every",
        KEYFRAME_EVERY,
    ]
}

/// Recovers `partial`, checks the copy as a reader would, resumes it from its
/// last keyframe and returns the resumed run's final hash.
fn recover_and_resume(partial: &Path, dir: &Path, label: &str) -> String {
    let partial_name = partial.to_str().unwrap();
    let (code, stdout, stderr) = swarmsim(&["info", partial_name]);
    assert_eq!(code, Some(0), "{label}: info on the unfinished file: {stderr}");
    assert!(stdout.contains("UNFINISHED"), "{label}: {stdout}");

    let recovered = dir.join(format!("{label}.mcap"));
    let (code, _, stderr) = swarmsim(&["recover", partial_name, "--out", recovered.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{label}: recover: {stderr}");
    let file = RecordingFile::open(&recovered).unwrap();
    assert!(file.unfinished().is_none(), "{label}: the recovered file is finalised");
    let result = file.result_metadata().unwrap().expect("recover adds a result record");
    assert_eq!(result["complete"], "false", "{label}");
    let last = file.frames().map(|f| f.unwrap().step).last().unwrap_or(0);
    assert_eq!(result["steps"], last.to_string(), "{label}: result names the last step");

    let (code, stdout, stderr) = swarmsim(&["replay", recovered.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{label}: replay of the recovered file: {stdout}{stderr}");
    assert!(stdout.contains(&format!("all {last} steps")), "{label}: {stdout}");
    resume_to_end(&recovered, dir, label)
}

/// Resumes a finalised recording from its last keyframe to the end; the continuation's final hash.
fn resume_to_end(recording: &Path, dir: &Path, label: &str) -> String {
    let out = dir.join(format!("{label}-resumed"));
    let (code, _, stderr) = swarmsim(&[
        "resume",
        recording.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "-q",
        "--rerun",
        "off",
    ]);
    assert_eq!(code, Some(0), "{label}: resume: {stderr}");
    let continuation = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "mcap"))
        .expect("the continuation's MCAP");
    final_hash(&continuation)
}

#[test]
fn sigkill_at_ten_moments_then_recover_and_resume_reaches_the_uninterrupted_hash() {
    let dir = temp_dir("kill");
    let scene = dir.join("long.toml");
    std::fs::write(&scene, common::crowd(800, STEPS)).unwrap();
    let scene = scene.to_str().unwrap();

    let whole = dir.join("whole");
    let started = Instant::now();
    let (code, _, stderr) = swarmsim(&run_args(scene, whole.to_str().unwrap()));
    let full_time = started.elapsed();
    assert_eq!(code, Some(0), "{stderr}");
    let expected = final_hash(&whole.join("crowd_seed11.mcap"));
    let full_size = std::fs::metadata(whole.join("crowd_seed11.mcap")).unwrap().len();

    let mut killed_mid_run = 0;
    for kill in 0..10u64 {
        // Seeded moments spread over the run, from just after the start to near
        // its end, measured in bytes written rather than in time, so a machine
        // slower or busier than the first run still gets killed mid-run.
        let fraction = 0.05 + 0.9 * (mix64(0x5eed ^ kill) % 1000) as f64 / 1000.0;
        let at = (full_size as f64 * fraction) as u64;
        let out = dir.join(format!("kill{kill}"));
        let partial = out.join("crowd_seed11.mcap.partial");
        let mut child = Command::new(env!("CARGO_BIN_EXE_swarmsim"))
            .args(run_args(scene, out.to_str().unwrap()))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let deadline = Instant::now() + full_time * 20 + Duration::from_secs(30);
        while std::fs::metadata(&partial).map_or(0, |m| m.len()) < at
            && child.try_wait().unwrap().is_none()
            && Instant::now() < deadline
        {
            std::thread::sleep(Duration::from_micros(200));
        }
        let _ = child.kill(); // SIGKILL: no handler runs, nothing is finalised.
        let status = child.wait().unwrap();
        if status.success() || !partial.exists() {
            // The run finished (or had not yet created its file) before the kill landed.
            continue;
        }
        killed_mid_run += 1;
        let got = recover_and_resume(&partial, &dir, &format!("kill{kill}"));
        assert_eq!(got, expected, "kill {kill} at {at:?}: resumed run ends elsewhere");
    }
    assert!(killed_mid_run >= 8, "only {killed_mid_run} of 10 kills landed mid-run");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn files_cut_mid_chunk_and_mid_keyframe_recover_and_resume() {
    let dir = temp_dir("cut");
    let scene = dir.join("long.toml");
    std::fs::write(&scene, common::crowd(300, 1200)).unwrap();
    let whole = dir.join("whole");
    let (code, _, stderr) = swarmsim(&run_args(scene.to_str().unwrap(), whole.to_str().unwrap()));
    assert_eq!(code, Some(0), "{stderr}");
    let finished = whole.join("crowd_seed11.mcap");
    let expected = final_hash(&finished);
    let bytes = std::fs::read(&finished).unwrap();

    // Chunks, and which of them end with a keyframe (every keyframe closes its chunk).
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let keyframe_channel = summary
        .channels
        .values()
        .find(|c| c.topic == "/world/keyframe")
        .unwrap()
        .id;
    let mut chunks: Vec<(u64, u64, bool)> = summary
        .chunk_indexes
        .iter()
        .map(|c| {
            let has_keyframe = c.message_index_offsets.contains_key(&keyframe_channel);
            (c.chunk_start_offset, c.chunk_length, has_keyframe)
        })
        .collect();
    chunks.sort();
    let keyframe_chunk = chunks[chunks.len() / 2..].iter().find(|c| c.2).copied().unwrap();
    let state_chunk = chunks.iter().rev().find(|c| !c.2).copied().unwrap();
    let cuts = [
        ("mid-keyframe-chunk", keyframe_chunk.0 + keyframe_chunk.1 / 2),
        ("mid-state-chunk", state_chunk.0 + state_chunk.1 / 3),
        ("chunk-header", keyframe_chunk.0 + 5),
        ("after-a-chunk", keyframe_chunk.0 + keyframe_chunk.1),
    ];
    for (label, at) in cuts {
        let partial = dir.join(format!("{label}.mcap.partial"));
        std::fs::write(&partial, &bytes[..at as usize]).unwrap();
        let got = recover_and_resume(&partial, &dir, label);
        assert_eq!(got, expected, "{label}: resumed run ends elsewhere");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A tmpfs of `kib` KiB mounted at `dir` for as long as it lives (needs root).
struct TinyDisk(PathBuf);

impl TinyDisk {
    fn mount(dir: &Path, kib: u32) -> Option<Self> {
        std::fs::create_dir_all(dir).ok()?;
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs", dir.to_str()?])
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then(|| Self(dir.to_owned()))
    }
}

impl Drop for TinyDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Runs the binary with a deadline: a run that hangs on a full disk fails the test.
fn run_with_deadline(args: &[&str], deadline: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > deadline {
            child.kill().unwrap();
            panic!("`swarmsim {}` still running after {deadline:?}", args.join(" "));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_full_disk_stops_the_run_with_a_clear_error_and_a_recoverable_file() {
    let dir = temp_dir("full");
    let scene = dir.join("long.toml");
    std::fs::write(&scene, common::crowd(400, 3000)).unwrap();
    let scene = scene.to_str().unwrap();
    let disk = dir.join("disk");
    match TinyDisk::mount(&disk, 3072) {
        Some(_mounted) => {
            // A real file system that fills up part-way through the run.
            let whole = dir.join("whole");
            let (code, _, stderr) = swarmsim(&run_args(scene, whole.to_str().unwrap()));
            assert_eq!(code, Some(0), "{stderr}");
            let expected = final_hash(&whole.join("crowd_seed11.mcap"));
            // Both files, as a plain `run` writes them: whichever fills the disk first stops the run.
            let (code, stderr) = run_with_deadline(
                &[
                    "run",
                    scene,
                    "--out",
                    disk.to_str().unwrap(),
                    "-q",
                    "--keyframe-every",
                    "50",
                ],
                Duration::from_secs(120),
            );
            assert_eq!(
                code,
                Some(1),
                "a full disk is the machine's failure, not bad input: {stderr}"
            );
            assert!(!stderr.contains("panicked"), "{stderr}");
            assert!(stderr.contains("No space left on device"), "{stderr}");
            assert!(
                stderr.contains("crowd_seed11.mcap.partial: writing stopped at step")
                    || stderr.contains("crowd_seed11.rrd: writing stopped at step"),
                "{stderr}"
            );
            let partial = disk.join("crowd_seed11.mcap.partial");
            if partial.exists() {
                // The MCAP could not be finalised on the full disk: what it wrote is recoverable.
                assert!(
                    stderr.contains("crowd_seed11.mcap.partial: writing stopped at step"),
                    "{stderr}"
                );
                assert!(stderr.contains("every step up to the keyframe at step"), "{stderr}");
                let copy = dir.join("full.mcap.partial");
                std::fs::copy(&partial, &copy).unwrap();
                assert_eq!(recover_and_resume(&copy, &dir, "full"), expected);
            } else {
                // The .rrd writer hit it first, and the MCAP still had room to be finalised, cut short.
                let mcap = disk.join("crowd_seed11.mcap");
                let file = RecordingFile::open(&mcap).unwrap();
                assert_eq!(file.result_metadata().unwrap().unwrap()["complete"], "false");
                let copy = dir.join("full.mcap");
                std::fs::copy(&mcap, &copy).unwrap();
                assert_eq!(resume_to_end(&copy, &dir, "full"), expected);
            }
        }
        None => {
            // Not root: the same error path, through a file that is always full.
            let out = dir.join("out");
            std::fs::create_dir_all(&out).unwrap();
            std::os::unix::fs::symlink("/dev/full", out.join("crowd_seed11.mcap.partial")).unwrap();
            let (code, stderr) = run_with_deadline(
                &["run", scene, "--out", out.to_str().unwrap(), "-q", "--rerun", "off"],
                Duration::from_secs(120),
            );
            assert_eq!(code, Some(1), "{stderr}");
            assert!(
                stderr.contains("No space left on device") && stderr.contains("writing stopped at step"),
                "{stderr}"
            );
            assert!(!stderr.contains("panicked"), "{stderr}");
        }
    }
}

#[test]
fn a_real_sigint_finalises_both_recordings_and_exits_0() {
    let dir = temp_dir("sigint");
    let scene = dir.join("long.toml");
    std::fs::write(&scene, common::crowd(400, 200_000)).unwrap();
    let out = dir.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_swarmsim"))
        .args(["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "-q"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let partial = out.join("crowd_seed11.mcap.partial");
    let started = Instant::now();
    while !partial.exists() && started.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(500));
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let deadline = Instant::now() + Duration::from_secs(60);
    while child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the run did not stop after SIGINT");
        std::thread::sleep(Duration::from_millis(20));
    }
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("interrupted at step"), "{stderr}");
    assert!(!partial.exists(), "the MCAP is finalised and renamed");
    let mcap = out.join("crowd_seed11.mcap");
    let file = RecordingFile::open(&mcap).unwrap();
    assert!(file.unfinished().is_none());
    let result = file.result_metadata().unwrap().unwrap();
    assert_eq!(result["complete"], "false");
    let steps: u64 = result["steps"].parse().unwrap();
    assert!(steps > 0 && steps < 200_000);
    assert_eq!(file.frames().count() as u64, steps);
    assert!(std::fs::metadata(out.join("crowd_seed11.rrd")).unwrap().len() > 1000);
    let (code, stdout, stderr) = swarmsim(&["replay", mcap.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{stdout}{stderr}");
    assert!(stdout.contains(&format!("all {steps} steps")), "{stdout}");
}

#[test]
fn a_full_disk_under_the_rrd_stops_the_run_with_a_clear_error_and_a_resumable_mcap() {
    let dir = temp_dir("full-rrd");
    let scene = dir.join("long.toml");
    std::fs::write(&scene, common::crowd(400, 600)).unwrap();
    let scene = scene.to_str().unwrap();
    let whole = dir.join("whole");
    let (code, _, stderr) = swarmsim(&run_args(scene, whole.to_str().unwrap()));
    assert_eq!(code, Some(0), "{stderr}");
    let expected = final_hash(&whole.join("crowd_seed11.mcap"));
    // A .rrd that is always full: every write to it fails with ENOSPC, as on a full disk.
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    std::os::unix::fs::symlink("/dev/full", out.join("crowd_seed11.rrd")).unwrap();
    let (code, stderr) = run_with_deadline(
        &[
            "run",
            scene,
            "--out",
            out.to_str().unwrap(),
            "-q",
            "--keyframe-every",
            "50",
        ],
        Duration::from_secs(120),
    );
    assert_eq!(code, Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("No space left on device"), "{stderr}");
    assert!(stderr.contains("crowd_seed11.rrd: writing stopped at step"), "{stderr}");
    // The MCAP is finalised, cut short, and continues to the uninterrupted end.
    let mcap = out.join("crowd_seed11.mcap");
    let file = RecordingFile::open(&mcap).unwrap();
    assert_eq!(file.result_metadata().unwrap().unwrap()["complete"], "false");
    assert_eq!(resume_to_end(&mcap, &dir, "rrd-full"), expected);
}
