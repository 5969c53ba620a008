//! Evaluating a lowered program over many rows at once, for `Law.control` and
//! `Law.dynamics`.
//!
//! The program is the one the code generator prints and the simulation runs
//! (`program::Tape` evaluates it one row at a time). Here each instruction is run over a
//! block of rows before the next one, so the dispatch on the instruction is paid once per
//! block instead of once per row and the arithmetic becomes loops over contiguous
//! registers, which the compiler vectorises. The nodes that read only constants,
//! parameters and gains are the same in every row: they are computed once, when the
//! kernel is built, and the instructions read them as scalars. The operations and their
//! order are those of the tape, so every value is the tape's to the bit.

use baclns_codegen::internal::program::{clamp, BinOp, Fun, Func, Op, Program, Slot};

use crate::vmath::{self, Trig};

/// The most rows of one block. A block's registers take `registers × rows` values, so long
/// programs use shorter blocks (see [`Kernel::block`]).
const MAX_BLOCK: usize = 64;
/// The register file of one block stays under this many values (512 KiB), within the
/// caches of one core.
const BLOCK_VALUES: usize = 1 << 16;
/// Below this many rows the work is not split over threads.
const PARALLEL_ROWS: usize = 1 << 15;

/// Where one input slot of the program comes from.
#[derive(Clone, Copy, Debug)]
enum Source {
    /// A parameter or a gain, bound to its nominal value.
    Value(f64),
    Time,
    State(usize),
    Reference(usize),
    /// The estimate of the `j`-th unknown (adaptive laws).
    Estimate(usize),
    Input,
}

/// A per-row argument: one value for all rows, or one per row.
#[derive(Clone, Copy)]
pub enum Col<'a> {
    /// The same value in every row.
    Scalar(f64),
    /// One value per row.
    Rows(&'a [f64]),
}

impl Col<'_> {
    fn fill(&self, first: usize, dst: &mut [f64]) {
        match *self {
            Col::Scalar(v) => dst.fill(v),
            Col::Rows(v) => dst.copy_from_slice(&v[first..first + dst.len()]),
        }
    }
}

/// A vector argument (the reference components y_r, y_r', ..., the estimates): one
/// vector for all rows, or one row per row.
#[derive(Clone, Copy)]
pub struct Refs<'a> {
    /// The values, row-major when `per_row`.
    pub values: &'a [f64],
    /// The number of components.
    pub width: usize,
    /// Whether `values` has one row per state row.
    pub per_row: bool,
}

/// The per-row arguments besides the states.
#[derive(Clone, Copy)]
pub struct RowArgs<'a> {
    /// The time.
    pub t: Col<'a>,
    /// The input (plant model only).
    pub u: Col<'a>,
    /// The reference (external reference only).
    pub yr: Option<Refs<'a>>,
    /// The estimates (adaptive laws only).
    pub theta_hat: Option<Refs<'a>>,
}

impl Refs<'_> {
    /// Component `j` of the rows `start..start + dst.len()`.
    fn fill(&self, j: usize, start: usize, dst: &mut [f64]) {
        if self.per_row {
            let w = self.width;
            let rows = &self.values[start * w..(start + dst.len()) * w];
            for (d, row) in dst.iter_mut().zip(rows.chunks_exact(w)) {
                *d = row[j];
            }
        } else {
            dst.fill(self.values[j]);
        }
    }
}

/// The values a kernel binds its constant slots to.
pub struct Constants<'a> {
    /// The parameters, in file order.
    pub parameters: &'a [f64],
    /// The gains k1..kn.
    pub gains: &'a [f64],
    /// The adaptation gains (adaptive laws).
    pub adaptation_gains: &'a [f64],
}

/// An operand: a register (one value per row) or a value shared by every row.
#[derive(Clone, Copy, Debug)]
enum Arg {
    Reg(usize),
    Val(f64),
}

/// One instruction over a block of rows; it writes the next register.
#[derive(Clone, Copy, Debug)]
enum Ins {
    Load(Source),
    Neg(usize),
    Bin(BinOp, Arg, Arg),
    Call1(Fun, usize),
    Call2(Fun, Arg, Arg),
}

/// One lowered program with its input slots bound, evaluated over rows of states.
pub struct Kernel {
    /// The instructions of the nodes that vary from row to row; instruction `i` writes
    /// register `i`, and reads only registers below `i`.
    code: Vec<Ins>,
    outputs: Vec<Arg>,
    /// The number of states (the width of a row of `x`).
    n: usize,
    /// The actuator range the first output is clamped to (the control law).
    limits: Option<(f64, f64)>,
}

