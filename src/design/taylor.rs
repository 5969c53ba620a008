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
//! identity test of [`Pool::decide_zero`] can then prove the two lowerings equal in time
//! linear in their DAGs. It cannot when a non-integer power (`sqrt`, `asin`, `acos`,
//! `b^(3/2)`) or a varying exponent is differentiated: it reads `b^(1/2)` as a free atom
//! without `(b^(1/2))² = b`, and the two lowerings group such powers differently (the
//! symbolic law's own certificate fails there for the same reason); those laws agree
//! numerically.

use std::rc::Rc;

use num_traits::One;
use rustc_hash::{FxHashMap, FxHashSet};

use super::{not_smooth, Chain};
use crate::error::{Error, Result};
use crate::expr::diff::NotSmooth;
use crate::expr::{ExprId, Func, Node, Pool, Rational, SymId};
use crate::system::{Reference, System};

// ----- series ----------------------------------------------------------------------------

/// A truncated Taylor series whose coefficients are expressions: coefficient `k` is the
/// `k`-th Taylor coefficient (the `k`-th time derivative divided by `k!`). The series has
/// [`order`](Series::order) `K` when it holds the coefficients `0..=K`.
///
/// Binary operations truncate to the smaller of the two orders.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Series(Vec<ExprId>);

impl Series {
    /// The series with the given coefficients (`coeffs[k]` is coefficient `k`).
    ///
    /// # Panics
    /// When `coeffs` is empty (a series has at least its value).
    pub fn new(coeffs: Vec<ExprId>) -> Series {
        assert!(!coeffs.is_empty(), "a series has at least coefficient 0");
        Series(coeffs)
    }

    /// The constant `c` as a series of order `order`: `[c, 0, …, 0]`.
    pub fn constant(pool: &mut Pool, c: ExprId, order: usize) -> Series {
        let mut v = vec![pool.zero(); order + 1];
        v[0] = c;
        Series(v)
    }

    /// The truncation order `K` (the series holds coefficients `0..=K`).
    pub fn order(&self) -> usize {
        self.0.len() - 1
    }

    /// All coefficients, `0..=K`.
    pub fn coeffs(&self) -> &[ExprId] {
        &self.0
    }

    /// Coefficient `k`.
    ///
    /// # Panics
    /// When `k` exceeds the order.
    pub fn coeff(&self, k: usize) -> ExprId {
        self.0[k]
    }

    /// Coefficient 0: the value of the quantity at the current state.
    pub fn value(&self) -> ExprId {
        self.0[0]
    }

    /// The series truncated to `order` (at most its own order).
    ///
    /// # Panics
    /// When `order` exceeds the series' order.
    pub fn truncated(&self, order: usize) -> Series {
        assert!(
            order <= self.order(),
            "cannot extend a series by truncation"
        );
        Series(self.0[..=order].to_vec())
    }

    /// `self + other`.
    pub fn add(&self, pool: &mut Pool, other: &Series) -> Series {
        Series(
            self.0
                .iter()
                .zip(&other.0)
                .map(|(&a, &b)| pool.add2(a, b))
                .collect(),
        )
    }

    /// `self − other`.
    pub fn sub(&self, pool: &mut Pool, other: &Series) -> Series {
        Series(
            self.0
                .iter()
                .zip(&other.0)
                .map(|(&a, &b)| pool.sub(a, b))
                .collect(),
        )
    }

    /// `−self`.
    pub fn neg(&self, pool: &mut Pool) -> Series {
        Series(self.0.iter().map(|&a| pool.neg(a)).collect())
    }

    /// `c · self` for a time-constant expression `c` (a gain, a parameter, a number).
    pub fn scale(&self, pool: &mut Pool, c: ExprId) -> Series {
        Series(self.0.iter().map(|&a| pool.mul2(c, a)).collect())
    }

    /// The Cauchy product `self · other`, truncated: `c[k] = Σ_{i=0..k} a[i] b[k−i]`
    /// (zero coefficients are skipped, so a constant factor costs one product per
    /// coefficient).
    pub fn mul(&self, pool: &mut Pool, other: &Series) -> Series {
        let order = self.order().min(other.order());
        Series(
            (0..=order)
                .map(|k| cauchy(pool, None, &self.0, &other.0, k))
                .collect(),
        )
    }

