//! `swarmsim run`: load, simulate to the end while recording, report.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use crate::error::{Result, RunError};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use swarmsim_core::sim::{RobotSummary, Simulation};
use swarmsim_record::{RecordConfig, RecordedFiles, Recorder, RerunTarget};

use crate::config::RunConfig;
use crate::{catalogue, engine, table};

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The step the run ended at.
    pub steps: u64,
    /// The state hash after the last step.
    pub final_hash: u64,
    /// Each robot's outcome, in id order.
    pub summaries: Vec<RobotSummary>,
    /// The recordings written.
    pub files: RecordedFiles,
    /// Whether Ctrl-C stopped the run before its end.
    pub interrupted: bool,
}

/// Runs after this long get a progress bar (when stderr is a terminal).
const PROGRESS_AFTER: Duration = Duration::from_millis(300);

/// Set by Ctrl-C; the run loop stops at the next step and finalises its recordings.
fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let handler_flag = flag.clone();
        // Without a handler (another one is installed) Ctrl-C simply ends the process.
        let _ = ctrlc::set_handler(move || handler_flag.store(true, Ordering::SeqCst));
        flag
    })
    .clone()
}

/// Creates the output folder (only once the input has been checked).
pub fn prepare_out(out: &Path, config: &RecordConfig) -> Result<()> {
    if config.mcap.is_some() || matches!(config.rerun, Some(RerunTarget::Save(_))) {
        std::fs::create_dir_all(out).map_err(|e| RunError::output(out, e))?;
    }
    Ok(())
}

/// Loads, simulates to the end while recording, prints the report unless quiet.
pub fn run(args: &RunConfig) -> Result<RunReport> {
    let engine = engine();
    let path = catalogue::resolve(&args.scenario)?;
    let scenario = engine.load(&path, args.overrides())?;
    let mut sim = Simulation::new(&engine, &scenario, args.sim_options())?;
    let stem = format!("{}_seed{}", scenario.name, scenario.seed);
    let config = args.record.config(&args.out, &stem);
    prepare_out(&args.out, &config)?;
    let report = drive(&mut sim, &config, args.quiet)?;
    if !args.quiet {
        print_report(&sim, &report);
    }
    if args.compare_seed_table {
        let tolerance = scenario
            .robots
            .first()
            .and_then(|r| r.goal)
            .map_or(0.0, |g| g.tolerance);
        let tuned = tuned_distance(&scenario, args.sim_options())?;
        match crate::seed_table::compare(&scenario.name, &report.summaries, tolerance, tuned) {
            Some(table) => println!("\n{table}"),
            None => eprintln!("note: Table 6.1 has rows for seed_case_1, seed_case_2 and seed_case_3 only"),
        }
    }
    Ok(report)
}

/// The first robot's path length when `scenario` runs with its shipped tuned
/// parameters (none for scenes without them).
fn tuned_distance(
    scenario: &swarmsim_core::scenario::Scenario,
    options: swarmsim_core::sim::SimOptions,
) -> Result<Option<f64>> {
    let Some(params) = crate::seed_table::tuned_parameters(&scenario.name) else {
        return Ok(None);
    };
    let engine = engine();
    let overrides = swarmsim_core::scenario::Overrides {
        seed: Some(scenario.seed),
        max_steps: Some(scenario.max_steps),
    };
    let tuned = engine.parse_with_parameters(&scenario.source.text, &scenario.source.file, overrides, &params)?;
    let mut sim = Simulation::new(&engine, &tuned, options)?;
    while !sim.is_finished() {
        sim.step();
    }
    Ok(sim.summaries().first().map(|r| r.measures.path_length))
}

/// Steps `sim` to the end (or to Ctrl-C), recording every step.
pub fn drive(sim: &mut Simulation, config: &RecordConfig, quiet: bool) -> Result<RunReport> {
    drive_until(sim, config, quiet, &interrupt_flag())
}

/// As [`drive`], stopping early (with finalised recordings) once `interrupted` is set.
pub fn drive_until(
    sim: &mut Simulation,
    config: &RecordConfig,
    quiet: bool,
    interrupted: &AtomicBool,
) -> Result<RunReport> {
    let mut recorder = Recorder::start(sim, config)?;
    let bar = ProgressBar::with_draw_target(Some(sim.scenario().max_steps), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] step {pos}/{len} ({per_sec}, eta {eta})")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_message(sim.scenario().name.clone());
    bar.set_position(sim.step_count());
    let show_progress = !quiet && std::io::stderr().is_terminal();
    let started = Instant::now();
    let mut bar_visible = false;
    let mut stepped = Ok(());
    while !sim.is_finished() && !interrupted.load(Ordering::SeqCst) {
        sim.step();
        stepped = recorder.record(sim);
        if stepped.is_err() {
            break;
        }
        if show_progress && !bar_visible && started.elapsed() > PROGRESS_AFTER {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            bar_visible = true;
        }
        if sim.step_count().is_multiple_of(16) {
            bar.set_position(sim.step_count());
        }
    }
    bar.finish_and_clear();
    let was_interrupted = interrupted.swap(false, Ordering::SeqCst);
    // Finalise the files whatever happened, so what was written stays readable.
    let files = recorder.finish(sim, stepped.is_ok() && !was_interrupted);
    if let (Err(_), Err(also)) = (&stepped, &files) {
        // The first error is the one returned; the second says what finishing could not do.
        eprintln!("error: {also}");
    }
    stepped?;
    let files = files?;
    if was_interrupted {
        eprintln!(
            "interrupted at step {}; the recordings are finalised and hold every step so far",
            sim.step_count()
        );
    }
    Ok(RunReport {
        steps: sim.step_count(),
        final_hash: sim.state_hash(),
        summaries: sim.summaries(),
        files,
        interrupted: was_interrupted,
    })
}

/// Prints the run's headline, the per-robot table and the files written.
pub fn print_report(sim: &Simulation, report: &RunReport) {
    let scenario = sim.scenario();
    println!(
        "{}: {} steps ({:.2} s simulated), seed {}, final state hash {:016x}",
        scenario.name,
        report.steps,
        sim.time(),
        scenario.seed,
        report.final_hash
    );
    print!("{}", table::render(&report.summaries));
    let files: Vec<PathBuf> = [&report.files.mcap, &report.files.rrd]
        .into_iter()
        .flatten()
        .cloned()
        .collect();
    for f in files {
        println!("wrote {}", f.display());
    }
}
