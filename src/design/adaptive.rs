//! Adaptive backstepping with tuning functions (Krstić, Kanellakopoulos, Kokotović, *Nonlinear
//! and Adaptive Control Design*, 1995, ch. 4), for the parametric strict-feedback form
//!
//! ```text
//! ẋ_i = f_i(x̄_i, t) + φ_i(x̄_i, t)ᵀθ + g_i(x̄_i, t) x_{i+1}      (x_{n+1} = u)
//! ```
//!
//! with known `g_i`, one estimate `θ̂_j` per unknown and `Γ = diag(γ_j)`. With
//! `z_1 = x_1 − y_r`, `z_i = x_i − α_{i−1}(x̄_{i−1}, θ̂, t)`:
//!
//! ```text
//! w_i = φ_i − Σ_{k<i} ∂α_{i−1}/∂x_k φ_k                 (w_1 = φ_1)
//! τ_i = τ_{i−1} + w_i z_i                                  (τ_0 = 0)
//! α_i = ( −k_i z_i − g_{i−1} z_{i−1} − f_i − φ_iᵀθ̂ + D_i
//!         + ∂α_{i−1}/∂θ̂ Γ τ_i + Σ_{k=2}^{i−1} z_k ∂α_{k−1}/∂θ̂ Γ w_i ) / g_i
//! u = α_n,   θ̂̇ = Γ τ_n
//! ```
//!
//! where `D_i` is the time derivative of `α_{i−1}` along the *estimated* open-loop flow
//! `ẋ_k = f_k + φ_kᵀθ̂ + g_k x_{k+1}` with `θ̂` held constant (and the reference's
//! derivatives), so that `ż_i = … + w_iᵀ(θ − θ̂) − ∂α_{i−1}/∂θ̂ θ̂̇`. The last two terms of `α_i`
//! are the tuning functions' corrections: `α_i` may use only `τ_i`, and the terms with
//! `τ_n − τ_i` that this leaves in earlier steps are cancelled by the later ones. With
//! `V = ½Σz_i² + ½Σ_j (θ_j − θ̂_j)²/γ_j` this gives `V̇ = −Σ k_i z_i²` for every `θ`; the
//! certificate ([`certificate`](super::certificate)) checks exactly that, with `θ` a symbol.

use super::{not_smooth, reference_derivatives, Chain, Law};
use crate::error::{Error, Location, Result};
use crate::expr::diff::NotSmooth;
use crate::expr::parse::parse_spanned;
use crate::expr::{ExprId, Pool, SymId};
use crate::system::{ident_columns, Method, System};

/// What adaptation adds to a [`Law`]: the unknowns, their estimates, the tuning functions
/// and the update law. Vectors over unknowns follow `[controller] unknown`.
#[derive(Debug, Clone)]
pub struct Adaptation {
    /// The unknown parameters `θ_j` (symbols of parameters of the system).
    pub theta: Vec<SymId>,
    /// The estimates `θ̂_j` (`NAME_hat`), inputs of the law.
    pub estimates: Vec<SymId>,
    /// The adaptation gains `γ_j` (`gamma_NAME`), constants of the law.
    pub gains: Vec<SymId>,
    /// `φ_i` for every equation in chain order: `regressors[i][j] = ∂ẋ_i/∂θ_j`.
    pub regressors: Vec<Vec<ExprId>>,
    /// The tuning functions `τ_1..τ_n`, each one entry per unknown.
    pub tuning: Vec<Vec<ExprId>>,
    /// The update law `θ̂̇_j = γ_j τ_{n,j}`.
    pub update_law: Vec<ExprId>,
    /// The expanded normal form of each update law, when it has at most
    /// [`NORMAL_FORM_MAX_TERMS`](super::NORMAL_FORM_MAX_TERMS) terms (for printing and as an
    /// alternative form for the lowering).
    pub update_law_expanded: Vec<Option<ExprId>>,
}

