//! Control design: from a validated [`System`] to a certified [`Law`].
//!
//! [`derive()`] finds the strict-feedback chain ([`structure::Chain`]), runs the chosen
//! recursion ([`backstepping`] or [`baclns`]) and checks the result
//! ([`certificate::Certificate`]). A backstepping law whose certificate fails is a bug and
//! is returned as [`Error::Internal`], never silently.

pub mod adaptive;
pub mod backstepping;
pub mod baclns;
pub mod certificate;
pub mod interval;
pub mod linearization;
pub mod sampled;
pub mod structure;
pub mod taylor;
pub mod text;

use crate::error::{Error, Location, Result};
use crate::expr::{diff::NotSmooth, ExprId, Node, SymId};
use crate::system::{Method, Reference, System};

pub use certificate::Certificate;
pub use structure::Chain;

/// The largest normal form (in terms) that is computed for printing and comparison; beyond
/// it the law is kept only as a DAG.
pub const NORMAL_FORM_MAX_TERMS: usize = 5_000;

/// A derived control law with everything needed to print, check and generate it.
#[derive(Debug, Clone)]
pub struct Law {
    /// The method that produced it.
    pub method: Method,
    /// The strict-feedback decomposition, in chain order.
    pub chain: Chain,
    /// The error coordinates `z_1..z_n` as functions of the state (and of `t`, `yr*`).
    /// For `baclns` these are `x_1, z_1, …, z_{n-1}` of the paper.
    pub errors: Vec<ExprId>,
    /// The virtual controls `α_1..α_{n-1}` (the paper's `φ_i` for `baclns`).
    pub virtual_controls: Vec<ExprId>,
    /// The control law `u` as a DAG (shared subexpressions are single nodes).
    pub control: ExprId,
    /// The expanded normal form of `u`, when it has at most [`NORMAL_FORM_MAX_TERMS`] terms.
    pub control_expanded: Option<ExprId>,
    /// The error symbols `z1..zn` used to state `V` and `V̇`.
    pub z: Vec<SymId>,
    /// `V = ½ Σ z_i²` in the symbols `z`.
    pub lyapunov: ExprId,
    /// `V̇` along the closed loop: `-Σ k_i z_i²` in the symbols `z` for backstepping; for
    /// `baclns`, the actual derivative in state coordinates (normal form when small, else DAG).
    pub lyapunov_derivative: ExprId,
    /// What was checked about the law.
    pub certificate: Certificate,
    /// The time derivatives of the reference used by the law: `y_r, ẏ_r, …, y_r^(n)`.
    pub reference_derivatives: Vec<ExprId>,
    /// Non-fatal findings (a coefficient that can vanish, …).
    pub warnings: Vec<String>,
    /// The closed loop linearized at the origin, for time-invariant regulation laws.
    pub linearization: Option<linearization::Linearization>,
    /// Wall-clock milliseconds spent on the certificate (reported by the benchmark).
    pub certificate_ms: f64,
    /// The same control law built by the Taylor-mode construction ([`taylor`]): an equal
    /// function whose DAG grows like `n³`, offered to the lowering selection of code
    /// generation and simulation. `None` when that construction failed.
    pub control_taylor: Option<ExprId>,
    /// Why the symbolic recursion was not run to the end, when it was stopped as too large
    /// ([`SYMBOLIC_MAX_NODES`]): then `errors`, `virtual_controls` and `control` are the
    /// Taylor-mode construction's (and `control_taylor` is `control`).
    pub symbolic_skipped: Option<String>,
    /// The expanded normal form of each plant equation, where it is small and differs
    /// from the equation ([`DYNAMICS_EXPANSION_MAX_TERMS`]), offered to the lowering with
    /// the equation itself: one entry per state.
    pub dynamics_expanded: Vec<Option<ExprId>>,
    /// The estimates, tuning functions and update law of an adaptive law (`None` for the
    /// other methods).
    pub adaptation: Option<adaptive::Adaptation>,
}

/// Bound on the expanded form of a plant equation offered to the lowering.
pub const DYNAMICS_EXPANSION_MAX_TERMS: usize = 200;

/// The largest virtual control (in DAG nodes) the symbolic backstepping recursion builds;
/// beyond it the law is the Taylor-mode construction's. On the benchmark chains the symbolic
/// DAG grows by a factor per state that slowly shrinks: about ×1.4 for the sin chain at
/// n = 6..12 (`u` has 1 709 nodes at n = 12) and ×1.3 near n = 20, less for the square chain
/// (×1.3 at n = 6..12, 873 nodes at n = 12). So this builds the sin chain up to n = 20 (at
/// n = 21, `α20` has 17 302 nodes) and the square chain far beyond n = 24 (under 5 000 nodes
/// there). Where it stops the sin chain, the Taylor-mode `u` is already a quarter of the
/// symbolic one (4 639 against 17 301 nodes at n = 20), so the symbolic law would not be
/// the cheaper lowering.
pub const SYMBOLIC_MAX_NODES: usize = 16_000;

