//! The optimisers on problems with known answers, their determinism, and
//! their ask/tell interface (stop, serialise, resume).

mod problems;

use problems::{Ackley, Rastrigin, Sphere, Zdt};
use swarmsim_optimise::{
    AskTell, Bounds, Mopso, MopsoConfig, MopsoResult, MopsoState, OptimiseError, Problem, Pso, PsoConfig, PsoResult,
    PsoState, hypervolume_2d, worker_pool,
};

const REFERENCE: [f64; 2] = [1.1, 1.1];

/// pymoo's NSGA-II (population 100, 25,000 evaluations): the mean share of
/// the analytic front's hypervolume at (1.1, 1.1) over 5 seeds.
const NSGA2: [(u8, f64); 5] = [(1, 0.992), (2, 0.987), (3, 0.997), (4, 0.990), (6, 0.977)];

/// 100 particles for 249 iterations plus the initial swarm: 25,000 evaluations.
fn zdt_config(base: MopsoConfig, seed: u64) -> MopsoConfig {
    MopsoConfig {
        particles: 100,
        iterations: 249,
        seed,
        ..base
    }
}

/// The front's hypervolume as a share of the analytic front's.
fn share(zdt: &Zdt, result: &MopsoResult) -> f64 {
    let points: Vec<[f64; 2]> = result.front.iter().map(|s| [s.f[0], s.f[1]]).collect();
    hypervolume_2d(&points, REFERENCE) / zdt.analytic_hypervolume(REFERENCE)
}

/// MOPSO's mean hypervolume share over seeds 1-5 at 25,000 evaluations.
fn mean_share(base: &MopsoConfig, number: u8) -> f64 {
    let zdt = Zdt::new(number).unwrap();
    let shares: Vec<f64> = (1..=5)
        .map(|seed| {
            let result = Mopso::new(zdt_config(base.clone(), seed)).run(&zdt, None, |_| {});
            assert_eq!(result.evaluations, 25_000);
            share(&zdt, &result)
        })
        .collect();
    shares.iter().sum::<f64>() / shares.len() as f64
}

#[test]
fn mopso_matches_nsga2_on_zdt1_to_4_and_6_in_25000_evaluations() {
    // The full budget: 25 runs take about 2.5 s in release.
    let mut failures = Vec::new();
    for (number, nsga2) in NSGA2 {
        let mean = mean_share(&MopsoConfig::default(), number);
        println!(
            "ZDT{number}: {:.2}% of the analytic hypervolume (NSGA-II {:.1}%)",
            mean * 100.0,
            nsga2 * 100.0
        );
        if mean < nsga2 || (number == 4 && mean < 0.98) {
            failures.push(format!(
                "ZDT{number}: {:.2}% < NSGA-II's {:.1}%",
                mean * 100.0,
                nsga2 * 100.0
            ));
        }
    }
    assert!(failures.is_empty(), "below NSGA-II: {failures:?}");
}

