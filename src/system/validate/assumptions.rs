//! `[controller] assume`: bounds `"NAME OP NUMBER"` on states and parameters, parsed with
//! the column of each mistake; a parameter's nominal value must satisfy its bounds, and the
//! bounds on one name must leave some value.

use super::super::{Assumption, Comparison, Parameter, Symbol};
use super::expressions::short_text;
use super::names::{is_identifier, list};
use super::numbers::toml_number;
use super::Validator;
use crate::error::{Error, Result};
use crate::expr::SymId;

/// The key of every assumption message.
const KEY: &str = "controller.assume";

/// The hint for an entry that is not of the form `NAME OP NUMBER`.
const FORM: &str =
    "write assume = [\"NAME OP NUMBER\", ...], e.g. assume = [\"w > 0\", \"x1 >= -2\"], with NAME a state or parameter and OP one of > >= < <=";

/// One entry of `assume` while it is parsed: its name in messages (`assumption 2`), the
/// string as written, and its characters (columns count characters).
struct Entry<'s> {
    what: String,
    src: &'s str,
    chars: Vec<char>,
}

impl Entry<'_> {
    /// The first position at or after `p` that is not whitespace.
    fn skip_spaces(&self, mut p: usize) -> usize {
        while p < self.chars.len() && self.chars[p].is_whitespace() {
            p += 1;
        }
        p
    }

    /// The text from position `p` on.
    fn rest(&self, p: usize) -> String {
        self.chars[p..].iter().collect()
    }
}

