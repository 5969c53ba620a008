//! The recurrence of each kind of node: coefficient `m` of a sum, product, power or
//! function call from the lower coefficients of the node and its children (the table at
//! [`TaylorFlow`]).

use super::series::{cauchy, dprod, dquot, square_coeff};
use super::{SeriesError, Source, TaylorFlow};
use crate::expr::diff::NotSmooth;
use crate::expr::{ExprId, Func, Node, Pool, Rational, SymId};

/// The auxiliary series a node's recurrence carries (besides its own coefficients).
#[derive(Debug)]
pub(super) enum Plan {
    /// `C · V_1 ⋯ V_r` (`r ≥ 1`), with `C` the product of the time-constant factors;
    /// `partial[i]` is the series of `V_1 ⋯ V_{i+2}` for the inner partial products.
    Product {
        constant: ExprId,
        factors: Vec<ExprId>,
        partial: Vec<Vec<ExprId>>,
    },
    /// `b^m` for an integer `m ≥ 2` by binary powering: each step multiplies two earlier
    /// series (the base or a step); every step but the last (the node) has its series in
    /// `aux`.
    Binary {
        base: ExprId,
        steps: Vec<(Src, Src)>,
        aux: Vec<Vec<ExprId>>,
    },
    /// `b^e` with a varying exponent, as `exp(w)` with `w = e·log b`: the series of `log b`
    /// and of `w`.
    VaryingPow {
        base: ExprId,
        exponent: ExprId,
        log: Vec<ExprId>,
        w: Vec<ExprId>,
    },
    /// A series kept one coefficient behind the node (`1 ± tan²`, `√(1 − a²)`, `1 + a²`,
    /// `x² + y²`), extended lazily before the node's next coefficient.
    Lagging(Vec<ExprId>),
}

/// An operand of a binary-powering step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Src {
    Base,
    Step(usize),
}

