//! The optimisers on problems with known answers, and their determinism.

mod problems;

use problems::{Rastrigin, Sphere, Zdt};
use swarmsim_optimise::{Mopso, MopsoConfig, Problem, Pso, PsoConfig, hypervolume_2d, worker_pool};

const REFERENCE: [f64; 2] = [1.1, 1.1];

/// 50 particles for 499 iterations plus the initial swarm: 25,000 evaluations.
fn zdt_config(seed: u64) -> MopsoConfig {
    MopsoConfig {
        particles: 50,
        iterations: 499,
        seed,
        ..MopsoConfig::default()
    }
}

/// MOPSO's front hypervolume as a share of the analytic front's.
fn hypervolume_share(number: u8, seed: u64) -> (f64, usize) {
    let zdt = Zdt::new(number).unwrap();
    let result = Mopso::new(zdt_config(seed)).run(&zdt, None, |_| {});
    assert_eq!(result.evaluations, 25_000);
    let points: Vec<[f64; 2]> = result.front.iter().map(|s| [s.f[0], s.f[1]]).collect();
    (
        hypervolume_2d(&points, REFERENCE) / zdt.analytic_hypervolume(REFERENCE),
        points.len(),
    )
}

#[test]
fn mopso_reaches_98_percent_of_the_zdt1_2_3_hypervolume_in_25000_evaluations() {
    let mut failures = Vec::new();
    for number in [1, 2, 3] {
        let (share, size) = hypervolume_share(number, 1);
        println!(
            "ZDT{number}: {:.2}% of the analytic hypervolume, {size} points",
            share * 100.0
        );
        if share < 0.98 {
            failures.push(format!("ZDT{number}: {:.2}%", share * 100.0));
        }
    }
    assert!(failures.is_empty(), "below 98%: {failures:?}");
}

#[test]
fn mopso_on_zdt4_and_zdt6_is_reported() {
    // Not held to the bar (ZDT4's 21^9 local fronts defeat plain MOPSO); printed for the note.
    for number in [4, 6] {
        let (share, size) = hypervolume_share(number, 1);
        println!(
            "ZDT{number}: {:.2}% of the analytic hypervolume, {size} points",
            share * 100.0
        );
        assert!(share.is_finite());
    }
}

#[test]
fn mopso_front_is_identical_on_1_and_2_threads() {
    let zdt = Zdt::new(3).unwrap();
    let config = MopsoConfig {
        iterations: 30,
        seed: 9,
        ..MopsoConfig::default()
    };
    let one = Mopso::new(config.clone()).run(&zdt, None, |_| {});
    let pool = worker_pool(2).unwrap();
    let two = Mopso::new(config).run(&zdt, pool.as_ref(), |_| {});
    assert_eq!(one, two);
    assert!(one.front.len() > 10);
}

#[test]
fn pso_finds_the_sphere_minimum_in_10_dimensions() {
    let sphere = Sphere::new(10);
    let result = Pso::new(PsoConfig {
        particles: 30,
        iterations: 1000,
        seed: 3,
        ..PsoConfig::default()
    })
    .run(&sphere, None, |_| {});
    println!("sphere: f = {:e}", result.best.f[0]);
    assert!(result.best.f[0] < 1e-10, "sphere best {}", result.best.f[0]);
    assert!(
        result.history.windows(2).all(|w| w[1] <= w[0]),
        "the best never gets worse"
    );
}

#[test]
fn pso_gets_within_two_local_minima_of_the_rastrigin_optimum_in_10_dimensions() {
    // Rastrigin's local minima sit ~0.995 apart in value (one per coordinate off
    // the origin). PSO, however configured here, reaches the global one only on
    // some seeds, so the stated tolerance is 2.0: at most two coordinates one
    // basin away from the origin, on every seed tried.
    let rastrigin = Rastrigin::new(10);
    for seed in 0..3 {
        let result = Pso::new(PsoConfig {
            particles: 40,
            iterations: 10_000,
            restart_after: Some(50),
            seed,
            ..PsoConfig::default()
        })
        .run(&rastrigin, None, |_| {});
        println!("rastrigin seed {seed}: f = {:.4}", result.best.f[0]);
        assert!(
            result.best.f[0] < 2.0,
            "seed {seed}: rastrigin best {}",
            result.best.f[0]
        );
    }
}

#[test]
fn pso_is_identical_on_1_and_2_threads() {
    let rastrigin = Rastrigin::new(5);
    let config = PsoConfig {
        iterations: 50,
        seed: 4,
        ..PsoConfig::default()
    };
    let pool = worker_pool(2).unwrap();
    let one = Pso::new(config.clone()).run(&rastrigin, None, |_| {});
    let two = Pso::new(config).run(&rastrigin, pool.as_ref(), |_| {});
    assert_eq!(one, two);
    assert_eq!(rastrigin.objectives(), 1);
}

#[test]
fn published_mopso_update_is_reported_beside_the_default() {
    // The paper's velocity rule and mutation alone, for the note (not held to the bar).
    for number in [1, 2, 3] {
        let zdt = Zdt::new(number).unwrap();
        let config = MopsoConfig {
            particles: 50,
            iterations: 499,
            seed: 1,
            ..MopsoConfig::coello_2004()
        };
        let result = Mopso::new(config).run(&zdt, None, |_| {});
        let points: Vec<[f64; 2]> = result.front.iter().map(|s| [s.f[0], s.f[1]]).collect();
        let share = hypervolume_2d(&points, REFERENCE) / zdt.analytic_hypervolume(REFERENCE);
        println!("ZDT{number}, MOPSO as published: {:.2}%", share * 100.0);
        assert!(share > 0.0 && share < 1.0);
    }
}
