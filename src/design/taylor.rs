//! A second lowering of the two recursions: Taylor mode along the flow.
//!
//! The symbolic recursions ([`backstepping`](super::backstepping), [`baclns`](super::baclns))
//! build `α̇_{i−1}` by differentiating the DAG of `α_{i−1}` along the dynamics, so the DAG of
//! `u` is multiplied with every state (about ×1.4 per state for the benchmark's sin chain at
//! n = 6..12, see [`SYMBOLIC_MAX_NODES`](super::SYMBOLIC_MAX_NODES)). This module computes
//! **the same law** (the same function of `x`, `t`, the parameters, the gains and the
//! reference) differently: every quantity of the recursion is carried as a truncated Taylor
//! series in `t` along the open-loop flow,
//!
//! ```text
//! q(t₀ + τ) = q[0] + q[1] τ + q[2] τ² + … + q[K] τ^K,    q[k] = q^(k)(t₀) / k!,
//! ```
//!
//! whose coefficients are expressions ([`ExprId`]s) of the current state. Time derivatives
//! become coefficient shifts (`q̇[k] = (k+1) q[k+1]`), and everything else has the standard
//! O(K²) recurrences of automatic differentiation in Taylor mode (Griewank & Walther,
//! *Evaluating Derivatives*, ch. 13):
//!
//! * a state obeys `x_j[k+1] = F_j[k] / (k+1)` with `F_j = f_j + g_j·x_{j+1}`, which needs only
//!   coefficients `≤ k` of `x_1..x_{j+1}`; `t` is `[t, 1, 0, …]`, parameters and gains are
//!   constants, and an external reference `yr_k` is `[yr_k, yr_{k+1}, yr_{k+2}/2!, …]`;
//! * sums add coefficients, products are Cauchy products, quotients, powers and the spec's
//!   functions have the recurrences documented at [`TaylorFlow`].
//!
//! `α_i` is needed to order `n − i` (the last one, `u = α_n`, at order 0), so `x_j` is needed
//! to order `n − j`: `ẋ_n` — the only derivative involving the input — is never formed
//! (asking for it is an internal error, not a silent use of `u`). The DAG of `u` then grows
//! like `n³` at most, by a factor per state that falls towards 1 (on the sin chain 1 279
//! nodes at n = 12 and 4 639 at n = 20, against the symbolic recursion's 1 709 and 17 301).
//!
//! Coefficients that are exactly zero (the canonical constant `0`, a single node) are skipped
//! in every product, so constant `g_i`, time-constant factors and low-degree polynomial `f_i`
//! cost little; the order-0 coefficient of every expression is the expression itself, so no
//! node is rebuilt at order 0.
//!
//! The recurrences are chosen so that the result is built from the same atoms the symbolic
//! derivative uses (`cos a` for `d sin a`, `1 + tan² a` for `d tan a`, `b^(r−1)` for
//! `d b^r`, and the series of the canonical `g_i^-1` rather than a division by `g_i`, which
//! for `g_i = exp(x1)` would pair the atoms `exp(x1)` and `exp(−x1)`): the randomized
//! identity test of `Pool::decide_zero` can then prove the two lowerings equal in time
//! linear in their DAGs. It cannot when a non-integer power (`sqrt`, `asin`, `acos`,
//! `b^(3/2)`) or a varying exponent is differentiated: it reads `b^(1/2)` as a free atom
//! without `(b^(1/2))² = b`, and the two lowerings group such powers differently (the
//! symbolic law's own certificate fails there for the same reason); those laws agree
//! numerically.
//!
//! The two recursions are here; the evaluator is in `flow` (sources and memoised series)
//! and `recurrences` (one recurrence per kind of node), the series arithmetic in `series`.

mod flow;
mod recurrences;
mod series;

pub use flow::{SeriesError, Source, TaylorFlow};
pub use series::Series;

use super::{not_smooth, Chain};
use crate::error::{Error, Result};
use crate::expr::ExprId;
use crate::system::{Reference, System};

/// The Taylor lowering of a law: the control and the order-0 values of the recursion.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaylorLaw {
    /// The error coordinates, as in [`Law::errors`](super::Law::errors): `z_1..z_n` for
    /// backstepping, `x_1, z_1, …, z_{n−1}` for baclns.
    pub errors: Vec<ExprId>,
    /// The virtual controls, as in [`Law::virtual_controls`](super::Law::virtual_controls):
    /// `α_1..α_{n−1}`, or the paper's `φ_1..φ_{n−1}`.
    pub virtual_controls: Vec<ExprId>,
    /// The control law `u`.
    pub control: ExprId,
}

