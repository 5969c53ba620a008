//! The library's entry points: [`Config`] for generating controllers from a build script
//! (or any program), the way `prost-build` generates protobuf code, and [`law`] and
//! [`check`] for rendering a derived law; with the steps every entry point shares (from a
//! system file to a derived law, and from a derived law to its lowered programs).

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use crate::codegen::{self, Float, GeneratedFile, Options, Target};
use crate::design::sampled::{self, Analysis};
use crate::design::{self, report, Law};
use crate::program::{self, Construction, LawSpec, Lowered};
use crate::system::{text, Method, Reference, System};
use crate::{write, Error, Location, Result};

/// How to turn system files into source code: the target, the float type, the design
/// method, where the files go and what to tell Cargo.
///
/// Setters take `&mut self` and return `&mut Self`, so a build script chains them:
///
/// ```no_run
/// # fn main() -> Result<(), baclns_codegen::Error> {
/// use baclns_codegen::{Config, Float, Target};
///
/// Config::new()
///     .target(Target::Rust)
///     .float(Float::F32)
///     .no_std(true)
///     .compile(&["controllers/pendulum.toml"])?;
/// # Ok(())
/// # }
/// ```
///
/// [`Config::generate`] returns the files in memory and touches nothing;
/// [`Config::compile`] writes them to [`Config::out_dir`] (by default Cargo's `OUT_DIR`),
/// leaving files whose content did not change alone, so their modification times stay put
/// and nothing that `include!`s them rebuilds.
#[derive(Clone, Debug)]
pub struct Config {
    target: Target,
    options: Options,
    method: Option<Method>,
    out_dir: Option<PathBuf>,
    emit_rerun_if_changed: bool,
}

impl Default for Config {
    fn default() -> Config {
        Config::new()
    }
}

impl Config {
    /// A configuration with the defaults: [`Target::Rust`], [`Float::F64`], `std` math,
    /// each file's own `[controller] method`, the embedded templates, output to `OUT_DIR`,
    /// and `cargo:rerun-if-changed` lines on.
    pub fn new() -> Config {
        Config {
            target: Target::Rust,
            options: Options::default(),
            method: None,
            out_dir: None,
            emit_rerun_if_changed: true,
        }
    }

    /// The language to emit (default [`Target::Rust`]).
    ///
    /// Every target works here; for C the files are `NAME.h` and `NAME.c`, for Rust
    /// `NAME.rs`, for ROS 2 the package folder `NAME_controller/`.
    pub fn target(&mut self, target: Target) -> &mut Self {
        self.target = target;
        self
    }

    /// The floating-point type of the generated code (default [`Float::F64`]; `F32` is
    /// available for the C and Rust targets only).
    pub fn float(&mut self, float: Float) -> &mut Self {
        self.options.float = float;
        self
    }

    /// Rust target: call `libm` instead of the `std` float methods, so the code compiles
    /// in a `#![no_std]` crate that depends on `libm` (default `false`).
    pub fn no_std(&mut self, no_std: bool) -> &mut Self {
        self.options.no_std = no_std;
        self
    }

    /// Which construction of each law to emit (default [`Construction::Auto`]: the
    /// symbolic or the Taylor-mode program, whichever takes fewer operations).
    pub fn construction(&mut self, construction: Construction) -> &mut Self {
        self.options.construction = construction;
        self
    }

    /// Emit one self-contained file per system instead of the target's file set (default
    /// `false`): for C a header of `static inline` functions, for MATLAB the three
    /// functions one after another; not available for ROS 2, whose package is a folder.
    pub fn single_file(&mut self, single_file: bool) -> &mut Self {
        self.options.single_file = single_file;
        self
    }

    /// Derive every law with `method` instead of each file's `[controller] method`.
    pub fn method(&mut self, method: Method) -> &mut Self {
        self.method = Some(method);
        self
    }

