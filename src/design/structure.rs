//! Structure detection: input affinity and the strict-feedback chain.
//!
//! The chain is `ẋ_i = f_i(x_1..x_i, t) + g_i(x_1..x_i, t) x_{i+1}` for `i < n` and
//! `ẋ_n = f_n(x, t) + g_n(x, t) u`. The order of `states` in the file need not be the chain
//! order; if it is one, it is kept.

use crate::error::{Error, Location, Result};
use crate::expr::{ExprId, Node, Pool, SymId};
use crate::system::{Assumption, Comparison, Reference, System};

use super::interval::Interval;

/// The strict-feedback decomposition of a system, in chain order.
#[derive(Debug, Clone)]
pub struct Chain {
    /// `order[i]` is the index in `System::states` of the i-th state of the chain.
    pub order: Vec<usize>,
    /// The chain's state symbols, `x_1..x_n`.
    pub x: Vec<SymId>,
    /// `f_i`: the drift of the i-th equation (the equation with `x_{i+1}` or `u` set to 0).
    pub f: Vec<ExprId>,
    /// `g_i`: the coefficient of `x_{i+1}` (of `u` for `i = n`).
    pub g: Vec<ExprId>,
    /// Warnings, e.g. a `g_i` that can vanish.
    pub warnings: Vec<String>,
}

/// The names of the states `order` indexes, in that order: the one spelling of a chain in
/// the messages here and in the reports ([`report`](crate::design::report)).
pub(crate) fn state_names<'a>(sys: &'a System, order: &[usize]) -> Vec<&'a str> {
    order.iter().map(|&j| sys.states[j].name.as_str()).collect()
}

/// `dynamics.<state j>` at the column where `name` first occurs in the equation as
/// written: structure errors point at the symbol that breaks the rule.
fn at_symbol(sys: &System, j: usize, name: &str) -> Location {
    let loc = Location::key(&sys.file, format!("dynamics.{}", sys.states[j].name));
    let mut scratch = crate::expr::Pool::new();
    let column = crate::expr::parse::parse_spanned(&mut scratch, &sys.dynamics_source[j])
        .ok()
        .and_then(|p| p.idents.iter().find(|i| i.name == name).map(|i| i.column));
    match column {
        Some(c) => loc.at_column(c),
        None => loc,
    }
}

/// Names a list of chain states the way the spec's messages do (`x1..x3`, `x1 and x2`, `x1`).
fn name_range(names: &[&str]) -> String {
    match names {
        [] => String::new(),
        [a] => (*a).to_string(),
        [a, b] => format!("{a} and {b}"),
        [a, .., z] => format!("{a}..{z}"),
    }
}

/// The smallest subexpression through which `s` enters `e` non-affinely: a function call or a
/// power (other than `s^1`) with `s` inside, or a product of two factors depending on `s`.
pub(crate) fn nonaffine_witness(pool: &Pool, e: ExprId, s: SymId) -> Option<ExprId> {
    let nodes = pool.reachable(&[e]);
    let mut dep = std::collections::HashSet::new();
    for &id in &nodes {
        let d = match &pool[id] {
            Node::Sym(x) => *x == s,
            _ => pool.children(id).iter().any(|c| dep.contains(c)),
        };
        if d {
            dep.insert(id);
        }
    }
    nodes.into_iter().find(|&id| match &pool[id] {
        Node::Call(_, args) => args.iter().any(|a| dep.contains(a)),
        Node::Pow(b, x) => dep.contains(b) || dep.contains(x),
        Node::Mul(fs) => fs.iter().filter(|f| dep.contains(*f)).count() > 1,
        _ => false,
    })
}

