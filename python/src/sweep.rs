//! `swarmsim._core.Sweep` and `execute_run`: a plan laid out in Rust, its
//! runs handed to Python as self-contained JSON specs that any process (a
//! Ray worker on another node) turns into rows with `execute_run`; rows come
//! back to the sweep's journal and tables. The local executor runs the plan
//! in Rust on every core, as `swarmsim sweep` does.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use swarmsim_sweep::local::{LocalOptions, run_local};
use swarmsim_sweep::table::{JournalWriter, TableLock};
use swarmsim_sweep::{Row, RunSpec, Shard, Sweep, SweepError};

use crate::errors::{bad_input, guard, to_py};

fn sweep_error(e: SweepError) -> PyErr {
    to_py(e.is_bad_input(), e.to_string())
}

/// A sweep plan laid out for one output folder (and shard). It takes the
/// table's lock when it first writes, and keeps it until it is closed or
/// collected: one writer of a table at a time.
#[pyclass(module = "swarmsim._core", name = "Sweep")]
pub struct PySweep {
    sweep: Sweep,
    /// While this sweep writes: the lock, the journal it appends to, and the
    /// runs still to be written (pending as `retry_errors` sees them).
    writing: Option<Writing>,
}

struct Writing {
    held: TableLock,
    journal: JournalWriter,
    open: HashSet<String>,
}

impl PySweep {
    fn writing(&mut self) -> PyResult<&mut Writing> {
        if self.writing.is_none() {
            self.sweep.create_out().map_err(sweep_error)?;
            let held = self.sweep.files.lock().map_err(sweep_error)?;
            let open = self.sweep.pending(true).map_err(sweep_error)?;
            let journal = JournalWriter::open(&self.sweep.files.journal).map_err(sweep_error)?;
            self.writing = Some(Writing {
                held,
                journal,
                open: open.into_iter().map(|r| r.run_id).collect(),
            });
        }
        Ok(self.writing.as_mut().expect("just opened"))
    }
}

fn path_str(p: &Path) -> String {
    p.display().to_string()
}

#[pymethods]
impl PySweep {
    /// Loads and checks the plan file `plan` (errors raise `ScenarioError`
    /// with the plan's file:line:column), for `out` (default
    /// `sweeps/<name>`) and `shard` (`"i/n"`).
    #[new]
    #[pyo3(signature = (plan, out=None, shard=None))]
    fn new(py: Python<'_>, plan: PathBuf, out: Option<PathBuf>, shard: Option<&str>) -> PyResult<Self> {
        let shard: Option<Shard> = shard.map(str::parse).transpose().map_err(bad_input)?;
        let sweep = py.detach(|| guard(|| Sweep::prepare(&plan, out.as_deref(), shard).map_err(sweep_error)))?;
        Ok(Self { sweep, writing: None })
    }

    /// The plan's name.
    #[getter]
    fn name(&self) -> String {
        self.sweep.plan.name.clone()
    }

    /// The folder for the table and recordings.
    #[getter]
    fn out(&self) -> String {
        path_str(&self.sweep.out)
    }

