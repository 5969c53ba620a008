//! The total structural order of expressions, which sorts the operands of sums and
//! products, and the natural order of symbol names it compares symbols by.

use std::cmp::Ordering;

use super::{cmp_rational, ExprId, Node, Pool, SymId};

impl Pool {
    /// [`natural_cmp`] of the names of two interned symbols.
    pub(super) fn cmp_symbols(&self, a: SymId, b: SymId) -> Ordering {
        self.sym_rank[a.index()].cmp(&self.sym_rank[b.index()])
    }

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
    pub(super) fn cmp_factor(&self, a: ExprId, b: ExprId) -> Ordering {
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
