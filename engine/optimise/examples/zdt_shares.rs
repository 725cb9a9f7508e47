//! MOPSO's hypervolume share on ZDT1-4 and ZDT6 at 25,000 evaluations (100
//! particles: the initial swarm and 249 iterations), 5 seeds, reference
//! (1.1, 1.1), as a share of the analytic front's hypervolume.
//!
//! `cargo run --release -p swarmsim-optimise --example zdt_shares [config ...]`
//! with configs `default` (SMPSO) and `coello_2004` (both when none is given).
//! `--fronts DIR` also writes each run's final front to
//! `DIR/<config>_zdt<n>_seed<s>.csv` (one `f1,f2` line per point) and each
//! run's wall seconds to `DIR/seconds.csv`.

#[path = "../tests/problems/mod.rs"]
#[allow(dead_code)]
mod problems;

use std::time::Instant;

use problems::Zdt;
use swarmsim_optimise::{Mopso, MopsoConfig, hypervolume_2d};

const REFERENCE: [f64; 2] = [1.1, 1.1];
const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];

fn config(name: &str) -> Option<MopsoConfig> {
    match name {
        "default" => Some(MopsoConfig::default()),
        "smpso" => Some(MopsoConfig::smpso()),
        "coello_2004" => Some(MopsoConfig::coello_2004()),
        _ => None,
    }
}

fn main() {
    let mut names: Vec<String> = Vec::new();
    let mut fronts: Option<std::path::PathBuf> = None;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--fronts" {
            let Some(dir) = args.next() else {
                eprintln!("--fronts needs a directory");
                std::process::exit(2);
            };
            fronts = Some(dir.into());
        } else {
            names.push(arg);
        }
    }
    if let Some(dir) = &fronts
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        eprintln!("cannot create {}: {e}", dir.display());
        std::process::exit(2);
    }
    let mut seconds = String::from("configuration,problem,seed,seconds\n");
    if names.is_empty() {
        names = vec!["default".into(), "smpso".into(), "coello_2004".into()];
    }
    println!("| configuration | problem | mean share | min | max | s per run |");
    println!("|---|---|---|---|---|---|");
    for name in &names {
        let Some(base) = config(name) else {
            eprintln!("unknown configuration {name}");
            std::process::exit(2);
        };
        for number in [1, 2, 3, 4, 6] {
            let zdt = Zdt::new(number).expect("a ZDT problem");
            let optimum = zdt.analytic_hypervolume(REFERENCE);
            let started = Instant::now();
            let runs: Vec<(f64, Vec<[f64; 2]>, f64)> = SEEDS
                .iter()
                .map(|&seed| {
                    let cfg = MopsoConfig {
                        particles: 100,
                        iterations: 249,
                        seed,
                        ..base.clone()
                    };
                    let run_started = Instant::now();
                    let result = Mopso::new(cfg).run(&zdt, None, |_| {});
                    let run_seconds = run_started.elapsed().as_secs_f64();
                    assert_eq!(result.evaluations, 25_000);
                    let points: Vec<[f64; 2]> = result.front.iter().map(|s| [s.f[0], s.f[1]]).collect();
                    (hypervolume_2d(&points, REFERENCE) / optimum, points, run_seconds)
                })
                .collect();
            let per_run = started.elapsed().as_secs_f64() / SEEDS.len() as f64;
            let shares: Vec<f64> = runs.iter().map(|run| run.0).collect();
            let mean = shares.iter().sum::<f64>() / shares.len() as f64;
            let min = shares.iter().copied().fold(f64::INFINITY, f64::min);
            let max = shares.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            println!("| {name} | ZDT{number} | {mean:.4} | {min:.4} | {max:.4} | {per_run:.3} |");
            if let Some(dir) = &fronts {
                for (seed, (_, points, run_seconds)) in SEEDS.iter().zip(&runs) {
                    let csv: String = points.iter().map(|p| format!("{},{}\n", p[0], p[1])).collect();
                    let path = dir.join(format!("{name}_zdt{number}_seed{seed}.csv"));
                    if let Err(e) = std::fs::write(&path, csv) {
                        eprintln!("cannot write {}: {e}", path.display());
                        std::process::exit(1);
                    }
                    seconds.push_str(&format!("{name},ZDT{number},{seed},{run_seconds}\n"));
                }
            }
        }
    }
    if let Some(dir) = &fronts {
        let path = dir.join("seconds.csv");
        if let Err(e) = std::fs::write(&path, seconds) {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::exit(1);
        }
    }
}
