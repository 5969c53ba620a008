//! Deciding `e ≡ 0` at any size: a randomized identity test over a prime field, backed by the
//! expansion test of [`expand`](super::expand).
//!
//! Expansion decides identities exactly but its normal form can grow exponentially (a
//! backstepping law of an n-state chain has ~2^n terms). The modular test evaluates the
//! DAG — in time linear in its size — at random points of GF(p), p = 2^61 − 1, reading every
//! atom (function call, π, power with a non-integer or symbolic exponent) as an independent
//! variable: `f(a)` takes a pseudo-random value determined by `f` and the field value of `a`,
//! so equal arguments give equal atoms even when they are built differently. A rational
//! function of degree `d` that is not identically zero vanishes at a random point with
//! probability at most `d/p` (Schwartz–Zippel); [`MODULAR_TRIALS`] independent points make a
//! false "zero" astronomically unlikely even for degrees in the billions.
//!
//! `exp` is the one function the pool applies an identity to (`exp(a)*exp(b) = exp(a + b)`),
//! so it is read as a free variable per monomial of its argument instead: `exp(2*x - y/2)`
//! is `y_x^2 · w_(y, -1/2)`, consistent with every merge the pool makes.
//!
//! Reading atoms as free variables is sound for proving zero (an identity that holds for all
//! values of the atoms holds for their true values) but not for refuting it (`sin(x)^2 +
//! cos(x)^2 - 1` is not zero in free atoms). So a "non-zero" from the modular test is
//! re-examined by the expansion test when it fits its bound.

use num_bigint::BigInt;
use num_traits::{Signed, ToPrimitive, Zero};

use super::{ExprId, Func, Node, Pool};

/// The field modulus, the Mersenne prime 2^61 − 1.
pub const P: u64 = (1 << 61) - 1;
/// The bound of the deterministic expansion that confirms a modular "zero" when it is cheap.
pub const CONFIRM_MAX_TERMS: usize = 500;
/// Independent random points of the modular test.
pub const MODULAR_TRIALS: usize = 4;

/// How an identity was decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decision {
    /// Proven by expanding to the normal form (deterministic).
    Expansion,
    /// Proven by the randomized test over GF(2^61 − 1).
    Modular,
    /// Refuted by expansion: not zero as a rational function of its atoms.
    Refuted,
    /// Not decided: the modular test found it non-zero in free atoms and the expansion
    /// exceeded its bound.
    Undecided,
}

impl Decision {
    /// `Some(true)` when proven, `Some(false)` when refuted, `None` when undecided.
    pub fn as_bool(self) -> Option<bool> {
        match self {
            Decision::Expansion | Decision::Modular => Some(true),
            Decision::Refuted => Some(false),
            Decision::Undecided => None,
        }
    }
}

fn mul(a: u64, b: u64) -> u64 {
    ((u128::from(a) * u128::from(b)) % u128::from(P)) as u64
}

fn add(a: u64, b: u64) -> u64 {
    let s = a + b; // both < 2^61, no overflow
    if s >= P {
        s - P
    } else {
        s
    }
}

fn pow(mut b: u64, mut k: u64) -> u64 {
    let mut r = 1;
    while k > 0 {
        if k & 1 == 1 {
            r = mul(r, b);
        }
        b = mul(b, b);
        k >>= 1;
    }
    r
}

fn inv(a: u64) -> Option<u64> {
    (a != 0).then(|| pow(a, P - 2))
}

fn reduce(n: &BigInt) -> u64 {
    let p = BigInt::from(P);
    let mut r = n % &p;
    if r.is_negative() {
        r += &p;
    }
    r.to_u64().expect("a residue mod p fits in u64")
}

/// SplitMix64, the crate's one deterministic generator: the modular test here and the
/// certificates' random points ([`design::certificate`](crate::design::certificate)) both
/// draw from it, so every check gives the same answer on every run and machine.
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    /// Advances the state and returns the next output.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub(crate) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// The first output of SplitMix64 seeded with `z`: a well-mixed hash of `z`, used both as
/// the point generator and as the atoms' random oracle.
fn mix(z: u64) -> u64 {
    SplitMix64(z).next_u64()
}

