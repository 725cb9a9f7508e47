//! A run's measures: aggregates of the per-robot measures over the swarm,
//! and the swarm metrics the behaviours set, at the run's end.

use serde::{Deserialize, Serialize};
use swarmsim_core::sim::RobotSummary;
use swarmsim_core::swarm_metrics::SwarmMetrics;

/// The per-run aggregates a plan can keep, in table order.
pub const MEASURES: &[&str] = &[
    "robots",
    "sim_time",
    "mean_path_ratio",
    "max_path_ratio",
    "min_clearance",
    "mean_danger",
    "max_danger",
    "collisions",
    "goals_reached",
    "time_to_all_reached",
];

/// One measure's value (`None`: undefined for this run, such as the time
/// to all reached when some robot never reached its goal).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measure {
    /// The measure's name: one of [`MEASURES`] or `metric.NAME`.
    pub name: String,
    /// Its value.
    pub value: Option<f64>,
}

/// The measures `wanted` names, from the run's robots and swarm metrics.
pub fn collect(wanted: &[String], robots: &[RobotSummary], metrics: &SwarmMetrics, sim_time: f64) -> Vec<Measure> {
    let mut out = Vec::new();
    for name in wanted {
        if name == "metric.*" {
            for (metric, value) in &metrics.0 {
                let name = format!("metric.{metric}");
                if !wanted.contains(&name) {
                    out.push(Measure {
                        name,
                        value: finite(*value),
                    });
                }
            }
        } else if let Some(metric) = name.strip_prefix("metric.") {
            out.push(Measure {
                name: name.clone(),
                value: metrics.get(metric).and_then(finite),
            });
        } else {
            out.push(Measure {
                name: name.clone(),
                value: aggregate(name, robots, sim_time),
            });
        }
    }
    out
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Robots that have a goal: path ratio and arrival only mean something for them.
fn with_goals(robots: &[RobotSummary]) -> impl Iterator<Item = &RobotSummary> {
    robots.iter().filter(|r| r.measures.straight_line > 0.0)
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .filter(|v| v.is_finite())
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

fn max(values: impl Iterator<Item = f64>) -> Option<f64> {
    values.filter(|v| v.is_finite()).reduce(f64::max)
}

fn aggregate(name: &str, robots: &[RobotSummary], sim_time: f64) -> Option<f64> {
    let ratios = || with_goals(robots).map(|r| r.measures.path_ratio());
    let dangers = || robots.iter().map(|r| r.measures.danger_index());
    match name {
        "robots" => Some(robots.len() as f64),
        "sim_time" => Some(sim_time),
        "mean_path_ratio" => mean(ratios()),
        "max_path_ratio" => max(ratios()),
        "min_clearance" => robots
            .iter()
            .map(|r| r.measures.min_clearance)
            .filter(|v| v.is_finite())
            .reduce(f64::min),
        "mean_danger" => mean(dangers()),
        "max_danger" => max(dangers()),
        "collisions" => Some(robots.iter().map(|r| f64::from(r.measures.collisions)).sum()),
        "goals_reached" => Some(robots.iter().filter(|r| r.measures.reached).count() as f64),
        "time_to_all_reached" => {
            let goals: Vec<&RobotSummary> = with_goals(robots).collect();
            if goals.is_empty() {
                return None;
            }
            goals
                .iter()
                .map(|r| r.time_to_goal)
                .try_fold(0.0_f64, |latest, t| t.map(|t| latest.max(t)))
        }
        _ => None,
    }
}
