//! The pipeline every front end shares: a system file is read and validated, its law
//! derived and certified, and the law with its plant lowered to straight-line programs
//! ([`Derived`], [`Derived::lower`]); the header of generated files is built from it only
//! when code is generated ([`Derived::header`]).

use std::fmt;
use std::path::{Path, PathBuf};

use crate::codegen::Header;
use crate::design::sampled::{self, Analysis};
use crate::design::{self, text, Law};
use crate::error::{Error, Location, Result};
use crate::program::{self, Construction, LawSpec, Lowered};
use crate::system::{Method, Reference, System};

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

/// A system file with its derived law: the steps every front end shares (the command line,
/// `build.rs` through [`Config`](crate::Config), the simulation, the Python wheel and the
/// dataset writer), as one owned value.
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

    /// The law and its plant lowered with `construction`: the programs that code
    /// generation prints and the simulation runs.
    ///
    /// # Errors
    /// When the construction does not exist for this law, or a constant of a program is
    /// not finite (the error names the file).
    pub fn lower(&self, construction: Construction) -> Result<Lowered> {
        program::lower_law(&spec(&self.sys, &self.law), construction)
            .map_err(|e| Error::from(e).in_file(&self.sys.file))
    }

    /// The law printed in the system-file grammar, without `u =` (`None` when it is too
    /// large to print as one expression).
    pub fn law_text(&self) -> Option<String> {
        text::control_text(&self.sys, &self.law)
    }

    /// The header of the files generated from this law: provenance, the law as text and
    /// the deployment notes (which run the sampled-data analysis when the file has a
    /// `sample_period`). Only code generation needs it.
    pub fn header(&self) -> Header {
        header(&self.sys, &self.law)
    }
}

/// The header of the files generated from `sys` and its `law` ([`Derived::header`]).
pub fn header(sys: &System, law: &Law) -> Header {
    Header {
        name: sys.name.clone(),
        description: sys.description.clone(),
        // The file's name, not the path as given: generated files are the same however the
        // file was named on the command line (the SHA-256 identifies it). A name may hold
        // line breaks (legal on Linux and in git): it reaches comments only escaped.
        source_file: crate::error::text::escaped(&sys.file.file_name().map_or_else(
            || sys.file.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )),
        source_sha256: sys.source_sha256.clone(),
        license: sys.license.clone(),
        deployment_notes: deployment_notes(sys, law),
        method: law.method.name().to_string(),
        law_text: text::control_text(sys, law),
        law_nodes: sys.pool.dag_size(&[law.control]),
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

/// Everything the program layer needs from a system and its law.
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
/// ([`Config::generate`](crate::Config::generate) calls it).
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

/// The run options of the system file's `[simulation]` table (closed loop, every sample
/// stored, the default divergence limit, the zero-order hold of its sample period): what
/// the simulation and the dataset rows start from.
#[cfg(feature = "sim")]
pub fn run_options(sys: &System) -> crate::sim::SimOptions {
    let s = &sys.simulation;
    crate::sim::SimOptions {
        t_final: s.t_final,
        dt: s.dt,
        integrator: s.integrator,
        rtol: s.rtol,
        atol: s.atol,
        initial_state: s.initial_state.clone(),
        sample_period: s.sample_period,
        ..crate::sim::SimOptions::default()
    }
}
