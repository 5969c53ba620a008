//! The latency model: how long a straight-line program takes on an out-of-order core,
//! estimated from its operations and its critical path. It orders the operands of long
//! sums and products ([`lower`](super::lower())) and chooses between the forms and
//! constructions of a law ([`lower_control`](super::lower_control)).
//!
//! Each operation has a **latency** (cycles from its operands to its result) and an
//! **issue cost** (cycles of the core's floating-point ports it occupies), roughly those of
//! a current x86-64 or AArch64 core with two floating-point pipes and glibc's libm:
//!
//! | operation | latency | issue cost |
//! |---|---:|---:|
//! | `+ - *` | 4 | 1/2 |
//! | negation | 1 | 1/2 |
//! | `/` | 14 | 4 |
//! | `abs`, `sign`, `min`, `max` | 2 | 1/2 |
//! | `sqrt` | 18 | 6 |
//! | other calls (`sin`, `exp`, `atan2`, …) | 40 | 20 |
//! | `pow` | 80 | 40 |
//!
//! A program then takes about `max(W, D)` cycles: `W`, the sum of the issue costs, is the
//! time when the core is kept busy (enough independent work), `D`, the largest sum of
//! latencies along a chain of dependent operations, is the time when it is not. Loads of
//! inputs and constants cost nothing. The numbers matter only relative to each other: the
//! model ranks alternatives, it does not predict nanoseconds.

use super::{BinOp, Fun, Op};
use crate::expr::Func;

/// Latency of `op` in cycles (0 for inputs and constants).
pub(super) fn latency(op: &Op) -> u64 {
    match op {
        Op::Input(_) | Op::Const(_) => 0,
        Op::Neg(_) => 1,
        Op::Bin(BinOp::Add | BinOp::Sub | BinOp::Mul, ..) => 4,
        Op::Bin(BinOp::Div, ..) => 14,
        Op::Call1(f, _) | Op::Call2(f, ..) => call_cost(*f).0,
    }
}

/// Issue cost of `op` in half-cycles (0 for inputs and constants).
fn issue(op: &Op) -> u64 {
    match op {
        Op::Input(_) | Op::Const(_) => 0,
        Op::Neg(_) | Op::Bin(BinOp::Add | BinOp::Sub | BinOp::Mul, ..) => 1,
        Op::Bin(BinOp::Div, ..) => 8,
        Op::Call1(f, _) | Op::Call2(f, ..) => call_cost(*f).1,
    }
}

/// (latency in cycles, issue cost in half-cycles) of a call.
fn call_cost(f: Fun) -> (u64, u64) {
    match f {
        Fun::Func(Func::Abs | Func::Sign | Func::Min | Func::Max) => (2, 1),
        Fun::Sqrt => (18, 12),
        Fun::Pow => (80, 80),
        Fun::Func(_) => (40, 40),
    }
}

/// The model's figures of a program (or of the part of it that some outputs need).
#[derive(Clone, Copy, PartialEq, Eq, Default, Debug)]
pub struct Latency {
    /// The longest chain of dependent operations, in operations (each counts 1).
    pub critical_path: usize,
    /// The longest chain of dependent operations, in cycles (`D`).
    pub path_cycles: u64,
    /// The issue costs of every operation together, in cycles (`W`, rounded up).
    pub work_cycles: u64,
}

impl Latency {
    /// The estimated time, `max(W, D)` cycles.
    pub fn cycles(&self) -> u64 {
        self.work_cycles.max(self.path_cycles)
    }

    /// The figures of the nodes `ops` (operands before their users) marked in `keep`
    /// (every node when `keep` is `None`); `keep` must be closed under operands.
    pub(super) fn of(ops: &[Op], keep: Option<&[bool]>) -> Latency {
        let mut depth = vec![0usize; ops.len()];
        let mut cycles = vec![0u64; ops.len()];
        let mut out = Latency::default();
        let mut half_cycles = 0u64;
        for (i, op) in ops.iter().enumerate() {
            if keep.is_some_and(|k| !k[i]) {
                continue;
            }
            if op.is_leaf() {
                continue;
            }
            let (d, c) = op
                .operands()
                .fold((0, 0), |(d, c), o| (d.max(depth[o]), c.max(cycles[o])));
            depth[i] = d + 1;
            cycles[i] = c + latency(op);
            half_cycles += issue(op);
            out.critical_path = out.critical_path.max(depth[i]);
            out.path_cycles = out.path_cycles.max(cycles[i]);
        }
        out.work_cycles = half_cycles.div_ceil(2);
        out
    }
}