/// The error for an unknown that breaks the parametric strict-feedback form in the
/// equation of state `j`.
fn form_error(sys: &System, j: usize, column: usize, message: String) -> Error {
    Error::invalid_hint(
        Location::key(&sys.file, format!("dynamics.{}", sys.states[j].name)).at_column(column),
        message,
        "adaptive backstepping needs every equation affine in the unknowns, ẋ_i = f_i + φ_iᵀθ + g_i·x_{i+1}, with φ_i and g_i free of them; declare a new unknown for a product or power of unknowns (e.g. theta2 for theta^2), or make the parameter known",
    )
}

/// How an unknown breaks the form in one equation.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Break {
    /// Its coefficient depends on itself (or differentiating it fails).
    Nonlinear,
    /// Its coefficient depends on another unknown.
    Product(SymId),
    /// Its coefficient depends on the next state of the chain (or the input).
    Multiplies(SymId),
}

/// How `s` breaks the form in `e`, if it does: its coefficient `∂e/∂s` must be free of
/// every unknown and of `next`.
fn breaks(pool: &mut Pool, e: ExprId, s: SymId, unknowns: &[SymId], next: SymId) -> Option<Break> {
    let Ok(d) = pool.diff(e, s) else {
        return Some(Break::Nonlinear);
    };
    if pool.depends_on(d, s) {
        return Some(Break::Nonlinear);
    }
    if let Some(&other) = unknowns.iter().find(|&&m| pool.depends_on(d, m)) {
        return Some(Break::Product(other));
    }
    pool.depends_on(d, next).then_some(Break::Multiplies(next))
}

/// The column of the occurrence of `name` in `src` that breaks the form the way `how`
/// says: each occurrence in turn is renamed to a fresh symbol and its own coefficient
/// tested. The first occurrence when none can be singled out (`theta*theta`).
fn breaking_column(src: &str, name: &str, unknowns: &[&str], next: &str, how: Break) -> usize {
    let columns = ident_columns(src, name);
    let fresh = "baclns_adaptive_probe";
    for &c in &columns {
        let chars: Vec<char> = src.chars().collect();
        let mut renamed: String = chars[..c - 1].iter().collect();
        renamed.push_str(fresh);
        renamed.extend(&chars[c - 1 + name.chars().count()..]);
        let mut pool = Pool::new();
        let Ok(parsed) = parse_spanned(&mut pool, &renamed) else {
            continue;
        };
        let probe = pool.symbol(fresh);
        let syms: Vec<SymId> = unknowns.iter().map(|u| pool.symbol(u)).collect();
        let next = pool.symbol(next);
        let found = breaks(&mut pool, parsed.id, probe, &syms, next);
        let same = match (found, how) {
            (Some(Break::Product(_)), Break::Product(_)) => true,
            (Some(Break::Multiplies(_)), Break::Multiplies(_)) => true,
            (found, how) => found == Some(how),
        };
        if same {
            return c;
        }
    }
    columns.first().copied().unwrap_or(1)
}

/// The smallest subexpression of `e` that depends on both `a` and `b` (for messages).
fn joint_witness(pool: &Pool, e: ExprId, a: SymId, b: SymId) -> Option<ExprId> {
    pool.reachable(&[e])
        .into_iter()
        .find(|&id| pool.depends_on(id, a) && pool.depends_on(id, b))
}