    /// The quotient `self / other`, truncated. From `a = b·c`:
    /// `c[k] = (a[k] − Σ_{j=1..k} b[j] c[k−j]) / b[0]`.
    ///
    /// The recursions do not use it: they multiply by the series of the expression `1/g`,
    /// which is the same function but built from the atoms of the symbolic law.
    pub fn div(&self, pool: &mut Pool, other: &Series) -> Series {
        let order = self.order().min(other.order());
        let (a, b) = (&self.0, &other.0);
        let inv = pool.recip(b[0]);
        let mut c: Vec<ExprId> = Vec::with_capacity(order + 1);
        for k in 0..=order {
            let mut terms = vec![a[k]];
            for j in 1..=k {
                if !pool.is_zero(b[j]) && !pool.is_zero(c[k - j]) {
                    let m1 = pool.int(-1);
                    terms.push(pool.mul(&[m1, b[j], c[k - j]]));
                }
            }
            let num = pool.add(&terms);
            c.push(pool.mul2(num, inv));
        }
        Series(c)
    }

    /// The time derivative, one order lower: `ḃ[k] = (k+1) b[k+1]`.
    ///
    /// # Panics
    /// When the series has order 0 (its derivative is not known).
    pub fn derivative(&self, pool: &mut Pool) -> Series {
        assert!(
            self.order() >= 1,
            "the derivative of an order-0 series is unknown"
        );
        Series(
            (0..self.order())
                .map(|k| {
                    let c = pool.int(k as i64 + 1);
                    pool.mul2(c, self.0[k + 1])
                })
                .collect(),
        )
    }
}

/// `c · Σ_{i=0..k} a[i] b[k−i]`, the `k`-th coefficient of a Cauchy product (times an
/// optional constant `c`, folded into every term), skipping zero coefficients.
fn cauchy(pool: &mut Pool, c: Option<ExprId>, a: &[ExprId], b: &[ExprId], k: usize) -> ExprId {
    let mut terms = Vec::with_capacity(k + 1);
    for i in 0..=k {
        let (x, y) = (a[i], b[k - i]);
        if pool.is_zero(x) || pool.is_zero(y) {
            continue;
        }
        terms.push(match c {
            Some(c) => pool.mul(&[c, x, y]),
            None => pool.mul2(x, y),
        });
    }
    pool.add(&terms)
}

/// The `k`-th coefficient of `a²`, using the symmetry of the Cauchy product:
/// `Σ_{i<k−i} 2 a[i] a[k−i] + a[k/2]²` (the last term for even `k` only).
fn square_coeff(pool: &mut Pool, a: &[ExprId], k: usize) -> ExprId {
    let mut terms = Vec::with_capacity(k / 2 + 1);
    for i in 0..=k / 2 {
        let (x, y) = (a[i], a[k - i]);
        if pool.is_zero(x) || pool.is_zero(y) {
            continue;
        }
        terms.push(if i == k - i {
            pool.powi(x, 2)
        } else {
            let two = pool.int(2);
            pool.mul(&[two, x, y])
        });
    }
    pool.add(&terms)
}

/// `(s/k) Σ_{j=1..k} j a[j] h[k−j]`: coefficient `k ≥ 1` of `y` when `ẏ = s·ȧ·h` (`s = ±1`),
/// since `(ȧ h)[k−1] = Σ_{j=1..k} j a[j] h[k−j]` and `y[k] = ẏ[k−1]/k`.
fn dprod(pool: &mut Pool, sign: i64, a: &[ExprId], h: &[ExprId], k: usize) -> ExprId {
    let mut terms = Vec::with_capacity(k);
    for j in 1..=k {
        let (x, y) = (a[j], h[k - j]);
        if pool.is_zero(x) || pool.is_zero(y) {
            continue;
        }
        let c = pool.frac(sign * j as i64, k as i64);
        terms.push(pool.mul(&[c, x, y]));
    }
    pool.add(&terms)
}

