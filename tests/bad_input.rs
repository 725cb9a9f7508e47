//! Every validation rule gives a located message, and the CLI exits 2 without
//! a panic or any output file.

mod common;

use swarmsim_core::EngineError;
use swarmsim_core::scenario::Overrides;

const BASE: &str = r#"dt = 0.05
max_steps = 100

[arena]
min = [0.0, 0.0]
max = [10.0, 10.0]

[defaults]
behaviour = { type = "go_to_goal" }

[[robots]]
name = "a"
preset = "disc"
start = [1.0, 1.0]
goal = [9.0, 9.0]

[[obstacles]]
type = "disc"
centre = [5.0, 5.0]
radius = 0.5
"#;

/// Parses `text` expecting failure; returns (field, line, column, message) of the first issue.
fn first_issue(text: &str) -> (String, usize, usize, String) {
    match common::engine().parse(text, "bad.toml", Overrides::default()) {
        Ok(_) => panic!("scenario should be rejected:\n{text}"),
        Err(EngineError::Scenario(s)) => {
            let i = &s.issues[0];
            assert!(
                s.to_string()
                    .starts_with(&format!("bad.toml:{}:{}: ", i.line, i.column))
            );
            (i.field.clone(), i.line, i.column, i.message.clone())
        }
        Err(other) => panic!("unexpected error kind: {other}"),
    }
}

/// Where `key = value` is written on `line` of `text`, found by reading the
/// line itself (not through the locator): the 1-based columns of the key and
/// of the value's first character.
fn key_and_value_columns(text: &str, line: usize, key: &str) -> Option<(usize, usize)> {
    let row = text.lines().nth(line - 1)?;
    let at = row.match_indices(key).map(|(i, _)| i).find(|&i| {
        let before = row[..i].chars().next_back();
        let after = row[i + key.len()..].trim_start();
        before.is_none_or(|c| !(c.is_alphanumeric() || c == '_')) && after.starts_with('=')
    })?;
    let rest = &row[at + key.len()..];
    let eq = rest.find('=')?;
    let value = eq + 1 + (rest[eq + 1..].len() - rest[eq + 1..].trim_start().len());
    Some((at + 1, at + key.len() + value + 1))
}

fn expect(text: &str, field: &str, line: usize, needle: &str) {
    let (f, l, column, m) = first_issue(text);
    assert_eq!(f, field, "field for: {m}");
    assert_eq!(l, line, "line for {f}: {m}");
    assert!(m.contains(needle), "message `{m}` should mention `{needle}`");
    // The column points at the field's key or at its value on that line.
    let key = field.rsplit('.').next().unwrap_or(field);
    let key = key.split('[').next().unwrap_or(key);
    if let Some((key_column, value_column)) = key_and_value_columns(text, line, key) {
        assert!(
            column == key_column || column == value_column,
            "{f} at column {column}: line {line} has its key at column {key_column} and its value at {value_column}"
        );
    }
}

#[test]
fn the_base_scenario_is_valid() {
    common::parse(BASE);
}

#[test]
fn syntax_error_names_line() {
    expect(
        &BASE.replace("max_steps = 100", "max_steps = = 100"),
        "max_steps",
        2,
        "",
    );
}

#[test]
fn unknown_field_is_rejected() {
    expect(
        &BASE.replace("name = \"a\"", "name = \"a\"\nspeed = 3"),
        "speed",
        13,
        "unknown field `speed`",
    );
}

#[test]
fn wrong_type_is_rejected() {
    expect(
        &BASE.replace("max_steps = 100", "max_steps = \"many\""),
        "max_steps",
        2,
        "invalid type",
    );
}

#[test]
fn non_positive_or_nan_dt() {
    expect(&BASE.replace("dt = 0.05", "dt = 0.0"), "dt", 1, "above 0");
    expect(&BASE.replace("dt = 0.05", "dt = -0.1"), "dt", 1, "above 0");
    expect(&BASE.replace("dt = 0.05", "dt = nan"), "dt", 1, "above 0");
}

#[test]
fn zero_max_steps() {
    expect(
        &BASE.replace("max_steps = 100", "max_steps = 0"),
        "max_steps",
        2,
        "at least 1",
    );
}

#[test]
fn inverted_arena() {
    expect(
        &BASE.replace("max = [10.0, 10.0]", "max = [-1.0, 10.0]"),
        "arena.max",
        6,
        "above and right",
    );
}