/// Checks the parametric strict-feedback form of `chain`: every equation affine in the
/// unknowns, none multiplying the next state or the input. Returns the regressors
/// `φ_i = ∂ẋ_i/∂θ` in chain order.
///
/// # Errors
/// When an unknown enters nonlinearly or multiplies `x_{i+1}` or `u`: naming the equation,
/// the term and its column.
fn regressors(sys: &mut System, chain: &Chain) -> Result<Vec<Vec<ExprId>>> {
    let n = sys.n();
    let theta: Vec<SymId> = sys
        .unknowns
        .iter()
        .map(|u| sys.parameters[u.param].sym)
        .collect();
    let theta_names: Vec<String> = sys
        .unknowns
        .iter()
        .map(|u| sys.parameters[u.param].name.clone())
        .collect();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let j = chain.order[i];
        let next = if i + 1 < n {
            chain.x[i + 1]
        } else {
            sys.input.sym
        };
        let eq = sys.dynamics[j];
        let mut phi = Vec::with_capacity(theta.len());
        for (m, &th) in theta.iter().enumerate() {
            if let Some(how) = breaks(&mut sys.pool, eq, th, &theta, next) {
                let names: Vec<&str> = theta_names.iter().map(String::as_str).collect();
                let next_name = sys.pool.name(next).to_string();
                let column = breaking_column(
                    &sys.dynamics_source[j],
                    &theta_names[m],
                    &names,
                    &next_name,
                    how,
                );
                let pool = &sys.pool;
                let eq_key = format!("dynamics.{}", sys.states[j].name);
                let message = match how {
                    Break::Nonlinear => {
                        let witness = super::structure::nonaffine_witness(pool, eq, th)
                            .map(|w| format!(" (through {})", pool.display(w)))
                            .unwrap_or_default();
                        format!(
                            "the unknown {} enters {eq_key} nonlinearly{witness}",
                            theta_names[m]
                        )
                    }
                    Break::Product(other) => {
                        let witness = joint_witness(pool, eq, th, other)
                            .map(|w| format!(" (through {})", pool.display(w)))
                            .unwrap_or_default();
                        format!(
                            "the unknowns {} and {} multiply each other in {eq_key}{witness}",
                            theta_names[m],
                            pool.name(other)
                        )
                    }
                    Break::Multiplies(next) => {
                        let witness = joint_witness(pool, eq, th, next)
                            .map(|w| format!(" (through {})", pool.display(w)))
                            .unwrap_or_default();
                        let what = if next == sys.input.sym {
                            format!("the input {next_name}")
                        } else {
                            next_name.clone()
                        };
                        format!(
                            "the unknown {} multiplies {what} in {eq_key}{witness}, but the coefficient of {what} must be known",
                            theta_names[m]
                        )
                    }
                };
                return Err(form_error(sys, j, column, message));
            }
            let d = sys.pool.diff(eq, th).expect("checked by `breaks`");
            phi.push(d);
        }
        out.push(phi);
    }
    Ok(out)
}

/// Runs the tuning-function recursion on a detected chain.
///
/// # Errors
/// When the method has no unknowns, when the system is not in parametric strict-feedback
/// form, or when a virtual control would differentiate a non-smooth function.
pub fn derive(sys: &mut System, chain: Chain) -> Result<Law> {
    if sys.unknowns.is_empty() {
        return Err(Error::invalid_hint(
            Location::key(&sys.file, "controller.unknown"),
            "method \"adaptive\" needs at least one unknown parameter",
            "list the parameters estimated online in [controller] unknown",
        ));
    }
    let phis = regressors(sys, &chain)?;
    let mut warnings = chain.warnings.clone();
    warnings.extend(unknowns_in_no_equation(sys));
    let theta: Vec<SymId> = sys
        .unknowns
        .iter()
        .map(|u| sys.parameters[u.param].sym)
        .collect();
    let hats: Vec<SymId> = sys.unknowns.iter().map(|u| u.estimate.sym).collect();
    let gamma_syms: Vec<SymId> = sys.unknowns.iter().map(|u| u.gain.sym).collect();
    let pcount = theta.len();
    let yr = reference_derivatives(sys)?;
    let time = Some(sys.time);
    let gains = super::gain_exprs(sys);

    // The estimated flow: θ replaced by θ̂ in every equation (θ̂ is held constant in it, so
    // its time derivative is added separately through the tuning functions).
    let hat_exprs: Vec<ExprId> = hats.iter().map(|&h| sys.pool.sym(h)).collect();
    let to_hat: Vec<(SymId, ExprId)> = theta.iter().copied().zip(hat_exprs.clone()).collect();
    let estimated = sys.pool.substitute_many(&sys.dynamics.clone(), &to_hat);
    let flow = super::flow_along(sys, estimated);
    let gamma: Vec<ExprId> = gamma_syms.iter().map(|&g| sys.pool.sym(g)).collect();
    let x: Vec<ExprId> = chain.x.iter().map(|&s| sys.pool.sym(s)).collect();
    // f_i + φ_iᵀθ̂ in chain order: the drift with the estimates.
    let drift_hat: Vec<ExprId> = chain
        .f
        .clone()
        .into_iter()
        .map(|f| sys.pool.substitute(f, &to_hat))
        .collect();

    let inputs = Inputs {
        chain: &chain,
        phis: &phis,
        yr: &yr,
        time,
        flow: &flow,
        gains: &gains,
        gamma: &gamma,
        x: &x,
        drift_hat: &drift_hat,
        hats: &hats,
        pcount,
    };
    let Steps {
        errors,
        mut alphas,
        tuning,
    } = tuning_recursion(sys, &inputs)?;
    let control = alphas.pop().expect("n >= 1");
    let p = &mut sys.pool;
    let last = tuning.last().expect("n >= 1");
    let update_law: Vec<ExprId> = (0..pcount).map(|m| p.mul2(gamma[m], last[m])).collect();
    let update_law_expanded = expanded_update_law(p, &update_law);
    let adaptation = Adaptation {
        theta,
        estimates: hats,
        gains: gamma_syms,
        regressors: phis,
        tuning,
        update_law,
        update_law_expanded,
    };
    let mut law = super::backstepping::assemble(sys, chain, errors, alphas, control, yr);
    law.method = Method::Adaptive;
    law.warnings = warnings;
    law.lyapunov = lyapunov(sys, &law, &adaptation);
    law.adaptation = Some(adaptation);
    Ok(law)
}