/// Why `g` (a coefficient the expansion test found not identically zero) vanishes
/// everywhere all the same, if it does: at the nominal parameter values (`a*x2` with
/// `a = 0`), decided by the identity test the certificate uses
/// ([`Pool::decide_zero`](crate::expr::Pool::decide_zero)), or through an identity between
/// functions that test does not know (`sin(x1)^2 + cos(x1)^2 - 1`, `exp(log(x1^2 + 1)) -
/// x1^2 - 1`): then it evaluates to 0 up to rounding at every random point.
fn vanishes_everywhere(sys: &mut System, g: ExprId) -> Option<&'static str> {
    let nominal: Vec<(SymId, ExprId)> = sys
        .parameters
        .clone()
        .into_iter()
        .map(|p| (p.sym, sys.pool.num(p.exact)))
        .collect();
    let at_nominal = sys.pool.substitute(g, &nominal);
    if at_nominal != g
        && sys
            .pool
            .decide_zero(at_nominal, super::certificate::EXACT_MAX_TERMS)
            .as_bool()
            == Some(true)
    {
        return Some("zero at the nominal parameter values");
    }
    // The numeric test: every point where g is finite must give 0 up to a few roundings.
    const POINTS: usize = 32;
    let tape = sys.pool.tape(&[at_nominal]);
    let mut rng = crate::expr::identity::SplitMix64(0x9c0e_ff1c_1e27_0000);
    let mut finite = 0;
    for _ in 0..POINTS * 4 {
        let env = super::certificate::random_env(sys, &mut rng);
        let (v, scale) = tape.eval_with_error_scale(&env)[0];
        if !v.is_finite() || !scale.is_finite() {
            continue;
        }
        if v.abs() > 64.0 * f64::EPSILON * scale {
            return None;
        }
        finite += 1;
        if finite == POINTS {
            return Some(
                "identically zero (it evaluates to 0, up to rounding, at every random point)",
            );
        }
    }
    None
}

/// The values a `[controller] assume` entry allows.
fn assumed_interval(a: &Assumption) -> Interval {
    match a.op {
        Comparison::Greater => Interval::above(a.bound, true),
        Comparison::GreaterEq => Interval::above(a.bound, false),
        Comparison::Less => Interval::below(a.bound, true),
        Comparison::LessEq => Interval::below(a.bound, false),
    }
}

/// The bounds of `[controller] assume`, for [`Interval::of_bounded`].
fn assumed_bounds(sys: &System) -> Vec<(SymId, Interval)> {
    sys.assumptions
        .iter()
        .map(|a| (a.sym, assumed_interval(a)))
        .collect()
}

/// Whether `g` is zero at `env` up to a few roundings of its evaluation.
fn zero_at(pool: &Pool, g: ExprId, env: &[f64]) -> bool {
    let (v, scale) = pool.tape(&[g]).eval_with_error_scale(env)[0];
    v.is_finite() && scale.is_finite() && v.abs() <= 64.0 * f64::EPSILON * scale
}

