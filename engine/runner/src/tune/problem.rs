//! The tuning problem: F2's (k, P, Q, c, rho0) scored by running whole
//! headless simulations (no recording) of one or more scenarios.

use crate::error::Result;
use swarmsim_behaviours::f2::F2;
use swarmsim_core::EngineError;
use swarmsim_core::error::{Issue, ScenarioIssues};
use swarmsim_core::measures::RobotMeasures;
use swarmsim_core::scenario::{FieldPath, Scenario, line_col, locate};
use swarmsim_core::sim::{Engine, SimOptions, Simulation};
use swarmsim_optimise::{Bounds, Problem};

/// The tuned parameters, in decision-vector order, with their search ranges.
pub const PARAMETERS: [(&str, f64, f64); 5] = [
    ("k", 0.5, 4.0),
    ("p", 0.5, 20.0),
    ("q", 0.5, 10.0),
    ("c", 1.05, 4.0),
    ("rho0", 0.05, 0.8),
];

/// Clearances below this count as this (a touching run has danger 1000, not infinity).
const MIN_CLEARANCE: f64 = 1e-3;

/// What to minimise.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objectives {
    /// The report's fitness f1 + f2 first, then f1 and f2 for the record.
    Scalar,
    /// (f1, f2) for a Pareto search.
    Pareto,
}

/// One scenario's outcome under one parameter set.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The scenario's name.
    pub scenario: String,
    /// Mean true path length of the robots with goals, m.
    pub path_length: f64,
    /// f1: the mean path length with penalties for missed goals and collisions.
    pub f1: f64,
    /// f2: the danger index 1 / Dn, Dn the smallest body-to-obstacle clearance of any robot.
    pub f2: f64,
    /// Dn: the smallest body-to-obstacle clearance of any robot, m.
    pub min_clearance: f64,
    /// How many of the robots with goals reached them.
    pub reached: usize,
    /// Number of robots with goals.
    pub robots: usize,
    /// Collisions of all robots together.
    pub collisions: u32,
    /// Steps the run took.
    pub steps: u64,
}

/// f1 for one robot: its path, plus its straight line and twice the distance
/// left when it missed the goal, plus its straight line per collision.
fn penalised_path(m: &RobotMeasures) -> f64 {
    let mut f = m.path_length;
    if !m.reached {
        f += m.straight_line + 2.0 * m.distance_to_goal;
    }
    f + m.straight_line * f64::from(m.collisions)
}

/// Tuning F2's (k, P, Q, c, rho0) as an optimisation [`Problem`] over whole runs of the scenarios.
pub struct F2Tuning {
    engine: Engine,
    scenarios: Vec<Scenario>,
    bounds: Bounds,
    objectives: Objectives,
}

impl F2Tuning {
    /// Checks that every scenario has a robot running `f2`.
    pub fn new(engine: Engine, scenarios: Vec<Scenario>, objectives: Objectives) -> Result<Self> {
        for scenario in &scenarios {
            if !scenario.robots.iter().any(|r| r.behaviour == "f2") {
                let text = &scenario.source.text;
                let (line, column) = line_col(text, locate(text, &FieldPath::root().key("robots")));
                return Err(crate::RunError::from(EngineError::Scenario(ScenarioIssues {
                    file: scenario.source.file.clone(),
                    issues: vec![Issue {
                        field: "robots".into(),
                        line,
                        column,
                        message: "tuning needs at least one robot with behaviour `f2`".into(),
                    }],
                })));
            }
        }
        let bounds = Bounds::new(
            PARAMETERS.iter().map(|p| p.1).collect(),
            PARAMETERS.iter().map(|p| p.2).collect(),
        )?;
        Ok(Self {
            engine,
            scenarios,
            bounds,
            objectives,
        })
    }

    /// Whether the search is scalar (PSO) or Pareto (MOPSO).
    pub fn objectives_kind(&self) -> Objectives {
        self.objectives
    }

