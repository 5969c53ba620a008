//! The family file (`--family FAMILY.toml`): which random systems a dataset holds.
//!
//! Read in two steps like a system file: serde structs that mirror `docs/dataset.md` key for
//! key (unknown keys denied), then validation into a [`Family`]. Every error names the file,
//! the dotted key and the line and column of the offending value.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Location, Result};
use crate::system::{self, MAX_NAME_CHARS, MAX_STATES};

/// The longest family `name`: row systems are named `NAME_ID` with an id of up to 20 digits.
pub const MAX_FAMILY_NAME_CHARS: usize = MAX_NAME_CHARS - 21;

/// The most terms a drift may have.
pub const MAX_TERMS: u32 = 12;

/// The highest power of a polynomial factor.
pub const MAX_DEGREE: u32 = 8;

/// The most library factors in one product term.
pub const MAX_FACTORS: u32 = 4;

/// The most decimals of a drawn number.
pub const MAX_DECIMALS: u32 = 6;

/// The most samples of a trajectory kept per row.
pub const MAX_SAMPLES: u32 = 100_000;

/// One kind of factor of the drift's term library, in a state `x_j`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Factor {
    /// `x_j^p`, `1 <= p <= max_degree`.
    Poly,
    /// `sin(x_j)`.
    Sin,
    /// `cos(x_j)`.
    Cos,
    /// `exp(-x_j^2)`.
    Gauss,
    /// `tanh(x_j)`.
    Tanh,
}

impl Factor {
    /// The name in the family file.
    pub(crate) fn name(self) -> &'static str {
        match self {
            Factor::Poly => "poly",
            Factor::Sin => "sin",
            Factor::Cos => "cos",
            Factor::Gauss => "gauss",
            Factor::Tanh => "tanh",
        }
    }
}

/// The form of an input coefficient `g_i` (of `x_{i+1}`, or of `u` for the last state).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum InputForm {
    /// `g_i = c`.
    Constant,
    /// `g_i = c + s(x_j)^2` with `s` a factor of the term library (degree 1 for `poly`),
    /// `j <= i`: never 0, since `c > 0`.
    Squared,
}

/// A design method a row may draw (the system file's `[controller] method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum RowMethod {
    /// `backstepping`.
    Backstepping,
    /// `baclns`.
    Baclns,
}

impl RowMethod {
    /// The name in the system file.
    pub(crate) fn name(self) -> &'static str {
        match self {
            RowMethod::Backstepping => "backstepping",
            RowMethod::Baclns => "baclns",
        }
    }
}

/// A validated family file.
#[derive(Debug, Clone, PartialEq)]
pub struct Family {
    /// The file as named by the user.
    pub(crate) file: PathBuf,
    /// The SHA-256 of its bytes, in lowercase hex.
    pub(crate) sha256: String,
    /// `name`: the row systems are `NAME_ID`.
    pub(crate) name: String,
    /// `description`: one line for the manifest.
    pub(crate) description: Option<String>,
    /// `decimals`: every drawn number is rounded to this many decimals.
    pub(crate) decimals: u32,
    /// `[states] n`: the inclusive range of the number of states.
    pub(crate) n: (u32, u32),
    /// `[drift]`.
    pub(crate) drift: Drift,
    /// `[input]`.
    pub(crate) input: Input,
    /// `[parameters]`: the probabilities that a drawn constant is a named parameter.
    pub(crate) parameters: Parameters,
    /// `[controller]`.
    pub(crate) controller: Controller,
    /// `[simulation]`, when trajectories are asked for.
    pub(crate) simulation: Option<Simulation>,
}

/// `[drift]`: the term library of the drifts `f_i(x_1..x_i)`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Drift {
    /// `library`: the factor kinds, in file order, without repeats.
    pub(crate) library: Vec<Factor>,
    /// `max_degree`: the highest power of a `poly` factor.
    pub(crate) max_degree: u32,
    /// `max_factors`: a term is the product of 1..=max_factors factors.
    pub(crate) max_factors: u32,
    /// `min_terms`, `max_terms`: the number of terms of each drift.
    pub(crate) terms: (u32, u32),
    /// `coefficients`: the range of the coefficient of each term.
    pub(crate) coefficients: (f64, f64),
}

/// `[input]`: the input coefficients `g_i`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Input {
    /// `forms`: each `g_i` draws one.
    pub(crate) forms: Vec<InputForm>,
    /// `constant`: the range of `c > 0`.
    pub(crate) constant: (f64, f64),
}

