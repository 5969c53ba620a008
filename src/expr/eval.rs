//! Numeric (f64) evaluation of expressions.
//!
//! This is the reference evaluator the differential tests compare generated code against;
//! it walks the DAG once per call (children first, so no recursion).

use num_traits::ToPrimitive;

use super::{ExprId, Func, Node, Pool, Rational};

/// The f64 nearest to an exact rational.
pub fn rational_to_f64(r: &Rational) -> f64 {
    r.to_f64().unwrap_or(f64::NAN)
}

/// Applies one of the grammar's functions to f64 arguments, with the grammar's semantics
/// (`sign(0) = 0`).
pub fn apply(f: Func, a: f64, b: f64) -> f64 {
    match f {
        Func::Sin => a.sin(),
        Func::Cos => a.cos(),
        Func::Tan => a.tan(),
        Func::Asin => a.asin(),
        Func::Acos => a.acos(),
        Func::Atan => a.atan(),
        Func::Sinh => a.sinh(),
        Func::Cosh => a.cosh(),
        Func::Tanh => a.tanh(),
        Func::Exp => a.exp(),
        Func::Log => a.ln(),
        Func::Abs => a.abs(),
        Func::Sign => {
            if a > 0.0 {
                1.0
            } else if a < 0.0 {
                -1.0
            } else {
                a // 0.0, -0.0 or NaN
            }
        }
        Func::Atan2 => a.atan2(b),
        Func::Min => a.min(b),
        Func::Max => a.max(b),
    }
}

/// `b^e` in f64, exact for small integer exponents as far as repeated multiplication is.
pub fn pow_f64(b: f64, e: f64) -> f64 {
    if e == e.trunc() && e.abs() <= 64.0 {
        b.powi(e as i32)
    } else {
        b.powf(e)
    }
}

impl Pool {
    /// Evaluates `roots` with symbol values taken from `env`, indexed by [`SymId`](super::SymId)
    /// index; symbols beyond `env` evaluate to NaN.
    pub fn eval_many(&self, roots: &[ExprId], env: &[f64]) -> Vec<f64> {
        let order = self.reachable(roots);
        // Dense scratch indexed by position in `order`; ids map to positions by binary search,
        // which keeps memory proportional to the expression, not to the pool.
        let mut vals: Vec<f64> = Vec::with_capacity(order.len());
        let pos = |id: ExprId| order.binary_search(&id).expect("children are reachable");
        for &id in &order {
            let v = match &self[id] {
                Node::Num(r) => rational_to_f64(r),
                Node::Pi => std::f64::consts::PI,
                Node::Sym(s) => env.get(s.index()).copied().unwrap_or(f64::NAN),
                Node::Add(ts) => ts.iter().map(|t| vals[pos(*t)]).sum(),
                Node::Mul(fs) => fs.iter().map(|f| vals[pos(*f)]).product(),
                Node::Pow(b, e) => pow_f64(vals[pos(*b)], vals[pos(*e)]),
                Node::Call(f, args) => {
                    let a = vals[pos(args[0])];
                    let b = args.get(1).map_or(0.0, |x| vals[pos(*x)]);
                    apply(*f, a, b)
                }
            };
            vals.push(v);
        }
        roots.iter().map(|r| vals[pos(*r)]).collect()
    }

    /// Evaluates one expression; see [`Pool::eval_many`].
    pub fn eval(&self, root: ExprId, env: &[f64]) -> f64 {
        self.eval_many(&[root], env)[0]
    }
}

/// One instruction of a [`DagTape`]: operands are indices of earlier slots.
#[derive(Debug, Clone)]
enum Op {
    Const(f64),
    Sym(usize),
    Add(Box<[u32]>),
    Mul(Box<[u32]>),
    Pow(u32, u32),
    Call(Func, u32, u32),
}

/// The DAG below some roots flattened once into slots, for evaluating the same expressions at
/// many points (the certificate's random points, differential tests) in O(size) per point.
#[derive(Debug, Clone)]
pub struct DagTape {
    ops: Vec<Op>,
    roots: Vec<u32>,
}

impl DagTape {
    /// Evaluates the roots with symbol values from `env` (indexed by symbol index; missing
    /// symbols are NaN), using `slots` as scratch (resized as needed).
    pub fn eval(&self, env: &[f64], slots: &mut Vec<f64>) -> Vec<f64> {
        let mut out = vec![0.0; self.roots.len()];
        self.eval_into(env, slots, &mut out);
        out
    }

