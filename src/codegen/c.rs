//! The C99 back end (`NAME.h` + `NAME.c`, or one header of `static inline` functions),
//! whose printer the ROS 2 back end reuses for its C++ header.

use serde::Serialize;

use super::lang::{float_digits, Body, Lang};
use super::{control_doc, dynamics_doc, Field, FilterContext, Float, Function, Job, Model};
use super::{Names, Options, Slot};
use crate::program::{Fun, Func};

/// C or C++ spelling of the law's expressions.
pub(super) struct CLang<'a> {
    pub(super) names: &'a Names,
    pub(super) float: Float,
    /// C++ (`std::sin`, `p.m`) instead of C (`sin`, `p->m`).
    pub(super) cpp: bool,
    /// The sign helper's name.
    pub(super) sign: String,
}

impl CLang<'_> {
    pub(super) fn ty(&self) -> &'static str {
        self.float.spelled("float", "double")
    }
}

impl Lang for CLang<'_> {
    fn names(&self) -> &Names {
        self.names
    }

    fn field(&self, slot: Slot) -> String {
        let deref = if self.cpp { "." } else { "->" };
        format!("p{deref}{}", self.names.field(slot))
    }

    fn finite(&self, v: f64) -> String {
        // Without the suffix a constant is a double, and its arithmetic too.
        let suffix = self.float.spelled("f", "");
        format!("{}{suffix}", float_digits(v, self.float))
    }

    fn nan(&self) -> String {
        if self.cpp {
            format!("std::numeric_limits<{}>::quiet_NaN()", self.ty())
        } else {
            self.float.spelled("NAN", "((double)NAN)").into()
        }
    }

    fn infinity(&self) -> String {
        if self.cpp {
            format!("std::numeric_limits<{}>::infinity()", self.ty())
        } else {
            self.float.spelled("HUGE_VALF", "HUGE_VAL").into()
        }
    }

    fn call(&self, f: Fun, args: &[String]) -> String {
        let base = match f {
            Fun::Func(Func::Sign) => return format!("{}({})", self.sign, args.join(", ")),
            Fun::Func(Func::Abs) => "fabs",
            Fun::Func(Func::Min) => "fmin",
            Fun::Func(Func::Max) => "fmax",
            _ => f.name(),
        };
        let suffix = if self.cpp {
            ""
        } else {
            self.float.math_suffix()
        };
        let ns = if self.cpp { "std::" } else { "" };
        format!("{ns}{base}{suffix}({})", args.join(", "))
    }

    fn load(&self, name: &str, i: usize) -> String {
        format!("const {} {name} = x[{i}];", self.ty())
    }

    fn define(&self, name: &str, expr: &str) -> String {
        format!("const {} {name} = {expr};", self.ty())
    }

    fn store(&self, i: usize, control: bool, expr: &str) -> String {
        if control {
            format!("return {expr};")
        } else {
            format!("dx[{i}] = {expr};")
        }
    }
}

/// The C context of both functions.
#[derive(Serialize)]
struct Context {
    preamble: Vec<String>,
    name: String,
    upper: String,
    header: String,
    guard: String,
    n: usize,
    states: String,
    float: &'static str,
    fields: Vec<Field>,
    sign: Option<String>,
    zero: String,
    one: String,
    control: Function,
    dynamics: Function,
    /// The reference filter, when the system has one.
    rf: Option<FilterContext>,
    /// The update law of an adaptive law.
    adapt: Option<Function>,
    /// The number of unknowns (0 unless adaptive).
    p: usize,
    /// The estimates' names, for the comment of `NAME_P`.
    estimates: String,
}

