//! The symbolic core: a hash-consed arena of canonical expressions.
//!
//! Every expression lives in a [`Pool`] and is named by an [`ExprId`]. Constructors
//! ([`Pool::add`], [`Pool::mul`], [`Pool::pow`], [`Pool::call`], …) canonicalise cheaply
//! as they build, so that structurally equal expressions — and the common equal forms
//! `x*x` / `x^2`, `y + x` / `x + y`, `2*x - x` / `x` — share one id:
//!
//! * sums and products are flattened, their operands sorted by a total structural order
//!   ([`Pool::cmp_structural`]) that never depends on ids or hashes;
//! * exact rational constants are folded, like terms collected (`2*x + 3*x = 5*x`) and
//!   like factors merged (`x*x^2 = x^3`);
//! * `x^1 = x`, `x^0 = 1`, `0*x = 0`, `(x^a)^k = x^(a*k)` and `(x*y)^k = x^k*y^k` for
//!   integer `k`, `exp(a)^b = exp(a*b)`, `exp(a)*exp(b) = exp(a + b)`, `sqrt(x) = x^(1/2)`, `e = exp(1)`;
//! * odd functions pull a negative sign out of their argument, even ones drop it.
//!
//! Deeper work is in the submodules: [`diff`] (derivatives), [`expand`] (sum-of-products
//! normal form and the exact zero test), [`eval`] (f64 evaluation), [`parse`] and
//! [`print`](mod@print) (the system-file grammar and LaTeX).

pub mod diff;
pub mod eval;
pub mod expand;
pub mod identity;
pub mod parse;
mod predict;
pub mod print;

use std::cmp::Ordering;

use rustc_hash::FxHashMap;
use std::fmt;
use std::ops::Index;

use num_bigint::BigInt;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// Exact, arbitrary-precision rational numbers: every constant in an expression is one.
pub type Rational = num_rational::BigRational;

/// `(numerator, denominator)` of `r` when both fit in an `i64` (the denominator of a
/// reduced rational is positive): the common case, computed with machine integers below.
fn small_parts(r: &Rational) -> Option<(i64, i64)> {
    Some((r.numer().to_i64()?, r.denom().to_i64()?))
}

/// `n / d` (`d > 0`, `n != 0`) divided by their gcd: in 64-bit arithmetic when both fit
/// (128-bit division is a slow library call), else in 128-bit.
fn reduce_i128(n: i128, d: i128) -> (i128, i128) {
    if let (Ok(n64), Ok(d64)) = (i64::try_from(n), i64::try_from(d)) {
        let g = num_integer::Integer::gcd(&n64.unsigned_abs(), &d64.unsigned_abs()) as i64;
        return (i128::from(n64 / g), i128::from(d64 / g));
    }
    let g = num_integer::Integer::gcd(&n.unsigned_abs(), &d.unsigned_abs()) as i128;
    (n / g, d / g)
}

/// The reduced rational `n / d` for `d > 0`, or `None` when a part does not fit in `i128`
/// after reduction (the caller then uses the arbitrary-precision path). The value and its
/// representation are exactly those `num-rational` gives (sign on the numerator, parts
/// coprime, `0` as `0/1`).
fn reduced_from_i128(n: i128, d: i128) -> Option<Rational> {
    debug_assert!(d > 0);
    if n == 0 {
        return Some(Rational::zero());
    }
    let (n, d) = reduce_i128(n, d);
    Some(Rational::new_raw(BigInt::from(n), BigInt::from(d)))
}

/// `a + b` with machine integers when every part fits in an `i64`.
fn add_small(a: &Rational, b: &Rational) -> Option<Rational> {
    let (an, ad) = small_parts(a)?;
    let (bn, bd) = small_parts(b)?;
    let (an, ad, bn, bd) = (
        i128::from(an),
        i128::from(ad),
        i128::from(bn),
        i128::from(bd),
    );
    if ad == bd {
        return reduced_from_i128(an.checked_add(bn)?, ad);
    }
    let n = an.checked_mul(bd)?.checked_add(bn.checked_mul(ad)?)?;
    reduced_from_i128(n, ad.checked_mul(bd)?)
}

/// `a * b` with machine integers when every part fits in an `i64`.
fn mul_small(a: &Rational, b: &Rational) -> Option<Rational> {
    let (an, ad) = small_parts(a)?;
    let (bn, bd) = small_parts(b)?;
    let n = i128::from(an).checked_mul(i128::from(bn))?;
    reduced_from_i128(n, i128::from(ad).checked_mul(i128::from(bd))?)
}

/// `acc += r`. Integers skip the reduction `num-rational` runs after every operation: its
/// binary gcd takes time quadratic in the bits even against a denominator of 1, which was
/// 90 % of expanding a power of a sum with a 10-digit coefficient. Parts that fit in an
/// `i64` are added with machine integers (the same reduced result).
fn add_assign_exact(acc: &mut Rational, r: &Rational) {
    if let Some(v) = add_small(acc, r) {
        *acc = v;
    } else if acc.is_integer() && r.is_integer() {
        *acc = Rational::from_integer(acc.numer() + r.numer());
    } else {
        *acc += r;
    }
}

/// `acc *= r`, with the same shortcuts as [`add_assign_exact`].
fn mul_assign_exact(acc: &mut Rational, r: &Rational) {
    if let Some(v) = mul_small(acc, r) {
        *acc = v;
    } else if acc.is_integer() && r.is_integer() {
        *acc = Rational::from_integer(acc.numer() * r.numer());
    } else {
        *acc *= r;
    }
}

/// A product's rational coefficient while [`Pool::mul`] folds it: machine integers while
/// the reduced parts fit in an `i64` (no allocation), else a [`Rational`]; the value is
/// exactly the one `num-rational` computes.
#[derive(Clone)]
enum Coeff {
    /// `numerator / denominator`, reduced, denominator positive.
    Small(i64, i64),
    /// Any other value.
    Big(Rational),
}

impl Coeff {
    const ONE: Coeff = Coeff::Small(1, 1);
    const ZERO: Coeff = Coeff::Small(0, 1);

    fn add_assign(&mut self, r: &Rational) {
        self.combine(
            r,
            |n, d, rn, rd| {
                if d == rd {
                    (n + rn, d)
                } else {
                    (n * rd + rn * d, d * rd)
                }
            },
            add_assign_exact,
        );
    }

    fn mul_assign(&mut self, r: &Rational) {
        self.combine(r, |n, d, rn, rd| (n * rn, d * rd), mul_assign_exact);
    }

