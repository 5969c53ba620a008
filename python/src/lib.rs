//! `baclns_codegen._native`: the Python bindings of baclns-codegen (the pure-Python part of
//! the package, `baclns_codegen/`, re-exports them and adds the command line, the plots and
//! SymPy).
//!
//! Every entry point goes through the library the command line uses, so a law derived here
//! is the law `baclns-codegen law` prints, and `Law.control` evaluates the lowered program
//! that the code generator prints and the simulation runs (`program::Tape`), over whole
//! NumPy arrays with the GIL released.

use std::path::{Path, PathBuf};

use baclns_codegen::internal::codegen::{self, Options};
use baclns_codegen::internal::design::derive_with;
use baclns_codegen::internal::program::{Construction, Lowered};
use baclns_codegen::internal::report;
use baclns_codegen::internal::sim::{
    self as bsim, metrics_table, to_csv, to_json, LawLoop, Metrics, RunInfo, SimOptions, Trajectory,
};
use baclns_codegen::internal::system::{Integrator, System as Sys};
use baclns_codegen::internal::{
    check_f32, linearization_line, loop_options, run_info, run_notes, Derived,
};
use baclns_codegen::{Dataset, Error, Family, Float, Method, Rejection, Target};
use numpy::{
    PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use serde_json::Value;

mod kernel;
mod vmath;
use kernel::{Col, Constants, Kernel, Refs, RowArgs};

create_exception!(
    baclns_codegen,
    SystemFileError,
    PyValueError,
    "A system file that breaks a rule of the format, or that has no backstepping law.\n\n\
     `str(e)` is the message the command line prints after `error: `. The attributes say \
     where: `file` (the file as named, or `<string>` for `loads`), `key` (the dotted TOML \
     key, or None), `line` (the 1-based line of the key, or of a TOML syntax error, in the \
     file; None when unknown) and `column` (for expressions, the 1-based column inside the \
     key's string, as in the message; None otherwise)."
);
create_exception!(
    baclns_codegen,
    SimulationError,
    PyRuntimeError,
    "A simulation that could not be completed (it diverged, the law was not finite along \
     the run, or a setting is out of range). `partial` is the `Simulation` of the samples \
     stored before the run stopped, or None."
);

/// The Python exception for a library error. `source` is the system file's text, when
/// known, to find the line of the key.
fn py_err(e: Error, source: Option<&str>) -> PyErr {
    let text = e.to_string();
    match e {
        Error::Invalid { location, .. } => {
            // A key's line comes from the file; a whole-file error (TOML syntax, UTF-8)
            // says its line and column in the message.
            let (line, column) = match &location.key {
                Some(k) => (source.and_then(|src| key_line(src, k)), location.column),
                None => match message_position(&text) {
                    Some((l, c)) => (Some(l), Some(c)),
                    None => (None, location.column),
                },
            };
            Python::with_gil(|py| {
                let err = SystemFileError::new_err(text);
                let v = err.value(py);
                let file = location.file.display().to_string();
                let set = || -> PyResult<()> {
                    v.setattr("file", file)?;
                    v.setattr("key", location.key.clone())?;
                    v.setattr("line", line)?;
                    v.setattr("column", column)?;
                    Ok(())
                };
                match set() {
                    Ok(()) => err,
                    Err(e) => e,
                }
            })
        }
        Error::Read { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(text)
        }
        Error::Read { .. } | Error::Write { .. } => PyOSError::new_err(text),
        Error::Simulation { .. } => SimulationError::new_err(text),
        Error::Unsupported { .. } | Error::Config { .. } => PyValueError::new_err(text),
        Error::Internal(_) => PyRuntimeError::new_err(text),
    }
}

/// The 1-based line where the dotted `key` is defined in the TOML text `src` (the line of
/// the deepest part of the key that exists, so `dynamics.x9` in a file without `x9`
/// gives the `[dynamics]` header).
fn key_line(src: &str, key: &str) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let root = DeTable::parse(src).ok()?;
    let mut table = root.get_ref();
    let mut found: Option<usize> = None;
    for part in key.split('.') {
        // `assume[2]` and the like: the name before the index.
        let name = part.split('[').next().unwrap_or(part);
        let Some((k, v)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == name) else {
            break;
        };
        found = Some(k.span().start);
        match v.get_ref() {
            DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    found.map(|at| src[..at.min(src.len())].matches('\n').count() + 1)
}

/// `line L, column C` in a message about the whole file (a TOML syntax error, invalid
/// UTF-8).
fn message_position(text: &str) -> Option<(usize, usize)> {
    let number_after = |s: &str, word: &str| -> Option<(usize, usize)> {
        let at = s.find(word)? + word.len();
        let digits: String = s[at..].chars().take_while(|c| c.is_ascii_digit()).collect();
        Some((digits.parse().ok()?, at + digits.len()))
    };
    let (line, end) = number_after(text, ": line ")?;
    let (column, _) = number_after(&text[end..], ", column ")?;
    Some((line, column))
}

/// The error, located in `file` when it has no file of its own (what the library's
/// `Error::in_file` does for the command line).
fn in_file(e: Error, file: &Path) -> Error {
    match e {
        Error::Invalid {
            mut location,
            message,
            hint,
        } if location.file.as_os_str().is_empty() => {
            location.file = file.to_path_buf();
            Error::Invalid {
                location,
                message,
                hint,
            }
        }
        other => other,
    }
}

fn parse_name<T: Copy>(what: &str, s: &str, all: &[T], name: fn(T) -> &'static str) -> PyResult<T> {
    all.iter().copied().find(|&v| name(v) == s).ok_or_else(|| {
        let names: Vec<&str> = all.iter().map(|&v| name(v)).collect();
        PyValueError::new_err(format!(
            "unknown {what} '{s}', expected one of {}",
            names.join(", ")
        ))
    })
}

fn parse_method(method: Option<&str>) -> PyResult<Option<Method>> {
    method
        .map(|m| parse_name("method", m, &Method::ALL, Method::name))
        .transpose()
}

fn parse_lowering(lowering: Option<&str>) -> PyResult<Construction> {
    Ok(match lowering {
        None => Construction::default(),
        Some(s) => parse_name("lowering", s, &Construction::ALL, Construction::name)?,
    })
}

/// A JSON value as the Python value `json.loads` would give.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_py(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, item) in map {
                dict.set_item(k, to_py(py, item)?)?;
            }
            dict.into_any()
        }
    })
}