    /// The folder [`Config::compile`] writes to. Without it, `compile` uses the `OUT_DIR`
    /// environment variable that Cargo sets for build scripts, and fails when it is unset.
    pub fn out_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.out_dir = Some(dir.into());
        self
    }

    /// Whether [`Config::compile`] prints `cargo:rerun-if-changed=` for every system file
    /// and for the templates folder (default `true`).
    ///
    /// With these lines Cargo reruns the build script exactly when one of them changes (or
    /// the build script itself). Note that they *narrow* Cargo's default, which reruns the
    /// script when any file of the package changes: if your build script has other inputs,
    /// print `cargo:rerun-if-changed` lines for them too, or turn this off.
    pub fn emit_rerun_if_changed(&mut self, emit: bool) -> &mut Self {
        self.emit_rerun_if_changed = emit;
        self
    }

    /// A folder whose `<target>/<template>` files replace the embedded templates of the
    /// same name (`rust/NAME.rs.tera`, …); the templates it lacks stay embedded.
    pub fn templates_dir(&mut self, dir: impl Into<PathBuf>) -> &mut Self {
        self.options.templates_dir = Some(dir.into());
        self
    }

    /// Reads, validates and derives every system file in `paths`, and returns the
    /// generated files, without touching the disk.
    ///
    /// The files come in the order of `paths`, each system's files in path order; every
    /// [`GeneratedFile::path`] is relative to the output folder. The same input always
    /// gives byte-identical output.
    ///
    /// # Errors
    /// The first problem, as the command line would report it: [`Error::Read`] for a file
    /// that cannot be read, [`Error::Invalid`] (file, TOML key and, for expressions,
    /// column) for a file that breaks a rule of the spec or has no backstepping law, or
    /// when two systems would generate the same file (give them distinct `name`s),
    /// [`Error::Unsupported`] for an option the target does not offer (`F32` for Python).
    ///
    /// # Examples
    ///
    /// ```
    /// # fn main() -> Result<(), Box<dyn std::error::Error>> {
    /// use baclns_codegen::{Config, Target};
    ///
    /// let dir = std::env::temp_dir().join(format!("baclns-doc-generate-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir)?;
    /// let file = dir.join("integrator.toml");
    /// std::fs::write(
    ///     &file,
    ///     r#"
    /// name = "integrator"
    /// states = ["x"]
    /// input = "u"
    ///
    /// [dynamics]
    /// x = "u"
    ///
    /// [controller]
    /// gains = [2.0]
    /// "#,
    /// )?;
    ///
    /// let files = Config::new().target(Target::C).generate(&[&file])?;
    /// let names: Vec<_> = files.iter().map(|f| f.path.display().to_string()).collect();
    /// assert_eq!(names, ["integrator.c", "integrator.h"]);
    /// assert!(files[1].contents.contains("integrator_control"));
    /// # std::fs::remove_dir_all(&dir)?;
    /// # Ok(())
    /// # }
    /// ```
    pub fn generate(&self, paths: &[impl AsRef<Path>]) -> Result<Vec<GeneratedFile>> {
        Ok(self.generate_with_warnings(paths)?.0)
    }

    /// [`Config::generate`], then writes the files to [`Config::out_dir`] (or `OUT_DIR`),
    /// replacing only those whose content changed.
    ///
    /// In a build script it also prints `cargo:rerun-if-changed=` for each system file
    /// and for the templates folder (unless [`Config::emit_rerun_if_changed`] is off), and
    /// `cargo:warning=` for the design warnings (a coefficient that can vanish, …). Those
    /// lines are printed even when generation fails, so Cargo reruns the script once the
    /// file is fixed.
    ///
    /// # Errors
    /// As for [`Config::generate`]; [`Error::Config`] when no output folder is set and
    /// `OUT_DIR` is unset; [`Error::Write`] when a file cannot be written.
    ///
    /// # Examples
    ///
    /// ```
    /// # fn main() -> Result<(), Box<dyn std::error::Error>> {
    /// use baclns_codegen::Config;
    ///
    /// let dir = std::env::temp_dir().join(format!("baclns-doc-compile-{}", std::process::id()));
    /// std::fs::create_dir_all(&dir)?;
    /// let file = dir.join("cart.toml");
    /// std::fs::write(
    ///     &file,
    ///     r#"
    /// name = "cart"
    /// states = ["p", "v"]
    /// input = "f"
    ///
    /// [parameters]
    /// m = 2.0
    ///
    /// [dynamics]
    /// p = "v"
    /// v = "f / m"
    ///
    /// [controller]
    /// gains = [1.0, 2.0]
    /// "#,
    /// )?;
    ///
    /// let out = dir.join("out");
    /// Config::new()
    ///     .out_dir(&out)
    ///     .emit_rerun_if_changed(false)
    ///     .compile(&[&file])?;
    /// let code = std::fs::read_to_string(out.join("cart.rs"))?;
    /// assert!(code.contains("pub mod cart"));
    /// assert!(code.contains("pub fn control(x: &[f64; N], p: &Params) -> f64"));
    /// # std::fs::remove_dir_all(&dir)?;
    /// # Ok(())
    /// # }
    /// ```
    pub fn compile(&self, paths: &[impl AsRef<Path>]) -> Result<()> {
        if self.emit_rerun_if_changed {
            for p in paths {
                println!("cargo:rerun-if-changed={}", p.as_ref().display());
            }
            if let Some(dir) = &self.options.templates_dir {
                println!("cargo:rerun-if-changed={}", dir.display());
            }
        }
        let out_dir = match &self.out_dir {
            Some(dir) => dir.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or_else(|| Error::Config {
                    message:
                        "no output folder: OUT_DIR is not set, and Config::out_dir was not called"
                            .into(),
                    hint: Some(
                        "Cargo sets OUT_DIR for build scripts; outside one, call Config::out_dir"
                            .into(),
                    ),
                })?,
        };
        let (files, warnings) = self.generate_with_warnings(paths)?;
        for w in warnings {
            println!("cargo:warning={w}");
        }
        write::write_files(&out_dir, &files)?;
        Ok(())
    }

    /// [`Config::generate`], with the design warnings of every file (a coefficient that
    /// can vanish, an unstable linearization, …).
    ///
    /// # Errors
    /// As for [`Config::generate`].
    pub fn generate_with_warnings(
        &self,
        paths: &[impl AsRef<Path>],
    ) -> Result<(Vec<GeneratedFile>, Vec<Warning>)> {
        let mut files = Vec::new();
        let mut warnings = Vec::new();
        // Output path → the system file that generates it.
        let mut owners: BTreeMap<PathBuf, PathBuf> = BTreeMap::new();
        // The embedded templates are parsed on a second thread while the first law is
        // derived (on a small system parsing takes longer than deriving); without a thread
        // (or with `--templates`), `codegen::generate` parses them itself.
        let target = self.target;
        let mut preload = if self.options.templates_dir.is_none() {
            std::thread::Builder::new()
                .name("baclns-templates".into())
                .spawn(move || codegen::preload_templates(target))
                .ok()
        } else {
            None
        };
        for path in paths {
            let path = path.as_ref();
            let derived = Derived::load(path, self.method)?;
            warnings.extend(derived.warnings());
            let lowered = derived
                .lower(self.options.construction)
                .map_err(|e| e.in_file(path))?;
            if self.options.float == Float::F32 {
                check_f32(&lowered, path)?;
            }
            if let Some(thread) = preload.take() {
                // A panic there would repeat in `generate`, which reports it.
                let _ = thread.join();
            }
            let generated = codegen::generate(&lowered, self.target, &self.options)
                .map_err(|e| Error::from(e).in_file(path))?;
            for f in generated {
                if let Some(first) = owners.get(&f.path) {
                    return Err(Error::invalid_hint(
                        Location::key(path, "name"),
                        format!(
                            "the system generates `{}`, which {} generates too",
                            f.path.display(),
                            first.display()
                        ),
                        "give every system file a distinct `name`, and list each file once",
                    ));
                }
                owners.insert(f.path.clone(), path.to_path_buf());
                files.push(f);
            }
        }
        Ok((files, warnings))
    }
}

