//! Exact rational arithmetic for the constants of the arena: machine-integer fast paths
//! with the values and representations `num-rational` gives, the coefficient a product
//! folds, and the powers and function values that fold to rationals.

use std::cmp::Ordering;

use num_bigint::BigInt;
use num_traits::{One, Signed, ToPrimitive, Zero};

use super::{Func, Rational};

/// `(numerator, denominator)` of `r` when both fit in an `i64` (the denominator of a
/// reduced rational is positive): the common case, computed with machine integers below.
fn small_parts(r: &Rational) -> Option<(i64, i64)> {
    Some((r.numer().to_i64()?, r.denom().to_i64()?))
}

/// `n / d` (`d > 0`, `n != 0`) divided by their gcd: in 64-bit arithmetic when both fit
/// (128-bit division is a slow library call), else in 128-bit.
fn reduce_i128(n: i128, d: i128) -> (i128, i128) {
    if let (Ok(n64), Ok(d64)) = (i64::try_from(n), i64::try_from(d)) {
        let g = num_integer::Integer::gcd(&n64.unsigned_abs(), &d64.unsigned_abs()) as i64;
        return (i128::from(n64 / g), i128::from(d64 / g));
    }
    let g = num_integer::Integer::gcd(&n.unsigned_abs(), &d.unsigned_abs()) as i128;
    (n / g, d / g)
}

/// The reduced rational `n / d` for `d > 0`, or `None` when a part does not fit in `i128`
/// after reduction (the caller then uses the arbitrary-precision path). The value and its
/// representation are exactly those `num-rational` gives (sign on the numerator, parts
/// coprime, `0` as `0/1`).
fn reduced_from_i128(n: i128, d: i128) -> Option<Rational> {
    debug_assert!(d > 0);
    if n == 0 {
        return Some(Rational::zero());
    }
    let (n, d) = reduce_i128(n, d);
    Some(Rational::new_raw(BigInt::from(n), BigInt::from(d)))
}

/// `a + b` with machine integers when every part fits in an `i64`.
fn add_small(a: &Rational, b: &Rational) -> Option<Rational> {
    let (an, ad) = small_parts(a)?;
    let (bn, bd) = small_parts(b)?;
    let (an, ad, bn, bd) = (
        i128::from(an),
        i128::from(ad),
        i128::from(bn),
        i128::from(bd),
    );
    if ad == bd {
        return reduced_from_i128(an.checked_add(bn)?, ad);
    }
    let n = an.checked_mul(bd)?.checked_add(bn.checked_mul(ad)?)?;
    reduced_from_i128(n, ad.checked_mul(bd)?)
}

/// `a * b` with machine integers when every part fits in an `i64`.
fn mul_small(a: &Rational, b: &Rational) -> Option<Rational> {
    let (an, ad) = small_parts(a)?;
    let (bn, bd) = small_parts(b)?;
    let n = i128::from(an).checked_mul(i128::from(bn))?;
    reduced_from_i128(n, i128::from(ad).checked_mul(i128::from(bd))?)
}

/// `acc += r`. Integers skip the reduction `num-rational` runs after every operation: its
/// binary gcd takes time quadratic in the bits even against a denominator of 1, which was
/// 90 % of expanding a power of a sum with a 10-digit coefficient. Parts that fit in an
/// `i64` are added with machine integers (the same reduced result).
fn add_assign_exact(acc: &mut Rational, r: &Rational) {
    if let Some(v) = add_small(acc, r) {
        *acc = v;
    } else if acc.is_integer() && r.is_integer() {
        *acc = Rational::from_integer(acc.numer() + r.numer());
    } else {
        *acc += r;
    }
}

/// `acc *= r`, with the same shortcuts as [`add_assign_exact`].
fn mul_assign_exact(acc: &mut Rational, r: &Rational) {
    if let Some(v) = mul_small(acc, r) {
        *acc = v;
    } else if acc.is_integer() && r.is_integer() {
        *acc = Rational::from_integer(acc.numer() * r.numer());
    } else {
        *acc *= r;
    }
}

/// A product's rational coefficient while [`Pool::mul`] folds it: machine integers while
/// the reduced parts fit in an `i64` (no allocation), else a [`Rational`]; the value is
/// exactly the one `num-rational` computes.
#[derive(Clone)]
pub(super) enum Coeff {
    /// `numerator / denominator`, reduced, denominator positive.
    Small(i64, i64),
    /// Any other value.
    Big(Rational),
}

