//! The textbook backstepping recursion for strict-feedback systems.
//!
//! With `z_1 = x_1 − y_r` and `z_i = x_i − α_{i−1}`:
//!
//! ```text
//! α_1 = (−k_1 z_1 − f_1 + ẏ_r) / g_1
//! α_i = (−k_i z_i − g_{i−1} z_{i−1} − f_i + α̇_{i−1}) / g_i      (i = 2..n)
//! u   = α_n
//! ```
//!
//! where `α̇_{i−1}` is the time derivative along the open-loop dynamics (it never involves `u`)
//! including the reference's derivatives. Then `V = ½ Σ z_i²` has `V̇ = −Σ k_i z_i²` along the
//! closed loop: the cross term `−g_{i−1} z_{i−1}` cancels the coupling `g_{i−1} z_{i−1} z_i`
//! left by the previous step.

use super::{not_smooth, open_loop_flow, reference_derivatives, Certificate, Chain, Law};
use crate::error::Result;
use crate::expr::ExprId;
use crate::system::{Method, System};

/// The symbolic recursion stopped because a virtual control outgrew its node budget.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TooLarge {
    /// The step `i` whose `α_i` was too large (1-based).
    pub step: usize,
    /// The DAG size of that `α_i`.
    pub nodes: usize,
    /// The budget it exceeded.
    pub limit: usize,
}

impl std::fmt::Display for TooLarge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the symbolic recursion was stopped at α{} with {} DAG nodes (limit {}); every further step would enlarge it",
            self.step, self.nodes, self.limit
        )
    }
}

/// Runs the recursion on a detected chain.
///
/// # Errors
/// When an `α̇_{i−1}` would differentiate a non-smooth function.
pub fn derive(sys: &mut System, chain: Chain) -> Result<Law> {
    Ok(derive_bounded(sys, chain, usize::MAX)?.expect("an unbounded recursion runs to the end"))
}

/// Runs the recursion while every virtual control `α_1..α_{n−1}` has at most `max_nodes`
/// DAG nodes; `Ok(Err(_))` says where it stopped (the virtual controls are then left in
/// the pool, unused).
///
/// # Errors
/// As [`derive()`].
pub fn derive_bounded(
    sys: &mut System,
    chain: Chain,
    max_nodes: usize,
) -> Result<std::result::Result<Law, TooLarge>> {
    let n = sys.n();
    let yr = reference_derivatives(sys)?;
    let flow = open_loop_flow(sys);
    let time = Some(sys.time);
    let gains = super::gain_exprs(sys);
    let x: Vec<ExprId> = chain.x.iter().map(|&s| sys.pool.sym(s)).collect();
    let mut errors: Vec<ExprId> = Vec::with_capacity(n);
    let mut alphas: Vec<ExprId> = Vec::with_capacity(n);
    for i in 0..n {
        let dprev = if i == 0 {
            yr[1]
        } else {
            sys.pool
                .time_derivative(alphas[i - 1], time, &flow)
                .map_err(|ns| {
                    not_smooth(
                        sys,
                        ns,
                        &format!("the virtual control α{i} is differentiated, so the design"),
                    )
                })?
        };
        let p = &mut sys.pool;
        let z = if i == 0 {
            p.sub(x[0], yr[0])
        } else {
            p.sub(x[i], alphas[i - 1])
        };
        errors.push(z);
        let kz = p.mul2(gains[i], z);
        let mut terms = vec![p.neg(kz), p.neg(chain.f[i]), dprev];
        if i > 0 {
            let cross = p.mul2(chain.g[i - 1], errors[i - 1]);
            terms.push(p.neg(cross));
        }
        let num = p.add(&terms);
        let alpha = p.div(num, chain.g[i]);
        if i + 1 < n && max_nodes < usize::MAX {
            let nodes = p.dag_size(&[alpha]);
            if nodes > max_nodes {
                return Ok(Err(TooLarge {
                    step: i + 1,
                    nodes,
                    limit: max_nodes,
                }));
            }
        }
        alphas.push(alpha);
    }
    let control = alphas.pop().expect("n >= 1");
    Ok(Ok(assemble(sys, chain, errors, alphas, control, yr)))
}

/// The backstepping [`Law`] of a chain from its errors, virtual controls and control
/// (from either construction), with `V = ½Σz_i²` and `V̇ = −Σk_i z_i²` in the symbols `z`.
pub(crate) fn assemble(
    sys: &mut System,
    chain: Chain,
    errors: Vec<ExprId>,
    alphas: Vec<ExprId>,
    control: ExprId,
    yr: Vec<ExprId>,
) -> Law {
    let n = sys.n();
    let gains = super::gain_exprs(sys);
    let z = super::error_symbols(sys);
    let p = &mut sys.pool;
    let half = p.frac(1, 2);
    let mut v_terms = Vec::with_capacity(n);
    let mut vdot_terms = Vec::with_capacity(n);
    for i in 0..n {
        let zi = p.sym(z[i]);
        let z2 = p.powi(zi, 2);
        v_terms.push(p.mul2(half, z2));
        let kz2 = p.mul2(gains[i], z2);
        vdot_terms.push(p.neg(kz2));
    }
    let lyapunov = p.add(&v_terms);
    let lyapunov_derivative = p.add(&vdot_terms);
    Law {
        method: Method::Backstepping,
        warnings: chain.warnings.clone(),
        chain,
        errors,
        virtual_controls: alphas,
        control,
        control_expanded: None,
        z,
        lyapunov,
        lyapunov_derivative,
        certificate: Certificate::default(),
        certificate_ms: 0.0,
        linearization: None,
        reference_derivatives: yr,
        control_taylor: None,
        symbolic_skipped: None,
        dynamics_expanded: Vec::new(),
        adaptation: None,
    }
}
