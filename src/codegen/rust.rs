//! The Rust back end: one file holding `pub mod NAME`, for `include!` or as a module.

use serde::Serialize;

use super::lang::{Body, Lang};
use super::{control_doc, dynamics_doc, ident, Field, Float, Function, Job};
use super::{FilterContext, Model, Names, Options};
use crate::program::{BinOp, Fun, Func};

struct RustLang<'a> {
    names: &'a Names,
    float: Float,
    no_std: bool,
}

impl RustLang<'_> {
    fn ty(&self) -> &'static str {
        self.float.spelled("f32", "f64")
    }
}

impl Lang for RustLang<'_> {
    fn names(&self) -> &Names {
        self.names
    }

    fn float(&self) -> Float {
        self.float
    }

    fn nan(&self) -> String {
        format!("{}::NAN", self.ty())
    }

    fn infinity(&self) -> String {
        format!("{}::INFINITY", self.ty())
    }

    fn neg_infinity(&self) -> String {
        format!("{}::NEG_INFINITY", self.ty())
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
            format!("libm::{base}{}({args})", self.float.math_suffix())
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

/// The argument `name`, or `_name` when the function does not read it.
fn arg(used: bool, name: &str) -> String {
    if used {
        name.to_string()
    } else {
        format!("_{name}")
    }
}

/// The arguments the control law and the update law share (`t`, `x`, `yr`, `theta_hat`,
/// `p`, each there only when the law has it), named as `body` reads them.
fn law_args(m: &Model, b: &Body, ty: &str) -> Vec<String> {
    let mut args = Vec::new();
    if m.has_time() {
        args.push(format!("{}: {ty}", arg(b.uses.t, "t")));
    }
    args.push(format!("{}: &[{ty}; N]", arg(b.uses.x, "x")));
    if m.has_reference() {
        args.push(format!("{}: &[{ty}; N + 1]", arg(b.uses.yr, "yr")));
    }
    if m.is_adaptive() {
        args.push(format!(
            "{}: &[{ty}; P]",
            arg(b.uses.theta_hat, "theta_hat")
        ));
    }
    args.push(format!("{}: &Params", arg(b.uses.p, "p")));
    args
}

/// The control law, the plant model and the update law of an adaptive law, as functions.
fn functions(m: &Model, lang: &RustLang) -> (Function, Function, Option<Function>) {
    let ty = lang.ty();
    let (cb, db) = m.bodies(lang, &lang.names.states);
    let function = |doc, signature, body| Function {
        doc,
        signature,
        unused: Vec::new(),
        body,
    };
    let control = function(
        control_doc(m, "`x`", m.has_reference().then_some("`yr`")),
        format!(
            "pub fn control({}) -> {ty}",
            law_args(m, &cb, ty).join(", ")
        ),
        cb,
    );

    let mut args = Vec::new();
    if m.has_time() {
        args.push(format!("{}: {ty}", arg(db.uses.t, "t")));
    }
    args.push(format!("{}: &[{ty}; N]", arg(db.uses.x, "x")));
    args.push(format!("{}: {ty}", arg(db.uses.u, "u")));
    args.push(format!("{}: &Params", arg(db.uses.p, "p")));
    let dynamics = function(
        dynamics_doc(m, "`x`"),
        format!("pub fn dynamics({}) -> [{ty}; N]", args.join(", ")),
        db,
    );

    let adapt = m.adapt_body(lang, &lang.names.states).map(|ab| {
        function(
            super::adapt_doc(m, "`x`", m.has_reference().then_some("`yr`")),
            format!(
                "pub fn adapt({}) -> [{ty}; P]",
                law_args(m, &ab, ty).join(", ")
            ),
            ab,
        )
    });
    (control, dynamics, adapt)
}

/// `Params::NOMINAL`'s fields on one line when rustfmt would put them there, else empty.
fn nominal_inline(fields: &[Field]) -> String {
    let inline: Vec<String> = fields
        .iter()
        .map(|f| format!("{}: {}", f.ident, f.value))
        .collect();
    let inline = inline.join(", ");
    if inline.len() <= STRUCT_LIT_WIDTH {
        inline
    } else {
        String::new()
    }
}

/// The module's doc comment: what it holds, and the system's description.
fn module_doc(m: &Model) -> Vec<String> {
    let mut doc = vec![format!(
        "The {} controller of `{}` and its plant model.",
        m.header.method, m.header.name
    )];
    if let Some(d) = m.description() {
        doc.push(String::new());
        doc.push(d);
    }
    doc
}

pub(super) fn files(m: &Model, opts: &Options) -> Vec<Job> {
    let names = m.names();
    let lang = RustLang {
        names: &names,
        float: opts.float,
        no_std: opts.no_std,
    };
    let (control, dynamics, adapt) = functions(m, &lang);
    let fields = names.fields(m.input, |v| lang.literal(v));
    let ctx = Context {
        preamble: m.header(),
        doc: module_doc(m),
        n: m.n(),
        states: m.state_list(),
        float: lang.ty(),
        nominal_inline: nominal_inline(&fields),
        fields,
        sign: m.calls_sign(),
        control,
        dynamics,
        rf: m.filter(&lang, "REFERENCE_BANDWIDTH"),
        adapt,
        p: m.p_count(),
        module: ident::sanitize(&m.header.name),
    };
    let context = tera::Context::from_serialize(&ctx).expect("the Rust context serialises");
    vec![Job {
        template: "rust/NAME.rs.tera",
        path: format!("{}.rs", m.header.name),
        context,
    }]
}
