//! Commands over a recording: `replay`, `resume`, `export-rerun` and `info`.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::error::Result;
use swarmsim_core::scenario::{Overrides, Scenario};
use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_record::RecordError;
use swarmsim_record::reader::{RecordingFile, Unfinished};
use swarmsim_record::{RerunSink, RerunTarget, SceneInfo, SharedFrame, recording_id};

use crate::config::ResumeConfig;
use crate::{engine, run};

/// The scenario a recording was made from, with its seed and step limit.
fn recorded_scenario(file: &RecordingFile) -> Result<Scenario> {
    let meta = file.run_metadata()?;
    let overrides = Overrides {
        seed: Some(file.run_number("seed")?),
        max_steps: Some(file.run_number("max_steps")?),
    };
    let name = meta
        .get("scenario_file")
        .cloned()
        .unwrap_or_else(|| file.file().to_owned());
    Ok(engine().parse(
        &file.scenario_text()?,
        &format!("{name} (recorded in {})", file.file()),
        overrides,
    )?)
}

/// Result of checking a simulation against a recording's hashes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Every recorded step's hash was met.
    Matches {
        /// Number of steps compared.
        steps: u64,
    },
    /// The simulation's state departs from the recording.
    Differs {
        /// The first recorded step whose hash was not met.
        step: u64,
        /// The recording's state hash at that step.
        recorded: u64,
        /// The simulation's state hash at that step.
        replayed: u64,
    },
    /// The replay ended (or went on) at a different step than the recording.
    LengthDiffers {
        /// The recorded step the simulation could not reach.
        recorded: u64,
        /// The step the simulation ended at.
        replayed: u64,
    },
}

/// Steps `sim` alongside the recording's frames after `from_step`, comparing hashes.
///
/// The simulation steps up to each frame's step, so a recording that begins after a
/// warm-up, or skips steps, is compared at the steps it holds.
pub fn compare(sim: &mut Simulation, file: &RecordingFile, from_step: u64) -> Result<Verdict> {
    let mut checked = 0;
    for frame in file.frames() {
        let frame = frame?;
        if frame.step <= from_step {
            continue;
        }
        while sim.step_count() < frame.step {
            if sim.is_finished() {
                return Ok(Verdict::LengthDiffers {
                    recorded: frame.step,
                    replayed: sim.step_count(),
                });
            }
            sim.step();
        }
        if sim.step_count() != frame.step || sim.state_hash() != frame.hash {
            return Ok(Verdict::Differs {
                step: frame.step,
                recorded: frame.hash,
                replayed: sim.state_hash(),
            });
        }
        checked += 1;
    }
    Ok(Verdict::Matches { steps: checked })
}

/// Re-runs a recording's scenario from the start, checks every step's hash against it and
/// prints the verdict.
pub fn replay(path: &Path, threads: usize) -> Result<Verdict> {
    let file = RecordingFile::open(path)?;
    file.require_readable_format()?;
    let scenario = recorded_scenario(&file)?;
    let mut sim = Simulation::new(&engine(), &scenario, SimOptions::with_threads(threads))?;
    // A continuation (resume, or a branch from a snapshot) starts from the keyframe it opens with.
    let start = match file.run_metadata()?.get("resumed_from") {
        Some(_) => {
            let step = file.run_number("resumed_from")?;
            match file.keyframe_at_or_before(step)? {
                Some(keyframe) if keyframe.step == step => sim.restore(&keyframe)?,
                _ => {
                    return Err(crate::RunError::from(RecordError::BadRecording {
                        file: file.file().to_owned(),
                        reason: format!(
                            "it continues another run from step {step} but holds no keyframe of that step; \
                             replay the recording it continues"
                        ),
                    }));
                }
            }
            step
        }
        None => 0,
    };
    let verdict = compare(&mut sim, &file, start)?;
    if let Some(unfinished) = file.unfinished() {
        println!(
            "{}: an unfinished recording (its run did not finish); {}",
            file.file(),
            describe_unfinished(&unfinished)
        );
    }
    match verdict {
        Verdict::Matches { steps } => println!("{}: replay matches the recording at all {steps} steps", file.file()),
        Verdict::Differs {
            step,
            recorded,
            replayed,
        } => println!(
            "{}: replay differs first at step {step} (recorded hash {recorded:016x}, replayed {replayed:016x})",
            file.file()
        ),
        Verdict::LengthDiffers { recorded, replayed } => {
            println!(
                "{}: replay length differs (recording has step {recorded}, replay ended at {replayed})",
                file.file()
            )
        }
    }
    Ok(verdict)
}