    /// Evaluates the roots into `out` (one value per root, in root order) with symbol
    /// values from `env` (indexed by symbol index; missing symbols are NaN), using `slots`
    /// as scratch.
    ///
    /// Nothing is allocated once `slots` has reached the tape's [`len`](Self::len): this is
    /// the form to call in a loop (the simulation calls it at every integrator stage).
    ///
    /// # Panics
    ///
    /// If `out` is shorter than the number of roots.
    pub fn eval_into(&self, env: &[f64], slots: &mut Vec<f64>, out: &mut [f64]) {
        slots.clear();
        slots.reserve(self.ops.len());
        for op in &self.ops {
            let v = match op {
                Op::Const(c) => *c,
                Op::Sym(s) => env.get(*s).copied().unwrap_or(f64::NAN),
                Op::Add(xs) => xs.iter().map(|&i| slots[i as usize]).sum(),
                Op::Mul(xs) => xs.iter().map(|&i| slots[i as usize]).product(),
                Op::Pow(b, e) => pow_f64(slots[*b as usize], slots[*e as usize]),
                Op::Call(f, a, b) => apply(*f, slots[*a as usize], slots[*b as usize]),
            };
            slots.push(v);
        }
        for (o, &r) in out[..self.roots.len()].iter_mut().zip(&self.roots) {
            *o = slots[r as usize];
        }
    }

    /// How many slots (distinct nodes) the tape has.
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    /// Whether the tape is empty.
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }
}

impl Pool {
    /// Flattens the DAG below `roots` into a [`DagTape`].
    pub fn tape(&self, roots: &[ExprId]) -> DagTape {
        let order = self.reachable(roots);
        let slot = |id: ExprId| order.binary_search(&id).expect("children are reachable") as u32;
        let ops = order
            .iter()
            .map(|&id| match &self[id] {
                Node::Num(r) => Op::Const(rational_to_f64(r)),
                Node::Pi => Op::Const(std::f64::consts::PI),
                Node::Sym(s) => Op::Sym(s.index()),
                Node::Add(ts) => Op::Add(ts.iter().map(|t| slot(*t)).collect()),
                Node::Mul(fs) => Op::Mul(fs.iter().map(|t| slot(*t)).collect()),
                Node::Pow(b, e) => Op::Pow(slot(*b), slot(*e)),
                Node::Call(f, args) => Op::Call(
                    *f,
                    slot(args[0]),
                    args.get(1).map_or(slot(args[0]), |a| slot(*a)),
                ),
            })
            .collect();
        DagTape {
            ops,
            roots: roots.iter().map(|r| slot(*r)).collect(),
        }
    }
}