/// A system file, read and validated (not yet derived).
///
/// Made by `load(path)` or `loads(text)`; `derive()` gives its `Law`.
#[pyclass(module = "baclns_codegen", frozen)]
struct System {
    file: PathBuf,
    source: String,
    name: String,
    description: Option<String>,
    states: Vec<String>,
    input: String,
    parameters: Vec<(String, f64)>,
    gains: Vec<(String, f64)>,
    method: String,
}

impl System {
    fn parse(source: String, file: PathBuf) -> PyResult<System> {
        let sys = Sys::from_str(&source, &file).map_err(|e| py_err(e, Some(&source)))?;
        Ok(System {
            name: sys.name.clone(),
            description: sys.description.clone(),
            states: sys.states.iter().map(|s| s.name.clone()).collect(),
            input: sys.input.name.clone(),
            parameters: sys
                .parameters
                .iter()
                .map(|p| (p.name.clone(), p.value))
                .collect(),
            gains: sys
                .gains
                .iter()
                .map(|g| (g.name.clone(), g.value))
                .collect(),
            method: sys.method.name().to_string(),
            file,
            source,
        })
    }

    /// Derives (and certifies) the law with `method`, and lowers it with `construction`.
    fn derived(
        &self,
        py: Python<'_>,
        method: Option<Method>,
        construction: Construction,
    ) -> PyResult<(Derived, Lowered)> {
        let (source, file) = (&self.source, &self.file);
        py.allow_threads(|| -> Result<(Derived, Lowered), Error> {
            let mut sys = Sys::from_str(source, file)?;
            let method = method.unwrap_or(sys.method);
            let law = derive_with(&mut sys, method)?;
            let derived = Derived { sys, law };
            let lowered = derived.lower(construction).map_err(|e| in_file(e, file))?;
            Ok((derived, lowered))
        })
        .map_err(|e| py_err(e, Some(source)))
    }
}

#[pymethods]
impl System {
    /// Derives the control law and verifies its Lyapunov certificate.
    ///
    /// `method` is "backstepping", "baclns" or "adaptive" (default: the file's
    /// `[controller] method`).
    /// Raises `SystemFileError` when the system has no backstepping law.
    #[pyo3(signature = (method=None))]
    fn derive(&self, py: Python<'_>, method: Option<&str>) -> PyResult<Law> {
        let (derived, lowered) =
            self.derived(py, parse_method(method)?, Construction::default())?;
        Ok(Law::new(derived, lowered, self.source.clone()))
    }

    /// The file as named to `load` (`<string>` for `loads`, unless named there).
    #[getter]
    fn file(&self) -> String {
        self.file.display().to_string()
    }
    /// The system file's text.
    #[getter]
    fn source(&self) -> &str {
        &self.source
    }
    /// The system's `name`.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }
    /// The system's `description`, or None.
    #[getter]
    fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }
    /// The state names, in the order of `states` (the columns of `x`).
    #[getter]
    fn states(&self) -> Vec<String> {
        self.states.clone()
    }
    /// The input's name.
    #[getter]
    fn input(&self) -> &str {
        &self.input
    }
    /// The nominal parameters, in file order.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        pairs(py, &self.parameters)
    }
    /// The nominal gains k1..kn.
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        pairs(py, &self.gains)
    }
    /// The file's design method ("backstepping", "baclns" or "adaptive").
    #[getter]
    fn method(&self) -> &str {
        &self.method
    }
    fn __repr__(&self) -> String {
        format!(
            "<baclns_codegen.System {} from {}: states {:?}, input {}>",
            self.name,
            self.file.display(),
            self.states,
            self.input
        )
    }
}

fn pairs<'py>(py: Python<'py>, pairs: &[(String, f64)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in pairs {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// `np.ascontiguousarray(obj, dtype=np.float64)`.
fn as_f64_array<'py>(py: Python<'py>, obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let np = py.import("numpy")?;
    let kw = PyDict::new(py);
    kw.set_item("dtype", np.getattr("float64")?)?;
    np.call_method("ascontiguousarray", (obj,), Some(&kw))
}

/// An array argument, contiguous and of float64, read in place (no copy when the caller
/// passes such an array, as NumPy's own functions do).
struct Arr<'py> {
    array: PyReadonlyArrayDyn<'py, f64>,
}

impl<'py> Arr<'py> {
    fn new(py: Python<'py>, obj: &Bound<'py, PyAny>) -> PyResult<Arr<'py>> {
        let a = as_f64_array(py, obj)?;
        let array = a.downcast::<PyArrayDyn<f64>>()?.readonly();
        // Contiguous by construction; checked here so that `values` cannot fail.
        array.as_slice()?;
        Ok(Arr { array })
    }
    fn shape(&self) -> &[usize] {
        self.array.shape()
    }
    fn values(&self) -> &[f64] {
        self.array.as_slice().unwrap_or(&[])
    }
}

/// A derived and certified control law, with its lowered programs.
///
/// The string attributes use the system-file grammar (they parse back); they are the
/// fields of `baclns-codegen law --format json` (`to_dict()` is that whole object).
#[pyclass(module = "baclns_codegen", frozen)]
struct Law {
    derived: Derived,
    lowered: Lowered,
    source: String,
    json: Value,
    text: String,
    latex: String,
    control: Kernel,
    dynamics: Kernel,
    /// The update law of an adaptive law.
    adapt: Option<Kernel>,
}

impl Law {
    fn new(derived: Derived, lowered: Lowered, source: String) -> Law {
        let n = lowered.n();
        let parameters: Vec<f64> = lowered.parameters.iter().map(|p| p.value).collect();
        let gains: Vec<f64> = lowered.gains.iter().map(|g| g.value).collect();
        let adaptation_gains: Vec<f64> = lowered
            .adaptation
            .iter()
            .flat_map(|a| a.gains.iter().map(|g| g.value))
            .collect();
        let constants = Constants {
            parameters: &parameters,
            gains: &gains,
            adaptation_gains: &adaptation_gains,
        };
        let kernel = |program, slots, limits| Kernel::new(program, slots, n, &constants, limits);
        let control = kernel(
            &lowered.control,
            &lowered.control_slots,
            lowered.input_limits,
        );
        let dynamics = kernel(&lowered.dynamics, &lowered.dynamics_slots, None);
        let adapt = lowered
            .adaptation
            .as_ref()
            .map(|a| kernel(&a.adapt, &a.adapt_slots, None));
        Law {
            json: report::law_json(&derived.sys, &derived.law),
            text: report::law_text(&derived.sys, &derived.law),
            latex: report::law_latex(&derived.sys, &derived.law),
            derived,
            lowered,
            source,
            control,
            dynamics,
            adapt,
        }
    }

