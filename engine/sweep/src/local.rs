//! A sweep on this machine: lay the plan out, take this shard's runs, skip
//! those the journal already holds, run the rest on every core (one run per
//! worker thread, each single-threaded and deterministic), append each row
//! as it ends, and write the tables in plan order.

use std::collections::HashMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::SweepError;
use crate::execute::{Row, execute};
use crate::plan::Plan;
use crate::runs::{RunSpec, lay_out};
use crate::table::{JournalWriter, TableFiles, TableLock, read_journal, write_journal, write_tables};

/// One of `count` deterministic slices of a plan: runs whose plan index is
/// `index - 1` modulo `count` (written `i/n`, 1-based, as Slurm's array ids can be).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// 1-based.
    pub index: usize,
    /// How many shards the plan is cut into.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}` is not a shard: write i/n with 1 ≤ i ≤ n, such as 2/8");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether the run at plan position `i` is this shard's.
    pub fn holds(&self, i: usize) -> bool {
        i % self.count == self.index - 1
    }
}

/// A plan laid out for one output folder (and shard).
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The checked plan.
    pub plan: Plan,
    /// This shard's runs, in plan order.
    pub runs: Vec<RunSpec>,
    /// Runs in the whole plan.
    pub plan_runs: usize,
    /// Runs the design drew more than once (each is laid out once).
    pub repeated: usize,
    /// The folder for tables and recordings.
    pub out: PathBuf,
    /// This shard's (or the whole plan's) table.
    pub files: TableFiles,
}

/// What a sweep did.
#[derive(Clone, Debug)]
pub struct SweepReport {
    /// Runs this shard holds.
    pub runs: usize,
    /// Runs skipped because the journal already held them.
    pub skipped: usize,
    /// Runs run now.
    pub ran: usize,
    /// Rows in the table with an error.
    pub errors: usize,
    /// Wall time of the runs run now, s.
    pub seconds: f64,
    /// The table written.
    pub files: TableFiles,
}

impl SweepReport {
    /// Runs run per second of wall time.
    pub fn runs_per_second(&self) -> f64 {
        self.ran as f64 / self.seconds.max(1e-9)
    }
}

/// The default folder of a plan's tables: `sweeps/<name>`.
pub fn default_out(plan: &Plan) -> PathBuf {
    Path::new("sweeps").join(&plan.name)
}

impl Sweep {
    /// Loads and lays out the plan at `path`, for `out` (default
    /// `sweeps/<name>`) and `shard` (default: every run).
    pub fn prepare(path: &Path, out: Option<&Path>, shard: Option<Shard>) -> Result<Sweep, SweepError> {
        Sweep::from_plan(Plan::load(path)?, out, shard)
    }

    /// Lays out a checked plan.
    pub fn from_plan(plan: Plan, out: Option<&Path>, shard: Option<Shard>) -> Result<Sweep, SweepError> {
        let engine = swarmsim_runner::engine();
        let layout = lay_out(&plan, &engine)?;
        let plan_runs = layout.runs.len();
        // A shard past the plan's runs holds none: its table is empty, and the merge still works.
        let runs = layout
            .runs
            .into_iter()
            .filter(|r| shard.is_none_or(|s| s.holds(r.index)))
            .collect();
        let out = out.map_or_else(|| default_out(&plan), Path::to_path_buf);
        let stem = match shard {
            Some(s) => format!("{}.shard-{}-of-{}", plan.name, s.index, s.count),
            None => plan.name.clone(),
        };
        let files = TableFiles::new(&out, &stem);
        Ok(Sweep {
            plan,
            runs,
            plan_runs,
            repeated: layout.repeated,
            out,
            files,
        })
    }

    /// Creates the output folder.
    pub fn create_out(&self) -> Result<(), SweepError> {
        std::fs::create_dir_all(&self.out).map_err(|source| SweepError::Write {
            path: self.out.clone(),
            source,
        })
    }

    /// The runs the journal holds no row for, or a row that does not hold
    /// what the plan now asks (a recording it keeps, a measure it names), or,
    /// with `retry_errors`, only an error row.
    pub fn pending(&self, retry_errors: bool) -> Result<Vec<RunSpec>, SweepError> {
        let rows = latest(read_journal(&self.files.journal)?);
        let by_id: HashMap<&str, &Row> = rows.iter().map(|r| (r.run_id.as_str(), r)).collect();
        Ok(self
            .runs
            .iter()
            .filter(|spec| {
                !by_id
                    .get(spec.run_id.as_str())
                    .is_some_and(|row| holds(row, spec, retry_errors))
            })
            .cloned()
            .collect())
    }