/// `[parameters]`: which drawn constants are symbolic parameters instead of numbers.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Parameters {
    /// `drift`: the probability that a drift coefficient is a parameter `a1, a2, …`.
    pub(crate) drift: f64,
    /// `input`: the probability that an input constant `c` is a parameter `b1, b2, …`.
    pub(crate) input: f64,
}

/// `[controller]`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Controller {
    /// `methods`: each row draws one.
    pub(crate) methods: Vec<RowMethod>,
    /// `gains`: the range of every gain `k_i > 0`.
    pub(crate) gains: (f64, f64),
}

/// `[simulation]`: the closed-loop run stored with each row.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Simulation {
    /// `initial_state`: every `x_i(0)` is drawn from this range.
    pub(crate) initial_state: (f64, f64),
    /// `t_final`: the horizon.
    pub(crate) t_final: f64,
    /// `dt`: the RK4 step.
    pub(crate) dt: f64,
    /// `samples`: the samples kept, evenly spaced from 0 to `t_final`.
    pub(crate) samples: u32,
    /// Integrator steps between two kept samples.
    pub(crate) every: usize,
}

impl Family {
    /// The family file as named by the user.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The SHA-256 of the family file's bytes, in lowercase hex.
    pub fn sha256(&self) -> &str {
        &self.sha256
    }

    /// The family's `name`; its rows' systems are named `NAME_ID`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether each row holds a closed-loop run (the family has `[simulation]`).
    pub fn has_simulation(&self) -> bool {
        self.simulation.is_some()
    }
}