#[test]
fn negative_or_nan_sizes() {
    expect(
        &BASE.replace("radius = 0.5", "radius = -0.5"),
        "obstacles[0].radius",
        20,
        "above 0",
    );
    expect(
        &BASE.replace("preset = \"disc\"", "preset = \"disc\"\nradius = nan"),
        "robots[0].radius",
        14,
        "above 0",
    );
    expect(
        &BASE.replace("preset = \"disc\"", "preset = \"disc\"\nv_max = 0"),
        "robots[0].v_max",
        14,
        "above 0",
    );
    expect(
        &BASE.replace("preset = \"disc\"", "preset = \"disc\"\npriority = -1"),
        "robots[0].priority",
        14,
        "above 0",
    );
    expect(
        &BASE.replace("preset = \"disc\"", "preset = \"disc\"\ngoal_tolerance = 0"),
        "robots[0].goal_tolerance",
        14,
        "above 0",
    );
}

#[test]
fn nan_coordinates() {
    expect(
        &BASE.replace("start = [1.0, 1.0]", "start = [nan, 1.0]"),
        "robots[0].start",
        14,
        "finite",
    );
    expect(
        &BASE.replace("centre = [5.0, 5.0]", "centre = [inf, 5.0]"),
        "obstacles[0].centre",
        19,
        "finite",
    );
}

#[test]
fn unknown_preset() {
    expect(
        &BASE.replace("preset = \"disc\"", "preset = \"roomba\""),
        "preset",
        13,
        "unknown variant `roomba`",
    );
}

#[test]
fn radius_on_a_fixed_body_preset() {
    expect(
        &BASE.replace("preset = \"disc\"", "preset = \"p3dx\"\nradius = 0.3"),
        "robots[0].radius",
        14,
        "disc preset only",
    );
}

#[test]
fn unknown_behaviour_and_bad_parameters() {
    expect(
        &BASE.replace("type = \"go_to_goal\"", "type = \"teleport\""),
        "defaults.behaviour.type",
        9,
        "unknown behaviour `teleport`",
    );
    expect(
        &BASE.replace("type = \"go_to_goal\"", "type = \"go_to_goal\", k_vv = 1"),
        "defaults.behaviour.k_vv",
        9,
        "unknown field",
    );
    expect(
        &BASE.replace("type = \"go_to_goal\"", "type = \"go_to_goal\", k_v = -1"),
        "defaults.behaviour.k_v",
        9,
        "above 0",
    );
    expect(
        &BASE.replace("behaviour = { type = \"go_to_goal\" }", "behaviour = { k_v = 1 }"),
        "defaults.behaviour",
        9,
        "needs `type",
    );
    expect(
        &BASE.replace("behaviour = { type = \"go_to_goal\" }", ""),
        "robots[0].behaviour",
        11,
        "no behaviour",
    );
}

#[test]
fn start_or_goal_inside_an_obstacle() {
    expect(
        &BASE.replace("start = [1.0, 1.0]", "start = [5.2, 5.0]"),
        "robots[0].start",
        14,
        "inside or touching obstacle 0",
    );
    expect(
        &BASE.replace("goal = [9.0, 9.0]", "goal = [5.0, 5.3]"),
        "robots[0].goal",
        15,
        "inside obstacle 0",
    );
}

#[test]
fn start_or_goal_outside_the_arena() {
    expect(
        &BASE.replace("start = [1.0, 1.0]", "start = [11.0, 1.0]"),
        "robots[0].start",
        14,
        "outside the arena",
    );
    expect(
        &BASE.replace("start = [1.0, 1.0]", "start = [0.1, 1.0]"),
        "robots[0].start",
        14,
        "arena wall",
    );
    expect(
        &BASE.replace("goal = [9.0, 9.0]", "goal = [9.0, 19.0]"),
        "robots[0].goal",
        15,
        "outside the arena",
    );
}

#[test]
fn missing_start() {
    expect(
        &BASE.replace("start = [1.0, 1.0]\n", ""),
        "robots[0]",
        11,
        "needs a `start",
    );
}

#[test]
fn overlapping_robots_at_start() {
    let two = format!("{BASE}\n[[robots]]\nname = \"b\"\nstart = [1.3, 1.0]\n");
    expect(&two, "robots[1].start", 24, "overlaps robot `a`");
}

#[test]
fn duplicate_names() {
    let two = format!("{BASE}\n[[robots]]\nname = \"a\"\nstart = [3.0, 1.0]\n");
    expect(&two, "robots[1].name", 23, "already used");
}