    /// Writes the CSV and Parquet tables (this shard's runs, in plan order)
    /// from the journal, which keeps one row per run. Returns the table's
    /// rows. The caller holds the table's lock.
    pub fn finish(&self, _held: &TableLock) -> Result<Vec<Row>, SweepError> {
        let rows = latest(read_journal(&self.files.journal)?);
        let mut by_id: HashMap<&str, &Row> = rows.iter().map(|r| (r.run_id.as_str(), r)).collect();
        let table: Vec<Row> = self
            .runs
            .iter()
            .filter_map(|spec| by_id.remove(spec.run_id.as_str()).cloned())
            .collect();
        // Rows of runs this plan no longer has stay in the journal, after the plan's.
        let mut journal = table.clone();
        journal.extend(rows.iter().filter(|r| by_id.contains_key(r.run_id.as_str())).cloned());
        self.create_out()?;
        write_journal(&self.files.journal, &journal)?;
        write_tables(&self.files, &table)?;
        Ok(table)
    }
}

/// Whether `row` is `spec`'s run done as the plan now asks.
fn holds(row: &Row, spec: &RunSpec, retry_errors: bool) -> bool {
    if row.error.is_some() {
        return !retry_errors;
    }
    let recorded = !spec.record || row.recording.is_some();
    let measured = spec
        .measures
        .iter()
        .filter(|m| *m != "metric.*")
        .all(|m| row.measures.iter().any(|r| &r.name == m));
    recorded && measured
}

/// One row per run id: the last written (a retried run's success replaces its error).
pub fn latest(rows: Vec<Row>) -> Vec<Row> {
    let mut position: HashMap<String, usize> = HashMap::new();
    let mut out: Vec<Row> = Vec::new();
    for row in rows {
        match position.get(&row.run_id) {
            Some(&i) => out[i] = row,
            None => {
                position.insert(row.run_id.clone(), out.len());
                out.push(row);
            }
        }
    }
    out
}

/// How a local sweep runs.
#[derive(Clone, Debug)]
pub struct LocalOptions {
    /// Worker threads (runs at once).
    pub threads: usize,
    /// Run again the runs whose row is an error.
    pub retry_errors: bool,
    /// No progress bar and no summary.
    pub quiet: bool,
}

/// Runs `sweep`'s pending runs on `options.threads` threads, appending rows
/// to the journal as they end, then writes the tables.
pub fn run_local(sweep: &Sweep, options: &LocalOptions) -> Result<SweepReport, SweepError> {
    sweep.create_out()?;
    let held = sweep.files.lock()?;
    let pending = sweep.pending(options.retry_errors)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.threads)
        .build()
        .map_err(|e| SweepError::Threads {
            threads: options.threads,
            message: e.to_string(),
        })?;
    let mut journal = JournalWriter::open(&sweep.files.journal)?;
    let bar = progress_bar(pending.len() as u64, &sweep.plan.name, options.quiet);
    let started = Instant::now();
    let stop = AtomicBool::new(false);
    let mut failure = None;
    let (sender, rows) = std::sync::mpsc::channel::<Row>();
    std::thread::scope(|scope| {
        scope.spawn(|| {
            pool.install(|| {
                pending.par_iter().for_each_with(sender, |sender, spec| {
                    if !stop.load(Ordering::Relaxed) {
                        let _ = sender.send(execute(spec, &sweep.out));
                    }
                })
            })
        });
        for row in rows {
            if failure.is_none()
                && let Err(e) = journal.append(&row)
            {
                // A journal that cannot be written ends the sweep: rows would be lost.
                stop.store(true, Ordering::Relaxed);
                failure = Some(e);
            }
            bar.inc(1);
        }
    });
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    if let Some(e) = failure {
        return Err(e);
    }
    let table = sweep.finish(&held)?;
    let report = SweepReport {
        runs: sweep.runs.len(),
        skipped: sweep.runs.len() - pending.len(),
        ran: pending.len(),
        errors: table.iter().filter(|r| r.error.is_some()).count(),
        seconds,
        files: sweep.files.clone(),
    };
    if !options.quiet {
        print_report(sweep, &report);
    }
    Ok(report)
}

fn progress_bar(total: u64, name: &str, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} runs ({per_sec}, eta {eta})")
            .expect("static template")
            .progress_chars("=> "),
    );
    bar.set_message(name.to_owned());
    bar
}

fn print_report(sweep: &Sweep, report: &SweepReport) {
    if sweep.repeated > 0 {
        println!(
            "note: the design drew {} runs more than once; each distinct run runs once",
            sweep.repeated
        );
    }
    let shard = if report.runs == sweep.plan_runs {
        String::new()
    } else {
        format!(" (this shard's {} of {})", report.runs, sweep.plan_runs)
    };
    println!(
        "{}: {} runs{shard}: {} ran in {:.1} s ({:.2} runs/s), {} already in the table, {} with errors",
        sweep.plan.name,
        report.runs,
        report.ran,
        report.seconds,
        report.runs_per_second(),
        report.skipped,
        report.errors
    );
    for file in [&report.files.parquet, &report.files.csv, &report.files.journal] {
        println!("wrote {}", file.display());
    }
}