/// The flow used for time derivatives along the dynamics: every chain state with its
/// equation, and `yr_k → yr_{k+1}` for an external reference.
pub(crate) fn open_loop_flow(sys: &mut System) -> Vec<(SymId, ExprId)> {
    let dynamics = sys.dynamics.clone();
    flow_along(sys, dynamics)
}

/// [`open_loop_flow`] with other state equations, `dynamics[i]` for state `i` (the closed
/// loop's, for the certificate), so both derivatives see the reference alike.
pub(crate) fn flow_along(sys: &mut System, dynamics: Vec<ExprId>) -> Vec<(SymId, ExprId)> {
    let mut flow: Vec<(SymId, ExprId)> = sys.states.iter().map(|s| s.sym).zip(dynamics).collect();
    if let Reference::External { yr } = &sys.reference {
        for k in 0..yr.len() - 1 {
            let next = sys.pool.sym(yr[k + 1]);
            flow.push((yr[k], next));
        }
    }
    flow
}

/// The error for a derivative that passes through a non-smooth function.
pub(crate) fn not_smooth(sys: &System, ns: NotSmooth, what: &str) -> Error {
    // Name the equation whose expression holds the call, when one does.
    let holder = sys
        .dynamics
        .iter()
        .position(|&d| sys.pool.reachable(&[d]).binary_search(&ns.call).is_ok());
    let key = holder.map_or_else(
        || "controller".to_string(),
        |j| format!("dynamics.{}", sys.states[j].name),
    );
    Error::invalid_hint(
        Location::key(&sys.file, key),
        format!(
            "{what} must differentiate {}, but {} is not smooth",
            sys.pool.display(ns.call),
            ns.func.name()
        ),
        "abs, min, max and sign may appear only where the design does not differentiate them: in the last equation's drift, or replace them by smooth approximations such as sqrt(x^2 + eps)",
    )
}

/// A fractional power (`sqrt(b)`, `b^(1/3)`) is not smooth where its base vanishes, like
/// `abs`: its derivative divides by the base. The design differentiates every equation but
/// the last, so there a fractional power of a base that is 0 at the origin (every state 0,
/// `t = 0`, nominal parameters) is refused the way `abs` is: `sqrt(x1^2)` would give a law
/// that is NaN at its own equilibrium.
fn smooth_at_the_origin(sys: &System, chain: &Chain) -> Result<()> {
    let pool = &sys.pool;
    let mut env = vec![f64::NAN; pool.symbol_count()];
    for s in &sys.states {
        env[s.sym.index()] = 0.0;
    }
    env[sys.time.index()] = 0.0;
    for (sym, value) in sys.constant_values() {
        env[sym.index()] = value;
    }
    let n = chain.order.len();
    for &j in &chain.order[..n.saturating_sub(1)] {
        for id in pool.reachable(&[sys.dynamics[j]]) {
            let Node::Pow(base, exp) = &pool[id] else {
                continue;
            };
            let fractional = pool.as_num(*exp).is_some_and(|r| !r.is_integer());
            if fractional && pool.eval(*base, &env) == 0.0 {
                return Err(Error::invalid_hint(
                    Location::key(&sys.file, format!("dynamics.{}", sys.states[j].name)),
                    format!(
                        "the design must differentiate {}, which is not smooth where {} = 0, as at the origin",
                        pool.display(id),
                        pool.display(*base)
                    ),
                    "like abs, a root (or another fractional power) of an expression that vanishes at the origin may appear only in the last equation's drift; use a smooth form such as sqrt(x^2 + eps) or x itself",
                ));
            }
        }
    }
    Ok(())
}

/// The names of the error symbols `z1..zn`, with another prefix when a name of the system
/// would clash with them (so `V = ½Σz_i²` never aliases a state called `z1`).
pub(crate) fn error_symbols(sys: &mut System) -> Vec<SymId> {
    let n = sys.n();
    let taken = |name: &str, sys: &System| {
        sys.states.iter().any(|s| s.name == name)
            || sys.input.name == name
            || sys.parameters.iter().any(|p| p.name == name)
            || matches!(&sys.reference, Reference::External { yr } if yr.iter().any(|s| sys.pool.name(*s) == name))
    };
    let prefix = ["z", "zeta", "err", "z_err"]
        .into_iter()
        .find(|p| (1..=n).all(|i| !taken(&format!("{p}{i}"), sys)))
        .unwrap_or("z_backstepping_error");
    (1..=n)
        .map(|i| sys.pool.symbol(&format!("{prefix}{i}")))
        .collect()
}

/// The error for a reference whose time derivatives pass through a non-smooth function,
/// the same from both constructions of the law.
pub(crate) fn reference_not_smooth(sys: &System, ns: NotSmooth) -> Error {
    Error::invalid(
        Location::key(&sys.file, "controller.reference"),
        format!(
            "the design must differentiate {}, but {} is not smooth",
            sys.pool.display(ns.call),
            ns.func.name()
        ),
    )
}

