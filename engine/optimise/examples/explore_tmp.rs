#[path = "../tests/problems/mod.rs"]
#[allow(dead_code)]
mod problems;
use problems::Zdt;
use swarmsim_optimise::*;
const REFERENCE: [f64; 2] = [1.1, 1.1];
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let variant = args.first().cloned().unwrap_or_default();
    let seeds: u64 = args.get(1).map_or(5, |s| s.parse().unwrap());
    let particles: usize = args.get(2).map_or(100, |s| s.parse().unwrap());
    let evals: usize = args.get(3).map_or(25000, |s| s.parse().unwrap());
    let mut base = MopsoConfig::default();
    for part in variant.split(',') {
        match part {
            "abs" => {
                base.velocity = VelocityRule::Constricted {
                    inertia: 0.1,
                    signed: false,
                }
            }
            "grid" => base.archive = ArchiveRule::Grid { divisions: 30 },
            "coin" => base.memory = MemoryRule::CoinFlip,
            p if p.starts_with("rep") => base.repository_size = p[3..].parse().unwrap(),
            p if p.starts_with("every") => {
                base.mutation = MutationRule::Polynomial {
                    every: p[5..].parse().unwrap(),
                    eta: 20.0,
                }
            }
            p if p.starts_with("w") => {
                base.velocity = VelocityRule::Constricted {
                    inertia: p[1..].parse().unwrap(),
                    signed: true,
                }
            }
            p if p.starts_with("k") => swarmsim_optimise::KNOB.store(p[1..].parse().unwrap(), std::sync::atomic::Ordering::Relaxed),
            "" => {}
            p => panic!("{p}"),
        }
    }
    let iterations = evals / particles - 1;
    for number in [1, 2, 3, 4, 6] {
        let zdt = Zdt::new(number).unwrap();
        let optimum = zdt.analytic_hypervolume(REFERENCE);
        let t = std::time::Instant::now();
        let shares: Vec<f64> = (1..=seeds)
            .map(|seed| {
                let r = Mopso::new(MopsoConfig {
                    particles,
                    iterations,
                    seed,
                    ..base.clone()
                })
                .run(&zdt, None, |_| {});
                let pts: Vec<[f64; 2]> = r.front.iter().map(|s| [s.f[0], s.f[1]]).collect();
                hypervolume_2d(&pts, REFERENCE) / optimum
            })
            .collect();
        let mean = shares.iter().sum::<f64>() / shares.len() as f64;
        let min = shares.iter().copied().fold(1.0, f64::min);
        println!(
            "{variant:>12} ZDT{number}: mean {mean:.4} min {min:.4} [{}] {:.2}s",
            shares.iter().map(|s| format!("{s:.4}")).collect::<Vec<_>>().join(" "),
            t.elapsed().as_secs_f64()
        );
    }
}
