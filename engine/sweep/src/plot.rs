//! `sweep plot`: a measure against a parameter, one line per scenario (or
//! per value of a second parameter), the mean over the rows at each x with
//! their min-to-max spread (the seeds, and any other axes) as a band.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use swarmsim_plot::{BandPoint, Labels, Series, bands};

use crate::SweepError;
use crate::execute::Row;
use crate::local::latest;
use crate::table::{TableFiles, read_journal};

/// What to draw.
#[derive(Clone, Debug)]
pub struct PlotConfig {
    /// The table: its `.parquet`, `.csv` or `.jsonl` (the journal beside it is read).
    pub table: PathBuf,
    /// The measure on the y axis.
    pub measure: String,
    /// The parameter on the x axis (default: the first numeric one that varies, other than `by`).
    pub x: Option<String>,
    /// A second parameter: one line per value (default: one per scenario).
    pub by: Option<String>,
    /// The PNG (default: beside the table, `<table>_<measure>_vs_<x>[_by_<by>].png`).
    pub out: Option<PathBuf>,
}

fn param(row: &Row, path: &str) -> Option<serde_json::Value> {
    row.params.iter().find(|p| p.path == path).map(|p| p.value.clone())
}

/// Draws the chart `config` asks for and returns the PNG's path.
pub fn plot(config: &PlotConfig) -> Result<PathBuf, SweepError> {
    let files = TableFiles::of(&config.table);
    if !files.journal.is_file() {
        return Err(SweepError::Argument(format!(
            "{}: no sweep table there (its journal {} is missing)",
            config.table.display(),
            files.journal.display()
        )));
    }
    let rows: Vec<Row> = latest(read_journal(&files.journal)?)
        .into_iter()
        .filter(|r| r.error.is_none())
        .collect();
    let mut params: Vec<String> = Vec::new();
    for row in &rows {
        for p in &row.params {
            if !params.contains(&p.path) {
                params.push(p.path.clone());
            }
        }
    }
    let varies = |path: &String| {
        let mut values: Vec<String> = rows
            .iter()
            .filter_map(|r| param(r, path))
            .map(|v| v.to_string())
            .collect();
        values.sort();
        values.dedup();
        values.len() > 1
    };
    let x = match &config.x {
        Some(x) if params.contains(x) => x.clone(),
        Some(x) => {
            return Err(SweepError::Argument(format!(
                "`{x}` is not a parameter of this table (it has {})",
                list(&params)
            )));
        }
        None => params
            .iter()
            .filter(|p| Some(*p) != config.by.as_ref())
            .find(|p| varies(p) && rows.iter().all(|r| param(r, p).is_some_and(|v| v.is_number())))
            .cloned()
            .ok_or_else(|| {
                SweepError::Argument(
                    "no numeric parameter varies in this table: nothing to put on the x axis (name one with --x)"
                        .into(),
                )
            })?,
    };
    if let Some(by) = &config.by
        && !params.contains(by)
    {
        return Err(SweepError::Argument(format!(
            "`{by}` is not a parameter of this table (it has {})",
            list(&params)
        )));
    }
    let measures: Vec<String> = rows
        .first()
        .map(|r| r.measures.iter().map(|m| m.name.clone()).collect())
        .unwrap_or_default();
    if !measures.contains(&config.measure) {
        return Err(SweepError::Argument(format!(
            "`{}` is not a measure of this table (it has {})",
            config.measure,
            list(&measures)
        )));
    }
    // series label -> x -> values
    let mut groups: BTreeMap<String, BTreeMap<OrderedX, Vec<f64>>> = BTreeMap::new();
    for row in &rows {
        let Some(xv) = param(row, &x).and_then(|v| v.as_f64()) else {
            return Err(SweepError::Argument(format!(
                "`{x}` has values that are not numbers: it cannot be an x axis"
            )));
        };
        let Some(y) = row
            .measures
            .iter()
            .find(|m| m.name == config.measure)
            .and_then(|m| m.value)
        else {
            continue;
        };
        let label = match &config.by {
            Some(by) => format!("{by} = {}", param(row, by).map_or("-".into(), |v| v.to_string())),
            None => row.scenario.clone(),
        };
        groups
            .entry(label)
            .or_default()
            .entry(OrderedX(xv))
            .or_default()
            .push(y);
    }
    let series: Vec<Series> = groups
        .into_iter()
        .map(|(label, by_x)| Series {
            label,
            points: by_x
                .into_iter()
                .map(|(x, ys)| BandPoint {
                    x: x.0,
                    mean: ys.iter().sum::<f64>() / ys.len() as f64,
                    low: ys.iter().copied().fold(f64::INFINITY, f64::min),
                    high: ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                })
                .collect(),
        })
        .collect();
    let out = config.out.clone().unwrap_or_else(|| {
        let stem = files
            .journal
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("sweep")
            .to_owned();
        let folder = files.journal.parent().unwrap_or(Path::new(""));
        let by = config
            .by
            .as_ref()
            .map_or_else(String::new, |b| format!("_by_{}", b.replace(['.', '[', ']'], "_")));
        folder.join(format!(
            "{stem}_{}_vs_{}{by}.png",
            config.measure,
            x.replace(['.', '[', ']'], "_")
        ))
    });
    let labels = Labels {
        title: format!("{} against {x}; band: min to max", config.measure),
        x: x.clone(),
        y: config.measure.clone(),
    };
    bands(&out, &labels, &series)?;
    Ok(out)
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

/// An x value as a map key (x values are finite numbers from the table).
#[derive(Clone, Copy, Debug, PartialEq)]
struct OrderedX(f64);

impl Eq for OrderedX {}

impl PartialOrd for OrderedX {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedX {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}
