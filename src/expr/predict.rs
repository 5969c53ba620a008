//! Knowing that an expansion cannot fit its bound without attempting it.
//!
//! [`Pool::expand_bounded`] gives up as soon as an intermediate sum passes its term bound,
//! but only after building every node on the way there in the pool: on long chains the
//! abandoned attempt was most of the derivation time (the textbook sin chain at n = 7).
//! [`Pool::expansion_surely_exceeds`] runs the same recursion on a cheap image of the
//! expressions instead: polynomials with coefficients modulo the prime `2^61 - 1` over the
//! very atoms the expansion uses, in hash maps, with nothing added to the pool.
//!
//! The image is a ring homomorphism applied to the exact expansion (rational coefficients
//! reduced modulo `p`, atoms kept), so it never has more terms than the exact one: a
//! coefficient can only vanish modulo `p` in addition. So when some node's image already
//! has more terms than the bound, the exact expansion of that node has too, and
//! `expand_bounded` would fail there (or earlier): the answer `true` is certain. Where the
//! image cannot follow the pool's canonical forms exactly (a function of an argument that
//! expansion would change, a power of a number or of a product, a power of a sum merging
//! into an exponent of 1 or more), the prediction gives up and answers `false`, and the
//! caller runs the real expansion.

use rustc_hash::FxHashMap as HashMap;
use std::borrow::Cow;

use num_bigint::BigInt;
use num_traits::{One, Signed, ToPrimitive};

use super::{ExprId, Node, Pool, Rational};

/// The modulus: the Mersenne prime `2^61 - 1`.
const P: u64 = (1 << 61) - 1;

fn mul_mod(a: u64, b: u64) -> u64 {
    ((u128::from(a) * u128::from(b)) % u128::from(P)) as u64
}

fn add_mod(a: u64, b: u64) -> u64 {
    let s = a + b;
    if s >= P {
        s - P
    } else {
        s
    }
}

fn pow_mod(mut a: u64, mut k: u64) -> u64 {
    let mut r = 1;
    while k > 0 {
        if k & 1 == 1 {
            r = mul_mod(r, a);
        }
        a = mul_mod(a, a);
        k >>= 1;
    }
    r
}

/// `r` modulo `P`, `None` when its denominator is a multiple of `P`.
fn rational_mod(r: &Rational) -> Option<u64> {
    let p = BigInt::from(P);
    let reduce = |n: &BigInt| -> u64 {
        let m = ((n % &p) + &p) % &p;
        m.to_u64().expect("a residue modulo P fits u64")
    };
    let den = reduce(r.denom());
    if den == 0 {
        return None;
    }
    Some(mul_mod(reduce(r.numer()), pow_mod(den, P - 2)))
}

/// An exponent `num/den`, reduced, `den > 0`. 32-bit parts keep a monomial's factor at 12
/// bytes; an exponent beyond them is not imaged (the prediction answers "not known").
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
struct Exp {
    num: i32,
    den: i32,
}

impl Exp {
    fn new(num: i64, den: i64) -> Option<Exp> {
        if den == 0 {
            return None;
        }
        let g = num_integer::Integer::gcd(&num.unsigned_abs(), &den.unsigned_abs()).max(1) as i64;
        let s = if den < 0 { -1 } else { 1 };
        Some(Exp {
            num: i32::try_from(s * num / g).ok()?,
            den: i32::try_from(s * den / g).ok()?,
        })
    }

    fn from_rational(r: &Rational) -> Option<Exp> {
        Exp::new(r.numer().to_i64()?, r.denom().to_i64()?)
    }

    fn add(self, o: Exp) -> Option<Exp> {
        let (a, b, c, d) = (
            i64::from(self.num),
            i64::from(self.den),
            i64::from(o.num),
            i64::from(o.den),
        );
        Exp::new(
            a.checked_mul(d)?.checked_add(c.checked_mul(b)?)?,
            b.checked_mul(d)?,
        )
    }

    fn is_zero(self) -> bool {
        self.num == 0
    }

