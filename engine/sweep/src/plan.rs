//! The sweep plan: a TOML file naming scenarios, parameter axes with a
//! design, seeds, the measures to keep and which runs keep recordings.
//! Every problem is reported with the plan's file, line and field, as a
//! scenario's are.

use std::path::{Path, PathBuf};

use swarmsim_core::error::{Issue, ScenarioIssues};
use swarmsim_core::scenario::{FieldPath, line_col, parse_path};
use toml::Value;

use crate::measures::MEASURES;

/// A checked plan, before its runs are laid out.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The study's name: the tables are named after it.
    pub name: String,
    /// The plan's file, as errors name it.
    pub file: String,
    /// The plan's text.
    pub text: String,
    /// Scenario names or paths, as written (paths relative to the plan's folder).
    pub scenarios: Vec<String>,
    /// Seeds every cell runs with.
    pub seeds: Vec<u64>,
    /// Parameters set in every run, in file order.
    pub fixed: Vec<Setting>,
    /// How the axes' values combine.
    pub design: Design,
    /// The parameter axes, in file order.
    pub axes: Vec<Axis>,
    /// The measures kept in each row; `metric.*` keeps every swarm metric.
    pub measures: Vec<String>,
    /// Which runs keep their MCAP recording.
    pub recordings: KeepRecordings,
    /// The plan's folder: scenario paths are relative to it.
    pub dir: PathBuf,
}

/// How the axes' values combine into parameter sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Design {
    /// Every combination of every axis's values, the first axis slowest.
    Grid,
    /// `samples` sets, each axis drawn independently (seeded).
    Random {
        /// Parameter sets drawn.
        samples: usize,
        /// The draw's seed.
        seed: u64,
    },
    /// `samples` sets, each axis cut into `samples` strata hit once each (seeded).
    LatinHypercube {
        /// Parameter sets drawn.
        samples: usize,
        /// The draw's seed.
        seed: u64,
    },
}

/// A parameter every run gets: a scenario path, where the plan writes it, and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The dotted scenario path.
    pub path: String,
    /// Where it is written in the plan.
    pub at: FieldPath,
    /// Its value.
    pub value: Value,
}

/// The most runs a plan may lay out; a bigger study is several plans.
pub const MAX_RUNS: usize = 500_000;

/// One parameter axis: a scenario path and the values it takes.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The dotted scenario path, `defaults.behaviour.k`.
    pub path: String,
    /// Where the axis is written in the plan.
    pub at: FieldPath,
    /// Its values.
    pub values: AxisValues,
}

/// What an axis ranges over.
#[derive(Clone, Debug, PartialEq)]
pub enum AxisValues {
    /// These values (a grid takes each; random and Latin-hypercube designs pick among them).
    List(Vec<Value>),
    /// A closed interval; integers when both ends are integers. A grid needs `steps` points.
    Range {
        /// The lower end.
        min: f64,
        /// The upper end.
        max: f64,
        /// Whether values are integers.
        integer: bool,
        /// Evenly spaced points for a grid, ends included.
        steps: Option<usize>,
    },
}

/// Which runs keep their recordings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeepRecordings {
    /// None.
    None,
    /// Every run.
    All,
    /// The first k seeds of every cell (a cell: a scenario with one parameter set).
    First(usize),
}

const TOP_KEYS: &[&str] = &[
    "name",
    "scenarios",
    "seeds",
    "set",
    "design",
    "axes",
    "measures",
    "recordings",
];

/// Collects located problems in the plan's text.
struct Problems<'a> {
    text: &'a str,
    issues: Vec<Issue>,
}

impl Problems<'_> {
    fn at(&mut self, at: &FieldPath, message: impl Into<String>) {
        self.issues.push(Issue::at(self.text, at, message));
    }
}