/// Generates code for the system files in `paths` into `OUT_DIR`, for a build script: the
/// one-call form of `Config::new().target(target).compile(paths)`.
///
/// A Rust file `NAME.rs` holds `pub mod NAME`; pull it in with
/// `include!(concat!(env!("OUT_DIR"), "/NAME.rs"));`. Prints `cargo:rerun-if-changed=` for
/// each system file (see [`Config::emit_rerun_if_changed`]).
///
/// # Errors
/// As for [`Config::compile`]: the message names the file, the TOML key and the column,
/// exactly as the command line prints it, so a build script can just `?` it.
///
/// # Example build.rs
///
/// ```no_run
/// fn main() -> Result<(), baclns_codegen::Error> {
///     baclns_codegen::compile(
///         &["controllers/pendulum.toml", "controllers/jerk_tracking.toml"],
///         baclns_codegen::Target::Rust,
///     )
/// }
/// ```
pub fn compile(paths: &[impl AsRef<Path>], target: Target) -> Result<()> {
    Config::new().target(target).compile(paths)
}

/// A non-fatal finding about a system file's law (a coefficient that can vanish, an
/// unstable linearization, …).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Warning {
    /// The system file.
    pub file: PathBuf,
    /// What was found, lowercase, no trailing period.
    pub message: String,
}

