//! Checking a derived law: the exact identity and the same identity at random points.
//!
//! * backstepping: with `V = ½ Σ z_i²`, `V̇ + Σ k_i z_i² ≡ 0` along the closed loop, where
//!   `V̇ = Σ z_i ż_i` and every `ż_i` is recomputed here from `z_i(x, t)` by differentiating
//!   along the closed-loop vector field (so a slip in the recursion shows up);
//! * adaptive: with `V = ½ Σ z_i² + ½ Σ_j (θ_j − θ̂_j)²/γ_j`, the same identity along the
//!   closed loop of plant and estimator (`θ̂̇ = Γ τ_n`), with the unknowns `θ` left as
//!   symbols, so it holds for every true value;
//! * baclns: the paper's recursion only imposes `ż_{n−1} + k_n z_{n−1} ≡ 0`; that is checked,
//!   and the actual `V̇` of `V = ½(x_1² + Σ z_i²)` is reported without a sign claim.
//!
//! The exact test is [`Pool::decide_zero`](crate::expr::Pool::decide_zero): the expanded
//! normal form when it is small, else a randomized identity test over a prime field whose
//! error probability is negligible; the summary says which one decided.

use super::{not_smooth, Law};
use crate::error::Result;
use crate::expr::identity::{Decision, SplitMix64};
use crate::expr::ExprId;
use crate::system::{Method, Reference, System};

/// Bound on the expanded numerator of the exact test.
pub const EXACT_MAX_TERMS: usize = 20_000;
/// How many random points the numeric check needs where the law is defined.
pub const NUMERIC_POINTS: usize = 100;
/// Largest accepted relative residual at a random point.
pub const NUMERIC_TOLERANCE: f64 = 1e-8;
/// The largest identity (DAG nodes of both sides) given to the exact test; beyond it only
/// the numeric check runs, and the certificate says so ([`Certificate::exact_skipped`]).
pub const EXACT_MAX_NODES: usize = 1_000_000;

/// What was verified about a law.
#[derive(Debug, Clone)]
pub struct Certificate {
    /// The identity that was checked, in words.
    pub statement: String,
    /// How the exact identity test ended (see [`Decision`]).
    pub decision: Decision,
    /// Random points (states, times, parameters within ±20 % of nominal) where it was checked.
    pub points: usize,
    /// The largest relative residual seen at those points: `|lhs + rhs|` over the sum of
    /// the magnitudes of `lhs`, `rhs` and the terms that cancel in them (for
    /// backstepping, every `z_i ż_i`).
    pub max_residual: f64,
    /// Why the exact test was not run, when it was not (the identity was above
    /// [`EXACT_MAX_NODES`]): then the numeric check is the whole certificate.
    pub exact_skipped: Option<String>,
    /// Random points drawn but not counted, because a value, or the magnitude the residual
    /// is measured against, was not a finite f64 there (outside the law's domain, or
    /// constants and gains beyond the range of f64 such as `1e400`).
    pub skipped: usize,
}

impl Default for Certificate {
    fn default() -> Certificate {
        Certificate {
            statement: String::new(),
            decision: Decision::Undecided,
            points: 0,
            max_residual: 0.0,
            exact_skipped: None,
            skipped: 0,
        }
    }
}

impl Certificate {
    /// `Some(true)`: proven exactly; `Some(false)`: refuted; `None`: not decided exactly.
    pub fn exact(&self) -> Option<bool> {
        self.decision.as_bool()
    }

    /// Whether nothing refuted the identity and the numeric check passed at enough points.
    ///
    /// Every point that could be evaluated must pass. Fewer than [`NUMERIC_POINTS`] of them
    /// are accepted only when the exact test proved the identity: then the numbers cannot
    /// be sampled at all in f64 (a gain of `1e308` overflows wherever it is used) and the
    /// proof, which does not depend on them, decides.
    pub fn holds(&self) -> bool {
        self.exact() != Some(false)
            && self.max_residual <= NUMERIC_TOLERANCE
            && (self.points >= NUMERIC_POINTS || self.exact() == Some(true))
    }

