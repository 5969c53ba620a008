//! A conservative interval bound of an expression over all states and times, used to tell a
//! coefficient `g_i` that is bounded away from zero (`2 + sin(x1)`, `1/(m*l^2)`) from one that
//! can vanish (`x1`).

use crate::expr::eval::{apply, rational_to_f64};
use crate::expr::{ExprId, Func, Node, Pool, SymId};

/// An interval from `lo` to `hi`, possibly unbounded, each end closed (the bound may be a
/// value) or open (it is not: `exp(x)` over all reals is `(0, ∞)`). An infinite end is
/// always open. Closed is the conservative side: an end is marked open only when the bound
/// is certainly not a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Whether `lo` itself is excluded.
    pub lo_open: bool,
    /// Whether `hi` itself is excluded.
    pub hi_open: bool,
}

/// The real line.
pub const ALL: Interval = Interval {
    lo: f64::NEG_INFINITY,
    hi: f64::INFINITY,
    lo_open: true,
    hi_open: true,
};

/// One end of an interval: a bound and whether it is excluded.
#[derive(Debug, Clone, Copy)]
struct End {
    v: f64,
    open: bool,
}

impl Interval {
    /// The single value `v`.
    pub fn point(v: f64) -> Interval {
        Interval::new(v, false, v, false)
    }

    /// `lo..hi` with the given ends (infinite ends are made open).
    pub fn new(lo: f64, lo_open: bool, hi: f64, hi_open: bool) -> Interval {
        Interval {
            lo,
            hi,
            lo_open,
            hi_open,
        }
        .sane()
    }

    /// The values `> v` (`strict`) or `>= v`.
    pub fn above(v: f64, strict: bool) -> Interval {
        Interval::new(v, strict, f64::INFINITY, true)
    }

    /// The values `< v` (`strict`) or `<= v`.
    pub fn below(v: f64, strict: bool) -> Interval {
        Interval::new(f64::NEG_INFINITY, true, v, strict)
    }

    /// The values in both `self` and `o` (`self` when they do not meet, which a caller
    /// that intersects contradictory bounds has to rule out itself).
    pub fn intersect(self, o: Interval) -> Interval {
        let lo = if o.lo > self.lo || (o.lo == self.lo && o.lo_open) {
            o.low()
        } else {
            self.low()
        };
        let hi = if o.hi < self.hi || (o.hi == self.hi && o.hi_open) {
            o.high()
        } else {
            self.high()
        };
        let r = Interval::from_ends(lo, hi);
        if r.is_empty() {
            self
        } else {
            r
        }
    }

    /// Whether no value is in the interval.
    pub fn is_empty(&self) -> bool {
        self.lo > self.hi || (self.lo == self.hi && (self.lo_open || self.hi_open))
    }

    /// Whether `v` is in the interval.
    pub fn contains(&self, v: f64) -> bool {
        let above = v > self.lo || (v == self.lo && !self.lo_open);
        let below = v < self.hi || (v == self.hi && !self.hi_open);
        above && below
    }

    /// Whether 0 may be a value.
    pub fn contains_zero(&self) -> bool {
        self.contains(0.0)
    }

    fn low(self) -> End {
        End {
            v: self.lo,
            open: self.lo_open,
        }
    }

    fn high(self) -> End {
        End {
            v: self.hi,
            open: self.hi_open,
        }
    }

    fn from_ends(lo: End, hi: End) -> Interval {
        Interval::new(lo.v, lo.open, hi.v, hi.open)
    }

    /// The smallest and the largest of candidate ends; a bound is excluded only when every
    /// candidate equal to it is.
    fn hull(ends: &[End]) -> Interval {
        let lo = ends.iter().map(|e| e.v).fold(f64::INFINITY, f64::min);
        let hi = ends.iter().map(|e| e.v).fold(f64::NEG_INFINITY, f64::max);
        let open = |b: f64| ends.iter().filter(|e| e.v == b).all(|e| e.open);
        Interval::new(lo, open(lo), hi, open(hi))
    }

    fn add(self, o: Interval) -> Interval {
        Interval::new(
            self.lo + o.lo,
            self.lo_open || o.lo_open,
            self.hi + o.hi,
            self.hi_open || o.hi_open,
        )
    }