impl Plan {
    /// Reads and checks the plan file at `path`.
    pub fn load(path: &Path) -> Result<Plan, crate::SweepError> {
        let bytes = std::fs::read(path).map_err(|source| crate::SweepError::Read {
            path: path.to_owned(),
            source,
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            let (line, column) = line_col(std::str::from_utf8(valid).unwrap_or(""), valid.len());
            crate::SweepError::Plan(ScenarioIssues {
                file: path.display().to_string(),
                issues: vec![Issue {
                    field: "(file)".into(),
                    line,
                    column,
                    message: "the plan is not UTF-8 text".into(),
                }],
            })
        })?;
        let dir = path.parent().map_or_else(PathBuf::new, Path::to_path_buf);
        Ok(Plan::parse(&text, &path.display().to_string(), &dir)?)
    }

    /// Checks plan `text` (named `file` in errors; scenario paths relative to `dir`).
    pub fn parse(text: &str, file: &str, dir: &Path) -> Result<Plan, ScenarioIssues> {
        let mut p = Problems {
            text,
            issues: Vec::new(),
        };
        let doc: toml::Table = match text.parse() {
            Ok(doc) => doc,
            Err(e) => {
                let (line, column) = line_col(text, e.span().map_or(0, |s| s.start));
                return Err(ScenarioIssues {
                    file: file.to_owned(),
                    issues: vec![Issue {
                        field: "(file)".into(),
                        line,
                        column,
                        message: e.message().trim().to_owned(),
                    }],
                });
            }
        };
        let root = FieldPath::root();
        for key in doc.keys() {
            if !TOP_KEYS.contains(&key.as_str()) {
                p.at(
                    &root.key(key),
                    format!("unknown field `{key}` (a plan has {})", TOP_KEYS.join(", ")),
                );
            }
        }
        let name = match doc.get("name") {
            Some(Value::String(s)) if valid_name(s) => s.clone(),
            Some(Value::String(_)) => {
                p.at(
                    &root.key("name"),
                    "a plan's name is letters, digits, `_` and `-` (it names files)",
                );
                String::new()
            }
            Some(other) => {
                p.at(
                    &root.key("name"),
                    format!("expected a string, found {}", other.type_str()),
                );
                String::new()
            }
            None => {
                p.at(&root, "missing field `name`");
                String::new()
            }
        };
        let scenarios = read_scenarios(&doc, &mut p);
        let seeds = read_seeds(&doc, &mut p);
        let fixed = read_fixed(&doc, &mut p);
        let design = read_design(&doc, &mut p);
        let axes = read_axes(&doc, &mut p, design);
        let measures = read_measures(&doc, &mut p);
        let recordings = read_recordings(&doc, &mut p);
        for setting in &fixed {
            if axes.iter().any(|a| a.path == setting.path) {
                p.at(
                    &setting.at,
                    format!("`{}` is also an axis; set it in one place", setting.path),
                );
            }
        }
        let sets = match design {
            Design::Grid => axes
                .iter()
                .map(|a| crate::design::grid_len(&a.values))
                .product::<usize>(),
            Design::Random { samples, .. } | Design::LatinHypercube { samples, .. } => samples,
        };
        let runs = (scenarios.len().max(1) as u128) * (sets as u128) * (seeds.len().max(1) as u128);
        if runs > MAX_RUNS as u128 {
            p.at(
                &root,
                format!("the plan lays out {runs} runs, more than {MAX_RUNS}: split the study into several plans"),
            );
        }
        if !p.issues.is_empty() {
            p.issues.sort_by_key(|i| (i.line, i.column));
            return Err(ScenarioIssues {
                file: file.to_owned(),
                issues: p.issues,
            });
        }
        Ok(Plan {
            name,
            file: file.to_owned(),
            text: text.to_owned(),
            scenarios,
            seeds,
            fixed,
            design,
            axes,
            measures,
            recordings,
            dir: dir.to_owned(),
        })
    }

    /// A located problem at `at` in this plan.
    pub fn issue(&self, at: &FieldPath, message: String) -> Issue {
        Issue::at(&self.text, at, message)
    }
}

fn valid_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