/// Coefficient `k ≥ 1` of `y` when `ẏ·q = ẇ`, given the terms of `w[k]` (i.e. of
/// `ẇ[k−1]/k`): from `Σ_{j=1..k} j y[j] q[k−j] = k w[k]`,
/// `y[k] = (w[k] − Σ_{j=1..k−1} (j/k) y[j] q[k−j]) / q[0]`.
fn dquot(pool: &mut Pool, mut w: Vec<ExprId>, y: &[ExprId], q: &[ExprId], k: usize) -> ExprId {
    for j in 1..k {
        let (a, b) = (y[j], q[k - j]);
        if pool.is_zero(a) || pool.is_zero(b) {
            continue;
        }
        let c = pool.frac(-(j as i64), k as i64);
        w.push(pool.mul(&[c, a, b]));
    }
    let num = pool.add(&w);
    let inv = pool.recip(q[0]);
    pool.mul2(num, inv)
}

// ----- the evaluator ----------------------------------------------------------------------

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

/// The auxiliary series a node's recurrence carries (besides its own coefficients).
#[derive(Debug)]
enum Plan {
    /// `C · V_1 ⋯ V_r` (`r ≥ 1`), with `C` the product of the time-constant factors;
    /// `partial[i]` is the series of `V_1 ⋯ V_{i+2}` for the inner partial products.
    Product {
        constant: ExprId,
        factors: Vec<ExprId>,
        partial: Vec<Vec<ExprId>>,
    },
    /// `b^m` for an integer `m ≥ 2` by binary powering: each step multiplies two earlier
    /// series (the base or a step); every step but the last (the node) has its series in
    /// `aux`.
    Binary {
        base: ExprId,
        steps: Vec<(Src, Src)>,
        aux: Vec<Vec<ExprId>>,
    },
    /// `b^e` with a varying exponent, as `exp(w)` with `w = e·log b`: the series of `log b`
    /// and of `w`.
    VaryingPow {
        base: ExprId,
        exponent: ExprId,
        log: Vec<ExprId>,
        w: Vec<ExprId>,
    },
    /// A series kept one coefficient behind the node (`1 ± tan²`, `√(1 − a²)`, `1 + a²`,
    /// `x² + y²`), extended lazily before the node's next coefficient.
    Lagging(Vec<ExprId>),
}