impl fmt::Display for Warning {
    /// `file: message`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.file.display(), self.message)
    }
}

/// What is wrong with `v` as an `f32` literal: beyond its range (it would print as `inf`), or
/// not 0 but below its range (it would print as `0.0f`).
fn f32_problem(v: f64) -> Option<&'static str> {
    let f = v as f32;
    if !f.is_finite() {
        Some("is beyond the range of f32 (magnitudes up to about 3.4e38)")
    } else if f == 0.0 && v != 0.0 {
        Some("is not 0 but rounds to 0 in f32 (magnitudes down to about 1.4e-45)")
    } else {
        None
    }
}

/// Every parameter value, gain and constant of the printed programs (the control law and
/// the plant) is representable in `f32`, for `--float f32`; the error names the key
/// (internal: [`Config::generate`] and the Python bindings call it).
pub fn check_f32(lowered: &Lowered, path: &Path) -> Result<()> {
    let refuse = |key: String, what: String, problem: &str| {
        Err(Error::invalid_hint(
            Location::key(path, key),
            format!("{what} {problem}, so it cannot be used with --float f32"),
            "generate with --float f64, or rescale the states, the input or the parameters",
        ))
    };
    for p in &lowered.parameters {
        if let Some(problem) = f32_problem(p.value) {
            return refuse(
                format!("parameters.{}", p.name),
                format!("parameter '{}' = {:e}", p.name, p.value),
                problem,
            );
        }
    }
    for (i, g) in lowered.gains.iter().enumerate() {
        if let Some(problem) = f32_problem(g.value) {
            return refuse(
                "controller.gains".into(),
                format!("gain {} (entry {}) = {:e}", g.name, i + 1, g.value),
                problem,
            );
        }
    }
    let state_keys: Vec<String> = lowered
        .states
        .iter()
        .map(|s| format!("dynamics.{s}"))
        .collect();
    for (program, what, keys) in [
        (&lowered.dynamics, "the plant model", &state_keys[..]),
        (&lowered.control, "the control law", &[][..]),
    ] {
        for (i, op) in program.nodes().iter().enumerate() {
            let program::Op::Const(c) = *op else { continue };
            let Some(problem) = f32_problem(c) else {
                continue;
            };
            // The equation whose output uses the constant; a constant of the control law
            // comes from the design as a whole.
            let key = program
                .outputs()
                .iter()
                .position(|&o| program.reaches(o, i))
                .and_then(|o| keys.get(o).cloned())
                .unwrap_or_else(|| "dynamics".to_string());
            return refuse(
                key,
                format!("{what} has the constant {c:e}, which"),
                problem,
            );
        }
    }
    Ok(())
}

/// A system file with its derived law (internal: the steps every entry point shares).
pub struct Derived {
    /// The validated system.
    pub sys: System,
    /// Its law.
    pub law: Law,
}

