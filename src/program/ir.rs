//! The straight-line program: nodes, operation counts, outputs and their forms.

use std::fmt;

use super::{layout, Fun, Latency, Tape};
use crate::expr::{ExprId, SymId};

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

    pub(super) fn remap(&self, m: &[usize]) -> Op {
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

    pub(super) fn count(&mut self, op: &Op) {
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

/// How the form of one output was chosen (by the [latency model](super::Latency) of the
/// program with each alternative, then by operations): the operations each alternative
/// would add to the outputs before it.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub struct Choice {
    /// The form emitted.
    pub form: Form,
    /// Operations the factored form adds.
    pub factored_ops: usize,
    /// Operations the expanded form adds, when there was one.
    pub expanded_ops: Option<usize>,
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
    latency: Latency,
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

    /// The latency model's figures: the critical path and the estimated cycles.
    pub fn latency(&self) -> Latency {
        self.latency
    }

    /// The longest chain of dependent operations, in operations.
    pub fn critical_path(&self) -> usize {
        self.latency.critical_path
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

    /// Whether node `to` is node `from` or one of its operands, transitively.
    pub fn reaches(&self, from: usize, to: usize) -> bool {
        let mut seen = vec![false; self.ops.len()];
        let mut stack = vec![from];
        while let Some(i) = stack.pop() {
            if i == to {
                return true;
            }
            if !std::mem::replace(&mut seen[i], true) {
                stack.extend(self.ops[i].operands());
            }
        }
        false
    }

    /// The flat `f64` evaluator of this program.
    pub fn tape(&self) -> Tape {
        Tape::new(self)
    }

    /// A program of the nodes `ops` (in evaluation order, each reachable from `outputs`):
    /// a node used more than once becomes a temporary.
    pub(super) fn from_parts(
        inputs: Vec<SymId>,
        ops: Vec<Op>,
        outputs: Vec<usize>,
        choices: Vec<Choice>,
    ) -> Program {
        let mut uses = vec![0usize; ops.len()];
        for op in &ops {
            for o in op.operands() {
                uses[o] += 1;
            }
        }
        for &o in &outputs {
            uses[o] += 1;
        }
        let is_temp: Vec<bool> = ops
            .iter()
            .zip(&uses)
            .map(|(op, &u)| !op.is_leaf() && u > 1)
            .collect();
        let mut count = OpCount::default();
        for op in &ops {
            count.count(op);
        }
        let latency = Latency::of(&ops, None);
        let mut program = Program {
            inputs,
            ops,
            temp_of: Vec::new(),
            temps: Vec::new(),
            outputs,
            count,
            latency,
            choices,
        };
        program.set_temps(&is_temp);
        program
    }

    /// The program of one constant output and no inputs.
    pub fn constant(value: f64) -> Program {
        let choice = Choice {
            form: Form::Factored,
            factored_ops: 0,
            expanded_ops: None,
        };
        Program::from_parts(Vec::new(), vec![Op::Const(value)], vec![0], vec![choice])
    }

    /// The same program with extra temporaries, so that no statement is wider than
    /// `max_width` characters when printed (estimated; `input_widths` is the printed width
    /// of each input slot, a missing slot counting 8). The operations, and so the values
    /// and the op count, do not change: only what is named changes.
    pub fn split_wide(&self, max_width: usize, input_widths: &[usize]) -> Program {
        let mut is_temp: Vec<bool> = self.temp_of.iter().map(Option::is_some).collect();
        layout::split_wide(&self.ops, &mut is_temp, max_width, input_widths);
        let mut program = self.clone();
        program.set_temps(&is_temp);
        program
    }

    fn set_temps(&mut self, is_temp: &[bool]) {
        self.temp_of = vec![None; self.ops.len()];
        self.temps.clear();
        for (i, t) in is_temp.iter().enumerate() {
            if *t {
                self.temp_of[i] = Some(self.temps.len());
                self.temps.push(i);
            }
        }
    }
}