/// Restores the recorded state at `from_step` and runs on to the end, recording the continuation.
pub fn resume(config: &ResumeConfig) -> Result<run::RunReport> {
    let ResumeConfig {
        file: path,
        from_step,
        out,
        record,
        threads,
        quiet,
    } = config;
    let (threads, quiet) = (*threads, *quiet);
    let file = RecordingFile::open(path)?;
    file.require_readable_format()?;
    // Without a step, continue from the last keyframe (a killed run's last restorable state).
    let keyframe = file.keyframe_at_or_before(from_step.unwrap_or(u64::MAX))?;
    let from_step = from_step.unwrap_or_else(|| keyframe.as_ref().map_or(0, |k| k.step));
    let scenario = recorded_scenario(&file)?;
    let engine = engine();
    let mut sim = Simulation::new(&engine, &scenario, SimOptions::with_threads(threads))?;
    // Step 0 is the scenario's own start; later steps start from the nearest keyframe.
    let keyframe_step = match keyframe {
        Some(keyframe) => {
            sim.restore(&keyframe)?;
            keyframe.step
        }
        None if from_step == 0 => 0,
        None => {
            return Err(crate::RunError::from(RecordError::BadRecording {
                file: file.file().to_owned(),
                reason: format!("no keyframe at or before step {from_step}"),
            }));
        }
    };
    // From the keyframe to the requested step, the recording's hashes must be met exactly.
    for frame in file.frames() {
        let frame = frame?;
        if frame.step <= keyframe_step || frame.step > from_step {
            continue;
        }
        sim.step();
        if sim.state_hash() != frame.hash {
            return Err(crate::RunError::from(RecordError::BadRecording {
                file: file.file().to_owned(),
                reason: format!("restored state diverges from the recording at step {}", frame.step),
            }));
        }
    }
    if sim.step_count() != from_step {
        return Err(crate::RunError::from(RecordError::BadRecording {
            file: file.file().to_owned(),
            reason: format!("the recording has no step {from_step} (last step {})", sim.step_count()),
        }));
    }
    let stem = format!("{}_seed{}_from{}", scenario.name, scenario.seed, from_step);
    let mut recording = record.config(out, &stem);
    recording.resumed_from = Some(swarmsim_record::Resumed {
        step: from_step,
        parent: Some(file.file().to_owned()),
    });
    run::prepare_out(out, &recording)?;
    let report = run::drive(&mut sim, &recording, quiet)?;
    if !quiet {
        println!(
            "resumed {} from step {from_step} (keyframe at step {keyframe_step})",
            file.file()
        );
        run::print_report(&sim, &report);
        if let Some(continuation) = &report.files.mcap {
            let original = file
                .frames()
                .filter_map(|f| f.ok())
                .filter(|f| f.step > from_step)
                .map(|f| (f.step, f.hash));
            let resumed = RecordingFile::open(continuation)?;
            let mine: Vec<(u64, u64)> = resumed
                .frames()
                .filter_map(|f| f.ok())
                .map(|f| (f.step, f.hash))
                .collect();
            let theirs: Vec<(u64, u64)> = original.collect();
            // An unfinished original ends early: compare the steps both hold.
            let shared = mine.len().min(theirs.len());
            if mine[..shared] == theirs[..shared] && (file.unfinished().is_some() || mine.len() == theirs.len()) {
                println!(
                    "the continuation is identical to the original run at all {shared} steps after {from_step} \
                     that the original holds"
                );
            } else {
                println!("the continuation differs from the original run");
            }
        }
    }
    Ok(report)
}

/// How far an unfinished recording goes, in words.
fn describe_unfinished(u: &Unfinished) -> String {
    let steps = match u.last_step {
        Some((step, hash)) => format!("last complete step {step} (state hash {hash:016x})"),
        None => "no complete step".to_owned(),
    };
    format!("{} of its {} bytes are in complete records, {steps}", u.kept, u.size)
}

