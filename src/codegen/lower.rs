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

use std::collections::HashMap;
use std::fmt;

use num_traits::{Signed, ToPrimitive};

use crate::expr::{ExprId, Func, Node, Pool, Rational, SymId};

/// Integer exponents up to this magnitude become multiplications; larger ones call `pow`.
pub const MAX_POWER: u32 = 16;

/// A function called by a lowered program.
///
/// These are the grammar's [`Func`]s plus the calls that powers lower to.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Fun {
    /// sine
    Sin,
    /// cosine
    Cos,
    /// tangent
    Tan,
    /// arcsine
    Asin,
    /// arccosine
    Acos,
    /// arctangent
    Atan,
    /// hyperbolic sine
    Sinh,
    /// hyperbolic cosine
    Cosh,
    /// hyperbolic tangent
    Tanh,
    /// natural exponential
    Exp,
    /// natural logarithm
    Log,
    /// absolute value
    Abs,
    /// sign: 1 for positive, -1 for negative arguments, the argument itself otherwise
    /// (±0 and NaN)
    Sign,
    /// square root
    Sqrt,
    /// `atan2(y, x)`
    Atan2,
    /// minimum of two values (IEEE `fmin`: a NaN operand is ignored)
    Min,
    /// maximum of two values (IEEE `fmax`: a NaN operand is ignored)
    Max,
    /// `pow(base, exponent)`
    Pow,
}

impl Fun {
    /// Every function, in declaration order.
    pub const ALL: [Fun; 18] = [
        Fun::Sin,
        Fun::Cos,
        Fun::Tan,
        Fun::Asin,
        Fun::Acos,
        Fun::Atan,
        Fun::Sinh,
        Fun::Cosh,
        Fun::Tanh,
        Fun::Exp,
        Fun::Log,
        Fun::Abs,
        Fun::Sign,
        Fun::Sqrt,
        Fun::Atan2,
        Fun::Min,
        Fun::Max,
        Fun::Pow,
    ];

    /// The function's name in the system-file grammar (also its C `double` name, except
    /// for `abs`, `min`, `max` and `sign`).
    pub fn name(self) -> &'static str {
        match self {
            Fun::Sin => "sin",
            Fun::Cos => "cos",
            Fun::Tan => "tan",
            Fun::Asin => "asin",
            Fun::Acos => "acos",
            Fun::Atan => "atan",
            Fun::Sinh => "sinh",
            Fun::Cosh => "cosh",
            Fun::Tanh => "tanh",
            Fun::Exp => "exp",
            Fun::Log => "log",
            Fun::Abs => "abs",
            Fun::Sign => "sign",
            Fun::Sqrt => "sqrt",
            Fun::Atan2 => "atan2",
            Fun::Min => "min",
            Fun::Max => "max",
            Fun::Pow => "pow",
        }
    }

    /// How many arguments the function takes (1 or 2).
    pub fn arity(self) -> usize {
        match self {
            Fun::Atan2 | Fun::Min | Fun::Max | Fun::Pow => 2,
            _ => 1,
        }
    }

    fn from_func(f: Func) -> Fun {
        match f {
            Func::Sin => Fun::Sin,
            Func::Cos => Fun::Cos,
            Func::Tan => Fun::Tan,
            Func::Asin => Fun::Asin,
            Func::Acos => Fun::Acos,
            Func::Atan => Fun::Atan,
            Func::Sinh => Fun::Sinh,
            Func::Cosh => Fun::Cosh,
            Func::Tanh => Fun::Tanh,
            Func::Exp => Fun::Exp,
            Func::Log => Fun::Log,
            Func::Abs => Fun::Abs,
            Func::Sign => Fun::Sign,
            Func::Atan2 => Fun::Atan2,
            Func::Min => Fun::Min,
            Func::Max => Fun::Max,
        }
    }

    /// Applies a one-argument function in `f64`, with the semantics every back end emits.
    #[inline]
    pub fn apply1(self, a: f64) -> f64 {
        match self {
            Fun::Sin => a.sin(),
            Fun::Cos => a.cos(),
            Fun::Tan => a.tan(),
            Fun::Asin => a.asin(),
            Fun::Acos => a.acos(),
            Fun::Atan => a.atan(),
            Fun::Sinh => a.sinh(),
            Fun::Cosh => a.cosh(),
            Fun::Tanh => a.tanh(),
            Fun::Exp => a.exp(),
            Fun::Log => a.ln(),
            Fun::Abs => a.abs(),
            Fun::Sign => sign(a),
            Fun::Sqrt => a.sqrt(),
            Fun::Atan2 | Fun::Min | Fun::Max | Fun::Pow => f64::NAN,
        }
    }

    /// Applies a two-argument function in `f64`, with the semantics every back end emits.
    #[inline]
    pub fn apply2(self, a: f64, b: f64) -> f64 {
        match self {
            Fun::Atan2 => a.atan2(b),
            Fun::Min => a.min(b),
            Fun::Max => a.max(b),
            Fun::Pow => a.powf(b),
            _ => f64::NAN,
        }
    }
}

