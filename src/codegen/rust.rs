//! The Rust back end: one file holding `pub mod NAME`, for `include!` or as a module.

use serde::Serialize;

use super::{control_doc, dynamics_doc, float_digits, ident, Field, Float, Function, Job, Lang};
use super::{FilterContext, Model, Names, Options, Slot};
use crate::program::{BinOp, Fun, Func};

struct RustLang<'a> {
    names: &'a Names,
    float: Float,
    no_std: bool,
}

impl RustLang<'_> {
    fn ty(&self) -> &'static str {
        match self.float {
            Float::F64 => "f64",
            Float::F32 => "f32",
        }
    }
}

impl Lang for RustLang<'_> {
    fn leaf(&self, slot: Slot) -> String {
        match slot {
            Slot::Time => "t".into(),
            Slot::State(i) => self.names.states[i].clone(),
            Slot::Reference(j) => format!("yr[{j}]"),
            Slot::Input => "u".into(),
            Slot::Estimate(j) => format!("theta_hat[{j}]"),
            Slot::AdaptationGain(_) => format!("p.{}", self.names.field(slot)),
            Slot::Param(_) | Slot::Gain(_) => format!("p.{}", self.names.field(slot)),
        }
    }

    fn literal(&self, v: f64) -> String {
        let ty = self.ty();
        if v.is_nan() {
            format!("{ty}::NAN")
        } else if v == f64::INFINITY {
            format!("{ty}::INFINITY")
        } else if v == f64::NEG_INFINITY {
            format!("{ty}::NEG_INFINITY")
        } else {
            float_digits(v, self.float)
        }
    }

    fn call(&self, f: Fun, args: &[String]) -> String {
        let args = args.join(", ");
        if f == Fun::Func(Func::Sign) {
            return format!("sign({args})");
        }
        if self.no_std {
            let base = match f {
                Fun::Func(Func::Abs) => "fabs",
                Fun::Func(Func::Min) => "fmin",
                Fun::Func(Func::Max) => "fmax",
                _ => f.name(),
            };
            let suffix = if self.float == Float::F32 { "f" } else { "" };
            format!("libm::{base}{suffix}({args})")
        } else {
            let method = match f {
                Fun::Func(Func::Log) => "ln",
                Fun::Pow => "powf",
                _ => f.name(),
            };
            format!("{}::{method}({args})", self.ty())
        }
    }

    /// `f64::clamp` (in `core`, so also without `std`): the form clippy asks for, and
    /// `lo < hi` always holds, so it cannot panic.
    fn clamp(&self, expr: String, lo: f64, hi: f64) -> String {
        format!(
            "{}::clamp({expr}, {}, {})",
            self.ty(),
            self.literal(lo),
            self.literal(hi)
        )
    }

    fn op(&self, op: BinOp) -> &'static str {
        match op {
            BinOp::Add => " + ",
            BinOp::Sub => " - ",
            BinOp::Mul => " * ",
            BinOp::Div => " / ",
        }
    }

    fn load(&self, name: &str, i: usize) -> String {
        format!("let {name} = x[{i}];")
    }

    fn define(&self, name: &str, expr: &str) -> String {
        format!("let {name} = {expr};")
    }

    fn store(&self, i: usize, control: bool, expr: &str) -> String {
        if control {
            expr.to_string()
        } else {
            format!("dx[{i}] = {expr};")
        }
    }
}

#[derive(Serialize)]
struct Context {
    preamble: Vec<String>,
    module: String,
    doc: Vec<String>,
    n: usize,
    states: String,
    float: &'static str,
    fields: Vec<Field>,
    /// Whether `Params::NOMINAL` fits on one line (rustfmt's `struct_lit_width`).
    nominal_inline: String,
    sign: bool,
    control: Function,
    dynamics: Function,
    /// The reference filter, when the system has one.
    rf: Option<FilterContext>,
    /// The update law of an adaptive law.
    adapt: Option<Function>,
    /// The number of unknowns (0 unless adaptive).
    p: usize,
}

/// rustfmt puts a struct literal on one line when its fields take at most this many
/// characters (`struct_lit_width`).
const STRUCT_LIT_WIDTH: usize = 18;

