//! The Taylor-mode evaluator along a flow: how each symbol moves, and the memoised series
//! of every node, extended on demand in topological order.

use std::rc::Rc;

use num_traits::One;
use rustc_hash::{FxHashMap, FxHashSet};

use super::super::Chain;
use super::recurrences::Plan;
use super::Series;
use crate::expr::diff::NotSmooth;
use crate::expr::{ExprId, Node, Pool, Rational, SymId};
use crate::system::{Reference, System};

/// How a symbol moves along the flow (symbols without a source are time-constant).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// The time `t`: `[t, 1, 0, 0, …]`.
    Time,
    /// Coefficients known up to the vector's length, e.g. `yr_k → [yr_k, yr_{k+1},
    /// yr_{k+2}/2!, …]`; higher ones are not available (asking for them is an error).
    Known(Vec<ExprId>),
    /// A state with `ẋ = f + g·next`; `next` is the next state of the chain, or `None` for the
    /// last state, whose derivative involves the input and is therefore never available.
    Flow {
        /// The drift `f`.
        f: ExprId,
        /// The coefficient `g` of `next`.
        g: ExprId,
        /// The next state's expression (`Sym`), `None` for the last state.
        next: Option<ExprId>,
    },
}

/// Why a series could not be computed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SeriesError {
    /// A coefficient of order ≥ 1 of a non-smooth function (`abs`, `sign`, `min`, `max`) of a
    /// varying argument was needed.
    NotSmooth(NotSmooth),
    /// A coefficient beyond what is known was needed: `ẋ_n` (which would need the input) or a
    /// reference derivative beyond `yr_n`.
    Unavailable {
        /// The symbol whose coefficient was asked for.
        symbol: SymId,
        /// The coefficient's order.
        order: usize,
    },
}

/// The Taylor-mode evaluator: series of arbitrary expressions of the pool along a flow,
/// memoised per node (and extended on demand) within one construction, so shared
/// subexpressions are computed once and every node only to the highest order asked of it.
///
/// Each node's coefficient `k ≥ 1` follows from coefficients `≤ k` of its children and
/// `< k` of itself (`a` is the argument series, `y` the node's own):
///
/// | node | recurrence for `y[k]` |
/// |---|---|
/// | `Σ a_i` | `Σ a_i[k]` |
/// | `C·Π V_i` | Cauchy products of the varying factors, `C` folded in |
/// | `b^m`, integer `m ≥ 2` | binary powering with Cauchy products (no division, polynomial) |
/// | `b^r`, `r` time-constant | `(1/(k b[0])) Σ_{j=1..k} (r j − (k−j)) b[j] y[k−j]` (J.C.P. Miller) |
/// | `b^e`, `e` varying | `exp(w)`, `w = e·log b` |
/// | `exp a` | `(1/k) Σ_{j=1..k} j a[j] y[k−j]` |
/// | `log a` | `(a[k] − Σ_{j=1..k−1} (j/k) y[j] a[k−j]) / a[0]` |
/// | `sin a`, `cos a` | `s[k] = (1/k) Σ j a[j] c[k−j]`, `c[k] = −(1/k) Σ j a[j] s[k−j]` (the pair shares one computation) |
/// | `sinh a`, `cosh a` | as the pair above, both signs `+` |
/// | `tan a`, `tanh a` | `ẏ = ȧ q` with `q = 1 ± y²`: `y[k] = (1/k) Σ j a[j] q[k−j]` |
/// | `atan a` | `ẏ q = ȧ` with `q = 1 + a²` |
/// | `asin a`, `acos a` | `ẏ s = ±ȧ` with `s = √(1 − a²)`, `ṡ = ∓a ẏ` |
/// | `atan2(y, x)` | `θ̇ q = x ẏ − y ẋ` with `q = x² + y²` |
/// | `abs`, `sign`, `min`, `max` | order 0 only, else [`SeriesError::NotSmooth`] |
#[derive(Debug)]
pub struct TaylorFlow {
    pub(super) zero: ExprId,
    pub(super) sources: FxHashMap<SymId, Source>,
    /// Whether a node depends on a symbol with a source (is not time-constant).
    pub(super) varying: FxHashMap<ExprId, bool>,
    /// The coefficients computed so far of every node reached (time-constant ones padded
    /// with zeros).
    pub(super) coeffs: FxHashMap<ExprId, Vec<ExprId>>,
    pub(super) plans: FxHashMap<ExprId, Plan>,
    /// The nodes below a root, ascending (children first), per root asked for.
    pub(super) topo: FxHashMap<ExprId, Rc<[ExprId]>>,
}

impl TaylorFlow {
    /// An evaluator in which every symbol is time-constant until given a [`Source`].
    pub fn new(pool: &mut Pool) -> TaylorFlow {
        TaylorFlow {
            zero: pool.zero(),
            sources: FxHashMap::default(),
            varying: FxHashMap::default(),
            coeffs: FxHashMap::default(),
            plans: FxHashMap::default(),
            topo: FxHashMap::default(),
        }
    }