    /// One line saying what holds and how it was shown.
    pub fn summary(&self) -> String {
        if let Some(why) = &self.exact_skipped {
            let verdict = if self.holds() { "holds" } else { "FAILS" };
            return format!(
                "{}: NOT proven exactly ({why}); numerical certificate only: it {verdict} at {} random points (max relative residual {:.1e}, accepted up to {NUMERIC_TOLERANCE:.0e})",
                self.statement, self.points, self.max_residual
            );
        }
        let exact = match self.decision {
            Decision::Expansion => "proven exactly (expanded normal form is zero)",
            Decision::Modular => "proven by the randomized identity test over GF(2^61-1) (error probability at most (degree/2^61)^4)",
            Decision::Refuted => "REFUTED (the expanded normal form is not zero)",
            Decision::Undecided => "not decided exactly (expansion above its size bound)",
        };
        let numeric = if self.points >= NUMERIC_POINTS {
            format!(
                "checked at {} random points (max relative residual {:.1e})",
                self.points, self.max_residual
            )
        } else {
            let verdict = if self.exact() == Some(true) {
                "so the exact proof alone decides"
            } else {
                "too few for the numeric check"
            };
            format!(
                "only {} of {} random points evaluate to finite f64 values (max relative residual {:.1e}), {verdict}",
                self.points,
                self.points + self.skipped,
                self.max_residual
            )
        };
        format!("{}: {exact}; {numeric}", self.statement)
    }
}

/// Random values for every symbol of the system: states in ±1.5, `t` in [0, 10], reference
/// components in ±1, parameters and gains within ±20 % of nominal.
pub(crate) fn random_env(sys: &System, rng: &mut SplitMix64) -> Vec<f64> {
    let mut env = vec![f64::NAN; sys.pool.symbol_count()];
    for s in &sys.states {
        env[s.sym.index()] = rng.uniform(-1.5, 1.5);
    }
    env[sys.time.index()] = rng.uniform(0.0, 10.0);
    for p in sys.parameters.iter().chain(&sys.gains) {
        env[p.sym.index()] = p.value * rng.uniform(0.8, 1.2);
    }
    if let Reference::External { yr } = &sys.reference {
        for s in yr {
            env[s.index()] = rng.uniform(-1.0, 1.0);
        }
    }
    // Estimates anywhere within ±50 % of nominal (and ±0.5 about a nominal 0), adaptation
    // gains within ±20 % like the other gains.
    for u in &sys.unknowns {
        let nominal = sys.parameters[u.param].value;
        env[u.estimate.sym.index()] = nominal * rng.uniform(0.5, 1.5) + rng.uniform(-0.5, 0.5);
        env[u.gain.sym.index()] = u.gain.value * rng.uniform(0.8, 1.2);
    }
    env
}

/// Checks `lhs + rhs ≡ 0` exactly (bounded by `exact_max_nodes`) and at random points;
/// `scale` expressions give the magnitude against which the residual is measured.
fn check_identity(
    sys: &mut System,
    lhs: ExprId,
    rhs: ExprId,
    scale: &[ExprId],
    statement: String,
    exact_max_nodes: usize,
) -> Certificate {
    let nodes = sys.pool.dag_size(&[lhs, rhs]);
    let (decision, exact_skipped) = if nodes > exact_max_nodes {
        let why = format!(
            "the exact test was skipped: the identity has {nodes} DAG nodes, above the limit of {exact_max_nodes}"
        );
        (Decision::Undecided, Some(why))
    } else {
        let sum = sys.pool.add2(lhs, rhs);
        (sys.pool.decide_zero(sum, EXACT_MAX_TERMS), None)
    };
    let mut roots = vec![lhs, rhs];
    roots.extend_from_slice(scale);
    let tape = sys.pool.tape(&roots);
    let mut rng = SplitMix64(0x0bac_1a5c_0de5_eed5);
    let (mut points, mut skipped, mut max_residual) = (0usize, 0usize, 0.0f64);
    for _ in 0..NUMERIC_POINTS * 20 {
        // Enough points; or none of the first NUMERIC_POINTS was finite: the identity
        // cannot be sampled in f64 (a product of 199 factors overflows everywhere), and
        // 1900 more evaluations of a large tape would almost surely say the same.
        if points == NUMERIC_POINTS || (points == 0 && skipped >= NUMERIC_POINTS) {
            break;
        }
        let env = random_env(sys, &mut rng);
        let vs = tape.eval_with_error_scale(&env);
        let v: Vec<f64> = vs.iter().map(|&(x, _)| x).collect();
        // The residual is measured against the values and against the rounding-error scale
        // of evaluating the two sides: where they cancel internally (a drift `x2^62` that
        // the law cancels), f64 cannot resolve a residual below that scale, and a correct
        // law would fail. A wrong law still shows where it differs by more than rounding,
        // and the exact test does not depend on f64 at all.
        let rounding = vs[0].1 + vs[1].1;
        let mag: f64 = v
            .iter()
            .map(|x| x.abs())
            .sum::<f64>()
            .max(rounding)
            .max(1e-300);
        let residual = (v[0] + v[1]).abs() / mag;
        // Outside the law's domain (a vanishing g_i, log of a negative, …) or beyond f64
        // (values, or their sum, overflow): such a point says nothing either way. The
        // residual is tested too, because a NaN would silently pass `f64::max`.
        if v.iter().any(|x| !x.is_finite()) || !mag.is_finite() || !residual.is_finite() {
            skipped += 1;
            continue;
        }
        max_residual = max_residual.max(residual);
        points += 1;
    }
    Certificate {
        statement,
        decision,
        points,
        max_residual,
        exact_skipped,
        skipped,
    }
}