fn oracle(seed: u64, tag: u64, args: &[u64]) -> u64 {
    let mut h = mix(seed ^ tag.wrapping_mul(0xA24B_AED4_963E_E407));
    for &a in args {
        h = mix(h ^ a);
    }
    h % P
}

impl Pool {
    /// Evaluates `e` at one random point of GF(p) chosen by `seed`; `None` when a
    /// denominator vanished there.
    pub(crate) fn eval_modular(&self, e: ExprId, seed: u64) -> Option<u64> {
        let order = self.reachable(&[e]);
        let mut vals: Vec<u64> = Vec::with_capacity(order.len());
        let get = |vals: &Vec<u64>, id: ExprId| vals[order.binary_search(&id).expect("reachable")];
        for &id in &order {
            let v = match &self[id] {
                Node::Num(r) => mul(reduce(r.numer()), inv(reduce(r.denom()))?),
                Node::Pi => oracle(seed, 1, &[]),
                Node::Sym(s) => oracle(seed, 2, &[s.index() as u64]),
                Node::Add(ts) => ts.iter().fold(0, |acc, t| add(acc, get(&vals, *t))),
                Node::Mul(fs) => fs.iter().fold(1, |acc, f| mul(acc, get(&vals, *f))),
                Node::Pow(b, x) => {
                    let vb = get(&vals, *b);
                    match self.as_num(*x) {
                        Some(r) => {
                            // b^(p/q) = (b^(1/q))^p, the q-th root an atom of (b, q).
                            let base = if r.is_integer() {
                                vb
                            } else {
                                oracle(seed, 3, &[vb, reduce(r.denom())])
                            };
                            let k = r.numer();
                            let kk = reduce_exponent(k);
                            if k.is_negative() {
                                inv(pow(base, kk))?
                            } else {
                                if vb == 0 && k.is_zero() {
                                    1
                                } else {
                                    pow(base, kk)
                                }
                            }
                        }
                        None => oracle(seed, 4, &[vb, get(&vals, *x)]),
                    }
                }
                // The pool merges `exp(a)*exp(b)` into `exp(a + b)` (and `exp(a)^k` into
                // `exp(k*a)`) where it meets them, but not elsewhere, so `exp` of a sum must
                // be the product of the `exp`s of its terms, or equal values built the two
                // ways would differ: `exp(c*m)` is `y_m^c` for an integer `c`, with `y_m` the
                // atom of the monomial `m`'s value (and an atom of `(m, c)` for a fraction).
                Node::Call(Func::Exp, args) => {
                    let terms: &[ExprId] = match &self[args[0]] {
                        Node::Add(ts) => ts,
                        _ => std::slice::from_ref(&args[0]),
                    };
                    let mut v = 1;
                    for &t in terms {
                        let (c, m) = match &self[t] {
                            Node::Num(r) => ((**r).clone(), 1),
                            Node::Mul(fs) => match self.as_num(fs[0]) {
                                Some(r) => (
                                    r.clone(),
                                    fs[1..].iter().fold(1, |acc, f| mul(acc, get(&vals, *f))),
                                ),
                                None => (super::Rational::from_integer(1.into()), get(&vals, t)),
                            },
                            _ => (super::Rational::from_integer(1.into()), get(&vals, t)),
                        };
                        let factor = if c.is_integer() {
                            let y = oracle(seed, 15, &[m]);
                            let k = reduce_exponent(c.numer());
                            if c.is_negative() {
                                inv(pow(y, k))?
                            } else {
                                pow(y, k)
                            }
                        } else {
                            oracle(seed, 14, &[m, reduce(c.numer()), reduce(c.denom())])
                        };
                        v = mul(v, factor);
                    }
                    v
                }
                Node::Call(f, args) => {
                    let a: Vec<u64> = args.iter().map(|x| get(&vals, *x)).collect();
                    oracle(seed, 16 + *f as u64, &a)
                }
            };
            vals.push(v);
        }
        vals.last().copied()
    }

    /// Whether `e` vanishes at [`MODULAR_TRIALS`] random points of GF(p) with atoms read as
    /// free variables; `None` if no usable points were found (denominators kept vanishing).
    pub fn is_zero_modular(&self, e: ExprId) -> Option<bool> {
        let mut found = 0;
        for attempt in 0..(MODULAR_TRIALS as u64 * 8) {
            let seed = mix(0x5eed_0000 + attempt);
            match self.eval_modular(e, seed) {
                Some(0) => found += 1,
                Some(_) => return Some(false),
                None => continue,
            }
            if found == MODULAR_TRIALS {
                return Some(true);
            }
        }
        None
    }

