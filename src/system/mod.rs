//! The validated system model.
//!
//! A system file (see `system-file.md`) is read in two steps: the private `file` module
//! deserializes it into raw structs that mirror the spec key for key, and validation
//! checks every rule of the spec and builds a [`System`]. Nothing downstream of this
//! module sees raw TOML.
//!
//! ```
//! use std::path::Path;
//! use baclns_codegen::internal::system::{Reference, System};
//!
//! let src = r#"
//! name = "integrator"
//! states = ["x"]
//! input = "u"
//! [dynamics]
//! x = "u"
//! "#;
//! let sys = System::from_str(src, Path::new("integrator.toml"))?;
//! assert_eq!(sys.n(), 1);
//! assert_eq!(sys.gains[0].name, "k1");
//! assert!(matches!(sys.reference, Reference::Expr(_)));
//! # Ok::<(), baclns_codegen::Error>(())
//! ```

mod file;
pub use crate::error::text;
mod validate;
#[cfg(feature = "dataset")]
pub(crate) use validate::{deserialize_toml, key_position, sha256_hex};
pub(crate) use validate::{ident_columns, short_text};

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Location, Result};
use crate::expr::{ExprId, Pool, Rational, SymId};

/// The largest number of states a system may have.
pub const MAX_STATES: usize = 32;

/// The longest system `name`, in characters: MATLAB function names (`NAME_dynamics`) may
/// have at most 63.
pub const MAX_NAME_CHARS: usize = 63 - "_dynamics".len();

/// The longest `description`, in characters: it is copied into every generated file's
/// header comment.
pub const MAX_DESCRIPTION_CHARS: usize = 500;

/// A named symbol of the system (a state or the input).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Symbol {
    /// The name as written in the system file.
    pub name: String,
    /// The symbol interned in [`System::pool`].
    pub sym: SymId,
}

/// A named constant with its nominal value: a parameter or a gain.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The name (`m`, or `k1` for a gain).
    pub name: String,
    /// The symbol interned in [`System::pool`].
    pub sym: SymId,
    /// The nominal value as written.
    pub value: f64,
    /// The nominal value as an exact rational: integers exactly, floats by their shortest
    /// decimal representation (`0.1` is exactly `1/10`).
    pub exact: Rational,
}

/// The design method of `[controller] method`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The textbook recursive design for strict-feedback systems, with `V = ½Σz_i²`.
    #[default]
    Backstepping,
    /// The recursion of the BaCLNS paper and package.
    Baclns,
    /// Adaptive backstepping with tuning functions (Krstić, Kanellakopoulos, Kokotović
    /// 1995, ch. 4): the unknown parameters are estimated online.
    Adaptive,
}

impl Method {
    /// Every method, in the order of the spec.
    pub const ALL: [Method; 3] = [Method::Backstepping, Method::Baclns, Method::Adaptive];

    /// The name used in the system file (`"backstepping"`, `"baclns"`, `"adaptive"`).
    pub fn name(self) -> &'static str {
        match self {
            Method::Backstepping => "backstepping",
            Method::Baclns => "baclns",
            Method::Adaptive => "adaptive",
        }
    }
}

/// A parameter of `[controller] unknown`: its true value is unknown and is estimated
/// online by the adaptive law.
///
/// Its `[parameters]` value is the nominal value, which the plant model uses as the true
/// value and which is the default initial estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct Unknown {
    /// The position of the parameter in [`System::parameters`].
    pub param: usize,
    /// The estimate `NAME_hat`: an input of the law, not a constant.
    pub estimate: Symbol,
    /// The adaptation gain `gamma_NAME` with its value from `adaptation_gains`.
    pub gain: Parameter,
}

/// What the first state tracks (`[controller] reference`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Reference {
    /// An expression in `t` and parameters (`"0"` by default).
    Expr(ExprId),
    /// `"external"`: the reference and its first `n` derivatives are inputs of the
    /// generated code; `yr[i]` is the symbol `yr{i}` standing for the `i`-th derivative,
    /// for `i` in `0..=n`.
    External {
        /// The symbols `yr0..yrn` (`n + 1` of them).
        yr: Vec<SymId>,
    },
}

/// The comparison of an [`Assumption`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Comparison {
    /// `>`
    Greater,
    /// `>=`
    GreaterEq,
    /// `<`
    Less,
    /// `<=`
    LessEq,
}

impl Comparison {
    /// Every comparison, longest spelling first (so `>=` is matched before `>`).
    pub const ALL: [Comparison; 4] = [
        Comparison::GreaterEq,
        Comparison::LessEq,
        Comparison::Greater,
        Comparison::Less,
    ];

    /// The operator as written (`>`, `>=`, `<`, `<=`).
    pub fn symbol(self) -> &'static str {
        match self {
            Comparison::Greater => ">",
            Comparison::GreaterEq => ">=",
            Comparison::Less => "<",
            Comparison::LessEq => "<=",
        }
    }
}

