#[path = "../tests/problems/mod.rs"]
#[allow(dead_code)]
mod problems;
use problems::Zdt;
use swarmsim_optimise::*;
fn main() {
    let zdt = Zdt::new(std::env::args().nth(1).map_or(3, |s| s.parse().unwrap())).unwrap();
    let opt = zdt.analytic_hypervolume([1.1, 1.1]);
    for seed in 1..=10 {
        let mut at = Vec::new();
        let r = Mopso::new(MopsoConfig { particles: 100, iterations: 249, seed, ..MopsoConfig::default() }).run(&zdt, None, |v| {
            if v.iteration % 50 == 0 || v.iteration == 249 {
                let pts: Vec<[f64; 2]> = v.best.iter().map(|s| [s.f[0], s.f[1]]).collect();
                at.push(format!("{}:{:.4}", v.iteration, hypervolume_2d(&pts, [1.1, 1.1]) / opt));
            }
        });
        let pts: Vec<[f64; 2]> = r.front.iter().map(|s| [s.f[0], s.f[1]]).collect();
        let proj: Vec<[f64; 2]> = r.front.iter().map(|s| { let mut x = s.x.clone(); for v in &mut x[1..] { *v = 0.0; } let f = zdt.evaluate(&x); [f[0], f[1]] }).collect();
        let g: f64 = r.front.iter().map(|s| 1.0 + 9.0 * s.x[1..].iter().sum::<f64>() / 29.0).fold(0.0, f64::max);
        println!("seed {seed}: share {:.4} projected {:.4} max g {g:.5} n {} | {}", hypervolume_2d(&pts, [1.1, 1.1]) / opt, hypervolume_2d(&non_dom(&proj), [1.1, 1.1]) / opt, r.front.len(), at.join(" "));
    }
}
fn non_dom(p: &[[f64; 2]]) -> Vec<[f64; 2]> { p.to_vec() }
