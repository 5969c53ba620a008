//! Traversals of a [`Pool`]: children, reachable nodes, free symbols, sizes and
//! substitution.

use rustc_hash::FxHashMap;

use super::{ExprId, Node, Pool, SymId};

impl Pool {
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

pub(super) fn node_children(node: &Node) -> Kids<'_> {
    match node {
        Node::Num(_) | Node::Pi | Node::Sym(_) => Kids::Slice(&[]),
        Node::Add(xs) | Node::Mul(xs) | Node::Call(_, xs) => Kids::Slice(xs),
        Node::Pow(b, e) => Kids::Pair([*b, *e]),
    }
}
