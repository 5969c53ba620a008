//! Raw system file → [`System`]: every rule of `system-file.md`, each broken rule an
//! [`Error::Invalid`] naming the file, the dotted key and, for expressions, the column.

use std::collections::HashMap;
use std::path::Path;

use indexmap::IndexMap;
use num_bigint::BigInt;
use num_traits::{Signed, Zero};
use serde_path_to_error::Segment;

use super::file::{Number, RawSystem};
use super::{
    text, Assumption, Comparison, Parameter, Reference, Simulation, Symbol, System,
    MAX_DESCRIPTION_CHARS, MAX_NAME_CHARS, MAX_STATES,
};
use crate::error::{Error, Location, Result};
use crate::expr::parse::{decimal_value, parse_spanned, Parsed};
use crate::expr::{ExprId, Func, Node, Pool, Rational};

mod adaptive;
pub(crate) use adaptive::ident_columns;

/// The expansion bound of the zero-denominator test (beyond it the test is skipped).
const DENOMINATOR_TEST_TERMS: usize = 5_000;

/// The hint for every name that is not an identifier.
const IDENT_HINT: &str = "an identifier is a letter or '_' followed by letters, digits and '_'";

/// Parses and validates a whole system file.
pub(super) fn validate(src: &str, file: &Path) -> Result<System> {
    let raw = deserialize(src, file)?;
    Validator {
        file,
        pool: Pool::new(),
        n: raw.states.len(),
        external: raw.controller.reference.trim() == "external",
        sha256: sha256_hex(src.as_bytes()),
    }
    .run(raw)
}

// ----- TOML and serde errors -------------------------------------------------------------

/// Deserializes `src` into the raw structs, mapping TOML syntax errors to a line and column
/// and data errors (unknown keys, wrong types, missing keys) to their dotted key.
fn deserialize(src: &str, file: &Path) -> Result<RawSystem> {
    deserialize_toml(src, file)
}

/// Deserializes any TOML file of the tool (a system file, a dataset family file) with the
/// same errors: syntax errors at a line and column, data errors at their dotted key.
pub(crate) fn deserialize_toml<T: serde::de::DeserializeOwned>(
    src: &str,
    file: &Path,
) -> Result<T> {
    let de = toml::Deserializer::parse(src).map_err(|e| syntax_error(src, file, &e))?;
    serde_path_to_error::deserialize(de).map_err(|e| data_error(src, file, e))
}

/// The 1-based line and character column of byte `offset` in `src`.
pub(super) fn line_column(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = src.get(..offset).unwrap_or(src);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before[line_start..].chars().count() + 1;
    (line, column)
}

/// `message` on one line.
fn single_line(message: &str) -> String {
    message
        .split('\n')
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

/// A TOML syntax error: `line L, column C: <toml's message>`.
fn syntax_error(src: &str, file: &Path, e: &toml::de::Error) -> Error {
    let message = single_line(e.message());
    let Some(span) = e.span() else {
        return Error::invalid(Location::file(file), message);
    };
    let (line, column) = line_column(src, span.start);
    if message == "duplicate key" {
        // The span is the repeated key: name it, with the table it is repeated in.
        if let (Some(key), Some(before)) = (src.get(span.clone()), src.get(..span.start)) {
            let key = key.trim().trim_matches(['"', '\'']);
            let message = format!("line {line}, column {column}: duplicate key '{key}'");
            if before.trim_end_matches([' ', '\t']).ends_with('[') {
                return Error::invalid_hint(
                    Location::key(file, key),
                    message,
                    format!("a table may appear only once; merge the two [{key}] sections"),
                );
            }
            // The innermost table header before the key (none: the top level).
            let table = before
                .lines()
                .rev()
                .map(str::trim)
                .find(|l| l.starts_with('['))
                .and_then(|l| l.trim_start_matches('[').split(']').next())
                .map_or(String::new(), |t| t.trim().to_string());
            let hint = if table == "dynamics" {
                "a key may appear only once in a table; [dynamics] has one equation per state"
            } else {
                "a key may appear only once in a table"
            };
            let dotted = if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            };
            return Error::invalid_hint(Location::key(file, dotted), message, hint);
        }
    }
    Error::invalid(
        Location::file(file),
        format!("line {line}, column {column}: {message}"),
    )
}