/// A warning for every unknown that no equation mentions: its estimate never changes.
fn unknowns_in_no_equation(sys: &System) -> Vec<String> {
    let mut warnings = Vec::new();
    for u in &sys.unknowns {
        let p = &sys.parameters[u.param];
        if !sys.dynamics.iter().any(|&d| sys.pool.depends_on(d, p.sym)) {
            warnings.push(format!(
                "the unknown {} appears in no equation of [dynamics]; its estimate {} never changes",
                p.name, u.estimate.name
            ));
        }
    }
    warnings
}

/// What every step of the tuning-function recursion reads, in chain order; vectors over
/// unknowns follow `[controller] unknown`.
struct Inputs<'a> {
    chain: &'a Chain,
    /// The regressors `φ_i`.
    phis: &'a [Vec<ExprId>],
    /// `y_r` and its derivatives.
    yr: &'a [ExprId],
    time: Option<SymId>,
    /// The estimated open-loop flow (`θ` replaced by `θ̂`).
    flow: &'a [(SymId, ExprId)],
    /// The gains `k_i`.
    gains: &'a [ExprId],
    /// The adaptation gains `γ_j`.
    gamma: &'a [ExprId],
    /// The states `x_i`.
    x: &'a [ExprId],
    /// `f_i + φ_iᵀθ̂`: the drift with the estimates.
    drift_hat: &'a [ExprId],
    /// The estimates `θ̂_j`.
    hats: &'a [SymId],
    /// The number of unknowns.
    pcount: usize,
}

/// What the recursion computes, in chain order.
struct Steps {
    /// The errors `z_i`.
    errors: Vec<ExprId>,
    /// The virtual controls `α_i`, the last one the control `u`.
    alphas: Vec<ExprId>,
    /// The tuning functions `τ_i`.
    tuning: Vec<Vec<ExprId>>,
}

/// The error for a non-smooth function under the derivative of the virtual control `α_i`.
fn alpha_not_smooth(sys: &System, ns: NotSmooth, i: usize) -> Error {
    not_smooth(
        sys,
        ns,
        &format!("the virtual control α{i} is differentiated, so the design"),
    )
}