/// The sign function as generated code computes it: 1, -1, or the argument itself for
/// ±0 and NaN.
#[inline]
pub fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        v
    }
}

/// A binary arithmetic operator.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum BinOp {
    /// `a + b`
    Add,
    /// `a - b`
    Sub,
    /// `a * b`
    Mul,
    /// `a / b`
    Div,
}

impl BinOp {
    /// The operator's symbol.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
        }
    }
}

/// One node of a lowered program. Operands are indices of earlier nodes of the same
/// program, so ascending index order is an evaluation order.
#[derive(Clone, Copy, PartialEq, Debug)]
pub enum Op {
    /// The program input in this slot (see [`Program::inputs`]).
    Input(usize),
    /// A constant.
    Const(f64),
    /// `-a`
    Neg(usize),
    /// `a op b`
    Bin(BinOp, usize, usize),
    /// `f(a)`
    Call1(Fun, usize),
    /// `f(a, b)`
    Call2(Fun, usize, usize),
}

impl Op {
    /// Whether the node is a leaf (an input or a constant), which is never a temporary.
    pub fn is_leaf(&self) -> bool {
        matches!(self, Op::Input(_) | Op::Const(_))
    }

    /// The operand indices of the node.
    pub fn operands(&self) -> impl Iterator<Item = usize> {
        let (a, b) = match *self {
            Op::Input(_) | Op::Const(_) => (None, None),
            Op::Neg(a) | Op::Call1(_, a) => (Some(a), None),
            Op::Bin(_, a, b) | Op::Call2(_, a, b) => (Some(a), Some(b)),
        };
        a.into_iter().chain(b)
    }

    fn remap(&self, m: &[usize]) -> Op {
        match *self {
            Op::Input(s) => Op::Input(s),
            Op::Const(c) => Op::Const(c),
            Op::Neg(a) => Op::Neg(m[a]),
            Op::Bin(o, a, b) => Op::Bin(o, m[a], m[b]),
            Op::Call1(f, a) => Op::Call1(f, m[a]),
            Op::Call2(f, a, b) => Op::Call2(f, m[a], m[b]),
        }
    }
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

/// Operation counts of a program, each operation counted once.
#[derive(Clone, Copy, PartialEq, Eq, Default, Debug)]
pub struct OpCount {
    /// Additions, subtractions and negations.
    pub add_sub: usize,
    /// Multiplications.
    pub mul: usize,
    /// Divisions.
    pub div: usize,
    /// Function calls (including `sqrt`, `pow`, `abs`, `sign`, `min`, `max`, `atan2`).
    pub calls: usize,
}

impl OpCount {
    /// All operations together.
    pub fn total(&self) -> usize {
        self.add_sub + self.mul + self.div + self.calls
    }