// ----- the raw file ----------------------------------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFamily {
    name: String,
    description: Option<String>,
    decimals: Option<i64>,
    states: RawStates,
    drift: RawDrift,
    #[serde(default)]
    input: RawInput,
    #[serde(default)]
    parameters: RawParameters,
    #[serde(default)]
    controller: RawController,
    simulation: Option<RawSimulation>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStates {
    n: [i64; 2],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDrift {
    library: Vec<Factor>,
    max_degree: Option<i64>,
    max_factors: Option<i64>,
    min_terms: Option<i64>,
    max_terms: Option<i64>,
    coefficients: Option<[f64; 2]>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInput {
    forms: Option<Vec<InputForm>>,
    constant: Option<[f64; 2]>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameters {
    drift: Option<f64>,
    input: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    methods: Option<Vec<RowMethod>>,
    gains: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    initial_state: Option<[f64; 2]>,
    t_final: Option<f64>,
    dt: Option<f64>,
    samples: Option<i64>,
}

// ----- validation ------------------------------------------------------------------------

impl Family {
    /// Reads and validates the family file at `path`.
    ///
    /// # Errors
    /// [`Error::Read`] when the file cannot be read; [`Error::Invalid`] naming the file, the
    /// key and the line and column for every rule of `docs/dataset.md` it breaks.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Family> {
        let path = path.as_ref();
        Family::from_str(&system::read_text(path)?, path)
    }

    /// Validates the family file text `src`; `file` names it in messages.
    ///
    /// # Errors
    /// As for [`Family::from_file`].
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(src: &str, file: &Path) -> Result<Family> {
        let located = |e: Error| locate(src, e);
        let raw: RawFamily = system::deserialize_toml(src, file).map_err(located)?;
        Checker { file }.family(raw, src).map_err(located)
    }
}

/// Adds the line and column of the value at the error's key, when it has one and the key
/// is in the source (every validation error is located by its key).
fn locate(src: &str, e: Error) -> Error {
    match e {
        Error::Invalid {
            location,
            message,
            hint,
        } if location.column.is_none() && location.key.is_some() => {
            let key = location.key.as_deref().unwrap_or_default();
            let message = match system::key_position(src, key) {
                Some((line, column)) => format!("line {line}, column {column}: {message}"),
                None => message,
            };
            Error::Invalid {
                location,
                message,
                hint,
            }
        }
        other => other,
    }
}

struct Checker<'a> {
    file: &'a Path,
}

impl Checker<'_> {
    fn err(&self, key: &str, message: String) -> Error {
        Error::invalid(Location::key(self.file, key), message)
    }

    fn err_hint(&self, key: &str, message: String, hint: &str) -> Error {
        Error::invalid_hint(Location::key(self.file, key), message, hint)
    }

    /// An integer in `lo..=hi`, or `default`.
    fn int(&self, key: &str, v: Option<i64>, default: u32, lo: u32, hi: u32) -> Result<u32> {
        let Some(v) = v else { return Ok(default) };
        if v < i64::from(lo) || v > i64::from(hi) {
            return Err(self.err(key, format!("{key} must be within {lo}..={hi}, found {v}")));
        }
        Ok(v as u32)
    }

    /// A range `[lo, hi]` of finite numbers with `lo <= hi`, both above 0 when `positive`.
    fn range(
        &self,
        key: &str,
        v: Option<[f64; 2]>,
        default: (f64, f64),
        positive: bool,
    ) -> Result<(f64, f64)> {
        let Some([lo, hi]) = v else {
            return Ok(default);
        };
        for (i, x) in [lo, hi].into_iter().enumerate() {
            if !x.is_finite() {
                return Err(self.err(
                    &format!("{key}[{i}]"),
                    format!("{key} must be two finite numbers, found {x}"),
                ));
            }
            if positive && x <= 0.0 {
                return Err(self.err_hint(
                    &format!("{key}[{i}]"),
                    format!("{key} must be a range of positive numbers, found {x}"),
                    "write [lo, hi] with 0 < lo <= hi",
                ));
            }
        }
        if lo > hi {
            return Err(self.err_hint(
                key,
                format!("{key} is the range [{lo}, {hi}], whose low end is above its high end"),
                "write [lo, hi] with lo <= hi",
            ));
        }
        Ok((lo, hi))
    }

    /// A probability in `[0, 1]`, default 0.
    fn probability(&self, key: &str, v: Option<f64>) -> Result<f64> {
        let p = v.unwrap_or(0.0);
        if !(0.0..=1.0).contains(&p) {
            return Err(self.err(
                key,
                format!("{key} is a probability and must be within [0, 1], found {p}"),
            ));
        }
        Ok(p)
    }

    /// A positive number that does not round to 0 at `decimals`.
    fn not_rounding_to_zero(&self, key: &str, lo: f64, decimals: u32) -> Result<()> {
        if round(lo, decimals) <= 0.0 {
            return Err(self.err_hint(
                key,
                format!("{key} starts at {lo}, which rounds to 0 with decimals = {decimals}"),
                "raise the low end or the top-level decimals",
            ));
        }
        Ok(())
    }

    /// Checks every key of the family file, in file order, and builds the family.
    fn family(&self, raw: RawFamily, src: &str) -> Result<Family> {
        let name = raw.name;
        self.check_name(&name, raw.description.as_deref())?;
        let decimals = self.int("decimals", raw.decimals, 2, 0, MAX_DECIMALS)?;
        let (n_lo, n_hi) = self.state_counts(raw.states.n)?;
        let drift = self.drift(raw.drift)?;

        let forms = raw
            .input
            .forms
            .unwrap_or_else(|| vec![InputForm::Constant, InputForm::Squared]);
        if forms.is_empty() {
            return Err(self.err_hint(
                "input.forms",
                "the list of input forms is empty".into(),
                "list \"constant\", \"squared\" or both",
            ));
        }
        let constant = self.range("input.constant", raw.input.constant, (0.5, 2.0), true)?;
        self.not_rounding_to_zero("input.constant", constant.0, decimals)?;

        let parameters = Parameters {
            drift: self.probability("parameters.drift", raw.parameters.drift)?,
            input: self.probability("parameters.input", raw.parameters.input)?,
        };

        let methods = raw
            .controller
            .methods
            .unwrap_or_else(|| vec![RowMethod::Backstepping]);
        if methods.is_empty() {
            return Err(self.err_hint(
                "controller.methods",
                "the list of methods is empty".into(),
                "list \"backstepping\", \"baclns\" or both",
            ));
        }
        let gains = self.range("controller.gains", raw.controller.gains, (1.0, 5.0), true)?;
        self.not_rounding_to_zero("controller.gains", gains.0, decimals)?;

        let simulation = match raw.simulation {
            None => None,
            Some(s) => Some(self.simulation(s)?),
        };
        Ok(Family {
            file: self.file.to_path_buf(),
            sha256: crate::system::sha256_hex(src.as_bytes()),
            name,
            description: raw.description,
            decimals,
            n: (n_lo as u32, n_hi as u32),
            drift,
            input: Input { forms, constant },
            parameters,
            controller: Controller { methods, gains },
            simulation,
        })
    }

    /// `name` is an identifier short enough for row names, `description` one line.
    fn check_name(&self, name: &str, description: Option<&str>) -> Result<()> {
        let identifier = {
            let mut c = name.chars();
            c.next()
                .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                && c.all(|c| c.is_ascii_alphanumeric() || c == '_')
        };
        if !identifier {
            return Err(self.err_hint(
                "name",
                format!("the family name {name:?} is not an identifier"),
                "an identifier is a letter or '_' followed by letters, digits and '_'",
            ));
        }
        if name.chars().count() > MAX_FAMILY_NAME_CHARS {
            return Err(self.err(
                "name",
                format!("the family name has {} characters, more than the {MAX_FAMILY_NAME_CHARS} allowed (the rows are named NAME_ID)", name.chars().count()),
            ));
        }
        if let Some(d) = description {
            if d.contains(['\n', '\r']) {
                return Err(self.err("description", "the description must be one line".into()));
            }
        }
        Ok(())
    }

    /// `states.n`: the range of state counts, within `1..=MAX_STATES`.
    fn state_counts(&self, n: [i64; 2]) -> Result<(i64, i64)> {
        let [n_lo, n_hi] = n;
        for (i, v) in [n_lo, n_hi].into_iter().enumerate() {
            if !(1..=MAX_STATES as i64).contains(&v) {
                return Err(self.err(
                    &format!("states.n[{i}]"),
                    format!("the number of states must be within 1..={MAX_STATES}, found {v}"),
                ));
            }
        }
        if n_lo > n_hi {
            return Err(self.err_hint(
                "states.n",
                format!(
                    "states.n is the range [{n_lo}, {n_hi}], whose low end is above its high end"
                ),
                "write [lo, hi] with lo <= hi",
            ));
        }
        Ok((n_lo, n_hi))
    }

    /// The `[drift]` table: a library without repeats, the term counts and degrees, and
    /// the coefficient range.
    fn drift(&self, d: RawDrift) -> Result<Drift> {
        if d.library.is_empty() {
            return Err(self.err_hint(
                "drift.library",
                "the term library is empty".into(),
                "list at least one of \"poly\", \"sin\", \"cos\", \"gauss\", \"tanh\"",
            ));
        }
        for (i, f) in d.library.iter().enumerate() {
            if d.library[..i].contains(f) {
                return Err(self.err(
                    &format!("drift.library[{i}]"),
                    format!("\"{}\" is listed twice", f.name()),
                ));
            }
        }
        let max_degree = self.int("drift.max_degree", d.max_degree, 3, 1, MAX_DEGREE)?;
        let max_factors = self.int("drift.max_factors", d.max_factors, 2, 1, MAX_FACTORS)?;
        let min_terms = self.int("drift.min_terms", d.min_terms, 0, 0, MAX_TERMS)?;
        let max_terms = self.int("drift.max_terms", d.max_terms, 3, 0, MAX_TERMS)?;
        if min_terms > max_terms {
            return Err(self.err(
                "drift.min_terms",
                format!("drift.min_terms = {min_terms} is above drift.max_terms = {max_terms}"),
            ));
        }
        let coefficients = self.range("drift.coefficients", d.coefficients, (-2.0, 2.0), false)?;
        Ok(Drift {
            library: d.library,
            max_degree,
            max_factors,
            terms: (min_terms, max_terms),
            coefficients,
        })
    }

    fn simulation(&self, s: RawSimulation) -> Result<Simulation> {
        let initial_state = self.range(
            "simulation.initial_state",
            s.initial_state,
            (-1.0, 1.0),
            false,
        )?;
        let positive = |key: &str, v: Option<f64>, default: f64| -> Result<f64> {
            let v = v.unwrap_or(default);
            if !(v.is_finite() && v > 0.0) {
                return Err(self.err(key, format!("{key} must be a positive number, found {v}")));
            }
            Ok(v)
        };
        let t_final = positive("simulation.t_final", s.t_final, 5.0)?;
        let dt = positive("simulation.dt", s.dt, 0.01)?;
        let samples = self.int("simulation.samples", s.samples, 51, 2, MAX_SAMPLES)?;
        let steps = (t_final / dt).round();
        if (steps * dt - t_final).abs() > 1e-9 * t_final || steps < 1.0 {
            return Err(self.err(
                "simulation.dt",
                format!("simulation.t_final = {t_final} is not a whole number of steps dt = {dt}"),
            ));
        }
        let steps = steps as usize;
        let intervals = samples as usize - 1;
        if steps % intervals != 0 {
            return Err(self.err_hint(
                "simulation.samples",
                format!("{samples} samples split the {steps} steps of t_final / dt into {intervals} intervals, which do not divide them"),
                "choose samples - 1 as a divisor of t_final / dt",
            ));
        }
        Ok(Simulation {
            initial_state,
            t_final,
            dt,
            samples,
            every: steps / intervals,
        })
    }
}

/// `x` rounded to `decimals` decimals (half away from zero), `-0` written as `0`.
pub(crate) fn round(x: f64, decimals: u32) -> f64 {
    let scale = 10f64.powi(decimals as i32);
    let r = (x * scale).round() / scale;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}