/// The error for a series that could not be computed, worded like the symbolic design's.
fn lowering_error(sys: &System, e: SeriesError, what: &str) -> Error {
    match e {
        SeriesError::NotSmooth(ns) => not_smooth(sys, ns, what),
        SeriesError::Unavailable { symbol, order } => Error::Internal(format!(
            "the Taylor lowering of {} needed coefficient {order} of {}, which is not available",
            sys.name,
            sys.pool.name(symbol)
        )),
    }
}

/// The series of the reference `y_r` to `order`.
fn reference_series(sys: &mut System, flow: &mut TaylorFlow, order: usize) -> Result<Series> {
    let root = match &sys.reference {
        Reference::Expr(r) => *r,
        Reference::External { yr } => sys.pool.sym(yr[0]),
    };
    flow.series(&mut sys.pool, root, order)
        .map_err(|e| match e {
            SeriesError::NotSmooth(ns) => super::reference_not_smooth(sys, ns),
            other => lowering_error(sys, other, "the reference"),
        })
}

/// The textbook backstepping law in Taylor mode, with its errors and virtual controls.
///
/// With `m_i = n − i` the truncation order of step `i` (1-based):
///
/// ```text
/// z_1 = x_1 − y_r,   z_i = x_i − α_{i−1}                              (to order m_i)
/// α_i = (−k_i z_i − g_{i−1} z_{i−1} − f_i + α̇_{i−1}) / g_i            (to order m_i)
/// ```
///
/// with `α̇_0 = ẏ_r` and `α̇_{i−1}` the coefficient shift of `α_{i−1}` (order `m_i + 1`);
/// `u = α_n[0]`. The result equals [`backstepping::derive`](super::backstepping::derive)'s
/// law as a function; its DAG grows like `n³`.
///
/// # Errors
/// As the symbolic design: [`Error::Invalid`] when a differentiated quantity passes through
/// a non-smooth function.
pub fn backstepping_errors_and_virtuals(sys: &mut System, chain: &Chain) -> Result<TaylorLaw> {
    let n = chain.x.len();
    let mut flow = TaylorFlow::for_chain(sys, chain);
    let gains = super::gain_exprs(sys);
    let yr = reference_series(sys, &mut flow, n)?;
    let mut errors: Vec<ExprId> = Vec::with_capacity(n);
    let mut alphas: Vec<ExprId> = Vec::with_capacity(n);
    // The previous step's error and virtual control (order m + 1) and coefficient g (order m).
    let mut prev: Option<(Series, Series, Option<Series>)> = None;
    for (i, &gain) in gains.iter().enumerate() {
        let m = n - 1 - i;
        let what = format!(
            "the virtual control α{} is differentiated, so the design",
            i + 1
        );
        let p = &mut sys.pool;
        let xi = p.sym(chain.x[i]);
        // 1/g_i is evaluated as the expression the symbolic law divides by (canonical
        // `g_i^-1`, e.g. `exp(-x1)` for `g_i = exp(x1)`), not by the series division
        // recurrence: the result then uses the symbolic law's atoms, which is what lets the
        // identity test prove the two lowerings equal. g_i itself is needed only by the next
        // step's cross term, one order lower.
        let ginv = p.recip(chain.g[i]);
        let step = flow.series(p, xi, m).and_then(|x| {
            let f = flow.series(p, chain.f[i], m)?;
            let ginv = flow.series(p, ginv, m)?;
            let g = match m {
                0 => None,
                _ => Some(flow.series(p, chain.g[i], m - 1)?),
            };
            Ok((x, f, ginv, g))
        });
        let (x, f, ginv, g) = step.map_err(|e| lowering_error(sys, e, &what))?;
        let p = &mut sys.pool;
        let (z, dprev) = match &prev {
            None => (x.sub(p, &yr.truncated(m)), yr.derivative(p).truncated(m)),
            Some((_, alpha, _)) => (x.sub(p, &alpha.truncated(m)), alpha.derivative(p)),
        };
        // The cross term g_{i−1} z_{i−1} (the product truncates to g's order m).
        let cross = match &prev {
            Some((zp, _, Some(gp))) => Some(gp.mul(p, zp)),
            _ => None,
        };
        // −k_i z_i − f_i + α̇_{i−1} − g_{i−1} z_{i−1}, one canonical sum per coefficient.
        let minus_one = p.int(-1);
        let num = Series::new(
            (0..=m)
                .map(|k| {
                    let mut terms = vec![
                        p.mul(&[minus_one, gain, z.coeff(k)]),
                        p.neg(f.coeff(k)),
                        dprev.coeff(k),
                    ];
                    if let Some(c) = &cross {
                        terms.push(p.neg(c.coeff(k)));
                    }
                    p.add(&terms)
                })
                .collect(),
        );
        let alpha = num.mul(p, &ginv);
        errors.push(z.value());
        alphas.push(alpha.value());
        prev = Some((z, alpha, g));
    }
    let control = alphas.pop().expect("n >= 1");
    Ok(TaylorLaw {
        errors,
        virtual_controls: alphas,
        control,
    })
}