    /// The number of reference components `control` takes: y_r and its first n
    /// derivatives with an external reference, none otherwise.
    fn n_ref(&self) -> usize {
        if self.lowered.external_reference {
            self.lowered.n() + 1
        } else {
            0
        }
    }

    /// The number of estimates `control` takes: one per unknown of an adaptive law.
    fn n_estimates(&self) -> usize {
        self.lowered
            .adaptation
            .as_ref()
            .map_or(0, |a| a.estimates.len())
    }

    /// The per-row arguments of `control` and `adapt` (`m` rows), checked against the law.
    fn row_args<'py>(
        &self,
        py: Python<'py>,
        m: usize,
        t: Option<&Bound<'py, PyAny>>,
        yr: Option<&Bound<'py, PyAny>>,
        theta_hat: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Column<'py>, Option<VectorArg<'py>>, Option<VectorArg<'py>>)> {
        let t = column(py, t, m, "t")?;
        let n = self.lowered.n();
        let yr = vector_arg(
            py,
            yr,
            m,
            self.n_ref(),
            "yr",
            &format!("the law has an external reference: pass y_r and its first {n} derivatives"),
            "the law's reference is not external (it is given in the system file)",
        )?;
        let theta_hat = vector_arg(
            py,
            theta_hat,
            m,
            self.n_estimates(),
            "theta_hat",
            &format!(
                "the law is adaptive: pass the estimates of {}",
                self.lowered
                    .adaptation
                    .as_ref()
                    .map(|a| a.estimates.join(", "))
                    .unwrap_or_default()
            ),
            &format!(
                "the law is not adaptive (method \"{}\"): it takes no estimates",
                self.derived.law.method.name()
            ),
        )?;
        Ok((t, yr, theta_hat))
    }

    /// Evaluates `kernel` at the rows of `x` with the checked arguments. With one output
    /// (the control law): a float for a single state, an array (m,) for m rows; with k
    /// outputs: an array (k,) or (m, k).
    #[allow(clippy::too_many_arguments)]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        kernel: &Kernel,
        x: &Arr<'py>,
        single: bool,
        t: &Column<'py>,
        u: Option<&Column<'py>>,
        yr: &Option<VectorArg<'py>>,
        theta_hat: &Option<VectorArg<'py>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let m = x.shape().first().copied().unwrap_or(1);
        let m = if single { 1 } else { m };
        let args = RowArgs {
            t: t.col(),
            u: u.map_or(Col::Scalar(0.0), Column::col),
            yr: yr.as_ref().map(VectorArg::refs),
            theta_hat: theta_hat.as_ref().map(VectorArg::refs),
        };
        let k = kernel.n_outputs();
        let xs = x.values();
        if single && k == 1 {
            let mut out = [0.0];
            kernel.eval_rows(xs, &args, &mut out);
            return Ok(out[0].into_pyobject(py)?.into_any());
        }
        let out = match (single, k) {
            (true, _) => PyArray1::<f64>::zeros(py, k, false).into_any(),
            (false, 1) => PyArray1::<f64>::zeros(py, m, false).into_any(),
            (false, _) => PyArray2::<f64>::zeros(py, [m, k], false).into_any(),
        };
        {
            let out = out.downcast::<PyArrayDyn<f64>>()?;
            let mut w = out.readwrite();
            let o = w.as_slice_mut()?;
            py.allow_threads(|| kernel.eval_rows(xs, &args, o));
        }
        Ok(out)
    }

    fn field<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.json.get(key).unwrap_or(&Value::Null))
    }

    fn file(&self) -> &Path {
        &self.derived.sys.file
    }

    /// Code generation options from the Python arguments.
    fn options(
        &self,
        target: &str,
        float: &str,
        no_std: bool,
        lowering: Option<&str>,
        single_file: bool,
        templates: Option<PathBuf>,
    ) -> PyResult<(Target, Options)> {
        let target = parse_name("target", target, &Target::ALL, Target::name)?;
        let float = match float {
            "f64" => Float::F64,
            "f32" => Float::F32,
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown float '{other}', expected f32 or f64"
                )))
            }
        };
        Ok((
            target,
            Options {
                float,
                no_std,
                templates_dir: templates,
                single_file,
                construction: parse_lowering(lowering)?,
            },
        ))
    }

    fn files(&self, target: Target, options: &Options) -> PyResult<Vec<codegen::GeneratedFile>> {
        let file = self.file();
        let relowered;
        let lowered = if options.construction == Construction::default() {
            &self.lowered
        } else {
            relowered = self
                .derived
                .lower(options.construction)
                .map_err(|e| py_err(in_file(e, file), Some(&self.source)))?;
            &relowered
        };
        if options.float == Float::F32 {
            check_f32(lowered, file).map_err(|e| py_err(e, Some(&self.source)))?;
        }
        codegen::generate(lowered, &self.derived.header(), target, options).map_err(|e| {
            let e = Error::from(e);
            let e = match e {
                Error::Unsupported {
                    location: None,
                    target,
                    capability,
                    hint,
                } => Error::Unsupported {
                    location: Some(baclns_codegen::Location::file(file)),
                    target,
                    capability,
                    hint,
                },
                other => in_file(other, file),
            };
            py_err(e, Some(&self.source))
        })
    }
}