impl Coeff {
    pub(super) const ONE: Coeff = Coeff::Small(1, 1);
    pub(super) const ZERO: Coeff = Coeff::Small(0, 1);

    pub(super) fn add_assign(&mut self, r: &Rational) {
        self.combine(
            r,
            |n, d, rn, rd| {
                if d == rd {
                    (n + rn, d)
                } else {
                    (n * rd + rn * d, d * rd)
                }
            },
            add_assign_exact,
        );
    }

    pub(super) fn mul_assign(&mut self, r: &Rational) {
        self.combine(r, |n, d, rn, rd| (n * rn, d * rd), mul_assign_exact);
    }

    /// `self ∘ r`: `small` on the parts in 128 bits (they come from `i64`s, so it cannot
    /// overflow) while both sides are small and the reduced result fits in `i64`s again,
    /// else `exact` on rationals.
    fn combine(
        &mut self,
        r: &Rational,
        small: impl Fn(i128, i128, i128, i128) -> (i128, i128),
        exact: fn(&mut Rational, &Rational),
    ) {
        if let (Coeff::Small(n, d), Some((rn, rd))) = (&*self, small_parts(r)) {
            let (num, den) = small(
                i128::from(*n),
                i128::from(*d),
                i128::from(rn),
                i128::from(rd),
            );
            if num == 0 {
                *self = Coeff::ZERO;
                return;
            }
            let (num, den) = reduce_i128(num, den);
            if let (Ok(num), Ok(den)) = (i64::try_from(num), i64::try_from(den)) {
                *self = Coeff::Small(num, den);
                return;
            }
        }
        let mut acc = std::mem::replace(self, Coeff::ONE).into_rational();
        exact(&mut acc, r);
        *self = Coeff::Big(acc);
    }

    pub(super) fn is_zero(&self) -> bool {
        match self {
            Coeff::Small(n, _) => *n == 0,
            Coeff::Big(r) => r.is_zero(),
        }
    }

    pub(super) fn is_one(&self) -> bool {
        match self {
            Coeff::Small(n, d) => *n == 1 && *d == 1,
            Coeff::Big(r) => r.is_one(),
        }
    }

    pub(super) fn into_rational(self) -> Rational {
        match self {
            Coeff::Small(n, d) => Rational::new_raw(BigInt::from(n), BigInt::from(d)),
            Coeff::Big(r) => r,
        }
    }
}

/// The order of two rationals: `num-rational`'s `cmp` (a continued-fraction walk with
/// divisions), with a cross-multiplication in `i128` when every part fits in an `i64`.
pub(crate) fn cmp_rational(a: &Rational, b: &Rational) -> Ordering {
    match (small_parts(a), small_parts(b)) {
        (Some((an, ad)), Some((bn, bd))) => {
            // Denominators are positive, so the cross products compare like the values.
            (i128::from(an) * i128::from(bd)).cmp(&(i128::from(bn) * i128::from(ad)))
        }
        _ => a.cmp(b),
    }
}

pub(super) fn rat(n: i64) -> Rational {
    Rational::from_integer(BigInt::from(n))
}

/// The largest constant (in bits of numerator plus denominator) that folding a power of
/// a rational may produce. `1e1000^1000` would need 3.3 million bits, and every later
/// operation on it (coefficients of derivatives, the zero test, printing) would pay for
/// them; such a power stays a symbolic `Pow` node instead, which every consumer handles.
pub const FOLD_MAX_BITS: u64 = 1_024;

/// `b^k` for an integer `k` when the result stays within [`FOLD_MAX_BITS`]; `None` for
/// `0^k` with `k < 0` and for results that would be too large to fold.
pub fn rational_powi(b: &Rational, k: &BigInt) -> Option<Rational> {
    if k.is_zero() {
        return Some(Rational::one());
    }
    if b.is_zero() {
        return k.is_positive().then(Rational::zero);
    }
    if b.abs().is_one() {
        let odd = num_integer::Integer::is_odd(k);
        return Some(if b.is_negative() && odd {
            -Rational::one()
        } else {
            Rational::one()
        });
    }
    // |b|^k has about k*bits(b) bits. A reciprocal is never larger than `b` itself, and
    // must fold whatever its size: the printed `p/q` of a folded constant parses back
    // through `q^-1`.
    let bits = b.numer().bits() + b.denom().bits() - 1;
    let k_abs = k.abs().to_u64().filter(|&a| a <= u64::from(u32::MAX))?;
    if k_abs > 1 && bits.saturating_mul(k_abs) > FOLD_MAX_BITS {
        return None;
    }
    let k_abs = u32::try_from(k_abs).ok()?;
    let p = num_traits::pow::Pow::pow(b, k_abs);
    Some(if k.is_negative() { p.recip() } else { p })
}