impl DagTape {
    /// Evaluates the roots and their directional derivatives (forward mode): every symbol
    /// `s` has value `env[s]` and tangent `tangent[s]` (missing tangents are 0).
    pub fn eval_with_tangent(&self, env: &[f64], tangent: &[f64]) -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = Vec::with_capacity(self.ops.len());
        for op in &self.ops {
            let r = match op {
                Op::Const(c) => (*c, 0.0),
                Op::Sym(s) => (
                    env.get(*s).copied().unwrap_or(f64::NAN),
                    tangent.get(*s).copied().unwrap_or(0.0),
                ),
                Op::Add(xs) => xs.iter().fold((0.0, 0.0), |a, &i| {
                    (a.0 + v[i as usize].0, a.1 + v[i as usize].1)
                }),
                Op::Mul(xs) => xs.iter().fold((1.0, 0.0), |a, &i| {
                    let (b, db) = v[i as usize];
                    (a.0 * b, a.1 * b + a.0 * db)
                }),
                Op::Pow(b, e) => {
                    let ((x, dx), (y, dy)) = (v[*b as usize], v[*e as usize]);
                    let p = pow_f64(x, y);
                    let mut d = 0.0;
                    if dx != 0.0 {
                        d += y * pow_f64(x, y - 1.0) * dx;
                    }
                    if dy != 0.0 {
                        d += p * x.ln() * dy;
                    }
                    (p, d)
                }
                Op::Call(f, a, b) => {
                    let ((x, dx), (y, dy)) = (v[*a as usize], v[*b as usize]);
                    let val = apply(*f, x, y);
                    let (px, py) = partials(*f, x, y, val);
                    // A zero tangent (or partial) contributes nothing, even where the other is infinite.
                    let term = |p: f64, d: f64| if d == 0.0 || p == 0.0 { 0.0 } else { p * d };
                    let d = term(px, dx) + if f.arity() == 2 { term(py, dy) } else { 0.0 };
                    (val, d)
                }
            };
            v.push(r);
        }
        self.roots.iter().map(|&r| v[r as usize]).collect()
    }

    /// Evaluates the roots with, for each, a scale of the rounding error of that evaluation:
    /// a number `a >= |value|` such that the computed value is within a few `ε·a` (times the
    /// depth) of the exact one, propagated by first-order error analysis (sums add their
    /// terms' scales, products `Σ a_i Π_{j≠i} |v_j|`, a function its argument's scale times
    /// its derivative). Where the evaluation cancels (`x2^62 - x2^62 + …`), `a` is much
    /// larger than the value, which says how small a residual f64 can resolve there.
    pub fn eval_with_error_scale(&self, env: &[f64]) -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> = Vec::with_capacity(self.ops.len());
        for op in &self.ops {
            let (val, scale) = match op {
                Op::Const(c) => (*c, c.abs()),
                Op::Sym(s) => {
                    let x = env.get(*s).copied().unwrap_or(f64::NAN);
                    (x, x.abs())
                }
                Op::Add(xs) => xs.iter().fold((0.0, 0.0), |a, &i| {
                    (a.0 + v[i as usize].0, a.1 + v[i as usize].1)
                }),
                Op::Mul(xs) => xs.iter().fold((1.0, 0.0), |a, &i| {
                    let (b, sb) = v[i as usize];
                    (a.0 * b, a.1 * b.abs() + a.0.abs() * sb)
                }),
                Op::Pow(b, e) => {
                    let ((x, sx), (y, sy)) = (v[*b as usize], v[*e as usize]);
                    let p = pow_f64(x, y);
                    let mut s = 0.0;
                    if sx != 0.0 {
                        s += (y * pow_f64(x, y - 1.0) * sx).abs();
                    }
                    // A constant exponent has the scale of its value but no error.
                    if sy != 0.0 && !matches!(self.ops[*e as usize], Op::Const(_)) {
                        s += (p * x.abs().ln() * sy).abs();
                    }
                    (p, s)
                }
                Op::Call(f, a, b) => {
                    let ((x, sx), (y, sy)) = (v[*a as usize], v[*b as usize]);
                    let val = apply(*f, x, y);
                    let (px, py) = partials(*f, x, y, val);
                    let term = |p: f64, s: f64| {
                        if s == 0.0 || p == 0.0 {
                            0.0
                        } else {
                            (p * s).abs()
                        }
                    };
                    let s = term(px, sx) + if f.arity() == 2 { term(py, sy) } else { 0.0 };
                    (val, s)
                }
            };
            v.push((val, scale.max(val.abs())));
        }
        self.roots.iter().map(|&r| v[r as usize]).collect()
    }
}

/// The partial derivatives `(∂f/∂x, ∂f/∂y)` of a grammar function at `(x, y)` whose value is
/// `val` (`∂f/∂y` is 0 for one-argument functions; the non-smooth ones take the derivative
/// of the branch they are on).
fn partials(f: Func, x: f64, y: f64, val: f64) -> (f64, f64) {
    match f {
        Func::Sin => (x.cos(), 0.0),
        Func::Cos => (-x.sin(), 0.0),
        Func::Tan => (1.0 + val * val, 0.0),
        Func::Asin => (1.0 / (1.0 - x * x).sqrt(), 0.0),
        Func::Acos => (-1.0 / (1.0 - x * x).sqrt(), 0.0),
        Func::Atan => (1.0 / (1.0 + x * x), 0.0),
        Func::Sinh => (x.cosh(), 0.0),
        Func::Cosh => (x.sinh(), 0.0),
        Func::Tanh => (1.0 - val * val, 0.0),
        Func::Exp => (val, 0.0),
        Func::Log => (1.0 / x, 0.0),
        Func::Atan2 => {
            let r2 = x * x + y * y;
            // atan2(a, b): ∂/∂a = b/r², ∂/∂b = -a/r² (here a = x, b = y).
            (y / r2, -x / r2)
        }
        Func::Abs => (x.signum(), 0.0),
        Func::Sign => (0.0, 0.0),
        Func::Min => {
            if x <= y {
                (1.0, 0.0)
            } else {
                (0.0, 1.0)
            }
        }
        Func::Max => {
            if x >= y {
                (1.0, 0.0)
            } else {
                (0.0, 1.0)
            }
        }
    }
}
