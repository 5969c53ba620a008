//! The sum-of-products normal form and the exact zero test.
//!
//! [`Pool::expand`] distributes products over sums and integer powers of sums, recursively
//! inside function arguments; because construction already collects like terms with exact
//! coefficients, the result is a canonical polynomial in *atoms* (symbols, π, function calls,
//! and powers with non-integer or negative exponents).
//!
//! [`Pool::is_identically_zero`] decides `e ≡ 0` for expressions that are rational in such
//! atoms: it brings `e` over a common denominator (a product of powers of denominator atoms,
//! combined by least common multiple) and expands the numerator. It is exact for
//! polynomial and rational expressions in symbols and trig/exp/log atoms, but knows no
//! identities between atoms (it will not prove `sin(x)^2 + cos(x)^2 - 1 ≡ 0`); the designs
//! here never need them, because every law and certificate is built from the same
//! differentiation rules.

use std::collections::BTreeMap;

use rustc_hash::FxHashMap as HashMap;

use num_traits::{One, Signed, ToPrimitive, Zero};

use super::{ExprId, Node, Pool, Rational};

/// The largest coefficient (bits of numerator plus denominator) a term of an expansion may
/// get. Every coefficient operation reduces by a gcd, and `num-bigint`'s binary gcd costs
/// time quadratic in the bits, so this bounds what the 32·`max_terms` term products an
/// expansion may do can cost. Real systems' coefficients (products of a few decimals and
/// binomials) are far below it; beyond it the zero test decides modularly and the normal
/// form is not printed.
pub const EXPANSION_MAX_COEFFICIENT_BITS: u64 = 512;

/// A size bound was exceeded while expanding, or the expansion was refused because it
/// could not fit its bound (a power of a sum with more factors than terms allowed) or needs
/// numbers or exponents beyond what is handled exactly. Callers read it as "not decided".
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TooLarge;

/// A fraction `num / Π den_atom^k` with `num` not yet expanded.
#[derive(Clone)]
struct Frac {
    num: ExprId,
    den: BTreeMap<ExprId, u32>,
}

impl Pool {
    /// The number of terms of `id` seen as a sum (1 for anything that is not a sum).
    pub fn term_count(&self, id: ExprId) -> usize {
        match &self[id] {
            Node::Add(ts) => ts.len(),
            _ => 1,
        }
    }

    /// The terms of `id` seen as a sum.
    pub fn terms(&self, id: ExprId) -> Vec<ExprId> {
        match &self[id] {
            Node::Add(ts) => ts.to_vec(),
            _ => vec![id],
        }
    }

    /// The expanded sum-of-products normal form of `id`, without a size bound.
    pub fn expand(&mut self, id: ExprId) -> ExprId {
        self.expand_bounded(id, usize::MAX)
            .expect("an unbounded expansion cannot exceed its bound")
    }

    /// The expanded normal form, or `Err(TooLarge)` as soon as any intermediate sum would
    /// have more than `max_terms` terms.
    ///
    /// # Errors
    /// [`TooLarge`] when the bound is exceeded.
    pub fn expand_bounded(&mut self, id: ExprId, max_terms: usize) -> Result<ExprId, TooLarge> {
        if let Some(&e) = self.expand_memo.get(&id) {
            return Ok(e);
        }
        let todo = self.pending(id, |n| self.expand_memo.contains_key(&n));
        for n in todo {
            let e = self.expand_node(n, max_terms)?;
            self.expand_memo.insert(n, e);
        }
        Ok(self.expand_memo[&id])
    }

    fn ex(&self, id: ExprId) -> ExprId {
        self.expand_memo[&id]
    }

    fn expand_node(&mut self, id: ExprId, max_terms: usize) -> Result<ExprId, TooLarge> {
        let node = self[id].clone();
        Ok(match node {
            Node::Num(_) | Node::Pi | Node::Sym(_) => id,
            Node::Add(ts) => {
                let es: Vec<ExprId> = ts.iter().map(|t| self.ex(*t)).collect();
                let s = self.add(&es);
                if self.term_count(s) > max_terms {
                    return Err(TooLarge);
                }
                s
            }
            Node::Mul(fs) => {
                let es: Vec<ExprId> = fs.iter().map(|t| self.ex(*t)).collect();
                self.distribute(&es, max_terms)?
            }
            Node::Pow(b, e) => {
                let (eb, ee) = (self.ex(b), self.ex(e));
                let r = match self.as_num(ee) {
                    Some(r) if matches!(self[eb], Node::Add(_)) && r > &Rational::one() => {
                        r.clone()
                    }
                    // Only sums to powers above 1 expand; everything else is an atom.
                    _ => return Ok(self.pow(eb, ee)),
                };
                // A sum to a non-integer power above 1 is split into a polynomial part and a
                // root atom, (b)^(m+f) = expand(b^m) * b^f with 0 < f < 1, so that every
                // power of the root appears through the same atom b^f.
                let m = r.floor();
                let f = &r - &m;
                let m = self.power_within_bound(eb, &m.to_integer(), max_terms)?;
                let p = self.expand_power(eb, m, max_terms)?;
                if f.is_zero() {
                    p
                } else {
                    let fe = self.num(f);
                    let root = self.pow(eb, fe);
                    self.distribute(&[p, root], max_terms)?
                }
            }
            Node::Call(f, args) => {
                let es: Vec<ExprId> = args.iter().map(|t| self.ex(*t)).collect();
                self.call(f, &es)
            }
        })
    }