/// `b^r` when it is rational: integer `r` (bounded so constants stay small, see
/// [`FOLD_MAX_BITS`]), or a rational `r = p/q` with `b` a perfect `q`-th power.
pub(super) fn rational_pow(b: &Rational, r: &Rational) -> Option<Rational> {
    if r.is_integer() {
        return rational_powi(b, &r.to_integer());
    }
    if !b.is_positive() {
        return None;
    }
    let q = r.denom().to_u32()?;
    if q > 64 {
        return None;
    }
    let root = |n: &BigInt| -> Option<BigInt> {
        let c = n.nth_root(q);
        (num_traits::pow::Pow::pow(&c, q) == *n).then_some(c)
    };
    let base = Rational::new(root(b.numer())?, root(b.denom())?);
    rational_powi(&base, r.numer())
}

/// Exact values of functions at rational points, where they are rational.
pub(super) fn fold_call(f: Func, v: &Rational) -> Option<Rational> {
    let zero = v.is_zero();
    match f {
        Func::Sin | Func::Tan | Func::Asin | Func::Atan | Func::Sinh | Func::Tanh if zero => {
            Some(Rational::zero())
        }
        Func::Cos | Func::Cosh | Func::Exp if zero => Some(Rational::one()),
        Func::Log if v.is_one() => Some(Rational::zero()),
        Func::Acos if v.is_one() => Some(Rational::zero()),
        Func::Abs => Some(v.abs()),
        Func::Sign => Some(if zero {
            Rational::zero()
        } else {
            rat(if v.is_positive() { 1 } else { -1 })
        }),
        _ => None,
    }
}

#[cfg(test)]
mod rational_fast_path_tests {
    use super::*;
    use crate::expr::Pool;

    /// Reduced rationals whose parts span the 64-bit boundary the fast paths test against.
    fn samples() -> Vec<Rational> {
        let ints: Vec<i64> = vec![
            0,
            1,
            -1,
            2,
            -3,
            7,
            10,
            -100,
            1 << 31,
            -(1 << 40),
            1 << 62,
            i64::MAX,
            i64::MIN + 1,
            i64::MIN,
        ];
        let mut out = Vec::new();
        for &n in &ints {
            for &d in ints.iter().filter(|&&d| d > 0) {
                out.push(Rational::new(BigInt::from(n), BigInt::from(d)));
            }
        }
        out.push(Rational::new(BigInt::from(u64::MAX) * 3, BigInt::from(7)));
        out
    }

    fn same(a: &Rational, b: &Rational) -> bool {
        a.numer() == b.numer() && a.denom() == b.denom()
    }

    #[test]
    fn machine_integer_arithmetic_gives_num_rationals_values_and_parts() {
        let xs = samples();
        for a in &xs {
            for b in &xs {
                if let Some(s) = add_small(a, b) {
                    assert!(same(&s, &(a + b)), "{a} + {b}");
                }
                if let Some(p) = mul_small(a, b) {
                    assert!(same(&p, &(a * b)), "{a} * {b}");
                }
                let (mut s, mut p) = (a.clone(), a.clone());
                add_assign_exact(&mut s, b);
                mul_assign_exact(&mut p, b);
                assert!(same(&s, &(a + b)) && same(&p, &(a * b)), "{a}, {b}");
                assert_eq!(cmp_rational(a, b), a.cmp(b), "{a} <=> {b}");
                let mut c = Coeff::ONE;
                c.mul_assign(a);
                c.mul_assign(b);
                assert!(same(&c.into_rational(), &(a * b)), "coeff {a} * {b}");
                let mut c = Coeff::ZERO;
                c.add_assign(a);
                c.add_assign(b);
                let sum = a + b;
                assert_eq!(c.is_zero(), sum.is_zero());
                assert_eq!(c.is_one(), sum.is_one());
                assert!(same(&c.into_rational(), &sum), "coeff {a} + {b}");
            }
        }
    }

    #[test]
    fn constants_are_hash_consed_by_value() {
        let mut p = Pool::new();
        let half = p.num(Rational::new(BigInt::from(2), BigInt::from(4)));
        assert_eq!(half, p.frac(1, 2));
        assert_eq!(p.frac(-3, -6), half);
        assert_eq!(p.int(1), p.one());
        assert_eq!(p.frac(-4, 4), p.int(-1));
    }
}
