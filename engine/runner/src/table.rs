//! The per-robot summary table printed at the end of a run.

use std::fmt::Write;

use swarmsim_core::sim::RobotSummary;

fn num(x: f64, decimals: usize) -> String {
    if x.is_finite() {
        format!("{x:.decimals$}")
    } else {
        "-".to_owned()
    }
}

/// Renders the summary as an aligned text table.
pub fn render(rows: &[RobotSummary]) -> String {
    let header = [
        "id",
        "name",
        "reached",
        "steps",
        "time s",
        "path m",
        "straight m",
        "ratio",
        "min clear m",
        "danger",
        "collisions",
    ];
    let body: Vec<[String; 11]> = rows
        .iter()
        .map(|r| {
            let m = &r.measures;
            [
                r.id.0.to_string(),
                r.name.clone(),
                if m.reached {
                    "yes".into()
                } else if r.halted {
                    "halted".into()
                } else {
                    "no".into()
                },
                m.steps_to_goal.map_or("-".into(), |s| s.to_string()),
                r.time_to_goal.map_or("-".into(), |t| num(t, 2)),
                num(m.path_length, 3),
                num(m.straight_line, 3),
                num(m.path_ratio(), 3),
                num(m.min_clearance, 3),
                if m.min_clearance == 0.0 {
                    "inf".into()
                } else {
                    num(m.danger_index(), 3)
                },
                m.collisions.to_string(),
            ]
        })
        .collect();
    let mut widths: Vec<usize> = header.iter().map(|h| h.len()).collect();
    for row in &body {
        for (w, cell) in widths.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let mut out = String::new();
    let mut line = |cells: &mut dyn Iterator<Item = &str>| {
        let parts: Vec<String> = cells.zip(&widths).map(|(c, w)| format!("{c:>w$}")).collect();
        let _ = writeln!(out, "{}", parts.join("  ").trim_end());
    };
    line(&mut header.iter().copied());
    for row in &body {
        line(&mut row.iter().map(String::as_str));
    }
    out
}
