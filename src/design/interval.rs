//! A conservative interval bound of an expression over all states and times, used to tell a
//! coefficient `g_i` that is bounded away from zero (`2 + sin(x1)`, `1/(m*l^2)`) from one that
//! can vanish (`x1`).

use crate::expr::eval::{apply, rational_to_f64};
use crate::expr::{ExprId, Func, Node, Pool, SymId};

/// A closed interval `[lo, hi]`, possibly unbounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

const ALL: Interval = Interval {
    lo: f64::NEG_INFINITY,
    hi: f64::INFINITY,
};

impl Interval {
    fn point(v: f64) -> Interval {
        Interval { lo: v, hi: v }
    }

    /// Whether 0 may be a value.
    pub fn contains_zero(&self) -> bool {
        !(self.lo > 0.0 || self.hi < 0.0)
    }

    fn add(self, o: Interval) -> Interval {
        Interval {
            lo: self.lo + o.lo,
            hi: self.hi + o.hi,
        }
        .sane()
    }

    fn mul(self, o: Interval) -> Interval {
        let prod = |a: f64, b: f64| if a == 0.0 || b == 0.0 { 0.0 } else { a * b };
        let c = [
            prod(self.lo, o.lo),
            prod(self.lo, o.hi),
            prod(self.hi, o.lo),
            prod(self.hi, o.hi),
        ];
        Interval {
            lo: c.iter().copied().fold(f64::INFINITY, f64::min),
            hi: c.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }
        .sane()
    }

    fn monotone(self, f: impl Fn(f64) -> f64) -> Interval {
        Interval {
            lo: f(self.lo),
            hi: f(self.hi),
        }
        .sane()
    }

    fn powi(self, k: i32) -> Interval {
        if k == 0 {
            return Interval::point(1.0);
        }
        if k < 0 {
            if self.contains_zero() {
                return ALL;
            }
            let p = self.powi(-k);
            return Interval {
                lo: 1.0 / p.hi,
                hi: 1.0 / p.lo,
            }
            .sane();
        }
        if k % 2 == 1 {
            return self.monotone(|v| v.powi(k));
        }
        self.even(|v| v.abs().powi(k))
    }

    /// The bound of an even `f` that grows with `|v|` (`v^(2k)`, `|v|`, `cosh v`): its
    /// extremes are at the endpoints, except the minimum `f(0)` when 0 is inside.
    fn even(self, f: impl Fn(f64) -> f64) -> Interval {
        let (a, b) = (f(self.lo), f(self.hi));
        if self.contains_zero() {
            Interval {
                lo: f(0.0),
                hi: a.max(b),
            }
        } else {
            Interval {
                lo: a.min(b),
                hi: a.max(b),
            }
        }
    }

    /// Replaces NaN bounds (from ∞ − ∞) by the unbounded interval.
    fn sane(self) -> Interval {
        if self.lo.is_nan() || self.hi.is_nan() {
            ALL
        } else {
            self
        }
    }

    /// Bounds `e` when the symbols in `known` take their given values and every other symbol
    /// (states, time, input) ranges over all reals.
    pub fn of(pool: &Pool, e: ExprId, known: &[(SymId, f64)]) -> Interval {
        let order = pool.reachable(&[e]);
        let mut vals: Vec<Interval> = Vec::with_capacity(order.len());
        let get =
            |vals: &Vec<Interval>, id: ExprId| vals[order.binary_search(&id).expect("reachable")];
        for &id in &order {
            let v = match &pool[id] {
                Node::Num(r) => Interval::point(rational_to_f64(r)),
                Node::Pi => Interval::point(std::f64::consts::PI),
                Node::Sym(s) => known
                    .iter()
                    .find(|(k, _)| k == s)
                    .map_or(ALL, |(_, v)| Interval::point(*v)),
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
                            ib.monotone(|v| v.powf(k))
                        } else if ib.lo > 0.0 {
                            Interval {
                                lo: ib.hi.powf(k),
                                hi: ib.lo.powf(k),
                            }
                            .sane()
                        } else {
                            Interval {
                                lo: 0.0,
                                hi: f64::INFINITY,
                            }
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
                                Interval { lo: -1.0, hi: 1.0 }
                            }
                        }
                        Func::Tanh | Func::Atan | Func::Sinh | Func::Exp | Func::Asin => {
                            a.monotone(|v| apply(*f, v, 0.0))
                        }
                        Func::Acos => Interval {
                            lo: apply(*f, a.hi, 0.0),
                            hi: apply(*f, a.lo, 0.0),
                        }
                        .sane(),
                        Func::Log if a.lo > 0.0 => a.monotone(f64::ln),
                        Func::Cosh => a.even(f64::cosh),
                        Func::Abs => a.even(f64::abs),
                        Func::Sign => a.monotone(|v| apply(Func::Sign, v, 0.0)),
                        Func::Min | Func::Max => {
                            let b = get(&vals, args[1]);
                            Interval {
                                lo: apply(*f, a.lo, b.lo),
                                hi: apply(*f, a.hi, b.hi),
                            }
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