/// The steps of the module's recursion: `z_i`, `τ_i` and `α_i` for `i = 1..n`.
fn tuning_recursion(sys: &mut System, r: &Inputs) -> Result<Steps> {
    let n = sys.n();
    let pcount = r.pcount;
    let chain = r.chain;
    let mut errors: Vec<ExprId> = Vec::with_capacity(n);
    let mut alphas: Vec<ExprId> = Vec::with_capacity(n);
    // dalpha_dhat[i] = ∂α_{i+1}/∂θ̂ (one entry per unknown), for the tuning corrections.
    let mut dalpha_dhat: Vec<Vec<ExprId>> = Vec::with_capacity(n);
    let mut tuning: Vec<Vec<ExprId>> = Vec::with_capacity(n);
    for i in 0..n {
        // w_i and D_i.
        let (w, d): (Vec<ExprId>, ExprId) = if i == 0 {
            (r.phis[0].clone(), r.yr[1])
        } else {
            regressor_and_derivative(sys, r, alphas[i - 1], i)?
        };
        let p = &mut sys.pool;
        let z = if i == 0 {
            p.sub(r.x[0], r.yr[0])
        } else {
            p.sub(r.x[i], alphas[i - 1])
        };
        errors.push(z);
        let tau: Vec<ExprId> = (0..pcount)
            .map(|m| {
                let wz = p.mul2(w[m], z);
                match tuning.last() {
                    Some(prev) => p.add2(prev[m], wz),
                    None => wz,
                }
            })
            .collect();
        let kz = p.mul2(r.gains[i], z);
        let mut terms = vec![p.neg(kz), p.neg(r.drift_hat[i]), d];
        if i > 0 {
            let cross = p.mul2(chain.g[i - 1], errors[i - 1]);
            terms.push(p.neg(cross));
            // ∂α_{i−1}/∂θ̂ Γ τ_i
            for m in 0..pcount {
                terms.push(p.mul(&[dalpha_dhat[i - 1][m], r.gamma[m], tau[m]]));
            }
            // Σ_{k=2}^{i−1} z_k ∂α_{k−1}/∂θ̂ Γ w_i (1-based), i.e. errors[1..i) here.
            for k in 1..i {
                for m in 0..pcount {
                    terms.push(p.mul(&[errors[k], dalpha_dhat[k - 1][m], r.gamma[m], w[m]]));
                }
            }
        }
        let num = p.add(&terms);
        let alpha = p.div(num, chain.g[i]);
        if i + 1 < n {
            let mut partials = Vec::with_capacity(pcount);
            for &h in r.hats {
                let dh = sys
                    .pool
                    .diff(alpha, h)
                    .map_err(|ns| alpha_not_smooth(sys, ns, i))?;
                partials.push(dh);
            }
            dalpha_dhat.push(partials);
        }
        alphas.push(alpha);
        tuning.push(tau);
    }
    Ok(Steps {
        errors,
        alphas,
        tuning,
    })
}

/// `w_i = φ_i − Σ_{k<i} ∂α_{i−1}/∂x_k φ_k` and `D_i`, the time derivative of
/// `a = α_{i−1}` along the estimated flow, for a step `i ≥ 1` (0-based).
fn regressor_and_derivative(
    sys: &mut System,
    r: &Inputs,
    a: ExprId,
    i: usize,
) -> Result<(Vec<ExprId>, ExprId)> {
    let d = sys
        .pool
        .time_derivative(a, r.time, r.flow)
        .map_err(|ns| alpha_not_smooth(sys, ns, i))?;
    let mut partials = Vec::with_capacity(i);
    for &xk in &r.chain.x[..i] {
        let dk = sys
            .pool
            .diff(a, xk)
            .map_err(|ns| alpha_not_smooth(sys, ns, i))?;
        partials.push(dk);
    }
    let p = &mut sys.pool;
    let w = (0..r.pcount)
        .map(|m| {
            let mut terms = vec![r.phis[i][m]];
            for (k, &dk) in partials.iter().enumerate() {
                let t = p.mul2(dk, r.phis[k][m]);
                terms.push(p.neg(t));
            }
            p.add(&terms)
        })
        .collect();
    Ok((w, d))
}