    /// Whether a sum raised to this exponent is re-expanded by the pool (`b^1 = b`, or a
    /// power above 1): then the image would collapse what the expansion distributes.
    fn expands_a_sum(self) -> bool {
        self.num >= self.den
    }
}

/// A monomial: atom bases (pool ids of symbols, π, calls and sums) with their exponents,
/// sorted by base.
type Monomial = Vec<(ExprId, Exp)>;

/// A polynomial image being built: monomial → non-zero coefficient modulo `P`. (FxHash:
/// hashing monomials was a third of the prediction's time with SipHash; the answer does not
/// depend on the maps' order.)
type Poly = HashMap<Monomial, u64>;

/// A finished image, as the walk keeps it until its last parent has used it: its terms in
/// a slice of exactly their size (a hash map's slack and a vector's capacity for each
/// monomial would be most of the walk's peak memory on long chains; parents only iterate).
type Terms = Box<[(Monomial, u64)]>;

/// `p` as [`Terms`].
fn finish(p: Poly) -> Terms {
    p.into_iter()
        .map(|(mut m, c)| {
            m.shrink_to_fit();
            (m, c)
        })
        .collect()
}

/// Why the image cannot continue: it would need something the pool does that the image
/// does not model, or it already knows the answer.
enum Stop {
    /// The expansion surely passes the bound.
    Exceeds,
    /// The image cannot follow the pool here: no prediction.
    Unknown,
}

impl Pool {
    /// Whether `expand_bounded(id, max_terms)` surely fails because an intermediate
    /// expansion has more than `max_terms` terms; `false` means "not known", not "fits".
    /// Reads the pool only (nothing is added, so skipping a doomed expansion on its answer
    /// leaves the pool as it was).
    pub fn expansion_surely_exceeds(&self, id: ExprId, max_terms: usize) -> bool {
        // Where the linear-time bound already fits, so does every image: nothing to learn.
        if self.expand_memo.contains_key(&id) || self.expanded_terms_bound(id) <= max_terms {
            return false;
        }
        let todo = self.pending(id, |n| self.expand_memo.contains_key(&n));
        // An image is dropped after its last parent has used it, so that memory follows the
        // frontier of the walk rather than the whole DAG.
        let mut uses: HashMap<ExprId, usize> = HashMap::default();
        for &n in &todo {
            for &c in self.children(n).iter() {
                *uses.entry(c).or_default() += 1;
            }
        }
        let mut images: HashMap<ExprId, Terms> = HashMap::default();
        for n in todo {
            match self.image(n, &images, max_terms) {
                Ok(poly) => {
                    images.insert(n, finish(poly));
                }
                Err(Stop::Exceeds) => return true,
                Err(Stop::Unknown) => return false,
            }
            for &c in self.children(n).iter() {
                if let Some(k) = uses.get_mut(&c) {
                    *k -= 1;
                    if *k == 0 {
                        images.remove(&c);
                    }
                }
            }
        }
        false
    }