    /// The integer exponent `k >= 2` of an expanded sum `base`, when its expansion can fit
    /// `max_terms` terms; `Err(TooLarge)` (before allocating anything) when it cannot.
    ///
    /// A power of a sum of at least two monomials has at least `k + 1` terms (map it to one
    /// variable by a generic weighting: a non-zero root of a polynomial with `T` terms has
    /// multiplicity below `T`, and `b^k` has one of multiplicity `k`), so `k >= max_terms`
    /// cannot fit. The bound `T^min(k,8)` refuses cases that even with heavy collection
    /// will not (like-term merging only matters for few-variable sums).
    fn power_within_bound(
        &self,
        base: ExprId,
        k: &num_bigint::BigInt,
        max_terms: usize,
    ) -> Result<usize, TooLarge> {
        let k = k.to_usize().filter(|&k| k < max_terms).ok_or(TooLarge)?;
        if k > 1
            && self.term_count(base).saturating_pow(k.min(8) as u32) > max_terms.saturating_mul(64)
        {
            return Err(TooLarge);
        }
        Ok(k)
    }

    /// `base^k` expanded, by repeated squaring, for an expanded sum `base` and `k >= 1`
    /// (every intermediate product respects `max_terms`, and the total number of term
    /// products `32 * max_terms`).
    fn expand_power(
        &mut self,
        base: ExprId,
        mut k: usize,
        max_terms: usize,
    ) -> Result<ExprId, TooLarge> {
        let mut result: Option<ExprId> = None;
        let mut square = base;
        // Term products are the cost (each one canonicalises a product with exact, growing
        // coefficients): `(x + 1)^100` alone needs ~8000 of them. The budget scales with the
        // term bound, so a small bound also means a quick refusal.
        let budget = max_terms.saturating_mul(32);
        let mut work = 0usize;
        let mut charge = |pool: &Pool, a: ExprId, b: ExprId| {
            work = work.saturating_add(pool.term_count(a).saturating_mul(pool.term_count(b)));
            if work > budget {
                Err(TooLarge)
            } else {
                Ok(())
            }
        };
        loop {
            if k & 1 == 1 {
                result = Some(match result {
                    None => square,
                    Some(r) => {
                        charge(self, r, square)?;
                        self.distribute(&[r, square], max_terms)?
                    }
                });
            }
            k >>= 1;
            if k == 0 {
                break;
            }
            charge(self, square, square)?;
            square = self.distribute(&[square, square], max_terms)?;
        }
        Ok(result.unwrap_or_else(|| self.one()))
    }

    /// The expanded product of already expanded factors.
    fn distribute(&mut self, factors: &[ExprId], max_terms: usize) -> Result<ExprId, TooLarge> {
        let mut acc: Vec<ExprId> = vec![self.one()];
        let mut plain: Vec<ExprId> = Vec::new();
        for &f in factors {
            match &self[f] {
                Node::Add(ts) => {
                    let ts = ts.to_vec();
                    if acc.len().saturating_mul(ts.len()) > max_terms.saturating_mul(16) {
                        return Err(TooLarge);
                    }
                    let mut next = Vec::with_capacity(acc.len() * ts.len());
                    for &a in &acc {
                        for &t in &ts {
                            self.coefficients_within_bound(a, t)?;
                            let p = self.mul2(a, t);
                            next.push(self.reexpand(p, max_terms)?);
                        }
                    }
                    let s = self.add(&next);
                    if self.term_count(s) > max_terms {
                        return Err(TooLarge);
                    }
                    acc = self.terms(s);
                }
                _ => plain.push(f),
            }
        }
        let p = self.mul(&plain);
        let mut terms: Vec<ExprId> = Vec::with_capacity(acc.len());
        for a in acc {
            self.coefficients_within_bound(a, p)?;
            let t = self.mul2(a, p);
            terms.push(self.reexpand(t, max_terms)?);
        }
        // Multiplying by a monomial cannot merge terms, except through atoms such as
        // x^(1/2)*x^(1/2) = x, which `add` collects.
        Ok(self.add(&terms))
    }