#[pymethods]
impl Law {
    /// The law, `u = ...` (None when it is too large to print; see `to_dict()['law_omitted']`).
    #[getter]
    fn law<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "law")
    }
    /// The system's `name`.
    #[getter]
    fn name<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "name")
    }
    /// The design method of this law ("backstepping", "baclns" or "adaptive").
    #[getter]
    fn method<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "method")
    }
    /// The state names, in the order of the columns of `x`.
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "states")
    }
    /// The input's name.
    #[getter]
    fn input<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "input")
    }
    /// The strict-feedback chain, from the output state to the one the input drives.
    #[getter]
    fn chain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "chain")
    }
    /// The error coordinates z_1..z_n, as `"z1 = ..."` strings.
    #[getter]
    fn errors<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "errors")
    }
    /// The virtual controls alpha_1..alpha_{n-1}.
    #[getter]
    fn virtual_controls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "virtual_controls")
    }
    /// The Lyapunov function V.
    #[getter]
    fn lyapunov<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "lyapunov")
    }
    /// Its derivative dV/dt along the closed loop.
    #[getter]
    fn lyapunov_derivative<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "lyapunov_derivative")
    }
    /// The certificate: `statement`, `holds`, `exact`, `exact_method` (how it was decided:
    /// "expansion", "modular" or None), `points`, `max_residual`.
    #[getter]
    fn certificate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "certificate")
    }
    /// The design's warnings (a coefficient that can vanish, an unstable linearization, ...).
    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "warnings")
    }
    /// The reference y_r(t) the law tracks (`"0"` for regulation, `"external"` for an
    /// external reference).
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "reference")
    }
    /// The unknown parameters of an adaptive law, or None.
    #[getter]
    fn unknown<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "unknown")
    }
    /// The names of the estimates of an adaptive law (`a_hat`, ...: the order of
    /// `theta_hat`), or None.
    #[getter]
    fn estimates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "estimates")
    }
    /// The adaptation gains of an adaptive law (`gamma_a` -> value), or None.
    #[getter]
    fn adaptation_gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "adaptation_gains")
    }
    /// The update law of an adaptive law (estimate -> its time derivative), or None.
    #[getter]
    fn update_law<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "update_law")
    }
    /// The nominal parameters.
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "parameters")
    }
    /// The nominal gains k1..kn.
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.field(py, "gains")
    }
    /// The law as LaTeX (`law --format latex`: an `align*` environment).
    #[getter]
    fn latex(&self) -> &str {
        &self.latex
    }
    /// The law as `law --format text` prints it.
    #[getter]
    fn text(&self) -> &str {
        &self.text
    }
    /// The `law --format json` object as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.json)
    }
    /// The number of states.
    #[getter]
    fn n(&self) -> usize {
        self.lowered.n()
    }
    /// Whether the law reads an external reference `yr` (`reference = "external"`).
    #[getter]
    fn external_reference(&self) -> bool {
        self.lowered.external_reference
    }
    /// The actuator range `(lo, hi)` that `control` clamps to, or None.
    #[getter]
    fn input_limits(&self) -> Option<(f64, f64)> {
        self.lowered.input_limits
    }
    /// Which construction of the law is evaluated and generated ("symbolic" or "taylor"),
    /// and why.
    #[getter]
    fn lowering(&self) -> String {
        self.lowered.selection.reason()
    }

    /// The control law u(t, x) at the states `x`: shape (n,) gives a float, shape (m, n)
    /// an array of m values.
    ///
    /// `t` is a float or an array of m times (ignored unless the law depends on time).
    /// `yr` (external reference only) holds y_r and its first n derivatives: shape (n+1,)
    /// for every row, or (m, n+1). `theta_hat` (adaptive laws only, and required there)
    /// holds the estimates, in the order of `estimates`: shape (P,) or (m, P). With
    /// `input_limits` the value is clamped, as in the generated code. The rows are
    /// evaluated in native code with the GIL released.
    #[pyo3(signature = (x, t=None, yr=None, theta_hat=None), text_signature = "($self, x, t=0.0, yr=None, theta_hat=None)")]
    fn control<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        t: Option<&Bound<'py, PyAny>>,
        yr: Option<&Bound<'py, PyAny>>,
        theta_hat: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let x = Arr::new(py, x)?;
        let (m, single) = rows(&x, self.lowered.n(), "x")?;
        let (t, yr, theta_hat) = self.row_args(py, m, t, yr, theta_hat)?;
        self.eval(py, &self.control, &x, single, &t, None, &yr, &theta_hat)
    }

    /// The update law of an adaptive law, d(theta_hat)/dt at the states `x` and estimates
    /// `theta_hat`: shape (n,) gives an array (P,), shape (m, n) an array (m, P).
    ///
    /// The arguments are those of `control` (`theta_hat` required). This is the `adapt`
    /// function of the generated code; a controller integrates it at the control rate.
    /// Raises `ValueError` for a law that is not adaptive.
    #[pyo3(signature = (x, theta_hat, t=None, yr=None), text_signature = "($self, x, theta_hat, t=0.0, yr=None)")]
    fn adapt<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        theta_hat: &Bound<'py, PyAny>,
        t: Option<&Bound<'py, PyAny>>,
        yr: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let Some(kernel) = &self.adapt else {
            return Err(PyValueError::new_err(format!(
                "adapt: the law is not adaptive (method \"{}\"): it has no update law",
                self.derived.law.method.name()
            )));
        };
        let x = Arr::new(py, x)?;
        let (m, single) = rows(&x, self.lowered.n(), "x")?;
        let (t, yr, theta_hat) = self.row_args(py, m, t, yr, Some(theta_hat))?;
        self.eval(py, kernel, &x, single, &t, None, &yr, &theta_hat)
    }

    /// The plant model dx/dt = f(t, x, u) with the nominal parameters: shape (n,) gives an
    /// array (n,), shape (m, n) an array (m, n).
    ///
    /// `u` and `t` are floats or arrays of m values. Evaluated in native code with the GIL
    /// released.
    #[pyo3(signature = (x, u, t=None), text_signature = "($self, x, u, t=0.0)")]
    fn dynamics<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        u: &Bound<'py, PyAny>,
        t: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let x = Arr::new(py, x)?;
        let (m, single) = rows(&x, self.lowered.n(), "x")?;
        let t = column(py, t, m, "t")?;
        let u = column(py, Some(u), m, "u")?;
        self.eval(py, &self.dynamics, &x, single, &t, Some(&u), &None, &None)
    }

    /// The generated source files of `target` ("c", "rust", "python", "matlab", "ros2"), as
    /// a dict from file name (relative to the output folder) to contents: the files
    /// `baclns-codegen --target TARGET -o DIR` writes (with `single_file=True`, the one
    /// file it prints without `-o`).
    ///
    /// `float` is "f64" or "f32" (C and Rust), `no_std` calls libm (Rust), `lowering` is
    /// "auto", "symbolic" or "taylor", `templates` a folder of template overrides.
    #[pyo3(signature = (target, float="f64", no_std=false, lowering=None, single_file=false, templates=None))]
    #[allow(clippy::too_many_arguments)] // the keyword arguments of the Python method
    fn generate<'py>(
        &self,
        py: Python<'py>,
        target: &str,
        float: &str,
        no_std: bool,
        lowering: Option<&str>,
        single_file: bool,
        templates: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (target, options) =
            self.options(target, float, no_std, lowering, single_file, templates)?;
        let files = self.files(target, &options)?;
        let d = PyDict::new(py);
        for f in files {
            d.set_item(f.path.display().to_string(), f.contents)?;
        }
        Ok(d)
    }

    /// Writes the files of `generate(target, ...)` into `out_dir` (created when missing),
    /// replacing only those whose content changed; returns the paths of all of them.
    #[pyo3(signature = (target, out_dir, float="f64", no_std=false, lowering=None, templates=None))]
    fn write(
        &self,
        target: &str,
        out_dir: PathBuf,
        float: &str,
        no_std: bool,
        lowering: Option<&str>,
        templates: Option<PathBuf>,
    ) -> PyResult<Vec<String>> {
        let (target, options) = self.options(target, float, no_std, lowering, false, templates)?;
        let files = self.files(target, &options)?;
        baclns_codegen::write_files(&out_dir, &files).map_err(|e| py_err(e, None))?;
        Ok(files
            .iter()
            .map(|f| out_dir.join(&f.path).display().to_string())
            .collect())
    }

    /// The law's expressions as SymPy objects (needs SymPy): a dict with `law` (an
    /// `Eq(u, ...)`), `errors`, `virtual_controls`, `lyapunov` and `lyapunov_derivative`,
    /// and for an adaptive law `update_law` (estimate name -> expression).
    fn to_sympy<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let helper = py.import("baclns_codegen._sympy")?;
        helper.call_method1("to_sympy", (slf,))
    }

    fn __repr__(&self) -> String {
        format!(
            "<baclns_codegen.Law {} ({}): {}>",
            self.derived.sys.name,
            self.derived.law.method.name(),
            self.derived
                .law_text()
                .as_deref()
                .unwrap_or("(too large to print)")
        )
    }

    fn _repr_markdown_(&self) -> String {
        format!("$$\n{}$$", self.latex)
    }
}