/// One entry of `[controller] assume`: a bound `NAME OP NUMBER` on a state or a parameter
/// that the user asserts along every trajectory of interest. It is used only to decide
/// whether an input coefficient `g_i` can vanish, and is an assumption of the law (for the
/// header of generated code).
#[derive(Debug, Clone, PartialEq)]
pub struct Assumption {
    /// The state or parameter bounded.
    pub name: String,
    /// Its symbol in [`System::pool`].
    pub sym: SymId,
    /// The comparison.
    pub op: Comparison,
    /// The bound, a finite number.
    pub bound: f64,
    /// The bound as written in the file (`0`, `-2.5`, `1e-3`).
    pub bound_text: String,
}

impl std::fmt::Display for Assumption {
    /// `w > 0`: name, operator and bound as written, separated by single spaces.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {} {}", self.name, self.op.symbol(), self.bound_text)
    }
}

/// The integration scheme of a run (`simulation.integrator` in the system file).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Classical fixed-step fourth-order Runge–Kutta with step `dt`.
    #[default]
    Rk4,
    /// Adaptive Dormand–Prince 5(4) with error control by `rtol`/`atol`; the trajectory is
    /// sampled every `dt` through the method's fourth-order dense output.
    Dopri5,
    /// Explicit Euler with step `dt`: `x_{k+1} = x_k + dt · f(t_k, x_k, u(t_k, x_k))`,
    /// `t_k = k · dt`. This is the update rule of the BaCLNS package, kept for comparison.
    Euler,
}

impl Integrator {
    /// Every integrator, in the order of the spec.
    pub const ALL: [Integrator; 3] = [Integrator::Rk4, Integrator::Dopri5, Integrator::Euler];

    /// The name used in the system file (`rk4`, `euler`, `dopri5`).
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::Euler => "euler",
            Integrator::Dopri5 => "dopri5",
        }
    }
}

impl std::fmt::Display for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// An integrator name that is not one of [`Integrator::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown integrator `{0}`, expected one of rk4, dopri5, euler")]
pub struct UnknownIntegrator(pub String);

impl std::str::FromStr for Integrator {
    type Err = UnknownIntegrator;

    fn from_str(s: &str) -> Result<Integrator, UnknownIntegrator> {
        Integrator::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| UnknownIntegrator(s.to_string()))
    }
}

/// The validated `[simulation]` table, with the spec's defaults filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// End time (`> 0`); simulations start at `t = 0`.
    pub t_final: f64,
    /// Fixed step (rk4, euler) or output spacing (dopri5); `0 < dt <= t_final`.
    pub dt: f64,
    /// `x(0)`, one finite value per state.
    pub initial_state: Vec<f64>,
    /// The integrator.
    pub integrator: Integrator,
    /// Relative tolerance for dopri5 (`> 0`).
    pub rtol: f64,
    /// Absolute tolerance for dopri5 (`> 0`).
    pub atol: f64,
    /// Plant-only overrides of parameters, in file order; each names a declared parameter
    /// and has a finite value.
    pub plant_parameters: Vec<(String, f64)>,
    /// The period of the simulated zero-order hold (`[simulation] sample_period`, else
    /// `[controller] sample_period`): a whole multiple of `dt`. `None`: the law is
    /// evaluated continuously (in every integrator stage).
    pub sample_period: Option<f64>,
    /// The raw setpoint `r(t)` fed through the reference filter (`[simulation]
    /// setpoint`): an expression in `t` and parameters.
    pub setpoint: Option<ExprId>,
    /// `θ̂(0)`, one value per unknown (the nominal values by default); empty unless the
    /// method is adaptive.
    pub initial_estimate: Vec<f64>,
}