    /// `Err(TooLarge)` when the product of the coefficients of terms `a` and `b` could
    /// exceed [`EXPANSION_MAX_COEFFICIENT_BITS`]: exact coefficients are cheap only while
    /// they are small (`(10^3000 + x)^54` would need half-megabit products), and an
    /// expansion that large is no use to the zero test, which then decides modularly.
    fn coefficients_within_bound(&self, a: ExprId, b: ExprId) -> Result<(), TooLarge> {
        let bits = self
            .coefficient_bits(a)
            .saturating_add(self.coefficient_bits(b));
        if bits > EXPANSION_MAX_COEFFICIENT_BITS {
            Err(TooLarge)
        } else {
            Ok(())
        }
    }

    /// The bits of the numerator and denominator of a term's rational coefficient.
    fn coefficient_bits(&self, term: ExprId) -> u64 {
        let num = match &self[term] {
            Node::Num(r) => r,
            Node::Mul(fs) => match &self[fs[0]] {
                Node::Num(r) => r,
                _ => return 0,
            },
            _ => return 0,
        };
        num.numer().bits().saturating_add(num.denom().bits())
    }

    /// Expands a product term again when multiplying merged powers into something that is no
    /// longer a monomial in atoms: `sqrt(b)*sqrt(b) = b` (a sum factor) or
    /// `b^(1/2)*b = b^(3/2)` (a root above 1).
    fn reexpand(&mut self, term: ExprId, max_terms: usize) -> Result<ExprId, TooLarge> {
        let unexpanded = |pool: &Pool, f: ExprId| match &pool[f] {
            Node::Add(_) => true,
            Node::Pow(b, x) => {
                matches!(pool[*b], Node::Add(_))
                    && pool.as_num(*x).is_some_and(|r| *r > Rational::one())
            }
            _ => false,
        };
        let needs = match &self[term] {
            Node::Mul(fs) => fs.iter().any(|&f| unexpanded(self, f)),
            Node::Pow(..) => unexpanded(self, term),
            _ => false,
        };
        if needs {
            self.expand_bounded(term, max_terms)
        } else {
            Ok(term)
        }
    }

    /// Whether `a` and `b` are equal as rational functions of their atoms; `None` when the
    /// test exceeded `max_terms` (see [`Pool::is_identically_zero`]).
    pub fn equal_rational(&mut self, a: ExprId, b: ExprId, max_terms: usize) -> Option<bool> {
        let d = self.sub(a, b);
        self.is_identically_zero(d, max_terms)
    }

    /// Decides `e ≡ 0` as a rational function of its atoms; `None` when the numerator's
    /// expansion would exceed `max_terms` terms (the test is then inconclusive).
    pub fn is_identically_zero(&mut self, e: ExprId, max_terms: usize) -> Option<bool> {
        if self.is_zero(e) {
            return Some(true);
        }
        // Rational functions of the atoms form an integral domain: a product is zero exactly
        // when a factor is, and `b^k` (k > 0) when `b` is. Deciding the factors keeps
        // `(x1^2 + 1)^1000` from being expanded just to learn that it is not zero. (A loop,
        // not a recursion: factors can nest as deep as the expression.)
        let mut leaves = Vec::new();
        let mut stack = vec![e];
        while let Some(f) = stack.pop() {
            match &self[f] {
                Node::Mul(fs) => stack.extend(fs.iter().copied()),
                Node::Pow(b, k) if self.as_num(*k).is_some_and(|k| k.is_positive()) => {
                    stack.push(*b);
                }
                _ => leaves.push(f),
            }
        }
        if leaves != [e] {
            let mut all_nonzero = true;
            for f in leaves {
                match self.is_identically_zero(f, max_terms) {
                    Some(true) => return Some(true),
                    Some(false) => {}
                    None => all_nonzero = false,
                }
            }
            return if all_nonzero { Some(false) } else { None };
        }
        let mut memo = HashMap::default();
        let f = self.fraction(e, max_terms, &mut memo).ok()?;
        let n = self.expand_bounded(f.num, max_terms).ok()?;
        Some(self.is_zero(n))
    }