    /// `self ∘ r`: `small` on the parts in 128 bits (they come from `i64`s, so it cannot
    /// overflow) while both sides are small and the reduced result fits in `i64`s again,
    /// else `exact` on rationals.
    fn combine(
        &mut self,
        r: &Rational,
        small: impl Fn(i128, i128, i128, i128) -> (i128, i128),
        exact: fn(&mut Rational, &Rational),
    ) {
        if let (Coeff::Small(n, d), Some((rn, rd))) = (&*self, small_parts(r)) {
            let (num, den) = small(
                i128::from(*n),
                i128::from(*d),
                i128::from(rn),
                i128::from(rd),
            );
            if num == 0 {
                *self = Coeff::ZERO;
                return;
            }
            let (num, den) = reduce_i128(num, den);
            if let (Ok(num), Ok(den)) = (i64::try_from(num), i64::try_from(den)) {
                *self = Coeff::Small(num, den);
                return;
            }
        }
        let mut acc = std::mem::replace(self, Coeff::ONE).into_rational();
        exact(&mut acc, r);
        *self = Coeff::Big(acc);
    }

    fn is_zero(&self) -> bool {
        match self {
            Coeff::Small(n, _) => *n == 0,
            Coeff::Big(r) => r.is_zero(),
        }
    }

    fn is_one(&self) -> bool {
        match self {
            Coeff::Small(n, d) => *n == 1 && *d == 1,
            Coeff::Big(r) => r.is_one(),
        }
    }

    fn into_rational(self) -> Rational {
        match self {
            Coeff::Small(n, d) => Rational::new_raw(BigInt::from(n), BigInt::from(d)),
            Coeff::Big(r) => r,
        }
    }
}

/// The order of two rationals: `num-rational`'s `cmp` (a continued-fraction walk with
/// divisions), with a cross-multiplication in `i128` when every part fits in an `i64`.
pub(crate) fn cmp_rational(a: &Rational, b: &Rational) -> Ordering {
    match (small_parts(a), small_parts(b)) {
        (Some((an, ad)), Some((bn, bd))) => {
            // Denominators are positive, so the cross products compare like the values.
            (i128::from(an) * i128::from(bd)).cmp(&(i128::from(bn) * i128::from(ad)))
        }
        _ => a.cmp(b),
    }
}

/// The name of an expression node inside its [`Pool`].
///
/// Ids are dense indices into the pool's node vector. Because a node can only be added
/// after its children, a child's id is always smaller than its parent's; iterating ids in
/// ascending order therefore visits children before parents (the arena is topologically
/// sorted), which lets every traversal here be a loop instead of a recursion.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct ExprId(u32);

impl ExprId {
    /// The dense index of this id in its pool.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// An interned symbol name (state, input, parameter, gain, `t`, reference component).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct SymId(u32);

impl SymId {
    /// The dense index of this symbol in its pool.
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// The functions of the system-file grammar that stay functions in the arena.
///
/// `sqrt(a)` and `pow(a, b)` are not here: they become powers (`a^(1/2)`, `a^b`).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Func {
    /// sine
    Sin,
    /// cosine
    Cos,
    /// tangent
    Tan,
    /// arcsine
    Asin,
    /// arccosine
    Acos,
    /// arctangent
    Atan,
    /// hyperbolic sine
    Sinh,
    /// hyperbolic cosine
    Cosh,
    /// hyperbolic tangent
    Tanh,
    /// natural exponential
    Exp,
    /// natural logarithm
    Log,
    /// absolute value (not smooth)
    Abs,
    /// sign function, -1, 0 or 1 (not smooth)
    Sign,
    /// two-argument arctangent `atan2(y, x)`
    Atan2,
    /// minimum of two values (not smooth)
    Min,
    /// maximum of two values (not smooth)
    Max,
}

impl Func {
    /// Every function, in the order of the spec's grammar.
    pub const ALL: [Func; 16] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Asin,
        Func::Acos,
        Func::Atan,
        Func::Sinh,
        Func::Cosh,
        Func::Tanh,
        Func::Exp,
        Func::Log,
        Func::Abs,
        Func::Sign,
        Func::Atan2,
        Func::Min,
        Func::Max,
    ];

    /// The name used in the system-file grammar.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Atan => "atan",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Tanh => "tanh",
            Func::Exp => "exp",
            Func::Log => "log",
            Func::Abs => "abs",
            Func::Sign => "sign",
            Func::Atan2 => "atan2",
            Func::Min => "min",
            Func::Max => "max",
        }
    }

    /// Looks a function up by its grammar name (`sqrt` and `pow` are handled by the parser).
    pub fn from_name(name: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == name)
    }

    /// How many arguments the function takes.
    pub fn arity(self) -> usize {
        match self {
            Func::Atan2 | Func::Min | Func::Max => 2,
            _ => 1,
        }
    }

    /// Whether the function is smooth wherever it is defined; the non-smooth ones cannot be
    /// differentiated by a design.
    pub fn is_smooth(self) -> bool {
        !matches!(self, Func::Abs | Func::Sign | Func::Min | Func::Max)
    }
}

/// One node of the arena. Operands of [`Node::Add`] and [`Node::Mul`] are sorted and, for
/// products, a numeric coefficient (never 0 or 1) comes first.
///
/// Equality and hashing read a constant by its numerator and denominator: every rational
/// in a pool is reduced with a positive denominator (as `num-rational` builds them), so
/// this is equality of values, without `num-rational`'s value-based `Eq` and `Hash`
/// (which walk the continued fraction with big-integer divisions).
#[derive(Clone, Debug)]
pub enum Node {
    /// An exact rational constant.
    Num(Box<Rational>),
    /// The constant π.
    Pi,
    /// A named symbol.
    Sym(SymId),
    /// A sum of at least two terms, at most one of them numeric (and then first).
    Add(Box<[ExprId]>),
    /// A product of at least two factors, at most one of them numeric (and then first).
    Mul(Box<[ExprId]>),
    /// `base ^ exponent`.
    Pow(ExprId, ExprId),
    /// A function call with its arguments.
    Call(Func, Box<[ExprId]>),
}

impl PartialEq for Node {
    fn eq(&self, other: &Node) -> bool {
        match (self, other) {
            (Node::Num(a), Node::Num(b)) => a.numer() == b.numer() && a.denom() == b.denom(),
            (Node::Pi, Node::Pi) => true,
            (Node::Sym(a), Node::Sym(b)) => a == b,
            (Node::Add(a), Node::Add(b)) | (Node::Mul(a), Node::Mul(b)) => a == b,
            (Node::Pow(a, x), Node::Pow(b, y)) => a == b && x == y,
            (Node::Call(f, a), Node::Call(g, b)) => f == g && a == b,
            _ => false,
        }
    }
}

impl Eq for Node {}

impl std::hash::Hash for Node {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        match self {
            // [`Pool::num`] hashes a constant it has not boxed yet the same way.
            Node::Num(r) => hash_num(r, state),
            Node::Pi => 1u8.hash(state),
            Node::Sym(s) => {
                2u8.hash(state);
                s.hash(state);
            }
            Node::Add(xs) => {
                3u8.hash(state);
                xs.hash(state);
            }
            Node::Mul(xs) => {
                4u8.hash(state);
                xs.hash(state);
            }
            Node::Pow(b, e) => {
                5u8.hash(state);
                b.hash(state);
                e.hash(state);
            }
            Node::Call(f, xs) => {
                6u8.hash(state);
                f.hash(state);
                xs.hash(state);
            }
        }
    }
}