fn read_scenarios(doc: &toml::Table, p: &mut Problems) -> Vec<String> {
    let at = FieldPath::root().key("scenarios");
    match doc.get("scenarios") {
        Some(Value::Array(items)) if !items.is_empty() => {
            let mut out = Vec::new();
            for (i, item) in items.iter().enumerate() {
                match item {
                    Value::String(s) if out.contains(s) => {
                        p.at(&at.index(i), format!("scenario `{s}` is listed twice"))
                    }
                    Value::String(s) if !s.is_empty() => out.push(s.clone()),
                    other => p.at(
                        &at.index(i),
                        format!("expected a scenario name or path, found {}", show(other)),
                    ),
                }
            }
            out
        }
        Some(Value::Array(_)) => {
            p.at(&at, "no scenarios: name at least one");
            Vec::new()
        }
        Some(Value::String(s)) => vec![s.clone()],
        Some(other) => {
            p.at(
                &at,
                format!("expected a list of scenario names, found {}", other.type_str()),
            );
            Vec::new()
        }
        None => {
            p.at(&FieldPath::root(), "missing field `scenarios`");
            Vec::new()
        }
    }
}

fn read_seeds(doc: &toml::Table, p: &mut Problems) -> Vec<u64> {
    let at = FieldPath::root().key("seeds");
    match doc.get("seeds") {
        None => vec![1],
        Some(Value::Integer(n)) if (1..=1_000_000).contains(n) => (1..=*n as u64).collect(),
        Some(Value::Integer(n)) => {
            p.at(&at, format!("a seed count is 1 to 1000000, not {n}"));
            Vec::new()
        }
        Some(Value::Array(items)) if !items.is_empty() => {
            let mut seeds = Vec::new();
            for (i, item) in items.iter().enumerate() {
                match item {
                    Value::Integer(s) if *s >= 0 => {
                        if seeds.contains(&(*s as u64)) {
                            p.at(&at.index(i), format!("seed {s} is listed twice"));
                        }
                        seeds.push(*s as u64);
                    }
                    other => p.at(&at.index(i), format!("a seed is an integer ≥ 0, not {}", show(other))),
                }
            }
            seeds
        }
        Some(Value::Array(_)) => {
            p.at(&at, "no seeds: list at least one, or give a count");
            Vec::new()
        }
        Some(other) => {
            p.at(
                &at,
                format!("expected a list of seeds or a count, found {}", other.type_str()),
            );
            Vec::new()
        }
    }
}

/// Leaves of `table` as (dotted path, where written, value); a leaf is a
/// non-table value, or a table that `is_leaf` accepts.
fn flatten<'v>(
    table: &'v toml::Table,
    at: &FieldPath,
    prefix: &str,
    is_leaf: &dyn Fn(&toml::Table) -> bool,
    out: &mut Vec<(String, FieldPath, &'v Value)>,
) {
    for (key, value) in table {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let here = at.key(key);
        match value {
            Value::Table(t) if !is_leaf(t) => flatten(t, &here, &path, is_leaf, out),
            _ => out.push((path, here, value)),
        }
    }
}

fn read_fixed(doc: &toml::Table, p: &mut Problems) -> Vec<Setting> {
    let at = FieldPath::root().key("set");
    let Some(value) = doc.get("set") else {
        return Vec::new();
    };
    let Value::Table(table) = value else {
        p.at(
            &at,
            format!("expected a table of `path = value`, found {}", value.type_str()),
        );
        return Vec::new();
    };
    let mut leaves = Vec::new();
    flatten(table, &at, "", &|_| false, &mut leaves);
    let mut out: Vec<Setting> = Vec::new();
    for (path, here, value) in leaves {
        if let Err(m) = parse_path(&path) {
            p.at(&here, m);
        }
        if out.iter().any(|s| s.path == path) {
            p.at(&here, format!("`{path}` is set twice"));
            continue;
        }
        out.push(Setting {
            path,
            at: here,
            value: value.clone(),
        });
    }
    out
}

