//! The fast `f64` evaluator of a [`Program`].

use super::{BinOp, Fun, Op, Program};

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
/// use baclns_codegen::internal::program::{lower, Output};
/// use baclns_codegen::internal::expr::Pool;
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
                Ins::Call1(f, a) => f.apply(regs[a as usize], 0.0),
                Ins::Call2(f, a, b) => f.apply(regs[a as usize], regs[b as usize]),
            };
            regs[i] = v;
        }
        for (o, &r) in outputs.iter_mut().zip(&self.outputs) {
            *o = regs[r as usize];
        }
    }
}
