//! How a language spells the programs: the [`Lang`] trait every printer implements, and
//! the statement printer ([`body`]) that walks a program through it.
//!
//! The provided methods of [`Lang`] hold what most languages spell alike (the inputs `t`,
//! `u`, `yr[j]`, a parameter as `p.NAME`, NaN and the infinities around the digits of
//! [`float_digits`]), so a printer states only where its language differs.

use serde::Serialize;

use super::{Float, Names};
use crate::program::{BinOp, Form, Fun, Func, Op, Program, Slot};

/// How a language spells expressions and statements.
pub(super) trait Lang {
    /// The user names spelled for the target.
    fn names(&self) -> &Names;
    /// A program input (an unpacked state, `p->m`, `t`, `yr[0]`, …).
    fn leaf(&self, slot: Slot) -> String {
        match slot {
            Slot::Time => "t".into(),
            Slot::State(i) => self.names().states[i].clone(),
            Slot::Reference(j) => self.element("yr", j),
            Slot::Input => "u".into(),
            Slot::Estimate(j) => self.element("theta_hat", j),
            Slot::Param(_) | Slot::Gain(_) | Slot::AdaptationGain(_) => self.field(slot),
        }
    }
    /// Element `j` of an argument array (`yr`, `theta_hat`), counted from 0.
    fn element(&self, array: &str, j: usize) -> String {
        format!("{array}[{j}]")
    }
    /// A parameter or gain slot, read from the argument `p`.
    fn field(&self, slot: Slot) -> String {
        format!("p.{}", self.names().field(slot))
    }
    /// The name of temporary `k`.
    fn temp(&self, k: usize) -> String {
        format!("_tmp{k}")
    }
    /// The floating-point type the code computes in.
    fn float(&self) -> Float {
        Float::F64
    }
    /// A constant.
    fn literal(&self, v: f64) -> String {
        if v.is_nan() {
            self.nan()
        } else if v == f64::INFINITY {
            self.infinity()
        } else if v == f64::NEG_INFINITY {
            self.neg_infinity()
        } else {
            self.finite(v)
        }
    }
    /// A finite constant.
    fn finite(&self, v: f64) -> String {
        float_digits(v, self.float())
    }
    /// Not a number.
    fn nan(&self) -> String;
    /// Positive infinity.
    fn infinity(&self) -> String;
    /// Negative infinity, parenthesised so that it can stand as an operand.
    fn neg_infinity(&self) -> String {
        format!("(-{})", self.infinity())
    }
    /// A call of `f` on printed arguments.
    fn call(&self, f: Fun, args: &[String]) -> String;
    /// A binary operator with its spacing.
    fn op(&self, op: BinOp) -> &'static str {
        match op {
            BinOp::Add => " + ",
            BinOp::Sub => " - ",
            BinOp::Mul => "*",
            BinOp::Div => "/",
        }
    }
    /// The statement unpacking state `i` into the local `name`.
    fn load(&self, name: &str, i: usize) -> String;
    /// The statement defining a temporary.
    fn define(&self, name: &str, expr: &str) -> String;
    /// The statement storing output `i` (`dx[i] = …`) or, for the control law, returning
    /// its only output.
    fn store(&self, i: usize, control: bool, expr: &str) -> String;
    /// The statement storing output `j` of the update law.
    fn store_adapt(&self, j: usize, expr: &str) -> String {
        format!("dtheta_hat[{j}] = {expr};")
    }
    /// `expr` clamped to the actuator range `[lo, hi]`: `min(max(expr, lo), hi)`.
    fn clamp(&self, expr: String, lo: f64, hi: f64) -> String {
        let max = self.call(Fun::Func(Func::Max), &[expr, self.literal(lo)]);
        self.call(Fun::Func(Func::Min), &[max, self.literal(hi)])
    }
}

impl Float {
    /// The type's name in a language that calls the two `single` and `double`.
    pub(super) fn spelled(self, single: &'static str, double: &'static str) -> &'static str {
        match self {
            Float::F32 => single,
            Float::F64 => double,
        }
    }

    /// The suffix of the C math library's functions for the type (`sinf`, `sin`), which
    /// Rust's `libm` shares.
    pub(super) fn math_suffix(self) -> &'static str {
        self.spelled("f", "")
    }
}

/// The shortest round-trip spelling of `v` with a decimal point or exponent (`1.0`,
/// `0.1`, `6.02e23`), as an `f64` or, for `f32`, rounded to single precision.
pub(super) fn float_digits(v: f64, float: Float) -> String {
    match float {
        Float::F64 => format!("{v:?}"),
        Float::F32 => format!("{:?}", v as f32),
    }
}

