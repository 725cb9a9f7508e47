//! The common cases of `libm`'s `sincos` and `atan2` (with its `atan`),
//! written out so they inline: headings lie in (-pi, pi] and bearings come from finite, non-zero
//! coordinates, yet libm's general functions check every special case and
//! call out for the argument reduction first. These are the same operations
//! in the same order (the fdlibm kernels and reduction steps libm uses), so
//! the results are bit for bit libm's; any other argument goes to libm.
//! Tests compare the two on millions of arguments.
//!
//! The constants and kernels are fdlibm's, by way of musl and the `libm` crate:
//!
//! Copyright (C) 1993 by Sun Microsystems, Inc. All rights reserved.
//! Developed at SunPro, a Sun Microsystems, Inc. business. Permission to use,
//! copy, modify, and distribute this software is freely granted, provided
//! that this notice is preserved.

// The constants are spelled as fdlibm and libm spell them, so they can be checked against those.
#![allow(clippy::excessive_precision)]

const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// pi/2 in two parts: the first 33 bits, and the rest.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

const PI_LO: f64 = 1.224_646_799_147_353_177_2e-16;

/// atan(0.5), atan(1), atan(1.5) and atan(inf), each in a head and a tail.
const ATAN_HI: [f64; 4] = [
    4.636_476_090_008_060_935_15e-1,
    FRAC_PI_4,
    9.827_937_232_473_290_540_82e-1,
    FRAC_PI_2,
];
const ATAN_LO: [f64; 4] = [
    2.269_877_745_296_168_709_24e-17,
    3.061_616_997_868_383_017_93e-17,
    1.390_331_103_123_099_845_16e-17,
    6.123_233_995_736_766_035_87e-17,
];
const AT: [f64; 11] = [
    3.333_333_333_333_293_180_27e-1,
    -1.999_999_999_987_648_324_76e-1,
    1.428_571_427_250_346_637_11e-1,
    -1.111_111_040_546_235_578_80e-1,
    9.090_887_133_436_506_561_96e-2,
    -7.691_876_205_044_829_994_95e-2,
    6.661_073_137_387_531_206_69e-2,
    -5.833_570_133_790_573_486_45e-2,
    4.976_877_994_615_932_360_17e-2,
    -3.653_157_274_421_691_552_70e-2,
    1.628_582_011_536_578_236_23e-2,
];

/// sin(x + y) for |x + y| <= pi/4, where y is the tail of a reduced argument
/// (`tail`), or 0 for an argument that needed no reduction.
#[inline(always)]
fn k_sin(x: f64, y: f64, tail: bool) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    if tail {
        x - ((z * (0.5 * y - v * r) - y) - v * S1)
    } else {
        x + v * (S1 + z * r)
    }
}

/// cos(x + y) for |x + y| <= pi/4.
#[inline(always)]
fn k_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// `libm::sincos(x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let ix = (x.to_bits() >> 32) as u32 & 0x7fff_ffff;
    // 2^-27 sqrt(2) <= |x| <~ pi/4: no reduction.
    if (0x3e46_a09e..=0x3fe9_21fb).contains(&ix) {
        return (k_sin(x, 0.0, false), k_cos(x, 0.0));
    }
    // pi/4 <~ |x| <~ 5pi/4, away from multiples of pi/2 (where libm takes
    // more care over cancellation): one or two quarter turns off.
    if ix > 0x3fe9_21fb && ix <= 0x400f_6a7a && (ix & 0xfffff) != 0x921fb {
        let negative = x.is_sign_negative();
        let (n, y0, y1) = if ix <= 0x4002_d97c {
            if negative {
                let z = x + PIO2_1;
                let y0 = z + PIO2_1T;
                (-1, y0, (z - y0) + PIO2_1T)
            } else {
                let z = x - PIO2_1;
                let y0 = z - PIO2_1T;
                (1, y0, (z - y0) - PIO2_1T)
            }
        } else if negative {
            let z = x + 2.0 * PIO2_1;
            let y0 = z + 2.0 * PIO2_1T;
            (-2, y0, (z - y0) + 2.0 * PIO2_1T)
        } else {
            let z = x - 2.0 * PIO2_1;
            let y0 = z - 2.0 * PIO2_1T;
            (2, y0, (z - y0) - 2.0 * PIO2_1T)
        };
        let (s, c) = (k_sin(y0, y1, true), k_cos(y0, y1));
        return match n & 3 {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        };
    }
    libm::sincos(x)
}