    fn mul(self, o: Interval) -> Interval {
        // A product is a value when both factors are, or when one is a 0 that is a value.
        let prod = |a: End, b: End| {
            let zero = |e: End| e.v == 0.0 && !e.open;
            if a.v == 0.0 || b.v == 0.0 {
                End {
                    v: 0.0,
                    open: (a.open || b.open) && !zero(a) && !zero(b),
                }
            } else {
                End {
                    v: a.v * b.v,
                    open: a.open || b.open,
                }
            }
        };
        let (a, b, c, d) = (self.low(), self.high(), o.low(), o.high());
        Interval::hull(&[prod(a, c), prod(a, d), prod(b, c), prod(b, d)])
    }

    /// The image under an increasing `f`; `strict` when it is strictly increasing, so that
    /// excluded ends stay excluded.
    fn monotone(self, f: impl Fn(f64) -> f64, strict: bool) -> Interval {
        Interval::new(
            f(self.lo),
            strict && self.lo_open,
            f(self.hi),
            strict && self.hi_open,
        )
    }

    /// The image under a strictly decreasing `f`.
    fn decreasing(self, f: impl Fn(f64) -> f64) -> Interval {
        Interval::new(f(self.hi), self.hi_open, f(self.lo), self.lo_open)
    }

    fn powi(self, k: i32) -> Interval {
        if k == 0 {
            return Interval::point(1.0);
        }
        if k < 0 {
            if self.contains_zero() {
                return ALL;
            }
            return self.powi(-k).decreasing(|v| 1.0 / v);
        }
        if k % 2 == 1 {
            return self.monotone(|v| v.powi(k), true);
        }
        self.even(|v| v.abs().powi(k))
    }

    /// The bound of an even `f` that grows strictly with `|v|` (`v^(2k)`, `|v|`, `cosh v`):
    /// its extremes are at the endpoints, except the minimum `f(0)` when 0 is inside.
    fn even(self, f: impl Fn(f64) -> f64) -> Interval {
        let (a, b) = (
            End {
                v: f(self.lo),
                open: self.lo_open,
            },
            End {
                v: f(self.hi),
                open: self.hi_open,
            },
        );
        let hull = Interval::hull(&[a, b]);
        if self.contains_zero() {
            Interval::new(f(0.0), false, hull.hi, hull.hi_open)
        } else {
            hull
        }
    }

    /// Replaces NaN bounds (from ∞ − ∞) by the unbounded interval, and opens infinite ends.
    fn sane(self) -> Interval {
        if self.lo.is_nan() || self.hi.is_nan() {
            ALL
        } else {
            Interval {
                lo_open: self.lo_open || self.lo.is_infinite(),
                hi_open: self.hi_open || self.hi.is_infinite(),
                ..self
            }
        }
    }

    /// Bounds `e` when the symbols in `known` take their given values and every other symbol
    /// (states, time, input) ranges over all reals.
    pub fn of(pool: &Pool, e: ExprId, known: &[(SymId, f64)]) -> Interval {
        Interval::of_bounded(pool, e, known, &[])
    }

