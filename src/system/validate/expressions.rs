//! The expression keys: `[dynamics]`, `[controller] reference` and `[simulation]
//! setpoint`, each parsed, checked for the names it may use, and refused when it divides
//! by zero or has a constant beyond `f64`.

use indexmap::IndexMap;
use num_bigint::BigInt;
use num_traits::Signed;

use super::super::Reference;
use super::deserialize::join_key;
use super::names::{list, numbered};
use super::{Scope, Validator};
use crate::error::{Error, Result};
use crate::expr::parse::{parse_spanned, Parsed};
use crate::expr::{ExprId, Func, Node, Pool, Rational};

/// The expansion bound of the zero-denominator test (beyond it the test is skipped).
const DENOMINATOR_TEST_TERMS: usize = 5_000;

impl Validator<'_> {
    /// `what` (the expression at `key`) must not divide by zero: by a literal `0`, or by a
    /// denominator that is identically zero (`1/(x - x)` cancels in parsing, `1/((x + 1)^2 -
    /// x^2 - 2*x - 1)` only after expansion). Such an expression is undefined everywhere, and
    /// the design's rational arithmetic cannot represent it.
    fn check_denominators(&mut self, key: &str, what: &str, parsed: &Parsed) -> Result<()> {
        // The denominators as written first, at their columns; then those of the canonical
        // form (a negative power, or one that folding made), at the key.
        for d in &parsed.denominators {
            let zero = self.pool.is_zero(d.id)
                || self.pool.is_identically_zero(d.id, DENOMINATOR_TEST_TERMS) == Some(true);
            if zero {
                let message = if self.pool.is_zero(d.id) {
                    format!("{what} divides by zero")
                } else {
                    format!(
                        "{what} divides by {}, which is identically zero",
                        self.pool.display(d.id)
                    )
                };
                return Err(Error::invalid(self.at(key).at_column(d.column), message));
            }
        }
        // Children come first, so an inner zero denominator is found before the outer ones
        // whose test would have to divide by it.
        for id in self.pool.reachable(&[parsed.id]) {
            let &Node::Pow(base, exponent) = &self.pool[id] else {
                continue;
            };
            if !self.pool.as_num(exponent).is_some_and(Signed::is_negative) {
                continue;
            }
            if self.pool.is_zero(base) {
                return Err(Error::invalid(
                    self.at(key),
                    format!("{what} divides by zero"),
                ));
            }
            if self.pool.is_identically_zero(base, DENOMINATOR_TEST_TERMS) == Some(true) {
                return Err(Error::invalid(
                    self.at(key),
                    format!(
                        "{what} divides by {}, which is identically zero",
                        self.pool.display(base)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Every constant of `what` (the expression at `key`) must be a finite f64, and one that
    /// is not exactly 0 must not round to 0: first every symbol-free subexpression as written
    /// (reported at its column), then every symbol-free node of the canonical expression
    /// (constants that folding creates, such as `1e300*x*1e300`), which is what code
    /// generation folds to `f64` literals. `1e400`, `exp(exp(100))`, `log(0)`, `sqrt(-1)`,
    /// `acos(2)`, `(-8)^(1/3)` and `1e-400` are refused; the design and the generated code
    /// would otherwise compute with `inf`, `NaN` or a lost factor.
    fn check_constants(&mut self, key: &str, what: &str, parsed: &Parsed) -> Result<()> {
        let pool = &self.pool;
        let mut roots: Vec<(ExprId, Option<usize>)> = parsed
            .constants
            .iter()
            .map(|c| (c.id, Some(c.column)))
            .collect();
        let written: std::collections::HashSet<ExprId> = roots.iter().map(|r| r.0).collect();
        // Symbol-free nodes of the canonical form (children come first).
        let nodes = pool.reachable(&[parsed.id]);
        let mut constant = std::collections::HashSet::new();
        for &id in &nodes {
            let c = match &pool[id] {
                Node::Sym(_) => false,
                Node::Num(_) | Node::Pi => true,
                _ => pool.children(id).iter().all(|k| constant.contains(k)),
            };
            if c {
                constant.insert(id);
                if !written.contains(&id) {
                    roots.push((id, None));
                }
            }
        }
        let ids: Vec<ExprId> = roots.iter().map(|r| r.0).collect();
        let values = pool.eval_many(&ids, &[]);
        for (&(id, column), &v) in roots.iter().zip(&values) {
            let problem = if v.is_nan() {
                "is undefined (it evaluates to NaN in f64)"
            } else if v == f64::INFINITY {
                "is beyond the range of f64 (it evaluates to inf)"
            } else if v.is_infinite() {
                "is beyond the range of f64 (it evaluates to -inf)"
            } else if v == 0.0 && !pool.is_zero(id) {
                "is not 0 but rounds to 0 in f64"
            } else {
                continue;
            };
            let hint = if v.is_nan() || matches!(&pool[id], Node::Call(Func::Log, _)) {
                "log needs a positive argument, sqrt and non-integer powers a non-negative base, asin and acos an argument in [-1, 1]"
            } else {
                "every constant must be within the range of f64 (magnitudes about 1e-308 to 1e308); rescale the states, the input or the parameters"
            };
            let mut location = self.at(key);
            location.column = column;
            return Err(Error::invalid_hint(
                location,
                format!(
                    "{what} has the constant {}, which {problem}",
                    constant_text(pool, id)
                ),
                hint,
            ));
        }
        Ok(())
    }

    /// Parses the expression at `key`, mapping syntax errors to the key and column.
    fn parse(&mut self, key: &str, src: &str, empty: &str, empty_hint: &str) -> Result<Parsed> {
        if src.trim().is_empty() {
            return Err(Error::invalid_hint(self.at(key), empty, empty_hint));
        }
        parse_spanned(&mut self.pool, src)
            .map_err(|e| Error::invalid(self.at(key).at_column(e.column), e.message))
    }

    /// The `[dynamics]` table: one equation per state, nothing else, each mentioning only
    /// states, the input, parameters and `t`. Returned in state order.
    pub(super) fn dynamics(
        &mut self,
        table: &IndexMap<String, String>,
        input: &str,
        states: &[&str],
        params: &[&str],
    ) -> Result<(Vec<ExprId>, Vec<String>)> {
        if let Some(extra) = table.keys().find(|k| !states.contains(&k.as_str())) {
            return Err(Error::invalid_hint(
                self.at(join_key("dynamics", extra)),
                format!("'{extra}' is not a state, so it cannot have an equation"),
                format!(
                    "[dynamics] has one equation per state: {}",
                    states.join(", ")
                ),
            ));
        }
        let scope = Scope {
            states,
            input: Some(input),
            parameters: params,
        };
        let mut exprs = Vec::with_capacity(states.len());
        let mut sources = Vec::with_capacity(states.len());
        for s in states {
            let Some(src) = table.get(*s) else {
                return Err(Error::invalid_hint(
                    self.at("dynamics"),
                    format!("the equation of state '{s}' is missing"),
                    format!("add {s} = \"...\" (the right-hand side of d({s})/dt) to [dynamics]"),
                ));
            };
            let key = join_key("dynamics", s);
            let parsed = self.parse(
                &key,
                src,
                &format!("the equation of {s} is empty"),
                &format!("write the right-hand side of d({s})/dt, e.g. {s} = \"0\""),
            )?;
            if let Some(bad) = parsed.idents.iter().find(|i| !scope.allows(&i.name)) {
                let name = &bad.name;
                let (message, hint) = if numbered(name, "k")
                    .is_some_and(|i| (1..=states.len()).contains(&i))
                {
                    (
                        format!("the equation of {s} uses the gain '{name}'"),
                        "gains k1..kn belong to the control law; declare plant constants in [parameters] under other names"
                            .to_string(),
                    )
                } else {
                    (
                        format!("the equation of {s} uses the unknown identifier '{name}'"),
                        format!(
                            "dynamics may use the states ({}), the input {input}, the parameters ({}) and t",
                            states.join(", "),
                            list(params)
                        ),
                    )
                };
                return Err(Error::invalid_hint(
                    self.at(&key).at_column(bad.column),
                    message,
                    hint,
                ));
            }
            self.check_denominators(&key, &format!("the equation of {s}"), &parsed)?;
            self.check_constants(&key, &format!("the equation of {s}"), &parsed)?;
            exprs.push(parsed.id);
            sources.push(src.clone());
        }
        Ok((exprs, sources))
    }

    /// `[controller] reference`: `"external"` or an expression in `t` and parameters.
    pub(super) fn reference(&mut self, src: &str, params: &[&str]) -> Result<Reference> {
        let key = "controller.reference";
        if self.external {
            let yr = (0..=self.n)
                .map(|i| self.pool.symbol(&format!("yr{i}")))
                .collect();
            return Ok(Reference::External { yr });
        }
        let parsed = self.parse(
            key,
            src,
            "the reference is empty",
            "use \"0\" to regulate the first state to zero, or \"external\" to feed the reference at run time",
        )?;
        let scope = Scope {
            states: &[],
            input: None,
            parameters: params,
        };
        if let Some(bad) = parsed.idents.iter().find(|i| !scope.allows(&i.name)) {
            let name = &bad.name;
            let hint = if name.eq_ignore_ascii_case("external") {
                "did you mean \"external\"?".to_string()
            } else {
                format!("the parameters are: {}; use \"external\" for a reference known only at run time", list(params))
            };
            return Err(Error::invalid_hint(
                self.at(key).at_column(bad.column),
                format!("the reference uses '{name}', but it may depend only on t and parameters"),
                hint,
            ));
        }
        self.check_denominators(key, "the reference", &parsed)?;
        self.check_constants(key, "the reference", &parsed)?;
        Ok(Reference::Expr(parsed.id))
    }

    /// `[simulation] setpoint`: an expression in `t` and parameters, only with a reference
    /// filter (which turns it into the external reference).
    pub(super) fn setpoint(&mut self, src: &str, params: &[&str], filter: bool) -> Result<ExprId> {
        let key = "simulation.setpoint";
        if !filter {
            return Err(Error::invalid_hint(
                self.at(key),
                "a setpoint needs a [controller] reference_filter",
                "the setpoint is fed through the reference filter to produce the external reference; add reference_filter = { bandwidth = ... } (with reference = \"external\")",
            ));
        }
        let parsed = self.parse(
            key,
            src,
            "the setpoint is empty",
            "write the setpoint as an expression in t, e.g. \"1\" for a unit step",
        )?;
        let scope = Scope {
            states: &[],
            input: None,
            parameters: params,
        };
        if let Some(bad) = parsed.idents.iter().find(|i| !scope.allows(&i.name)) {
            return Err(Error::invalid_hint(
                self.at(key).at_column(bad.column),
                format!(
                    "the setpoint uses '{}', but it may depend only on t and parameters",
                    bad.name
                ),
                if params.is_empty() {
                    "the system has no parameters: write the setpoint in t alone, e.g. \"1\" for a unit step".to_string()
                } else {
                    format!("the parameters are: {}", list(params))
                },
            ));
        }
        self.check_denominators(key, "the setpoint", &parsed)?;
        self.check_constants(key, "the setpoint", &parsed)?;
        Ok(parsed.id)
    }
}

/// A constant as messages show it: as printed when that is short, a long number in
/// scientific notation (`1e400`, `1.11111e4999`), anything else shortened.
fn constant_text(pool: &Pool, id: ExprId) -> String {
    let text = pool.display(id).to_string();
    if text.chars().count() <= 40 {
        return text;
    }
    match pool.as_num(id) {
        Some(r) => scientific(r),
        None => short_text(&text),
    }
}

/// `r` in scientific notation with at most 6 significant digits (`1e400`, `-2.5e-1000`).
fn scientific(r: &Rational) -> String {
    let sign = if r.is_negative() { "-" } else { "" };
    let (num, den) = (r.numer().abs(), r.denom().clone());
    let ten = |k: usize| num_traits::pow(BigInt::from(10), k);
    // 10^k <= |r| < 10^(k+2): k from the digit counts.
    let mut k = num.to_string().len() as i64 - den.to_string().len() as i64;
    let digits = |k: i64| -> BigInt {
        // floor(|r| * 10^(5 - k)): 6 significant digits when 10^k <= |r| < 10^(k+1).
        let e = 5 - k;
        if e >= 0 {
            &num * ten(e as usize) / &den
        } else {
            &num / (&den * ten((-e) as usize))
        }
    };
    let mut d = digits(k);
    if d < ten(5) {
        k -= 1;
        d = digits(k);
    }
    let d = d.to_string();
    let (first, rest) = d.split_at(1);
    let rest = rest.trim_end_matches('0');
    let dot = if rest.is_empty() { "" } else { "." };
    format!("{sign}{first}{dot}{rest}e{k}")
}

/// `text`, shortened to its first and last characters when it is long (a constant with
/// thousands of digits).
pub(crate) fn short_text(text: &str) -> String {
    const KEEP: usize = 24;
    let count = text.chars().count();
    if count <= 2 * KEEP + 10 {
        return text.to_string();
    }
    let head: String = text.chars().take(KEEP).collect();
    let tail: String = text.chars().skip(count - KEEP).collect();
    format!("{head}...{tail} ({count} characters)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_constants_print_in_scientific_notation() {
        let big = |s: &str| Rational::from_integer(s.parse().unwrap());
        assert_eq!(scientific(&big(&format!("1{}", "0".repeat(400)))), "1e400");
        assert_eq!(scientific(&big(&"1".repeat(5000))), "1.11111e4999");
        assert_eq!(
            scientific(&Rational::new(
                BigInt::from(-25),
                format!("1{}", "0".repeat(1001)).parse().unwrap()
            )),
            "-2.5e-1000"
        );
        assert_eq!(
            scientific(&Rational::new(BigInt::from(1), BigInt::from(3))),
            "3.33333e-1"
        );
    }
}