pub(super) fn files(m: &Model, opts: &Options) -> Vec<Job> {
    let names = m.names();
    let lang = RustLang {
        names: &names,
        float: opts.float,
        no_std: opts.no_std,
    };
    let ty = lang.ty();
    let (cb, db) = m.bodies(&lang, &names.states);
    let arg = |used: bool, name: &str| {
        if used {
            name.to_string()
        } else {
            format!("_{name}")
        }
    };

    let mut args = Vec::new();
    if m.has_time() {
        args.push(format!("{}: {ty}", arg(cb.uses.t, "t")));
    }
    args.push(format!("{}: &[{ty}; N]", arg(cb.uses.x, "x")));
    if m.has_reference() {
        args.push(format!("{}: &[{ty}; N + 1]", arg(cb.uses.yr, "yr")));
    }
    if m.is_adaptive() {
        args.push(format!(
            "{}: &[{ty}; P]",
            arg(cb.uses.theta_hat, "theta_hat")
        ));
    }
    args.push(format!("{}: &Params", arg(cb.uses.p, "p")));
    let control = Function {
        doc: control_doc(m, "`x`", m.has_reference().then_some("`yr`")),
        signature: format!("pub fn control({}) -> {ty}", args.join(", ")),
        unused: Vec::new(),
        body: cb,
    };

    let mut args = Vec::new();
    if m.has_time() {
        args.push(format!("{}: {ty}", arg(db.uses.t, "t")));
    }
    args.push(format!("{}: &[{ty}; N]", arg(db.uses.x, "x")));
    args.push(format!("{}: {ty}", arg(db.uses.u, "u")));
    args.push(format!("{}: &Params", arg(db.uses.p, "p")));
    let dynamics = Function {
        doc: dynamics_doc(m, "`x`"),
        signature: format!("pub fn dynamics({}) -> [{ty}; N]", args.join(", ")),
        unused: Vec::new(),
        body: db,
    };

    let adapt = m.adapt_body(&lang, &names.states).map(|ab| {
        let mut args = Vec::new();
        if m.has_time() {
            args.push(format!("{}: {ty}", arg(ab.uses.t, "t")));
        }
        args.push(format!("{}: &[{ty}; N]", arg(ab.uses.x, "x")));
        if m.has_reference() {
            args.push(format!("{}: &[{ty}; N + 1]", arg(ab.uses.yr, "yr")));
        }
        args.push(format!(
            "{}: &[{ty}; P]",
            arg(ab.uses.theta_hat, "theta_hat")
        ));
        args.push(format!("{}: &Params", arg(ab.uses.p, "p")));
        Function {
            doc: super::adapt_doc(m, "`x`", m.has_reference().then_some("`yr`")),
            signature: format!("pub fn adapt({}) -> [{ty}; P]", args.join(", ")),
            unused: Vec::new(),
            body: ab,
        }
    });
    let fields = names.fields(m.input, |v| lang.literal(v));
    let inline: Vec<String> = fields
        .iter()
        .map(|f| format!("{}: {}", f.ident, f.value))
        .collect();
    let inline = inline.join(", ");
    let nominal_inline = if inline.len() <= STRUCT_LIT_WIDTH {
        inline
    } else {
        String::new()
    };

    let mut doc = vec![format!(
        "The {} controller of `{}` and its plant model.",
        m.header.method, m.header.name
    )];
    if let Some(d) = m.description() {
        doc.push(String::new());
        doc.push(d);
    }
    let module = ident::sanitize(&m.header.name);
    let ctx = Context {
        preamble: m.header(),
        doc,
        n: m.n(),
        states: m.state_list(),
        float: ty,
        fields,
        nominal_inline,
        sign: m.control.calls(Fun::Func(Func::Sign))
            || m.dynamics.calls(Fun::Func(Func::Sign))
            || m.adapt
                .as_ref()
                .is_some_and(|a| a.calls(Fun::Func(Func::Sign))),
        control,
        dynamics,
        rf: m.filter(&lang, "REFERENCE_BANDWIDTH"),
        adapt,
        p: m.p_count(),
        module: module.clone(),
    };
    let context = tera::Context::from_serialize(&ctx).expect("the Rust context serialises");
    vec![Job {
        template: "rust/NAME.rs.tera",
        path: format!("{}.rs", m.header.name),
        context,
    }]
}