impl Kernel {
    /// `program`, whose input slots are `slots`, with the parameters, gains and
    /// adaptation gains bound to `constants`; `limits` clamps the first output.
    pub fn new(
        program: &Program,
        slots: &[Slot],
        n: usize,
        constants: &Constants<'_>,
        limits: Option<(f64, f64)>,
    ) -> Kernel {
        let source = |slot: usize| match slots[slot] {
            Slot::Time => Source::Time,
            Slot::State(s) => Source::State(s),
            Slot::Reference(j) => Source::Reference(j),
            Slot::Estimate(j) => Source::Estimate(j),
            Slot::Input => Source::Input,
            Slot::Param(p) => Source::Value(constants.parameters[p]),
            Slot::Gain(g) => Source::Value(constants.gains[g]),
            Slot::AdaptationGain(g) => Source::Value(constants.adaptation_gains[g]),
        };
        // What each node is: a value shared by the rows, or a register.
        let mut args: Vec<Arg> = Vec::with_capacity(program.nodes().len());
        let mut code = Vec::new();
        for op in program.nodes() {
            let arg = |a: usize| args[a];
            // The node's value when all its operands are shared values (the tape's
            // operation, once), or its instruction.
            let shared = match *op {
                Op::Input(slot) => match source(slot) {
                    Source::Value(v) => Ok(v),
                    s => Err(Ins::Load(s)),
                },
                Op::Const(c) => Ok(c),
                Op::Neg(a) => match arg(a) {
                    Arg::Val(a) => Ok(-a),
                    Arg::Reg(r) => Err(Ins::Neg(r)),
                },
                Op::Bin(o, a, b) => match (arg(a), arg(b)) {
                    (Arg::Val(a), Arg::Val(b)) => Ok(bin(o, a, b)),
                    (a, b) => Err(Ins::Bin(o, a, b)),
                },
                Op::Call1(f, a) => match arg(a) {
                    Arg::Val(a) => Ok(f.apply(a, 0.0)),
                    Arg::Reg(r) => Err(Ins::Call1(f, r)),
                },
                Op::Call2(f, a, b) => match (arg(a), arg(b)) {
                    (Arg::Val(a), Arg::Val(b)) => Ok(f.apply(a, b)),
                    (a, b) => Err(Ins::Call2(f, a, b)),
                },
            };
            args.push(match shared {
                Ok(v) => Arg::Val(v),
                Err(ins) => {
                    code.push(ins);
                    Arg::Reg(code.len() - 1)
                }
            });
        }
        Kernel {
            code,
            outputs: program.outputs().iter().map(|&o| args[o]).collect(),
            n,
            limits,
        }
    }

    /// The number of outputs per row.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// The rows of one block for this program.
    fn block(&self) -> usize {
        (BLOCK_VALUES / self.code.len().max(1)).clamp(1, MAX_BLOCK)
    }

    /// Evaluates the rows of `x` (`m × n`, row-major) into `out` (`m × outputs`,
    /// row-major), over several threads for large `m`.
    pub fn eval_rows(&self, x: &[f64], args: &RowArgs<'_>, out: &mut [f64]) {
        let n_out = self.n_outputs();
        if n_out == 0 {
            return;
        }
        let m = out.len() / n_out;
        debug_assert_eq!(x.len(), m * self.n);
        let threads = if m >= PARALLEL_ROWS {
            std::thread::available_parallelism()
                .map_or(1, |p| p.get())
                .min(8)
        } else {
            1
        };
        if threads == 1 {
            self.eval_range(0, x, args, out);
            return;
        }
        // Chunks of whole blocks, one per thread.
        let block = self.block();
        let rows_per = m.div_ceil(threads).div_ceil(block) * block;
        std::thread::scope(|scope| {
            for (c, chunk) in out.chunks_mut(rows_per * n_out).enumerate() {
                scope.spawn(move || self.eval_range(c * rows_per, x, args, chunk));
            }
        });
    }

    /// Evaluates the rows `first..first + out.len() / outputs` into `out`.
    fn eval_range(&self, first: usize, x: &[f64], args: &RowArgs<'_>, out: &mut [f64]) {
        let n_out = self.n_outputs();
        let block = self.block();
        let mut regs = vec![0.0; self.code.len() * block];
        for (b, chunk) in out.chunks_mut(block * n_out).enumerate() {
            let start = first + b * block;
            let rows = chunk.len() / n_out;
            self.eval_block(start, rows, block, x, args, &mut regs);
            for (o, &arg) in self.outputs.iter().enumerate() {
                match arg {
                    Arg::Reg(reg) => {
                        let values = &regs[reg * block..reg * block + rows];
                        for (r, &v) in values.iter().enumerate() {
                            chunk[r * n_out + o] = v;
                        }
                    }
                    Arg::Val(v) => (0..rows).for_each(|r| chunk[r * n_out + o] = v),
                }
            }
            if self.limits.is_some() {
                for r in 0..rows {
                    chunk[r * n_out] = clamp(self.limits, chunk[r * n_out]);
                }
            }
        }
    }