/// Prints both functions in C or C++, and the update law of an adaptive law; `prefix` names
/// them (`pendulum_` in C), and the estimate count is the macro `n_macro` with `P` for `N`.
pub(super) fn functions(
    m: &Model,
    lang: &CLang,
    n_macro: &str,
    params_ty: &str,
    prefix: &str,
) -> (Function, Function, Option<Function>) {
    let ty = lang.ty();
    let (cb, db) = m.bodies(lang, &lang.names.states);
    let pref = if lang.cpp {
        format!("const {params_ty} &p")
    } else {
        format!("const {params_ty} *p")
    };

    let mut args = Vec::new();
    if m.has_time() {
        args.push(format!("{ty} t"));
    }
    args.push(format!("const {ty} x[{n_macro}]"));
    if m.has_reference() {
        args.push(format!("const {ty} yr[{n_macro} + 1]"));
    }
    let p_macro = n_macro.strip_suffix('N').map(|s| format!("{s}P"));
    if let (true, Some(p_macro)) = (m.is_adaptive(), &p_macro) {
        args.push(format!("const {ty} theta_hat[{p_macro}]"));
    }
    let adapt_args = args.clone();
    args.push(pref.clone());
    let control = Function {
        doc: control_doc(m, "x", m.has_reference().then_some("yr")),
        signature: format!("{ty} {prefix}control({})", args.join(", ")),
        unused: unused(m, lang.cpp, &cb, true),
        body: cb,
    };

    let mut args = Vec::new();
    if m.has_time() {
        args.push(format!("{ty} t"));
    }
    args.push(format!("const {ty} x[{n_macro}]"));
    args.push(format!("{ty} u"));
    args.push(pref.clone());
    args.push(format!("{ty} dx[{n_macro}]"));
    let mut doc = dynamics_doc(m, "x");
    doc.push("dx: receives the state derivative".into());
    let dynamics = Function {
        doc,
        signature: format!("void {prefix}dynamics({})", args.join(", ")),
        unused: unused(m, lang.cpp, &db, false),
        body: db,
    };
    let adapt = match (m.adapt_body(lang, &lang.names.states), p_macro) {
        (Some(ab), Some(p_macro)) => {
            let mut args = adapt_args;
            args.push(pref);
            args.push(format!("{ty} dtheta_hat[{p_macro}]"));
            let mut doc = super::adapt_doc(m, "x", m.has_reference().then_some("yr"));
            doc.push("dtheta_hat: receives the time derivative of the estimates".into());
            Some(Function {
                doc,
                signature: format!("void {prefix}adapt({})", args.join(", ")),
                unused: unused(m, lang.cpp, &ab, true),
                body: ab,
            })
        }
        _ => None,
    };
    (control, dynamics, adapt)
}

/// `(void)arg;` for every argument of the signature the body does not read.
fn unused(m: &Model, cpp: bool, b: &Body, control: bool) -> Vec<String> {
    let mut v = Vec::new();
    let mut mark = |used: bool, name: &str| {
        if !used {
            v.push(if cpp {
                format!("static_cast<void>({name});")
            } else {
                format!("(void){name};")
            });
        }
    };
    let u = b.uses;
    mark(u.t || !m.has_time(), "t");
    mark(u.x, "x");
    if control {
        mark(u.yr || !m.has_reference(), "yr");
        mark(u.theta_hat || !m.is_adaptive(), "theta_hat");
    } else {
        mark(u.u, "u");
    }
    mark(u.p, "p");
    v
}

pub(super) fn files(m: &Model, opts: &Options) -> Vec<Job> {
    let names = m.names();
    let name = m.header.name.clone();
    let upper = name.to_uppercase();
    let lang = CLang {
        names: &names,
        float: opts.float,
        cpp: false,
        sign: format!("{name}_sign"),
    };
    let n_macro = format!("{upper}_N");
    let params_ty = format!("{name}_params_t");
    let (control, dynamics, adapt) = functions(m, &lang, &n_macro, &params_ty, &format!("{name}_"));
    let sign = m.calls_sign().then(|| lang.sign.clone());
    let ctx = Context {
        preamble: m.header(),
        header: format!("{name}.h"),
        guard: format!("{upper}_H"),
        n: m.n(),
        states: m.state_list(),
        float: lang.ty(),
        fields: names.fields(m.input, |v| lang.literal(v)),
        sign,
        zero: lang.literal(0.0),
        one: lang.literal(1.0),
        control,
        dynamics,
        rf: m.filter(&lang, &format!("{upper}_REFERENCE_BANDWIDTH")),
        adapt,
        p: m.p_count(),
        estimates: m
            .input
            .adaptation
            .as_ref()
            .map(|a| a.estimates.join(", "))
            .unwrap_or_default(),
        name: name.clone(),
        upper,
    };
    let context = tera::Context::from_serialize(&ctx).expect("the C context serialises");
    if opts.single_file {
        vec![Job {
            template: "c/NAME_inline.h.tera",
            path: format!("{name}.h"),
            context,
        }]
    } else {
        vec![
            Job {
                template: "c/NAME.c.tera",
                path: format!("{name}.c"),
                context: context.clone(),
            },
            Job {
                template: "c/NAME.h.tera",
                path: format!("{name}.h"),
                context,
            },
        ]
    }
}