    /// The scenarios every evaluation runs.
    pub fn scenarios(&self) -> &[Scenario] {
        &self.scenarios
    }

    /// The engine the runs are built with.
    pub fn engine(&self) -> &Engine {
        &self.engine
    }

    /// The first scenario's F2 parameters as a decision vector (the defaults to beat).
    pub fn defaults(&self) -> Vec<f64> {
        let params = self
            .scenarios
            .iter()
            .flat_map(|s| &s.robots)
            .find(|r| r.behaviour == "f2")
            .and_then(|r| toml::Value::Table(r.behaviour_params.clone()).try_into::<F2>().ok())
            .unwrap_or_default();
        vec![params.k, params.p, params.q, params.c, params.rho0]
    }

    /// Runs every scenario with the parameters `x` and reports each outcome.
    pub fn outcomes(&self, x: &[f64]) -> Result<Vec<Outcome>> {
        self.scenarios.iter().map(|s| self.outcome(s, x)).collect()
    }

    fn outcome(&self, scenario: &Scenario, x: &[f64]) -> Result<Outcome> {
        let tuned = with_parameters(scenario, x);
        let mut sim = Simulation::new(&self.engine, &tuned, SimOptions::default())?;
        while !sim.is_finished() {
            sim.step();
        }
        let rows = sim.summaries();
        let with_goal: Vec<&RobotMeasures> = tuned
            .robots
            .iter()
            .zip(&rows)
            .filter(|(r, _)| r.goal.is_some())
            .map(|(_, row)| &row.measures)
            .collect();
        let count = with_goal.len().max(1) as f64;
        let min_clearance = rows
            .iter()
            .map(|r| r.measures.min_clearance)
            .fold(f64::INFINITY, f64::min);
        Ok(Outcome {
            scenario: scenario.name.clone(),
            path_length: with_goal.iter().map(|m| m.path_length).sum::<f64>() / count,
            f1: with_goal.iter().map(|m| penalised_path(m)).sum::<f64>() / count,
            f2: 1.0 / min_clearance.max(MIN_CLEARANCE),
            min_clearance,
            reached: with_goal.iter().filter(|m| m.reached).count(),
            robots: with_goal.len(),
            collisions: rows.iter().map(|r| r.measures.collisions).sum(),
            steps: sim.step_count(),
        })
    }
}

/// `scenario` with every F2 robot's (k, P, Q, c, rho0) set to `x`.
pub fn with_parameters(scenario: &Scenario, x: &[f64]) -> Scenario {
    let mut tuned = scenario.clone();
    for robot in tuned.robots.iter_mut().filter(|r| r.behaviour == "f2") {
        for ((name, _, _), value) in PARAMETERS.iter().zip(x) {
            robot
                .behaviour_params
                .insert((*name).to_owned(), toml::Value::Float(*value));
        }
    }
    tuned
}

/// f1 and f2 averaged over scenarios.
pub fn mean_objectives(outcomes: &[Outcome]) -> (f64, f64) {
    let n = outcomes.len().max(1) as f64;
    (
        outcomes.iter().map(|o| o.f1).sum::<f64>() / n,
        outcomes.iter().map(|o| o.f2).sum::<f64>() / n,
    )
}

impl Problem for F2Tuning {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    fn objectives(&self) -> usize {
        match self.objectives {
            Objectives::Scalar => 3,
            Objectives::Pareto => 2,
        }
    }

    fn evaluate(&self, x: &[f64]) -> Vec<f64> {
        let Ok(outcomes) = self.outcomes(x) else {
            // A parameter set the behaviour rejects is simply the worst.
            return vec![f64::INFINITY; self.objectives()];
        };
        let (f1, f2) = mean_objectives(&outcomes);
        match self.objectives {
            Objectives::Scalar => vec![f1 + f2, f1, f2],
            Objectives::Pareto => vec![f1, f2],
        }
    }
}