    /// The evaluator of a chain's open-loop flow: the time, every chain state with its
    /// equation `ẋ_j = f_j + g_j x_{j+1}` (the last one without a derivative), the input
    /// with its value only, and an external reference's `yr_k` with the coefficients
    /// `yr_{k+j}/j!` (as far as `yr_n`).
    ///
    /// Must be created before any series is asked for (sources are fixed per node).
    pub fn for_chain(sys: &mut System, chain: &Chain) -> TaylorFlow {
        let pool = &mut sys.pool;
        let mut flow = TaylorFlow::new(pool);
        flow.set_source(sys.time, Source::Time);
        let n = chain.x.len();
        for j in 0..n {
            let next = (j + 1 < n).then(|| pool.sym(chain.x[j + 1]));
            flow.set_source(
                chain.x[j],
                Source::Flow {
                    f: chain.f[j],
                    g: chain.g[j],
                    next,
                },
            );
        }
        let u = pool.sym(sys.input.sym);
        flow.set_source(sys.input.sym, Source::Known(vec![u]));
        if let Reference::External { yr } = &sys.reference {
            for k in 0..yr.len() {
                // yr_k(t₀ + τ) = Σ_j yr_{k+j} τ^j / j!  (exact: 32! does not fit in an i64)
                let mut inv_fact = Rational::one();
                let mut coeffs = Vec::with_capacity(yr.len() - k);
                for (j, &s) in yr[k..].iter().enumerate() {
                    if j > 1 {
                        inv_fact /= Rational::from_integer((j as i64).into());
                    }
                    let e = pool.sym(s);
                    coeffs.push(pool.scale(inv_fact.clone(), e));
                }
                flow.set_source(yr[k], Source::Known(coeffs));
            }
        }
        flow
    }

    /// Sets how `s` moves along the flow.
    ///
    /// # Panics
    /// When a series was already computed (sources decide which nodes vary).
    pub fn set_source(&mut self, s: SymId, source: Source) {
        assert!(
            self.coeffs.is_empty(),
            "sources must be set before series are computed"
        );
        self.sources.insert(s, source);
    }

    /// The series of `e` up to `order`.
    ///
    /// # Errors
    /// [`SeriesError`] when a needed coefficient passes through a non-smooth function or is
    /// not available.
    pub fn series(
        &mut self,
        pool: &mut Pool,
        e: ExprId,
        order: usize,
    ) -> std::result::Result<Series, SeriesError> {
        self.ensure(pool, e, order)?;
        Ok(Series(self.coeffs[&e][..=order].to_vec()))
    }

    /// The nodes below `root`, ascending, with their `varying` flags computed.
    fn topo(&mut self, pool: &Pool, root: ExprId) -> Rc<[ExprId]> {
        if let Some(t) = self.topo.get(&root) {
            return t.clone();
        }
        let mut seen = FxHashSet::default();
        let mut stack = vec![root];
        let mut order = Vec::new();
        while let Some(id) = stack.pop() {
            if !seen.insert(id) {
                continue;
            }
            order.push(id);
            stack.extend(pool.children(id).iter().copied());
        }
        order.sort_unstable();
        for &id in &order {
            if self.varying.contains_key(&id) {
                continue;
            }
            let v = match &pool[id] {
                Node::Sym(s) => self.sources.contains_key(s),
                _ => pool.children(id).iter().any(|c| self.varying[c]),
            };
            self.varying.insert(id, v);
        }
        let t: Rc<[ExprId]> = order.into();
        self.topo.insert(root, t.clone());
        t
    }

    /// Makes the coefficients `0..=k` of `root` (and of every node below it) available.
    pub(super) fn ensure(
        &mut self,
        pool: &mut Pool,
        root: ExprId,
        k: usize,
    ) -> std::result::Result<(), SeriesError> {
        if self.coeffs.get(&root).is_some_and(|c| c.len() > k) {
            return Ok(());
        }
        let order = self.topo(pool, root);
        for &id in order.iter() {
            self.extend(pool, id, k)?;
        }
        Ok(())
    }

    /// Extends the series of `id` to order `k`; its children must be available to `k`.
    pub(super) fn extend(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        k: usize,
    ) -> std::result::Result<(), SeriesError> {
        loop {
            let have = self.coeffs.entry(id).or_insert_with(|| vec![id]).len();
            if have > k {
                return Ok(());
            }
            let c = if self.varying[&id] {
                self.next_coeff(pool, id, have)?
            } else {
                self.zero
            };
            let v = self.coeffs.get_mut(&id).expect("entry created above");
            debug_assert_eq!(v.len(), have, "a coefficient was computed twice");
            v.push(c);
        }
    }

    /// The coefficients of an available node.
    pub(super) fn s(&self, id: ExprId) -> &[ExprId] {
        &self.coeffs[&id]
    }
}
