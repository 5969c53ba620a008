//! Raw system file → [`System`]: every rule of `system-file.md`, each broken rule an
//! [`Error::Invalid`] naming the file, the dotted key and, for expressions, the column.
//!
//! This module runs the checks in the order of the file format; the submodules hold them
//! by key: `deserialize` (TOML syntax and data errors), `header` (name, description,
//! license), `names` (identifiers and their roles), `numbers`, `expressions` (dynamics,
//! reference, setpoint), `controller`, `assumptions`, `adaptive` and `simulation`.

use std::collections::HashMap;
use std::path::Path;

use indexmap::IndexMap;

use super::file::{Number, RawSystem};
use super::{Parameter, Symbol, System, MAX_STATES};
use crate::error::{Error, Location, Result};
use crate::expr::{Pool, SymId};

mod adaptive;
mod assumptions;
mod controller;
mod deserialize;
mod expressions;
mod header;
mod names;
mod numbers;
mod simulation;

pub(crate) use adaptive::ident_columns;
pub(crate) use deserialize::deserialize_toml;
#[cfg(feature = "dataset")]
pub(crate) use deserialize::key_position;
pub(super) use deserialize::line_column;
pub(crate) use expressions::short_text;

use deserialize::join_key;
use names::Role;
use numbers::exact;

/// Deserializes `src` into the raw structs, mapping TOML syntax errors to a line and column
/// and data errors (unknown keys, wrong types, missing keys) to their dotted key.
fn deserialize(src: &str, file: &Path) -> Result<RawSystem> {
    deserialize_toml(src, file)
}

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

/// One file's validation: where messages point, the pool the expressions are interned in,
/// and what the later checks need from the earlier ones.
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
pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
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

/// The symbols of the declared names, interned in the order the canonical forms depend
/// on: states, input, time, parameters.
struct Symbols {
    states: Vec<Symbol>,
    input: Symbol,
    time: SymId,
    parameters: Vec<Parameter>,
}

impl Validator<'_> {
    fn at(&self, key: impl Into<String>) -> Location {
        Location::key(self.file, key)
    }

    /// Checks the keys in the order of the file format (the first broken rule is the one
    /// reported) and builds the system.
    fn run(mut self, raw: RawSystem) -> Result<System> {
        self.check_header(&raw)?;
        let raw_params = raw.parameters.clone().unwrap_or_default();
        let declared = self.declare_names(&raw.states, &raw.input, &raw_params)?;
        let Symbols {
            states,
            input,
            time,
            parameters,
        } = self.intern_symbols(&raw.states, &raw.input, &raw_params);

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
        let sample_period = self.sample_period(raw.controller.sample_period)?;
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

    /// Declares the states, the input and the parameters (each parameter's value finite),
    /// returning every name with its role. A map, not a list: a file may declare many
    /// thousands of parameters.
    fn declare_names<'r>(
        &self,
        states: &'r [String],
        input: &'r str,
        raw_params: &'r IndexMap<String, Number>,
    ) -> Result<HashMap<&'r str, Role>> {
        let n = states.len();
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
        let mut declared: HashMap<&str, Role> = HashMap::new();
        for s in states {
            self.declare("states", s, Role::State, &mut declared)?;
        }
        self.declare("input", input, Role::Input, &mut declared)?;
        for (name, value) in raw_params {
            let key = join_key("parameters", name);
            self.declare(&key, name, Role::Parameter, &mut declared)?;
            self.check_finite(&key, &format!("parameter '{name}'"), value.to_f64())?;
        }
        Ok(declared)
    }

    /// Interns the declared names as symbols.
    fn intern_symbols(
        &mut self,
        states: &[String],
        input: &str,
        raw_params: &IndexMap<String, Number>,
    ) -> Symbols {
        let states: Vec<Symbol> = states
            .iter()
            .map(|s| Symbol {
                name: s.clone(),
                sym: self.pool.symbol(s),
            })
            .collect();
        let input = Symbol {
            name: input.to_string(),
            sym: self.pool.symbol(input),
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
        Symbols {
            states,
            input,
            time,
            parameters,
        }
    }
}