/// Prints `node` as an expression, inlining everything that is not a temporary (the node
/// itself is always printed as its operation).
fn print_op(p: &Program, node: usize, lang: &dyn Lang, slots: &[Slot]) -> String {
    let op = p.node(node);
    let operand = |o: usize, right: bool| -> String {
        match p.temp_of(o) {
            Some(k) => lang.temp(k),
            None => {
                let s = print_op(p, o, lang, slots);
                if crate::program::needs_parens(&op, &p.node(o), right) {
                    format!("({s})")
                } else {
                    s
                }
            }
        }
    };
    match op {
        Op::Input(s) => lang.leaf(slots[s]),
        Op::Const(c) => lang.literal(c),
        Op::Neg(a) => format!("-{}", operand(a, false)),
        Op::Bin(o, a, b) => format!("{}{}{}", operand(a, false), lang.op(o), operand(b, true)),
        Op::Call1(f, a) => lang.call(f, &[p_arg(p, a, lang, slots)]),
        Op::Call2(f, a, b) => lang.call(f, &[p_arg(p, a, lang, slots), p_arg(p, b, lang, slots)]),
    }
}

fn p_arg(p: &Program, o: usize, lang: &dyn Lang, slots: &[Slot]) -> String {
    match p.temp_of(o) {
        Some(k) => lang.temp(k),
        None => print_op(p, o, lang, slots),
    }
}

/// The printed body of one generated function: every string a template needs.
#[derive(Serialize, Clone, Debug)]
pub(super) struct Body {
    /// `Total ops: 23 (…)`
    ops: String,
    /// `Critical path: 9 ops`, the longest chain of dependent operations.
    path: String,
    /// How the form of each output was chosen, when an alternative existed.
    forms: Vec<String>,
    /// Statements unpacking the states the function uses.
    loads: Vec<String>,
    /// `Intermediate terms (N)` header text.
    temps_header: String,
    /// Statements defining the temporaries, in order.
    temps: Vec<String>,
    /// Statements storing or returning the outputs.
    outputs: Vec<String>,
    /// Whether the function reads `x`, `p`, `t`, `yr`, `u`.
    pub(super) uses: Uses,
}

/// The arguments a function reads, so a target can leave the others unnamed or mark
/// them unused.
#[derive(Serialize, Clone, Copy, Debug, Default)]
pub(super) struct Uses {
    pub(super) x: bool,
    pub(super) p: bool,
    pub(super) t: bool,
    pub(super) yr: bool,
    pub(super) u: bool,
    pub(super) theta_hat: bool,
}

/// Which function a [`body`] is: where its outputs go.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(super) enum Out {
    /// The control law: its one output is returned.
    Control,
    /// The plant model: output `i` is stored in `dx[i]`.
    Dynamics,
    /// The update law: output `j` is stored in `dtheta_hat[j]`.
    Adapt,
}

/// Prints a program's statements in `lang`.
pub(super) fn body(
    p: &Program,
    slots: &[Slot],
    lang: &dyn Lang,
    out: Out,
    state_names: &[String],
    output_names: &[String],
    clamp: Option<(f64, f64)>,
) -> Body {
    let mut uses = Uses::default();
    let mut loads = Vec::new();
    for (slot_index, slot) in slots.iter().enumerate() {
        if !p.uses_input(slot_index) {
            continue;
        }
        match slot {
            Slot::State(i) => {
                uses.x = true;
                loads.push(lang.load(&state_names[*i], *i));
            }
            Slot::Time => uses.t = true,
            Slot::Reference(_) => uses.yr = true,
            Slot::Input => uses.u = true,
            Slot::Param(_) | Slot::Gain(_) | Slot::AdaptationGain(_) => uses.p = true,
            Slot::Estimate(_) => uses.theta_hat = true,
        }
    }
    let temps = p
        .temps()
        .iter()
        .enumerate()
        .map(|(k, &node)| lang.define(&lang.temp(k), &print_op(p, node, lang, slots)))
        .collect();
    let outputs = p
        .outputs()
        .iter()
        .enumerate()
        .map(|(i, &node)| {
            let e = match p.temp_of(node) {
                Some(k) => lang.temp(k),
                None => print_op(p, node, lang, slots),
            };
            // The actuator range: min(max(u, lo), hi), after the law.
            let e = match clamp {
                Some((lo, hi)) => lang.clamp(e, lo, hi),
                None => e,
            };
            match out {
                Out::Control => lang.store(i, true, &e),
                Out::Dynamics => lang.store(i, false, &e),
                Out::Adapt => lang.store_adapt(i, &e),
            }
        })
        .collect();
    let forms = p
        .choices()
        .iter()
        .zip(output_names)
        .filter_map(|(c, name)| {
            let e = c.expanded_ops?;
            Some(match c.form {
                Form::Factored => format!(
                    "{name}: factored form ({} ops) over expanded ({e} ops)",
                    c.factored_ops
                ),
                Form::Expanded => format!(
                    "{name}: expanded form ({e} ops) over factored ({} ops)",
                    c.factored_ops
                ),
            })
        })
        .collect();
    Body {
        ops: format!("Total ops: {}", p.op_count()),
        path: format!("Critical path: {} ops", p.critical_path()),
        forms,
        loads,
        temps_header: format!("Intermediate terms ({})", p.temps().len()),
        temps,
        outputs,
        uses,
    }
}