/// An operand of a binary-powering step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Src {
    Base,
    Step(usize),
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
    zero: ExprId,
    sources: FxHashMap<SymId, Source>,
    /// Whether a node depends on a symbol with a source (is not time-constant).
    varying: FxHashMap<ExprId, bool>,
    /// The coefficients computed so far of every node reached (time-constant ones padded
    /// with zeros).
    coeffs: FxHashMap<ExprId, Vec<ExprId>>,
    plans: FxHashMap<ExprId, Plan>,
    /// The nodes below a root, ascending (children first), per root asked for.
    topo: FxHashMap<ExprId, Rc<[ExprId]>>,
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
    fn ensure(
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
    fn extend(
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
    fn s(&self, id: ExprId) -> &[ExprId] {
        &self.coeffs[&id]
    }

    /// Coefficient `m ≥ 1` of the varying node `id`, all lower ones and its children's up to
    /// `m` being available.
    fn next_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        m: usize,
    ) -> std::result::Result<ExprId, SeriesError> {
        let node = pool[id].clone();
        Ok(match node {
            Node::Num(_) | Node::Pi => unreachable!("constants do not vary"),
            Node::Sym(s) => return self.symbol_coeff(pool, s, m),
            Node::Add(ts) => {
                let terms: Vec<ExprId> = ts
                    .iter()
                    .map(|t| self.s(*t)[m])
                    .filter(|c| !pool.is_zero(*c))
                    .collect();
                pool.add(&terms)
            }
            Node::Mul(fs) => self.product_coeff(pool, id, &fs, m),
            Node::Pow(b, e) => self.pow_coeff(pool, id, b, e, m),
            Node::Call(f, args) => return self.call_coeff(pool, id, f, &args, m),
        })
    }

    /// Coefficient `m ≥ 1` of a symbol with a source.
    fn symbol_coeff(
        &mut self,
        pool: &mut Pool,
        s: SymId,
        m: usize,
    ) -> std::result::Result<ExprId, SeriesError> {
        let unavailable = SeriesError::Unavailable {
            symbol: s,
            order: m,
        };
        match self.sources.get(&s).cloned().ok_or(unavailable.clone())? {
            Source::Time => Ok(if m == 1 { pool.one() } else { self.zero }),
            Source::Known(v) => v.get(m).copied().ok_or(unavailable),
            Source::Flow { f, g, next } => {
                // x[m] = F[m−1]/m with F = f + g·next: needs f, g and next to order m−1 only.
                let next = next.ok_or(unavailable)?;
                self.ensure(pool, f, m - 1)?;
                self.ensure(pool, g, m - 1)?;
                self.ensure(pool, next, m - 1)?;
                let gx = cauchy(pool, None, self.s(g), self.s(next), m - 1);
                let fm = self.s(f)[m - 1];
                let sum = pool.add2(fm, gx);
                let c = pool.frac(1, m as i64);
                Ok(pool.mul2(c, sum))
            }
        }
    }

    /// Coefficient `m ≥ 1` of a product: `C · V_1 ⋯ V_r` with partial products
    /// `P_i = P_{i−1} · V_i` as Cauchy products, `C` folded into the terms of the last one.
    fn product_coeff(&mut self, pool: &mut Pool, id: ExprId, fs: &[ExprId], m: usize) -> ExprId {
        let mut plan = match self.plans.remove(&id) {
            Some(p) => p,
            None => {
                let (vary, konst): (Vec<ExprId>, Vec<ExprId>) =
                    fs.iter().partition(|f| self.varying[*f]);
                let constant = pool.mul(&konst);
                let partial = (2..vary.len())
                    .map(|i| vec![pool.mul(&vary[..i])])
                    .collect();
                Plan::Product {
                    constant,
                    factors: vary,
                    partial,
                }
            }
        };
        let Plan::Product {
            constant,
            factors,
            partial,
        } = &mut plan
        else {
            unreachable!("a product's plan")
        };
        let c = (!pool.is_one(*constant)).then_some(*constant);
        let r = factors.len();
        let out = if r == 1 {
            let v = self.s(factors[0])[m];
            match c {
                Some(c) => pool.mul2(c, v),
                None => v,
            }
        } else {
            for i in 0..r - 2 {
                let left: &[ExprId] = if i == 0 {
                    self.s(factors[0])
                } else {
                    &partial[i - 1]
                };
                let v = cauchy(pool, None, left, self.s(factors[i + 1]), m);
                partial[i].push(v);
            }
            let left: &[ExprId] = if r == 2 {
                self.s(factors[0])
            } else {
                &partial[r - 3]
            };
            cauchy(pool, c, left, self.s(factors[r - 1]), m)
        };
        self.plans.insert(id, plan);
        out
    }

    /// Coefficient `m ≥ 1` of a power.
    fn pow_coeff(&mut self, pool: &mut Pool, id: ExprId, b: ExprId, e: ExprId, m: usize) -> ExprId {
        if self.varying[&e] {
            return self.varying_pow_coeff(pool, id, b, e, m);
        }
        let int_exp = pool
            .as_num(e)
            .filter(|r| r.is_integer())
            .and_then(|r| num_traits::ToPrimitive::to_i64(&r.to_integer()));
        if let Some(p) = int_exp.filter(|&p| p >= 2) {
            return self.binary_pow_coeff(pool, id, b, p, m);
        }
        // Miller: from y' b = r y b', y[m] = (1/(m b0)) Σ_{j=1..m} (r j − (m−j)) b[j] y[m−j].
        // The factor y[m−j]/b0 merges into b^(r−1)-type powers, the atoms the symbolic
        // derivative r·b^(r−1)·b' uses.
        let (bs, ys) = (self.s(b), self.s(id));
        let inv = pool.recip(bs[0]);
        let mut terms = Vec::with_capacity(m);
        for j in 1..=m {
            let (x, y) = (bs[j], ys[m - j]);
            if pool.is_zero(x) || pool.is_zero(y) {
                continue;
            }
            // (r j − (m − j)) / m
            let rj = pool.scale(Rational::new((j as i64).into(), (m as i64).into()), e);
            let off = pool.frac(j as i64 - m as i64, m as i64);
            let c = pool.add2(rj, off);
            if pool.is_zero(c) {
                continue;
            }
            // 1/b0 goes into every term, where it merges with the powers of b in y[m−j]
            // (b^r · b^-1 = b^(r−1)), as in the symbolic derivative.
            terms.push(pool.mul(&[c, x, y, inv]));
        }
        pool.add(&terms)
    }

    /// Coefficient `m ≥ 1` of `b^p` (integer `p ≥ 2`) by binary powering: squarings and
    /// multiplications by `b`, each a Cauchy product (squares use their symmetry).
    fn binary_pow_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        b: ExprId,
        p: i64,
        m: usize,
    ) -> ExprId {
        let mut plan = match self.plans.remove(&id) {
            Some(plan) => plan,
            None => {
                let bits = 64 - p.leading_zeros();
                let (mut acc, mut exp) = (Src::Base, 1i64);
                let (mut steps, mut exps) = (Vec::new(), Vec::new());
                for bit in (0..bits - 1).rev() {
                    steps.push((acc, acc));
                    exp *= 2;
                    exps.push(exp);
                    acc = Src::Step(steps.len() - 1);
                    if (p >> bit) & 1 == 1 {
                        steps.push((acc, Src::Base));
                        exp += 1;
                        exps.push(exp);
                        acc = Src::Step(steps.len() - 1);
                    }
                }
                debug_assert_eq!(exp, p);
                let aux = exps[..exps.len() - 1]
                    .iter()
                    .map(|&e| vec![pool.powi(b, e)])
                    .collect();
                Plan::Binary {
                    base: b,
                    steps,
                    aux,
                }
            }
        };
        let Plan::Binary { base, steps, aux } = &mut plan else {
            unreachable!("a power's plan")
        };
        let last = steps.len() - 1;
        let mut out = self.zero;
        for (i, &(l, r)) in steps.iter().enumerate() {
            let get = |src: Src| -> &[ExprId] {
                match src {
                    Src::Base => self.s(*base),
                    Src::Step(s) => &aux[s],
                }
            };
            let v = if l == r {
                square_coeff(pool, get(l), m)
            } else {
                cauchy(pool, None, get(l), get(r), m)
            };
            if i == last {
                out = v;
            } else {
                aux[i].push(v);
            }
        }
        self.plans.insert(id, plan);
        out
    }

    /// Coefficient `m ≥ 1` of `b^e` with a varying exponent: `y = exp(w)`, `w = e·log b`,
    /// `L = log b` with `L[m] = (b[m] − Σ_{j=1..m−1} (j/m) L[j] b[m−j]) / b[0]`,
    /// `w[m] = Σ e[i] L[m−i]`, `y[m] = (1/m) Σ_{j=1..m} j w[j] y[m−j]`.
    fn varying_pow_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        b: ExprId,
        e: ExprId,
        m: usize,
    ) -> ExprId {
        let mut plan = match self.plans.remove(&id) {
            Some(plan) => plan,
            None => {
                let l0 = pool.call(Func::Log, &[b]);
                let w0 = pool.mul2(e, l0);
                Plan::VaryingPow {
                    base: b,
                    exponent: e,
                    log: vec![l0],
                    w: vec![w0],
                }
            }
        };
        let Plan::VaryingPow {
            base,
            exponent,
            log,
            w,
        } = &mut plan
        else {
            unreachable!("a power's plan")
        };
        let bs = self.s(*base);
        let lm = dquot(pool, vec![bs[m]], log, bs, m);
        log.push(lm);
        let wm = cauchy(pool, None, self.s(*exponent), log, m);
        w.push(wm);
        let out = dprod(pool, 1, w, self.s(id), m);
        self.plans.insert(id, plan);
        out
    }

    /// Coefficient `m ≥ 1` of a function call.
    fn call_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        f: Func,
        args: &[ExprId],
        m: usize,
    ) -> std::result::Result<ExprId, SeriesError> {
        let a = args[0];
        Ok(match f {
            Func::Abs | Func::Sign | Func::Min | Func::Max => {
                return Err(SeriesError::NotSmooth(NotSmooth { func: f, call: id }));
            }
            Func::Sin | Func::Cos | Func::Sinh | Func::Cosh => {
                // The pair (sin a, cos a) — or (sinh a, cosh a) — is computed together: each
                // one's coefficient m needs the other's up to m − 1, and the companion is the
                // canonical node, so a DAG holding both computes them once.
                let (other, sign) = match f {
                    Func::Sin => (Func::Cos, 1),
                    Func::Cos => (Func::Sin, -1),
                    Func::Sinh => (Func::Cosh, 1),
                    _ => (Func::Sinh, 1),
                };
                let c = pool.call(other, &[a]);
                debug_assert!(
                    matches!(&pool[c], Node::Call(g, xs) if *g == other && xs[0] == a),
                    "the companion of a canonical call is canonical"
                );
                self.varying.insert(c, true);
                self.extend(pool, c, m - 1)?;
                dprod(pool, sign, self.s(a), self.s(c), m)
            }
            Func::Exp => dprod(pool, 1, self.s(a), self.s(id), m),
            Func::Log => dquot(pool, vec![self.s(a)[m]], self.s(id), self.s(a), m),
            Func::Tan | Func::Tanh => {
                // ẏ = ȧ q, q = 1 ± y²; q lags one coefficient behind y.
                let sign = if f == Func::Tan { 1 } else { -1 };
                let mut q = self.lagging(pool, id, |pool| {
                    let one = pool.one();
                    let y2 = pool.powi(id, 2);
                    let y2 = if sign == 1 { y2 } else { pool.neg(y2) };
                    pool.add2(one, y2)
                });
                while q.len() < m {
                    let sq = square_coeff(pool, self.s(id), q.len());
                    q.push(if sign == 1 { sq } else { pool.neg(sq) });
                }
                let out = dprod(pool, 1, self.s(a), &q, m);
                self.plans.insert(id, Plan::Lagging(q));
                out
            }
            Func::Atan => {
                // ẏ (1 + a²) = ȧ.
                let mut q = self.lagging(pool, id, |pool| {
                    let one = pool.one();
                    let a2 = pool.powi(a, 2);
                    pool.add2(one, a2)
                });
                while q.len() < m {
                    let k = q.len();
                    q.push(square_coeff(pool, self.s(a), k));
                }
                let out = dquot(pool, vec![self.s(a)[m]], self.s(id), &q, m);
                self.plans.insert(id, Plan::Lagging(q));
                out
            }
            Func::Asin | Func::Acos => {
                // ẏ s = ±ȧ with s = √(1 − a²), and ṡ = ∓a ẏ (s = cos y, resp. sin y).
                let sign = if f == Func::Asin { 1 } else { -1 };
                let mut s = self.lagging(pool, id, |pool| {
                    let one = pool.one();
                    let a2 = pool.powi(a, 2);
                    let d = pool.sub(one, a2);
                    pool.sqrt(d)
                });
                while s.len() < m {
                    let k = s.len();
                    s.push(dprod(pool, -sign, self.s(id), self.s(a), k));
                }
                let am = self.s(a)[m];
                let w = if sign == 1 { am } else { pool.neg(am) };
                let out = dquot(pool, vec![w], self.s(id), &s, m);
                self.plans.insert(id, Plan::Lagging(s));
                out
            }
            Func::Atan2 => {
                // θ = atan2(y, x): θ̇ (x² + y²) = x ẏ − y ẋ, whose coefficient k−1 divided by k
                // is Σ_{i=0..k−1} ((k−i)/k) (x[i] y[k−i] − y[i] x[k−i]).
                let (y, x) = (args[0], args[1]);
                let mut q = self.lagging(pool, id, |pool| {
                    let x2 = pool.powi(x, 2);
                    let y2 = pool.powi(y, 2);
                    pool.add2(x2, y2)
                });
                while q.len() < m {
                    let k = q.len();
                    let sx = square_coeff(pool, self.s(x), k);
                    let sy = square_coeff(pool, self.s(y), k);
                    q.push(pool.add2(sx, sy));
                }
                let (xs, ys) = (self.s(x), self.s(y));
                let mut w = Vec::with_capacity(2 * m);
                for i in 0..m {
                    for (p, q2, sign) in [(xs[i], ys[m - i], 1), (ys[i], xs[m - i], -1)] {
                        if pool.is_zero(p) || pool.is_zero(q2) {
                            continue;
                        }
                        let c = pool.frac(sign * (m - i) as i64, m as i64);
                        w.push(pool.mul(&[c, p, q2]));
                    }
                }
                let out = dquot(pool, w, self.s(id), &q, m);
                self.plans.insert(id, Plan::Lagging(q));
                out
            }
        })
    }

    /// Takes the lagging auxiliary series of `id` out of its plan, creating it with
    /// coefficient 0 from `init` the first time.
    fn lagging(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        init: impl FnOnce(&mut Pool) -> ExprId,
    ) -> Vec<ExprId> {
        match self.plans.remove(&id) {
            Some(Plan::Lagging(q)) => q,
            Some(_) => unreachable!("a call's plan is a lagging series"),
            None => vec![init(pool)],
        }
    }
}

// ----- the two recursions -------------------------------------------------------------------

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