impl Derived {
    /// Reads, validates and derives `path` with `method` (default: the file's own).
    pub fn load(path: &Path, method: Option<Method>) -> Result<Derived> {
        let mut sys = System::from_file(path)?;
        let method = method.unwrap_or(sys.method);
        let law = design::derive_with(&mut sys, method)?;
        Ok(Derived { sys, law })
    }

    /// Validates and derives the system file text `src` (named `file` in messages) with
    /// `method` (default: the file's own), as [`Derived::load`] does for a file on disk.
    pub fn from_source(src: &str, file: &Path, method: Option<Method>) -> Result<Derived> {
        let mut sys = System::from_str(src, file)?;
        let method = method.unwrap_or(sys.method);
        let law = design::derive_with(&mut sys, method)?;
        Ok(Derived { sys, law })
    }

    /// The law's warnings, each with its file.
    pub fn warnings(&self) -> Vec<Warning> {
        self.law
            .warnings
            .iter()
            .map(|w| Warning {
                file: self.sys.file.clone(),
                message: w.clone(),
            })
            .collect()
    }

    /// The law and its plant lowered with `construction`.
    pub fn lower(&self, construction: Construction) -> Result<Lowered> {
        Ok(program::lower_law(
            &spec(&self.sys, &self.law),
            construction,
        )?)
    }
}

/// What the header of generated code states about deploying the law: the `[controller]
/// assume` bounds it relies on, and with a `sample_period` the sampled-data analysis.
fn deployment_notes(sys: &System, law: &Law) -> Vec<String> {
    let mut notes = Vec::new();
    if !sys.assumptions.is_empty() {
        let list: Vec<String> = sys.assumptions.iter().map(|a| a.to_string()).collect();
        notes.push(format!(
            "Assumptions ([controller] assume): {}; the warnings about input coefficients that can vanish were decided under them, so the law is valid only where they hold",
            list.join(", ")
        ));
    }
    if let Some(ts) = sys.sample_period {
        notes.push(match sampled::analyse(sys, law, Some(ts)) {
            Analysis::Done(s) => format!(
                "Sampled-data loop: to be evaluated every {} s and held in between (zero-order hold); linearized at the equilibrium, the sampled loop has spectral radius {} ({}); largest stable period {}",
                sampled::significant(ts),
                sampled::significant(s.at.map_or(f64::NAN, |a| a.1)),
                if s.is_stable() { "stable" } else { "UNSTABLE" },
                s.max_period_text()
            ),
            Analysis::Skipped(why) => format!(
                "Sampled-data loop: to be evaluated every {} s and held in between (zero-order hold); no sampled-data analysis: {why}",
                sampled::significant(ts)
            ),
        });
    }
    notes
}