/// The hash of `Node::Num(r)`, from the rational itself.
fn hash_num<H: std::hash::Hasher>(r: &Rational, state: &mut H) {
    use std::hash::Hash;
    0u8.hash(state);
    r.numer().hash(state);
    r.denom().hash(state);
}

/// The arena of canonical expressions.
///
/// # Invariants
/// * hash-consing: `add_node` returns the existing id for a node equal to one already in
///   the pool, so structural equality of canonical expressions is id equality;
/// * topological order: every child id is smaller than its parent's id (checked with
///   `debug_assert!` when a node is added).
#[derive(Clone)]
pub struct Pool {
    nodes: Vec<Node>,
    /// The hash-consing table: a node's hash → the newest node with that hash; the others
    /// follow through `same_hash`. It holds ids, not nodes, so every node (and its list of
    /// children) is stored once, in `nodes`: a table keyed by the nodes themselves doubled
    /// the pool's memory, which is most of the peak memory of long chains.
    memo: FxHashMap<u64, ExprId>,
    /// For each node, the next older node with the same hash (`NO_NODE` at the end).
    same_hash: Vec<ExprId>,
    names: Vec<String>,
    /// Each symbol's position among all names in their natural order ([`natural_cmp`]):
    /// the canonical order compares symbols so often (a quarter of a long BaCLNS
    /// derivation, comparing names digit run by digit run) that it compares these instead.
    sym_rank: Vec<u32>,
    by_name: FxHashMap<String, SymId>,
    diff_memo: FxHashMap<(ExprId, SymId), ExprId>,
    /// Time derivatives along each flow seen so far (few flows per pool: one per design).
    flow_memos: Vec<(diff::FlowKey, std::collections::HashMap<ExprId, ExprId>)>,
    expand_memo: FxHashMap<ExprId, ExprId>,
}

impl Default for Pool {
    fn default() -> Pool {
        Pool::new()
    }
}

/// The end of a `same_hash` chain (never a node's id: the pool stops below it).
const NO_NODE: ExprId = ExprId(u32::MAX);

/// The hash of a node in the hash-consing table.
fn node_hash(node: &Node) -> u64 {
    use std::hash::BuildHasher;
    rustc_hash::FxBuildHasher.hash_one(node)
}

/// The id of the constant 0 in every pool.
const ZERO: ExprId = ExprId(0);
/// The id of the constant 1 in every pool.
const ONE: ExprId = ExprId(1);
/// The id of the constant −1 in every pool.
const MINUS_ONE: ExprId = ExprId(2);

impl Index<ExprId> for Pool {
    type Output = Node;
    fn index(&self, id: ExprId) -> &Node {
        &self.nodes[id.index()]
    }
}

fn rat(n: i64) -> Rational {
    Rational::from_integer(BigInt::from(n))
}

impl Pool {
    /// An empty pool.
    pub fn new() -> Pool {
        let mut pool = Pool {
            nodes: Vec::new(),
            memo: FxHashMap::default(),
            same_hash: Vec::new(),
            names: Vec::new(),
            sym_rank: Vec::new(),
            by_name: FxHashMap::default(),
            diff_memo: FxHashMap::default(),
            flow_memos: Vec::new(),
            expand_memo: FxHashMap::default(),
        };
        // The constants every construction step asks for get fixed ids, so `zero()`,
        // `one()` and `is_zero()` need no hashing.
        for (v, id) in [(0, ZERO), (1, ONE), (-1, MINUS_ONE)] {
            let got = pool.add_node(Node::Num(Box::new(rat(v))));
            debug_assert_eq!(got, id);
        }
        pool
    }

    /// How many distinct nodes the pool holds.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the pool holds no node yet.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Adds `node` as it is (it must already be canonical) and returns its id, or the id of
    /// the equal node already present.
    fn add_node(&mut self, node: Node) -> ExprId {
        let hash = node_hash(&node);
        match self.find(hash, |n| *n == node) {
            Some(id) => id,
            None => self.push_node(hash, node),
        }
    }

    /// Adds `node`, which is not in the pool yet and hashes to `hash`.
    fn push_node(&mut self, hash: u64, node: Node) -> ExprId {
        let id = ExprId(
            u32::try_from(self.nodes.len())
                .ok()
                .filter(|&i| i != NO_NODE.0)
                .expect("expression pool exceeds 2^32 - 1 nodes"),
        );
        debug_assert!(
            node_children(&node).iter().all(|c| *c < id),
            "children must be added before their parent"
        );
        self.nodes.push(node);
        let older = self.memo.insert(hash, id).unwrap_or(NO_NODE);
        self.same_hash.push(older);
        id
    }

    /// The id of the node with hash `hash` for which `equal` holds, if the pool has one.
    fn find(&self, hash: u64, equal: impl Fn(&Node) -> bool) -> Option<ExprId> {
        let mut at = *self.memo.get(&hash)?;
        while at != NO_NODE {
            if equal(&self.nodes[at.index()]) {
                return Some(at);
            }
            at = self.same_hash[at.index()];
        }
        None
    }

    // ----- leaves -------------------------------------------------------------------

    /// Interns a symbol name.
    pub fn symbol(&mut self, name: &str) -> SymId {
        if let Some(&s) = self.by_name.get(name) {
            return s;
        }
        let s = SymId(u32::try_from(self.names.len()).expect("more than 2^32 symbols"));
        // Names are distinct, and `natural_cmp` is a total order on distinct names.
        let rank = self
            .names
            .iter()
            .filter(|n| natural_cmp(n, name) == Ordering::Less)
            .count() as u32;
        for r in &mut self.sym_rank {
            if *r >= rank {
                *r += 1;
            }
        }
        self.sym_rank.push(rank);
        self.names.push(name.to_string());
        self.by_name.insert(name.to_string(), s);
        s
    }

    /// [`natural_cmp`] of the names of two interned symbols.
    fn cmp_symbols(&self, a: SymId, b: SymId) -> Ordering {
        self.sym_rank[a.index()].cmp(&self.sym_rank[b.index()])
    }

    /// Looks up an already interned symbol.
    pub fn lookup_symbol(&self, name: &str) -> Option<SymId> {
        self.by_name.get(name).copied()
    }

    /// The name of an interned symbol.
    pub fn name(&self, s: SymId) -> &str {
        &self.names[s.index()]
    }

    /// How many symbols have been interned.
    pub fn symbol_count(&self) -> usize {
        self.names.len()
    }

    /// The expression consisting of the symbol `s`.
    pub fn sym(&mut self, s: SymId) -> ExprId {
        self.add_node(Node::Sym(s))
    }

    /// The expression consisting of the symbol named `name` (interned if new).
    pub fn var(&mut self, name: &str) -> ExprId {
        let s = self.symbol(name);
        self.sym(s)
    }

