#[path = "../tests/problems/mod.rs"]
#[allow(dead_code)]
mod problems;
use problems::{Rastrigin, Zdt};
use swarmsim_optimise::*;
fn h(v: &[Solution]) -> u64 {
    let mut s: u64 = 1469598103934665603;
    for x in v {
        for a in x.x.iter().chain(&x.f) {
            s = (s ^ a.to_bits()).wrapping_mul(1099511628211);
        }
    }
    s
}
fn main() {
    for (name, cfg) in [
        (
            "default",
            MopsoConfig {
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
            },
        ),
        ("coello", MopsoConfig::coello_2004()),
    ] {
        for number in [1u8, 4] {
            let zdt = Zdt::new(number).unwrap();
            let mut views = 0u64;
            let r = Mopso::new(MopsoConfig {
                iterations: 40,
                seed: 7,
                initial: vec![vec![0.5; zdt.bounds().dimensions()]],
                ..cfg.clone()
            })
            .run(&zdt, None, |v| {
                views = (views ^ h(v.best)).wrapping_mul(31) ^ v.positions.len() as u64;
            });
            println!(
                "mopso {name} zdt{number}: front {} evals {} hash {:x} views {:x}",
                r.front.len(),
                r.evaluations,
                h(&r.front),
                views
            );
        }
    }
    for (name, cfg) in [
        ("default", PsoConfig::default()),
        (
            "ring-restart",
            PsoConfig {
                topology: Topology::Ring(2),
                restart_after: Some(10),
                ..PsoConfig::default()
            },
        ),
    ] {
        let p = Rastrigin::new(10);
        let r = Pso::new(PsoConfig {
            iterations: 300,
            seed: 5,
            initial: vec![vec![1.0; 10]],
            ..cfg
        })
        .run(&p, None, |_| {});
        let hist: u64 = r
            .history
            .iter()
            .fold(0u64, |s, v| (s ^ v.to_bits()).wrapping_mul(1099511628211));
        println!(
            "pso {name}: best {:e} evals {} hash {:x} hist {:x}",
            r.best.f[0],
            r.evaluations,
            h(std::slice::from_ref(&r.best)),
            hist
        );
    }
}