    fn count(&mut self, op: &Op) {
        match op {
            Op::Input(_) | Op::Const(_) => {}
            Op::Neg(_) | Op::Bin(BinOp::Add | BinOp::Sub, ..) => self.add_sub += 1,
            Op::Bin(BinOp::Mul, ..) => self.mul += 1,
            Op::Bin(BinOp::Div, ..) => self.div += 1,
            Op::Call1(..) | Op::Call2(..) => self.calls += 1,
        }
    }
}

impl fmt::Display for OpCount {
    /// `23 (9 add/sub, 12 mul, 1 div, 1 call)`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({} add/sub, {} mul, {} div, {} call{})",
            self.total(),
            self.add_sub,
            self.mul,
            self.div,
            self.calls,
            if self.calls == 1 { "" } else { "s" }
        )
    }
}

/// One output to lower: its canonical root and, optionally, an equivalent alternative
/// (normally the expanded sum-of-products form) to emit instead when it is cheaper.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct Output {
    /// The root as derived (the factored DAG).
    pub factored: ExprId,
    /// An equal expression in another form, typically the expanded normal form.
    pub expanded: Option<ExprId>,
}

impl From<ExprId> for Output {
    fn from(id: ExprId) -> Output {
        Output {
            factored: id,
            expanded: None,
        }
    }
}

/// Which of an output's two forms was emitted.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Form {
    /// The factored DAG ([`Output::factored`]).
    Factored,
    /// The alternative ([`Output::expanded`]).
    Expanded,
}

/// How the form of one output was chosen: the operations each alternative would add to
/// the outputs before it.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct Choice {
    /// The form emitted.
    pub form: Form,
    /// Operations the factored form adds.
    pub factored_ops: usize,
    /// Operations the expanded form adds, when there was one.
    pub expanded_ops: Option<usize>,
}

/// Options of [`lower_with`].
#[derive(Clone, Debug, Default)]
pub struct LowerOptions {
    /// Split statements so that none is wider than this many characters when printed
    /// (estimated): a subexpression that would make a statement too wide becomes a
    /// temporary. This never changes the operation count. `None` never splits.
    pub max_width: Option<usize>,
    /// The printed width of each input slot, for the estimate (missing slots count 8).
    pub input_widths: Vec<usize>,
}

/// Why an expression could not be lowered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LowerError {
    /// The expression mentions a symbol that is not one of the program's inputs.
    #[error("symbol `{name}` is not an input of the generated function")]
    UnknownSymbol {
        /// The symbol's name.
        name: String,
    },
}

/// A straight-line program: the lowered DAG of a set of outputs, with temporaries marked.
///
/// # Invariants
/// * every operand index is smaller than the index of the node using it;
/// * every node is reachable from an output, and every operation in it is computed once:
///   a node used more than once is a temporary ([`Program::temp_of`]).
#[derive(Clone, Debug)]
pub struct Program {
    inputs: Vec<SymId>,
    ops: Vec<Op>,
    temp_of: Vec<Option<usize>>,
    temps: Vec<usize>,
    outputs: Vec<usize>,
    count: OpCount,
    choices: Vec<Choice>,
}

impl Program {
    /// The input slots: slot `i` holds the value of symbol `inputs()[i]`.
    pub fn inputs(&self) -> &[SymId] {
        &self.inputs
    }

    /// How many nodes the program has (also the register count of its [`Tape`]).
    pub fn len(&self) -> usize {
        self.ops.len()
    }