    /// An exact rational constant.
    pub fn num(&mut self, value: Rational) -> ExprId {
        // Looked up before it is boxed: most constants asked for are in the pool already.
        let hash = {
            use std::hash::{BuildHasher, Hasher};
            let mut h = rustc_hash::FxBuildHasher.build_hasher();
            hash_num(&value, &mut h);
            h.finish()
        };
        let same = |n: &Node| matches!(n, Node::Num(r) if r.numer() == value.numer() && r.denom() == value.denom());
        match self.find(hash, same) {
            Some(id) => id,
            None => self.push_node(hash, Node::Num(Box::new(value))),
        }
    }

    /// An integer constant.
    pub fn int(&mut self, value: i64) -> ExprId {
        self.num(rat(value))
    }

    /// The constant `p/q`.
    ///
    /// # Panics
    /// When `q == 0`.
    pub fn frac(&mut self, p: i64, q: i64) -> ExprId {
        self.num(Rational::new(BigInt::from(p), BigInt::from(q)))
    }

    /// The constant 0.
    pub fn zero(&mut self) -> ExprId {
        ZERO
    }

    /// The constant 1.
    pub fn one(&mut self) -> ExprId {
        ONE
    }

    /// The constant π.
    pub fn pi(&mut self) -> ExprId {
        self.add_node(Node::Pi)
    }

    /// The constant e, represented as `exp(1)`.
    pub fn e(&mut self) -> ExprId {
        let one = self.one();
        self.call(Func::Exp, &[one])
    }

    /// The numeric value of `id` if it is a constant node.
    pub fn as_num(&self, id: ExprId) -> Option<&Rational> {
        match &self[id] {
            Node::Num(r) => Some(r),
            _ => None,
        }
    }

    /// Whether `id` is the constant 0.
    pub fn is_zero(&self, id: ExprId) -> bool {
        // Hash-consing makes the constant 0 a single node.
        id == ZERO
    }

    /// Whether `id` is the constant 1.
    pub fn is_one(&self, id: ExprId) -> bool {
        id == ONE
    }

    // ----- arithmetic ---------------------------------------------------------------

