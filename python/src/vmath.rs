//! `sin` and `cos` over a block of values, four at a time.
//!
//! On most laws with a trigonometric term, the calls to the C library's `sin` and `cos`
//! (one value per call) are most of the time `Law.control` takes. Here they are computed
//! with `wide`'s `f64x4::sin_cos` (Agner Fog's vector class library: the argument reduced
//! by π/2 in three parts, then minimax polynomials), which agrees with the C library to a
//! few units in the last place for the arguments it is given (see [`VECTOR_RANGE`]).
//! Every other argument (large, infinite, NaN) goes to the C library, so the edge cases
//! are the generated code's. `python/tests/test_eval.py` bounds the difference from
//! Python's `math.sin` and `math.cos`.

use wide::f64x4;

/// The arguments `|x| <= VECTOR_RANGE` are computed four at a time. Up to there the
/// three-part reduction by π/2 loses at most about 1e-19 (absolute) in the reduced
/// argument; beyond it the error would grow with `|x|`.
pub const VECTOR_RANGE: f64 = 65536.0;

/// Which of the two functions.
#[derive(Clone, Copy, Debug)]
pub enum Trig {
    Sin,
    Cos,
}

impl Trig {
    fn libm(self, x: f64) -> f64 {
        match self {
            Trig::Sin => x.sin(),
            Trig::Cos => x.cos(),
        }
    }
}

/// `dst[i] = f(src[i])`. Each value is computed the same way wherever it is in the
/// block (the last, partial group of four is padded), so one state evaluated alone gives
/// the value it has in an array.
pub fn apply(f: Trig, src: &[f64], dst: &mut [f64]) {
    let mut src4 = src.chunks_exact(4);
    let mut dst4 = dst.chunks_exact_mut(4);
    for (s, d) in (&mut src4).zip(&mut dst4) {
        four(f, [s[0], s[1], s[2], s[3]], d);
    }
    let (s, d) = (src4.remainder(), dst4.into_remainder());
    if !s.is_empty() {
        let mut x = [0.0; 4];
        x[..s.len()].copy_from_slice(s);
        let mut y = [0.0; 4];
        four(f, x, &mut y);
        d.copy_from_slice(&y[..s.len()]);
    }
}

/// `d[i] = f(x[i])` for four values.
#[inline]
fn four(f: Trig, x: [f64; 4], d: &mut [f64]) {
    let (sin, cos) = f64x4::from(x).sin_cos();
    let y = match f {
        Trig::Sin => sin,
        Trig::Cos => cos,
    };
    d.copy_from_slice(&y.to_array());
    // Rare: the arguments outside the range, infinities and NaN.
    for (d, &x) in d.iter_mut().zip(&x) {
        if x.is_nan() || x.abs() > VECTOR_RANGE {
            *d = f.libm(x);
        }
    }
}
