//! Numbers in messages (as TOML spells them) and in the design (exact rationals), and the
//! checks every number key shares.

use num_bigint::BigInt;
use num_traits::Zero;

use super::super::file::Number;
use super::Validator;
use crate::error::{Error, Result};
use crate::expr::parse::decimal_value;
use crate::expr::Rational;

/// A number as TOML spells it (`nan`, `inf`, `-inf`, `0.1`, `3`).
pub(super) fn toml_number(x: f64) -> String {
    if x.is_nan() {
        "nan".to_string()
    } else if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if x != 0.0 && !(1e-4..1e15).contains(&x.abs()) {
        // Positional notation would spell out every zero (`1e-12`, `1e300`).
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The exact value of a finite TOML number: integers exactly, floats by their shortest
/// decimal representation (so `0.1` is `1/10`).
pub(super) fn exact(n: Number) -> Rational {
    match n {
        Number::Int(i) => Rational::from_integer(BigInt::from(i)),
        // Rust prints finite floats in positional notation with the fewest digits that
        // round-trip, so the decimal string is the number the user wrote; having no
        // exponent, it is never out of range.
        Number::Float(x) => decimal_value(&format!("{x}")).unwrap_or_else(|_| Rational::zero()),
    }
}

impl Validator<'_> {
    /// `value` must be finite.
    pub(super) fn check_finite(&self, key: &str, what: &str, value: f64) -> Result<()> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(Error::invalid(
                self.at(key),
                format!(
                    "{what} must be a finite number, found {}",
                    toml_number(value)
                ),
            ))
        }
    }

    /// `value` must be positive and finite.
    pub(super) fn check_positive(&self, key: &str, what: &str, value: f64) -> Result<()> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(Error::invalid(
                self.at(key),
                format!(
                    "{what} must be a positive finite number, found {}",
                    toml_number(value)
                ),
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_values_are_the_shortest_decimals() {
        let r = |p: i64, q: i64| Rational::new(BigInt::from(p), BigInt::from(q));
        assert_eq!(exact(Number::Float(0.1)), r(1, 10));
        assert_eq!(exact(Number::Float(-2.5)), r(-5, 2));
        assert_eq!(exact(Number::Float(1e-3)), r(1, 1000));
        assert_eq!(exact(Number::Float(9.81)), r(981, 100));
        assert_eq!(exact(Number::Int(3)), r(3, 1));
        assert_eq!(
            exact(Number::Float(6.02e23)),
            Rational::from_integer("602000000000000000000000".parse().unwrap())
        );
    }
}