/// A TOML key as written in a dotted path: bare when it can be, quoted otherwise.
fn key_segment(key: &str) -> String {
    if !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

/// Joins a table path and a key into a dotted key.
fn join_key(table: &str, key: &str) -> String {
    if table.is_empty() {
        key_segment(key)
    } else {
        format!("{table}.{}", key_segment(key))
    }
}

/// How a table is named in messages: `[controller]`, or "the top level".
fn table_name(table: &str) -> String {
    if table.is_empty() {
        "the top level".to_string()
    } else {
        format!("[{table}]")
    }
}

/// The names between backticks in a serde message, in order.
fn backticked(message: &str) -> Vec<&str> {
    message.split('`').skip(1).step_by(2).collect()
}

/// Levenshtein distance, for "did you mean" hints.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = if ca == *cb {
                prev
            } else {
                1 + prev.min(cur).min(row[j])
            };
            prev = cur;
        }
    }
    row[b.len()]
}

/// The dotted key of a serde path (`controller.gains[1]`).
fn dotted(path: &[Segment]) -> String {
    let mut key = String::new();
    for segment in path {
        match segment {
            Segment::Map { key: k } => key = join_key(&key, k),
            Segment::Seq { index } => key = format!("{key}[{index}]"),
            Segment::Enum { variant } => key = join_key(&key, variant),
            Segment::Unknown => key = join_key(&key, "?"),
        }
    }
    key
}

/// A data error found while deserializing: the key comes from the serde path.
fn data_error(src: &str, file: &Path, e: serde_path_to_error::Error<toml::de::Error>) -> Error {
    let path: Vec<Segment> = e.path().iter().cloned().collect();
    let table = dotted(&path);
    let inner = e.into_inner();
    let message = single_line(inner.message());

    if let Some(rest) = message.strip_prefix("unknown field ") {
        let names = backticked(rest);
        let unknown = names.first().copied().unwrap_or_default();
        let expected = names.get(1..).unwrap_or_default();
        // The path ends with the unknown key (serde_path_to_error captures a key before
        // its field visitor rejects it).
        let table = dotted(&path[..path.len().saturating_sub(1)]);
        let mut hint = String::new();
        if let Some(best) = expected.iter().min_by_key(|k| edit_distance(unknown, k)) {
            if edit_distance(unknown, best) <= 2 {
                hint = format!("did you mean '{best}'? ");
            }
        }
        hint = format!(
            "{hint}{} accepts {}",
            table_name(&table),
            expected.join(", ")
        );
        let message = if table.is_empty() {
            format!("unknown top-level key '{unknown}'")
        } else {
            format!("unknown key '{unknown}' in [{table}]")
        };
        return Error::invalid_hint(
            Location::key(file, join_key(&table, unknown)),
            message,
            hint,
        );
    }
    if let Some(rest) = message.strip_prefix("missing field ") {
        let missing = backticked(rest)
            .first()
            .copied()
            .unwrap_or_default()
            .to_string();
        return Error::invalid(
            Location::key(file, join_key(&table, &missing)),
            format!(
                "required key '{missing}' is missing from {}",
                table_name(&table)
            ),
        );
    }
    let message = if message.starts_with("unknown variant ") {
        message
            .replacen("unknown variant", "unknown value", 1)
            .replace('`', "\"")
    } else {
        // serde's type words → TOML's.
        let mut m = message
            .replace("expected a sequence", "expected an array")
            .replace("expected a map", "expected a table")
            .replace("expected f64", "expected a number")
            .replace("invalid type: sequence", "invalid type: array")
            .replace("invalid type: map", "invalid type: table");
        if let Some(i) = m.find("expected struct Raw") {
            m.truncate(i);
            m.push_str("expected a table");
        }
        m
    };
    if table.is_empty() {
        let message = match inner.span() {
            Some(span) => {
                let (line, column) = line_column(src, span.start);
                format!("line {line}, column {column}: {message}")
            }
            None => message,
        };
        Error::invalid(Location::file(file), message)
    } else {
        Error::invalid(Location::key(file, table), message)
    }
}

// ----- numbers -----------------------------------------------------------------------------

/// A number as TOML spells it (`nan`, `inf`, `-inf`, `0.1`, `3`).
fn toml_number(x: f64) -> String {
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
fn exact(n: Number) -> Rational {
    match n {
        Number::Int(i) => Rational::from_integer(BigInt::from(i)),
        // Rust prints finite floats in positional notation with the fewest digits that
        // round-trip, so the decimal string is the number the user wrote; having no
        // exponent, it is never out of range.
        Number::Float(x) => decimal_value(&format!("{x}")).unwrap_or_else(|_| Rational::zero()),
    }
}

// ----- names -------------------------------------------------------------------------------

/// Whether `s` is an identifier `[A-Za-z_][A-Za-z0-9_]*`.
fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Whether `s` is a function name of the expression grammar.
fn is_function_name(s: &str) -> bool {
    Func::from_name(s).is_some() || s == "sqrt" || s == "pow"
}

/// What a declared or reserved name is, for clash messages.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Role {
    State,
    Input,
    Parameter,
}