#[test]
fn bad_obstacle_shapes() {
    let poly = BASE.replace(
        "type = \"disc\"\ncentre = [5.0, 5.0]\nradius = 0.5",
        "type = \"polygon\"\npoints = [[1, 1], [2, 2]]",
    );
    expect(&poly, "obstacles[0].points", 19, "at least 3 corners");
    let wall = BASE.replace(
        "type = \"disc\"\ncentre = [5.0, 5.0]\nradius = 0.5",
        "type = \"wall\"\nfrom = [1, 1]\nto = [1, 1]",
    );
    expect(&wall, "obstacles[0].to", 20, "two different end points");
    let unknown = BASE.replace("type = \"disc\"", "type = \"blob\"");
    let (_, line, _, message) = first_issue(&unknown);
    assert!(message.contains("unknown variant `blob`"), "{message}");
    assert!((17..=20).contains(&line));
}

#[test]
fn bad_groups() {
    let group = |layout: &str, count: u32| {
        format!("{BASE}\n[[robot_groups]]\ncount = {count}\nlayout = {layout}\ngoals = {{ type = \"antipodal\" }}\n")
    };
    expect(
        &group("{ type = \"circle\", centre = [5, 5], radius = 3 }", 0),
        "robot_groups[0].count",
        23,
        "at least 1",
    );
    expect(
        &group("{ type = \"grid\", origin = [1, 3], columns = 2, spacing = [1, 1] }", 2),
        "robot_groups[0].goals",
        25,
        "circle layout",
    );
    expect(
        &group("{ type = \"circle\", centre = [5, 5], radius = -3 }", 3),
        "robot_groups[0].layout.radius",
        24,
        "above 0",
    );
    expect(
        &group("{ type = \"circle\", centre = [5, 5], radius = 3 }", 400),
        "robot_groups[0].layout",
        24,
        "overlaps",
    );
    let crowded = format!(
        "{BASE}\n[[robot_groups]]\ncount = 5000\nlayout = {{ type = \"random\", min = [1, 1], max = [3, 3] }}\n"
    );
    expect(&crowded, "robot_groups[0].count", 23, "do not fit");
}

#[test]
fn every_issue_is_reported_not_just_the_first() {
    let text = BASE
        .replace("dt = 0.05", "dt = -1")
        .replace("radius = 0.5", "radius = 0");
    let Err(EngineError::Scenario(s)) = common::engine().parse(&text, "bad.toml", Overrides::default()) else {
        panic!("should fail")
    };
    let fields: Vec<&str> = s.issues.iter().map(|i| i.field.as_str()).collect();
    assert_eq!(fields, ["dt", "obstacles[0].radius"]);
}

mod cli {
    use std::process::Command;

    fn swarmsim(args: &[&str], dir: &std::path::Path) -> std::process::Output {
        Command::new(env!("CARGO_BIN_EXE_swarmsim"))
            .args(args)
            .current_dir(dir)
            .output()
            .expect("binary runs")
    }

    fn temp_dir(name: &str) -> crate::common::Scratch {
        crate::common::temp_dir("bad-input", name)
    }

    #[test]
    fn bad_files_and_flags_exit_2_with_a_message_and_write_nothing() {
        let dir = temp_dir("cli");
        std::fs::write(dir.join("broken.toml"), super::BASE.replace("dt = 0.05", "dt = 0")).unwrap();
        std::fs::write(dir.join("binary.toml"), [0xff, 0xfe, 0x00, 0x81]).unwrap();
        let cases: &[(&[&str], &str)] = &[
            (&["run", "broken.toml", "--out", "out"], "broken.toml:1:1: dt:"),
            (&["validate", "broken.toml"], "broken.toml:1:1: dt:"),
            (&["run", "missing.toml", "--out", "out"], "missing.toml: cannot read"),
            (&["run", "binary.toml", "--out", "out"], "not UTF-8"),
            (&["run", "--steps", "0", "--out", "out"], "--steps"),
            (&["run", "--threads", "many", "--out", "out"], "--threads"),
            (&["run", "--frobnicate"], "--frobnicate"),
        ];
        for (args, needle) in cases {
            let out = swarmsim(args, &dir);
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
            assert!(
                stderr.contains(needle),
                "{args:?}: `{stderr}` should contain `{needle}`"
            );
            assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
        }
        // Each problem is printed once, then what the whole check found.
        let out = swarmsim(&["validate", "broken.toml", "binary.toml"], &dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.matches("broken.toml:1:1: dt:").count(), 1, "{stderr}");
        assert!(
            stderr.ends_with("error: 2 of 2 scenarios have problems (listed above)\n"),
            "{stderr}"
        );
        assert!(
            !dir.join("out").exists(),
            "a failed run must not create its output folder"
        );
    }
}