    /// The image of the expansion of node `n`, its children's images in `images` (a child
    /// that was memoised is imaged from its memoised expansion, which is exact).
    fn image(
        &self,
        n: ExprId,
        images: &HashMap<ExprId, Terms>,
        max_terms: usize,
    ) -> Result<Poly, Stop> {
        let child = |c: ExprId| -> Result<Cow<'_, [(Monomial, u64)]>, Stop> {
            match images.get(&c) {
                Some(p) => Ok(Cow::Borrowed(&p[..])),
                None => {
                    let e = *self.expand_memo.get(&c).ok_or(Stop::Unknown)?;
                    self.image_of_expanded(e)
                        .map(|p| Cow::Owned(p.into_iter().collect::<Vec<_>>()))
                }
            }
        };
        let check = |p: Poly| {
            if p.len() > max_terms {
                Err(Stop::Exceeds)
            } else {
                Ok(p)
            }
        };
        match &self[n] {
            Node::Num(r) => constant(rational_mod(r).ok_or(Stop::Unknown)?),
            Node::Pi | Node::Sym(_) => Ok(atom(n, Exp { num: 1, den: 1 })),
            Node::Call(_, args) => {
                if args.iter().all(|&a| self.expansion_invariant(a)) {
                    Ok(atom(n, Exp { num: 1, den: 1 }))
                } else {
                    Err(Stop::Unknown)
                }
            }
            Node::Add(ts) => {
                let mut acc = Poly::default();
                for &t in ts.iter() {
                    for (m, c) in child(t)?.iter() {
                        accumulate(&mut acc, m.clone(), *c);
                    }
                }
                check(acc)
            }
            Node::Mul(fs) => {
                let mut acc = constant(1)?;
                for &f in fs.iter() {
                    let g = child(f)?;
                    if acc.len() > 1
                        && g.len() > 1
                        && acc.len().saturating_mul(g.len()) > max_terms.saturating_mul(16)
                    {
                        // `distribute` refuses this product outright; the exact partial
                        // products have at least as many terms.
                        return Err(Stop::Exceeds);
                    }
                    acc = check(self.product(acc.iter(), &g)?)?;
                }
                Ok(acc)
            }
            Node::Pow(b, e) => {
                let r = self.as_num(*e).ok_or(Stop::Unknown)?;
                let base = child(*b)?;
                // An image of two terms or more means the expanded base is a sum (the
                // exact expansion has at least as many terms), which a positive integer
                // power distributes.
                if r.is_integer() && r.is_positive() && base.len() > 1 {
                    let k = r.to_integer().to_u32().ok_or(Stop::Unknown)?;
                    if k as usize >= max_terms {
                        return Err(Stop::Unknown);
                    }
                    let mut acc = constant(1)?;
                    for _ in 0..k {
                        acc = check(self.product(acc.iter(), &base)?)?;
                    }
                    return Ok(acc);
                }
                // Every other power is an atom of the pool: a power of an atom base that
                // expansion leaves unchanged.
                let exp = Exp::from_rational(r).ok_or(Stop::Unknown)?;
                match &self[*b] {
                    Node::Sym(_) | Node::Pi | Node::Call(..) => {
                        if !self.expansion_invariant(*b) {
                            return Err(Stop::Unknown);
                        }
                        Ok(atom(*b, exp))
                    }
                    Node::Add(_) if self.expansion_invariant(*b) && !exp.expands_a_sum() => {
                        Ok(atom(*b, exp))
                    }
                    _ => Err(Stop::Unknown),
                }
            }
        }
    }

    /// The image of an expression already in expanded normal form.
    fn image_of_expanded(&self, e: ExprId) -> Result<Poly, Stop> {
        let terms = self.terms(e);
        let mut acc = Poly::default();
        for t in terms {
            let factors: Vec<ExprId> = match &self[t] {
                Node::Mul(fs) => fs.to_vec(),
                _ => vec![t],
            };
            let mut c = 1;
            let mut m: Monomial = Vec::new();
            for f in factors {
                match &self[f] {
                    Node::Num(r) => c = mul_mod(c, rational_mod(r).ok_or(Stop::Unknown)?),
                    Node::Sym(_) | Node::Pi | Node::Call(..) => m.push((f, Exp { num: 1, den: 1 })),
                    Node::Pow(b, x) => {
                        let exp = Exp::from_rational(self.as_num(*x).ok_or(Stop::Unknown)?)
                            .ok_or(Stop::Unknown)?;
                        match &self[*b] {
                            Node::Sym(_) | Node::Pi | Node::Call(..) | Node::Add(_) => {
                                m.push((*b, exp));
                            }
                            _ => return Err(Stop::Unknown),
                        }
                    }
                    Node::Add(_) | Node::Mul(_) => return Err(Stop::Unknown),
                }
            }
            m.sort_unstable();
            accumulate(&mut acc, m, c);
        }
        Ok(acc)
    }

    /// Whether expanding `id` gives `id` itself, decided conservatively on its structure:
    /// symbols, numbers, π, calls of such arguments, non-expanding powers of them, and sums
    /// of products of those (false also where it would hold but is not obvious).
    fn expansion_invariant(&self, id: ExprId) -> bool {
        let atom_like = |f: ExprId| self.atom_invariant(f);
        match &self[id] {
            Node::Add(ts) => ts.iter().all(|&t| match &self[t] {
                Node::Mul(fs) => fs.iter().all(|&f| atom_like(f)),
                Node::Add(_) => false,
                _ => atom_like(t),
            }),
            Node::Mul(fs) => fs.iter().all(|&f| atom_like(f)),
            _ => atom_like(id),
        }
    }

    /// [`expansion_invariant`](Pool::expansion_invariant) for a factor of a product.
    fn atom_invariant(&self, id: ExprId) -> bool {
        match &self[id] {
            Node::Num(_) | Node::Pi | Node::Sym(_) => true,
            Node::Call(_, args) => args.iter().all(|&a| self.expansion_invariant(a)),
            Node::Pow(b, x) => {
                let Some(r) = self.as_num(*x) else {
                    return false;
                };
                match &self[*b] {
                    Node::Sym(_) | Node::Pi => true,
                    Node::Call(..) => self.atom_invariant(*b),
                    Node::Add(_) => {
                        (r.is_negative() || *r < Rational::one()) && self.expansion_invariant(*b)
                    }
                    _ => false,
                }
            }
            Node::Add(_) | Node::Mul(_) => false,
        }
    }
}