    /// Runs every instruction over the `rows` rows from `start`; register `i` of row `r`
    /// is `regs[i * stride + r]`.
    fn eval_block(
        &self,
        start: usize,
        rows: usize,
        stride: usize,
        x: &[f64],
        args: &RowArgs<'_>,
        regs: &mut [f64],
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2, just checked.
            return unsafe { self.eval_block_avx2(start, rows, stride, x, args, regs) };
        }
        self.eval_block_any(start, rows, stride, x, args, regs)
    }

    /// [`Kernel::eval_block`] with the loops over the rows four values wide. Only AVX2,
    /// not FMA: the compiler never fuses a multiplication and an addition on its own, so
    /// the values are those of [`Kernel::eval_block_any`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn eval_block_avx2(
        &self,
        start: usize,
        rows: usize,
        stride: usize,
        x: &[f64],
        args: &RowArgs<'_>,
        regs: &mut [f64],
    ) {
        self.eval_block_any(start, rows, stride, x, args, regs)
    }

    #[inline(always)]
    fn eval_block_any(
        &self,
        start: usize,
        rows: usize,
        stride: usize,
        x: &[f64],
        args: &RowArgs<'_>,
        regs: &mut [f64],
    ) {
        let n = self.n;
        for (i, ins) in self.code.iter().enumerate() {
            // Operands are earlier registers, so they are in `done`.
            let (done, rest) = regs.split_at_mut(i * stride);
            let dst = &mut rest[..rows];
            let reg = |a: usize| &done[a * stride..a * stride + rows];
            match *ins {
                Ins::Load(source) => match source {
                    Source::Value(v) => dst.fill(v),
                    Source::Time => args.t.fill(start, dst),
                    Source::Input => args.u.fill(start, dst),
                    Source::State(s) => {
                        let rows_x = &x[start * n..(start + rows) * n];
                        for (d, row) in dst.iter_mut().zip(rows_x.chunks_exact(n)) {
                            *d = row[s];
                        }
                    }
                    // The caller checks that the arguments the program reads are given.
                    Source::Reference(j) => match &args.yr {
                        Some(yr) => yr.fill(j, start, dst),
                        None => dst.fill(f64::NAN),
                    },
                    Source::Estimate(j) => match &args.theta_hat {
                        Some(theta_hat) => theta_hat.fill(j, start, dst),
                        None => dst.fill(f64::NAN),
                    },
                },
                Ins::Neg(a) => {
                    for (d, &a) in dst.iter_mut().zip(reg(a)) {
                        *d = -a;
                    }
                }
                Ins::Bin(o, a, b) => match (a, b) {
                    (Arg::Reg(a), Arg::Reg(b)) => {
                        let pairs = dst.iter_mut().zip(reg(a).iter().zip(reg(b)));
                        match o {
                            BinOp::Add => pairs.for_each(|(d, (&a, &b))| *d = a + b),
                            BinOp::Sub => pairs.for_each(|(d, (&a, &b))| *d = a - b),
                            BinOp::Mul => pairs.for_each(|(d, (&a, &b))| *d = a * b),
                            BinOp::Div => pairs.for_each(|(d, (&a, &b))| *d = a / b),
                        }
                    }
                    (Arg::Reg(a), Arg::Val(b)) => {
                        let each = dst.iter_mut().zip(reg(a));
                        match o {
                            BinOp::Add => each.for_each(|(d, &a)| *d = a + b),
                            BinOp::Sub => each.for_each(|(d, &a)| *d = a - b),
                            BinOp::Mul => each.for_each(|(d, &a)| *d = a * b),
                            BinOp::Div => each.for_each(|(d, &a)| *d = a / b),
                        }
                    }
                    (Arg::Val(a), Arg::Reg(b)) => {
                        let each = dst.iter_mut().zip(reg(b));
                        match o {
                            BinOp::Add => each.for_each(|(d, &b)| *d = a + b),
                            BinOp::Sub => each.for_each(|(d, &b)| *d = a - b),
                            BinOp::Mul => each.for_each(|(d, &b)| *d = a * b),
                            BinOp::Div => each.for_each(|(d, &b)| *d = a / b),
                        }
                    }
                    // Folded when the kernel was built.
                    (Arg::Val(a), Arg::Val(b)) => dst.fill(bin(o, a, b)),
                },
                Ins::Call1(Fun::Func(Func::Sin), a) => vmath::apply(Trig::Sin, reg(a), dst),
                Ins::Call1(Fun::Func(Func::Cos), a) => vmath::apply(Trig::Cos, reg(a), dst),
                Ins::Call1(f, a) => {
                    for (d, &a) in dst.iter_mut().zip(reg(a)) {
                        *d = f.apply(a, 0.0);
                    }
                }
                Ins::Call2(f, a, b) => {
                    let value = |arg: Arg, r: usize| match arg {
                        Arg::Reg(i) => done[i * stride + r],
                        Arg::Val(v) => v,
                    };
                    for (r, d) in dst.iter_mut().enumerate() {
                        *d = f.apply(value(a, r), value(b, r));
                    }
                }
            }
        }
    }
}

/// `a op b`, as the tape computes it.
fn bin(o: BinOp, a: f64, b: f64) -> f64 {
    match o {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
    }
}
