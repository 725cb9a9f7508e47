//! `swarmsim tune`: PSO or MOPSO over F2's parameters, each evaluation a full
//! headless run of the scenarios (report 000, chapters 4 and 5).

mod problem;
mod record;
mod report;
mod search;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::Result;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use swarmsim_core::scenario::Overrides;
use swarmsim_core::sim::{SimOptions, Simulation};
use swarmsim_optimise::{Problem, Solution, evaluate_all, worker_pool};
use swarmsim_record::RecordConfig;

pub use problem::{F2Tuning, Objectives, Outcome, PARAMETERS, mean_objectives, with_parameters};
pub use search::Search;

use crate::config::{RecordOptions, TuneConfig, TuneMethod};
use crate::{catalogue, engine, run};

/// What a tuning run found.
#[derive(Clone, Debug)]
pub struct TuneReport {
    /// The first scenario's F2 parameters, (k, P, Q, c, rho0): the starting point to beat.
    pub defaults: Vec<f64>,
    /// Each scenario's outcome under `defaults`.
    pub default_outcomes: Vec<Outcome>,
    /// The chosen parameters: PSO's best, or the front member with the lowest f1 + f2.
    pub best: Vec<f64>,
    /// Each scenario's outcome under `best`.
    pub best_outcomes: Vec<Outcome>,
    /// Non-dominated (f1, f2) points: MOPSO's repository, or every PSO evaluation's.
    pub front: Vec<Solution>,
    /// Parameter sets evaluated (each a run of every scenario).
    pub evaluations: usize,
    /// Wall-clock time of the search, s.
    pub seconds: f64,
    /// Files written: the optimisation's `.rrd`, the front's CSV and the recorded runs.
    pub files: Vec<PathBuf>,
}

impl TuneReport {
    /// Parameter sets evaluated per wall-clock second of the search.
    pub fn evaluations_per_second(&self) -> f64 {
        self.evaluations as f64 / self.seconds.max(1e-9)
    }
}

/// Runs the configured search over F2's parameters, scores the defaults and the chosen set on
/// every scenario, writes the files (unless `no_files`) and prints the report (unless quiet).
pub fn tune(args: &TuneConfig) -> Result<TuneReport> {
    let problem = problem(&args.scenarios, args.method)?;
    let objectives = problem.objectives_kind();
    let pool = worker_pool(args.threads)?;
    let stem = tune_stem(&problem, args);
    if !args.no_files {
        std::fs::create_dir_all(&args.out).map_err(|e| crate::error::RunError::output(&args.out, e))?;
    }
    let rrd_path = args.out.join(format!("{stem}.rrd"));
    let record = match args.no_files {
        true => None,
        false => Some(record::OptimisationRecord::create(
            &rrd_path,
            format!("{stem}-{}", args.seed),
            objectives == Objectives::Scalar,
        )?),
    };

    let defaults = problem.defaults();
    let total = (args.particles as u64) * (args.iterations as u64 + 1);
    let bar = progress_bar(total, args.quiet);
    let started = Instant::now();
    let mut search = Search::new(
        args.method,
        args.particles,
        args.iterations,
        args.seed,
        defaults.clone(),
        problem.bounds(),
    );
    let mut record_error = None;
    loop {
        let points = search.ask();
        let values = evaluate_all(&problem, &points, pool.as_ref());
        search.tell(&points, &values)?;
        let view = search.view();
        bar.set_position(view.evaluations as u64);
        if let Some(record) = &record
            && let Err(e) = record.log(&view)
        {
            record_error.get_or_insert(e);
        }
        if search.is_finished() {
            break;
        }
    }
    let (best, front, evaluations) = search.finish();
    let seconds = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let mut files = Vec::new();
    if let Some(record) = record {
        record.finish()?;
        if let Some(e) = record_error {
            return Err(e);
        }
        files.push(rrd_path);
        let csv = args.out.join(format!("{stem}_front.csv"));
        report::write_front_csv(&csv, &front)?;
        files.push(csv);
        let png = args.out.join(format!("{stem}_front.png"));
        report::draw_front(&png, &front, &stem)?;
        files.push(png);
    }
    let default_outcomes = problem.outcomes(&defaults)?;
    let best_outcomes = problem.outcomes(&best)?;
    if !args.no_files {
        let mut chosen = vec![("tuned".to_owned(), best.clone())];
        for (i, member) in spread_members(&front, args.record_front).into_iter().enumerate() {
            chosen.push((format!("front{i}"), member.x.clone()));
        }
        for (label, x) in chosen {
            files.extend(record_runs(&problem, &x, &label, &args.out, &args.record, args.quiet)?);
        }
    }
    let report = TuneReport {
        defaults,
        default_outcomes,
        best,
        best_outcomes,
        front,
        evaluations,
        seconds,
        files,
    };
    if !args.quiet {
        print!("{}", report::table(&report, args));
    }
    Ok(report)
}

