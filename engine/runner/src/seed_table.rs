//! `swarmsim run <seed case> --compare-seed-table`: our figures beside the
//! report's Table 6.1 (report 000, chapter 6).

use swarmsim_core::sim::RobotSummary;

/// One row of Table 6.1: iterations, distance by F2, optimum by PSO, straight line.
struct ReportRow {
    case: &'static str,
    iterations: u32,
    f2_distance: f64,
    pso_distance: f64,
    straight_line: f64,
}

const TABLE_6_1: [ReportRow; 3] = [
    ReportRow {
        case: "seed_case_1",
        iterations: 5468,
        f2_distance: 10.93,
        pso_distance: 10.89,
        straight_line: 11.011,
    },
    ReportRow {
        case: "seed_case_2",
        iterations: 4173,
        f2_distance: 8.346,
        pso_distance: 7.708,
        straight_line: 7.810,
    },
    ReportRow {
        case: "seed_case_3",
        iterations: 4933,
        f2_distance: 9.866,
        pso_distance: 9.826,
        straight_line: 9.899,
    },
];

/// The tuned F2 parameters shipped for seed case `name`
/// (`scenarios/tuned/seed_cases.toml`), as scenario parameters.
pub fn tuned_parameters(name: &str) -> Option<Vec<(String, toml::Value)>> {
    let text = std::fs::read_to_string(crate::catalogue::shipped_dir().join("tuned/seed_cases.toml")).ok()?;
    let table: toml::Table = text.parse().ok()?;
    let params = table.get(name)?.as_table()?;
    Some(
        params
            .iter()
            .map(|(k, v)| (format!("defaults.behaviour.{k}"), v.clone()))
            .collect(),
    )
}

/// The comparison for scenario `name`, or `None` when Table 6.1 has no row for it.
/// `tuned` is this engine's path length with the shipped tuned parameters, m.
pub fn compare(name: &str, rows: &[RobotSummary], goal_tolerance: f64, tuned: Option<f64>) -> Option<String> {
    let report = TABLE_6_1.iter().find(|r| r.case == name)?;
    let ours = rows.first()?;
    let m = &ours.measures;
    let mut out = String::new();
    out += &format!("Table 6.1 of report 000 beside this run ({name}):\n");
    out += &format!("  {:<34} {:>10} {:>10}\n", "", "report", "swarmsim");
    out += &format!(
        "  {:<34} {:>10} {:>10}\n",
        "iterations / steps",
        report.iterations,
        m.steps_to_goal.map_or("-".into(), |s| s.to_string())
    );
    out += &format!(
        "  {:<34} {:>10.3} {:>10.3}\n",
        "distance by F2 (m)", report.f2_distance, m.path_length
    );
    // The report's PSO minimised distance; ours minimises distance plus danger
    // (scenarios/tuned/seed_cases.toml says how its parameters were found).
    let tuned = tuned.map_or_else(|| "-".to_owned(), |d| format!("{d:.3}"));
    out += &format!(
        "  {:<34} {:>10.3} {:>10}\n",
        "distance with PSO-tuned F2 (m)", report.pso_distance, tuned
    );
    out += &format!(
        "  {:<34} {:>10.3} {:>10.3}\n",
        "straight-line distance (m)", report.straight_line, m.straight_line
    );
    out += &format!(
        "\nWhy the report's distances can be shorter than the straight line: it computed distance as\n\
         iterations x dt x speed and stopped short of the goal (at (9.35, 8.86) in case 1, 0.21 m away).\n\
         swarmsim reports the true path length, the sum of every step's displacement, and a robot counts\n\
         as arrived within {goal_tolerance} m of the goal, so a straight drive measures straight line - {goal_tolerance} m.\n"
    );
    Some(out)
}
