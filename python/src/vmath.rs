//! `sin` and `cos` over a block of values, in code the compiler vectorises.
//!
//! On most laws with a trigonometric term, the C library's `sin` and `cos` (one value per
//! call, with branches on the argument) are most of the time `Law.control` takes. Here
//! both are one branch-free computation per value: the argument is reduced by π/2 in
//! three parts (Cody and Waite), and minimax polynomials on [-π/4, π/4] (the
//! coefficients of Cephes' `sin.c`, S. L. Moshier) give the sine and the cosine of the
//! rest; the quadrant picks one of them and the sign. That is within 2 units in the last
//! place of the C library, and within 1e-24 of it near the zeros of `sin` and `cos`, for
//! `|x| <= VECTOR_RANGE`; `python/tests/test_eval.py` checks these bounds against Python's
//! `math.sin` and `math.cos`. Every other argument (larger, infinite, NaN) goes to the C
//! library, so those values are the generated code's.
//!
//! The same operations run for every value, so a value does not depend on where it is in
//! the block, nor on whether the loop was vectorised.

// The constants keep the digits they are published with.
#![allow(clippy::excessive_precision)]

/// The arguments computed here, `|x| <= VECTOR_RANGE`. Up to there `round(|x| 2/π)` has
/// at most 16 bits, so its product with the first part of π/2 (25 bits) is exact and the
/// reduced argument loses at most about 1e-19 (absolute).
pub const VECTOR_RANGE: f64 = 65536.0;

/// 1.5 · 2^52: adding it to a non-negative number below 2^51 rounds the number to an
/// integer (to even on ties) and leaves that integer in the low bits of the sum.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// π/2 in three parts: `PIO2_1` has 25 significant bits and `PIO2_2` 24, `PIO2_1 + PIO2_2 + PIO2_3` is
/// π/2 to about 2^-110.
const PIO2_1: f64 = 1.570_796_310_901_641_845_703_125;
const PIO2_2: f64 = 1.589_325_471_229_585_673_428_0e-8;
const PIO2_3: f64 = 6.123_233_995_736_765_886_130_3e-17;

/// sin(r) = r + r^3 (S0 + S1 r^2 + ... + S5 r^10) on [-π/4, π/4].
const SIN: [f64; 6] = [
    -1.666_666_666_666_663_072_95e-1,
    8.333_333_333_322_118_588_78e-3,
    -1.984_126_982_958_953_859_96e-4,
    2.755_731_362_138_572_452_13e-6,
    -2.505_074_776_285_780_728_66e-8,
    1.589_623_015_765_465_680_60e-10,
];

/// cos(r) = 1 - r^2/2 + r^4 (C0 + C1 r^2 + ... + C5 r^10) on [-π/4, π/4].
const COS: [f64; 6] = [
    4.166_666_666_666_659_292_18e-2,
    -1.388_888_888_887_305_641_16e-3,
    2.480_158_728_885_170_453_48e-5,
    -2.755_731_417_929_673_881_12e-7,
    2.087_570_084_197_473_167_78e-9,
    -1.135_853_652_138_768_173_00e-11,
];

const SIGN: u64 = 1 << 63;

/// Which of the two functions.
#[derive(Clone, Copy, Debug)]
pub enum Trig {
    Sin,
    Cos,
}

/// `dst[i] = f(src[i])`.
#[inline(always)]
pub fn apply(f: Trig, src: &[f64], dst: &mut [f64]) {
    match f {
        Trig::Sin => dst
            .iter_mut()
            .zip(src)
            .for_each(|(d, &x)| *d = reduced::<false>(x)),
        Trig::Cos => dst
            .iter_mut()
            .zip(src)
            .for_each(|(d, &x)| *d = reduced::<true>(x)),
    }
    // Rare: the arguments outside the range, infinities and NaN.
    for (d, &x) in dst.iter_mut().zip(src) {
        if x.is_nan() || x.abs() > VECTOR_RANGE {
            *d = match f {
                Trig::Sin => x.sin(),
                Trig::Cos => x.cos(),
            };
        }
    }
}

/// sin(x), or cos(x) when `COSINE`, for `|x| <= VECTOR_RANGE` (meaningless beyond).
#[inline(always)]
fn reduced<const COSINE: bool>(x: f64) -> f64 {
    let xa = x.abs();
    let t = xa * std::f64::consts::FRAC_2_PI + ROUND;
    // The quadrant: the low bits of round(|x| 2/π).
    let q = t.to_bits();
    let n = t - ROUND;
    let r = ((xa - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;
    let r2 = r * r;
    let s = r + r * r2 * horner(r2, &SIN);
    let c = (1.0 - 0.5 * r2) + r2 * r2 * horner(r2, &COS);
    let odd = q & 1 == 1;
    let (value, sign) = if COSINE {
        // cos(|x|): quadrants 0..3 give c, -s, -c, s.
        (if odd { s } else { c }, (q.wrapping_add(1) & 2) << 62)
    } else {
        // sin(|x|) gives s, c, -s, -c, and sin(-x) = -sin(x).
        (
            if odd { c } else { s },
            ((q & 2) << 62) ^ (x.to_bits() & SIGN),
        )
    };
    f64::from_bits(value.to_bits() ^ sign)
}

#[inline(always)]
fn horner(x: f64, p: &[f64; 6]) -> f64 {
    p[0] + x * (p[1] + x * (p[2] + x * (p[3] + x * (p[4] + x * p[5]))))
}