/// The tuning problem over `scenarios` (files or shipped names) for `method`'s objectives.
pub fn problem(scenarios: &[String], method: TuneMethod) -> Result<F2Tuning> {
    let engine = engine();
    let scenarios = scenarios
        .iter()
        .map(|s| engine.load(&catalogue::resolve(s)?, Overrides::default()))
        .collect::<Result<Vec<_>, swarmsim_core::EngineError>>()?;
    let objectives = match method {
        TuneMethod::Pso => Objectives::Scalar,
        TuneMethod::Mopso => Objectives::Pareto,
    };
    F2Tuning::new(engine, scenarios, objectives)
}

/// `tune_<scenario>_<method>` (scenarios joined with `+`).
fn tune_stem(problem: &F2Tuning, args: &TuneConfig) -> String {
    let names: Vec<&str> = problem.scenarios().iter().map(|s| s.name.as_str()).collect();
    let method = match args.method {
        TuneMethod::Pso => "pso",
        TuneMethod::Mopso => "mopso",
    };
    format!("tune_{}_{method}", names.join("+"))
}

/// `count` members spread evenly along the front (sorted by f1), ends included.
fn spread_members(front: &[Solution], count: usize) -> Vec<&Solution> {
    if count == 0 || front.is_empty() {
        return Vec::new();
    }
    if count >= front.len() {
        return front.iter().collect();
    }
    let mut picked: Vec<usize> = (0..count)
        .map(|i| {
            if count == 1 {
                0
            } else {
                i * (front.len() - 1) / (count - 1)
            }
        })
        .collect();
    picked.dedup();
    picked.into_iter().map(|i| &front[i]).collect()
}

/// Records every scenario run with the parameters `x`, as `swarmsim run` would.
fn record_runs(
    problem: &F2Tuning,
    x: &[f64],
    label: &str,
    out: &Path,
    record: &RecordOptions,
    quiet: bool,
) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for scenario in problem.scenarios() {
        let tuned = with_parameters(scenario, x);
        let mut sim = Simulation::new(problem.engine(), &tuned, SimOptions::default())?;
        let config: RecordConfig = record.config(out, &format!("{}_{label}_seed{}", tuned.name, tuned.seed));
        let done = run::drive(&mut sim, &config, true)?;
        if !quiet {
            for f in [&done.files.mcap, &done.files.rrd].into_iter().flatten() {
                eprintln!("wrote {}", f.display());
            }
        }
        files.extend(done.files.mcap.into_iter().chain(done.files.rrd));
    }
    Ok(files)
}

fn progress_bar(total: u64, quiet: bool) -> ProgressBar {
    let target = if !quiet && std::io::stderr().is_terminal() {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(total), target);
    bar.set_style(
        ProgressStyle::with_template("tuning [{bar:30}] {pos}/{len} runs ({per_sec}, eta {eta})")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar
}