/// A validated system: everything the design and code generation stages need.
///
/// Invariants (established by [`System::from_str`]):
/// * `states`, `input`, `parameters` and `gains` have pairwise distinct names, none of
///   them `t`, `pi`, `e` or a function name of the grammar;
/// * `dynamics[i]` is `d(states[i])/dt` and mentions only states, the input, parameters
///   and `t`;
/// * `gains` are `k1..kn` with positive finite values, `parameters` are in file order with
///   finite values;
/// * a [`Reference::Expr`] mentions only `t` and parameters.
#[derive(Debug, Clone)]
pub struct System {
    /// The system file as the user named it (used in messages and generated headers).
    pub file: PathBuf,
    /// The `name` of the system, an identifier.
    pub name: String,
    /// The one-line description, if any.
    pub description: Option<String>,
    /// The SPDX license expression of the generated files, if any.
    pub license: Option<String>,
    /// The SHA-256 of the system file's bytes, in lowercase hex: generated files name it
    /// so a pasted law can be traced to its source.
    pub source_sha256: String,
    /// The arena holding every expression and symbol of the system.
    pub pool: Pool,
    /// The states, in file order.
    pub states: Vec<Symbol>,
    /// The control input.
    pub input: Symbol,
    /// The time symbol `t` (always interned).
    pub time: SymId,
    /// The parameters, in file order.
    pub parameters: Vec<Parameter>,
    /// The gains `k1..kn` with their nominal values.
    pub gains: Vec<Parameter>,
    /// `dynamics[i]` is `d(states[i])/dt`.
    pub dynamics: Vec<ExprId>,
    /// `dynamics_source[i]` is the expression string of `dynamics[i]` as written.
    pub dynamics_source: Vec<String>,
    /// The design method.
    pub method: Method,
    /// The unknowns of `[controller] unknown`, in that order: non-empty exactly when the
    /// method is adaptive. Their estimate and gain names are distinct from every other name.
    pub unknowns: Vec<Unknown>,
    /// What the first state tracks.
    pub reference: Reference,
    /// `[controller] assume`, in file order.
    pub assumptions: Vec<Assumption>,
    /// The actuator range `(lo, hi)` of `[controller] input_limits`: finite, `lo < hi`.
    /// Every target and the simulation clamp `u` to it after evaluating the law.
    pub input_limits: Option<(f64, f64)>,
    /// `[controller] sample_period`: the period (s, positive and finite) of the deployed
    /// zero-order-hold loop, for the sampled-data analysis.
    pub sample_period: Option<f64>,
    /// `[controller] reference_filter` bandwidth `ω` (rad/s, positive and finite); only
    /// with an external reference.
    pub reference_filter: Option<f64>,
    /// The simulation settings.
    pub simulation: Simulation,
}

/// The text of the file at `path` (a system or family file).
///
/// # Errors
/// [`Error::Read`] when it cannot be read; [`Error::Invalid`] when it is not UTF-8 (the
/// message gives the line, column and offset of the first bad byte).
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|source| Error::Read {
        file: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let offset = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let valid = std::str::from_utf8(&bytes[..offset]).unwrap_or_default();
        let (line, column) = validate::line_column(valid, offset);
        Error::invalid(
            Location::file(path),
            format!(
                "line {line}, column {column}: the file is not valid UTF-8 (byte 0x{:02x} at offset {offset})",
                bytes.get(offset).copied().unwrap_or_default()
            ),
        )
    })
}

impl System {
    /// Reads and validates the system file at `path`.
    ///
    /// # Errors
    /// [`Error::Read`] when the file cannot be read; [`Error::Invalid`] when it is not
    /// UTF-8, not TOML, or breaks a rule of the spec (the location names the file, the
    /// dotted key and, for expressions, the column).
    pub fn from_file(path: impl AsRef<Path>) -> Result<System> {
        let path = path.as_ref();
        System::from_str(&read_text(path)?, path)
    }

    /// Validates the system file contents `src`; `file` is only used to name the file in
    /// errors and in [`System::file`].
    ///
    /// (Not the [`std::str::FromStr`] trait, which cannot take the file name.)
    ///
    /// # Errors
    /// [`Error::Invalid`] when `src` is not TOML or breaks a rule of the spec.
    pub fn from_str(src: &str, file: &Path) -> Result<System> {
        validate::validate(src, file)
    }

    /// The number of states `n`.
    pub fn n(&self) -> usize {
        self.states.len()
    }

    /// The position of the state `sym` in [`System::states`], if it is a state.
    pub fn state_index(&self, sym: SymId) -> Option<usize> {
        self.states.iter().position(|s| s.sym == sym)
    }

    /// The parameter named `name`, if declared.
    pub fn parameter(&self, name: &str) -> Option<&Parameter> {
        self.parameters.iter().find(|p| p.name == name)
    }

    /// The nominal parameter values, in file order.
    pub fn param_values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.value).collect()
    }

    /// The nominal gain values `k1..kn`.
    pub fn gain_values(&self) -> Vec<f64> {
        self.gains.iter().map(|k| k.value).collect()
    }

    /// The parameter values of the simulated plant, in file order: the nominal values with
    /// `[simulation.parameters]` applied.
    pub fn plant_param_values(&self) -> Vec<f64> {
        self.parameters
            .iter()
            .map(|p| {
                self.simulation
                    .plant_parameters
                    .iter()
                    .find(|(name, _)| *name == p.name)
                    .map_or(p.value, |(_, v)| *v)
            })
            .collect()
    }

    /// Every `(symbol, nominal value)` of the constants, parameters, gains then adaptation
    /// gains, in file order (handy for [`expr::eval`](crate::expr::eval)).
    pub fn constant_values(&self) -> Vec<(SymId, f64)> {
        self.parameters
            .iter()
            .chain(&self.gains)
            .chain(self.unknowns.iter().map(|u| &u.gain))
            .map(|p| (p.sym, p.value))
            .collect()
    }

    /// The parameter of the unknown `u`.
    pub fn unknown_parameter(&self, u: &Unknown) -> &Parameter {
        &self.parameters[u.param]
    }

    /// Whether the reference is `"external"`.
    pub fn is_external_reference(&self) -> bool {
        matches!(self.reference, Reference::External { .. })
    }
}