impl Role {
    fn word(self) -> &'static str {
        match self {
            Role::State => "state",
            Role::Input => "input",
            Role::Parameter => "parameter",
        }
    }
}

/// Lists names for hints: `a, b, c`, or "none".
fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

// ----- the validator -----------------------------------------------------------------------

struct Validator<'a> {
    file: &'a Path,
    pool: Pool,
    /// The number of states (once they are checked).
    n: usize,
    /// Whether the reference is `"external"`, which reserves `yr0..yrn`.
    external: bool,
    /// The SHA-256 of the file's bytes, in lowercase hex.
    sha256: String,
}

/// The SHA-256 of `bytes` in lowercase hex.
fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The names an expression may use, for the identifier check.
struct Scope<'s> {
    states: &'s [&'s str],
    input: Option<&'s str>,
    parameters: &'s [&'s str],
}

impl Scope<'_> {
    fn allows(&self, name: &str) -> bool {
        name == "t"
            || self.states.contains(&name)
            || self.input == Some(name)
            || self.parameters.contains(&name)
    }
}

impl Validator<'_> {
    fn at(&self, key: impl Into<String>) -> Location {
        Location::key(self.file, key)
    }

    fn run(mut self, raw: RawSystem) -> Result<System> {
        // name, description
        self.check_identifier("name", "system name", &raw.name)?;
        if raw.name.len() > MAX_NAME_CHARS {
            return Err(Error::invalid_hint(
                self.at("name"),
                format!(
                    "the system name has {} characters, more than the {MAX_NAME_CHARS} allowed",
                    raw.name.len()
                ),
                "MATLAB limits function names (NAME_dynamics) to 63 characters; shorten the name",
            ));
        }
        if let Some(d) = &raw.description {
            self.check_description(d)?;
        }
        if let Some(l) = &raw.license {
            self.check_license(l)?;
        }

        // states and input
        let n = raw.states.len();
        if n == 0 {
            return Err(Error::invalid_hint(
                self.at("states"),
                "at least one state is required",
                "list the state vector, e.g. states = [\"x1\", \"x2\"]",
            ));
        }
        if n > MAX_STATES {
            return Err(Error::invalid(
                self.at("states"),
                format!("{n} states exceed the limit of {MAX_STATES}"),
            ));
        }
        // A map, not a list: a file may declare many thousands of parameters.
        let mut declared: HashMap<&str, Role> = HashMap::new();
        for s in &raw.states {
            self.declare("states", s, Role::State, &mut declared)?;
        }
        self.declare("input", &raw.input, Role::Input, &mut declared)?;

        // parameters
        let raw_params = raw.parameters.clone().unwrap_or_default();
        for (name, value) in &raw_params {
            let key = join_key("parameters", name);
            self.declare(&key, name, Role::Parameter, &mut declared)?;
            self.check_finite(&key, &format!("parameter '{name}'"), value.to_f64())?;
        }

        // symbols
        let states: Vec<Symbol> = raw
            .states
            .iter()
            .map(|s| Symbol {
                name: s.clone(),
                sym: self.pool.symbol(s),
            })
            .collect();
        let input = Symbol {
            name: raw.input.clone(),
            sym: self.pool.symbol(&raw.input),
        };
        let time = self.pool.symbol("t");
        let parameters: Vec<Parameter> = raw_params
            .iter()
            .map(|(name, v)| Parameter {
                name: name.clone(),
                sym: self.pool.symbol(name),
                value: v.to_f64(),
                exact: exact(*v),
            })
            .collect();

        // dynamics
        let state_names: Vec<&str> = raw.states.iter().map(String::as_str).collect();
        let param_names: Vec<&str> = raw_params.keys().map(String::as_str).collect();
        let (dynamics, dynamics_source) =
            self.dynamics(&raw.dynamics, &raw.input, &state_names, &param_names)?;

        // controller
        let gains = self.gains(raw.controller.gains.as_deref())?;
        let reference = self.reference(&raw.controller.reference, &param_names)?;
        let assumptions = self.assumptions(
            raw.controller.assume.as_ref(),
            &states,
            &parameters,
            &raw.input,
        )?;
        let input_limits = self.input_limits(raw.controller.input_limits.as_deref())?;
        let sample_period = match raw.controller.sample_period {
            Some(ts) => {
                let key = "controller.sample_period";
                self.check_positive(key, "sample_period", ts.to_f64())?;
                Some(ts.to_f64())
            }
            None => None,
        };
        let reference_filter = self.reference_filter(raw.controller.reference_filter.as_ref())?;
        let (unknowns, initial_estimate) = self.unknowns(
            &adaptive::RawAdaptive {
                method: raw.controller.method,
                unknown: raw.controller.unknown.as_deref(),
                gains: raw.controller.adaptation_gains.as_deref(),
                initial_estimate: raw.simulation.initial_estimate.as_deref(),
                reference_src: &raw.controller.reference,
            },
            &parameters,
            &declared,
            &reference,
        )?;

        // simulation
        let mut simulation = self.simulation(
            raw.simulation,
            &state_names,
            &param_names,
            sample_period,
            reference_filter.is_some(),
        )?;
        simulation.initial_estimate = initial_estimate;

        Ok(System {
            file: self.file.to_path_buf(),
            name: raw.name,
            description: raw.description,
            license: raw.license,
            source_sha256: self.sha256.clone(),
            pool: self.pool,
            states,
            input,
            time,
            parameters,
            gains,
            dynamics,
            dynamics_source,
            method: raw.controller.method,
            unknowns,
            reference,
            assumptions,
            input_limits,
            sample_period,
            reference_filter,
            simulation,
        })
    }

    /// `[controller] reference_filter = { bandwidth = ω }`: `ω` positive and finite, and
    /// only with `reference = "external"` (the filter produces the external reference).
    fn reference_filter(
        &self,
        raw: Option<&super::file::RawReferenceFilter>,
    ) -> Result<Option<f64>> {
        let Some(raw) = raw else {
            return Ok(None);
        };
        if !self.external {
            return Err(Error::invalid_hint(
                self.at("controller.reference_filter"),
                "a reference filter needs reference = \"external\"",
                "the filter turns a setpoint given at run time into y_r and its derivatives; with a reference expression the law computes those itself",
            ));
        }
        let w = raw.bandwidth.to_f64();
        self.check_positive("controller.reference_filter.bandwidth", "bandwidth", w)?;
        Ok(Some(w))
    }

    /// The license is an SPDX license expression: license identifiers (letters, digits,
    /// `.`, `-`, an optional trailing `+`, or `LicenseRef-…`) joined by `AND`, `OR` and
    /// `WITH`, with parentheses. It is copied into a comment line of every generated file.
    fn check_license(&self, l: &str) -> Result<()> {
        let bad = |column: usize, what: String| {
            Err(Error::invalid_hint(
                self.at("license").at_column(column),
                what,
                "write an SPDX license expression such as \"MIT\" or \"Apache-2.0 OR MIT\"",
            ))
        };
        if l.trim().is_empty() {
            return bad(1, "the license is empty".into());
        }
        if l.chars().count() > 200 {
            return bad(201, "the license is longer than 200 characters".into());
        }
        // Tokens with their 1-based columns; an operand must follow an operator or `(`.
        let mut expect_operand = true;
        let mut depth = 0usize;
        let chars: Vec<char> = l.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if c == ' ' {
                i += 1;
                continue;
            }
            let column = i + 1;
            if c == '(' || c == ')' {
                if c == '(' {
                    if !expect_operand {
                        return bad(
                            column,
                            "the license has `(` where an operator belongs".into(),
                        );
                    }
                    depth += 1;
                } else {
                    if expect_operand || depth == 0 {
                        return bad(
                            column,
                            "the license has an unbalanced or misplaced `)`".into(),
                        );
                    }
                    depth -= 1;
                }
                i += 1;
                continue;
            }
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric() || matches!(chars[i], '.' | '-' | '+' | ':'))
            {
                i += 1;
            }
            if i == start {
                return bad(
                    column,
                    format!(
                        "the license contains `{}`, which no SPDX expression has",
                        text::escaped(&c.to_string())
                    ),
                );
            }
            let word: String = chars[start..i].iter().collect();
            match word.as_str() {
                "AND" | "OR" | "WITH" => {
                    if expect_operand {
                        return bad(
                            column,
                            format!("the license has `{word}` where a license belongs"),
                        );
                    }
                    expect_operand = true;
                }
                _ => {
                    if !expect_operand {
                        return bad(
                            column,
                            format!("the license has `{word}` where AND, OR or WITH belongs"),
                        );
                    }
                    expect_operand = false;
                }
            }
        }
        if expect_operand || depth != 0 {
            return bad(
                chars.len() + 1,
                "the license expression is incomplete".into(),
            );
        }
        Ok(())
    }

    /// The description is one line of at most [`MAX_DESCRIPTION_CHARS`] printable
    /// characters ([`text::is_printable`]): it is copied into comments, docstrings, XML and
    /// YAML of the generated code.
    fn check_description(&self, d: &str) -> Result<()> {
        if d.contains(['\n', '\r']) {
            return Err(Error::invalid_hint(
                self.at("description"),
                "the description must be a single line",
                "it is copied into a one-line header comment of the generated code",
            ));
        }
        if let Some((column, c)) = text::first_unprintable(d) {
            return Err(Error::invalid_hint(
                self.at("description").at_column(column),
                format!(
                    "the description contains U+{:04X}, which is not a printable character",
                    u32::from(c)
                ),
                "use only printable characters: control, formatting and bidirectional characters would reach the comments of the generated code",
            ));
        }
        let chars = d.chars().count();
        if chars > MAX_DESCRIPTION_CHARS {
            return Err(Error::invalid_hint(
                self.at("description"),
                format!(
                    "the description has {chars} characters, more than the {MAX_DESCRIPTION_CHARS} allowed"
                ),
                "shorten it: it is copied into the header comment of every generated file",
            ));
        }
        Ok(())
    }

    /// `name`, a `what` (e.g. "state name") at `key`, must be an identifier.
    fn check_identifier(&self, key: &str, what: &str, name: &str) -> Result<()> {
        if name.is_empty() {
            return Err(Error::invalid_hint(
                self.at(key),
                format!("{what} is empty"),
                IDENT_HINT,
            ));
        }
        if !is_identifier(name) {
            return Err(Error::invalid_hint(
                self.at(key),
                format!("{what} '{name}' is not an identifier"),
                IDENT_HINT,
            ));
        }
        Ok(())
    }

    /// Declares `name` as a `role` written at `key`: it must be an identifier, not
    /// reserved, and not declared before.
    fn declare<'n>(
        &self,
        key: &str,
        name: &'n str,
        role: Role,
        declared: &mut HashMap<&'n str, Role>,
    ) -> Result<()> {
        self.check_identifier(key, &format!("{} name", role.word()), name)?;
        let n = self.n;
        let what = format!("{} '{name}'", role.word());
        let clash = |other: String, hint: String| {
            Err(Error::invalid_hint(
                self.at(key),
                format!("{what} clashes with {other}"),
                hint,
            ))
        };
        if name == "t" {
            return clash(
                "the time variable t".into(),
                "t is reserved for time; rename it".into(),
            );
        }
        if name == "pi" || name == "e" {
            return clash(
                format!("the built-in constant {name}"),
                "pi and e are reserved for the constants; rename it".into(),
            );
        }
        if is_function_name(name) {
            return clash(
                format!("the function {name}"),
                "function names of the expression grammar cannot name symbols; rename it".into(),
            );
        }
        if numbered(name, "k").is_some_and(|i| (1..=n).contains(&i)) {
            return clash(
                format!("the gain {name}"),
                if n == 1 {
                    format!("the gain is named k1; rename the {}", role.word())
                } else {
                    format!("the gains are named k1..k{n}; rename the {}", role.word())
                },
            );
        }
        if self.external && numbered(name, "yr").is_some_and(|i| i <= n) {
            return clash(
                format!("the reference component {name}"),
                format!(
                    "with reference = \"external\", yr0..yr{n} name the reference and its derivatives; rename the {}",
                    role.word()
                ),
            );
        }
        if let Some(&other) = declared.get(name) {
            if other == role {
                return Err(Error::invalid(
                    self.at(key),
                    format!("{what} is listed twice"),
                ));
            }
            return clash(
                format!("the {} '{name}'", other.word()),
                "names must be unique; rename one of them".into(),
            );
        }
        declared.insert(name, role);
        Ok(())
    }

    /// `value` must be finite.
    fn check_finite(&self, key: &str, what: &str, value: f64) -> Result<()> {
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
    fn check_positive(&self, key: &str, what: &str, value: f64) -> Result<()> {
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
    fn dynamics(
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

    /// `[controller] gains`: `n` positive finite numbers, `[1.0; n]` by default; interned as
    /// `k1..kn`.
    fn gains(&mut self, raw: Option<&[Number]>) -> Result<Vec<Parameter>> {
        let n = self.n;
        let key = "controller.gains";
        let values: Vec<Number> = match raw {
            None => vec![Number::Float(1.0); n],
            Some(g) if g.len() != n => {
                return Err(Error::invalid_hint(
                    self.at(key),
                    format!("expected {n} gains (one per state), found {}", g.len()),
                    "write one positive number per state, or leave gains out to use 1.0 for each",
                ));
            }
            Some(g) => g.to_vec(),
        };
        let mut gains = Vec::with_capacity(n);
        for (i, v) in values.into_iter().enumerate() {
            let name = format!("k{}", i + 1);
            self.check_positive(key, &format!("gain {name} (entry {})", i + 1), v.to_f64())?;
            let sym = self.pool.symbol(&name);
            gains.push(Parameter {
                name,
                sym,
                value: v.to_f64(),
                exact: exact(v),
            });
        }
        Ok(gains)
    }

    /// `[controller] input_limits`: `[lo, hi]`, two finite numbers with `lo < hi`.
    fn input_limits(&self, raw: Option<&[Number]>) -> Result<Option<(f64, f64)>> {
        let key = "controller.input_limits";
        let Some(raw) = raw else {
            return Ok(None);
        };
        let [lo, hi] = raw else {
            return Err(Error::invalid_hint(
                self.at(key),
                format!(
                    "expected two numbers [lo, hi], found {} {}",
                    raw.len(),
                    if raw.len() == 1 { "entry" } else { "entries" }
                ),
                "write the actuator range as input_limits = [lo, hi], e.g. [-2.0, 2.0]",
            ));
        };
        let (lo, hi) = (lo.to_f64(), hi.to_f64());
        self.check_finite(key, "the lower limit", lo)?;
        self.check_finite(key, "the upper limit", hi)?;
        if lo >= hi {
            return Err(Error::invalid_hint(
                self.at(key),
                format!(
                    "the lower limit {} is not below the upper limit {}",
                    toml_number(lo),
                    toml_number(hi)
                ),
                "write the range as [lo, hi] with lo < hi",
            ));
        }
        Ok(Some((lo, hi)))
    }

    /// `[controller] reference`: `"external"` or an expression in `t` and parameters.
    fn reference(&mut self, src: &str, params: &[&str]) -> Result<Reference> {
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

    /// `[controller] assume`: an array of strings `"NAME OP NUMBER"`, `NAME` a state or a
    /// parameter, `OP` one of `> >= < <=`, `NUMBER` finite. A parameter's nominal value must
    /// satisfy its bounds, and the bounds on one name must leave some value.
    fn assumptions(
        &self,
        raw: Option<&toml::Value>,
        states: &[Symbol],
        parameters: &[Parameter],
        input: &str,
    ) -> Result<Vec<Assumption>> {
        let key = "controller.assume";
        const FORM: &str =
            "write assume = [\"NAME OP NUMBER\", ...], e.g. assume = [\"w > 0\", \"x1 >= -2\"], with NAME a state or parameter and OP one of > >= < <=";
        let Some(raw) = raw else {
            return Ok(Vec::new());
        };
        let Some(entries) = raw.as_array() else {
            return Err(Error::invalid_hint(
                self.at(key),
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
                    self.at(key),
                    format!(
                        "{what} is {}, but each assumption is a string \"NAME OP NUMBER\"",
                        toml_type(entry)
                    ),
                    FORM,
                ));
            };
            let err = |column: usize, message: String, hint: String| {
                Err(Error::invalid_hint(
                    self.at(key).at_column(column),
                    message,
                    hint,
                ))
            };
            let chars: Vec<char> = src.chars().collect();
            let skip_spaces = |mut p: usize| {
                while p < chars.len() && chars[p].is_whitespace() {
                    p += 1;
                }
                p
            };
            // NAME
            let name_start = skip_spaces(0);
            if name_start == chars.len() {
                return err(1, format!("{what} is empty"), FORM.to_string());
            }
            let mut p = name_start;
            while p < chars.len() && (chars[p].is_ascii_alphanumeric() || chars[p] == '_') {
                p += 1;
            }
            let name: String = chars[name_start..p].iter().collect();
            if !is_identifier(&name) {
                return err(
                    name_start + 1,
                    format!("{what}, \"{src}\", does not start with a state or parameter name"),
                    FORM.to_string(),
                );
            }
            let sym = match states
                .iter()
                .map(|s| (&s.name, s.sym))
                .chain(parameters.iter().map(|q| (&q.name, q.sym)))
                .find(|(n, _)| **n == name)
            {
                Some((_, sym)) => sym,
                None => {
                    let state_names: Vec<&str> = states.iter().map(|s| s.name.as_str()).collect();
                    let param_names: Vec<&str> =
                        parameters.iter().map(|q| q.name.as_str()).collect();
                    let what_it_is = if name == input {
                        format!("'{name}', the input, which is not a state or parameter")
                    } else if name == "t" {
                        "'t', the time, which is not a state or parameter".to_string()
                    } else {
                        format!("'{name}', which is not a state or parameter")
                    };
                    return err(
                        name_start + 1,
                        format!("{what} bounds {what_it_is}"),
                        format!(
                            "assumptions bound the states ({}) and the parameters ({})",
                            state_names.join(", "),
                            list(&param_names)
                        ),
                    );
                }
            };
            // OP
            let op_start = skip_spaces(p);
            let rest: String = chars[op_start..].iter().collect();
            let Some(op) = Comparison::ALL
                .into_iter()
                .find(|op| rest.starts_with(op.symbol()))
            else {
                let found: String = chars[op_start..]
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
                return err(
                    op_start + 1,
                    message,
                    "an assumption is a strict or non-strict bound: NAME > NUMBER, NAME >= NUMBER, NAME < NUMBER or NAME <= NUMBER".to_string(),
                );
            };
            // NUMBER
            let number_start = skip_spaces(op_start + op.symbol().chars().count());
            let number: String = chars[number_start..]
                .iter()
                .collect::<String>()
                .trim_end()
                .to_string();
            let bound = match number.parse::<f64>() {
                Ok(v)
                    if number
                        .chars()
                        .all(|c| c.is_ascii_digit() || "+-.eE".contains(c)) =>
                {
                    v
                }
                Ok(v) => {
                    return err(
                        number_start + 1,
                        format!("{what} bounds {name} by {number}, which is not a finite number (it is {} in f64)", toml_number(v)),
                        "the bound must be a finite number such as 0, -2.5 or 1e-3".to_string(),
                    );
                }
                Err(_) => {
                    let message = if number.is_empty() {
                        format!("{what}, \"{src}\", has no number after '{}'", op.symbol())
                    } else {
                        format!("{what} bounds {name} by '{number}', which is not a number")
                    };
                    return err(
                        number_start + 1,
                        message,
                        "the bound must be a number such as 0, -2.5 or 1e-3 (not an expression or a name)".to_string(),
                    );
                }
            };
            if !bound.is_finite() {
                return err(
                    number_start + 1,
                    format!(
                        "{what} bounds {name} by {number}, which is not a finite number (it is {} in f64)",
                        toml_number(bound)
                    ),
                    "the bound must be a finite number, within the range of f64 (magnitudes up to about 1e308)".to_string(),
                );
            }
            let assumption = Assumption {
                name: name.clone(),
                sym,
                op,
                bound,
                bound_text: number,
            };
            // A parameter's nominal value must satisfy the bound.
            if let Some(param) = parameters.iter().find(|q| q.name == name) {
                if !holds(op, param.value, bound) {
                    return err(
                        name_start + 1,
                        format!(
                            "{what}, {assumption}, does not hold for the nominal value {name} = {}",
                            toml_number(param.value)
                        ),
                        format!("change the assumption or parameters.{name}"),
                    );
                }
            }
            // The bounds on one name must leave some value.
            for earlier in out.iter().filter(|a| a.name == name) {
                let (lower, upper) = match (earlier.op, op) {
                    (
                        Comparison::Greater | Comparison::GreaterEq,
                        Comparison::Less | Comparison::LessEq,
                    ) => (earlier, &assumption),
                    (
                        Comparison::Less | Comparison::LessEq,
                        Comparison::Greater | Comparison::GreaterEq,
                    ) => (&assumption, earlier),
                    _ => continue,
                };
                let strict =
                    matches!(lower.op, Comparison::Greater) || matches!(upper.op, Comparison::Less);
                if lower.bound > upper.bound || (strict && lower.bound == upper.bound) {
                    return err(
                        name_start + 1,
                        format!("{what}, {assumption}, contradicts {earlier}: no value of {name} satisfies both"),
                        "the assumptions on one name must leave some value for it".to_string(),
                    );
                }
            }
            out.push(assumption);
        }
        Ok(out)
    }

    /// The `[simulation]` table, with the defaults that depend on `n` filled in.
    fn simulation(
        &mut self,
        raw: super::file::RawSimulation,
        states: &[&str],
        params: &[&str],
        controller_period: Option<f64>,
        filter: bool,
    ) -> Result<Simulation> {
        let n = states.len();
        self.check_positive("simulation.t_final", "t_final", raw.t_final)?;
        self.check_positive("simulation.dt", "dt", raw.dt)?;
        if raw.dt > raw.t_final {
            return Err(Error::invalid(
                self.at("simulation.dt"),
                format!(
                    "dt = {} is larger than t_final = {}",
                    toml_number(raw.dt),
                    toml_number(raw.t_final)
                ),
            ));
        }
        let initial_state = match raw.initial_state {
            None => vec![0.0; n],
            Some(x0) => {
                let key = "simulation.initial_state";
                if x0.len() != n {
                    return Err(Error::invalid(
                        self.at(key),
                        format!("expected {n} values (one per state), found {}", x0.len()),
                    ));
                }
                for (i, v) in x0.iter().enumerate() {
                    self.check_finite(key, &format!("entry {} ({})", i + 1, states[i]), *v)?;
                }
                x0
            }
        };
        self.check_positive("simulation.rtol", "rtol", raw.rtol)?;
        self.check_positive("simulation.atol", "atol", raw.atol)?;
        let mut plant_parameters = Vec::new();
        for (name, value) in raw.parameters.unwrap_or_default() {
            let key = join_key("simulation.parameters", &name);
            if !params.contains(&name.as_str()) {
                return Err(Error::invalid_hint(
                    self.at(key),
                    format!("'{name}' is not a declared parameter"),
                    format!(
                        "overrides must name parameters of [parameters]: {}",
                        list(params)
                    ),
                ));
            }
            self.check_finite(&key, &format!("override of '{name}'"), value.to_f64())?;
            plant_parameters.push((name, value.to_f64()));
        }
        let sample_period = match (raw.sample_period, controller_period) {
            (Some(ts), _) => {
                let key = "simulation.sample_period";
                self.check_positive(key, "sample_period", ts.to_f64())?;
                self.check_multiple_of_dt(key, ts.to_f64(), raw.dt)?;
                Some(ts.to_f64())
            }
            (None, Some(ts)) => {
                self.check_multiple_of_dt("controller.sample_period", ts, raw.dt)?;
                Some(ts)
            }
            (None, None) => None,
        };
        let setpoint = match raw.setpoint {
            None => None,
            Some(src) => Some(self.setpoint(&src, params, filter)?),
        };
        Ok(Simulation {
            t_final: raw.t_final,
            dt: raw.dt,
            initial_state,
            integrator: raw.integrator,
            rtol: raw.rtol,
            atol: raw.atol,
            plant_parameters,
            sample_period,
            setpoint,
            initial_estimate: Vec::new(),
        })
    }

    /// A sampling period must hold the input over a whole number of integration steps.
    fn check_multiple_of_dt(&self, key: &str, ts: f64, dt: f64) -> Result<()> {
        let ticks = ts / dt;
        if ticks.round() >= 1.0 && (ticks - ticks.round()).abs() <= 1e-9 * ticks {
            return Ok(());
        }
        Err(Error::invalid_hint(
            self.at(key),
            format!(
                "sample_period = {} is not a whole multiple of [simulation] dt = {}",
                toml_number(ts),
                toml_number(dt)
            ),
            "the simulation holds u over whole integration steps: choose dt so that sample_period / dt is an integer (or set [simulation] sample_period)",
        ))
    }

    /// `[simulation] setpoint`: an expression in `t` and parameters, only with a reference
    /// filter (which turns it into the external reference).
    fn setpoint(&mut self, src: &str, params: &[&str], filter: bool) -> Result<ExprId> {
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

/// `i` when `name` is `prefix` followed by the decimal `i` without leading zeros (`k3`).
fn numbered(name: &str, prefix: &str) -> Option<usize> {
    let digits = name.strip_prefix(prefix)?;
    let i: usize = digits.parse().ok()?;
    (digits == i.to_string()).then_some(i)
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

    #[test]
    fn line_columns_count_characters() {
        assert_eq!(line_column("a = 1\nbé = x", 10), (2, 4));
        assert_eq!(line_column("abc", 0), (1, 1));
    }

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

    #[test]
    fn identifiers() {
        assert!(is_identifier("_x1"));
        assert!(!is_identifier("1x"));
        assert!(!is_identifier("a-b"));
        assert!(!is_identifier(""));
    }
}