    /// `a + b`.
    pub fn add2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.add(&[a, b])
    }

    /// `a - b`.
    pub fn sub(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let nb = self.neg(b);
        self.add(&[a, nb])
    }

    /// `-a`.
    pub fn neg(&mut self, a: ExprId) -> ExprId {
        self.mul(&[MINUS_ONE, a])
    }

    /// `a * b`.
    pub fn mul2(&mut self, a: ExprId, b: ExprId) -> ExprId {
        self.mul(&[a, b])
    }

    /// `a / b`, as `a * b^-1`.
    pub fn div(&mut self, a: ExprId, b: ExprId) -> ExprId {
        let inv = self.recip(b);
        self.mul(&[a, inv])
    }

    /// `1 / a`, as `a^-1`.
    pub fn recip(&mut self, a: ExprId) -> ExprId {
        self.pow(a, MINUS_ONE)
    }

    /// `a^k` for an integer `k`.
    pub fn powi(&mut self, a: ExprId, k: i64) -> ExprId {
        let k = self.int(k);
        self.pow(a, k)
    }

    /// `c * a` for a rational `c`.
    pub fn scale(&mut self, c: Rational, a: ExprId) -> ExprId {
        let c = self.num(c);
        self.mul(&[c, a])
    }

    /// Splits a term into its rational coefficient and the rest (`3*x*y` → `(3, x*y)`).
    pub fn split_coeff(&mut self, id: ExprId) -> (Rational, ExprId) {
        match &self[id] {
            Node::Num(r) => {
                let r = (**r).clone();
                (r, self.one())
            }
            Node::Mul(fs) => match &self[fs[0]] {
                Node::Num(c) => {
                    let c = (**c).clone();
                    let rest: Vec<ExprId> = fs[1..].to_vec();
                    let rest = if rest.len() == 1 {
                        rest[0]
                    } else {
                        self.add_node(Node::Mul(rest.into_boxed_slice()))
                    };
                    (c, rest)
                }
                _ => (Rational::one(), id),
            },
            _ => (Rational::one(), id),
        }
    }

    /// Builds `c * rest` from a coefficient and a coefficient-free canonical term without
    /// re-canonicalising (the same node [`Pool::mul`] would build).
    fn with_coeff(&mut self, c: Rational, rest: ExprId) -> ExprId {
        if c.is_zero() {
            return self.zero();
        }
        if self.is_one(rest) {
            return self.num(c);
        }
        if c.is_one() {
            return rest;
        }
        let cid = self.num(c);
        let mut fs = vec![cid];
        match &self[rest] {
            Node::Mul(rs) => fs.extend_from_slice(rs),
            _ => fs.push(rest),
        }
        self.add_node(Node::Mul(fs.into_boxed_slice()))
    }

    /// How many operands `items` has once the ones where `nested` holds are flattened
    /// one level (canonical sums and products are flat, so one level is all).
    fn flat_len(&self, items: &[ExprId], nested: impl Fn(&Node) -> bool) -> usize {
        items
            .iter()
            .map(|&i| match &self[i] {
                Node::Add(xs) | Node::Mul(xs) if nested(&self[i]) => xs.len(),
                _ => 1,
            })
            .sum()
    }

    /// The canonical sum of `terms`.
    pub fn add(&mut self, terms: &[ExprId]) -> ExprId {
        // Flatten and split every term into (rest, coefficient node, term): the same split
        // as `split_coeff`, without copying the coefficient.
        let mut constant = Coeff::ZERO;
        // Sized for the flattened terms (operands are flat already), so nothing regrows.
        let flat = self.flat_len(terms, |n| matches!(n, Node::Add(_)));
        let mut parts: Vec<(ExprId, ExprId, ExprId)> = Vec::with_capacity(flat);
        let mut stack: Vec<ExprId> = Vec::with_capacity(flat);
        stack.extend(terms.iter().rev());
        while let Some(t) = stack.pop() {
            match &self[t] {
                Node::Num(r) => constant.add_assign(r),
                Node::Add(xs) => stack.extend(xs.iter().rev()),
                Node::Mul(fs) if matches!(self[fs[0]], Node::Num(_)) => {
                    let c = fs[0];
                    let rest = if fs.len() == 2 {
                        fs[1]
                    } else {
                        let rest: Box<[ExprId]> = fs[1..].into();
                        self.add_node(Node::Mul(rest))
                    };
                    parts.push((rest, c, t));
                }
                _ => parts.push((t, ONE, t)),
            }
        }
        // Collect like terms: sorting by id groups equal rests; the final order is structural.
        // A rest that occurs once keeps its term as it was (`with_coeff` would rebuild that
        // very node).
        parts.sort_by_key(|p| p.0);
        let mut out: Vec<ExprId> = Vec::with_capacity(parts.len() + 1);
        let mut start = 0;
        while start < parts.len() {
            let rest = parts[start].0;
            let mut end = start + 1;
            while end < parts.len() && parts[end].0 == rest {
                end += 1;
            }
            if end == start + 1 {
                out.push(parts[start].2);
            } else {
                let mut c = Coeff::ZERO;
                for p in &parts[start..end] {
                    match &self[p.1] {
                        Node::Num(r) => c.add_assign(r),
                        _ => unreachable!("a coefficient is a number"),
                    }
                }
                if !c.is_zero() {
                    let term = if c.is_one() {
                        rest
                    } else {
                        self.with_coeff(c.into_rational(), rest)
                    };
                    out.push(term);
                }
            }
            start = end;
        }
        out.sort_by(|a, b| self.cmp_structural(*a, *b));
        if !constant.is_zero() {
            let c = self.coeff_num(constant);
            out.insert(0, c);
        }
        match out.len() {
            0 => self.zero(),
            1 => out[0],
            _ => self.add_node(Node::Add(out.into_boxed_slice())),
        }
    }

    /// Splits a factor into base and exponent (`x^3` → `(x, 3)`, `y` → `(y, 1)`).
    fn split_pow(&mut self, id: ExprId) -> (ExprId, ExprId) {
        match &self[id] {
            Node::Pow(b, e) => (*b, *e),
            _ => (id, self.one()),
        }
    }

    /// The canonical product of `factors`.
    pub fn mul(&mut self, factors: &[ExprId]) -> ExprId {
        let mut coeff = Coeff::ONE;
        // Sized for the flattened factors (operands are flat already), so nothing regrows.
        let flat = self.flat_len(factors, |n| matches!(n, Node::Mul(_)));
        let mut parts: Vec<(ExprId, ExprId)> = Vec::with_capacity(flat);
        let mut exp_args: Vec<ExprId> = Vec::new();
        let mut stack: Vec<ExprId> = Vec::with_capacity(flat);
        stack.extend(factors.iter().rev());
        while let Some(f) = stack.pop() {
            match &self[f] {
                Node::Num(r) => {
                    if r.is_zero() {
                        return self.zero();
                    }
                    coeff.mul_assign(r);
                }
                Node::Mul(xs) => stack.extend(xs.iter().rev()),
                // exp(a)*exp(b) = exp(a + b): merged so that `exp(a)*exp(-a)` and `e*(1/e)`
                // are 1 by construction (powers of exp are already exp of a product).
                Node::Call(Func::Exp, args) => exp_args.push(args[0]),
                _ => {
                    let be = self.split_pow(f);
                    parts.push(be);
                }
            }
        }
        match exp_args.len() {
            0 => {}
            1 => parts.push((self.call(Func::Exp, &exp_args), ONE)),
            _ => {
                let arg = self.add(&exp_args);
                let merged = self.call(Func::Exp, &[arg]);
                // exp(0) folds to 1; any other argument stays a call.
                if !self.is_one(merged) {
                    parts.push((merged, ONE));
                }
            }
        }
        parts.sort_by_key(|p| p.0);
        // One more for the coefficient, inserted first below.
        let mut out: Vec<ExprId> = Vec::with_capacity(parts.len() + 1);
        let mut needs_refold = false;
        // Runs of equal bases (the parts are sorted by base) merge their exponents.
        let mut start = 0;
        while start < parts.len() {
            let b = parts[start].0;
            let mut end = start + 1;
            while end < parts.len() && parts[end].0 == b {
                end += 1;
            }
            let run = start..end;
            start = end;
            let f = if run.len() == 1 {
                let e = parts[run.start].1;
                // The factor was canonical already; rebuild it only if it was a bare base.
                if self.is_one(e) {
                    b
                } else {
                    self.add_node(Node::Pow(b, e))
                }
            } else {
                let es: Vec<ExprId> = parts[run].iter().map(|p| p.1).collect();
                let e = self.add(&es);
                let f = self.pow(b, e);
                // A merge can also change the base ((x^2)^(1/2) * (x^2)^(1/2) = x^2, and
                // exp(a)^2 = exp(2*a)), and the new base may be another factor's: fold again.
                if matches!(self[f], Node::Num(_) | Node::Mul(_)) || self.split_pow(f).0 != b {
                    needs_refold = true;
                }
                f
            };
            if !self.is_one(f) {
                out.push(f);
            }
        }
        if needs_refold {
            // A merge produced a constant or a product (e.g. sqrt(2)*sqrt(2) = 2): fold again.
            let c = self.coeff_num(coeff);
            out.push(c);
            return self.mul(&out);
        }
        if coeff.is_zero() {
            return self.zero();
        }
        out.sort_by(|a, b| self.cmp_factor(*a, *b));
        if !coeff.is_one() {
            let c = self.coeff_num(coeff);
            out.insert(0, c);
        }
        match out.len() {
            0 => self.one(),
            1 => out[0],
            _ => self.add_node(Node::Mul(out.into_boxed_slice())),
        }
    }

    /// The constant node of a product's coefficient (the fixed ids of 0, 1 and -1 without
    /// building a rational).
    fn coeff_num(&mut self, c: Coeff) -> ExprId {
        match c {
            Coeff::Small(0, _) => ZERO,
            Coeff::Small(1, 1) => ONE,
            Coeff::Small(-1, 1) => MINUS_ONE,
            c => self.num(c.into_rational()),
        }
    }

    /// The canonical power `base ^ exponent`.
    pub fn pow(&mut self, base: ExprId, exponent: ExprId) -> ExprId {
        if self.is_zero(exponent) {
            return self.one();
        }
        if self.is_one(exponent) {
            return base;
        }
        if self.is_one(base) {
            return self.one();
        }
        let int_exp: Option<BigInt> = self
            .as_num(exponent)
            .filter(|r| r.is_integer())
            .map(|r| r.to_integer());
        if let (Some(b), Some(r)) = (self.as_num(base).cloned(), self.as_num(exponent).cloned()) {
            if b.is_zero() {
                if r.is_positive() {
                    return self.zero();
                }
                // 0 to a negative power: kept unevaluated (it evaluates to inf).
                return self.add_node(Node::Pow(base, exponent));
            }
            if let Some(v) = rational_pow(&b, &r) {
                return self.num(v);
            }
            // Pull out the sign and integer part of a rational exponent: 2^(3/2) = 2*2^(1/2).
            if !r.is_integer() && b.is_positive() {
                let fl = r.floor();
                // (Only when the integer part folds within the bit budget; 2^(10^6 + 1/2)
                // stays as it is.)
                if let Some(whole) = rational_pow(&b, &fl).filter(|_| !fl.is_zero()) {
                    let frac_part = &r - &fl;
                    let fp = self.num(frac_part);
                    // Folded when rational ((1e400)^(1/2) = 1e200), as the printed
                    // `w*sqrt(b)` parses back.
                    let rest = self.pow(base, fp);
                    let w = self.num(whole);
                    return self.mul(&[w, rest]);
                }
            }
            return self.add_node(Node::Pow(base, exponent));
        }
        match self[base].clone() {
            Node::Pow(b, e) if int_exp.is_some() => {
                let ne = self.mul(&[e, exponent]);
                return self.pow(b, ne);
            }
            Node::Mul(fs) if int_exp.is_some() => {
                let ps: Vec<ExprId> = fs.iter().map(|&f| self.pow(f, exponent)).collect();
                return self.mul(&ps);
            }
            Node::Call(Func::Exp, args) => {
                let ne = self.mul(&[args[0], exponent]);
                return self.call(Func::Exp, &[ne]);
            }
            _ => {}
        }
        self.add_node(Node::Pow(base, exponent))
    }

    /// `sqrt(a)`, as `a^(1/2)`.
    pub fn sqrt(&mut self, a: ExprId) -> ExprId {
        let h = self.frac(1, 2);
        self.pow(a, h)
    }

    /// Whether the expression's leading coefficient is negative (`-x`, `-2*x*y`, `-3`).
    fn has_negative_sign(&self, id: ExprId) -> bool {
        match &self[id] {
            Node::Num(r) => r.is_negative(),
            Node::Mul(fs) => matches!(&self[fs[0]], Node::Num(r) if r.is_negative()),
            _ => false,
        }
    }

    /// The canonical function call `f(args)`.
    ///
    /// # Panics
    /// When `args.len()` differs from `f.arity()` (the parser checks arity first).
    pub fn call(&mut self, f: Func, args: &[ExprId]) -> ExprId {
        assert_eq!(
            args.len(),
            f.arity(),
            "{} takes {} argument(s)",
            f.name(),
            f.arity()
        );
        let a = args[0];
        if args.len() == 1 {
            if let Some(v) = self.as_num(a).cloned() {
                if let Some(folded) = fold_call(f, &v) {
                    return self.num(folded);
                }
            }
            let odd = matches!(
                f,
                Func::Sin
                    | Func::Tan
                    | Func::Asin
                    | Func::Atan
                    | Func::Sinh
                    | Func::Tanh
                    | Func::Sign
            );
            let even = matches!(f, Func::Cos | Func::Cosh | Func::Abs);
            if (odd || even) && self.has_negative_sign(a) {
                let na = self.neg(a);
                let inner = self.call(f, &[na]);
                return if odd { self.neg(inner) } else { inner };
            }
            if f == Func::Log {
                if let Node::Call(Func::Exp, inner) = &self[a] {
                    return inner[0];
                }
            }
        } else {
            let b = args[1];
            if let (Some(x), Some(y)) = (self.as_num(a).cloned(), self.as_num(b).cloned()) {
                match f {
                    Func::Min => return self.num(x.min(y)),
                    Func::Max => return self.num(x.max(y)),
                    _ => {}
                }
            }
            if matches!(f, Func::Min | Func::Max) && a == b {
                return a;
            }
            if f == Func::Atan2
                && self.is_zero(a)
                && self.as_num(b).is_some_and(|r| r.is_positive())
            {
                return self.zero();
            }
        }
        let node = Node::Call(f, args.to_vec().into_boxed_slice());
        self.add_node(node)
    }

    // ----- order ----------------------------------------------------------------------

    fn rank(&self, id: ExprId) -> u8 {
        match &self[id] {
            Node::Num(_) => 0,
            Node::Pi => 1,
            Node::Sym(_) => 2,
            Node::Call(..) => 3,
            Node::Pow(..) => 4,
            Node::Mul(_) => 5,
            Node::Add(_) => 6,
        }
    }

    /// The total structural order used to sort operands. It depends only on the structure of
    /// the two expressions (symbol names compared in natural order, `x2 < x10`), never on ids
    /// or hashes, so canonical forms and everything printed from them are independent of the
    /// order in which expressions were built.
    pub fn cmp_structural(&self, a: ExprId, b: ExprId) -> Ordering {
        if a == b {
            return Ordering::Equal;
        }
        let (ra, rb) = (self.rank(a), self.rank(b));
        if ra != rb {
            return ra.cmp(&rb);
        }
        match (&self[a], &self[b]) {
            (Node::Num(x), Node::Num(y)) => cmp_rational(x, y),
            (Node::Sym(x), Node::Sym(y)) => self.cmp_symbols(*x, *y),
            (Node::Call(f, xs), Node::Call(g, ys)) => f.cmp(g).then_with(|| self.cmp_lists(xs, ys)),
            (Node::Pow(b1, e1), Node::Pow(b2, e2)) => self
                .cmp_structural(*b1, *b2)
                .then_with(|| self.cmp_structural(*e1, *e2)),
            (Node::Mul(xs), Node::Mul(ys)) | (Node::Add(xs), Node::Add(ys)) => {
                self.cmp_lists(xs, ys)
            }
            _ => unreachable!("equal ranks imply equal node kinds"),
        }
    }

    fn cmp_lists(&self, xs: &[ExprId], ys: &[ExprId]) -> Ordering {
        for (x, y) in xs.iter().zip(ys) {
            let o = self.cmp_structural(*x, *y);
            if o != Ordering::Equal {
                return o;
            }
        }
        xs.len().cmp(&ys.len())
    }

    /// Order of factors inside a product: by base, then exponent, so `k1*x1^2*x2` reads
    /// naturally.
    fn cmp_factor(&self, a: ExprId, b: ExprId) -> Ordering {
        let split = |id: ExprId| match &self[id] {
            Node::Pow(b, e) => (*b, Some(*e)),
            _ => (id, None),
        };
        let ((b1, e1), (b2, e2)) = (split(a), split(b));
        self.cmp_structural(b1, b2).then_with(|| match (e1, e2) {
            (None, None) => Ordering::Equal,
            (None, Some(_)) => Ordering::Less,
            (Some(_), None) => Ordering::Greater,
            (Some(x), Some(y)) => self.cmp_structural(x, y),
        })
    }

    // ----- traversal ------------------------------------------------------------------

    /// The children of a node, in operand order.
    pub fn children(&self, id: ExprId) -> Kids<'_> {
        node_children(&self[id])
    }

    /// Every node reachable from `roots`, in ascending id order (children first).
    pub fn reachable(&self, roots: &[ExprId]) -> Vec<ExprId> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack: Vec<ExprId> = roots.to_vec();
        let mut out = Vec::new();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            out.push(id);
            stack.extend_from_slice(&self.children(id));
        }
        out.sort_unstable();
        out
    }

    /// The nodes reachable from `root` without passing through one where `done` holds (those
    /// are left out), in ascending id order: what a memoised pass (differentiation,
    /// expansion) still has to compute, children before parents. A hash set rather than
    /// [`reachable`](Pool::reachable)'s table keeps a call on a small, mostly memoised
    /// expression from costing the whole pool's size.
    pub(crate) fn pending(&self, root: ExprId, done: impl Fn(ExprId) -> bool) -> Vec<ExprId> {
        let mut todo = Vec::new();
        let mut seen: rustc_hash::FxHashSet<ExprId> = rustc_hash::FxHashSet::default();
        let mut stack = vec![root];
        while let Some(id) = stack.pop() {
            if done(id) || !seen.insert(id) {
                continue;
            }
            todo.push(id);
            stack.extend_from_slice(&self.children(id));
        }
        todo.sort_unstable();
        todo
    }

    /// The number of distinct nodes reachable from `roots` (the DAG size).
    pub fn dag_size(&self, roots: &[ExprId]) -> usize {
        self.reachable(roots).len()
    }

    /// The symbols that occur in `id`, sorted by natural name order.
    pub fn free_symbols(&self, id: ExprId) -> Vec<SymId> {
        let mut syms: Vec<SymId> = self
            .reachable(&[id])
            .into_iter()
            .filter_map(|n| match self[n] {
                Node::Sym(s) => Some(s),
                _ => None,
            })
            .collect();
        syms.sort_by(|a, b| self.cmp_symbols(*a, *b));
        syms.dedup();
        syms
    }

    /// Whether `id` depends on the symbol `s`.
    pub fn depends_on(&self, id: ExprId, s: SymId) -> bool {
        self.reachable(&[id])
            .into_iter()
            .any(|n| self[n] == Node::Sym(s))
    }

    /// Replaces symbols by expressions everywhere in `id` (simultaneously).
    pub fn substitute(&mut self, id: ExprId, map: &[(SymId, ExprId)]) -> ExprId {
        self.substitute_many(&[id], map)[0]
    }

    /// [`Pool::substitute`] for several roots at once, sharing the work on common nodes.
    pub fn substitute_many(&mut self, roots: &[ExprId], map: &[(SymId, ExprId)]) -> Vec<ExprId> {
        let order = self.reachable(roots);
        let mut new: FxHashMap<ExprId, ExprId> =
            FxHashMap::with_capacity_and_hasher(order.len(), Default::default());
        for id in order {
            let node = self[id].clone();
            let r = match node {
                Node::Sym(s) => map.iter().find(|(k, _)| *k == s).map_or(id, |(_, v)| *v),
                Node::Num(_) | Node::Pi => id,
                Node::Add(xs) => {
                    let ys: Vec<ExprId> = xs.iter().map(|x| new[x]).collect();
                    if ys[..] == xs[..] {
                        id
                    } else {
                        self.add(&ys)
                    }
                }
                Node::Mul(xs) => {
                    let ys: Vec<ExprId> = xs.iter().map(|x| new[x]).collect();
                    if ys[..] == xs[..] {
                        id
                    } else {
                        self.mul(&ys)
                    }
                }
                Node::Pow(b, e) => {
                    let (nb, ne) = (new[&b], new[&e]);
                    if nb == b && ne == e {
                        id
                    } else {
                        self.pow(nb, ne)
                    }
                }
                Node::Call(f, xs) => {
                    let ys: Vec<ExprId> = xs.iter().map(|x| new[x]).collect();
                    if ys[..] == xs[..] {
                        id
                    } else {
                        self.call(f, &ys)
                    }
                }
            };
            new.insert(id, r);
        }
        roots.iter().map(|r| new[r]).collect()
    }
}

