//! One row: the drawn system file, parsed and derived through the same pipeline as
//! `baclns-codegen law`, certified, and (with `[simulation]`) simulated.

use std::path::PathBuf;
use std::time::Instant;

use super::family::Family;
use super::sample;
use crate::design::text;
use crate::expr::identity::Decision;
use crate::pipeline::Derived;
use crate::program::Construction;
use crate::sim::{self, LawLoop};

/// One certified system–law pair, as written to a Parquet row.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The row index `i` (0-based) in the whole dataset.
    pub id: u64,
    /// The dataset seed.
    pub seed: u64,
    /// The number of states.
    pub n: u32,
    /// A complete system file that reproduces the row (`law`, `simulate` and code
    /// generation read it as is).
    pub system_toml: String,
    /// `backstepping` or `baclns`.
    pub method: String,
    /// `u = ...`: the `law` field of `law --format json` on `system_toml`.
    pub law: String,
    /// The error coordinates `z_1..z_n` in the states (the `errors` field).
    pub errors: Vec<String>,
    /// The Lyapunov function in `z1..zn` (the `lyapunov` field).
    pub lyapunov: String,
    /// Its derivative along the closed loop (the `lyapunov_derivative` field).
    pub lyapunov_derivative: String,
    /// What was proven.
    pub certificate: RowCertificate,
    /// The operations of the emitted control program (what generated code computes).
    pub ops: u32,
    /// Milliseconds to parse, derive and certify; `None` unless timings were asked for
    /// (a time would make two runs differ).
    pub derive_ms: Option<f64>,
    /// The closed-loop run, when the family has `[simulation]`.
    pub trajectory: Option<RowTrajectory>,
}

/// The certificate of a row: always proven exactly (rows without an exact proof are
/// rejected).
#[derive(Debug, Clone, PartialEq)]
pub struct RowCertificate {
    /// The identity, in words (`dV/dt + sum(k_i*z_i^2) = 0 along the closed loop`).
    pub statement: String,
    /// How it was decided: `expansion` (the expanded normal form is zero) or `modular`
    /// (the randomized identity test over GF(2^61-1)).
    pub exact_method: String,
    /// The random points at which it was also checked in f64.
    pub points: u32,
    /// The largest relative residual at those points.
    pub max_residual: f64,
}

/// The kept samples of a row's closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct RowTrajectory {
    /// Sample times.
    pub t: Vec<f64>,
    /// The state at each sample (`x[k][i]` is `x_{i+1}(t_k)`).
    pub x: Vec<Vec<f64>>,
    /// The control at each sample.
    pub u: Vec<f64>,
    /// The Lyapunov function at each sample.
    pub v: Vec<f64>,
}

/// Why a drawn system gave no row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Rejection {
    /// The pipeline refused the system (an error `law` would print).
    Refused,
    /// The certificate was not proven exactly, or did not hold.
    Uncertified,
    /// The law (or one of its expressions) is too large to print as one expression.
    TooLarge,
    /// The closed-loop run failed (it diverged, or the law stopped being finite).
    Simulation,
}

impl Rejection {
    /// Every kind, in report order.
    pub const ALL: [Rejection; 4] = [
        Rejection::Refused,
        Rejection::Uncertified,
        Rejection::TooLarge,
        Rejection::Simulation,
    ];

    /// The name in reports and the manifest.
    pub fn name(self) -> &'static str {
        match self {
            Rejection::Refused => "refused",
            Rejection::Uncertified => "uncertified",
            Rejection::TooLarge => "too_large",
            Rejection::Simulation => "simulation",
        }
    }
}

/// A rejected row: its id, why, and the message.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    /// The row index.
    pub id: u64,
    /// The kind of rejection.
    pub kind: Rejection,
    /// What happened, one line.
    pub message: String,
}

/// Builds row `id` of the dataset `(family, seed)`.
///
/// # Errors
/// [`Rejected`] when the drawn system gives no certified row.
pub fn build(family: &Family, seed: u64, id: u64, timings: bool) -> Result<Row, Rejected> {
    let drawn = sample::draw(family, seed, id);
    let file = PathBuf::from(format!("{}_{id}.toml", family.name));
    let reject = |kind: Rejection, message: String| Rejected { id, kind, message };
    let refused =
        |e: crate::error::Error| reject(Rejection::Refused, e.to_string().replace('\n', " "));

    let start = Instant::now();
    let derived = Derived::from_source(&drawn.system_toml, &file, None).map_err(refused)?;
    // As `law` and `check` do: a law whose code would compute with inf or NaN is refused.
    let lowered = derived.lower(Construction::default()).map_err(refused)?;
    let elapsed = start.elapsed().as_secs_f64() * 1e3;

    let cert = &derived.law.certificate;
    if cert.exact() != Some(true) || !cert.holds() {
        return Err(reject(Rejection::Uncertified, cert.summary()));
    }
    // The fields of `law --format json` (`report::law::law_json`) that the row holds, printed by
    // the functions that print them there (the rest of that object is not needed here).
    let too_large = |key: &str| {
        reject(
            Rejection::TooLarge,
            format!("{key} is too large to print as one expression"),
        )
    };
    let text = |key: &str, id| text::expr_text(&derived.sys, id).ok_or_else(|| too_large(key));
    // The law as `law` prints it (`law_json` prints `design::text::control_text` as
    // `u = ...`).
    let law = match &derived.law_text() {
        Some(t) => format!("{} = {t}", derived.sys.input.name),
        None => return Err(too_large("law")),
    };
    let errors = text::error_texts(&derived.sys, &derived.law)
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| {
            reject(
                Rejection::TooLarge,
                "an error coordinate is too large to print as one expression".into(),
            )
        })?;
    let certificate = RowCertificate {
        statement: cert.statement.clone(),
        exact_method: match cert.decision {
            Decision::Modular => "modular",
            _ => "expansion",
        }
        .to_string(),
        points: cert.points as u32,
        max_residual: cert.max_residual,
    };

    let trajectory = match &family.simulation {
        None => None,
        Some(s) => {
            let plant = LawLoop::new(&lowered, &derived.sys.plant_param_values());
            let mut options = crate::pipeline::run_options(&derived.sys);
            options.output_every = s.every;
            let traj = sim::simulate(&plant, &options)
                .map_err(|e| reject(Rejection::Simulation, e.to_string()))?;
            Some(RowTrajectory {
                x: (0..traj.len()).map(|k| traj.state(k).to_vec()).collect(),
                t: traj.t,
                u: traj.u,
                v: traj.v,
            })
        }
    };

    Ok(Row {
        id,
        seed,
        n: drawn.n as u32,
        method: drawn.method.name().to_string(),
        system_toml: drawn.system_toml,
        law,
        errors,
        lyapunov: text("lyapunov", derived.law.lyapunov)?,
        lyapunov_derivative: text("lyapunov_derivative", derived.law.lyapunov_derivative)?,
        certificate,
        ops: lowered.control.op_count().total() as u32,
        derive_ms: timings.then_some(elapsed),
        trajectory,
    })
}
