//! The node storage of a [`Pool`]: hash-consing, the interned symbols and the leaves
//! (symbols and constants).

use std::cmp::Ordering;

use num_bigint::BigInt;
use rustc_hash::FxHashMap;

use super::rational::rat;
use super::traverse::node_children;
use super::{hash_num, natural_cmp, ExprId, Func, Node, Pool, Rational, SymId};

/// The end of a `same_hash` chain (never a node's id: the pool stops below it).
const NO_NODE: ExprId = ExprId(u32::MAX);

/// The hash of a node in the hash-consing table.
fn node_hash(node: &Node) -> u64 {
    use std::hash::BuildHasher;
    rustc_hash::FxBuildHasher.hash_one(node)
}

/// The id of the constant 0 in every pool.
pub(super) const ZERO: ExprId = ExprId(0);
/// The id of the constant 1 in every pool.
pub(super) const ONE: ExprId = ExprId(1);
/// The id of the constant −1 in every pool.
pub(super) const MINUS_ONE: ExprId = ExprId(2);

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
    pub(super) fn add_node(&mut self, node: Node) -> ExprId {
        let hash = node_hash(&node);
        match self.find(hash, |n| *n == node) {
            Some(id) => id,
            None => self.push_node(hash, node),
        }
    }

    /// Adds `node`, which is not in the pool yet and hashes to `hash`.
    pub(super) fn push_node(&mut self, hash: u64, node: Node) -> ExprId {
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
    pub(super) fn find(&self, hash: u64, equal: impl Fn(&Node) -> bool) -> Option<ExprId> {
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

    /// The id of the expression `Sym(s)` if it was ever built.
    pub fn lookup_sym_expr(&self, s: SymId) -> Option<ExprId> {
        let node = Node::Sym(s);
        self.find(node_hash(&node), |n| *n == node)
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
