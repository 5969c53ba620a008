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
//! [`print`](mod@print) (the system-file grammar and LaTeX). The arena itself is split by
//! task: `pool` (storage, hash-consing, leaves), `construct` (the canonicalising
//! constructors), `rational` (exact arithmetic on constants), `order` (the structural
//! order) and `traverse` (traversals and substitution).

pub mod diff;
pub mod eval;
pub mod expand;
pub mod identity;
pub mod parse;
mod predict;
pub mod print;

mod construct;
mod order;
mod pool;
mod rational;
mod traverse;

pub use order::natural_cmp;
pub(crate) use rational::cmp_rational;
pub use rational::{rational_powi, FOLD_MAX_BITS};
pub use traverse::Kids;

use rustc_hash::FxHashMap;
use std::fmt;
use std::ops::Index;

/// Exact, arbitrary-precision rational numbers: every constant in an expression is one.
pub type Rational = num_rational::BigRational;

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

impl fmt::Debug for Pool {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Pool")
            .field("nodes", &self.nodes.len())
            .field("symbols", &self.names)
            .finish()
    }
}

impl Index<ExprId> for Pool {
    type Output = Node;
    fn index(&self, id: ExprId) -> &Node {
        &self.nodes[id.index()]
    }
}
