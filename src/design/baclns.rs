//! The recursion of the BaCLNS paper and package, kept exact to reproduce that paper's laws.
//!
//! ```text
//! φ_1 = −k_1 x_1,   z_i = x_{i+1} − φ_i,   φ_i = −k_i z_{i−1}   (i = 2..n−1)
//! u solves ż_{n−1} + k_n z_{n−1} = 0, i.e. u = (−k_n z_{n−1} − f_n + φ̇_{n−1}) / g_n
//! ```
//!
//! Writing `z_0 = x_1` makes `φ_1 = −k_1 z_0` the first case of the general rule, and extends
//! the recursion to `n = 1` (`u = (−k_1 x_1 − f_1)/g_1`), where the BaCLNS package crashes.
//! The recursion cancels only `f_n`, has no cross term and ignores `g_1..g_{n−1}`, so it can
//! destabilise systems the textbook method stabilises; it is also regulation-only.

use super::{not_smooth, open_loop_flow, Certificate, Chain, Law};
use crate::error::{Error, Location, Result};
use crate::expr::ExprId;
use crate::system::{Method, Reference, System};

/// Rejects a tracking reference, for both constructions of the paper's recursion (the
/// symbolic one here and [`taylor`](super::taylor)'s), so they fail alike.
///
/// # Errors
/// When the system asks for tracking: the paper's recursion regulates to the origin only.
pub(super) fn regulation_only(sys: &System) -> Result<()> {
    let tracking = match &sys.reference {
        Reference::Expr(r) => !sys.pool.is_zero(*r),
        Reference::External { .. } => true,
    };
    if tracking {
        return Err(Error::invalid_hint(
            Location::key(&sys.file, "controller.reference"),
            "method \"baclns\" reproduces the BaCLNS paper, whose recursion only regulates to the origin",
            "use method = \"backstepping\" for tracking, or remove the reference",
        ));
    }
    Ok(())
}

/// Runs the paper's recursion on a detected chain.
///
/// # Errors
/// When the system asks for tracking (the paper's recursion regulates to the origin only), or
/// when `φ̇_{n−1}` would differentiate a non-smooth function.
pub fn derive(sys: &mut System, chain: Chain) -> Result<Law> {
    regulation_only(sys)?;
    let n = sys.n();
    let flow = open_loop_flow(sys);
    let time = Some(sys.time);
    let gains = super::gain_exprs(sys);
    let x: Vec<ExprId> = chain.x.iter().map(|&s| sys.pool.sym(s)).collect();

    // errors[0] = z_0 = x_1, errors[i] = z_i; phis[i-1] = φ_i.
    let mut errors: Vec<ExprId> = vec![x[0]];
    let mut phis: Vec<ExprId> = Vec::with_capacity(n.saturating_sub(1));
    for i in 1..n {
        let p = &mut sys.pool;
        let kz = p.mul2(gains[i - 1], errors[i - 1]);
        let phi = p.neg(kz);
        phis.push(phi);
        errors.push(p.sub(x[i], phi));
    }
    let dphi = match phis.last() {
        Some(&phi) => match sys.pool.time_derivative(phi, time, &flow) {
            Ok(d) => d,
            Err(ns) => {
                return Err(not_smooth(
                    sys,
                    ns,
                    &format!("φ{} is differentiated, so the design", n - 1),
                ))
            }
        },
        None => sys.pool.zero(),
    };
    let p = &mut sys.pool;
    let last = errors[n - 1];
    let kz = p.mul2(gains[n - 1], last);
    let nkz = p.neg(kz);
    let nf = p.neg(chain.f[n - 1]);
    let num = p.add(&[nkz, nf, dphi]);
    let control = p.div(num, chain.g[n - 1]);

    let z = super::error_symbols(sys);
    let p = &mut sys.pool;
    let half = p.frac(1, 2);
    // V = ½(x_1² + Σ z_i²), stated in the state coordinates like the V̇ reported with it
    // (the recursion gives no identity that would make a form in z meaningful).
    let v_terms: Vec<ExprId> = errors
        .iter()
        .map(|&e| {
            let e2 = p.powi(e, 2);
            p.mul2(half, e2)
        })
        .collect();
    let v = p.add(&v_terms);
    let lyapunov = p
        .expand_bounded(v, super::NORMAL_FORM_MAX_TERMS)
        .unwrap_or(v);
    let placeholder = p.zero();
    Ok(Law {
        method: Method::Baclns,
        warnings: chain.warnings.clone(),
        chain,
        errors,
        virtual_controls: phis,
        control,
        control_expanded: None,
        z,
        lyapunov,
        // Filled in by the certificate check, which computes the actual V̇.
        lyapunov_derivative: placeholder,
        certificate: Certificate::default(),
        certificate_ms: 0.0,
        linearization: None,
        reference_derivatives: vec![p.zero()],
        control_taylor: None,
        symbolic_skipped: None,
        dynamics_expanded: Vec::new(),
        adaptation: None,
    })
}
