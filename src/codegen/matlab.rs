//! The MATLAB / GNU Octave back end: `NAME_control.m`, `NAME_dynamics.m`, `NAME_params.m`.

use serde::Serialize;

use super::lang::Lang;
use super::{control_doc, dynamics_doc, ident, Field, Function, Job, Model};
use super::{FilterContext, Names, Options};
use crate::program::{BinOp, Fun};

struct MatLang<'a> {
    names: &'a Names,
}

impl Lang for MatLang<'_> {
    fn names(&self) -> &Names {
        self.names
    }

    /// `yr(1)`: MATLAB indexes from 1, with parentheses.
    fn element(&self, array: &str, j: usize) -> String {
        format!("{array}({})", j + 1)
    }

    fn temp(&self, k: usize) -> String {
        format!("tmp{k}")
    }

    fn nan(&self) -> String {
        "NaN".into()
    }

    fn infinity(&self) -> String {
        "Inf".into()
    }

    fn call(&self, f: Fun, args: &[String]) -> String {
        let name = match f {
            Fun::Pow => "power",
            _ => f.name(),
        };
        format!("{name}({})", args.join(", "))
    }

    fn op(&self, op: BinOp) -> &'static str {
        match op {
            BinOp::Add => " + ",
            BinOp::Sub => " - ",
            BinOp::Mul => "*",
            BinOp::Div => "/",
        }
    }

    fn load(&self, name: &str, i: usize) -> String {
        format!("{name} = x({});", i + 1)
    }

    fn define(&self, name: &str, expr: &str) -> String {
        format!("{name} = {expr};")
    }

    fn store(&self, i: usize, control: bool, expr: &str) -> String {
        if control {
            format!("u = {expr};")
        } else {
            format!("dx({}) = {expr};", i + 1)
        }
    }

    fn store_adapt(&self, j: usize, expr: &str) -> String {
        format!("dtheta_hat({}) = {expr};", j + 1)
    }
}

#[derive(Serialize)]
struct MFunction {
    name: String,
    upper: String,
    outputs: String,
    args: String,
    usage: String,
    nargs: usize,
    f: Function,
}

#[derive(Serialize)]
struct Context {
    preamble: Vec<String>,
    name: String,
    upper: String,
    n: usize,
    states: String,
    fields: Vec<Field>,
    control: MFunction,
    dynamics: MFunction,
    /// The reference filter, when the system has one.
    rf: Option<FilterContext>,
    /// The number of unknowns (0 unless adaptive).
    p: usize,
    /// The update law of an adaptive law (`NAME_adapt.m`).
    adapt: Option<MFunction>,
}

pub(super) fn files(m: &Model, _opts: &Options) -> Vec<Job> {
    let names = m.names();
    let lang = MatLang { names: &names };
    let (cb, db) = m.bodies(&lang, &names.states);
    let i = m.input;
    let name = ident::sanitize(&m.header.name);
    let upper = name.to_uppercase();

    let mut cargs = Vec::new();
    if m.has_time() {
        cargs.push("t");
    }
    cargs.push("x");
    if m.has_reference() {
        cargs.push("yr");
    }
    if m.is_adaptive() {
        cargs.push("theta_hat");
    }
    cargs.push("p");
    let mut dargs = Vec::new();
    if m.has_time() {
        dargs.push("t");
    }
    dargs.extend(["x", "u", "p"]);
    let mfun = |suffix: &str, out: &str, args: &[&str], doc: Vec<String>, b| {
        let fname = format!("{name}_{suffix}");
        let usage = format!(
            "{} = {}({})",
            out.to_uppercase(),
            fname.to_uppercase(),
            args.join(", ").to_uppercase()
        );
        MFunction {
            upper: fname.to_uppercase(),
            name: fname,
            outputs: out.to_string(),
            args: args.join(", "),
            usage,
            nargs: args.len(),
            f: Function {
                doc,
                signature: String::new(),
                unused: Vec::new(),
                body: b,
            },
        }
    };
    let mut cdoc = control_doc(m, "x", m.has_reference().then_some("yr"));
    cdoc.push(format!("p: parameters and gains (default {name}_params())"));
    let mut ddoc = dynamics_doc(m, "x");
    ddoc.push(format!("p: parameters (default {name}_params())"));
    let control = mfun("control", "u", &cargs, cdoc, cb);
    let dynamics = mfun("dynamics", "dx", &dargs, ddoc, db);
    let adapt = m.adapt_body(&lang, &names.states).map(|ab| {
        let mut doc = super::adapt_doc(m, "x", m.has_reference().then_some("yr"));
        doc.push(format!("p: parameters and gains (default {name}_params())"));
        mfun("adapt", "dtheta_hat", &cargs, doc, ab)
    });

    let ctx = Context {
        preamble: m.header(),
        n: m.n(),
        states: m.state_list(),
        fields: names.fields(i, |v| lang.literal(v)),
        control,
        dynamics,
        rf: m.filter(&lang, "omega"),
        p: m.p_count(),
        adapt,
        name: name.clone(),
        upper,
    };
    let filter = ctx.rf.is_some();
    let adaptive = ctx.adapt.is_some();
    let context = tera::Context::from_serialize(&ctx).expect("the MATLAB context serialises");
    let mut jobs = vec![
        Job {
            template: "matlab/NAME_control.m.tera",
            path: format!("{name}_control.m"),
            context: context.clone(),
        },
        Job {
            template: "matlab/NAME_dynamics.m.tera",
            path: format!("{name}_dynamics.m"),
            context: context.clone(),
        },
        Job {
            template: "matlab/NAME_params.m.tera",
            path: format!("{name}_params.m"),
            context: context.clone(),
        },
    ];
    if adaptive {
        jobs.push(Job {
            template: "matlab/NAME_adapt.m.tera",
            path: format!("{name}_adapt.m"),
            context: context.clone(),
        });
    }
    if filter {
        jobs.push(Job {
            template: "matlab/NAME_reference_filter.m.tera",
            path: format!("{name}_reference_filter.m"),
            context,
        });
    }
    jobs
}
