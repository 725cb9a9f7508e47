//! The tuning table (after the report's Tables 6.1 and 6.3) and the front's CSV.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Result;
use swarmsim_optimise::Solution;

use super::problem::{Outcome, PARAMETERS};
use super::{TuneReport, mean_objectives};
use crate::config::{TuneConfig, TuneMethod};

/// Parameters, then per scenario: distance, danger index, clearance, fitness, goals, collisions.
pub fn table(report: &TuneReport, args: &TuneConfig) -> String {
    let mut out = String::new();
    let method = match args.method {
        TuneMethod::Pso => "PSO (fitness f1 + f2)",
        TuneMethod::Mopso => "MOPSO (Pareto search on f1, f2; the row is the front's lowest f1 + f2)",
    };
    let _ = writeln!(
        out,
        "Tuned with {method}: {} particles x {} iterations = {} runs in {:.1} s ({:.1} runs/s on {} thread{})",
        args.particles,
        args.iterations,
        report.evaluations,
        report.seconds,
        report.evaluations_per_second(),
        args.threads,
        if args.threads == 1 { "" } else { "s" }
    );
    let _ = writeln!(out);
    let mut header = format!("{:<8}", "");
    for (name, _, _) in PARAMETERS {
        let _ = write!(header, " {name:>6}");
    }
    let _ = writeln!(
        out,
        "{header}  {:<20} {:>9} {:>8} {:>7} {:>9} {:>8} {:>6}",
        "scenario", "dist (m)", "f1", "danger", "Dn (m)", "f1+f2", "goals"
    );
    for (label, x, outcomes) in [
        ("default", &report.defaults, &report.default_outcomes),
        ("tuned", &report.best, &report.best_outcomes),
    ] {
        for (i, o) in outcomes.iter().enumerate() {
            let mut line = format!("{:<8}", if i == 0 { label } else { "" });
            for v in x {
                if i == 0 {
                    let _ = write!(line, " {v:>6.3}");
                } else {
                    let _ = write!(line, " {:>6}", "");
                }
            }
            let _ = writeln!(out, "{line}  {}", outcome_columns(o));
        }
        if outcomes.len() > 1 {
            let (f1, f2) = mean_objectives(outcomes);
            let _ = writeln!(
                out,
                "{:<8}{:>35}  {:<20} {:>9} {:>8.3} {:>7.3} {:>9} {:>8.3}",
                "",
                "",
                "mean",
                "",
                f1,
                f2,
                "",
                f1 + f2
            );
        }
    }
    let _ = writeln!(
        out,
        "\nf1 = path length + (straight line + 2 x distance left) if the goal is missed + straight line per collision;\n\
         danger = 1 / Dn, Dn the smallest body-to-obstacle clearance over the run; {} non-dominated points on the front.",
        report.front.len()
    );
    for f in &report.files {
        let _ = writeln!(out, "wrote {}", f.display());
    }
    out
}

fn outcome_columns(o: &Outcome) -> String {
    format!(
        "{:<20} {:>9.3} {:>8.3} {:>7.3} {:>9.4} {:>8.3} {:>3}/{:<2}{}",
        o.scenario,
        o.path_length,
        o.f1,
        o.f2,
        o.min_clearance,
        o.f1 + o.f2,
        o.reached,
        o.robots,
        if o.collisions > 0 {
            format!(" {} collisions", o.collisions)
        } else {
            String::new()
        }
    )
}

/// One row per front member: the parameters, then f1 and f2.
pub fn write_front_csv(path: &Path, front: &[Solution]) -> Result<()> {
    let mut text = String::new();
    for (name, _, _) in PARAMETERS {
        text += name;
        text += ",";
    }
    text += "f1_path,f2_danger\n";
    for s in front {
        let cells: Vec<String> = s.x.iter().chain(&s.f).map(|v| format!("{v}")).collect();
        text += &cells.join(",");
        text += "\n";
    }
    std::fs::write(path, text).map_err(|e| crate::error::RunError::output(path, e))
}

/// Draws the front's (f1, f2) points as a PNG (nothing when the front is empty).
pub fn draw_front(path: &Path, front: &[Solution], stem: &str) -> Result<()> {
    if front.is_empty() {
        return Ok(());
    }
    let points: Vec<(f64, f64)> = front.iter().map(|s| (s.f[0], s.f[1])).collect();
    let labels = swarmsim_plot::Labels {
        title: format!("{stem}: the non-dominated (f1, f2)"),
        x: "f1: mean penalised path length, m".into(),
        y: "f2: danger index, 1 / min clearance".into(),
    };
    Ok(swarmsim_plot::front(path, &labels, &points)?)
}