/// An argument given once or per row (`t`, `u`).
enum Column<'py> {
    Scalar(f64),
    Rows(Arr<'py>),
}

impl Column<'_> {
    fn col(&self) -> Col<'_> {
        match self {
            Column::Scalar(v) => Col::Scalar(*v),
            Column::Rows(a) => Col::Rows(a.values()),
        }
    }
}

fn column<'py>(
    py: Python<'py>,
    v: Option<&Bound<'py, PyAny>>,
    m: usize,
    what: &str,
) -> PyResult<Column<'py>> {
    let Some(v) = v.filter(|v| !v.is_none()) else {
        return Ok(Column::Scalar(0.0));
    };
    // A number (also a NumPy scalar or a 0-d array); arrays and lists of values otherwise.
    let is_array = v.downcast::<PyUntypedArray>().is_ok_and(|a| a.ndim() > 0);
    if !is_array {
        if let Ok(value) = v.extract::<f64>() {
            return Ok(Column::Scalar(value));
        }
    }
    let a = Arr::new(py, v)?;
    match a.shape() {
        [k] if *k == m => Ok(Column::Rows(a)),
        s => Err(PyValueError::new_err(format!(
            "{what}: expected a number or an array of shape ({m},), got shape {s:?}"
        ))),
    }
}

/// A vector argument (`yr`, `theta_hat`): the array and whether it has one row per state.
struct VectorArg<'py> {
    array: Arr<'py>,
    width: usize,
    per_row: bool,
}

impl VectorArg<'_> {
    fn refs(&self) -> Refs<'_> {
        Refs {
            values: self.array.values(),
            width: self.width,
            per_row: self.per_row,
        }
    }
}

/// The vector argument `name` of `width` components for `m` rows: required when
/// `width > 0` (`need` says why), refused otherwise (`refuse` says why).
fn vector_arg<'py>(
    py: Python<'py>,
    v: Option<&Bound<'py, PyAny>>,
    m: usize,
    width: usize,
    name: &str,
    need: &str,
    refuse: &str,
) -> PyResult<Option<VectorArg<'py>>> {
    let v = v.filter(|v| !v.is_none());
    match (v, width) {
        (None, 0) => Ok(None),
        (None, w) => Err(PyValueError::new_err(format!(
            "{name}: {need} ({w} values, or an ({m}, {w}) array)"
        ))),
        (Some(_), 0) => Err(PyValueError::new_err(format!("{name}: {refuse}"))),
        (Some(v), w) => {
            let array = Arr::new(py, v)?;
            let per_row = match array.shape() {
                [k] if *k == w => false,
                [r, k] if *r == m && *k == w => true,
                s => {
                    return Err(PyValueError::new_err(format!(
                        "{name}: expected shape ({w},) or ({m}, {w}), got {s:?}"
                    )))
                }
            };
            Ok(Some(VectorArg {
                array,
                width: w,
                per_row,
            }))
        }
    }
}

/// The number of rows of a state argument, and whether it was a single state.
fn rows(x: &Arr<'_>, n: usize, what: &str) -> PyResult<(usize, bool)> {
    match x.shape() {
        [k] if *k == n => Ok((1, true)),
        [m, k] if *k == n => Ok((*m, false)),
        s => Err(PyValueError::new_err(format!(
            "{what}: expected shape ({n},) or (m, {n}) for the {n} states, got {s:?}"
        ))),
    }
}

/// A simulated run: the samples as NumPy arrays, the metrics and the files the command
/// line writes.
#[pyclass(module = "baclns_codegen", frozen)]
struct Simulation {
    traj: Trajectory,
    info: RunInfo,
    metrics: Metrics,
    table: String,
    notes: Vec<String>,
    /// The number of estimates (the last states of `traj`), 0 unless the law is adaptive.
    n_estimates: usize,
}