    /// [`Interval::of`], with the symbols in `bounds` (states under `[controller] assume`)
    /// ranging over their interval instead of all reals; a symbol in `known` takes its value.
    pub fn of_bounded(
        pool: &Pool,
        e: ExprId,
        known: &[(SymId, f64)],
        bounds: &[(SymId, Interval)],
    ) -> Interval {
        let order = pool.reachable(&[e]);
        let mut vals: Vec<Interval> = Vec::with_capacity(order.len());
        let get =
            |vals: &Vec<Interval>, id: ExprId| vals[order.binary_search(&id).expect("reachable")];
        for &id in &order {
            let v = match &pool[id] {
                Node::Num(r) => Interval::point(rational_to_f64(r)),
                Node::Pi => Interval::point(std::f64::consts::PI),
                Node::Sym(s) => match known.iter().find(|(k, _)| k == s) {
                    Some((_, v)) => Interval::point(*v),
                    None => bounds
                        .iter()
                        .filter(|(k, _)| k == s)
                        .fold(ALL, |acc, (_, b)| acc.intersect(*b)),
                },
                Node::Add(ts) => ts
                    .iter()
                    .fold(Interval::point(0.0), |acc, t| acc.add(get(&vals, *t))),
                Node::Mul(fs) => fs
                    .iter()
                    .fold(Interval::point(1.0), |acc, f| acc.mul(get(&vals, *f))),
                Node::Pow(b, x) => {
                    let (ib, ix) = (get(&vals, *b), get(&vals, *x));
                    if ix.lo == ix.hi && ix.lo == ix.lo.trunc() && ix.lo.abs() <= 64.0 {
                        ib.powi(ix.lo as i32)
                    } else if ix.lo == ix.hi && ib.lo >= 0.0 {
                        let k = ix.lo;
                        if k > 0.0 {
                            ib.monotone(|v| v.powf(k), true)
                        } else if !ib.contains_zero() {
                            ib.decreasing(|v| v.powf(k))
                        } else {
                            Interval::above(0.0, true)
                        }
                    } else {
                        ALL
                    }
                }
                Node::Call(f, args) => {
                    let a = get(&vals, args[0]);
                    match f {
                        Func::Sin | Func::Cos => {
                            if a.lo == a.hi {
                                Interval::point(apply(*f, a.lo, 0.0))
                            } else {
                                Interval::new(-1.0, false, 1.0, false)
                            }
                        }
                        Func::Tanh | Func::Atan | Func::Sinh | Func::Exp | Func::Asin => {
                            a.monotone(|v| apply(*f, v, 0.0), true)
                        }
                        Func::Acos => a.decreasing(|v| apply(*f, v, 0.0)),
                        Func::Log if !a.contains(0.0) && a.lo >= 0.0 => a.monotone(f64::ln, true),
                        Func::Cosh => a.even(f64::cosh),
                        Func::Abs => a.even(f64::abs),
                        Func::Sign => a.monotone(|v| apply(Func::Sign, v, 0.0), false),
                        Func::Min | Func::Max => {
                            let b = get(&vals, args[1]);
                            Interval::new(
                                apply(*f, a.lo, b.lo),
                                false,
                                apply(*f, a.hi, b.hi),
                                false,
                            )
                        }
                        _ => ALL,
                    }
                }
            };
            vals.push(v);
        }
        vals[vals.len() - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::parse::parse;

    /// Whether `src` may vanish, with `w` bounded by `w_bound` when given.
    fn can_vanish(src: &str, w_bound: Option<Interval>) -> bool {
        let mut pool = Pool::new();
        let e = parse(&mut pool, src).expect("parses");
        let w = pool.symbol("w");
        let a = pool.symbol("a");
        let bounds: Vec<(SymId, Interval)> = w_bound.into_iter().map(|b| (w, b)).collect();
        Interval::of_bounded(&pool, e, &[(a, 2.0)], &bounds).contains_zero()
    }

    #[test]
    fn positive_functions_and_sums_do_not_vanish() {
        for src in [
            "exp(x1)",
            "2*exp(-x1^2)",
            "1/(1 + x1^2)",
            "1 + x1^2",
            "x1^2 + x2^4 + 0.5",
            "(x1 - 3)^2 + 1",
            "cosh(x1)",
            "1/cosh(x1)",
            "exp(x1)*cosh(x2)",
            "2 + sin(x1)",
            "a*exp(x2)/(1 + x1^2)",
            "sqrt(1 + x1^2)",
            "(1 + x1^2)^(-1/2)",
            "1/exp(x1)",
        ] {
            assert!(!can_vanish(src, None), "{src}");
        }
    }

    #[test]
    fn coefficients_that_can_vanish_still_do() {
        for src in [
            "x1",
            "x1 + 2",
            "x1^2",
            "sin(x1)",
            "exp(x1) - 1",
            "1 - tanh(x1)^2 - 1",
            "x1*exp(x2)",
            "sqrt(x1^2)",
            "tanh(x1)",
            "1 + x1^3",
            "2*sqrt(w)",
        ] {
            assert!(can_vanish(src, None), "{src}");
        }
    }

    #[test]
    fn assumptions_bound_symbols() {
        assert!(!can_vanish(
            "2*sqrt(w)/(1 + x1^2)",
            Some(Interval::above(0.0, true))
        ));
        assert!(can_vanish("2*sqrt(w)", Some(Interval::above(0.0, false))));
        assert!(!can_vanish("w + 2", Some(Interval::above(-2.0, true))));
        assert!(can_vanish("w + 2", Some(Interval::above(-2.0, false))));
        assert!(!can_vanish("w", Some(Interval::below(-1.0, false))));
        assert!(!can_vanish("log(w)", Some(Interval::above(1.0, true))));
        assert!(can_vanish("log(w)", Some(Interval::above(0.0, true))));
    }

    #[test]
    fn intersection_keeps_the_tighter_end() {
        let i = Interval::above(0.0, false).intersect(Interval::above(0.0, true));
        assert!(i.lo_open && !i.contains_zero());
        let i = Interval::above(1.0, false).intersect(Interval::below(3.0, true));
        assert_eq!((i.lo, i.hi, i.lo_open, i.hi_open), (1.0, 3.0, false, true));
    }
}