    /// `e` as a single canonical fraction `expanded numerator * denominator^-1`, used to
    /// normalise the arguments of atoms so that equal arguments give equal atoms.
    fn normal(
        &mut self,
        e: ExprId,
        max_terms: usize,
        memo: &mut HashMap<ExprId, Frac>,
    ) -> Result<ExprId, TooLarge> {
        let f = self.fraction(e, max_terms, memo)?;
        let n = self.expand_bounded(f.num, max_terms)?;
        let d = self.den_expr(&f.den, -1);
        Ok(self.mul2(n, d))
    }

    /// `Π atom^(sign*k)` for a denominator map.
    fn den_expr(&mut self, den: &BTreeMap<ExprId, u32>, sign: i64) -> ExprId {
        let fs: Vec<ExprId> = den
            .iter()
            .map(|(&a, &k)| self.powi(a, sign * i64::from(k)))
            .collect();
        self.mul(&fs)
    }

    /// `atom^k` as a fraction; `|k|` fits in `u32` (see [`exponent_of`]).
    fn atom_frac(&mut self, atom: ExprId, k: i64) -> Result<Frac, TooLarge> {
        if k >= 0 {
            return Ok(Frac {
                num: self.powi(atom, k),
                den: BTreeMap::new(),
            });
        }
        // A constant denominator is folded into the numerator, when it folds within the bit
        // budget of constants; a larger one cannot be handled exactly here.
        if let Some(r) = self.as_num(atom).cloned() {
            let inv = super::rational_powi(&r, &num_bigint::BigInt::from(k)).ok_or(TooLarge)?;
            return Ok(Frac {
                num: self.num(inv),
                den: BTreeMap::new(),
            });
        }
        let mut den = BTreeMap::new();
        den.insert(atom, u32::try_from(-k).map_err(|_| TooLarge)?);
        Ok(Frac {
            num: self.one(),
            den,
        })
    }

    /// `e` as a fraction: a numerator over a product of atoms to positive powers.
    fn fraction(
        &mut self,
        e: ExprId,
        max_terms: usize,
        memo: &mut HashMap<ExprId, Frac>,
    ) -> Result<Frac, TooLarge> {
        if let Some(f) = memo.get(&e) {
            return Ok(f.clone());
        }
        let node = self[e].clone();
        let f = match node {
            Node::Num(_) | Node::Pi | Node::Sym(_) => Frac {
                num: e,
                den: BTreeMap::new(),
            },
            Node::Add(ts) => self.sum_fraction(&ts, max_terms, memo)?,
            Node::Mul(fs) => self.product_fraction(&fs, max_terms, memo)?,
            Node::Pow(b, x) => self.power_fraction(e, b, x, max_terms, memo)?,
            Node::Call(func, args) => {
                let na: Vec<ExprId> = args
                    .iter()
                    .map(|a| self.normal(*a, max_terms, memo))
                    .collect::<Result<_, _>>()?;
                let atom = self.call(func, &na);
                Frac {
                    num: atom,
                    den: BTreeMap::new(),
                }
            }
        };
        memo.insert(e, f.clone());
        Ok(f)
    }

    /// The sum of the terms `ts` over the least common multiple of their denominators.
    fn sum_fraction(
        &mut self,
        ts: &[ExprId],
        max_terms: usize,
        memo: &mut HashMap<ExprId, Frac>,
    ) -> Result<Frac, TooLarge> {
        let parts: Vec<Frac> = ts
            .iter()
            .map(|t| self.fraction(*t, max_terms, memo))
            .collect::<Result<_, _>>()?;
        let mut lcm: BTreeMap<ExprId, u32> = BTreeMap::new();
        for p in &parts {
            for (&a, &k) in &p.den {
                let slot = lcm.entry(a).or_insert(0);
                *slot = (*slot).max(k);
            }
        }
        let mut nums = Vec::with_capacity(parts.len());
        for p in parts {
            let mut fs = vec![p.num];
            for (&a, &k) in &lcm {
                let missing = k - p.den.get(&a).copied().unwrap_or(0);
                if missing > 0 {
                    fs.push(self.powi(a, i64::from(missing)));
                }
            }
            nums.push(self.mul(&fs));
        }
        Ok(Frac {
            num: self.add(&nums),
            den: lcm,
        })
    }

    /// The product of the factors `fs`, whose denominators multiply.
    fn product_fraction(
        &mut self,
        fs: &[ExprId],
        max_terms: usize,
        memo: &mut HashMap<ExprId, Frac>,
    ) -> Result<Frac, TooLarge> {
        let mut nums = Vec::with_capacity(fs.len());
        let mut den: BTreeMap<ExprId, u32> = BTreeMap::new();
        for x in fs.iter() {
            let p = self.fraction(*x, max_terms, memo)?;
            nums.push(p.num);
            for (a, k) in p.den {
                let slot = den.entry(a).or_insert(0);
                *slot = slot.checked_add(k).ok_or(TooLarge)?;
            }
        }
        Ok(Frac {
            num: self.mul(&nums),
            den,
        })
    }