    /// The table's files: `journal` (JSON Lines), `csv` and `parquet`.
    #[getter]
    fn files<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let files = PyDict::new(py);
        files.set_item("journal", path_str(&self.sweep.files.journal))?;
        files.set_item("csv", path_str(&self.sweep.files.csv))?;
        files.set_item("parquet", path_str(&self.sweep.files.parquet))?;
        Ok(files)
    }

    /// Releases the table's lock (it is released when the sweep is collected, too).
    fn close(&mut self) {
        self.writing = None;
    }

    /// How many runs this sweep (shard) holds.
    fn __len__(&self) -> usize {
        self.sweep.runs.len()
    }

    /// The runs the journal holds no row for (nor, with `retry_errors`,
    /// only an error row), as JSON specs for `execute_run`.
    #[pyo3(signature = (retry_errors=false))]
    fn pending(&self, py: Python<'_>, retry_errors: bool) -> PyResult<Vec<String>> {
        py.detach(|| {
            guard(|| {
                let pending = self.sweep.pending(retry_errors).map_err(sweep_error)?;
                Ok(pending
                    .iter()
                    .map(|spec| serde_json::to_string(spec).expect("a spec serialises"))
                    .collect())
            })
        })
    }

    /// Appends rows (JSON, from `execute_run`) to the journal, once per run,
    /// skipping a run whose row there already holds what the plan asks (an
    /// error row does not); returns how many were written. A row of a run
    /// this sweep does not hold is refused.
    fn add_rows(&mut self, py: Python<'_>, rows: Vec<String>) -> PyResult<usize> {
        // The table is this sweep's from its first write on, even one that is refused.
        self.writing()?;
        let planned: HashSet<&str> = self.sweep.runs.iter().map(|r| r.run_id.as_str()).collect();
        let mut parsed = Vec::new();
        for (i, row) in rows.iter().enumerate() {
            let row: Row =
                serde_json::from_str(row).map_err(|e| bad_input(format!("rows[{i}] is not a sweep row: {e}")))?;
            if !planned.contains(row.run_id.as_str()) {
                return Err(bad_input(format!(
                    "rows[{i}]: run {} is not a run of this sweep",
                    row.run_id
                )));
            }
            parsed.push(row);
        }
        let writing = self.writing()?;
        py.detach(|| {
            guard(|| {
                let mut written = 0;
                for row in parsed {
                    if writing.open.remove(&row.run_id) {
                        writing.journal.append(&row).map_err(sweep_error)?;
                        written += 1;
                    }
                }
                Ok(written)
            })
        })
    }

    /// Writes the CSV and Parquet tables from the journal (this sweep's
    /// runs, in plan order) and returns the table's rows as JSON.
    fn finish(&mut self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.writing()?;
        let (sweep, held) = (&self.sweep, &self.writing.as_ref().expect("writing").held);
        py.detach(|| {
            guard(|| {
                let rows = sweep.finish(held).map_err(sweep_error)?;
                Ok(rows
                    .iter()
                    .map(|r| serde_json::to_string(r).expect("a row serialises"))
                    .collect())
            })
        })
    }

    /// Runs the pending runs here on `threads` threads, as `swarmsim sweep`
    /// does, and returns the counts: runs, skipped, ran, errors, seconds.
    #[pyo3(signature = (threads=1, retry_errors=false, quiet=true))]
    fn run_local<'py>(
        &mut self,
        py: Python<'py>,
        threads: usize,
        retry_errors: bool,
        quiet: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        if !(1..=1024).contains(&threads) {
            return Err(bad_input("threads must be 1 to 1024"));
        }
        // The local runner takes the lock itself.
        self.writing = None;
        let options = LocalOptions {
            threads,
            retry_errors,
            quiet,
        };
        let report = py.detach(|| guard(|| run_local(&self.sweep, &options).map_err(sweep_error)))?;
        let out = PyDict::new(py);
        out.set_item("runs", report.runs)?;
        out.set_item("skipped", report.skipped)?;
        out.set_item("ran", report.ran)?;
        out.set_item("errors", report.errors)?;
        out.set_item("seconds", report.seconds)?;
        Ok(out)
    }
}

/// Runs one spec (JSON, from `Sweep.pending`) to its end and returns its row
/// as JSON; `out` is the sweep's folder, where a kept recording goes. A
/// failing run is a row with its error, not an exception.
#[pyfunction]
pub fn execute_run(py: Python<'_>, spec: &str, out: PathBuf) -> PyResult<String> {
    let spec: RunSpec = serde_json::from_str(spec).map_err(|e| bad_input(format!("not a run spec: {e}")))?;
    py.detach(|| {
        guard(|| {
            let row = swarmsim_sweep::execute::execute(&spec, &out);
            Ok(serde_json::to_string(&row).expect("a row serialises"))
        })
    })
}

/// Draws `measure` against the parameter `x` (default: the first that
/// varies) from a sweep table, one line per value of `by` (default: per
/// scenario), seed spread as bands; returns the PNG's path.
#[pyfunction]
#[pyo3(signature = (table, measure="mean_path_ratio", x=None, by=None, out=None))]
pub fn plot_sweep(
    py: Python<'_>,
    table: PathBuf,
    measure: &str,
    x: Option<String>,
    by: Option<String>,
    out: Option<PathBuf>,
) -> PyResult<String> {
    let config = swarmsim_sweep::plot::PlotConfig {
        table,
        measure: measure.to_owned(),
        x,
        by,
        out,
    };
    py.detach(|| {
        guard(|| {
            swarmsim_sweep::plot::plot(&config)
                .map(|p| path_str(&p))
                .map_err(sweep_error)
        })
    })
}