    /// Whether the program has no node (it has no output).
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }

    /// Node `i`.
    pub fn node(&self, i: usize) -> Op {
        self.ops[i]
    }

    /// Every node, in evaluation order.
    pub fn nodes(&self) -> &[Op] {
        &self.ops
    }

    /// The temporary number `K` (printed `_tmpK`) of node `i`, if it is one.
    pub fn temp_of(&self, i: usize) -> Option<usize> {
        self.temp_of[i]
    }

    /// The nodes that are temporaries, in order (`_tmp0`, `_tmp1`, …; children first).
    pub fn temps(&self) -> &[usize] {
        &self.temps
    }

    /// The node of each output.
    pub fn outputs(&self) -> &[usize] {
        &self.outputs
    }

    /// The operation counts.
    pub fn op_count(&self) -> OpCount {
        self.count
    }

    /// How each output's form was chosen.
    pub fn choices(&self) -> &[Choice] {
        &self.choices
    }

    /// Whether input slot `slot` is used by any output.
    pub fn uses_input(&self, slot: usize) -> bool {
        self.ops.contains(&Op::Input(slot))
    }

    /// Whether the program calls `f`.
    pub fn calls(&self, f: Fun) -> bool {
        self.ops
            .iter()
            .any(|op| matches!(op, Op::Call1(g, _) | Op::Call2(g, _, _) if *g == f))
    }

    /// The flat `f64` evaluator of this program.
    pub fn tape(&self) -> Tape {
        Tape::new(self)
    }
}

/// Lowers `outputs` (expressions over the symbols `inputs`) to one program, without
/// splitting statements.
///
/// # Errors
/// [`LowerError::UnknownSymbol`] when an output mentions a symbol not in `inputs`.
pub fn lower(pool: &Pool, inputs: &[SymId], outputs: &[Output]) -> Result<Program, LowerError> {
    lower_with(pool, inputs, outputs, &LowerOptions::default())
}

/// Lowers `outputs` (expressions over the symbols `inputs`) to one program.
///
/// # Errors
/// [`LowerError::UnknownSymbol`] when an output mentions a symbol not in `inputs`.
pub fn lower_with(
    pool: &Pool,
    inputs: &[SymId],
    outputs: &[Output],
    options: &LowerOptions,
) -> Result<Program, LowerError> {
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

    // Choose the form of each output by the operations it adds to what is chosen so far.
    let mut chosen: Vec<usize> = Vec::with_capacity(outputs.len());
    let mut choices = Vec::with_capacity(outputs.len());
    let mut base = 0;
    for &(f, e) in &alts {
        chosen.push(f);
        let with_f = b.cost(&chosen).total();
        let choice = match e {
            Some(e) => {
                *chosen.last_mut().expect("just pushed") = e;
                let with_e = b.cost(&chosen).total();
                let (fo, eo) = (with_f - base, with_e - base);
                if eo < fo {
                    base = with_e;
                    Choice {
                        form: Form::Expanded,
                        factored_ops: fo,
                        expanded_ops: Some(eo),
                    }
                } else {
                    *chosen.last_mut().expect("just pushed") = f;
                    base = with_f;
                    Choice {
                        form: Form::Factored,
                        factored_ops: fo,
                        expanded_ops: Some(eo),
                    }
                }
            }
            None => {
                let fo = with_f - base;
                base = with_f;
                Choice {
                    form: Form::Factored,
                    factored_ops: fo,
                    expanded_ops: None,
                }
            }
        };
        choices.push(choice);
    }

    Ok(b.finish(inputs, &chosen, choices, options))
}

struct Builder<'p> {
    pool: &'p Pool,
    slots: HashMap<SymId, usize>,
    ops: Vec<Op>,
    memo: HashMap<Key, usize>,
    /// canonical node → lowered value
    value: HashMap<ExprId, usize>,
    /// canonical node → its constant value, when it has no symbols
    konst: HashMap<ExprId, Option<f64>>,
    /// (base, k) → base^k for k ≥ 1
    powers: HashMap<(usize, u32), usize>,
}

