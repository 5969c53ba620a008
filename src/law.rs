//! From a system file to a derived law, and from a derived law to its lowered programs:
//! the steps every entry point shares (generation, `law`, `check`, simulation).

use std::fmt;
use std::path::{Path, PathBuf};

use crate::design::{self, Law};
use crate::program::{self, Construction, LawSpec, Lowered};
use crate::system::{Method, Reference, System};
use crate::{report, Result};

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
        source_file: sys.file.display().to_string(),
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
        control_expanded: law.control_normal,
        control_taylor: law.control_taylor,
        symbolic_unavailable: law.symbolic_skipped.clone(),
        dynamics: sys.dynamics.clone(),
        dynamics_expanded: law.dynamics_expanded.clone(),
        errors: law.errors.clone(),
        reference_signal: match &sys.reference {
            Reference::Expr(_) => law.reference_derivatives.first().copied(),
            Reference::External { .. } => None,
        },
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
    let d = Derived::load(path.as_ref(), None)?;
    Ok(Report {
        text: report::check_summary(&d.sys, &d.law),
        warnings: d.warnings(),
    })
}