/// Writes a finalised MCAP from what an unfinished one (a killed run's
/// `.mcap.partial`) holds, marked `complete = false` at its last step, and
/// returns the path written: `out`, or the input without `.partial`.
pub fn recover(path: &Path, out: Option<&Path>) -> Result<PathBuf> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| RecordError::Unreadable {
        file: shown.clone(),
        source,
    })?;
    let salvaged = swarmsim_record::salvage::salvage(&bytes, true).map_err(|reason| RecordError::BadRecording {
        file: shown.clone(),
        reason,
    })?;
    let target = match out {
        Some(out) => out.to_path_buf(),
        None if shown.ends_with(".partial") => PathBuf::from(&shown[..shown.len() - ".partial".len()]),
        None => path.with_extension("recovered.mcap"),
    };
    if target.exists() {
        return Err(RecordError::BadRecording {
            file: target.display().to_string(),
            reason: "already exists; give another --out".into(),
        }
        .into());
    }
    std::fs::write(&target, &salvaged.bytes).map_err(|e| crate::RunError::output(&target, e))?;
    let steps = salvaged
        .last_step
        .map_or("no complete step".to_owned(), |(step, _)| format!("steps 1-{step}"));
    println!(
        "wrote {} ({steps}, from {} of the {} bytes of {shown})",
        target.display(),
        salvaged.kept,
        bytes.len()
    );
    Ok(target)
}

/// Converts an MCAP recording into a Rerun `.rrd` file at `out` (default: beside it, with
/// the `.rrd` extension) and returns its path.
pub fn export_rerun(path: &Path, out: Option<&Path>) -> Result<std::path::PathBuf> {
    let file = RecordingFile::open(path)?;
    let scenario = recorded_scenario(&file)?;
    let target = out.map_or_else(|| path.with_extension("rrd"), Path::to_path_buf);
    let scene = Arc::new(SceneInfo::from_scenario(&scenario));
    let mut sink = RerunSink::create(
        &RerunTarget::Save(target.clone()),
        scene,
        recording_id(&scenario.source.text, scenario.seed),
        scenario.proximity_horizon,
    )?;
    let mut frames = 0;
    for frame in file.frames() {
        let frame = frame?;
        let robots = scenario.robots.len();
        if frame.robots.len() > robots || frame.robots.id.iter().any(|&id| id as usize >= robots) {
            return Err(crate::RunError::from(RecordError::BadRecording {
                file: file.file().to_owned(),
                reason: format!("step {} names robots the recorded scenario does not have", frame.step),
            }));
        }
        sink.write_frame(Arc::new(SharedFrame::ready(frame)))?;
        frames += 1;
    }
    sink.finish()?;
    println!("wrote {} ({frames} steps from {})", target.display(), file.file());
    Ok(target)
}

/// Prints what a recording holds: an `.rrd` file's size, or an MCAP's run and result metadata and channels.
pub fn info(path: &Path) -> Result<()> {
    let shown = path.display().to_string();
    let is_rrd = path.extension().is_some_and(|e| e == "rrd");
    if is_rrd {
        let meta = std::fs::metadata(path).map_err(|source| RecordError::Unreadable {
            file: shown.clone(),
            source,
        })?;
        let mut head = [0u8; 4];
        let ok = std::fs::File::open(path)
            .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut head))
            .is_ok();
        if !ok || &head[..3] != b"RRF" {
            return Err(crate::RunError::from(RecordError::BadRecording {
                file: shown,
                reason: "not a Rerun .rrd file".into(),
            }));
        }
        println!(
            "{shown}: Rerun recording, {} bytes (open it with `rerun {shown}`)",
            meta.len()
        );
        return Ok(());
    }
    let file = RecordingFile::open(path)?;
    let meta = file.run_metadata()?;
    if let Some(unfinished) = file.unfinished() {
        println!(
            "{shown}: UNFINISHED swarmsim MCAP recording (its run did not finish): {}",
            describe_unfinished(&unfinished)
        );
        match file.last_keyframe_step()? {
            Some(k) => println!(
                "  last complete keyframe at step {k}: `swarmsim resume {shown}` continues from it, \
                 `swarmsim recover {shown}` writes a finalised copy"
            ),
            None => println!("  no complete keyframe: `swarmsim recover {shown}` writes a finalised copy"),
        }
    }
    println!(
        "{shown}: swarmsim MCAP recording, {} bytes, {} messages",
        file.size(),
        file.message_count()
    );
    if !meta.contains_key("format_version") {
        println!(
            "  {:<16} 0 (not stored: written before recording formats were versioned)",
            "format_version"
        );
    }
    for (key, value) in &meta {
        println!("  {key:<16} {value}");
    }
    match file.result_metadata()? {
        Some(result) => {
            for (key, value) in &result {
                println!("  {key:<16} {value}");
            }
        }
        None => println!("  (no result record: the writer did not finish)"),
    }
    println!("  channels:");
    for c in file.channels() {
        let schema = if c.schema.is_empty() { "-".to_owned() } else { c.schema };
        println!(
            "    {:<18} {:>8} messages  {:<5} {schema}",
            c.topic, c.messages, c.message_encoding
        );
    }
    Ok(())
}