/// The children of a node, borrowed or (for a power) copied into a pair.
pub enum Kids<'a> {
    /// The operands of a sum, product or call.
    Slice(&'a [ExprId]),
    /// The base and exponent of a power.
    Pair([ExprId; 2]),
}

impl std::ops::Deref for Kids<'_> {
    type Target = [ExprId];
    fn deref(&self) -> &[ExprId] {
        match self {
            Kids::Slice(s) => s,
            Kids::Pair(p) => p,
        }
    }
}

fn node_children(node: &Node) -> Kids<'_> {
    match node {
        Node::Num(_) | Node::Pi | Node::Sym(_) => Kids::Slice(&[]),
        Node::Add(xs) | Node::Mul(xs) | Node::Call(_, xs) => Kids::Slice(xs),
        Node::Pow(b, e) => Kids::Pair([*b, *e]),
    }
}

/// Natural order of names: digit runs compare numerically, so `x2 < x10`.
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    let (ab, bb) = (a.as_bytes(), b.as_bytes());
    let (mut i, mut j) = (0, 0);
    while i < ab.len() && j < bb.len() {
        if ab[i].is_ascii_digit() && bb[j].is_ascii_digit() {
            let si = i;
            while i < ab.len() && ab[i].is_ascii_digit() {
                i += 1;
            }
            let sj = j;
            while j < bb.len() && bb[j].is_ascii_digit() {
                j += 1;
            }
            let (na, nb) = (
                a[si..i].trim_start_matches('0'),
                b[sj..j].trim_start_matches('0'),
            );
            let o = na.len().cmp(&nb.len()).then_with(|| na.cmp(nb));
            if o != Ordering::Equal {
                return o;
            }
        } else {
            let o = ab[i].cmp(&bb[j]);
            if o != Ordering::Equal {
                return o;
            }
            i += 1;
            j += 1;
        }
    }
    (ab.len() - i).cmp(&(bb.len() - j)).then_with(|| a.cmp(b))
}