/// The reference and its first `n` time derivatives.
pub(crate) fn reference_derivatives(sys: &mut System) -> Result<Vec<ExprId>> {
    let n = sys.n();
    match sys.reference.clone() {
        Reference::External { yr } => Ok(yr.iter().map(|&s| sys.pool.sym(s)).collect()),
        Reference::Expr(r) => {
            let mut out = vec![r];
            let t = sys.time;
            for _ in 0..n {
                let last = *out.last().expect("starts with y_r");
                let d = sys
                    .pool
                    .diff(last, t)
                    .map_err(|ns| reference_not_smooth(sys, ns))?;
                out.push(d);
            }
            Ok(out)
        }
    }
}

/// Derives the law of the system's own `[controller] method`.
///
/// # Errors
/// [`Error::Invalid`] when the system is not in strict-feedback form or the design would
/// have to differentiate a non-smooth function; [`Error::Internal`] when a certificate fails.
pub fn derive(sys: &mut System) -> Result<Law> {
    let m = sys.method;
    derive_with(sys, m)
}

/// Derives the law with an explicit method (overriding the file's).
///
/// # Errors
/// As for [`derive()`].
pub fn derive_with(sys: &mut System, method: Method) -> Result<Law> {
    let chain = Chain::detect(sys)?;
    smooth_at_the_origin(sys, &chain)?;
    let mut law = match method {
        Method::Backstepping => {
            match backstepping::derive_bounded(sys, chain.clone(), SYMBOLIC_MAX_NODES)? {
                Ok(law) => law,
                Err(stopped) => {
                    let t = taylor::backstepping_errors_and_virtuals(sys, &chain)?;
                    let yr = reference_derivatives(sys)?;
                    let mut law = backstepping::assemble(
                        sys,
                        chain.clone(),
                        t.errors,
                        t.virtual_controls,
                        t.control,
                        yr,
                    );
                    law.control_taylor = Some(t.control);
                    law.symbolic_skipped = Some(stopped.to_string());
                    law
                }
            }
        }
        Method::Baclns => baclns::derive(sys, chain.clone())?,
        // The Taylor-mode construction does not cover the tuning functions: adaptive laws
        // are symbolic only (their size is measured in docs/benchmarks.md).
        Method::Adaptive => adaptive::derive(sys, chain.clone())?,
    };
    // The bound skips expansions that cannot fit without trying them (they cost most of the
    // derivation time of long chains); 4x leaves room for cancellation.
    // `expansion_surely_exceeds` then answers, without building anything, most of the
    // attempts that pass the bound but would be abandoned.
    let fits = sys.pool.expanded_terms_bound(law.control)
        <= NORMAL_FORM_MAX_TERMS.saturating_mul(4)
        && !sys
            .pool
            .expansion_surely_exceeds(law.control, NORMAL_FORM_MAX_TERMS);
    law.control_expanded = if fits {
        sys.pool
            .expand_bounded(law.control, NORMAL_FORM_MAX_TERMS)
            .ok()
    } else {
        None
    };
    let start = std::time::Instant::now();
    law.certificate = certificate::check(sys, &mut law)?;
    law.certificate_ms = start.elapsed().as_secs_f64() * 1e3;
    law.linearization = linearization::at_origin(sys, &law);
    if let Some(lin) = &law.linearization {
        if lin.unstable_count() > 0 {
            let hint = match method {
                Method::Baclns => " (the BaCLNS recursion does not guarantee stability; method = \"backstepping\" does)",
                Method::Backstepping | Method::Adaptive => "",
            };
            law.warnings.push(format!(
                "the closed loop is unstable at the origin: its linearization has eigenvalues {}{hint}",
                lin.eigenvalues_text()
            ));
        }
    }
    // Built last, so the nodes it adds cannot change anything above.
    if law.control_taylor.is_none() {
        let t = match method {
            Method::Backstepping => taylor::backstepping_control(sys, &chain).ok(),
            Method::Baclns => taylor::baclns_control(sys, &chain).ok(),
            Method::Adaptive => None,
        };
        law.control_taylor = t;
    }
    // After everything above, so the nodes it adds cannot change the law.
    law.dynamics_expanded = sys
        .dynamics
        .clone()
        .into_iter()
        .map(|d| {
            sys.pool
                .expand_bounded(d, DYNAMICS_EXPANSION_MAX_TERMS)
                .ok()
                .filter(|&e| e != d)
        })
        .collect();
    if matches!(method, Method::Backstepping | Method::Adaptive) && !law.certificate.holds() {
        return Err(Error::Internal(format!(
            "the {} law of {} failed its Lyapunov certificate: {}",
            method.name(),
            sys.name,
            law.certificate.summary()
        )));
    }
    Ok(law)
}

/// The gains `k_1..k_n` as expressions of the system's pool.
fn gain_exprs(sys: &mut System) -> Vec<ExprId> {
    let syms: Vec<_> = sys.gains.iter().map(|g| g.sym).collect();
    syms.into_iter().map(|s| sys.pool.sym(s)).collect()
}