fn read_design(doc: &toml::Table, p: &mut Problems) -> Design {
    let at = FieldPath::root().key("design");
    let table = match doc.get("design") {
        None => return Design::Grid,
        Some(Value::String(kind)) => {
            let mut t = toml::Table::new();
            t.insert("kind".into(), Value::String(kind.clone()));
            t
        }
        Some(Value::Table(t)) => t.clone(),
        Some(other) => {
            p.at(&at, format!("expected a table, found {}", other.type_str()));
            return Design::Grid;
        }
    };
    for key in table.keys() {
        if !["kind", "samples", "seed"].contains(&key.as_str()) {
            p.at(
                &at.key(key),
                format!("unknown field `{key}` (a design has kind, samples, seed)"),
            );
        }
    }
    let samples = match table.get("samples") {
        Some(Value::Integer(n)) if (1..=10_000_000).contains(n) => Some(*n as usize),
        Some(other) => {
            p.at(
                &at.key("samples"),
                format!("samples is a count from 1, not {}", show(other)),
            );
            Some(1)
        }
        None => None,
    };
    let seed = match table.get("seed") {
        Some(Value::Integer(n)) if *n >= 0 => *n as u64,
        Some(other) => {
            p.at(
                &at.key("seed"),
                format!("a seed is an integer ≥ 0, not {}", show(other)),
            );
            0
        }
        None => 1,
    };
    let kind = match table.get("kind") {
        Some(Value::String(k)) => k.as_str(),
        Some(other) => {
            p.at(
                &at.key("kind"),
                format!(
                    "expected \"grid\", \"random\" or \"latin_hypercube\", found {}",
                    show(other)
                ),
            );
            return Design::Grid;
        }
        None => "grid",
    };
    let need_samples = |p: &mut Problems| {
        samples.unwrap_or_else(|| {
            p.at(&at, format!("a {kind} design needs `samples`"));
            1
        })
    };
    match kind {
        "grid" => {
            if samples.is_some() {
                p.at(
                    &at.key("samples"),
                    "a grid takes every combination; samples is for random and latin_hypercube",
                );
            }
            Design::Grid
        }
        "random" => Design::Random {
            samples: need_samples(p),
            seed,
        },
        "latin_hypercube" | "lhs" => Design::LatinHypercube {
            samples: need_samples(p),
            seed,
        },
        other => {
            p.at(
                &at.key("kind"),
                format!("unknown design `{other}` (grid, random or latin_hypercube)"),
            );
            Design::Grid
        }
    }
}

fn is_range(t: &toml::Table) -> bool {
    ["min", "max", "steps"].iter().any(|k| t.contains_key(*k))
}

fn read_axes(doc: &toml::Table, p: &mut Problems, design: Design) -> Vec<Axis> {
    let at = FieldPath::root().key("axes");
    let Some(value) = doc.get("axes") else {
        return Vec::new();
    };
    let Value::Table(table) = value else {
        p.at(
            &at,
            format!("expected a table of `path = [values]`, found {}", value.type_str()),
        );
        return Vec::new();
    };
    let mut leaves = Vec::new();
    flatten(table, &at, "", &is_range, &mut leaves);
    let mut axes = Vec::new();
    for (path, here, value) in leaves {
        if let Err(m) = parse_path(&path) {
            p.at(&here, m);
            continue;
        }
        if axes.iter().any(|a: &Axis| a.path == path) {
            p.at(&here, format!("axis `{path}` is written twice"));
            continue;
        }
        let values = match value {
            Value::Array(items) if items.is_empty() => {
                p.at(&here, format!("axis `{path}` is empty: give it at least one value"));
                continue;
            }
            Value::Array(items) => {
                // Two equal values would lay out the same runs twice.
                if let Some(k) = (1..items.len()).find(|&k| items[..k].iter().any(|v| same_value(v, &items[k]))) {
                    p.at(&here.index(k), format!("axis `{path}` lists {} twice", show(&items[k])));
                    continue;
                }
                AxisValues::List(items.clone())
            }
            Value::Table(range) => match read_range(range, &here, p, design) {
                Some(r) => r,
                None => continue,
            },
            other => {
                p.at(
                    &here,
                    format!(
                        "axis `{path}` takes a list of values or {{ min, max }}, not {}",
                        show(other)
                    ),
                );
                continue;
            }
        };
        axes.push(Axis { path, at: here, values });
    }
    axes
}