    /// The power `e = b^x`: an integer power raises the base's fraction, a rational one
    /// becomes a root atom over the normalised base, any other power an atom.
    fn power_fraction(
        &mut self,
        e: ExprId,
        b: ExprId,
        x: ExprId,
        max_terms: usize,
        memo: &mut HashMap<ExprId, Frac>,
    ) -> Result<Frac, TooLarge> {
        let r = self.as_num(x).cloned();
        Ok(match r {
            Some(r) if r.is_integer() => {
                let k = exponent_of(r.numer())?;
                let pb = self.fraction(b, max_terms, memo)?;
                if k >= 0 {
                    let num = self.powi(pb.num, k);
                    let k = u32::try_from(k).map_err(|_| TooLarge)?;
                    let den = pb
                        .den
                        .into_iter()
                        .map(|(a, j)| j.checked_mul(k).map(|jk| (a, jk)).ok_or(TooLarge))
                        .collect::<Result<_, _>>()?;
                    Frac { num, den }
                } else {
                    // (n/d)^-m = d^m / n^m: the expanded numerator becomes a denominator atom.
                    let m = -k;
                    let atom = self.expand_bounded(pb.num, max_terms)?;
                    let mut out = self.atom_frac(atom, -m)?;
                    let dpow = self.den_expr(&pb.den, m);
                    out.num = self.mul2(out.num, dpow);
                    out
                }
            }
            Some(r) => {
                // b^(p/q) = (b^(1/q))^p with the atom b^(1/q) over the normalised base.
                let q = Rational::from_integer(r.denom().clone());
                let p = exponent_of(r.numer())?;
                let nb = self.normal(b, max_terms, memo)?;
                let inv_q = self.num(q.recip());
                let atom = self.pow(nb, inv_q);
                match &self[atom] {
                    Node::Pow(..) | Node::Sym(_) | Node::Pi | Node::Call(..) | Node::Add(_) => {
                        self.atom_frac(atom, p)?
                    }
                    // The root simplified (e.g. a perfect power); treat the result generally.
                    _ => {
                        let pe = self.powi(atom, p);
                        if pe == e {
                            Frac {
                                num: e,
                                den: BTreeMap::new(),
                            }
                        } else {
                            self.fraction(pe, max_terms, memo)?
                        }
                    }
                }
            }
            None => {
                let nb = self.normal(b, max_terms, memo)?;
                let nx = self.normal(x, max_terms, memo)?;
                let atom = self.pow(nb, nx);
                Frac {
                    num: atom,
                    den: BTreeMap::new(),
                }
            }
        })
    }
}

/// An integer exponent as the `i64` the fraction arithmetic uses, when `|k|` fits in `u32`
/// (denominator multiplicities are `u32`); larger exponents make the exact test give up
/// rather than round the exponent, which could equate different powers.
fn exponent_of(k: &num_bigint::BigInt) -> Result<i64, TooLarge> {
    k.to_i64()
        .filter(|k| k.unsigned_abs() <= u64::from(u32::MAX))
        .ok_or(TooLarge)
}

impl Pool {
    /// An upper bound (saturating) on the number of terms of `expand(id)`, computed on the DAG
    /// in linear time: sums add, products multiply, positive integer powers raise. Cancellation
    /// can make the true count much smaller, never larger.
    pub fn expanded_terms_bound(&self, id: ExprId) -> usize {
        let order = self.reachable(&[id]);
        let mut est: Vec<usize> = Vec::with_capacity(order.len());
        let get = |est: &Vec<usize>, c: ExprId| est[order.binary_search(&c).expect("reachable")];
        for &n in &order {
            let e = match &self[n] {
                Node::Add(ts) => ts
                    .iter()
                    .fold(0usize, |a, t| a.saturating_add(get(&est, *t))),
                Node::Mul(fs) => fs
                    .iter()
                    .fold(1usize, |a, f| a.saturating_mul(get(&est, *f))),
                Node::Pow(b, x) => match self
                    .as_num(*x)
                    .filter(|r| r.is_integer() && r.is_positive())
                    .and_then(|r| r.to_integer().to_u32())
                {
                    Some(k) => get(&est, *b).saturating_pow(k),
                    None => 1,
                },
                _ => 1,
            };
            est.push(e);
        }
        est[est.len() - 1]
    }
}