fn constant(c: u64) -> Result<Poly, Stop> {
    let mut p = Poly::default();
    if c != 0 {
        p.insert(Vec::new(), c);
    }
    Ok(p)
}

fn atom(base: ExprId, exp: Exp) -> Poly {
    let mut p = Poly::default();
    p.insert(vec![(base, exp)], 1);
    p
}

/// Adds `c · m` to `acc`, keeping only non-zero coefficients (so that the map's length is
/// the term count).
fn accumulate(acc: &mut Poly, m: Monomial, c: u64) {
    use std::collections::hash_map::Entry;
    if c == 0 {
        return;
    }
    match acc.entry(m) {
        Entry::Occupied(mut o) => {
            let v = add_mod(*o.get(), c);
            if v == 0 {
                o.remove();
            } else {
                *o.get_mut() = v;
            }
        }
        Entry::Vacant(v) => {
            v.insert(c);
        }
    }
}

impl Pool {
    /// The product of two images; `Unknown` when merging the exponents of a sum base gives
    /// one the pool would expand again (`sqrt(b)*sqrt(b) = b`).
    fn product<'a>(
        &self,
        a: impl ExactSizeIterator<Item = (&'a Monomial, &'a u64)>,
        b: &[(Monomial, u64)],
    ) -> Result<Poly, Stop> {
        let mut out = Poly::with_capacity_and_hasher(
            a.len().saturating_mul(b.len()).min(1 << 16),
            Default::default(),
        );
        for (ma, ca) in a {
            for (mb, cb) in b {
                let m = self.merge(ma, mb)?;
                accumulate(&mut out, m, mul_mod(*ca, *cb));
            }
        }
        Ok(out)
    }

    fn merge(&self, a: &Monomial, b: &Monomial) -> Result<Monomial, Stop> {
        let mut out = Vec::with_capacity(a.len() + b.len());
        let (mut i, mut j) = (0, 0);
        while i < a.len() || j < b.len() {
            if j == b.len() || (i < a.len() && a[i].0 < b[j].0) {
                out.push(a[i]);
                i += 1;
            } else if i == a.len() || b[j].0 < a[i].0 {
                out.push(b[j]);
                j += 1;
            } else {
                let base = a[i].0;
                let e = a[i].1.add(b[j].1).ok_or(Stop::Unknown)?;
                if matches!(self[base], Node::Add(_)) && e.expands_a_sum() {
                    return Err(Stop::Unknown);
                }
                if !e.is_zero() {
                    out.push((base, e));
                }
                i += 1;
                j += 1;
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use crate::expr::Pool;

    /// The prediction on `src` with `max_terms`, checked against the real expansion on a
    /// copy of the pool: "surely exceeds" must mean that the expansion fails.
    fn predict(src: &str, max_terms: usize) -> bool {
        let mut pool = Pool::new();
        let id = pool.parse(src).unwrap();
        let surely = pool.expansion_surely_exceeds(id, max_terms);
        let fails = pool.clone().expand_bounded(id, max_terms).is_err();
        assert!(
            !surely || fails,
            "{src}: predicted to exceed {max_terms} terms, but fits"
        );
        surely
    }

    #[test]
    fn a_large_power_of_a_sum_is_known_to_exceed() {
        // 5 005 terms.
        let sum = (1..=10)
            .map(|i| format!("x{i}"))
            .collect::<Vec<_>>()
            .join(" + ");
        assert!(predict(&format!("({sum})^6"), 5_000));
        assert!(!predict(&format!("({sum})^6"), 6_000));
    }

    #[test]
    fn products_of_sums_with_atoms() {
        let f = "(sin(x) + y + 1)*(cos(x) + y^(1/2) + z)*(x + exp(y) - 2)";
        assert!(predict(f, 10));
        assert!(!predict(f, 27));
    }

    #[test]
    fn cancellation_is_not_mistaken_for_growth() {
        // (a + b)(a - b) = a^2 - b^2: 2 terms, although the product has 4 before collecting.
        assert!(!predict("(x + y)*(x - y)", 2));
        assert!(!predict("(x + y)^2 - (x - y)^2", 2));
        assert!(predict("(x + y)^2 - (x - y)^2 + x^2", 1));
    }

    #[test]
    fn what_the_image_cannot_follow_is_not_predicted() {
        // sqrt(b)*sqrt(b) = b is expanded again by the pool; sqrt(2) is a numeric atom; an
        // argument that expansion changes makes a different call atom.
        assert!(!predict("(x + y)^(1/2)*((x + y)^(1/2)*z + 1)*(x + z)", 2));
        assert!(!predict("sqrt(2)*(x + y)*(x + z)", 3));
        assert!(!predict("sin(x*(y + 1))*(x + y)*(x + z)", 3));
        // Each sum alone already passes a bound of 1, so that is known before any atom.
        assert!(predict("sin(x*(y + 1))*(x + y)*(x + z)", 1));
    }

    #[test]
    fn random_expressions_never_contradict_the_expansion() {
        // Deterministic random sums, products and powers of atoms the image follows and
        // some it does not; `predict` asserts the one-sided guarantee on every one.
        let atoms = [
            "x",
            "y",
            "z",
            "sin(x)",
            "cos(x + y)",
            "(y + z)^-1",
            "x^(1/2)",
            "pi",
            "3/7",
            "w",
            "tanh(z)",
            "y^2",
            "x^3",
            "z^(1/3)",
            "sin(x)^2",
            "cos(x + y)^-2",
        ];
        // Rarely: atoms the image does not follow.
        let rare = ["sqrt(2)", "exp(x*(y + 1))", "(x + 1)^(1/2)"];
        let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = |m: usize| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) as usize % m
        };
        let mut known = 0;
        for _ in 0..400 {
            let mut factors = Vec::new();
            for _ in 0..1 + next(4) {
                let terms: Vec<String> = (0..1 + next(4))
                    .map(|_| {
                        let a = atoms[next(atoms.len())];
                        let b = if next(20) == 0 {
                            rare[next(rare.len())]
                        } else {
                            atoms[next(atoms.len())]
                        };
                        format!("{}*{a}*{b}", next(5) as i64 - 2)
                    })
                    .collect();
                let mut f = format!("({})", terms.join(" + "));
                if next(3) == 0 {
                    f = format!("{f}^{}", 2 + next(3));
                }
                factors.push(f);
            }
            let src = factors.join("*") + &format!(" - {}", atoms[next(atoms.len())]);
            if predict(&src, 1 + next(40)) {
                known += 1;
            }
        }
        // The prediction does answer for a good share of them.
        assert!(known > 50, "only {known} of 400 predicted");
    }
}