impl Validator<'_> {
    /// `[controller] assume`: an array of strings `"NAME OP NUMBER"`, `NAME` a state or a
    /// parameter, `OP` one of `> >= < <=`, `NUMBER` finite. A parameter's nominal value must
    /// satisfy its bounds, and the bounds on one name must leave some value.
    pub(super) fn assumptions(
        &self,
        raw: Option<&toml::Value>,
        states: &[Symbol],
        parameters: &[Parameter],
        input: &str,
    ) -> Result<Vec<Assumption>> {
        let Some(raw) = raw else {
            return Ok(Vec::new());
        };
        let Some(entries) = raw.as_array() else {
            return Err(Error::invalid_hint(
                self.at(KEY),
                format!(
                    "invalid type: {}, expected an array of strings",
                    toml_type(raw)
                ),
                FORM,
            ));
        };
        let mut out: Vec<Assumption> = Vec::with_capacity(entries.len());
        for (i, entry) in entries.iter().enumerate() {
            let what = format!("assumption {}", i + 1);
            let Some(src) = entry.as_str() else {
                return Err(Error::invalid_hint(
                    self.at(KEY),
                    format!(
                        "{what} is {}, but each assumption is a string \"NAME OP NUMBER\"",
                        toml_type(entry)
                    ),
                    FORM,
                ));
            };
            let entry = Entry {
                what,
                src,
                chars: src.chars().collect(),
            };
            let (name, name_start, name_end) = self.assumption_name(&entry)?;
            let sym = self.bounded_symbol(&entry, &name, name_start, states, parameters, input)?;
            let (op, op_end) = self.assumption_comparison(&entry, &name, name_end)?;
            let (bound, number) = self.assumption_bound(&entry, &name, op, op_end)?;
            let assumption = Assumption {
                name,
                sym,
                op,
                bound,
                bound_text: number,
            };
            self.check_nominal_value(&entry.what, &assumption, name_start, parameters)?;
            self.check_satisfiable(&entry.what, &assumption, name_start, &out)?;
            out.push(assumption);
        }
        Ok(out)
    }

    /// An error in an assumption, at the 1-based `column` of the entry.
    fn assumption_error(&self, column: usize, message: String, hint: &str) -> Error {
        Error::invalid_hint(self.at(KEY).at_column(column), message, hint)
    }

    /// The `NAME` an entry starts with, with its start and end positions.
    fn assumption_name(&self, entry: &Entry) -> Result<(String, usize, usize)> {
        let (what, src, chars) = (&entry.what, entry.src, &entry.chars);
        let name_start = entry.skip_spaces(0);
        if name_start == chars.len() {
            return Err(self.assumption_error(1, format!("{what} is empty"), FORM));
        }
        let mut p = name_start;
        while p < chars.len() && (chars[p].is_ascii_alphanumeric() || chars[p] == '_') {
            p += 1;
        }
        let name: String = chars[name_start..p].iter().collect();
        if !is_identifier(&name) {
            return Err(self.assumption_error(
                name_start + 1,
                format!("{what}, \"{src}\", does not start with a state or parameter name"),
                FORM,
            ));
        }
        Ok((name, name_start, p))
    }

    /// The symbol of the state or parameter `name` (at position `name_start`) bounds.
    fn bounded_symbol(
        &self,
        entry: &Entry,
        name: &str,
        name_start: usize,
        states: &[Symbol],
        parameters: &[Parameter],
        input: &str,
    ) -> Result<SymId> {
        let found = states
            .iter()
            .map(|s| (&s.name, s.sym))
            .chain(parameters.iter().map(|q| (&q.name, q.sym)))
            .find(|(n, _)| **n == name);
        if let Some((_, sym)) = found {
            return Ok(sym);
        }
        let state_names: Vec<&str> = states.iter().map(|s| s.name.as_str()).collect();
        let param_names: Vec<&str> = parameters.iter().map(|q| q.name.as_str()).collect();
        let what_it_is = if name == input {
            format!("'{name}', the input, which is not a state or parameter")
        } else if name == "t" {
            "'t', the time, which is not a state or parameter".to_string()
        } else {
            format!("'{name}', which is not a state or parameter")
        };
        Err(self.assumption_error(
            name_start + 1,
            format!("{} bounds {what_it_is}", entry.what),
            &format!(
                "assumptions bound the states ({}) and the parameters ({})",
                state_names.join(", "),
                list(&param_names)
            ),
        ))
    }

    /// The comparison after the name (which ends at position `name_end`), with the
    /// position after it.
    fn assumption_comparison(
        &self,
        entry: &Entry,
        name: &str,
        name_end: usize,
    ) -> Result<(Comparison, usize)> {
        let (what, src) = (&entry.what, entry.src);
        let op_start = entry.skip_spaces(name_end);
        let rest = entry.rest(op_start);
        if let Some(op) = Comparison::ALL
            .into_iter()
            .find(|op| rest.starts_with(op.symbol()))
        {
            return Ok((op, op_start + op.symbol().chars().count()));
        }
        let found: String = entry.chars[op_start..]
            .iter()
            .take_while(|c| {
                !c.is_whitespace()
                    && !c.is_ascii_alphanumeric()
                    && **c != '.'
                    && **c != '-'
                    && **c != '+'
            })
            .collect();
        let message = if found.is_empty() {
            format!("{what}, \"{src}\", has no comparison after '{name}'")
        } else {
            format!("{what} compares with '{found}', which is not one of > >= < <=")
        };
        Err(self.assumption_error(
            op_start + 1,
            message,
            "an assumption is a strict or non-strict bound: NAME > NUMBER, NAME >= NUMBER, NAME < NUMBER or NAME <= NUMBER",
        ))
    }

    /// The finite number after the comparison `op` (which ends at position `op_end`), with
    /// its text as written.
    fn assumption_bound(
        &self,
        entry: &Entry,
        name: &str,
        op: Comparison,
        op_end: usize,
    ) -> Result<(f64, String)> {
        let (what, src) = (&entry.what, entry.src);
        let number_start = entry.skip_spaces(op_end);
        let number: String = entry.rest(number_start).trim_end().to_string();
        let bound = match number.parse::<f64>() {
            Ok(v)
                if number
                    .chars()
                    .all(|c| c.is_ascii_digit() || "+-.eE".contains(c)) =>
            {
                v
            }
            Ok(v) => {
                return Err(self.assumption_error(
                    number_start + 1,
                    format!("{what} bounds {name} by {number}, which is not a finite number (it is {} in f64)", toml_number(v)),
                    "the bound must be a finite number such as 0, -2.5 or 1e-3",
                ));
            }
            Err(_) => {
                let message = if number.is_empty() {
                    format!("{what}, \"{src}\", has no number after '{}'", op.symbol())
                } else {
                    format!("{what} bounds {name} by '{number}', which is not a number")
                };
                return Err(self.assumption_error(
                    number_start + 1,
                    message,
                    "the bound must be a number such as 0, -2.5 or 1e-3 (not an expression or a name)",
                ));
            }
        };
        if !bound.is_finite() {
            return Err(self.assumption_error(
                number_start + 1,
                format!(
                    "{what} bounds {name} by {number}, which is not a finite number (it is {} in f64)",
                    toml_number(bound)
                ),
                "the bound must be a finite number, within the range of f64 (magnitudes up to about 1e308)",
            ));
        }
        Ok((bound, number))
    }

    /// A parameter's nominal value must satisfy the bound.
    fn check_nominal_value(
        &self,
        what: &str,
        assumption: &Assumption,
        name_start: usize,
        parameters: &[Parameter],
    ) -> Result<()> {
        let name = &assumption.name;
        let Some(param) = parameters.iter().find(|q| q.name == *name) else {
            return Ok(());
        };
        if holds(assumption.op, param.value, assumption.bound) {
            return Ok(());
        }
        Err(self.assumption_error(
            name_start + 1,
            format!(
                "{what}, {assumption}, does not hold for the nominal value {name} = {}",
                toml_number(param.value)
            ),
            &format!("change the assumption or parameters.{name}"),
        ))
    }

    /// The bounds on one name, `assumption` and the `earlier` ones, must leave some value.
    fn check_satisfiable(
        &self,
        what: &str,
        assumption: &Assumption,
        name_start: usize,
        earlier: &[Assumption],
    ) -> Result<()> {
        let name = &assumption.name;
        for earlier in earlier.iter().filter(|a| a.name == *name) {
            let (lower, upper) = match (earlier.op, assumption.op) {
                (
                    Comparison::Greater | Comparison::GreaterEq,
                    Comparison::Less | Comparison::LessEq,
                ) => (earlier, assumption),
                (
                    Comparison::Less | Comparison::LessEq,
                    Comparison::Greater | Comparison::GreaterEq,
                ) => (assumption, earlier),
                _ => continue,
            };
            let strict =
                matches!(lower.op, Comparison::Greater) || matches!(upper.op, Comparison::Less);
            if lower.bound > upper.bound || (strict && lower.bound == upper.bound) {
                return Err(self.assumption_error(
                    name_start + 1,
                    format!("{what}, {assumption}, contradicts {earlier}: no value of {name} satisfies both"),
                    "the assumptions on one name must leave some value for it",
                ));
            }
        }
        Ok(())
    }
}

/// Whether `value OP bound` holds.
fn holds(op: Comparison, value: f64, bound: f64) -> bool {
    match op {
        Comparison::Greater => value > bound,
        Comparison::GreaterEq => value >= bound,
        Comparison::Less => value < bound,
        Comparison::LessEq => value <= bound,
    }
}

/// A TOML value's type, as messages name it (`a string "w > 0"`, `an integer 1`).
fn toml_type(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("a string \"{}\"", short_text(s)),
        toml::Value::Integer(i) => format!("an integer {i}"),
        toml::Value::Float(x) => format!("a float {}", toml_number(*x)),
        toml::Value::Boolean(b) => format!("a boolean {b}"),
        toml::Value::Datetime(d) => format!("a datetime {d}"),
        toml::Value::Array(_) => "an array".to_string(),
        toml::Value::Table(_) => "a table".to_string(),
    }
}
