//! A plan laid out as runs: every scenario × parameter set × seed, each
//! with its scenario text already parameterised, checked and named by a run
//! id. A [`RunSpec`] carries all a worker needs, so it can be sent to
//! another process or machine (a Ray task, a Slurm shard) without the files.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use swarmsim_core::error::{Issue, ScenarioIssues};
use swarmsim_core::scenario::{FieldPath, Overrides, Scenario, apply_parameters};
use swarmsim_core::sim::Engine;

use crate::design::parameter_sets;
use crate::plan::{KeepRecordings, Plan};

/// The engine's version, as rows record it.
pub const ENGINE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// One run of a plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// Its position in the plan's order (scenario, then parameter set, then seed).
    pub index: usize,
    /// Hex digest of (scenario text, parameters, seed, engine and format versions).
    pub run_id: String,
    /// The scenario's name.
    pub scenario: String,
    /// The scenario's file, as resolved.
    pub scenario_file: String,
    /// The scenario's text with the parameters set.
    pub text: String,
    /// The parameters set: the plan's fixed ones, then its axes'.
    pub params: Vec<Param>,
    /// The run's seed.
    pub seed: u64,
    /// The measures the row keeps.
    pub measures: Vec<String>,
    /// Whether the run keeps its MCAP recording.
    pub record: bool,
}

/// A parameter's path and value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    /// The dotted scenario path.
    pub path: String,
    /// Its value.
    pub value: serde_json::Value,
}

impl RunSpec {
    /// The first 16 hex digits of the SHA-256 of the parameterised scenario text.
    pub fn scenario_hash(&self) -> String {
        hex(&Sha256::digest(self.text.as_bytes()))[..16].to_owned()
    }

