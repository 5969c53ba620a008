//! What the front ends print about a system file: the law (`law`, as text, LaTeX or the
//! JSON of the interface contract) and the check summary (`check`), rendered from the
//! [pipeline](crate::pipeline)'s derived law. The command line, the Python wheel and
//! library users all call these.

pub mod law;

use std::path::Path;

use crate::design::sampled::{self, Analysis};
use crate::error::{Error, Location, Result};
use crate::pipeline::{Derived, Warning};
use crate::program::Construction;
use crate::system::Method;

/// The output formats of [`law()`].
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
/// [`Error::Read`] for a file that cannot be read,
/// [`Error::Invalid`] (file, key and column) for a file that breaks
/// a rule of the system-file format or has no backstepping law.
pub fn law(path: impl AsRef<Path>, method: Option<Method>, format: LawFormat) -> Result<Report> {
    let d = Derived::load(path.as_ref(), method)?;
    // As for `check`: a law whose code would compute with inf or NaN is refused.
    d.lower(Construction::default())?;
    let text = match format {
        LawFormat::Text => law::law_text(&d.sys, &d.law),
        LawFormat::Latex => law::law_latex(&d.sys, &d.law),
        LawFormat::Json => {
            let mut s = serde_json::to_string_pretty(&law::law_json(&d.sys, &d.law))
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
/// As for [`law()`].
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
/// As for [`law()`]; and [`Error::Invalid`] at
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
    lowered?;
    let mut text = law::check_summary(&d.sys, &d.law);
    match analysis {
        Analysis::Done(sampled) => {
            if let Some((ts, rho)) = sampled.at.filter(|_| !sampled.is_stable()) {
                let from = if sample_period.is_some() {
                    "--sample-period"
                } else {
                    "controller.sample_period"
                };
                return Err(Error::invalid_hint(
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
