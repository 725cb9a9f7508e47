//! `sweep merge`: joins shard tables into the plan's table and says which
//! runs are missing, present twice, or present twice with different outcomes.

use std::collections::HashMap;
use std::path::PathBuf;

use crate::SweepError;
use crate::execute::Row;
use crate::local::Sweep;
use crate::table::{TableFiles, read_journal, write_journal, write_tables};

/// What a merge found.
#[derive(Clone, Debug, Default)]
pub struct MergeReport {
    /// The shard tables read.
    pub inputs: Vec<PathBuf>,
    /// Rows in the merged table.
    pub rows: usize,
    /// Runs of the plan that no shard holds.
    pub missing: Vec<String>,
    /// Runs more than one shard holds.
    pub duplicates: Vec<String>,
    /// Of those, runs whose rows differ beyond wall time and host.
    pub conflicting: Vec<String>,
    /// Rows of runs that are not in the plan (left out).
    pub foreign: usize,
    /// The merged table.
    pub files: Option<TableFiles>,
}

impl MergeReport {
    /// Whether every run is there exactly once.
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty() && self.duplicates.is_empty()
    }
}

/// The shard tables of `sweep`'s plan in its folder: `<name>.shard-I-of-N.jsonl`.
pub fn shard_tables(sweep: &Sweep) -> Result<Vec<PathBuf>, SweepError> {
    let prefix = format!("{}.shard-", sweep.plan.name);
    let entries = std::fs::read_dir(&sweep.out).map_err(|source| SweepError::Read {
        path: sweep.out.clone(),
        source,
    })?;
    let mut found: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with(&prefix) && n.ends_with(".jsonl"))
        })
        .collect();
    found.sort();
    Ok(found)
}

/// Joins `inputs` (shard tables; default: every shard table in the plan's
/// folder) into `sweep`'s table, in plan order, keeping the first row of a
/// run held twice.
pub fn merge(sweep: &Sweep, inputs: &[PathBuf]) -> Result<MergeReport, SweepError> {
    let inputs = if inputs.is_empty() {
        shard_tables(sweep)?
    } else {
        inputs.iter().map(|p| TableFiles::of(p).journal).collect()
    };
    if inputs.is_empty() {
        return Err(SweepError::Argument(format!(
            "no shard tables of `{}` in {} (run `swarmsim sweep PLAN --shard i/n` first, or name the tables)",
            sweep.plan.name,
            sweep.out.display()
        )));
    }
    let mut first: HashMap<String, Row> = HashMap::new();
    let mut report = MergeReport {
        inputs: inputs.clone(),
        ..MergeReport::default()
    };
    let planned: HashMap<&str, usize> = sweep.runs.iter().map(|r| (r.run_id.as_str(), r.index)).collect();
    for input in &inputs {
        if !input.is_file() {
            return Err(SweepError::Read {
                path: input.clone(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such shard table"),
            });
        }
        // A shard's own journal may hold a run twice (an error, then its retry): its last row counts.
        for row in crate::local::latest(read_journal(input)?) {
            if !planned.contains_key(row.run_id.as_str()) {
                report.foreign += 1;
                continue;
            }
            match first.get(&row.run_id) {
                Some(kept) => {
                    if !report.duplicates.contains(&row.run_id) {
                        report.duplicates.push(row.run_id.clone());
                    }
                    if kept.identity() != row.identity() && !report.conflicting.contains(&row.run_id) {
                        report.conflicting.push(row.run_id.clone());
                    }
                }
                None => {
                    first.insert(row.run_id.clone(), row);
                }
            }
        }
    }
    let mut rows = Vec::new();
    for spec in &sweep.runs {
        match first.remove(&spec.run_id) {
            Some(row) => rows.push(row),
            None => report.missing.push(spec.run_id.clone()),
        }
    }
    report.rows = rows.len();
    // An incomplete or conflicting merge writes nothing: the plan's table, if
    // one is there already, stays as it was.
    if report.missing.is_empty() && report.conflicting.is_empty() {
        sweep.create_out()?;
        let _held = sweep.files.lock()?;
        write_journal(&sweep.files.journal, &rows)?;
        write_tables(&sweep.files, &rows)?;
        report.files = Some(sweep.files.clone());
    }
    Ok(report)
}

/// The report as the command line prints it, naming up to ten runs of each kind.
pub fn describe(report: &MergeReport, sweep: &Sweep) -> String {
    let mut out = format!(
        "merged {} shard tables: {} of {} runs",
        report.inputs.len(),
        report.rows,
        sweep.runs.len()
    );
    let describe_runs = |label: &str, ids: &[String], out: &mut String| {
        if ids.is_empty() {
            return;
        }
        let by_id: HashMap<&str, &crate::RunSpec> = sweep.runs.iter().map(|r| (r.run_id.as_str(), r)).collect();
        out.push_str(&format!("\n{} runs {label}:", ids.len()));
        for id in ids.iter().take(10) {
            let spec = by_id[id.as_str()];
            let params: Vec<String> = spec.params.iter().map(|p| format!("{}={}", p.path, p.value)).collect();
            out.push_str(&format!(
                "\n  {id} (run {} of the plan: {} seed {} {})",
                spec.index + 1,
                spec.scenario,
                spec.seed,
                params.join(" ")
            ));
        }
        if ids.len() > 10 {
            out.push_str(&format!("\n  ... and {} more", ids.len() - 10));
        }
    };
    describe_runs("missing", &report.missing, &mut out);
    describe_runs("present twice", &report.duplicates, &mut out);
    describe_runs("present twice with different outcomes", &report.conflicting, &mut out);
    if report.files.is_none() {
        out.push_str("\nnothing written: the plan's table is left as it was");
    }
    if report.foreign > 0 {
        out.push_str(&format!(
            "\n{} rows belong to no run of this plan (left out)",
            report.foreign
        ));
    }
    out
}