impl TaylorFlow {
    /// Coefficient `m ≥ 1` of the varying node `id`, all lower ones and its children's up to
    /// `m` being available.
    pub(super) fn next_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        m: usize,
    ) -> std::result::Result<ExprId, SeriesError> {
        let node = pool[id].clone();
        Ok(match node {
            Node::Num(_) | Node::Pi => unreachable!("constants do not vary"),
            Node::Sym(s) => return self.symbol_coeff(pool, s, m),
            Node::Add(ts) => {
                let terms: Vec<ExprId> = ts
                    .iter()
                    .map(|t| self.s(*t)[m])
                    .filter(|c| !pool.is_zero(*c))
                    .collect();
                pool.add(&terms)
            }
            Node::Mul(fs) => self.product_coeff(pool, id, &fs, m),
            Node::Pow(b, e) => self.pow_coeff(pool, id, b, e, m),
            Node::Call(f, args) => return self.call_coeff(pool, id, f, &args, m),
        })
    }

    /// Coefficient `m ≥ 1` of a symbol with a source.
    fn symbol_coeff(
        &mut self,
        pool: &mut Pool,
        s: SymId,
        m: usize,
    ) -> std::result::Result<ExprId, SeriesError> {
        let unavailable = SeriesError::Unavailable {
            symbol: s,
            order: m,
        };
        match self.sources.get(&s).cloned().ok_or(unavailable.clone())? {
            Source::Time => Ok(if m == 1 { pool.one() } else { self.zero }),
            Source::Known(v) => v.get(m).copied().ok_or(unavailable),
            Source::Flow { f, g, next } => {
                // x[m] = F[m−1]/m with F = f + g·next: needs f, g and next to order m−1 only.
                let next = next.ok_or(unavailable)?;
                self.ensure(pool, f, m - 1)?;
                self.ensure(pool, g, m - 1)?;
                self.ensure(pool, next, m - 1)?;
                let gx = cauchy(pool, None, self.s(g), self.s(next), m - 1);
                let fm = self.s(f)[m - 1];
                let sum = pool.add2(fm, gx);
                let c = pool.frac(1, m as i64);
                Ok(pool.mul2(c, sum))
            }
        }
    }

    /// Coefficient `m ≥ 1` of a product: `C · V_1 ⋯ V_r` with partial products
    /// `P_i = P_{i−1} · V_i` as Cauchy products, `C` folded into the terms of the last one.
    fn product_coeff(&mut self, pool: &mut Pool, id: ExprId, fs: &[ExprId], m: usize) -> ExprId {
        let mut plan = match self.plans.remove(&id) {
            Some(p) => p,
            None => {
                let (vary, konst): (Vec<ExprId>, Vec<ExprId>) =
                    fs.iter().partition(|f| self.varying[*f]);
                let constant = pool.mul(&konst);
                let partial = (2..vary.len())
                    .map(|i| vec![pool.mul(&vary[..i])])
                    .collect();
                Plan::Product {
                    constant,
                    factors: vary,
                    partial,
                }
            }
        };
        let Plan::Product {
            constant,
            factors,
            partial,
        } = &mut plan
        else {
            unreachable!("a product's plan")
        };
        let c = (!pool.is_one(*constant)).then_some(*constant);
        let r = factors.len();
        let out = if r == 1 {
            let v = self.s(factors[0])[m];
            match c {
                Some(c) => pool.mul2(c, v),
                None => v,
            }
        } else {
            for i in 0..r - 2 {
                let left: &[ExprId] = if i == 0 {
                    self.s(factors[0])
                } else {
                    &partial[i - 1]
                };
                let v = cauchy(pool, None, left, self.s(factors[i + 1]), m);
                partial[i].push(v);
            }
            let left: &[ExprId] = if r == 2 {
                self.s(factors[0])
            } else {
                &partial[r - 3]
            };
            cauchy(pool, c, left, self.s(factors[r - 1]), m)
        };
        self.plans.insert(id, plan);
        out
    }

    /// Coefficient `m ≥ 1` of a power.
    fn pow_coeff(&mut self, pool: &mut Pool, id: ExprId, b: ExprId, e: ExprId, m: usize) -> ExprId {
        if self.varying[&e] {
            return self.varying_pow_coeff(pool, id, b, e, m);
        }
        let int_exp = pool
            .as_num(e)
            .filter(|r| r.is_integer())
            .and_then(|r| num_traits::ToPrimitive::to_i64(&r.to_integer()));
        if let Some(p) = int_exp.filter(|&p| p >= 2) {
            return self.binary_pow_coeff(pool, id, b, p, m);
        }
        // Miller: from y' b = r y b', y[m] = (1/(m b0)) Σ_{j=1..m} (r j − (m−j)) b[j] y[m−j].
        // The factor y[m−j]/b0 merges into b^(r−1)-type powers, the atoms the symbolic
        // derivative r·b^(r−1)·b' uses.
        let (bs, ys) = (self.s(b), self.s(id));
        let inv = pool.recip(bs[0]);
        let mut terms = Vec::with_capacity(m);
        for j in 1..=m {
            let (x, y) = (bs[j], ys[m - j]);
            if pool.is_zero(x) || pool.is_zero(y) {
                continue;
            }
            // (r j − (m − j)) / m
            let rj = pool.scale(Rational::new((j as i64).into(), (m as i64).into()), e);
            let off = pool.frac(j as i64 - m as i64, m as i64);
            let c = pool.add2(rj, off);
            if pool.is_zero(c) {
                continue;
            }
            // 1/b0 goes into every term, where it merges with the powers of b in y[m−j]
            // (b^r · b^-1 = b^(r−1)), as in the symbolic derivative.
            terms.push(pool.mul(&[c, x, y, inv]));
        }
        pool.add(&terms)
    }

    /// Coefficient `m ≥ 1` of `b^p` (integer `p ≥ 2`) by binary powering: squarings and
    /// multiplications by `b`, each a Cauchy product (squares use their symmetry).
    fn binary_pow_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        b: ExprId,
        p: i64,
        m: usize,
    ) -> ExprId {
        let mut plan = match self.plans.remove(&id) {
            Some(plan) => plan,
            None => {
                let bits = 64 - p.leading_zeros();
                let (mut acc, mut exp) = (Src::Base, 1i64);
                let (mut steps, mut exps) = (Vec::new(), Vec::new());
                for bit in (0..bits - 1).rev() {
                    steps.push((acc, acc));
                    exp *= 2;
                    exps.push(exp);
                    acc = Src::Step(steps.len() - 1);
                    if (p >> bit) & 1 == 1 {
                        steps.push((acc, Src::Base));
                        exp += 1;
                        exps.push(exp);
                        acc = Src::Step(steps.len() - 1);
                    }
                }
                debug_assert_eq!(exp, p);
                let aux = exps[..exps.len() - 1]
                    .iter()
                    .map(|&e| vec![pool.powi(b, e)])
                    .collect();
                Plan::Binary {
                    base: b,
                    steps,
                    aux,
                }
            }
        };
        let Plan::Binary { base, steps, aux } = &mut plan else {
            unreachable!("a power's plan")
        };
        let last = steps.len() - 1;
        let mut out = self.zero;
        for (i, &(l, r)) in steps.iter().enumerate() {
            let get = |src: Src| -> &[ExprId] {
                match src {
                    Src::Base => self.s(*base),
                    Src::Step(s) => &aux[s],
                }
            };
            let v = if l == r {
                square_coeff(pool, get(l), m)
            } else {
                cauchy(pool, None, get(l), get(r), m)
            };
            if i == last {
                out = v;
            } else {
                aux[i].push(v);
            }
        }
        self.plans.insert(id, plan);
        out
    }

    /// Coefficient `m ≥ 1` of `b^e` with a varying exponent: `y = exp(w)`, `w = e·log b`,
    /// `L = log b` with `L[m] = (b[m] − Σ_{j=1..m−1} (j/m) L[j] b[m−j]) / b[0]`,
    /// `w[m] = Σ e[i] L[m−i]`, `y[m] = (1/m) Σ_{j=1..m} j w[j] y[m−j]`.
    fn varying_pow_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        b: ExprId,
        e: ExprId,
        m: usize,
    ) -> ExprId {
        let mut plan = match self.plans.remove(&id) {
            Some(plan) => plan,
            None => {
                let l0 = pool.call(Func::Log, &[b]);
                let w0 = pool.mul2(e, l0);
                Plan::VaryingPow {
                    base: b,
                    exponent: e,
                    log: vec![l0],
                    w: vec![w0],
                }
            }
        };
        let Plan::VaryingPow {
            base,
            exponent,
            log,
            w,
        } = &mut plan
        else {
            unreachable!("a power's plan")
        };
        let bs = self.s(*base);
        let lm = dquot(pool, vec![bs[m]], log, bs, m);
        log.push(lm);
        let wm = cauchy(pool, None, self.s(*exponent), log, m);
        w.push(wm);
        let out = dprod(pool, 1, w, self.s(id), m);
        self.plans.insert(id, plan);
        out
    }

    /// Coefficient `m ≥ 1` of a function call.
    fn call_coeff(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        f: Func,
        args: &[ExprId],
        m: usize,
    ) -> std::result::Result<ExprId, SeriesError> {
        let a = args[0];
        Ok(match f {
            Func::Abs | Func::Sign | Func::Min | Func::Max => {
                return Err(SeriesError::NotSmooth(NotSmooth { func: f, call: id }));
            }
            Func::Sin | Func::Cos | Func::Sinh | Func::Cosh => {
                // The pair (sin a, cos a) — or (sinh a, cosh a) — is computed together: each
                // one's coefficient m needs the other's up to m − 1, and the companion is the
                // canonical node, so a DAG holding both computes them once.
                let (other, sign) = match f {
                    Func::Sin => (Func::Cos, 1),
                    Func::Cos => (Func::Sin, -1),
                    Func::Sinh => (Func::Cosh, 1),
                    _ => (Func::Sinh, 1),
                };
                let c = pool.call(other, &[a]);
                debug_assert!(
                    matches!(&pool[c], Node::Call(g, xs) if *g == other && xs[0] == a),
                    "the companion of a canonical call is canonical"
                );
                self.varying.insert(c, true);
                self.extend(pool, c, m - 1)?;
                dprod(pool, sign, self.s(a), self.s(c), m)
            }
            Func::Exp => dprod(pool, 1, self.s(a), self.s(id), m),
            Func::Log => dquot(pool, vec![self.s(a)[m]], self.s(id), self.s(a), m),
            Func::Tan | Func::Tanh => {
                // ẏ = ȧ q, q = 1 ± y²; q lags one coefficient behind y.
                let sign = if f == Func::Tan { 1 } else { -1 };
                let mut q = self.lagging(pool, id, |pool| {
                    let one = pool.one();
                    let y2 = pool.powi(id, 2);
                    let y2 = if sign == 1 { y2 } else { pool.neg(y2) };
                    pool.add2(one, y2)
                });
                while q.len() < m {
                    let sq = square_coeff(pool, self.s(id), q.len());
                    q.push(if sign == 1 { sq } else { pool.neg(sq) });
                }
                let out = dprod(pool, 1, self.s(a), &q, m);
                self.plans.insert(id, Plan::Lagging(q));
                out
            }
            Func::Atan => {
                // ẏ (1 + a²) = ȧ.
                let mut q = self.lagging(pool, id, |pool| {
                    let one = pool.one();
                    let a2 = pool.powi(a, 2);
                    pool.add2(one, a2)
                });
                while q.len() < m {
                    let k = q.len();
                    q.push(square_coeff(pool, self.s(a), k));
                }
                let out = dquot(pool, vec![self.s(a)[m]], self.s(id), &q, m);
                self.plans.insert(id, Plan::Lagging(q));
                out
            }
            Func::Asin | Func::Acos => {
                // ẏ s = ±ȧ with s = √(1 − a²), and ṡ = ∓a ẏ (s = cos y, resp. sin y).
                let sign = if f == Func::Asin { 1 } else { -1 };
                let mut s = self.lagging(pool, id, |pool| {
                    let one = pool.one();
                    let a2 = pool.powi(a, 2);
                    let d = pool.sub(one, a2);
                    pool.sqrt(d)
                });
                while s.len() < m {
                    let k = s.len();
                    s.push(dprod(pool, -sign, self.s(id), self.s(a), k));
                }
                let am = self.s(a)[m];
                let w = if sign == 1 { am } else { pool.neg(am) };
                let out = dquot(pool, vec![w], self.s(id), &s, m);
                self.plans.insert(id, Plan::Lagging(s));
                out
            }
            Func::Atan2 => {
                // θ = atan2(y, x): θ̇ (x² + y²) = x ẏ − y ẋ, whose coefficient k−1 divided by k
                // is Σ_{i=0..k−1} ((k−i)/k) (x[i] y[k−i] − y[i] x[k−i]).
                let (y, x) = (args[0], args[1]);
                let mut q = self.lagging(pool, id, |pool| {
                    let x2 = pool.powi(x, 2);
                    let y2 = pool.powi(y, 2);
                    pool.add2(x2, y2)
                });
                while q.len() < m {
                    let k = q.len();
                    let sx = square_coeff(pool, self.s(x), k);
                    let sy = square_coeff(pool, self.s(y), k);
                    q.push(pool.add2(sx, sy));
                }
                let (xs, ys) = (self.s(x), self.s(y));
                let mut w = Vec::with_capacity(2 * m);
                for i in 0..m {
                    for (p, q2, sign) in [(xs[i], ys[m - i], 1), (ys[i], xs[m - i], -1)] {
                        if pool.is_zero(p) || pool.is_zero(q2) {
                            continue;
                        }
                        let c = pool.frac(sign * (m - i) as i64, m as i64);
                        w.push(pool.mul(&[c, p, q2]));
                    }
                }
                let out = dquot(pool, w, self.s(id), &q, m);
                self.plans.insert(id, Plan::Lagging(q));
                out
            }
        })
    }

    /// Takes the lagging auxiliary series of `id` out of its plan, creating it with
    /// coefficient 0 from `init` the first time.
    fn lagging(
        &mut self,
        pool: &mut Pool,
        id: ExprId,
        init: impl FnOnce(&mut Pool) -> ExprId,
    ) -> Vec<ExprId> {
        match self.plans.remove(&id) {
            Some(Plan::Lagging(q)) => q,
            Some(_) => unreachable!("a call's plan is a lagging series"),
            None => vec![init(pool)],
        }
    }
}