/// Everything the program layer needs from a system and its law (internal).
///
/// The law is offered in its factored (DAG), expanded and Taylor-mode forms, and every
/// plant equation in its own and its expanded form, so the lowering can emit whichever
/// costs fewer operations. `t` becomes an argument when the law or the plant depends on
/// it; an external reference adds `yr`.
pub fn spec<'a>(sys: &'a System, law: &Law) -> LawSpec<'a> {
    let t = sys.time;
    let uses_time = sys.pool.depends_on(law.control, t)
        || law
            .control_taylor
            .is_some_and(|c| sys.pool.depends_on(c, t))
        || sys.dynamics.iter().any(|&d| sys.pool.depends_on(d, t));
    LawSpec {
        pool: &sys.pool,
        name: sys.name.clone(),
        description: sys.description.clone(),
        // The file's name, not the path as given: generated files are the same however the
        // file was named on the command line (the SHA-256 identifies it). A name may hold
        // line breaks (legal on Linux and in git): it reaches comments only escaped.
        source_file: text::escaped(&sys.file.file_name().map_or_else(
            || sys.file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )),
        source_sha256: sys.source_sha256.clone(),
        license: sys.license.clone(),
        deployment_notes: deployment_notes(sys, law),
        method: law.method.name().to_string(),
        law_text: report::control_text(sys, law),
        law_nodes: sys.pool.dag_size(&[law.control]),
        states: sys.states.iter().map(|s| (s.name.clone(), s.sym)).collect(),
        input: (sys.input.name.clone(), sys.input.sym),
        parameters: sys
            .parameters
            .iter()
            .map(|p| (p.name.clone(), p.sym, p.value))
            .collect(),
        gains: sys
            .gains
            .iter()
            .map(|g| (g.name.clone(), g.sym, g.value))
            .collect(),
        time: t,
        uses_time,
        reference: match &sys.reference {
            Reference::External { yr } => Some(yr.clone()),
            Reference::Expr(_) => None,
        },
        control: law.control,
        control_expanded: law.control_expanded,
        control_taylor: law.control_taylor,
        symbolic_unavailable: law.symbolic_skipped.clone(),
        dynamics: sys.dynamics.clone(),
        dynamics_expanded: law.dynamics_expanded.clone(),
        errors: law.errors.clone(),
        reference_signal: match &sys.reference {
            Reference::Expr(_) => law.reference_derivatives.first().copied(),
            Reference::External { .. } => None,
        },
        input_limits: sys.input_limits,
        reference_filter: sys.reference_filter,
        setpoint: sys.simulation.setpoint,
        adaptation: law.adaptation.as_ref().map(|a| program::AdaptationSpec {
            estimates: sys
                .unknowns
                .iter()
                .map(|u| (u.estimate.name.clone(), u.estimate.sym))
                .collect(),
            gains: sys
                .unknowns
                .iter()
                .map(|u| (u.gain.name.clone(), u.gain.sym, u.gain.value))
                .collect(),
            update_law: a.update_law.clone(),
            update_law_expanded: a.update_law_expanded.clone(),
            nominal: sys
                .unknowns
                .iter()
                .map(|u| sys.unknown_parameter(u).value)
                .collect(),
            parameters: sys.unknowns.iter().map(|u| u.param).collect(),
        }),
    }
}

/// The output formats of [`law`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LawFormat {
    /// Plain text in the system-file grammar.
    #[default]
    Text,
    /// A LaTeX `align*` environment.
    Latex,
    /// The JSON object of the interface contract (`docs/cli.md`).
    Json,
}

impl LawFormat {
    /// Every format, in command-line order.
    pub const ALL: [LawFormat; 3] = [LawFormat::Text, LawFormat::Latex, LawFormat::Json];

    /// The name (`text`, `latex`, `json`).
    pub fn name(self) -> &'static str {
        match self {
            LawFormat::Text => "text",
            LawFormat::Latex => "latex",
            LawFormat::Json => "json",
        }
    }
}

/// A rendered law or check, with the law's warnings.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Report {
    /// The text, ending with a newline.
    pub text: String,
    /// The design's non-fatal findings.
    pub warnings: Vec<Warning>,
}

/// Derives the law of the system file at `path` (with `method`, default the file's own)
/// and renders it with its Lyapunov certificate in `format`.
///
/// # Errors
/// [`Error::Read`](crate::Error::Read) for a file that cannot be read,
/// [`Error::Invalid`](crate::Error::Invalid) (file, key and column) for a file that breaks
/// a rule of the system-file format or has no backstepping law.
pub fn law(path: impl AsRef<Path>, method: Option<Method>, format: LawFormat) -> Result<Report> {
    let d = Derived::load(path.as_ref(), method)?;
    // As for `check`: a law whose code would compute with inf or NaN is refused.
    d.lower(Construction::default())
        .map_err(|e| e.in_file(path.as_ref()))?;
    let text = match format {
        LawFormat::Text => report::law_text(&d.sys, &d.law),
        LawFormat::Latex => report::law_latex(&d.sys, &d.law),
        LawFormat::Json => {
            let mut s = serde_json::to_string_pretty(&report::law_json(&d.sys, &d.law))
                .expect("a JSON value always serialises");
            s.push('\n');
            s
        }
    };
    Ok(Report {
        warnings: d.warnings(),
        text,
    })
}

/// Validates the system file at `path`, derives its law and verifies its certificate:
/// the one-paragraph summary `check` prints.
///
/// # Errors
/// As for [`law`].
pub fn check(path: impl AsRef<Path>) -> Result<Report> {
    check_sampled(path, None)
}

