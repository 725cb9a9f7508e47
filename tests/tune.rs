//! `swarmsim tune` on the seed cases: it beats the defaults safely, repeats
//! on any thread count, writes its files, and refuses scenarios it cannot tune.

use std::path::PathBuf;

use swarmsim::cli::{Cli, Command};
use swarmsim_runner::config::TuneConfig;
use swarmsim_runner::tune::{TuneReport, tune};

fn args(line: &str) -> TuneConfig {
    let words = ["swarmsim", "tune"].into_iter().chain(line.split_whitespace());
    match <Cli as clap::Parser>::parse_from(words).command {
        Some(Command::Tune(args)) => args.config(),
        other => panic!("not a tune command: {other:?}"),
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("swarmsim-tune-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The Amigo's circumradius (its bounding circle, ~0.18 m).
fn amigo_radius() -> f64 {
    let engine = swarmsim_runner::engine();
    let path = swarmsim_runner::catalogue::resolve("seed_case_1").unwrap();
    let scenario = engine.load(&path, Default::default()).unwrap();
    scenario.robots[0].footprint.circumradius()
}

#[test]
fn pso_on_seed_case_1_beats_the_defaults_without_cutting_clearance_below_the_radius() {
    let report: TuneReport = tune(&args(
        "seed_case_1 --particles 12 --iterations 10 --threads 2 --no-files -q",
    ))
    .unwrap();
    let (default, tuned) = (&report.default_outcomes[0], &report.best_outcomes[0]);
    assert!(
        tuned.f1 + tuned.f2 < default.f1 + default.f2,
        "fitness {} !< default {}",
        tuned.f1 + tuned.f2,
        default.f1 + default.f2
    );
    assert!(
        tuned.min_clearance >= amigo_radius(),
        "clearance {}",
        tuned.min_clearance
    );
    assert_eq!((tuned.reached, tuned.collisions), (1, 0));
}

#[test]
fn mopso_front_on_seed_case_1_holds_a_run_no_longer_than_the_default_and_safer() {
    // The default already drives the straight line (less the goal tolerance), so
    // f1 cannot fall below it; the front must reach it with a larger clearance.
    let report = tune(&args(
        "seed_case_1 --method mopso --particles 12 --iterations 10 --threads 2 --no-files -q",
    ))
    .unwrap();
    let default = &report.default_outcomes[0];
    let shortest = &report.front[0];
    assert!(
        shortest.f[0] <= default.f1 + 1e-9,
        "front's shortest {} vs default {}",
        shortest.f[0],
        default.f1
    );
    let safest = report.front.last().unwrap();
    assert!(
        safest.f[1] < default.f2,
        "front's safest danger {} vs default {}",
        safest.f[1],
        default.f2
    );
    assert!(1.0 / safest.f[1] >= amigo_radius());
    assert!(
        report
            .front
            .windows(2)
            .all(|w| w[0].f[0] <= w[1].f[0] && w[0].f[1] > w[1].f[1])
    );
}

#[test]
fn the_same_seed_gives_the_same_front_on_1_and_2_threads() {
    let one = tune(&args(
        "seed_case_4 --method mopso --particles 8 --iterations 4 --threads 1 --no-files -q",
    ))
    .unwrap();
    let two = tune(&args(
        "seed_case_4 --method mopso --particles 8 --iterations 4 --threads 2 --no-files -q",
    ))
    .unwrap();
    assert_eq!(one.front, two.front);
    assert_eq!(one.best, two.best);
    let other_seed = tune(&args(
        "seed_case_4 --method mopso --particles 8 --iterations 4 --seed 2 --no-files -q",
    ))
    .unwrap();
    assert_ne!(one.front, other_seed.front, "the seed must matter");
}

#[test]
fn tuning_two_scenarios_averages_them_and_writes_the_front_rrd_and_best_runs() {
    let out = scratch("files");
    let line = format!(
        "seed_case_1 seed_case_3 --particles 6 --iterations 3 --record-front 2 --out {} -q",
        out.display()
    );
    let report = tune(&args(&line)).unwrap();
    assert_eq!(report.best_outcomes.len(), 2);
    let csv = std::fs::read_to_string(out.join("tune_seed_case_1+seed_case_3_pso_front.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("k,p,q,c,rho0,f1_path,f2_danger"));
    assert_eq!(lines.count(), report.front.len());
    for name in [
        "tune_seed_case_1+seed_case_3_pso.rrd",
        "seed_case_1_tuned_seed1.mcap",
        "seed_case_3_tuned_seed1.rrd",
        "seed_case_1_front0_seed1.mcap",
        "seed_case_3_front1_seed1.mcap",
    ] {
        let size = std::fs::metadata(out.join(name)).map(|m| m.len()).unwrap_or(0);
        assert!(size > 0, "{name} missing or empty");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_scenario_without_f2_robots_is_refused_with_its_file_and_line() {
    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("no_f2.toml");
    std::fs::write(
        &file,
        "dt = 0.05\nmax_steps = 10\n\n[arena]\nmin = [0.0, 0.0]\nmax = [5.0, 5.0]\n\n[[robots]]\nname = \"a\"\npreset = \"disc\"\nstart = [1.0, 1.0]\ngoal = [4.0, 4.0]\nbehaviour = { type = \"go_to_goal\" }\n",
    )
    .unwrap();
    let err = tune(&args(&format!("{} --no-files -q", file.display()))).unwrap_err();
    let message = err.to_string();
    assert!(err.is_bad_input());
    assert!(
        message.contains("no_f2.toml:8:") && message.contains("robots"),
        "{message}"
    );
    let code = swarmsim::main_with(
        [
            "swarmsim",
            "tune",
            file.to_str().unwrap(),
            "--out",
            dir.join("out").to_str().unwrap(),
        ]
        .map(Into::into),
    );
    assert_eq!(format!("{code:?}"), format!("{:?}", std::process::ExitCode::from(2)));
    assert!(!dir.join("out").exists(), "no output folder for bad input");
    let _ = std::fs::remove_dir_all(&dir);
}