/// `x1 = 0, x2 = 0.5`: the chain states `order[..count]` at `env`.
fn point_text(sys: &System, order: &[usize], count: usize, env: &[f64]) -> String {
    order[..count]
        .iter()
        .map(|&j| {
            let s = &sys.states[j];
            // `+ 0.0` prints -0 as 0.
            format!("{} = {}", s.name, env[s.sym.index()] + 0.0)
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A law whose input coefficient is zero where it must work is singular there: the error
/// when some `g_i` is zero at the closed-loop operating point, or at the simulation's
/// initial state (both with nominal parameters and `t = 0`).
///
/// The operating point is the point where every error `z_i` is zero and the state is at
/// rest for the reference frozen at its value at `t = 0`: `x_1 = y_r(0)` (`0` for an
/// external reference), and `x_{i+1} = -f_i/g_i` there, which is what `ẋ_i = 0` requires.
/// For regulation (`reference = "0"`) of a system with `f(0) = 0` that is the origin; for a
/// tracking reference it is the point of the reference at `t = 0` without its derivatives.
/// Where `f_i/g_i` is not finite the later coordinates are unknown and not checked.
fn nonzero_at_the_operating_points(
    sys: &System,
    order: &[usize],
    f: &[ExprId],
    g: &[ExprId],
) -> Result<()> {
    let pool = &sys.pool;
    let mut env = vec![f64::NAN; pool.symbol_count()];
    env[sys.time.index()] = 0.0;
    for (sym, value) in sys.constant_values() {
        env[sym.index()] = value;
    }
    let r0 = match &sys.reference {
        Reference::Expr(r) => pool.eval(*r, &env),
        Reference::External { yr } => {
            for s in yr {
                env[s.index()] = 0.0;
            }
            0.0
        }
    };
    let n = order.len();
    let next_name = |i: usize| {
        if i + 1 < n {
            sys.states[order[i + 1]].name.clone()
        } else {
            sys.input.name.clone()
        }
    };
    let singular = |i: usize, key: String, at: String, hint: String| {
        let j = order[i];
        Err(Error::invalid_hint(
            Location::key(&sys.file, key),
            format!(
                "the coefficient of {} in dynamics.{}, g_{} = {}, is zero at {at}, so the law is singular where it must work",
                next_name(i),
                sys.states[j].name,
                i + 1,
                crate::system::short_text(&pool.display(g[i]).to_string())
            ),
            hint,
        ))
    };
    // The closed-loop operating point, coordinate by coordinate.
    let mut x = r0;
    for i in 0..n {
        if !x.is_finite() {
            break;
        }
        env[sys.states[order[i]].sym.index()] = x;
        if zero_at(pool, g[i], &env) {
            let what = match &sys.reference {
                Reference::Expr(r) if pool.is_zero(*r) => "regulation to 0",
                Reference::Expr(_) => "the reference at t = 0",
                Reference::External { .. } => "an external reference y_r = 0",
            };
            return singular(
                i,
                format!("dynamics.{}", sys.states[order[i]].name),
                format!(
                    "the closed-loop equilibrium ({}, t = 0, nominal parameters)",
                    point_text(sys, order, i + 1, &env)
                ),
                format!(
                    "backstepping divides by each g_i, and at the equilibrium of {what} (where every z_i = 0) g_{} vanishes; write dynamics.{} so that {} enters with a coefficient that is not zero there",
                    i + 1,
                    sys.states[order[i]].name,
                    next_name(i)
                ),
            );
        }
        let (fi, gi) = (pool.eval(f[i], &env), pool.eval(g[i], &env));
        x = -fi / gi;
    }
    // The simulation's initial state.
    for s in &sys.states {
        env[s.sym.index()] = f64::NAN;
    }
    let x0 = &sys.simulation.initial_state;
    for (i, &j) in order.iter().enumerate() {
        env[sys.states[j].sym.index()] = x0[j];
        if zero_at(pool, g[i], &env) {
            return singular(
                i,
                "simulation.initial_state".to_string(),
                format!(
                    "the simulation's initial state ({}, t = 0, nominal parameters)",
                    point_text(sys, order, i + 1, &env)
                ),
                format!(
                    "backstepping divides by each g_i, so the simulated law would start at a singular point; change [simulation] initial_state so that g_{} is not zero there",
                    i + 1
                ),
            );
        }
    }
    Ok(())
}

impl Chain {
    /// Finds the chain of `sys`, or explains which equation breaks which rule.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the equation (`dynamics.<state>`) and the rule it breaks.
    pub fn detect(sys: &mut System) -> Result<Chain> {
        let n = sys.n();
        let u = sys.input.sym;
        let last = Self::equation_with_input(sys)?;
        let order = Self::chain_order(sys, last)?;
        let x: Vec<SymId> = order.iter().map(|&j| sys.states[j].sym).collect();
        let mut f = Vec::with_capacity(n);
        let mut g = Vec::with_capacity(n);
        let mut warnings = Vec::new();
        for i in 0..n {
            let next = if i + 1 < n { x[i + 1] } else { u };
            let (fi, gi) = Self::affine_parts(sys, &order, i, next)?;
            Self::check_coefficient_not_zero(sys, &order, i, next, gi)?;
            warnings.extend(Self::vanishing_coefficient(sys, &order, i, next, gi));
            f.push(fi);
            g.push(gi);
        }
        nonzero_at_the_operating_points(sys, &order, &f, &g)?;
        Ok(Chain {
            order,
            x,
            f,
            g,
            warnings,
        })
    }

    /// The index of the one equation that contains the input, the last of the chain.
    fn equation_with_input(sys: &System) -> Result<usize> {
        let n = sys.n();
        let u = sys.input.sym;
        // Which equations contain the input.
        let with_u: Vec<usize> = (0..n)
            .filter(|&j| sys.pool.depends_on(sys.dynamics[j], u))
            .collect();
        match with_u.as_slice() {
            [] => {
                Err(Error::invalid_hint(
                    Location::key(&sys.file, "dynamics"),
                    format!("the input {} does not appear in any equation", sys.input.name),
                    "in strict-feedback form the last equation of the chain is affine in the input, with a coefficient that is not identically zero",
                ))
            }
            [j] => Ok(*j),
            [a, b, ..] => {
                Err(Error::invalid_hint(
                    at_symbol(sys, *b, &sys.input.name),
                    format!(
                        "the input {u} appears in dynamics.{} and dynamics.{}, but only the last equation of a strict-feedback chain may depend on it",
                        sys.states[*a].name,
                        sys.states[*b].name,
                        u = sys.input.name
                    ),
                    "backstepping needs ẋ_i = f_i(x_1..x_i) + g_i(x_1..x_i)·x_{i+1} for i < n and ẋ_n = f_n(x) + g_n(x)·u",
                ))
            }
        }
    }

    /// The chain order of the states, built backwards from the equation with the input
    /// (the file order when it is itself a chain), or the first rule it breaks.
    fn chain_order(sys: &System, last: usize) -> Result<Vec<usize>> {
        let n = sys.n();
        let u = sys.input.sym;
        // Build the chain backwards from the equation with the input; keep the file order when
        // it is itself a chain.
        let file_order: Vec<usize> = (0..n).collect();
        let order = if last == n - 1 && Self::violation(sys, &file_order).is_none() {
            file_order
        } else {
            Self::search(sys, last).unwrap_or(file_order)
        };
        if let Some((pos, bad)) = Self::violation(sys, &order) {
            let allowed: Vec<&str> = order[..(pos + 2).min(n)]
                .iter()
                .map(|&j| sys.states[j].name.as_str())
                .collect();
            let j = order[pos];
            let msg = if bad == u {
                format!(
                    "dynamics.{} depends on the input {}, but only the last equation of the chain may",
                    sys.states[j].name, sys.input.name
                )
            } else {
                format!(
                    "dynamics.{} depends on {}, but only {} may appear in it",
                    sys.states[j].name,
                    sys.pool.name(bad),
                    name_range(&allowed)
                )
            };
            return Err(Error::invalid_hint(
                at_symbol(sys, j, sys.pool.name(bad)),
                msg,
                format!(
                    "backstepping needs a strict-feedback chain; the chain tried was {}",
                    state_names(sys, &order).join(" -> ")
                ),
            ));
        }
        Ok(order)
    }

    /// `(f_i, g_i)` of the `i`-th equation of the chain, affine in `next` (the next state,
    /// or the input for the last equation).
    fn affine_parts(
        sys: &mut System,
        order: &[usize],
        i: usize,
        next: SymId,
    ) -> Result<(ExprId, ExprId)> {
        let n = order.len();
        let j = order[i];
        let e = sys.dynamics[j];
        let next_name = sys.pool.name(next).to_string();
        let what = if i + 1 < n {
            format!("state {next_name}")
        } else {
            format!("input {next_name}")
        };
        let gi = sys.pool.diff(e, next).map_err(|ns| {
            Error::invalid(
                at_symbol(sys, j, &next_name),
                format!(
                    "the {what} enters nonlinearly in dynamics.{} (through {})",
                    sys.states[j].name,
                    sys.pool.display(ns.call)
                ),
            )
        })?;
        if sys.pool.depends_on(gi, next) {
            let w = nonaffine_witness(&sys.pool, e, next).unwrap_or(e);
            return Err(Error::invalid_hint(
                at_symbol(sys, j, &next_name),
                format!(
                    "the {what} enters nonlinearly in dynamics.{} (through {})",
                    sys.states[j].name,
                    sys.pool.display(w)
                ),
                "backstepping needs each equation to be affine in the next state of the chain (the last one in the input)",
            ));
        }
        let zero = sys.pool.zero();
        let fi = sys.pool.substitute(e, &[(next, zero)]);
        Ok((fi, gi))
    }

    /// The coefficient `g_i` of `next` in the `i`-th equation must not be zero: neither
    /// identically nor everywhere the assumptions allow.
    fn check_coefficient_not_zero(
        sys: &mut System,
        order: &[usize],
        i: usize,
        next: SymId,
        gi: ExprId,
    ) -> Result<()> {
        let j = order[i];
        let e = sys.dynamics[j];
        let next_name = sys.pool.name(next).to_string();
        let key = format!("dynamics.{}", sys.states[j].name);
        // g_i ≡ 0 cannot pass the chain search (the equation would not depend on `next`),
        // but a coefficient that cancels only after expansion can.
        if sys.pool.is_identically_zero(gi, 20_000) == Some(true) {
            let name = &sys.states[j].name;
            let absent = if sys.pool.depends_on(e, next) {
                String::new()
            } else {
                format!(" (dynamics.{name} does not depend on {next_name})")
            };
            return Err(Error::invalid_hint(
                Location::key(&sys.file, key.clone()),
                format!(
                    "the coefficient of {next_name} in dynamics.{name} is identically zero{absent}, so the chain is broken there"
                ),
                format!(
                    "backstepping needs each equation to contain the next state of the chain, and the last one the input, with a coefficient that is not identically zero; the chain tried was {}",
                    state_names(sys, order).join(" -> ")
                ),
            ));
        }
        if let Some(why) = vanishes_everywhere(sys, gi) {
            let name = &sys.states[j].name;
            return Err(Error::invalid_hint(
                Location::key(&sys.file, key),
                format!(
                    "the coefficient of {next_name} in dynamics.{name}, g_{} = {}, is {why}, so the law would divide by zero everywhere",
                    i + 1,
                    crate::system::short_text(&sys.pool.display(gi).to_string())
                ),
                format!(
                    "backstepping divides by each g_i; write dynamics.{name} so that {next_name} enters with a coefficient that is not zero"
                ),
            ));
        }
        Ok(())
    }

    /// The warning when the coefficient `g_i` of `next` can vanish within the assumptions
    /// (the law is singular there).
    fn vanishing_coefficient(
        sys: &System,
        order: &[usize],
        i: usize,
        next: SymId,
        gi: ExprId,
    ) -> Option<String> {
        let j = order[i];
        let next_name = sys.pool.name(next);
        let values = sys.constant_values();
        let bounds = assumed_bounds(sys);
        if !Interval::of_bounded(&sys.pool, gi, &values, &bounds).contains_zero() {
            return None;
        }
        Some(format!(
                "the coefficient of {next_name} in dynamics.{} (g_{} = {}) can vanish; the law is singular where {} = 0",
                sys.states[j].name,
                i + 1,
                sys.pool.display(gi),
                sys.pool.display(gi)
            ))
    }

    /// The first rule `order` breaks: `(chain position, offending symbol)`.
    fn violation(sys: &System, order: &[usize]) -> Option<(usize, SymId)> {
        let n = order.len();
        let u = sys.input.sym;
        for (i, &j) in order.iter().enumerate() {
            let free = sys.pool.free_symbols(sys.dynamics[j]);
            for s in free {
                if s == u {
                    if i + 1 < n {
                        return Some((i, s));
                    }
                    continue;
                }
                if let Some(pos) = order.iter().position(|&k| sys.states[k].sym == s) {
                    if pos > i + 1 {
                        return Some((i, s));
                    }
                }
            }
        }
        None
    }

    /// Builds a chain backwards from the equation `last`: the state before `x_{i+1}` is the one
    /// unplaced state whose equation depends on `x_{i+1}` and on no placed state after it.
    fn search(sys: &System, last: usize) -> Option<Vec<usize>> {
        let n = sys.n();
        let deps: Vec<Vec<usize>> = (0..n)
            .map(|j| {
                sys.pool
                    .free_symbols(sys.dynamics[j])
                    .into_iter()
                    .filter_map(|s| sys.state_index(s))
                    .collect()
            })
            .collect();
        let mut rev = vec![last];
        let mut placed = vec![false; n];
        placed[last] = true;
        while rev.len() < n {
            let next = *rev.last().expect("the chain is never empty");
            let cands: Vec<usize> = (0..n)
                .filter(|&j| !placed[j] && deps[j].contains(&next))
                .filter(|&j| deps[j].iter().all(|&d| d == next || !placed[d]))
                .collect();
            let [j] = cands.as_slice() else { return None };
            placed[*j] = true;
            rev.push(*j);
        }
        rev.reverse();
        Some(rev)
    }
}