    /// The recording's path inside the sweep's folder, when kept.
    pub fn recording(&self) -> Option<String> {
        self.record.then(|| {
            format!(
                "recordings/{}_seed{}_{}.mcap",
                self.scenario,
                self.seed,
                &self.run_id[..12]
            )
        })
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn run_id(text: &str, params: &[Param], seed: u64) -> String {
    let mut h = Sha256::new();
    h.update(b"swarmsim-run\0");
    h.update(ENGINE_VERSION.as_bytes());
    h.update(b"\0");
    h.update(swarmsim_record::mcap_sink::FORMAT_VERSION.to_le_bytes());
    h.update(seed.to_le_bytes());
    for p in params {
        h.update(p.path.as_bytes());
        h.update(b"=");
        h.update(p.value.to_string().as_bytes());
        h.update(b"\0");
    }
    h.update(text.as_bytes());
    hex(&h.finalize())[..32].to_owned()
}

fn to_json(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// Every run of `plan`, in plan order. Each parameterised scenario is parsed
/// first: any problem is reported at the plan field that caused it, and no
/// run is laid out.
pub fn lay_out(plan: &Plan, engine: &Engine) -> Result<Layout, ScenarioIssues> {
    let mut issues: Vec<Issue> = Vec::new();
    let mut sources = Vec::new();
    for (i, given) in plan.scenarios.iter().enumerate() {
        let relative = plan.dir.join(given);
        let found = if relative.is_file() {
            Ok(relative)
        } else {
            swarmsim_runner::catalogue::resolve(given)
        };
        match found.and_then(|path| engine.load(&path, Overrides::default())) {
            Ok(scenario) => sources.push(scenario),
            Err(e) => issues.push(plan.issue(
                &FieldPath::root().key("scenarios").index(i),
                format!("scenario `{given}`: {}", one_line(&e.to_string())),
            )),
        }
    }
    if !issues.is_empty() {
        return Err(located(plan, issues));
    }
    // Each fixed parameter and each axis value alone first: a problem then
    // names the plan field that holds it.
    for scenario in &sources {
        let check = |params: Vec<(String, toml::Value)>, at: &FieldPath, issues: &mut Vec<Issue>| {
            let result = parameterised(engine, scenario, &params);
            if let Err(message) = &result {
                let message = format!("in scenario `{}` with {}: {message}", scenario.name, listed(&params));
                issues.push(plan.issue(at, message));
            }
            result.is_ok()
        };
        for setting in &plan.fixed {
            check(
                vec![(setting.path.clone(), setting.value.clone())],
                &setting.at,
                &mut issues,
            );
        }
        for axis in &plan.axes {
            for value in axis_samples(&axis.values) {
                if !check(vec![(axis.path.clone(), value)], &axis.at, &mut issues) {
                    break;
                }
            }
        }
    }
    if !issues.is_empty() {
        return Err(located(plan, issues));
    }
    let sets = parameter_sets(plan.design, &plan.axes);
    let mut runs = Vec::new();
    for scenario in &sources {
        for set in &sets {
            let params: Vec<(String, toml::Value)> = plan
                .fixed
                .iter()
                .map(|s| (s.path.clone(), s.value.clone()))
                .chain(set.iter().cloned())
                .collect();
            let text = match parameterised(engine, scenario, &params) {
                Ok(t) => t,
                Err(message) => {
                    let message = format!(
                        "in scenario `{}` the combination {} fails: {message}",
                        scenario.name,
                        listed(&params)
                    );
                    issues.push(plan.issue(&FieldPath::root().key("axes"), message));
                    continue;
                }
            };
            let params: Vec<Param> = params
                .iter()
                .map(|(path, value)| Param {
                    path: path.clone(),
                    value: to_json(value),
                })
                .collect();
            for (k, &seed) in plan.seeds.iter().enumerate() {
                let record = match plan.recordings {
                    KeepRecordings::None => false,
                    KeepRecordings::All => true,
                    KeepRecordings::First(n) => k < n,
                };
                runs.push(RunSpec {
                    index: runs.len(),
                    run_id: run_id(&text, &params, seed),
                    scenario: scenario.name.clone(),
                    scenario_file: scenario.source.file.clone(),
                    text: text.clone(),
                    params: params.clone(),
                    seed,
                    measures: plan.measures.clone(),
                    record,
                });
            }
        }
    }
    if !issues.is_empty() {
        return Err(located(plan, issues));
    }
    // A random or Latin-hypercube draw over a list can pick one parameter set
    // twice: the same run, laid out once.
    let drawn = runs.len();
    let mut seen = std::collections::HashSet::new();
    runs.retain(|r| seen.insert(r.run_id.clone()));
    for (i, run) in runs.iter_mut().enumerate() {
        run.index = i;
    }
    Ok(Layout {
        repeated: drawn - runs.len(),
        runs,
    })
}

/// A plan's runs, and how many the design drew again (laid out once each).
#[derive(Clone, Debug)]
pub struct Layout {
    /// Every distinct run, in plan order.
    pub runs: Vec<RunSpec>,
    /// Runs the design gave more than once.
    pub repeated: usize,
}

/// `scenario`'s text with `params` set, checked by parsing it; else the
/// scenario's message without its locations (they are in text the user never sees).
fn parameterised(engine: &Engine, scenario: &Scenario, params: &[(String, toml::Value)]) -> Result<String, String> {
    let (text, file) = (&scenario.source.text, &scenario.source.file);
    let applied = apply_parameters(text, file, params).map_err(|e| strip_location(&e.to_string()))?;
    match engine.parse(&applied, file, Overrides::default()) {
        Ok(_) => Ok(applied),
        Err(e) => Err(strip_location(&e.to_string())),
    }
}

/// `path = value, ...` as messages quote a parameter set.
fn listed(params: &[(String, toml::Value)]) -> String {
    let values: Vec<String> = params.iter().map(|(p, v)| format!("{p} = {v}")).collect();
    values.join(", ")
}

/// The values a validation tries for an axis: a list's, or a range's ends.
fn axis_samples(values: &crate::plan::AxisValues) -> Vec<toml::Value> {
    match values {
        crate::plan::AxisValues::List(list) => list.clone(),
        crate::plan::AxisValues::Range { min, max, integer, .. } => [min, max]
            .into_iter()
            .map(|v| match integer {
                true => toml::Value::Integer(*v as i64),
                false => toml::Value::Float(*v),
            })
            .collect(),
    }
}

fn located(plan: &Plan, mut issues: Vec<Issue>) -> ScenarioIssues {
    issues.sort_by_key(|i| (i.line, i.column));
    issues.dedup();
    ScenarioIssues {
        file: plan.file.clone(),
        issues,
    }
}

fn one_line(message: &str) -> String {
    message.lines().collect::<Vec<_>>().join("; ")
}

/// A scenario message without its `file:line:col: ` prefixes (those lines are
/// in the parameterised text, which the user never sees).
fn strip_location(message: &str) -> String {
    one_line(
        &message
            .lines()
            .map(|line| {
                let mut rest = line;
                // `file:line:col: field: message` -> `field: message`
                let parts: Vec<&str> = line.splitn(4, ':').collect();
                if parts.len() == 4
                    && parts[1].trim().parse::<usize>().is_ok()
                    && parts[2].trim().parse::<usize>().is_ok()
                {
                    rest = parts[3].trim_start();
                }
                rest.to_owned()
            })
            .collect::<Vec<_>>()
            .join("\n"),
    )
}
