//! Standard test problems with known optima: the ZDT suite (Zitzler, Deb and
//! Thiele 2000) for MOPSO, and the sphere, Rastrigin and Ackley functions for PSO.

use swarmsim_math as math;
use swarmsim_optimise::{Bounds, Problem, hypervolume_2d};

/// One of ZDT1, 2, 3, 4, 6.
#[derive(Clone, Debug)]
pub struct Zdt {
    pub number: u8,
    bounds: Bounds,
}

impl Zdt {
    /// ZDT`number` with its usual number of variables (30 for 1-3, 10 for 4 and 6).
    pub fn new(number: u8) -> Option<Self> {
        let n = match number {
            1..=3 => 30,
            4 | 6 => 10,
            _ => return None,
        };
        let bounds = if number == 4 {
            let mut lower = vec![-5.0; n];
            let mut upper = vec![5.0; n];
            lower[0] = 0.0;
            upper[0] = 1.0;
            Bounds::new(lower, upper)
        } else {
            Bounds::uniform(n, 0.0, 1.0)
        }
        .ok()?;
        Some(Self { number, bounds })
    }

    /// The analytic Pareto front (g = 1) sampled at `samples` values of f1,
    /// with the dominated pieces of ZDT3's curve removed.
    pub fn analytic_front(&self, samples: usize) -> Vec<[f64; 2]> {
        let f1_min = if self.number == 6 { 0.280_775_319_1 } else { 0.0 };
        let points: Vec<[f64; 2]> = (0..samples)
            .map(|i| {
                let f1 = f1_min + (1.0 - f1_min) * i as f64 / (samples - 1).max(1) as f64;
                [f1, self.h(f1, 1.0)]
            })
            .collect();
        let mut front = Vec::new();
        let mut best = f64::INFINITY;
        for p in points {
            if p[1] < best {
                best = p[1];
                front.push(p);
            }
        }
        front
    }

    /// The hypervolume of the analytic front for `reference` (dense sampling:
    /// 100,000 points put the error below 1e-5).
    pub fn analytic_hypervolume(&self, reference: [f64; 2]) -> f64 {
        hypervolume_2d(&self.analytic_front(100_000), reference)
    }

    fn h(&self, f1: f64, g: f64) -> f64 {
        let r = f1 / g;
        match self.number {
            1 | 4 => 1.0 - r.sqrt(),
            2 | 6 => 1.0 - r * r,
            _ => 1.0 - r.sqrt() - r * math::sin(10.0 * std::f64::consts::PI * f1),
        }
    }
}

impl Problem for Zdt {
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    fn objectives(&self) -> usize {
        2
    }

    fn evaluate(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len() as f64;
        let rest = &x[1..];
        let (f1, g) = match self.number {
            4 => (
                x[0],
                1.0 + 10.0 * (n - 1.0)
                    + rest
                        .iter()
                        .map(|v| v * v - 10.0 * math::cos(4.0 * std::f64::consts::PI * v))
                        .sum::<f64>(),
            ),
            6 => (
                1.0 - math::exp(-4.0 * x[0]) * math::sin(6.0 * std::f64::consts::PI * x[0]).powi(6),
                1.0 + 9.0 * math::powf(rest.iter().sum::<f64>() / (n - 1.0), 0.25),
            ),
            _ => (x[0], 1.0 + 9.0 * rest.iter().sum::<f64>() / (n - 1.0)),
        };
        vec![f1, g * self.h(f1, g)]
    }
}

/// sum x_i^2 on [-100, 100]^n; minimum 0 at the origin.
pub struct Sphere(pub Bounds);

/// 10 n + sum (x_i^2 - 10 cos 2 pi x_i) on [-5.12, 5.12]^n; minimum 0 at the
/// origin, and a local minimum near every integer point (each >= ~1 above it).
pub struct Rastrigin(pub Bounds);

/// -20 exp(-0.2 sqrt(mean x_i^2)) - exp(mean cos 2 pi x_i) + 20 + e on
/// [-32.768, 32.768]^n; minimum 0 at the origin, a local minimum near every
/// integer point (in 30 dimensions the nearest, one coordinate at ~1, is ~0.7 above it).
pub struct Ackley(pub Bounds);

impl Ackley {
    pub fn new(n: usize) -> Self {
        Self(Bounds::uniform(n, -32.768, 32.768).expect("a valid interval"))
    }
}

impl Problem for Ackley {
    fn bounds(&self) -> &Bounds {
        &self.0
    }
    fn objectives(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len() as f64;
        let squares = x.iter().map(|v| v * v).sum::<f64>() / n;
        let cosines = x.iter().map(|v| math::cos(std::f64::consts::TAU * v)).sum::<f64>() / n;
        vec![-20.0 * math::exp(-0.2 * squares.sqrt()) - math::exp(cosines) + 20.0 + std::f64::consts::E]
    }
}

impl Sphere {
    pub fn new(n: usize) -> Self {
        Self(Bounds::uniform(n, -100.0, 100.0).expect("a valid interval"))
    }
}

impl Rastrigin {
    pub fn new(n: usize) -> Self {
        Self(Bounds::uniform(n, -5.12, 5.12).expect("a valid interval"))
    }
}

impl Problem for Sphere {
    fn bounds(&self) -> &Bounds {
        &self.0
    }
    fn objectives(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Vec<f64> {
        vec![x.iter().map(|v| v * v).sum()]
    }
}

impl Problem for Rastrigin {
    fn bounds(&self) -> &Bounds {
        &self.0
    }
    fn objectives(&self) -> usize {
        1
    }
    fn evaluate(&self, x: &[f64]) -> Vec<f64> {
        let tau = std::f64::consts::TAU;
        vec![10.0 * x.len() as f64 + x.iter().map(|v| v * v - 10.0 * math::cos(tau * v)).sum::<f64>()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zdt1_analytic_hypervolume_matches_the_integral() {
        // HV = int_0^1 (1.1 - (1 - sqrt f1)) df1 + 0.1 * 1.1 = 0.1 + 2/3 + 0.11.
        let hv = Zdt::new(1).unwrap().analytic_hypervolume([1.1, 1.1]);
        assert!((hv - (0.21 + 2.0 / 3.0)).abs() < 1e-4, "{hv}");
    }

    #[test]
    fn zdt_optimal_points_lie_on_the_front() {
        for number in [1, 2, 3, 6] {
            let zdt = Zdt::new(number).unwrap();
            let mut x = vec![0.0; zdt.bounds().dimensions()];
            x[0] = 0.5;
            let f = zdt.evaluate(&x);
            assert!((f[1] - zdt.h(f[0], 1.0)).abs() < 1e-12, "ZDT{number}");
        }
    }
}