/// [`check`] with the sampled-data analysis at `sample_period` instead of the file's
/// `[controller] sample_period` (`check --sample-period TS`).
///
/// The summary ends with the analysis of the loop evaluated once per period and held
/// (zero-order hold), linearized at the closed-loop equilibrium: the largest stable
/// period `Ts*`, and with a period its spectral radius.
///
/// # Errors
/// As for [`law`]; and [`Error::Invalid`](crate::Error::Invalid) at
/// `controller.sample_period` when the period gives an unstable sampled loop (the message
/// gives the spectral radius and `Ts*`).
pub fn check_sampled(path: impl AsRef<Path>, sample_period: Option<f64>) -> Result<Report> {
    let d = Derived::load(path.as_ref(), None)?;
    let period = sample_period.or(d.sys.sample_period);
    // A law is certified only if its code can be generated (every constant finite): the
    // lowering that shows it runs on a second thread beside the sampled-data analysis,
    // which needs only the law.
    let (lowered, analysis) = std::thread::scope(|scope| {
        let lowering = std::thread::Builder::new()
            .name("baclns-lower".into())
            .spawn_scoped(scope, || d.lower(Construction::default()));
        let analysis = sampled::analyse(&d.sys, &d.law, period);
        let lowered = match lowering {
            Ok(thread) => thread
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
            Err(_) => d.lower(Construction::default()),
        };
        (lowered, analysis)
    });
    lowered.map_err(|e| e.in_file(path.as_ref()))?;
    let mut text = report::check_summary(&d.sys, &d.law);
    match analysis {
        Analysis::Done(sampled) => {
            if let Some((ts, rho)) = sampled.at.filter(|_| !sampled.is_stable()) {
                let from = if sample_period.is_some() {
                    "--sample-period"
                } else {
                    "controller.sample_period"
                };
                return Err(crate::Error::invalid_hint(
                    Location::key(path.as_ref(), "controller.sample_period"),
                    format!(
                        "the law sampled every {} s ({from}) and held in between is unstable: the sampled loop linearized at the equilibrium has spectral radius {} >= 1; largest stable period {}",
                        sampled::significant(ts),
                        sampled::significant(rho),
                        sampled.max_period_text()
                    ),
                    "evaluate the law faster (a period below Ts*), or lower the gains that set the fastest closed-loop poles",
                ));
            }
            text.push_str(&format!("  {}\n", sampled.summary()));
        }
        Analysis::Skipped(why) => {
            text.push_str(&format!("  sampled-data analysis skipped: {why}\n"));
        }
    }
    Ok(Report {
        text,
        warnings: d.warnings(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("baclns-config-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    const PENDULUM: &str = include_str!("../examples/pendulum.toml");

    #[test]
    fn two_systems_with_one_name_are_an_error() {
        let dir = temp_dir("dup");
        let a = dir.join("a.toml");
        let b = dir.join("b.toml");
        std::fs::write(&a, PENDULUM).unwrap();
        std::fs::write(&b, PENDULUM).unwrap();
        let err = Config::new().generate(&[&a, &b]).unwrap_err().to_string();
        assert_eq!(
            err,
            format!(
                "{}: name: the system generates `pendulum.rs`, which {} generates too\n  hint: give every system file a distinct `name`, and list each file once",
                b.display(),
                a.display()
            )
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn files_follow_the_order_of_the_paths() {
        let dir = temp_dir("order");
        let a = dir.join("a.toml");
        let b = dir.join("b.toml");
        std::fs::write(&a, PENDULUM.replace("\"pendulum\"", "\"zeta\"")).unwrap();
        std::fs::write(&b, PENDULUM.replace("\"pendulum\"", "\"alpha\"")).unwrap();
        let files = Config::new().target(Target::C).generate(&[&a, &b]).unwrap();
        let names: Vec<_> = files.iter().map(|f| f.path.display().to_string()).collect();
        assert_eq!(names, ["zeta.c", "zeta.h", "alpha.c", "alpha.h"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn method_override_and_unsupported_option() {
        let dir = temp_dir("method");
        let a = dir.join("pendulum.toml");
        std::fs::write(&a, PENDULUM).unwrap();
        let files = Config::new()
            .method(Method::Baclns)
            .generate(&[&a])
            .unwrap();
        assert!(
            files[0].contents.contains("Method: baclns"),
            "{}",
            files[0].contents
        );
        let err = Config::new()
            .target(Target::Python)
            .float(Float::F32)
            .generate(&[&a])
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with(&format!(
                "{}: single precision is not available for the python target",
                a.display()
            )),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn compile_writes_only_changes_and_needs_an_out_dir() {
        let dir = temp_dir("compile");
        let a = dir.join("pendulum.toml");
        std::fs::write(&a, PENDULUM).unwrap();
        let out = dir.join("out");
        let mut config = Config::new();
        config.out_dir(&out).emit_rerun_if_changed(false);
        config.compile(&[&a]).unwrap();
        let file = out.join("pendulum.rs");
        let before = std::fs::metadata(&file).unwrap().modified().unwrap();
        std::thread::sleep(std::time::Duration::from_millis(20));
        config.compile(&[&a]).unwrap();
        assert_eq!(
            std::fs::metadata(&file).unwrap().modified().unwrap(),
            before
        );
        std::fs::remove_dir_all(&dir).unwrap();

        if std::env::var_os("OUT_DIR").is_none() {
            let err = Config::new()
                .emit_rerun_if_changed(false)
                .compile(&["missing.toml"])
                .unwrap_err();
            assert!(matches!(err, Error::Config { .. }), "{err}");
        }
    }

    /// `--float f32`: a value beyond the f32 range would print as `inf`, a non-zero one
    /// below it as `0.0f`; both are refused, naming the key (issue #12 item 7).
    #[test]
    fn f32_range_is_checked_with_the_key() {
        let dir = temp_dir("f32");
        let base = "name = \"s\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n";
        let cases = [
            (
                "[parameters]\nm = 1e39\n[dynamics]\nx1 = \"x2\"\nx2 = \"u/m\"\n",
                "parameters.m: parameter 'm' = 1e39 is beyond the range of f32",
            ),
            (
                "[parameters]\nm = 1e-50\n[dynamics]\nx1 = \"x2\"\nx2 = \"u + m*x1\"\n",
                "parameters.m: parameter 'm' = 1e-50 is not 0 but rounds to 0 in f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u\"\n[controller]\ngains = [1.0, 1e-46]\n",
                "controller.gains: gain k2 (entry 2) = 1e-46 is not 0 but rounds to 0 in f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u\"\n[controller]\ngains = [1e39, 1.0]\n",
                "controller.gains: gain k1 (entry 1) = 1e39 is beyond the range of f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u + 1e40*x1\"\n",
                "dynamics.x2: the plant model has the constant 1e40, which is beyond the range of f32",
            ),
            (
                "[dynamics]\nx1 = \"x2\"\nx2 = \"u + 1e-50*x1\"\n",
                "dynamics.x2: the plant model has the constant 1e-50, which is not 0 but rounds to 0 in f32",
            ),
        ];
        for (i, (rest, want)) in cases.iter().enumerate() {
            let file = dir.join(format!("s{i}.toml"));
            std::fs::write(&file, format!("{base}{rest}")).unwrap();
            // f64 is fine.
            Config::new().target(Target::C).generate(&[&file]).unwrap();
            for target in [Target::C, Target::Rust] {
                let err = Config::new()
                    .target(target)
                    .float(Float::F32)
                    .generate(&[&file])
                    .unwrap_err()
                    .to_string();
                assert!(
                    err.starts_with(&format!("{}: {want}", file.display())),
                    "{err}"
                );
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_bad_file_reports_file_key_and_column() {
        let dir = temp_dir("bad");
        let a = dir.join("pendulum.toml");
        std::fs::write(&a, PENDULUM.replace("sin(theta)", "sin(theta))")).unwrap();
        let err = Config::new().generate(&[&a]).unwrap_err().to_string();
        assert!(
            err.starts_with(&format!("{}: dynamics.omega, column ", a.display())),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
