//! Parameter sets from a plan's axes: a full grid, independent seeded draws,
//! or a Latin hypercube. Draws use ChaCha8 and plain arithmetic on its
//! uniforms, so a plan gives the same sets on every machine.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use toml::Value;

use crate::plan::{Axis, AxisValues, Design};

/// One parameter set: (path, value) per axis, in axis order.
pub type ParameterSet = Vec<(String, Value)>;

/// The parameter sets `design` gives over `axes` (one empty set when there are no axes).
pub fn parameter_sets(design: Design, axes: &[Axis]) -> Vec<ParameterSet> {
    if axes.is_empty() {
        return vec![Vec::new()];
    }
    match design {
        Design::Grid => grid(axes),
        Design::Random { samples, seed } => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            (0..samples)
                .map(|_| {
                    axes.iter()
                        .map(|a| (a.path.clone(), pick(&a.values, rng.random::<f64>())))
                        .collect()
                })
                .collect()
        }
        Design::LatinHypercube { samples, seed } => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let columns: Vec<Vec<Value>> = axes
                .iter()
                .map(|a| {
                    let mut strata: Vec<usize> = (0..samples).collect();
                    // Fisher-Yates with our own index draw: portable across rand versions.
                    for i in (1..samples).rev() {
                        let j = (rng.random::<f64>() * (i + 1) as f64) as usize;
                        strata.swap(i, j.min(i));
                    }
                    strata
                        .into_iter()
                        .map(|s| pick(&a.values, (s as f64 + rng.random::<f64>()) / samples as f64))
                        .collect()
                })
                .collect();
            (0..samples)
                .map(|i| {
                    axes.iter()
                        .zip(&columns)
                        .map(|(a, c)| (a.path.clone(), c[i].clone()))
                        .collect()
                })
                .collect()
        }
    }
}

/// Every combination, the first axis slowest.
fn grid(axes: &[Axis]) -> Vec<ParameterSet> {
    let columns: Vec<Vec<Value>> = axes.iter().map(|a| grid_values(&a.values)).collect();
    let mut sets: Vec<ParameterSet> = vec![Vec::new()];
    for (axis, values) in axes.iter().zip(&columns) {
        sets = sets
            .into_iter()
            .flat_map(|set| {
                values.iter().map(move |v| {
                    let mut next = set.clone();
                    next.push((axis.path.clone(), v.clone()));
                    next
                })
            })
            .collect();
    }
    sets
}

/// How many values a grid takes from `values`.
pub fn grid_len(values: &AxisValues) -> usize {
    match values {
        AxisValues::List(list) => list.len(),
        AxisValues::Range { steps, .. } => steps.unwrap_or(1),
    }
}

/// A list's values, or a range's `steps` evenly spaced points, ends included.
fn grid_values(values: &AxisValues) -> Vec<Value> {
    match values {
        AxisValues::List(list) => list.clone(),
        AxisValues::Range {
            min,
            max,
            integer,
            steps,
        } => {
            let n = steps.unwrap_or(1);
            let mut out: Vec<Value> = (0..n)
                .map(|i| {
                    let t = if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
                    number(min + t * (max - min), *integer)
                })
                .collect();
            out.dedup();
            out
        }
    }
}

/// The value at quantile `u` in [0, 1): a list's entry, or a point of the range.
fn pick(values: &AxisValues, u: f64) -> Value {
    match values {
        AxisValues::List(list) => list[((u * list.len() as f64) as usize).min(list.len() - 1)].clone(),
        AxisValues::Range { min, max, integer, .. } => {
            if *integer {
                // Each integer of [min, max] gets an equal share of [0, 1).
                let count = (max - min) + 1.0;
                number((min + (u * count).floor()).min(*max), true)
            } else {
                number(min + u * (max - min), false)
            }
        }
    }
}

fn number(v: f64, integer: bool) -> Value {
    if integer {
        Value::Integer(v.round() as i64)
    } else {
        Value::Float(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use swarmsim_core::scenario::FieldPath;

    fn axis(path: &str, values: AxisValues) -> Axis {
        Axis {
            path: path.into(),
            at: FieldPath::root(),
            values,
        }
    }

    #[test]
    fn a_grid_is_every_combination_first_axis_slowest() {
        let axes = [
            axis("a", AxisValues::List(vec![Value::Integer(1), Value::Integer(2)])),
            axis(
                "b",
                AxisValues::Range {
                    min: 0.0,
                    max: 1.0,
                    integer: false,
                    steps: Some(3),
                },
            ),
        ];
        let sets = parameter_sets(Design::Grid, &axes);
        assert_eq!(sets.len(), 6);
        assert_eq!(
            sets[0],
            vec![("a".into(), Value::Integer(1)), ("b".into(), Value::Float(0.0))]
        );
        assert_eq!(sets[2][1].1, Value::Float(1.0));
        assert_eq!(sets[3][0].1, Value::Integer(2));
    }

    #[test]
    fn a_latin_hypercube_hits_every_stratum_once() {
        let range = |integer| AxisValues::Range {
            min: 0.0,
            max: 9.0,
            integer,
            steps: None,
        };
        let axes = [axis("x", range(false)), axis("n", range(true))];
        let design = Design::LatinHypercube { samples: 10, seed: 3 };
        let sets = parameter_sets(design, &axes);
        assert_eq!(sets, parameter_sets(design, &axes), "seeded");
        for column in 0..2 {
            let mut strata: Vec<usize> = sets
                .iter()
                .map(|s| match s[column].1 {
                    Value::Float(x) => (x / 0.9) as usize,
                    Value::Integer(n) => n as usize,
                    _ => unreachable!(),
                })
                .collect();
            strata.sort();
            assert_eq!(strata, (0..10).collect::<Vec<_>>(), "column {column}");
        }
        let other = parameter_sets(Design::LatinHypercube { samples: 10, seed: 4 }, &axes);
        assert_ne!(sets, other);
    }

    #[test]
    fn random_draws_stay_in_range_and_follow_the_seed() {
        let axes = [axis(
            "x",
            AxisValues::Range {
                min: 2.0,
                max: 3.0,
                integer: false,
                steps: None,
            },
        )];
        let sets = parameter_sets(Design::Random { samples: 50, seed: 1 }, &axes);
        assert!(
            sets.iter()
                .all(|s| matches!(s[0].1, Value::Float(x) if (2.0..3.0).contains(&x)))
        );
        assert_eq!(sets, parameter_sets(Design::Random { samples: 50, seed: 1 }, &axes));
    }
}
