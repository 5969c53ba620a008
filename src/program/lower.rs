//! Lowering: canonical expressions → one straight-line [`Program`] per output set.
//!
//! The canonical arena ([`Pool`]) is a DAG of n-ary sums and products with rational
//! coefficients and exponents. Code wants something else: binary operations, subtraction
//! instead of negative coefficients, one division per product, small integer powers as
//! multiplications, and every value that is used twice computed once. This module builds
//! that form, a second hash-consed DAG of [`Op`]s over `f64`, and records how much it costs.
//!
//! The rules, applied to every canonical node reachable from the outputs:
//!
//! * a node without symbols is **folded** to an `f64` constant (`2*pi`, `sqrt(2)`, `e`);
//! * a **sum** becomes a chain of `+` and `-`: a term with a negative numeric coefficient
//!   (`-2*x`, `-y`, `-3`) is subtracted by its magnitude, the chain starts at the first
//!   positive term and a numeric constant goes last (`x*y - 2*z + 1`). Only a sum of
//!   negative terms starts with a negation (`-a - b`);
//! * a **product** becomes `c*f1*f2*…/(d1*d2*…)`: one division by the product of every
//!   factor with a negative integer or half-integer exponent; a coefficient of -1 becomes
//!   a negation;
//! * a **power** with an integer exponent `2 ≤ |k| ≤ 16` becomes multiplications by
//!   binary powering over shared powers (`x^2 = x*x`, `x^3 = x^2*x`, `x^4 = x^2*x^2`),
//!   so every power of one base reuses the smaller ones; `x^-k = 1/x^k`; a half-integer
//!   exponent `k + 1/2` becomes `x^k*sqrt(x)` (`x^(1/2) = sqrt(x)`, `x^(-1/2) = 1/sqrt(x)`);
//!   any other exponent is a call to `pow`;
//! * every **function call** is an operation of its own, shared like any other node.
//!
//! A lowered node used more than once (by other nodes or as an output) becomes a
//! temporary; the others are inlined into their single user. Printers walk the program
//! with [`Program::node`] and [`Program::temp_of`]; the simulation evaluates it through
//! [`Tape`].
//!
//! # Operation counts
//!
//! [`OpCount`] counts the operations of the program, each computed once: additions,
//! subtractions and negations (`add_sub`), multiplications (`mul`), divisions (`div`) and
//! function calls including `sqrt`, `pow`, `abs`, `sign`, `min`, `max` and `atan2`
//! (`calls`). Loads of inputs and constants cost nothing. Because every temporary is
//! computed once and every other operation appears exactly once in the printed code, the
//! count is exactly the number of operators and calls in the generated function bodies.
//!
//! # Factored or expanded
//!
//! Each output may come with an alternative root, typically its expanded sum-of-products
//! normal form ([`Output::expanded`]). Outputs are decided in order: for each, the
//! alternative that adds fewer operations to the program built so far wins (the
//! factored form on a tie), so sharing between outputs is taken into account.

use rustc_hash::FxHashMap as HashMap;

use num_traits::{One, Signed, ToPrimitive};

use super::latency::{latency, Latency};
use super::{BinOp, Choice, Form, Fun, Op, OpCount, Output, Program, ProgramError};
use crate::expr::eval::rational_to_f64;
use crate::expr::{ExprId, Node, Pool, Rational, SymId};

/// Integer exponents up to this magnitude become multiplications; larger ones call `pow`.
pub const MAX_POWER: u32 = 16;