/// Whether two axis values set the same thing (1 and 1.0 do).
fn same_value(a: &Value, b: &Value) -> bool {
    match (number(a), number(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Integer(i) => Some(*i as f64),
        Value::Float(f) if f.is_finite() => Some(*f),
        _ => None,
    }
}

fn read_range(range: &toml::Table, at: &FieldPath, p: &mut Problems, design: Design) -> Option<AxisValues> {
    for key in range.keys() {
        if !["min", "max", "steps"].contains(&key.as_str()) {
            p.at(
                &at.key(key),
                format!("unknown field `{key}` (a range has min, max, steps)"),
            );
        }
    }
    let end = |key: &str, p: &mut Problems| match range.get(key) {
        Some(v) => number(v).or_else(|| {
            p.at(&at.key(key), format!("{key} is a finite number, not {}", show(v)));
            None
        }),
        None => {
            p.at(at, format!("a range needs `{key}`"));
            None
        }
    };
    let (min, max) = (end("min", p), end("max", p));
    let steps = match range.get("steps") {
        Some(Value::Integer(n)) if (1..=1_000_000).contains(n) => Some(*n as usize),
        Some(other) => {
            p.at(
                &at.key("steps"),
                format!("steps is a count from 1, not {}", show(other)),
            );
            None
        }
        None => None,
    };
    let (min, max) = (min?, max?);
    if min > max {
        p.at(at, format!("min ({min}) is above max ({max})"));
        return None;
    }
    if design == Design::Grid && steps.is_none() && !range.contains_key("steps") {
        p.at(
            at,
            "a grid needs a range's `steps` (how many points from min to max), or a list of values",
        );
        return None;
    }
    let integer =
        matches!(range.get("min"), Some(Value::Integer(_))) && matches!(range.get("max"), Some(Value::Integer(_)));
    Some(AxisValues::Range {
        min,
        max,
        integer,
        steps,
    })
}

fn read_measures(doc: &toml::Table, p: &mut Problems) -> Vec<String> {
    let at = FieldPath::root().key("measures");
    let all = || {
        let mut all: Vec<String> = MEASURES.iter().map(|m| m.to_string()).collect();
        all.push("metric.*".into());
        all
    };
    match doc.get("measures") {
        None => all(),
        Some(Value::Array(items)) if !items.is_empty() => {
            let mut out = Vec::new();
            for (i, item) in items.iter().enumerate() {
                match item {
                    Value::String(s)
                        if MEASURES.contains(&s.as_str())
                            || s.strip_prefix("metric.").is_some_and(|m| !m.is_empty()) =>
                    {
                        out.push(s.clone())
                    }
                    Value::String(s) => p.at(
                        &at.index(i),
                        format!(
                            "unknown measure `{s}` (one of {}, or `metric.NAME` / `metric.*` for swarm metrics)",
                            MEASURES.join(", ")
                        ),
                    ),
                    other => p.at(
                        &at.index(i),
                        format!("expected a measure's name, found {}", show(other)),
                    ),
                }
            }
            out
        }
        Some(Value::Array(_)) => {
            p.at(
                &at,
                "no measures: name at least one, or leave the field out to keep them all",
            );
            Vec::new()
        }
        Some(other) => {
            p.at(
                &at,
                format!("expected a list of measure names, found {}", other.type_str()),
            );
            Vec::new()
        }
    }
}

fn read_recordings(doc: &toml::Table, p: &mut Problems) -> KeepRecordings {
    let at = FieldPath::root().key("recordings");
    match doc.get("recordings") {
        None => KeepRecordings::None,
        Some(Value::String(s)) if s == "none" => KeepRecordings::None,
        Some(Value::String(s)) if s == "all" => KeepRecordings::All,
        Some(Value::Table(t)) if t.len() == 1 => match t.get("first") {
            Some(Value::Integer(k)) if *k >= 1 => KeepRecordings::First(*k as usize),
            _ => {
                p.at(&at, "write `{ first = K }` with K ≥ 1");
                KeepRecordings::None
            }
        },
        Some(other) => {
            p.at(
                &at,
                format!("expected \"none\", \"all\" or {{ first = K }}, found {}", show(other)),
            );
            KeepRecordings::None
        }
    }
}

/// A value as an error message quotes it.
fn show(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        Value::Table(_) | Value::Array(_) => format!("a {}", v.type_str()),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Plan, ScenarioIssues> {
        Plan::parse(text, "plan.toml", Path::new("."))
    }

    #[test]
    fn reads_a_full_plan() {
        let plan = parse(
            "name = \"study\"\nscenarios = [\"seed_case_1\"]\nseeds = 3\nmeasures = [\"mean_path_ratio\", \"metric.*\"]\nrecordings = { first = 1 }\n\n[set]\nmax_steps = 500\n\n[design]\nkind = \"latin_hypercube\"\nsamples = 4\n\n[axes]\n\"defaults.behaviour.k\" = { min = 0.5, max = 2.0 }\nrobot_groups.count = { min = 1, max = 4 }\n",
        )
        .unwrap();
        assert_eq!(plan.seeds, vec![1, 2, 3]);
        assert_eq!(plan.fixed.len(), 1);
        assert_eq!(
            (plan.fixed[0].path.as_str(), &plan.fixed[0].value),
            ("max_steps", &Value::Integer(500))
        );
        assert_eq!(plan.design, Design::LatinHypercube { samples: 4, seed: 1 });
        assert_eq!(plan.axes.len(), 2);
        assert_eq!(plan.axes[1].path, "robot_groups.count");
        assert!(matches!(plan.axes[1].values, AxisValues::Range { integer: true, .. }));
        assert_eq!(plan.recordings, KeepRecordings::First(1));
    }

    #[test]
    fn repeats_are_refused_where_they_are_written() {
        let text = "name = \"s\"\nscenarios = [\"a\", \"a\"]\n\n[set.defaults.behaviour]\nq = 1.0\n\n[set]\n\"defaults.behaviour.q\" = 2.0\n\n[axes]\n\"x\" = [1, 2, 1.0]\n\"y.z\" = [1]\ny.z = [2]\n";
        let issues = parse(text).unwrap_err().issues;
        let at: Vec<(usize, usize, &str)> = issues.iter().map(|i| (i.line, i.column, i.field.as_str())).collect();
        assert_eq!(
            at,
            vec![
                (2, 19, "scenarios[1]"),
                (8, 1, "set.defaults.behaviour.q"),
                (11, 14, "axes.x[2]"),
                (12, 1, "axes.y.z")
            ],
            "{issues:?}"
        );
        // A nested [set] table is located at the key itself.
        let bad = parse("name = \"s\"\nscenarios = [\"a\"]\n[set.defaults.behaviour]\nq = \"x\"\n[axes]\n\"defaults.behaviour.q\" = [1.0]\n")
            .unwrap_err()
            .issues;
        assert_eq!((bad[0].line, bad[0].column), (4, 1), "{bad:?}");
    }

    #[test]
    fn locates_each_problem() {
        let text = "name = \"s\"\nscenarios = []\nseeds = [1, \"two\"]\nbogus = 1\n\n[axes]\n\"a.b\" = []\n\"c.d\" = { min = 2, max = 1 }\n\"e\" = { min = 0, max = 1 }\n";
        let issues = parse(text).unwrap_err().issues;
        let at: Vec<(usize, &str)> = issues.iter().map(|i| (i.line, i.field.as_str())).collect();
        assert_eq!(
            at,
            vec![
                (2, "scenarios"),
                (3, "seeds[1]"),
                (4, "bogus"),
                (7, "axes.a.b"),
                (8, "axes.c.d"),
                (9, "axes.e")
            ]
        );
        assert!(issues[3].message.contains("empty"), "{}", issues[3].message);
        assert!(issues[5].message.contains("steps"), "{}", issues[5].message);
    }
}
