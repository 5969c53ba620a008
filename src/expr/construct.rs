//! The canonicalising constructors of a [`Pool`]: sums, products, powers and calls.

use num_bigint::BigInt;
use num_traits::{One, Signed, Zero};

use super::pool::{MINUS_ONE, ONE, ZERO};
use super::rational::{fold_call, rational_pow, Coeff};
use super::{ExprId, Func, Node, Pool, Rational};

impl Pool {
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
}