/// The largest constant (in bits of numerator plus denominator) that folding a power of
/// a rational may produce. `1e1000^1000` would need 3.3 million bits, and every later
/// operation on it (coefficients of derivatives, the zero test, printing) would pay for
/// them; such a power stays a symbolic `Pow` node instead, which every consumer handles.
pub const FOLD_MAX_BITS: u64 = 1_024;

/// `b^k` for an integer `k` when the result stays within [`FOLD_MAX_BITS`]; `None` for
/// `0^k` with `k < 0` and for results that would be too large to fold.
pub fn rational_powi(b: &Rational, k: &BigInt) -> Option<Rational> {
    if k.is_zero() {
        return Some(Rational::one());
    }
    if b.is_zero() {
        return k.is_positive().then(Rational::zero);
    }
    if b.abs().is_one() {
        let odd = num_integer::Integer::is_odd(k);
        return Some(if b.is_negative() && odd {
            -Rational::one()
        } else {
            Rational::one()
        });
    }
    // |b|^k has about k*bits(b) bits. A reciprocal is never larger than `b` itself, and
    // must fold whatever its size: the printed `p/q` of a folded constant parses back
    // through `q^-1`.
    let bits = b.numer().bits() + b.denom().bits() - 1;
    let k_abs = k.abs().to_u64().filter(|&a| a <= u64::from(u32::MAX))?;
    if k_abs > 1 && bits.saturating_mul(k_abs) > FOLD_MAX_BITS {
        return None;
    }
    let k_abs = u32::try_from(k_abs).ok()?;
    let p = num_traits::pow::Pow::pow(b, k_abs);
    Some(if k.is_negative() { p.recip() } else { p })
}