impl Simulation {
    fn new(
        traj: Trajectory,
        plant: &LawLoop,
        info: RunInfo,
        linearization: Option<&str>,
    ) -> Simulation {
        let mut metrics = Metrics::compute(&traj);
        metrics.saturation = plant.saturation(&traj);
        let table = metrics_table(&traj, &metrics, &info, linearization);
        Simulation {
            traj,
            info,
            metrics,
            table,
            notes: Vec::new(),
            n_estimates: 0,
        }
    }

    fn columns<'py>(
        &self,
        py: Python<'py>,
        values: &[f64],
        from: usize,
        to: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.traj.n;
        let rows: Vec<f64> = values
            .chunks_exact(n.max(1))
            .flat_map(|row| &row[from..to])
            .copied()
            .collect();
        PyArray1::from_vec(py, rows).reshape([self.traj.len(), to - from])
    }
}

#[pymethods]
impl Simulation {
    /// The sample times, shape (m,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.traj.t)
    }
    /// The states, shape (m, n); for an adaptive law (m, n + P), the P estimates after the
    /// plant's states, as in the CSV (`states` names the columns).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_slice(py, &self.traj.x).reshape([self.traj.len(), self.traj.n])
    }
    /// The estimates of an adaptive law, shape (m, P) (the last columns of `x`), or None.
    #[getter]
    fn theta_hat<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        if self.n_estimates == 0 {
            return Ok(None);
        }
        let n = self.traj.n;
        self.columns(py, &self.traj.x, n - self.n_estimates, n)
            .map(Some)
    }
    /// The control applied at each sample, shape (m,) (0 in open loop).
    #[getter]
    fn u<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.traj.u)
    }
    /// The error coordinates z_1..z_n, shape (m, n); for an adaptive law also the P
    /// estimation errors (theta_j - theta_hat_j)/sqrt(gamma_j), so that V = 1/2 |z|^2.
    #[getter]
    fn z<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_slice(py, &self.traj.z).reshape([self.traj.len(), self.traj.n])
    }
    /// The Lyapunov function V = 1/2 sum z_i^2, shape (m,).
    #[allow(non_snake_case)]
    #[getter]
    fn V<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.traj.v)
    }
    /// The reference y_r(t), shape (m,).
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.traj.reference)
    }
    /// The state names (the columns of `x`).
    #[getter]
    fn states(&self) -> Vec<String> {
        self.info.states.clone()
    }
    /// The system's name.
    #[getter]
    fn name(&self) -> &str {
        &self.info.system
    }
    /// The input's name.
    #[getter]
    fn input(&self) -> &str {
        &self.info.input
    }
    /// The law simulated, `u = ...`.
    #[getter]
    fn law(&self) -> &str {
        &self.info.law
    }
    /// The metrics of the run as a dict, the `metrics` of `simulate --format json`: per
    /// state and for z1 the final value, peak, IAE, ISE, ITAE, settling time and
    /// overshoot; the control effort; whether V is non-increasing; the saturation with
    /// input limits.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        // The command's own JSON, so that the two cannot differ, read by Python's `json`
        // (serde_json's default parser may round a number differently).
        let json = to_json(&self.traj, &self.metrics, &self.info)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let run = py.import("json")?.call_method1("loads", (json,))?;
        run.get_item("metrics")
    }
    /// The metrics table the command line prints.
    #[getter]
    fn table(&self) -> &str {
        &self.table
    }
    /// What the run assumed that the system file does not say (an external reference
    /// simulated as zero, ...).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.notes.clone()
    }
    /// The run as CSV, the `NAME.csv` of `baclns-codegen simulate`.
    fn csv(&self) -> PyResult<String> {
        to_csv(&self.traj, &self.info.states).map_err(|e| PyValueError::new_err(e.to_string()))
    }
    /// Writes `csv()` to `path`.
    fn to_csv(&self, path: PathBuf) -> PyResult<()> {
        let text = self.csv()?;
        std::fs::write(&path, text).map_err(|e| {
            PyOSError::new_err(format!("{}: cannot write the file: {e}", path.display()))
        })
    }
    /// Plots the states, the control, the errors and V with matplotlib (needs matplotlib);
    /// returns the figure.
    fn plot<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let helper = py.import("baclns_codegen._plot")?;
        helper.call_method1("plot", (slf,))
    }
    fn __len__(&self) -> usize {
        self.traj.len()
    }
    fn __repr__(&self) -> String {
        format!(
            "<baclns_codegen.Simulation {}: {} samples, t = 0..{}>",
            self.info.system,
            self.traj.len(),
            self.traj.t.last().copied().unwrap_or(0.0)
        )
    }
}

/// Reads and validates the system file at `path`.
///
/// Raises `SystemFileError` (a `ValueError`) for a file that breaks a rule of the format,
/// `FileNotFoundError`/`OSError` for one that cannot be read.
#[pyfunction]
fn load(path: PathBuf) -> PyResult<System> {
    let bytes = std::fs::read(&path).map_err(|source| {
        py_err(
            Error::Read {
                file: path.clone(),
                source,
            },
            None,
        )
    })?;
    match String::from_utf8(bytes) {
        Ok(text) => System::parse(text, path),
        // The library's own message (line and column of the bad byte).
        Err(_) => Err(py_err(
            Sys::from_file(&path)
                .err()
                .unwrap_or_else(|| Error::Internal("a file that is not UTF-8 was accepted".into())),
            None,
        )),
    }
}

/// Validates the system file text `text`; `file` names it in messages (default `<string>`).
#[pyfunction]
#[pyo3(signature = (text, file=None))]
fn loads(text: String, file: Option<PathBuf>) -> PyResult<System> {
    System::parse(text, file.unwrap_or_else(|| PathBuf::from("<string>")))
}