#[test]
fn horizon_name_and_size_limits() {
    expect(
        &BASE.replace("max_steps = 100", "max_steps = 100\nproximity_horizon = -1"),
        "proximity_horizon",
        3,
        "above 0",
    );
    expect(
        &BASE.replace("max_steps = 100", "max_steps = 100\nname = \"../escape\""),
        "name",
        3,
        "letters, digits",
    );
    expect(&BASE.replace("dt = 0.05", "dt = 1e6"), "dt", 1, "60 s at most");
    let huge_box = format!(
        "{BASE}\n[[robot_groups]]\ncount = 3\nlayout = {{ type = \"random\", min = [-1e308, 0], max = [1e308, 10] }}\n"
    );
    expect(&huge_box, "robot_groups[0].layout.max", 24, "too large");
    let many = format!(
        "{BASE}\n[[robot_groups]]\ncount = 4000000000\nlayout = {{ type = \"circle\", centre = [5, 5], radius = 3 }}\n"
    );
    expect(&many, "robot_groups[0].count", 23, "at most 1000000 robots");
    let discs = format!(
        "{BASE}\n[[obstacle_groups]]\ntype = \"random_discs\"\ncount = 4000000000\nradius = [0.2, 0.3]\nmin = [0, 0]\nmax = [10, 10]\n"
    );
    expect(&discs, "obstacle_groups[0].count", 24, "cannot fit");
}

#[test]
fn scenes_that_cannot_do_anything_are_refused() {
    // No robots at all: what half of a shipped file (cut by `head -c`) looks like.
    let robots_start = BASE.find("[[robots]]").unwrap();
    let obstacles_start = BASE.find("[[obstacles]]").unwrap();
    let no_robots = format!("{}{}", &BASE[..robots_start], &BASE[obstacles_start..]);
    expect(&no_robots, "robots", 1, "at least one robot");
    // The first half of a shipped scene, cut at a line, validates no more.
    let shipped = std::fs::read_to_string(swarmsim_runner::catalogue::resolve("circle_swap_20").unwrap()).unwrap();
    let cut = &shipped[..shipped[..shipped.len() / 2].rfind('\n').unwrap()];
    let (field, _, _, message) = first_issue(cut);
    assert!(
        field == "robots" || field == "robot_groups[0].count",
        "{field}: {message}"
    );
    // A step limit of 0, a group of 0 robots or obstacles, and an arena of no area.
    expect(
        &BASE.replace("max_steps = 100", "max_steps = 0"),
        "max_steps",
        2,
        "at least 1",
    );
    expect(
        &format!(
            "{BASE}\n[[robot_groups]]\ncount = 0\nlayout = {{ type = \"random\", min = [1.0, 1.0], max = [9.0, 9.0] }}\n\
             goals = {{ type = \"random\", min = [1.0, 1.0], max = [9.0, 9.0] }}\n"
        ),
        "robot_groups[0].count",
        23,
        "at least 1 robot",
    );
    expect(
        &format!(
            "{BASE}\n[[obstacle_groups]]\ntype = \"random_discs\"\ncount = 0\nradius = [0.1, 0.2]\nmin = [0.0, 0.0]\nmax = [10.0, 10.0]\n"
        ),
        "obstacle_groups[0].count",
        24,
        "at least 1 obstacle",
    );
    expect(
        &BASE.replace("max = [10.0, 10.0]", "max = [0.0, 10.0]"),
        "arena.max",
        6,
        "above and right",
    );
}

#[test]
fn goals_that_move_on_arrival() {
    let group = |goals: &str| {
        format!(
            "{BASE}\n[[robot_groups]]\ncount = 3\nlayout = {{ type = \"random\", min = [1, 1], max = [3, 3] }}\ngoals = {goals}\n"
        )
    };
    common::parse(&group(
        "{ type = \"random\", min = [6, 6], max = [9, 9], on_arrival = \"redraw\" }",
    ));
    expect(
        &group("{ type = \"random\", min = [6, 6], max = [9, 9], on_arrival = \"teleport\" }"),
        "goals",
        25,
        "unknown variant `teleport`, expected `stay` or `redraw`",
    );
    // Only random goals have a box to draw the next one from.
    expect(
        &group("{ type = \"offset\", by = [1, 0], on_arrival = \"redraw\" }"),
        "goals",
        25,
        "unknown field `on_arrival`",
    );
}