/// Lowers `outputs` (expressions over the symbols `inputs`) to one program: input slot
/// `i` holds symbol `inputs[i]`.
///
/// # Errors
/// [`ProgramError::UnknownSymbol`] when an output mentions a symbol not in `inputs`.
pub fn lower(pool: &Pool, inputs: &[SymId], outputs: &[Output]) -> Result<Program, ProgramError> {
    let mut b = Builder::new(pool, inputs);
    let mut alts: Vec<(usize, Option<usize>)> = Vec::with_capacity(outputs.len());
    for out in outputs {
        let f = b.lower_root(out.factored)?;
        let e = match out.expanded {
            Some(e) if e != out.factored => Some(b.lower_root(e)?),
            _ => None,
        };
        alts.push((f, e));
    }
    if let Some(id) = b.underflow {
        return Err(ProgramError::Constant {
            function: "expression".to_string(),
            key: "dynamics".to_string(),
            value: pool.display(id).to_string(),
            problem: "is not 0 but rounds to 0 in f64",
        });
    }

    // Choose the form of each output by the latency model's estimate of the program so
    // far with it (then by the operations it adds, then factored).
    let mut chosen: Vec<usize> = Vec::with_capacity(outputs.len());
    let mut choices = Vec::with_capacity(outputs.len());
    let mut base = 0;
    for &(f, e) in &alts {
        chosen.push(f);
        let with_f = (b.latency(&chosen).cycles(), b.cost(&chosen).total());
        let choice = match e {
            Some(e) => {
                *chosen.last_mut().expect("just pushed") = e;
                let with_e = (b.latency(&chosen).cycles(), b.cost(&chosen).total());
                let (fo, eo) = (with_f.1 - base, with_e.1 - base);
                if with_e < with_f {
                    base = with_e.1;
                    Choice {
                        form: Form::Expanded,
                        factored_ops: fo,
                        expanded_ops: Some(eo),
                    }
                } else {
                    *chosen.last_mut().expect("just pushed") = f;
                    base = with_f.1;
                    Choice {
                        form: Form::Factored,
                        factored_ops: fo,
                        expanded_ops: Some(eo),
                    }
                }
            }
            None => {
                let fo = with_f.1 - base;
                base = with_f.1;
                Choice {
                    form: Form::Factored,
                    factored_ops: fo,
                    expanded_ops: None,
                }
            }
        };
        choices.push(choice);
    }

    Ok(b.finish(inputs, &chosen, choices))
}

/// Hash key of an [`Op`] (constants by their bit pattern).
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum Key {
    Input(usize),
    Const(u64),
    Neg(usize),
    Bin(BinOp, usize, usize),
    Call1(Fun, usize),
    Call2(Fun, usize, usize),
}

impl From<Op> for Key {
    fn from(op: Op) -> Key {
        match op {
            Op::Input(s) => Key::Input(s),
            Op::Const(c) => Key::Const(c.to_bits()),
            Op::Neg(a) => Key::Neg(a),
            Op::Bin(o, a, b) => Key::Bin(o, a, b),
            Op::Call1(f, a) => Key::Call1(f, a),
            Op::Call2(f, a, b) => Key::Call2(f, a, b),
        }
    }
}

struct Builder<'p> {
    pool: &'p Pool,
    slots: HashMap<SymId, usize>,
    ops: Vec<Op>,
    /// the cycle at which each node's value is ready, by the latency model
    ready: Vec<u64>,
    memo: HashMap<Key, usize>,
    /// canonical node → lowered value
    value: HashMap<ExprId, usize>,
    /// canonical node → its constant value, when it has no symbols
    konst: HashMap<ExprId, Option<f64>>,
    /// (base, k) → base^k for k ≥ 1
    powers: HashMap<(usize, u32), usize>,
    /// The first exact constant that is not 0 but rounds to 0 in f64, if any.
    underflow: Option<ExprId>,
}