/// Runs the closed loop; the keyword arguments override the file's `[simulation]` table.
///
/// `system` is a `System`, a `Law` or the path of a system file. `initial_state` holds the
/// n plant states; for an adaptive law the estimates start at `initial_estimate`
/// (default: the file's `[simulation] initial_estimate`). `plant_parameters` maps
/// parameter names to the plant's true values, as `[simulation.parameters]` does.
/// Raises `SimulationError` when the run cannot be completed.
#[pyfunction]
#[pyo3(signature = (system, *, method=None, lowering=None, open_loop=false, t_final=None, dt=None, integrator=None, rtol=None, atol=None, initial_state=None, initial_estimate=None, sample_period=None, output_every=None, plant_parameters=None))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
fn simulate(
    py: Python<'_>,
    system: &Bound<'_, PyAny>,
    method: Option<&str>,
    lowering: Option<&str>,
    open_loop: bool,
    t_final: Option<f64>,
    dt: Option<f64>,
    integrator: Option<&str>,
    rtol: Option<f64>,
    atol: Option<f64>,
    initial_state: Option<Vec<f64>>,
    initial_estimate: Option<Vec<f64>>,
    sample_period: Option<f64>,
    output_every: Option<usize>,
    plant_parameters: Option<std::collections::BTreeMap<String, f64>>,
) -> PyResult<Simulation> {
    let construction = parse_lowering(lowering)?;
    let method = parse_method(method)?;
    let ov = Overrides {
        open_loop,
        t_final,
        dt,
        integrator: integrator
            .map(|v| parse_name("integrator", v, &Integrator::ALL, Integrator::name))
            .transpose()?,
        rtol,
        atol,
        initial_state,
        initial_estimate,
        sample_period,
        output_every,
        plant_parameters,
    };
    if let Ok(law) = system.downcast::<Law>() {
        if method.is_some() {
            return Err(PyValueError::new_err(
                "method: a Law is already derived; pass its System to simulate with another method",
            ));
        }
        let law = law.get();
        let relowered;
        let lowered = if construction == Construction::default() {
            &law.lowered
        } else {
            relowered = law
                .derived
                .lower(construction)
                .map_err(|e| py_err(in_file(e, law.file()), Some(&law.source)))?;
            &relowered
        };
        run_simulation(py, &law.derived, lowered, ov)
    } else {
        let system = if let Ok(s) = system.downcast::<System>() {
            s.clone()
        } else if let Ok(path) = system.extract::<PathBuf>() {
            Bound::new(py, load(path)?)?
        } else {
            return Err(PyTypeError::new_err(
                "system: expected a System, a Law or the path of a system file",
            ));
        };
        let (derived, lowered) = system.get().derived(py, method, construction)?;
        run_simulation(py, &derived, &lowered, ov)
    }
}

/// Writes a dataset of certified system–law rows drawn from a family file, as the
/// `dataset` command does: `output/part-IIIII-of-KKKKK.parquet` and, once every part is
/// in the folder, `output/manifest.json` (docs/dataset.md).
///
/// Row `i` is a function of (family, seed, i) only, so any shard gives the same rows in
/// any process. `shard=(I, K)` writes only shard I of K (the ids floor(I·N/K) ..
/// floor((I+1)·N/K)); `shards=K` writes all K. Rows are derived on every core with the
/// GIL released. A bad family file raises `SystemFileError` (with `file`, `key`, `line`,
/// `column`); a bad count, seed or shard `ValueError`; a folder that cannot be written
/// `OSError`.
#[pyfunction]
#[pyo3(signature = (family, count, seed, output, *, shard=None, shards=None, timings=false))]
#[allow(clippy::too_many_arguments)] // the keyword arguments of the Python function
fn dataset(
    py: Python<'_>,
    family: PathBuf,
    count: u64,
    seed: u64,
    output: PathBuf,
    shard: Option<(u32, u32)>,
    shards: Option<u32>,
    timings: bool,
) -> PyResult<DatasetReport> {
    let source = std::fs::read_to_string(&family).ok();
    let fam = Family::from_file(&family).map_err(|e| py_err(e, source.as_deref()))?;
    let k = match (shard, shards) {
        (Some(_), Some(_)) => return Err(PyValueError::new_err(
            "shard and shards: give one of them (shard=(I, K) writes shard I of K, shards=K all K)",
        )),
        (Some((_, k)), None) => k,
        (None, Some(k)) => k,
        (None, None) => 1,
    };
    let mut set = Dataset::new(fam, count, seed).map_err(|e| py_err(e, None))?;
    set.shards(k).map_err(|e| py_err(e, None))?.timings(timings);
    let only = shard.map(|(i, _)| i);
    let report = py
        .allow_threads(|| set.write(&output, only, None))
        .map_err(|e| py_err(e, None))?;
    Ok(DatasetReport::new(report))
}

/// What `dataset` wrote. `str(report)` is what the `dataset` command prints.
#[pyclass(module = "baclns_codegen", frozen)]
struct DatasetReport {
    /// One dict per part written: `file`, `ids` (start, end), `rows`, `rejected` (kind →
    /// count) and `examples` (the first rejected row of each kind: `id`, `kind`, `message`).
    parts: Vec<PartInfo>,
    /// `output/manifest.json`, or None while parts of other shards are missing.
    #[pyo3(get)]
    manifest: Option<String>,
    /// The shards whose parts are not in the folder yet.
    #[pyo3(get)]
    missing: Vec<u32>,
    summary: String,
}

