//! The raw system file: serde structs that mirror `system-file.md` key for key.
//!
//! Every table denies unknown keys, and `#[serde(default)]` appears only where the spec
//! gives a default. Values that the spec's defaults make depend on `n` (the gains, the
//! initial state) stay `Option`s here and are filled in by validation. Tables keyed by
//! user names (`[parameters]`, `[dynamics]`, `[simulation.parameters]`) are [`IndexMap`]s,
//! so they keep the order of the file. Nothing outside [`crate::system`] sees these types;
//! everything downstream uses the validated [`System`](super::System).

use std::fmt;

use indexmap::IndexMap;
use serde::de::{self, Deserializer, Visitor};
use serde::Deserialize;

use super::{Integrator, Method};

/// A whole system file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSystem {
    /// `name`: the identifier of the system.
    pub name: String,
    /// `description`: one line for the header comment of generated code.
    pub description: Option<String>,
    /// `license`: an SPDX license expression for the generated files.
    pub license: Option<String>,
    /// `states`: the state vector, in order.
    pub states: Vec<String>,
    /// `input`: the control input.
    pub input: String,
    /// `[parameters]`: named constants with their nominal values, in file order.
    pub parameters: Option<IndexMap<String, Number>>,
    /// `[dynamics]`: state → right-hand side of `d(state)/dt`, in file order.
    pub dynamics: IndexMap<String, String>,
    /// `[controller]`; all of its keys have defaults.
    #[serde(default)]
    pub controller: RawController,
    /// `[simulation]`; all of its keys have defaults.
    #[serde(default)]
    pub simulation: RawSimulation,
}

/// The `[controller]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawController {
    /// `method`, default `"backstepping"`.
    #[serde(default)]
    pub method: Method,
    /// `gains`, default `[1.0; n]` (filled in by validation, which knows `n`).
    pub gains: Option<Vec<Number>>,
    /// `reference`: an expression in `t` and parameters, or `"external"`; default `"0"`.
    #[serde(default = "default_reference")]
    pub reference: String,
    /// `assume`: bounds `"NAME OP NUMBER"` on states and parameters, default `[]`. Kept as
    /// a TOML value so that validation names a wrong type at `controller.assume`.
    pub assume: Option<toml::Value>,
    /// `input_limits`: the actuator range `[lo, hi]`, none by default (checked by
    /// validation: two finite numbers, `lo < hi`).
    pub input_limits: Option<Vec<Number>>,
    /// `sample_period`: the period of the deployed zero-order-hold loop, none by default
    /// (continuous).
    pub sample_period: Option<Number>,
    /// `reference_filter`: the filter that turns a raw setpoint into `y_r` and its
    /// derivatives (`reference = "external"` only).
    pub reference_filter: Option<RawReferenceFilter>,
    /// `unknown`: the parameters estimated online (`adaptive` only), default `[]`.
    pub unknown: Option<Vec<String>>,
    /// `adaptation_gains`: one `γ_j > 0` per unknown (`adaptive` only), default all `1.0`.
    pub adaptation_gains: Option<Vec<Number>>,
}

/// The `[controller] reference_filter` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReferenceFilter {
    /// `bandwidth`: `ω > 0` in rad/s of `ω^{n+1}/(s + ω)^{n+1}`.
    pub bandwidth: Number,
}

impl Default for RawController {
    fn default() -> RawController {
        RawController {
            method: Method::default(),
            gains: None,
            reference: default_reference(),
            assume: None,
            input_limits: None,
            sample_period: None,
            reference_filter: None,
            unknown: None,
            adaptation_gains: None,
        }
    }
}

fn default_reference() -> String {
    "0".to_string()
}

/// The `[simulation]` table.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSimulation {
    /// `t_final`, default `10.0`.
    #[serde(default = "default_t_final")]
    pub t_final: f64,
    /// `dt`, default `0.001`.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// `initial_state`, default all zero (filled in by validation, which knows `n`).
    pub initial_state: Option<Vec<f64>>,
    /// `integrator`, default `"rk4"`.
    #[serde(default)]
    pub integrator: Integrator,
    /// `rtol`, default `1e-9`.
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// `atol`, default `1e-12`.
    #[serde(default = "default_atol")]
    pub atol: f64,
    /// `[simulation.parameters]`: plant-only overrides of `[parameters]`, in file order.
    pub parameters: Option<IndexMap<String, Number>>,
    /// `sample_period`: a whole multiple of `dt`, default `[controller] sample_period`.
    pub sample_period: Option<Number>,
    /// `setpoint`: the raw setpoint `r(t)` fed through the reference filter.
    pub setpoint: Option<String>,
    /// `initial_estimate`: `θ̂(0)`, one number per unknown (`adaptive` only); default the
    /// nominal values.
    pub initial_estimate: Option<Vec<Number>>,
}

impl Default for RawSimulation {
    fn default() -> RawSimulation {
        RawSimulation {
            t_final: default_t_final(),
            dt: default_dt(),
            initial_state: None,
            integrator: Integrator::default(),
            rtol: default_rtol(),
            atol: default_atol(),
            parameters: None,
            sample_period: None,
            setpoint: None,
            initial_estimate: None,
        }
    }
}

fn default_t_final() -> f64 {
    10.0
}

fn default_dt() -> f64 {
    0.001
}

fn default_rtol() -> f64 {
    1e-9
}

fn default_atol() -> f64 {
    1e-12
}

/// A TOML number as written: integers stay integers so that their exact value survives.
///
/// Deserializes from a TOML integer or float (so `gains = [2, 3]` works) and from nothing
/// else; the error then says "expected a number".
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Number {
    /// A TOML integer.
    Int(i64),
    /// A TOML float (possibly `nan` or `inf`: validation rejects those).
    Float(f64),
}

impl Number {
    /// The value as an `f64`.
    pub fn to_f64(self) -> f64 {
        match self {
            // Integers beyond 2^53 round; the exact value is kept by `Number::Int` itself.
            Number::Int(i) => i as f64,
            Number::Float(x) => x,
        }
    }
}

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Number, D::Error> {
        struct NumberVisitor;

        impl Visitor<'_> for NumberVisitor {
            type Value = Number;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number")
            }

            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Number, E> {
                Ok(Number::Int(v))
            }

            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Number, E> {
                i64::try_from(v)
                    .map(Number::Int)
                    .map_err(|_| out_of_range(v))
            }

            fn visit_i128<E: de::Error>(self, v: i128) -> Result<Number, E> {
                i64::try_from(v)
                    .map(Number::Int)
                    .map_err(|_| out_of_range(v))
            }

            fn visit_u128<E: de::Error>(self, v: u128) -> Result<Number, E> {
                i64::try_from(v)
                    .map(Number::Int)
                    .map_err(|_| out_of_range(v))
            }

            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Number, E> {
                Ok(Number::Float(v))
            }
        }

        d.deserialize_any(NumberVisitor)
    }
}

/// The error for an integer beyond the 64 bits of a TOML integer.
fn out_of_range<E: de::Error>(v: impl fmt::Display) -> E {
    E::custom(format_args!(
        "integer {v} is out of range (TOML integers have 64 bits); write it as a float, {v}.0"
    ))
}
