//! `swarmsim run`: load, simulate to the end, report.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use swarmsim_engine::Result;
use swarmsim_engine::sim::{RobotSummary, SimOptions, Simulation};

use crate::cli::RunArgs;
use crate::{catalogue, engine, table};

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub steps: u64,
    pub final_hash: u64,
    pub summaries: Vec<RobotSummary>,
}

/// Runs after this long get a progress bar (when stderr is a terminal).
const PROGRESS_AFTER: Duration = Duration::from_millis(300);

pub fn run(args: &RunArgs) -> Result<RunReport> {
    let engine = engine();
    let path = catalogue::resolve(&args.scenario)?;
    let scenario = engine.load(&path, args.overrides())?;
    let options = SimOptions {
        threads: args.threads as usize,
        ..SimOptions::default()
    };
    let mut sim = Simulation::new(&engine, &scenario, options)?;

    let bar = ProgressBar::with_draw_target(Some(scenario.max_steps), ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] step {pos}/{len} ({per_sec}, eta {eta})")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_message(scenario.name.clone());
    let show_progress = !args.quiet && std::io::stderr().is_terminal();
    let started = Instant::now();
    let mut bar_visible = false;
    while !sim.is_finished() {
        sim.step();
        if show_progress && !bar_visible && started.elapsed() > PROGRESS_AFTER {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            bar_visible = true;
        }
        if sim.step_count() % 16 == 0 {
            bar.set_position(sim.step_count());
        }
    }
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let summaries = sim.summaries();
    if !args.quiet {
        let robots = summaries.len() as f64;
        println!(
            "{}: {} steps ({:.2} s simulated) in {:.2} s wall, {:.0} robot-steps/s, seed {}, final state hash {:016x}",
            scenario.name,
            sim.step_count(),
            sim.time(),
            elapsed,
            robots * sim.step_count() as f64 / elapsed.max(1e-9),
            scenario.seed,
            sim.state_hash()
        );
        print!("{}", table::render(&summaries));
    }
    Ok(RunReport {
        steps: sim.step_count(),
        final_hash: sim.state_hash(),
        summaries,
    })
}