impl<'p> Builder<'p> {
    fn new(pool: &'p Pool, inputs: &[SymId]) -> Builder<'p> {
        let mut slots = HashMap::with_capacity(inputs.len());
        for (i, s) in inputs.iter().enumerate() {
            slots.entry(*s).or_insert(i);
        }
        Builder {
            pool,
            slots,
            ops: Vec::new(),
            memo: HashMap::new(),
            value: HashMap::new(),
            konst: HashMap::new(),
            powers: HashMap::new(),
        }
    }

    fn push(&mut self, op: Op) -> usize {
        let key = Key::from(op);
        if let Some(&i) = self.memo.get(&key) {
            return i;
        }
        debug_assert!(op.operands().all(|o| o < self.ops.len()));
        let i = self.ops.len();
        self.ops.push(op);
        self.memo.insert(key, i);
        i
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
    fn lower_root(&mut self, root: ExprId) -> Result<usize, LowerError> {
        for id in self.pool.reachable(&[root]) {
            if self.value.contains_key(&id) {
                continue;
            }
            let k = self.fold(id);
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
                let f = Fun::from_func(*f);
                let a = kid(&xs[0])?;
                Some(if f.arity() == 1 {
                    f.apply1(a)
                } else {
                    f.apply2(a, kid(&xs[1])?)
                })
            }
        }
    }

    fn lower_node(&mut self, id: ExprId) -> Result<usize, LowerError> {
        let pool = self.pool;
        Ok(match &pool[id] {
            Node::Num(_) | Node::Pi => unreachable!("constants are folded"),
            Node::Sym(s) => match self.slots.get(s) {
                Some(&slot) => self.push(Op::Input(slot)),
                None => {
                    return Err(LowerError::UnknownSymbol {
                        name: pool.name(*s).to_string(),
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
                let f = Fun::from_func(*f);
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
        let doubled = r * Rational::from_integer(2.into());
        if !doubled.is_integer() {
            return None;
        }
        let twice = doubled.to_integer().to_u32()?;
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
        let mut top: Option<usize> = if coeff == 1.0 || negate || num.is_empty() {
            None
        } else {
            Some(self.konst_op(coeff))
        };
        for n in num {
            top = Some(match top {
                None => n,
                Some(t) => self.bin(BinOp::Mul, t, n),
            });
        }
        let den = den.into_iter().reduce(|a, d| self.bin(BinOp::Mul, a, d));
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
        let first = parts
            .iter()
            .position(|(neg, _)| !neg)
            .expect("some term is positive");
        let mut acc = parts[first].1;
        for (i, &(neg, mag)) in parts.iter().enumerate() {
            if i == first {
                continue;
            }
            acc = self.bin(if neg { BinOp::Sub } else { BinOp::Add }, acc, mag);
        }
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

    /// Keeps what `roots` need, renumbered in evaluation order, and marks temporaries.
    fn finish(
        self,
        inputs: &[SymId],
        roots: &[usize],
        choices: Vec<Choice>,
        options: &LowerOptions,
    ) -> Program {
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

        let mut uses = vec![0usize; ops.len()];
        for op in &ops {
            for o in op.operands() {
                uses[o] += 1;
            }
        }
        for &o in &outputs {
            uses[o] += 1;
        }
        let mut is_temp: Vec<bool> = ops
            .iter()
            .zip(&uses)
            .map(|(op, &u)| !op.is_leaf() && u > 1)
            .collect();
        if let Some(max) = options.max_width {
            split_wide(&ops, &mut is_temp, max, &options.input_widths);
        }
        let mut temp_of = vec![None; ops.len()];
        let mut temps = Vec::new();
        for (i, t) in is_temp.iter().enumerate() {
            if *t {
                temp_of[i] = Some(temps.len());
                temps.push(i);
            }
        }
        let mut count = OpCount::default();
        for op in &ops {
            count.count(op);
        }
        Program {
            inputs: inputs.to_vec(),
            ops,
            temp_of,
            temps,
            outputs,
            count,
            choices,
        }
    }
}

/// Precedence levels used by every printer: sums 1, products 2, negation 3, atoms 4.
pub fn precedence(op: &Op) -> u8 {
    match op {
        Op::Bin(BinOp::Add | BinOp::Sub, ..) => 1,
        Op::Bin(BinOp::Mul | BinOp::Div, ..) => 2,
        Op::Neg(_) => 3,
        Op::Input(_) | Op::Call1(..) | Op::Call2(..) => 4,
        Op::Const(c) => {
            if *c < 0.0 {
                3
            } else {
                4
            }
        }
    }
}

/// Whether operand `child` of `parent` is printed in parentheses (when it is not a
/// temporary). Operators print left-associatively and the tree is printed faithfully: a
/// right operand of equal precedence is parenthesised, so the printed code evaluates
/// exactly the program's operations in the program's order. A negation under a product
/// is not parenthesised on the left (`-a*b` equals `-(a*b)` exactly in IEEE arithmetic),
/// and a negative operand on the right always is (`a*(-b)`).
pub fn needs_parens(parent: &Op, child: &Op, right: bool) -> bool {
    let (pp, cp) = (precedence(parent), precedence(child));
    match parent {
        Op::Neg(_) => cp == 1 || cp == 3,
        Op::Bin(..) => {
            if right {
                cp <= pp || cp == 3
            } else {
                cp < pp
            }
        }
        _ => false,
    }
}

/// Estimated width of a temporary's name.
const TEMP_WIDTH: usize = 7;
/// Estimated width of a call's name and parentheses (the longest spelling over targets).
const CALL_WIDTH: usize = 15;

fn const_width(c: f64) -> usize {
    // The longest spelling over targets: the shortest round-trip digits plus a suffix, or
    // a named constant path.
    format!("{c:?}").len() + 4
}

/// Marks extra temporaries so that no statement's estimated width exceeds `max`.
fn split_wide(ops: &[Op], is_temp: &mut [bool], max: usize, input_widths: &[usize]) {
    let mut width = vec![0usize; ops.len()];
    for i in 0..ops.len() {
        let op = ops[i];
        let leaf_width = match op {
            Op::Input(s) => Some(input_widths.get(s).copied().unwrap_or(8)),
            Op::Const(c) => Some(const_width(c)),
            _ => None,
        };
        if let Some(w) = leaf_width {
            width[i] = w;
            continue;
        }
        loop {
            let w = inline_width(ops, is_temp, &width, i);
            if w <= max {
                width[i] = w;
                break;
            }
            // Hoist the widest operand that can be hoisted.
            let widest = op
                .operands()
                .filter(|&o| !is_temp[o] && !ops[o].is_leaf())
                .max_by_key(|&o| (width[o], std::cmp::Reverse(o)));
            match widest {
                Some(o) => is_temp[o] = true,
                None => {
                    width[i] = w;
                    break;
                }
            }
        }
    }
}

fn inline_width(ops: &[Op], is_temp: &[bool], width: &[usize], i: usize) -> usize {
    let op = &ops[i];
    let operand = |o: usize, right: bool| -> usize {
        if is_temp[o] {
            TEMP_WIDTH
        } else {
            width[o]
                + if needs_parens(op, &ops[o], right) {
                    2
                } else {
                    0
                }
        }
    };
    match *op {
        Op::Input(_) | Op::Const(_) => width[i],
        Op::Neg(a) => 1 + operand(a, false),
        Op::Bin(_, a, b) => operand(a, false) + 3 + operand(b, true),
        Op::Call1(_, a) => CALL_WIDTH + operand(a, false),
        Op::Call2(_, a, b) => CALL_WIDTH + operand(a, false) + 2 + operand(b, false),
    }
}

/// The `f64` nearest to an exact rational (correctly rounded).
pub fn rational_to_f64(r: &Rational) -> f64 {
    r.to_f64().unwrap_or(f64::NAN)
}

/// One instruction of a [`Tape`]; its result goes to the register of its own index.
#[derive(Clone, Copy, Debug)]
enum Ins {
    Load(u32),
    Const(f64),
    Neg(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Call1(Fun, u32),
    Call2(Fun, u32, u32),
}

/// A flat instruction tape over `f64` registers: the fast evaluator of a [`Program`].
///
/// Instruction `i` writes register `i`, so a tape needs [`Tape::n_regs`] registers.
/// [`Tape::eval`] allocates nothing; keep one register buffer per tape and reuse it.
///
/// # Examples
/// ```
/// use baclns_codegen::codegen::lower::{lower, Output};
/// use baclns_codegen::expr::Pool;
///
/// let mut pool = Pool::new();
/// let x = pool.var("x");
/// let x2 = pool.powi(x, 2);
/// let one = pool.one();
/// let f = pool.add(&[x2, one]);
/// let program = lower(&pool, &[pool.lookup_symbol("x").unwrap()], &[Output::from(f)]).unwrap();
/// let tape = program.tape();
/// let mut regs = vec![0.0; tape.n_regs()];
/// let mut out = [0.0];
/// tape.eval(&[3.0], &mut regs, &mut out);
/// assert_eq!(out[0], 10.0);
/// ```
#[derive(Clone, Debug)]
pub struct Tape {
    code: Vec<Ins>,
    outputs: Vec<u32>,
    n_inputs: usize,
}

impl Tape {
    /// Compiles `program`.
    pub fn new(program: &Program) -> Tape {
        let r = |i: usize| u32::try_from(i).expect("program exceeds 2^32 nodes");
        let code = program
            .nodes()
            .iter()
            .map(|op| match *op {
                Op::Input(s) => Ins::Load(r(s)),
                Op::Const(c) => Ins::Const(c),
                Op::Neg(a) => Ins::Neg(r(a)),
                Op::Bin(BinOp::Add, a, b) => Ins::Add(r(a), r(b)),
                Op::Bin(BinOp::Sub, a, b) => Ins::Sub(r(a), r(b)),
                Op::Bin(BinOp::Mul, a, b) => Ins::Mul(r(a), r(b)),
                Op::Bin(BinOp::Div, a, b) => Ins::Div(r(a), r(b)),
                Op::Call1(f, a) => Ins::Call1(f, r(a)),
                Op::Call2(f, a, b) => Ins::Call2(f, r(a), r(b)),
            })
            .collect();
        let outputs = program.outputs().iter().map(|&o| r(o)).collect();
        Tape {
            code,
            outputs,
            n_inputs: program.inputs().len(),
        }
    }

    /// How many registers [`Tape::eval`] needs.
    pub fn n_regs(&self) -> usize {
        self.code.len()
    }

    /// How many inputs the tape reads.
    pub fn n_inputs(&self) -> usize {
        self.n_inputs
    }

    /// How many outputs the tape writes.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Evaluates the program: reads `inputs` (one value per input slot), uses `regs` as
    /// scratch and writes one value per output into `outputs`.
    ///
    /// # Panics
    /// When a slice is shorter than [`Tape::n_inputs`], [`Tape::n_regs`] or
    /// [`Tape::n_outputs`].
    #[inline]
    pub fn eval(&self, inputs: &[f64], regs: &mut [f64], outputs: &mut [f64]) {
        assert!(
            inputs.len() >= self.n_inputs,
            "tape needs {} inputs",
            self.n_inputs
        );
        assert!(
            regs.len() >= self.code.len(),
            "tape needs {} registers",
            self.code.len()
        );
        assert!(
            outputs.len() >= self.outputs.len(),
            "tape writes {} outputs",
            self.outputs.len()
        );
        let regs = &mut regs[..self.code.len()];
        for i in 0..self.code.len() {
            let v = match self.code[i] {
                Ins::Load(s) => inputs[s as usize],
                Ins::Const(c) => c,
                Ins::Neg(a) => -regs[a as usize],
                Ins::Add(a, b) => regs[a as usize] + regs[b as usize],
                Ins::Sub(a, b) => regs[a as usize] - regs[b as usize],
                Ins::Mul(a, b) => regs[a as usize] * regs[b as usize],
                Ins::Div(a, b) => regs[a as usize] / regs[b as usize],
                Ins::Call1(f, a) => f.apply1(regs[a as usize]),
                Ins::Call2(f, a, b) => f.apply2(regs[a as usize], regs[b as usize]),
            };
            regs[i] = v;
        }
        for (o, &r) in outputs.iter_mut().zip(&self.outputs) {
            *o = regs[r as usize];
        }
    }
}
