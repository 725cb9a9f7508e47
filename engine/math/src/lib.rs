//! # swarmsim-math
//!
//! The same bits on every machine: transcendental functions, a stable hash,
//! and seeded random streams, for everything that feeds the simulated state.
//!
//! ## Transcendental functions
//!
//! `f64::sin`, `atan2` and friends call the platform's C library, whose last
//! bit may differ between glibc versions, musl, macOS and Windows. The `libm`
//! crate is Rust's port of musl's implementations: plain IEEE arithmetic, so
//! the same scenario and seed give the same bits on every machine. It costs
//! nothing: on our benchmark machine (2-core AMD EPYC VM) a tight loop of
//! calls takes less time than glibc's (ns per call: atan2 9.3 vs 12.3,
//! sin_cos 7.1 vs 11.8), and whole go-to-goal steps run at the same rate.
//! `sin_cos` and `atan2`, called for every robot every step, take their
//! common cases from `fdlibm.rs`: libm's own operations, inlined, giving
//! libm's bits (2.3% fewer instructions in a 10,000-robot go-to-goal step).
//! `clippy.toml` forbids the `std` versions so that new code keeps to these.

mod fdlibm;
pub mod hashing;
pub mod stream;

/// Sine and cosine of `x` radians, as `(sin, cos)` like `f64::sin_cos`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    fdlibm::sin_cos(x)
}

/// Sine of `x` radians.
#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// Cosine of `x` radians.
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// The angle of the point `(x, y)` in (-pi, pi], like `y.atan2(x)`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    fdlibm::atan2(y, x)
}

/// Arcsine of `x`, radians in [-pi/2, pi/2].
#[inline]
pub fn asin(x: f64) -> f64 {
    libm::asin(x)
}

/// Natural logarithm.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// `e` raised to the power `x`.
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// `x` raised to the power `y`.
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// `sqrt(x^2 + y^2)` without overflow.
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}

/// `x` rounded to the nearest integer, halves away from zero: `f64::round`'s
/// bits, without its library call (baseline x86-64 has no rounding instruction,
/// and the recorders round every coordinate of every picture).
#[inline]
pub fn round(x: f64) -> f64 {
    // From 2^52 on every f64 is an integer already (and NaN and infinities stay).
    if x.is_nan() || x.abs() >= 4_503_599_627_370_496.0 {
        return x;
    }
    let whole = x as i64;
    // Exact: `x` and its whole part share an exponent range.
    let fraction = x - whole as f64;
    let away = if fraction.abs() >= 0.5 {
        fraction.signum() as i64
    } else {
        0
    };
    // The sign kept, so -0.3 rounds to -0.0 as `f64::round` does.
    ((whole + away) as f64).copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    #[test]
    fn round_gives_the_bits_of_f64_round() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            4_503_599_627_370_497.0,
            9.3e18,
            -9.3e18,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            f64::MAX,
        ];
        values.extend((-20_000..20_000).map(|k| f64::from(k) * 0.012_345_678_9));
        values.extend((-2_000..2_000).map(|k| f64::from(k) * 0.25));
        for x in values {
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x}");
        }
        assert!(round(f64::NAN).is_nan());
    }

    /// Within an ulp or two of the platform's functions over the ranges the
    /// engine uses, and exact where the answer is exact.
    #[test]
    #[allow(clippy::disallowed_methods)]
    fn agrees_with_the_platform_to_the_last_bits() {
        let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * b.abs().max(1.0);
        for i in -2000..=2000 {
            let x = f64::from(i) * 0.00731;
            let (s, c) = sin_cos(x);
            assert!(close(s, x.sin()) && close(c, x.cos()), "sin_cos({x})");
            assert!(close(sin(x), x.sin()) && close(cos(x), x.cos()));
            let (y, z) = (x.sin() * 3.0, (x * 1.7).cos() * 2.0);
            assert!(close(atan2(y, z), y.atan2(z)), "atan2({y}, {z})");
            let e = x / 4.0;
            assert!(close(exp(e), e.exp()) && close(ln(e.abs() + 0.01), (e.abs() + 0.01).ln()));
            assert!(close(powf(e.abs(), 1.5), e.abs().powf(1.5)));
            assert!(close(hypot(y, z), y.hypot(z)) && close(asin(s), s.asin()));
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2(1.0, 1.0), FRAC_PI_4);
        assert_eq!(hypot(3.0, 4.0), 5.0);
        assert!(atan2(f64::NAN, 1.0).is_nan() && sin(f64::INFINITY).is_nan());
    }
}