/// `libm::atan2(y, x)`.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (xb, yb) = (x.to_bits(), y.to_bits());
    let (ix, iy) = ((xb >> 32) as u32 & 0x7fff_ffff, (yb >> 32) as u32 & 0x7fff_ffff);
    // Finite and non-zero, x not exactly 1, and |y/x| within 2^+-64 of 1.
    let finite = ix < 0x7ff0_0000 && iy < 0x7ff0_0000;
    let non_zero = xb << 1 != 0 && yb << 1 != 0;
    let ratio_ok = iy <= ix + (64 << 20) && ix <= iy + (64 << 20);
    if !(finite && non_zero && ratio_ok) || x == 1.0 {
        return libm::atan2(y, x);
    }
    let z = atan_of_ratio((y / x).abs());
    match (y.is_sign_negative(), x.is_sign_negative()) {
        (false, false) => z,
        (true, false) => -z,
        (false, true) => PI - (z - PI_LO),
        (true, true) => (z - PI_LO) - PI,
    }
}

/// `libm::atan(t)` for 0 < t < 2^66, as [`atan2`] calls it.
#[inline(always)]
fn atan_of_ratio(t: f64) -> f64 {
    let it = (t.to_bits() >> 32) as u32;
    // Reduce to |t| < 7/16 around the nearest of 0, 0.5, 1, 1.5 and infinity.
    let (t, at) = if it < 0x3fdc_0000 {
        if it < 0x3e40_0000 {
            return t; // t < 2^-27: atan(t) rounds to t
        }
        (t, None)
    } else if it < 0x3fe6_0000 {
        ((2.0 * t - 1.0) / (2.0 + t), Some(0))
    } else if it < 0x3ff3_0000 {
        ((t - 1.0) / (t + 1.0), Some(1))
    } else if it < 0x4003_8000 {
        ((t - 1.5) / (1.0 + 1.5 * t), Some(2))
    } else {
        (-1.0 / t, Some(3))
    };
    let z = t * t;
    let w = z * z;
    // The odd and even halves of the series, as fdlibm sums them.
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    match at {
        None => t - t * (s1 + s2),
        Some(k) => ATAN_HI[k] - (t * (s1 + s2) - ATAN_LO[k] - t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    /// Arguments libm treats specially, and ones at each branch's edges.
    fn edges() -> Vec<f64> {
        let mut v = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1e-300,
            5e-324,
            1e300,
        ];
        for k in -8..=8 {
            let q = f64::from(k) * std::f64::consts::FRAC_PI_4;
            for d in [-1e-12, -1e-15, 0.0, 1e-15, 1e-12] {
                v.push(q + d);
                v.push(f64::from_bits((q + d).to_bits().wrapping_add(1)));
            }
        }
        for bits in [0x3e46_a09e_u64, 0x3fe9_21fb, 0x4002_d97c, 0x400f_6a7a, 0x4000_921f] {
            for low in [0u64, 1, 0xffff_ffff] {
                let b = bits << 32 | low;
                v.extend([f64::from_bits(b), -f64::from_bits(b)]);
            }
        }
        v
    }

    #[test]
    fn sin_cos_is_libms_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        let mut args = edges();
        args.extend((0..1_000_000).map(|_| rng.random_range(-4.0..4.0)));
        args.extend((0..100_000).map(|_| rng.random_range(-1e6..1e6)));
        args.extend((0..100_000).map(|_| f64::from_bits(rng.random())));
        for x in args {
            let (s, c) = sin_cos(x);
            let (ls, lc) = libm::sincos(x);
            assert!(
                same(s, ls) && same(c, lc),
                "sin_cos({x:e}) = ({s:e}, {c:e}), libm ({ls:e}, {lc:e})"
            );
        }
    }

    #[test]
    fn atan2_is_libms_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
        let edges = edges();
        let mut pairs: Vec<(f64, f64)> = edges.iter().flat_map(|&y| edges.iter().map(move |&x| (y, x))).collect();
        pairs.extend((0..1_000_000).map(|_| (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0))));
        pairs.extend((0..100_000).map(|_| (f64::from_bits(rng.random()), f64::from_bits(rng.random()))));
        pairs.extend((0..100_000).map(|_| (rng.random_range(-1e-3..1e-3), rng.random_range(-1e3..1e3))));
        for (y, x) in pairs {
            let (a, b) = (atan2(y, x), libm::atan2(y, x));
            assert!(same(a, b), "atan2({y:e}, {x:e}) = {a:e}, libm {b:e}");
        }
    }
}