/// `b^r` when it is rational: integer `r` (bounded so constants stay small, see
/// [`FOLD_MAX_BITS`]), or a rational `r = p/q` with `b` a perfect `q`-th power.
fn rational_pow(b: &Rational, r: &Rational) -> Option<Rational> {
    if r.is_integer() {
        return rational_powi(b, &r.to_integer());
    }
    if !b.is_positive() {
        return None;
    }
    let q = r.denom().to_u32()?;
    if q > 64 {
        return None;
    }
    let root = |n: &BigInt| -> Option<BigInt> {
        let c = n.nth_root(q);
        (num_traits::pow::Pow::pow(&c, q) == *n).then_some(c)
    };
    let base = Rational::new(root(b.numer())?, root(b.denom())?);
    rational_powi(&base, r.numer())
}

/// Exact values of functions at rational points, where they are rational.
fn fold_call(f: Func, v: &Rational) -> Option<Rational> {
    let zero = v.is_zero();
    match f {
        Func::Sin | Func::Tan | Func::Asin | Func::Atan | Func::Sinh | Func::Tanh if zero => {
            Some(Rational::zero())
        }
        Func::Cos | Func::Cosh | Func::Exp if zero => Some(Rational::one()),
        Func::Log if v.is_one() => Some(Rational::zero()),
        Func::Acos if v.is_one() => Some(Rational::zero()),
        Func::Abs => Some(v.abs()),
        Func::Sign => Some(if zero {
            Rational::zero()
        } else {
            rat(if v.is_positive() { 1 } else { -1 })
        }),
        _ => None,
    }
}

impl fmt::Debug for Pool {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Pool")
            .field("nodes", &self.nodes.len())
            .field("symbols", &self.names)
            .finish()
    }
}

impl Pool {
    /// The size of `id` printed as a tree (shared nodes counted at every use), saturating at
    /// `cap`: tells whether printing a DAG without sharing is reasonable.
    pub fn tree_size(&self, id: ExprId, cap: usize) -> usize {
        let order = self.reachable(&[id]);
        let mut sizes: Vec<usize> = Vec::with_capacity(order.len());
        for &n in &order {
            let s = self.children(n).iter().fold(1usize, |acc, c| {
                acc.saturating_add(sizes[order.binary_search(c).expect("reachable")])
            });
            sizes.push(s.min(cap));
        }
        sizes[sizes.len() - 1]
    }
}

impl Pool {
    /// The id of the expression `Sym(s)` if it was ever built.
    pub fn lookup_sym_expr(&self, s: SymId) -> Option<ExprId> {
        let node = Node::Sym(s);
        self.find(node_hash(&node), |n| *n == node)
    }
}

#[cfg(test)]
mod rational_fast_path_tests {
    use super::*;

    /// Reduced rationals whose parts span the 64-bit boundary the fast paths test against.
    fn samples() -> Vec<Rational> {
        let ints: Vec<i64> = vec![
            0,
            1,
            -1,
            2,
            -3,
            7,
            10,
            -100,
            1 << 31,
            -(1 << 40),
            1 << 62,
            i64::MAX,
            i64::MIN + 1,
            i64::MIN,
        ];
        let mut out = Vec::new();
        for &n in &ints {
            for &d in ints.iter().filter(|&&d| d > 0) {
                out.push(Rational::new(BigInt::from(n), BigInt::from(d)));
            }
        }
        out.push(Rational::new(BigInt::from(u64::MAX) * 3, BigInt::from(7)));
        out
    }

    fn same(a: &Rational, b: &Rational) -> bool {
        a.numer() == b.numer() && a.denom() == b.denom()
    }

    #[test]
    fn machine_integer_arithmetic_gives_num_rationals_values_and_parts() {
        let xs = samples();
        for a in &xs {
            for b in &xs {
                if let Some(s) = add_small(a, b) {
                    assert!(same(&s, &(a + b)), "{a} + {b}");
                }
                if let Some(p) = mul_small(a, b) {
                    assert!(same(&p, &(a * b)), "{a} * {b}");
                }
                let (mut s, mut p) = (a.clone(), a.clone());
                add_assign_exact(&mut s, b);
                mul_assign_exact(&mut p, b);
                assert!(same(&s, &(a + b)) && same(&p, &(a * b)), "{a}, {b}");
                assert_eq!(cmp_rational(a, b), a.cmp(b), "{a} <=> {b}");
                let mut c = Coeff::ONE;
                c.mul_assign(a);
                c.mul_assign(b);
                assert!(same(&c.into_rational(), &(a * b)), "coeff {a} * {b}");
                let mut c = Coeff::ZERO;
                c.add_assign(a);
                c.add_assign(b);
                let sum = a + b;
                assert_eq!(c.is_zero(), sum.is_zero());
                assert_eq!(c.is_one(), sum.is_one());
                assert!(same(&c.into_rational(), &sum), "coeff {a} + {b}");
            }
        }
    }

    #[test]
    fn constants_are_hash_consed_by_value() {
        let mut p = Pool::new();
        let half = p.num(Rational::new(BigInt::from(2), BigInt::from(4)));
        assert_eq!(half, p.frac(1, 2));
        assert_eq!(p.frac(-3, -6), half);
        assert_eq!(p.int(1), p.one());
        assert_eq!(p.frac(-4, 4), p.int(-1));
    }
}

#[cfg(test)]
mod symbol_order_tests {
    use super::*;

    #[test]
    fn symbol_ranks_follow_the_natural_order_of_names_in_any_interning_order() {
        let names = [
            "x10", "x2", "k1", "x1", "z", "x02", "theta", "k10", "k2", "a", "x", "yr1", "yr10",
            "x1a", "x1b", "_t", "Z",
        ];
        // Several interning orders: as listed, reversed, and interleaved.
        let orders: Vec<Vec<&str>> = vec![
            names.to_vec(),
            names.iter().rev().copied().collect(),
            names
                .iter()
                .step_by(2)
                .chain(names.iter().skip(1).step_by(2))
                .copied()
                .collect(),
        ];
        for order in orders {
            let mut pool = Pool::new();
            let ids: Vec<SymId> = order.iter().map(|n| pool.symbol(n)).collect();
            for (&a, na) in ids.iter().zip(&order) {
                for (&b, nb) in ids.iter().zip(&order) {
                    assert_eq!(pool.cmp_symbols(a, b), natural_cmp(na, nb), "{na} vs {nb}");
                }
            }
        }
    }
}

#[cfg(test)]
mod hash_consing_tests {
    use super::*;

    #[test]
    fn a_constant_looked_up_unboxed_is_the_node_interned_boxed() {
        let mut pool = Pool::new();
        assert_eq!(pool.int(0), pool.zero());
        assert_eq!(pool.int(1), pool.one());
        assert_eq!(pool.int(-1), MINUS_ONE);
        let half = pool.frac(1, 2);
        assert_eq!(pool.frac(2, 4), half);
        assert_eq!(
            pool.add_node(Node::Num(Box::new(Rational::new(3.into(), 6.into())))),
            half
        );
        let big = Rational::from_integer(BigInt::from(u64::MAX) * BigInt::from(u64::MAX));
        let a = pool.num(big.clone());
        assert_eq!(pool.num(big), a);
        assert_ne!(a, half);
        assert_eq!(pool.len(), 5);
    }
}