/// Checks `law` and, for `baclns`, fills in its actual `V̇`.
///
/// # Errors
/// When the closed-loop derivative needs a non-smooth function.
pub fn check(sys: &mut System, law: &mut Law) -> Result<Certificate> {
    check_with(sys, law, EXACT_MAX_NODES)
}

/// [`check`] with another bound on the identity given to the exact test: above
/// `exact_max_nodes` DAG nodes only the numeric check runs.
///
/// # Errors
/// As [`check`].
pub fn check_with(sys: &mut System, law: &mut Law, exact_max_nodes: usize) -> Result<Certificate> {
    if law.method == Method::Adaptive {
        let (vdot, rhs, scale) = super::adaptive::closed_loop_identity(sys, law)?;
        return Ok(check_identity(
            sys,
            vdot,
            rhs,
            &scale,
            "dV/dt + sum(k_i*z_i^2) = 0 along the closed loop of plant and estimator, for every value of the unknowns".into(),
            exact_max_nodes,
        ));
    }
    let n = sys.n();
    let u = sys.input.sym;
    let time = Some(sys.time);
    // The closed-loop vector field: u replaced by the law.
    let closed: Vec<ExprId> = sys
        .pool
        .substitute_many(&sys.dynamics.clone(), &[(u, law.control)]);
    let flow = super::flow_along(sys, closed);
    let mut zdots = Vec::with_capacity(n);
    for &z in &law.errors {
        let d = sys
            .pool
            .time_derivative(z, time, &flow)
            .map_err(|ns| not_smooth(sys, ns, "the certificate (V̇ along the closed loop)"))?;
        zdots.push(d);
    }
    let p = &mut sys.pool;
    let zz: Vec<ExprId> = law
        .errors
        .iter()
        .zip(&zdots)
        .map(|(&z, &d)| p.mul2(z, d))
        .collect();
    let vdot = p.add(&zz);
    let gains: Vec<ExprId> = sys
        .gains
        .iter()
        .map(|g| g.sym)
        .collect::<Vec<_>>()
        .into_iter()
        .map(|s| p.sym(s))
        .collect();
    match law.method {
        Method::Backstepping => {
            let kz2: Vec<ExprId> = law
                .errors
                .iter()
                .zip(&gains)
                .map(|(&z, &k)| {
                    let z2 = p.powi(z, 2);
                    p.mul2(k, z2)
                })
                .collect();
            let sum_kz2 = p.add(&kz2);
            Ok(check_identity(
                sys,
                vdot,
                sum_kz2,
                &zz,
                "dV/dt + sum(k_i*z_i^2) = 0 along the closed loop".into(),
                exact_max_nodes,
            ))
        }
        Method::Adaptive => unreachable!("adaptive laws are checked above"),
        Method::Baclns => {
            law.lyapunov_derivative =
                if p.expansion_surely_exceeds(vdot, super::NORMAL_FORM_MAX_TERMS) {
                    vdot
                } else {
                    p.expand_bounded(vdot, super::NORMAL_FORM_MAX_TERMS)
                        .unwrap_or(vdot)
                };
            let last = law.errors[n - 1];
            let kz = p.mul2(gains[n - 1], last);
            let zn = law.z[n - 1];
            let name = p.name(zn).to_string();
            let stmt = format!("d{name}/dt + k{n}*{name} = 0 along the closed loop (the only identity the BaCLNS recursion imposes)");
            Ok(check_identity(
                sys,
                zdots[n - 1],
                kz,
                &[],
                stmt,
                exact_max_nodes,
            ))
        }
    }
}