/// The textbook backstepping control `u` in Taylor mode; see
/// [`backstepping_errors_and_virtuals`].
///
/// # Errors
/// As [`backstepping_errors_and_virtuals`].
pub fn backstepping_control(sys: &mut System, chain: &Chain) -> Result<ExprId> {
    Ok(backstepping_errors_and_virtuals(sys, chain)?.control)
}

/// The BaCLNS paper's recursion in Taylor mode, with its errors and virtual controls:
///
/// ```text
/// z_0 = x_1,   φ_i = −k_i z_{i−1},   z_i = x_{i+1} − φ_i        (to order 1, z_{n−1} to 0)
/// u = (−k_n z_{n−1} − f_n + φ̇_{n−1}) / g_n                        (at order 0)
/// ```
///
/// Only `φ̇_{n−1}` is differentiated, so every series has order 1 at most (and `x_n` order 0).
///
/// # Errors
/// As [`baclns::derive`](super::baclns::derive): tracking is rejected, and a non-smooth
/// function under `φ̇_{n−1}` is an error.
pub fn baclns_errors_and_virtuals(sys: &mut System, chain: &Chain) -> Result<TaylorLaw> {
    super::baclns::regulation_only(sys)?;
    let n = chain.x.len();
    let mut flow = TaylorFlow::for_chain(sys, chain);
    let gains = super::gain_exprs(sys);
    let what = format!("φ{} is differentiated, so the design", n.saturating_sub(1));
    // errors[0] = z_0 = x_1, errors[i] = z_i; phis[i-1] = φ_i. Orders: 1, except z_{n−1}.
    let order = |i: usize| usize::from(i + 1 < n);
    let mut state = |sys: &mut System, i: usize| -> Result<Series> {
        let p = &mut sys.pool;
        let e = p.sym(chain.x[i]);
        flow.series(p, e, order(i))
            .map_err(|e| lowering_error(sys, e, &what))
    };
    let mut errors: Vec<Series> = vec![state(sys, 0)?];
    let mut phis: Vec<Series> = Vec::with_capacity(n.saturating_sub(1));
    for i in 1..n {
        let x = state(sys, i)?;
        let p = &mut sys.pool;
        let phi = errors[i - 1].scale(p, gains[i - 1]).neg(p);
        errors.push(x.sub(p, &phi.truncated(order(i))));
        phis.push(phi);
    }
    let p = &mut sys.pool;
    let dphi = match phis.last() {
        Some(phi) => phi.derivative(p).value(),
        None => p.zero(),
    };
    let fg = flow
        .series(p, chain.f[n - 1], 0)
        .and_then(|f| Ok((f.value(), flow.series(p, chain.g[n - 1], 0)?.value())));
    let (f, g) = fg.map_err(|e| lowering_error(sys, e, &what))?;
    let p = &mut sys.pool;
    let last = errors[n - 1].value();
    let kz = p.mul2(gains[n - 1], last);
    let nkz = p.neg(kz);
    let nf = p.neg(f);
    let num = p.add(&[nkz, nf, dphi]);
    let control = p.div(num, g);
    Ok(TaylorLaw {
        errors: errors.iter().map(Series::value).collect(),
        virtual_controls: phis.iter().map(Series::value).collect(),
        control,
    })
}

/// The BaCLNS control `u` in Taylor mode; see [`baclns_errors_and_virtuals`].
///
/// # Errors
/// As [`baclns_errors_and_virtuals`].
pub fn baclns_control(sys: &mut System, chain: &Chain) -> Result<ExprId> {
    Ok(baclns_errors_and_virtuals(sys, chain)?.control)
}