/// The expanded normal form of each update law, where it fits.
fn expanded_update_law(p: &mut Pool, update_law: &[ExprId]) -> Vec<Option<ExprId>> {
    update_law
        .iter()
        .map(|&e| {
            // As for the control law: skip expansions that cannot fit without trying them.
            let fits = p.expanded_terms_bound(e) <= super::NORMAL_FORM_MAX_TERMS.saturating_mul(4)
                && !p.expansion_surely_exceeds(e, super::NORMAL_FORM_MAX_TERMS);
            fits.then(|| p.expand_bounded(e, super::NORMAL_FORM_MAX_TERMS).ok())
                .flatten()
        })
        .collect()
}

/// `V = ½Σz_i² + ½Σ_j (θ_j − θ̂_j)²/γ_j` in the symbols `z`, `θ`, `θ̂` and `γ`.
fn lyapunov(sys: &mut System, law: &Law, a: &Adaptation) -> ExprId {
    let p = &mut sys.pool;
    let half = p.frac(1, 2);
    let mut terms = vec![law.lyapunov];
    for m in 0..a.theta.len() {
        let th = p.sym(a.theta[m]);
        let hat = p.sym(a.estimates[m]);
        let err = p.sub(th, hat);
        let sq = p.powi(err, 2);
        let g = p.sym(a.gains[m]);
        let over = p.div(sq, g);
        terms.push(p.mul2(half, over));
    }
    p.add(&terms)
}

/// The certificate's check: `V̇ + Σ k_i z_i² ≡ 0` along plant and estimator, for symbolic
/// `θ`. Returns `(lhs, rhs, scale)` for the identity test: `lhs = V̇`, `rhs = Σ k_i z_i²`,
/// `scale` the terms whose magnitudes measure the residual.
///
/// # Errors
/// When a derivative needs a non-smooth function.
pub(super) fn closed_loop_identity(
    sys: &mut System,
    law: &Law,
) -> Result<(ExprId, ExprId, Vec<ExprId>)> {
    let a = law
        .adaptation
        .as_ref()
        .expect("an adaptive law carries its adaptation");
    let u = sys.input.sym;
    let time = Some(sys.time);
    let closed: Vec<ExprId> = sys
        .pool
        .substitute_many(&sys.dynamics.clone(), &[(u, law.control)]);
    let mut flow = super::flow_along(sys, closed);
    // The estimator is part of the closed loop: θ̂_j → θ̂̇_j.
    flow.extend(
        a.estimates
            .iter()
            .copied()
            .zip(a.update_law.iter().copied()),
    );
    let mut scale = Vec::new();
    let mut vdot_terms = Vec::new();
    for &z in &law.errors {
        let d = sys
            .pool
            .time_derivative(z, time, &flow)
            .map_err(|ns| not_smooth(sys, ns, "the certificate (V̇ along the closed loop)"))?;
        let zz = sys.pool.mul2(z, d);
        scale.push(zz);
        vdot_terms.push(zz);
    }
    let p = &mut sys.pool;
    for m in 0..a.theta.len() {
        // d/dt ½(θ − θ̂)²/γ = −(θ − θ̂) θ̂̇ / γ
        let th = p.sym(a.theta[m]);
        let hat = p.sym(a.estimates[m]);
        let err = p.sub(th, hat);
        let g = p.sym(a.gains[m]);
        let prod = p.mul2(err, a.update_law[m]);
        let over = p.div(prod, g);
        let term = p.neg(over);
        scale.push(term);
        vdot_terms.push(term);
    }
    let vdot = p.add(&vdot_terms);
    let kz2: Vec<ExprId> = law
        .errors
        .iter()
        .zip(&sys.gains)
        .map(|(&z, k)| {
            let z2 = p.powi(z, 2);
            let k = p.sym(k.sym);
            p.mul2(k, z2)
        })
        .collect();
    let rhs = p.add(&kz2);
    Ok((vdot, rhs, scale))
}