    /// Decides `e ≡ 0`: by expansion when the normal form stays within `max_terms`, else by
    /// the modular test; see the module documentation for what each answer means.
    pub fn decide_zero(&mut self, e: ExprId, max_terms: usize) -> Decision {
        if self.is_zero(e) {
            return Decision::Expansion;
        }
        match self.is_zero_modular(e) {
            Some(true) => {
                // Confirm deterministically when it is cheap (the bound is linear to compute,
                // a failed expansion is not).
                if self.expanded_terms_bound(e) > CONFIRM_MAX_TERMS.saturating_mul(20) {
                    return Decision::Modular;
                }
                match self.is_identically_zero(e, max_terms.min(CONFIRM_MAX_TERMS)) {
                    Some(true) => Decision::Expansion,
                    // The expansion's atoms are coarser than the modular test's: it keeps
                    // `c^k` for a constant beyond the folding budget as an atom, and atoms
                    // whose arguments are equal but normalise differently stay distinct,
                    // while the modular test evaluates both exactly. Its "not zero" is then a
                    // failure to prove, not a refutation; the modular proof stands.
                    None | Some(false) => Decision::Modular,
                }
            }
            // An expansion that cannot fit is not tried: abandoning it costs most of the
            // time of long chains (the bound is linear to compute; 4x leaves room for
            // terms that cancel on the way).
            _ if self.expanded_terms_bound(e) > max_terms.saturating_mul(4) => Decision::Undecided,
            _ => match self.is_identically_zero(e, max_terms) {
                Some(true) => Decision::Expansion,
                Some(false) => Decision::Refuted,
                None => Decision::Undecided,
            },
        }
    }
}

/// An integer exponent reduced for Fermat's little theorem (`b^(p-1) = 1` for `b ≠ 0`),
/// keeping positive exponents positive so that `0^k = 0` stays right.
fn reduce_exponent(k: &BigInt) -> u64 {
    let a = k.abs();
    match a.to_u64() {
        Some(v) => v,
        None => {
            let r = reduce_mod(&a, P - 1);
            if r == 0 {
                P - 1
            } else {
                r
            }
        }
    }
}

fn reduce_mod(n: &BigInt, m: u64) -> u64 {
    (n % BigInt::from(m))
        .to_u64()
        .expect("a residue fits in u64")
}

#[cfg(test)]
mod tests {
    use super::SplitMix64;
    use crate::expr::{Func, Pool};

    #[test]
    fn exp_of_a_sum_is_the_product_of_the_exps_in_the_modular_test() {
        // exp(x)*(exp(y/2 - 2*x) + 1) - exp(y/2 - x) - exp(x): the first product is not
        // merged (it is inside a sum), the second exp is; the difference is zero.
        let mut p = Pool::new();
        let (x, y) = (p.var("x"), p.var("y"));
        let half = p.frac(1, 2);
        let half_y = p.mul2(half, y);
        let two = p.int(2);
        let two_x = p.mul2(two, x);
        let a = p.sub(half_y, two_x);
        let ea = p.call(Func::Exp, &[a]);
        let one = p.one();
        let s = p.add2(ea, one);
        let ex = p.call(Func::Exp, &[x]);
        let prod = p.mul2(ex, s);
        let b = p.sub(half_y, x);
        let eb = p.call(Func::Exp, &[b]);
        let (neb, nex) = (p.neg(eb), p.neg(ex));
        let zero = p.add(&[prod, neb, nex]);
        assert_eq!(p.is_zero_modular(zero), Some(true));
        let nonzero = p.sub(prod, eb);
        assert_eq!(p.is_zero_modular(nonzero), Some(false));
    }

    #[test]
    fn splitmix64_is_the_reference_generator() {
        // The reference outputs of SplitMix64 from seed 0: certificates and zero tests
        // depend on the exact stream.
        let mut rng = SplitMix64(0);
        assert_eq!(rng.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(rng.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(rng.next_u64(), 0x06C4_5D18_8009_454F);
    }
}