impl<'p> Builder<'p> {
    fn new(pool: &'p Pool, inputs: &[SymId]) -> Builder<'p> {
        let mut slots = HashMap::with_capacity_and_hasher(inputs.len(), Default::default());
        for (i, s) in inputs.iter().enumerate() {
            slots.entry(*s).or_insert(i);
        }
        Builder {
            pool,
            slots,
            ops: Vec::new(),
            ready: Vec::new(),
            memo: HashMap::default(),
            value: HashMap::default(),
            konst: HashMap::default(),
            powers: HashMap::default(),
            underflow: None,
        }
    }

    fn push(&mut self, op: Op) -> usize {
        let key = Key::from(op);
        if let Some(&i) = self.memo.get(&key) {
            return i;
        }
        // `b + a` and `b*a` are `a + b` and `a*b` (exact in IEEE arithmetic).
        if let Op::Bin(o @ (BinOp::Add | BinOp::Mul), a, b) = op {
            if let Some(&i) = self.memo.get(&Key::Bin(o, b, a)) {
                return i;
            }
        }
        debug_assert!(op.operands().all(|o| o < self.ops.len()));
        let i = self.ops.len();
        let start = op.operands().map(|o| self.ready[o]).max().unwrap_or(0);
        self.ready.push(start + latency(&op));
        self.ops.push(op);
        self.memo.insert(key, i);
        i
    }

    /// The sum of signed terms `(subtract?, magnitude)`, at least one of them added, as a
    /// tree of `+` and `-` that the latency model finishes earliest: the two terms ready
    /// first are combined first (a Huffman tree over ready times, which minimizes the time
    /// the last operation ends). Ties go to the earlier term, and an operation prints its
    /// earlier term first, so a sum of equally ready terms keeps its canonical order,
    /// balanced: `(a + b) + (c + d)`. Uses `parts.len() - 1` operations, as a chain would.
    fn balanced_sum(&mut self, parts: &[(bool, usize)]) -> usize {
        let (neg, v) = self.reduce(parts, |b, (na, a), (nb, c)| match (na, nb) {
            (false, false) => (false, b.bin(BinOp::Add, a, c)),
            (false, true) => (false, b.bin(BinOp::Sub, a, c)),
            (true, false) => (false, b.bin(BinOp::Sub, c, a)),
            (true, true) => (true, b.bin(BinOp::Add, a, c)),
        });
        debug_assert!(!neg, "a sum with an added term is added");
        v
    }

    /// The product of `factors` (at least one), as a tree of `*` built like
    /// [`balanced_sum`](Self::balanced_sum)'s.
    fn balanced_product(&mut self, factors: &[usize]) -> usize {
        let parts: Vec<(bool, usize)> = factors.iter().map(|&f| (false, f)).collect();
        self.reduce(&parts, |b, (_, a), (_, c)| (false, b.bin(BinOp::Mul, a, c)))
            .1
    }

    /// Combines `parts` pairwise with `combine`, always the two that are ready first
    /// (earlier position on a tie), the earlier-positioned one as the first operand.
    fn reduce(
        &mut self,
        parts: &[(bool, usize)],
        combine: impl Fn(&mut Self, (bool, usize), (bool, usize)) -> (bool, usize),
    ) -> (bool, usize) {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        // (ready, position, sign, value); a combined item takes the smaller position.
        let mut heap: BinaryHeap<Reverse<(u64, usize, bool, usize)>> = parts
            .iter()
            .enumerate()
            .map(|(pos, &(neg, v))| Reverse((self.ready[v], pos, neg, v)))
            .collect();
        loop {
            let Reverse((_, pa, na, a)) = heap.pop().expect("at least one part");
            let Some(Reverse((_, pb, nb, b))) = heap.pop() else {
                return (na, a);
            };
            let ((n1, v1), (n2, v2)) = if pa < pb {
                ((na, a), (nb, b))
            } else {
                ((nb, b), (na, a))
            };
            let (n, v) = combine(self, (n1, v1), (n2, v2));
            heap.push(Reverse((self.ready[v], pa.min(pb), n, v)));
        }
    }

    fn konst_op(&mut self, v: f64) -> usize {
        self.push(Op::Const(v))
    }

    /// `a o b`, with a negated operand absorbed: `a - (-c)` is `a + c`, `a + (-c)` and
    /// `(-c) + a` are `a - c` (exact in IEEE arithmetic, one operation fewer).
    /// Recursion depth is at most two: the inner call has no negated operand left.
    fn bin(&mut self, o: BinOp, a: usize, b: usize) -> usize {
        match (o, self.ops[a], self.ops[b]) {
            (BinOp::Sub, _, Op::Neg(c)) => self.push(Op::Bin(BinOp::Add, a, c)),
            (BinOp::Add, _, Op::Neg(c)) => self.push(Op::Bin(BinOp::Sub, a, c)),
            (BinOp::Add, Op::Neg(c), _) => self.push(Op::Bin(BinOp::Sub, b, c)),
            // The sign moves out of products and quotients, where an enclosing sum can
            // absorb it: `a*(-c)` is `-(a*c)`.
            (BinOp::Mul | BinOp::Div, Op::Neg(c), _) => {
                let v = self.bin(o, c, b);
                self.neg(v)
            }
            (BinOp::Mul | BinOp::Div, _, Op::Neg(c)) => {
                let v = self.bin(o, a, c);
                self.neg(v)
            }
            _ => self.push(Op::Bin(o, a, b)),
        }
    }

    /// `-a`, with `-(-c)` as `c`.
    fn neg(&mut self, a: usize) -> usize {
        match self.ops[a] {
            Op::Neg(c) => c,
            _ => self.push(Op::Neg(a)),
        }
    }

    /// Lowers every canonical node reachable from `root`, children first (no recursion).
    fn lower_root(&mut self, root: ExprId) -> Result<usize, ProgramError> {
        for id in self.pool.reachable(&[root]) {
            if self.value.contains_key(&id) {
                continue;
            }
            let k = self.fold(id);
            if k == Some(0.0) && !self.pool.is_zero(id) && self.underflow.is_none() {
                if let Node::Num(_) = &self.pool[id] {
                    self.underflow = Some(id);
                }
            }
            self.konst.insert(id, k);
            let v = match k {
                Some(c) => self.konst_op(c),
                None => self.lower_node(id)?,
            };
            self.value.insert(id, v);
        }
        Ok(self.value[&root])
    }

    /// The constant value of `id` when it has no symbols (its children are known already).
    fn fold(&self, id: ExprId) -> Option<f64> {
        let pool = self.pool;
        let kid = |c: &ExprId| self.konst.get(c).copied().flatten();
        match &pool[id] {
            Node::Num(r) => Some(rational_to_f64(r)),
            Node::Pi => Some(std::f64::consts::PI),
            Node::Sym(_) => None,
            Node::Add(xs) => xs.iter().map(kid).sum(),
            Node::Mul(xs) => xs.iter().map(kid).product(),
            Node::Pow(b, e) => {
                let (bv, ev) = (kid(b)?, kid(e)?);
                Some(if ev == 0.5 { bv.sqrt() } else { bv.powf(ev) })
            }
            Node::Call(f, xs) => {
                let a = kid(&xs[0])?;
                let b = if f.arity() == 1 { 0.0 } else { kid(&xs[1])? };
                Some(Fun::Func(*f).apply(a, b))
            }
        }
    }

    fn lower_node(&mut self, id: ExprId) -> Result<usize, ProgramError> {
        let pool = self.pool;
        Ok(match &pool[id] {
            Node::Num(_) | Node::Pi => unreachable!("constants are folded"),
            Node::Sym(s) => match self.slots.get(s) {
                Some(&slot) => self.push(Op::Input(slot)),
                None => {
                    return Err(ProgramError::UnknownSymbol {
                        function: "expression",
                        symbol: pool.name(*s).to_string(),
                    })
                }
            },
            Node::Add(terms) => self.lower_add(terms),
            Node::Mul(fs) => {
                let (coeff, rest) = self.split_coeff(fs);
                self.lower_product(coeff, &rest)
            }
            Node::Pow(b, e) => {
                let base = self.value[b];
                match pool.as_num(*e) {
                    Some(r) if r.is_negative() => {
                        let mag = -r;
                        match self.small_power(base, &mag) {
                            Some(p) => {
                                let one = self.konst_op(1.0);
                                self.bin(BinOp::Div, one, p)
                            }
                            None => self.pow_call(base, *e),
                        }
                    }
                    Some(r) => match self.small_power(base, r) {
                        Some(p) => p,
                        None => self.pow_call(base, *e),
                    },
                    None => self.pow_call(base, *e),
                }
            }
            Node::Call(f, args) => {
                let f = Fun::Func(*f);
                let a = self.value[&args[0]];
                if args.len() == 1 {
                    self.push(Op::Call1(f, a))
                } else {
                    let b = self.value[&args[1]];
                    self.push(Op::Call2(f, a, b))
                }
            }
        })
    }

    fn pow_call(&mut self, base: usize, e: ExprId) -> usize {
        let ev = self.value[&e];
        self.push(Op::Call2(Fun::Pow, base, ev))
    }

    /// The numeric coefficient of a product (its rational coefficient times every
    /// symbol-free factor, such as `pi` or `sqrt(2)`) and its other factors.
    fn split_coeff(&self, fs: &[ExprId]) -> (f64, Vec<ExprId>) {
        let mut coeff = 1.0;
        let mut rest = Vec::with_capacity(fs.len());
        for f in fs {
            match self.konst.get(f).copied().flatten() {
                Some(c) => coeff *= c,
                None => rest.push(*f),
            }
        }
        (coeff, rest)
    }

    /// `base^r` for a positive rational `r` that is an integer or half-integer of magnitude
    /// at most [`MAX_POWER`], as multiplications and at most one `sqrt`.
    fn small_power(&mut self, base: usize, r: &Rational) -> Option<usize> {
        // `2r` is an integer exactly when the (reduced) denominator is 1 or 2; read it
        // without rational arithmetic.
        let twice = if r.denom().is_one() {
            r.numer().to_u32()?.checked_mul(2)?
        } else if *r.denom() == num_bigint::BigInt::from(2) {
            r.numer().to_u32()?
        } else {
            return None;
        };
        if twice == 0 || twice > 2 * MAX_POWER + 1 {
            return None;
        }
        let k = twice / 2;
        if twice % 2 == 0 {
            return Some(self.power(base, k));
        }
        let s = self.push(Op::Call1(Fun::Sqrt, base));
        if k == 0 {
            Some(s)
        } else {
            let p = self.power(base, k);
            Some(self.bin(BinOp::Mul, p, s))
        }
    }

    /// `base^k`, `k ≥ 1`, by binary powering over shared smaller powers.
    fn power(&mut self, base: usize, k: u32) -> usize {
        // Iterative: collect the chain of exponents down to 1, then build upwards.
        let mut chain = vec![k];
        while *chain.last().expect("non-empty") > 1 {
            let j = *chain.last().expect("non-empty");
            if self.powers.contains_key(&(base, j)) {
                break;
            }
            chain.push(if j % 2 == 0 { j / 2 } else { j - 1 });
        }
        for &j in chain.iter().rev() {
            if j == 1 || self.powers.contains_key(&(base, j)) {
                continue;
            }
            let v = if j % 2 == 0 {
                let h = self.power_known(base, j / 2);
                self.bin(BinOp::Mul, h, h)
            } else {
                let h = self.power_known(base, j - 1);
                self.bin(BinOp::Mul, h, base)
            };
            self.powers.insert((base, j), v);
        }
        self.power_known(base, k)
    }

    fn power_known(&self, base: usize, k: u32) -> usize {
        if k == 1 {
            base
        } else {
            self.powers[&(base, k)]
        }
    }

    /// `coeff * rest`, as `c*n1*n2*…/(d1*d2*…)`.
    fn lower_product(&mut self, coeff: f64, rest: &[ExprId]) -> usize {
        let pool = self.pool;
        let mut num: Vec<usize> = Vec::with_capacity(rest.len());
        let mut den: Vec<usize> = Vec::new();
        for &f in rest {
            if let Node::Pow(b, e) = &pool[f] {
                if let Some(r) = pool.as_num(*e) {
                    if r.is_negative() {
                        let base = self.value[b];
                        if let Some(d) = self.small_power(base, &-r) {
                            den.push(d);
                            continue;
                        }
                    }
                }
            }
            num.push(self.value[&f]);
        }
        let negate = coeff == -1.0;
        let top: Option<usize> = if coeff == 1.0 || negate || num.is_empty() {
            None
        } else {
            Some(self.konst_op(coeff))
        };
        let top = if num.is_empty() {
            top
        } else {
            let factors: Vec<usize> = top.into_iter().chain(num).collect();
            Some(self.balanced_product(&factors))
        };
        let den = if den.is_empty() {
            None
        } else {
            Some(self.balanced_product(&den))
        };
        match (top, den) {
            (Some(t), None) => {
                if negate {
                    self.neg(t)
                } else {
                    t
                }
            }
            (Some(t), Some(d)) => {
                let q = self.bin(BinOp::Div, t, d);
                if negate {
                    self.neg(q)
                } else {
                    q
                }
            }
            (None, Some(d)) => {
                let c = self.konst_op(coeff);
                self.bin(BinOp::Div, c, d)
            }
            (None, None) => self.konst_op(coeff),
        }
    }

    /// A term of a sum as (subtract?, magnitude).
    fn signed(&mut self, id: ExprId) -> (bool, usize) {
        if let Some(c) = self.konst.get(&id).copied().flatten() {
            return if c < 0.0 {
                (true, self.konst_op(-c))
            } else {
                (false, self.value[&id])
            };
        }
        let pool = self.pool;
        if let Node::Mul(fs) = &pool[id] {
            let (coeff, rest) = self.split_coeff(fs);
            if coeff < 0.0 {
                return (true, self.lower_product(-coeff, &rest));
            }
        }
        (false, self.value[&id])
    }

    fn lower_add(&mut self, terms: &[ExprId]) -> usize {
        // Symbol-free terms are summed into one constant, which goes last: `x*y + 1`.
        let mut constant = 0.0;
        let mut parts: Vec<(bool, usize)> = Vec::with_capacity(terms.len() + 1);
        for &t in terms {
            match self.konst.get(&t).copied().flatten() {
                Some(c) => constant += c,
                None => {
                    let p = self.signed(t);
                    parts.push(p);
                }
            }
        }
        if constant != 0.0 || parts.is_empty() {
            let c = self.konst_op(constant.abs());
            parts.push((constant < 0.0, c));
        }
        // A term whose magnitude is itself a negation flips sign instead.
        for part in &mut parts {
            if let Op::Neg(c) = self.ops[part.1] {
                *part = (!part.0, c);
            }
        }
        // All terms negative: `-(a + b + …)`, so that a sum that is subtracted where it
        // is used (`x - α`) becomes an addition and the negation disappears.
        let all_negative = parts.iter().all(|(neg, _)| *neg);
        if all_negative {
            for part in &mut parts {
                part.0 = false;
            }
        }
        let acc = self.balanced_sum(&parts);
        if all_negative {
            self.neg(acc)
        } else {
            acc
        }
    }

    /// The operations needed to compute `roots` (each node once).
    fn cost(&self, roots: &[usize]) -> OpCount {
        let mut seen = vec![false; self.ops.len()];
        let mut stack: Vec<usize> = roots.to_vec();
        let mut count = OpCount::default();
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut seen[i], true) {
                continue;
            }
            count.count(&self.ops[i]);
            stack.extend(self.ops[i].operands());
        }
        count
    }

    /// The latency model's figures of what `roots` need.
    fn latency(&self, roots: &[usize]) -> Latency {
        let mut seen = vec![false; self.ops.len()];
        let mut stack: Vec<usize> = roots.to_vec();
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut seen[i], true) {
                continue;
            }
            stack.extend(self.ops[i].operands());
        }
        Latency::of(&self.ops, Some(&seen))
    }

    /// Keeps what `roots` need, renumbered in evaluation order, and marks temporaries.
    fn finish(self, inputs: &[SymId], roots: &[usize], choices: Vec<Choice>) -> Program {
        let mut seen = vec![false; self.ops.len()];
        let mut stack: Vec<usize> = roots.to_vec();
        while let Some(i) = stack.pop() {
            if std::mem::replace(&mut seen[i], true) {
                continue;
            }
            stack.extend(self.ops[i].operands());
        }
        let mut new_index = vec![usize::MAX; self.ops.len()];
        let mut ops = Vec::new();
        for (i, op) in self.ops.iter().enumerate() {
            if seen[i] {
                new_index[i] = ops.len();
                ops.push(op.remap(&new_index));
            }
        }
        let outputs: Vec<usize> = roots.iter().map(|&r| new_index[r]).collect();
        Program::from_parts(inputs.to_vec(), ops, outputs, choices)
    }
}