/// One part of a `DatasetReport`.
struct PartInfo {
    file: String,
    ids: (u64, u64),
    rows: u64,
    rejected: Vec<(&'static str, u64)>,
    examples: Vec<(u64, &'static str, String)>,
}

impl DatasetReport {
    fn new(report: baclns_codegen::DatasetReport) -> DatasetReport {
        let parts = report
            .parts
            .iter()
            .map(|p| PartInfo {
                file: p.file.display().to_string(),
                ids: (p.ids.start, p.ids.end),
                rows: p.rows,
                rejected: Rejection::ALL
                    .iter()
                    .zip(p.rejected)
                    .map(|(k, c)| (k.name(), c))
                    .collect(),
                examples: p
                    .examples
                    .iter()
                    .map(|r| (r.id, r.kind.name(), r.message.clone()))
                    .collect(),
            })
            .collect();
        DatasetReport {
            parts,
            summary: report.summary(),
            manifest: report.manifest.map(|m| m.display().to_string()),
            missing: report.missing,
        }
    }
}

#[pymethods]
impl DatasetReport {
    /// The parts written, one dict each (see the class).
    #[getter]
    fn parts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for p in &self.parts {
            let d = PyDict::new(py);
            d.set_item("file", &p.file)?;
            d.set_item("ids", p.ids)?;
            d.set_item("rows", p.rows)?;
            let rejected = PyDict::new(py);
            for (k, c) in &p.rejected {
                rejected.set_item(k, c)?;
            }
            d.set_item("rejected", rejected)?;
            let examples = PyList::empty(py);
            for (id, kind, message) in &p.examples {
                let e = PyDict::new(py);
                e.set_item("id", id)?;
                e.set_item("kind", kind)?;
                e.set_item("message", message)?;
                examples.append(e)?;
            }
            d.set_item("examples", examples)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// The rows written by this call, over its parts.
    #[getter]
    fn rows(&self) -> u64 {
        self.parts.iter().map(|p| p.rows).sum()
    }

    /// The rows rejected by this call, per kind (`refused`, `uncertified`, `too_large`,
    /// `simulation`), over its parts.
    #[getter]
    fn rejected(&self) -> std::collections::BTreeMap<&'static str, u64> {
        let mut out = std::collections::BTreeMap::new();
        for k in Rejection::ALL {
            out.insert(k.name(), 0);
        }
        for p in &self.parts {
            for (k, c) in &p.rejected {
                *out.entry(k).or_insert(0) += c;
            }
        }
        out
    }

    fn __str__(&self) -> &str {
        &self.summary
    }

    fn __repr__(&self) -> String {
        let rejected: u64 = self.rejected().values().sum();
        format!(
            "<DatasetReport: {} parts, {} rows, {rejected} rejected, manifest {}>",
            self.parts.len(),
            self.rows(),
            match &self.manifest {
                Some(m) => m.clone(),
                None => "not written yet".to_string(),
            }
        )
    }
}

/// The `[simulation]` settings `simulate` overrides.
struct Overrides {
    open_loop: bool,
    t_final: Option<f64>,
    dt: Option<f64>,
    integrator: Option<Integrator>,
    rtol: Option<f64>,
    atol: Option<f64>,
    initial_state: Option<Vec<f64>>,
    initial_estimate: Option<Vec<f64>>,
    sample_period: Option<f64>,
    output_every: Option<usize>,
    plant_parameters: Option<std::collections::BTreeMap<String, f64>>,
}

/// The run of `lowered` with the file's settings and `ov`, as `baclns-codegen simulate`
/// makes it (the options, notes, names and metrics come from the same functions).
fn run_simulation(
    py: Python<'_>,
    derived: &Derived,
    lowered: &Lowered,
    ov: Overrides,
) -> PyResult<Simulation> {
    let Overrides {
        open_loop,
        t_final,
        dt,
        integrator,
        rtol,
        atol,
        initial_state,
        initial_estimate,
        sample_period,
        output_every,
        plant_parameters,
    } = ov;
    let sys = &derived.sys;
    let mut options: SimOptions = loop_options(sys, lowered);
    options.open_loop = open_loop;
    if let Some(v) = t_final {
        options.t_final = v;
    }
    if let Some(v) = dt {
        options.dt = v;
    }
    if let Some(v) = integrator {
        options.integrator = v;
    }
    if let Some(v) = rtol {
        options.rtol = v;
    }
    if let Some(v) = atol {
        options.atol = v;
    }
    if let Some(v) = sample_period {
        options.sample_period = Some(v);
    }
    if let Some(v) = output_every {
        options.output_every = v;
    }
    // The loop's initial state: the plant's, then (adaptive laws) the estimates'.
    let n = lowered.n();
    let p = lowered.adaptation.as_ref().map_or(0, |a| a.estimates.len());
    if let Some(v) = initial_state {
        if v.len() != n {
            return Err(PyValueError::new_err(format!(
                "initial_state: expected {n} values (one per state), got {}",
                v.len()
            )));
        }
        options.initial_state.splice(..n, v);
    }
    if let Some(v) = initial_estimate {
        if p == 0 {
            return Err(PyValueError::new_err(
                "initial_estimate: the law is not adaptive (it has no estimates)",
            ));
        }
        if v.len() != p {
            return Err(PyValueError::new_err(format!(
                "initial_estimate: expected {p} values (one per unknown), got {}",
                v.len()
            )));
        }
        options.initial_state.truncate(n);
        options.initial_state.extend(v);
    }
    let mut plant_values = sys.plant_param_values();
    if let Some(over) = plant_parameters {
        for (name, value) in over {
            let i = sys
                .parameters
                .iter()
                .position(|p| p.name == name)
                .ok_or_else(|| {
                    PyValueError::new_err(format!("plant_parameters: unknown parameter '{name}'"))
                })?;
            plant_values[i] = value;
        }
    }
    let linearization = linearization_line(&derived.law);
    let info = run_info(derived, lowered);
    let notes = run_notes(lowered, &options);
    let file = sys.file.clone();
    let hold = options.sample_period.unwrap_or(options.dt);
    let (result, plant) = py.allow_threads(|| {
        let plant = LawLoop::new(lowered, &plant_values).with_setpoint_hold(hold);
        let result = bsim::simulate_partial(&plant, &options);
        (result, plant)
    });
    match result {
        Ok(traj) => {
            let mut s = Simulation::new(traj, &plant, info, linearization.as_deref());
            s.notes = notes;
            s.n_estimates = p;
            Ok(s)
        }
        Err(stopped) => {
            let err = py_err(
                Error::Simulation {
                    file,
                    message: stopped.error.to_string(),
                },
                None,
            );
            let partial = stopped.partial.map(|traj| {
                let mut s = Simulation::new(*traj, &plant, info, linearization.as_deref());
                s.notes = notes;
                s.n_estimates = p;
                s
            });
            err.value(py)
                .setattr("partial", partial.map(|p| Py::new(py, p)).transpose()?)?;
            Err(err)
        }
    }
}

/// Runs the `baclns-codegen` command line with `argv` (argv[0] is the program name) and
/// returns its exit status.
#[pyfunction]
fn run_cli(py: Python<'_>, argv: Vec<std::ffi::OsString>) -> u8 {
    let code = py.allow_threads(|| baclns_codegen::cli::run(argv));
    // `ExitCode` has no accessor: find the status it was made from.
    (0..=u8::MAX)
        .find(|&c| code == std::process::ExitCode::from(c))
        .unwrap_or(1)
}

/// The native part of the `baclns_codegen` package (import `baclns_codegen` instead).
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<System>()?;
    m.add_class::<Law>()?;
    m.add_class::<Simulation>()?;
    m.add_class::<DatasetReport>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(loads, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(dataset, m)?)?;
    m.add_function(wrap_pyfunction!(run_cli, m)?)?;
    m.add("SystemFileError", py.get_type::<SystemFileError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("TARGETS", Target::ALL.map(Target::name).to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