#[test]
fn published_mopso_variants_are_reported_beside_the_default() {
    // Coello 2004 and SMPSO as published, for the note (not held to the bar).
    for (name, base) in [
        ("Coello 2004", MopsoConfig::coello_2004()),
        ("SMPSO", MopsoConfig::smpso()),
    ] {
        for number in [1, 2, 3, 4, 6] {
            let zdt = Zdt::new(number).unwrap();
            let result = Mopso::new(zdt_config(base.clone(), 1)).run(&zdt, None, |_| {});
            let share = share(&zdt, &result);
            println!("ZDT{number}, {name}: {:.2}%", share * 100.0);
            assert!((0.0..1.0).contains(&share));
        }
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
fn pso_reaches_the_global_basin_of_rastrigin_and_ackley_in_30_dimensions() {
    // 40 particles for 7,500 iterations plus the initial swarm: 300,040
    // evaluations, the usual 10,000 per variable. In the global basin every
    // coordinate is within half a unit of the optimum at the origin: for
    // Rastrigin that also means f < 1 (each coordinate off it adds >= 0.99).
    let problems: [(&str, Box<dyn Problem>); 2] = [
        ("rastrigin", Box::new(Rastrigin::new(30))),
        ("ackley", Box::new(Ackley::new(30))),
    ];
    for (name, problem) in &problems {
        for seed in 0..3 {
            let result = Pso::new(PsoConfig {
                iterations: 7_500,
                seed,
                ..PsoConfig::default()
            })
            .run(problem.as_ref(), None, |_| {});
            assert_eq!(result.evaluations, 300_040);
            let f = result.best.f[0];
            let off = result.best.x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
            println!("{name} 30-D seed {seed}: f = {f:.3e}, largest |x_i| = {off:.2e}");
            assert!(
                off < 0.5 && f < 1e-3,
                "{name} seed {seed}: f = {f}, largest |x_i| = {off}"
            );
        }
    }
}

#[test]
fn pso_is_identical_on_1_and_2_threads() {
    let rastrigin = Rastrigin::new(5);
    let pool = worker_pool(2).unwrap();
    for base in [PsoConfig::default(), PsoConfig::clpso(), PsoConfig::clerc()] {
        let config = PsoConfig {
            iterations: 50,
            seed: 4,
            ..base
        };
        let one = Pso::new(config.clone()).run(&rastrigin, None, |_| {});
        let two = Pso::new(config).run(&rastrigin, pool.as_ref(), |_| {});
        assert_eq!(one, two);
    }
    assert_eq!(rastrigin.objectives(), 1);
}

/// Serialises to CBOR and back, as a tune stopping and resuming would.
fn through_cbor<T: serde::Serialize + serde::de::DeserializeOwned>(state: &T) -> T {
    let mut bytes = Vec::new();
    ciborium::into_writer(state, &mut bytes).expect("the state serialises");
    ciborium::from_reader(bytes.as_slice()).expect("the state deserialises")
}

/// Drives a MOPSO state through `iterations` asks and tells on `problem`,
/// stopping after the `stop`-th ask (before its tell) and after the
/// `stop`-th tell to resume from CBOR each time.
fn mopso_by_ask_tell(mut state: MopsoState, problem: &impl Problem, stop: Option<usize>) -> MopsoState {
    let mut told = 0;
    while !state.is_finished() {
        let points = state.ask();
        if stop == Some(told) {
            state = through_cbor(&state);
            assert_eq!(state.ask(), points, "the outstanding points survive a resume");
        }
        let values: Vec<Vec<f64>> = points.iter().map(|x| problem.evaluate(x)).collect();
        state.tell(&points, &values).unwrap();
        told += 1;
        if stop == Some(told) {
            state = through_cbor(&state);
        }
    }
    state
}

#[test]
fn mopso_stopped_and_resumed_gives_the_same_front_bit_for_bit() {
    for (number, base) in [(4, MopsoConfig::default()), (1, MopsoConfig::coello_2004())] {
        let zdt = Zdt::new(number).unwrap();
        let config = MopsoConfig {
            iterations: 60,
            seed: 11,
            ..base
        };
        let start = Mopso::new(config.clone()).state(zdt.bounds());
        let straight = mopso_by_ask_tell(start.clone(), &zdt, None);
        let resumed = mopso_by_ask_tell(start, &zdt, Some(23));
        assert_eq!(straight, resumed, "the whole state, swarm, archive and random stream");
        let front = straight.result();
        assert_eq!(front.front.len(), resumed.front().len());
        for (a, b) in front.front.iter().zip(&resumed.result().front) {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!((bits(&a.x), bits(&a.f)), (bits(&b.x), bits(&b.f)));
        }
        // `run` is the same loop: the same front for the same seed.
        assert_eq!(Mopso::new(config).run(&zdt, None, |_| {}), front);
        assert_eq!(front.evaluations, 100 * 61);
    }
}

/// As [`mopso_by_ask_tell`], for PSO.
fn pso_by_ask_tell(mut state: PsoState, problem: &impl Problem, stop: Option<usize>) -> PsoState {
    let mut told = 0;
    while !state.is_finished() {
        let points = state.ask();
        if stop == Some(told) {
            state = through_cbor(&state);
            assert_eq!(state.ask(), points, "the outstanding points survive a resume");
        }
        let values: Vec<Vec<f64>> = points.iter().map(|x| problem.evaluate(x)).collect();
        state.tell(&points, &values).unwrap();
        told += 1;
        if stop == Some(told) {
            state = through_cbor(&state);
        }
    }
    state
}

#[test]
fn pso_stopped_and_resumed_gives_the_same_best_bit_for_bit() {
    let rastrigin = Rastrigin::new(10);
    let restarting = PsoConfig {
        restart_after: Some(5),
        ..PsoConfig::clerc()
    };
    for base in [PsoConfig::default(), restarting] {
        let config = PsoConfig {
            iterations: 80,
            seed: 5,
            ..base
        };
        let start = Pso::new(config.clone()).state(rastrigin.bounds());
        let straight = pso_by_ask_tell(start.clone(), &rastrigin, None);
        for stop in [0, 1, 37] {
            let resumed = pso_by_ask_tell(start.clone(), &rastrigin, Some(stop));
            assert_eq!(straight, resumed, "stopped at {stop}: the whole state");
            let bits = |r: PsoResult| {
                let values = r.best.x.iter().chain(&r.best.f).chain(&r.history);
                values.map(|v| v.to_bits()).collect::<Vec<_>>()
            };
            assert_eq!(bits(straight.result().unwrap()), bits(resumed.result().unwrap()));
        }
        let result: PsoResult = straight.result().unwrap();
        assert_eq!(Pso::new(config).run(&rastrigin, None, |_| {}), result);
        assert_eq!(result.history.len(), 81);
    }
}

#[test]
fn tell_refuses_what_was_not_asked_and_leaves_the_state_alone() {
    let bounds = Bounds::uniform(3, 0.0, 1.0).unwrap();
    let config = MopsoConfig {
        particles: 4,
        ..MopsoConfig::default()
    };
    let mut state = MopsoState::new(config, bounds.clone());
    let good = vec![vec![1.0, 2.0]; 4];
    assert!(matches!(state.tell(&[], &[]), Err(OptimiseError::NothingAsked)));
    let points = state.ask();
    assert_eq!(points.len(), 4);
    let before = state.clone();
    let mut nan = good.clone();
    nan[2][1] = f64::NAN;
    let mut short = good.clone();
    short[3].pop();
    let mut outside = points.clone();
    outside[1][2] = 1.5;
    let mut narrow = points.clone();
    narrow[0].pop();
    let cases: [(&[Vec<f64>], &[Vec<f64>]); 6] = [
        (&points[..3], &good[..3]),
        (&points, &good[..3]),
        (&narrow, &good),
        (&outside, &good),
        (&points, &short),
        (&points, &nan),
    ];
    for (x, f) in cases {
        let e = state.tell(x, f).unwrap_err();
        println!("refused: {e}");
        assert_eq!(state, before, "a refused tell changes nothing");
    }
    assert!(matches!(
        state.tell(&points, &nan),
        Err(OptimiseError::NotANumber { point: 2, objective: 1 })
    ));
    assert!(matches!(
        state.tell(&points[..3], &good[..3]),
        Err(OptimiseError::PointCount { asked: 4, told: 3 })
    ));
    // Infinity is a value (as bad as it gets), not an error.
    let mut worst = good.clone();
    worst[0][0] = f64::INFINITY;
    state.tell(&points, &worst).unwrap();
    assert!(matches!(state.tell(&points, &good), Err(OptimiseError::NothingAsked)));
    // The number of objectives is fixed by the first batch.
    let next = state.ask();
    assert!(matches!(
        state.tell(&next, &vec![vec![1.0, 2.0, 3.0]; 4]),
        Err(OptimiseError::ValueLength {
            point: 0,
            expected: 2,
            got: 3
        })
    ));

    let mut pso = PsoState::new(PsoConfig::default(), bounds);
    let points = pso.ask();
    let empty = vec![Vec::new(); points.len()];
    assert!(matches!(
        pso.tell(&points, &empty),
        Err(OptimiseError::ValueLength {
            expected: 1,
            got: 0,
            ..
        })
    ));
    assert!(pso.result().is_none());
}

/// An FNV-style hash over the bits of every point and value (the offset is
/// the one the fingerprints below were taken with).
fn fingerprint(solutions: &[swarmsim_optimise::Solution]) -> u64 {
    let mut hash: u64 = 1_469_598_103_934_665_603;
    for s in solutions {
        for v in s.x.iter().chain(&s.f) {
            hash = (hash ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
        }
    }
    hash
}

#[test]
fn named_configurations_repeat_the_previous_runs_seed_for_seed() {
    // Fingerprints of runs made with the optimisers before ask/tell (their
    // own loops): Coello 2004, the previous MOPSO default (Coello's grid with
    // SMPSO's velocity, unsigned constriction), and the previous PSO default.
    use swarmsim_optimise::{ArchiveRule, MemoryRule, MutationRule, Topology, VelocityRule};
    let previous_default = MopsoConfig {
        archive: ArchiveRule::Grid { divisions: 30 },
        velocity: VelocityRule::Constricted {
            inertia: 0.1,
            signed: false,
        },
        mutation: MutationRule::FadingAndPolynomial {
            rate: 0.5,
            every: 6,
            eta: 20.0,
        },
        memory: MemoryRule::CoinFlip,
        ..MopsoConfig::default()
    };
    let expected = [
        (
            &previous_default,
            1,
            0x99cf_cffe_e9f1_84f7_u64,
            0xbf48_a344_2f60_9c53_u64,
        ),
        (&previous_default, 4, 0xaa80_403e_e903_8d9d, 0x4e5f_dd56_7775_dc96),
        (
            &MopsoConfig::coello_2004(),
            1,
            0xc363_d993_33aa_1dca,
            0x9f4e_ef3b_cac0_4873,
        ),
        (
            &MopsoConfig::coello_2004(),
            4,
            0xa8dd_70b2_ad92_8a74,
            0x5642_4b6a_46ee_06cb,
        ),
    ];
    for (base, number, front, views) in expected {
        let zdt = Zdt::new(number).unwrap();
        let config = MopsoConfig {
            iterations: 40,
            seed: 7,
            initial: vec![vec![0.5; zdt.bounds().dimensions()]],
            ..base.clone()
        };
        let mut seen = 0u64;
        let result = Mopso::new(config).run(&zdt, None, |v| {
            seen = (seen ^ fingerprint(v.best)).wrapping_mul(31) ^ v.positions.len() as u64;
        });
        assert_eq!(result.evaluations, 4_100);
        assert_eq!((fingerprint(&result.front), seen), (front, views), "ZDT{number}");
    }

    let rastrigin = Rastrigin::new(10);
    let restarting = PsoConfig {
        topology: Topology::Ring(2),
        restart_after: Some(10),
        ..PsoConfig::clerc()
    };
    for (base, best, history) in [
        (PsoConfig::clerc(), 0xb671_8edf_98e4_e19c_u64, 0x3943_4ddc_2ef8_b4f0_u64),
        (restarting, 0x130c_6981_e924_eca1, 0x429c_0000_0000_0000),
    ] {
        let result = Pso::new(PsoConfig {
            iterations: 300,
            seed: 5,
            initial: vec![vec![1.0; 10]],
            ..base
        })
        .run(&rastrigin, None, |_| {});
        let history_bits = result
            .history
            .iter()
            .fold(0u64, |h, v| (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3));
        assert_eq!(result.evaluations, 9_030);
        assert_eq!(
            (fingerprint(std::slice::from_ref(&result.best)), history_bits),
            (best, history)
        );
    }
}
