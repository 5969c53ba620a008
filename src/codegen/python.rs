//! The Python back end: one module using only the standard library.

use serde::Serialize;

use super::lang::{Body, Lang};
use super::{control_doc, dynamics_doc, ident, Function, Job, Model};
use super::{FilterContext, Names, Options, Slot};
use crate::program::{Fun, Func, Op};

struct PyLang<'a> {
    names: &'a Names,
    /// The dict keys of the parameters, gains and adaptation gains, in slot order.
    keys: Vec<String>,
    n_params: usize,
    n_gains: usize,
}

impl Lang for PyLang<'_> {
    fn names(&self) -> &Names {
        self.names
    }

    /// `p["name"]`: the parameters are a dict keyed by the system file's names.
    fn field(&self, slot: Slot) -> String {
        let k = match slot {
            Slot::Param(i) => i,
            Slot::Gain(i) => self.n_params + i,
            Slot::AdaptationGain(j) => self.n_params + self.n_gains + j,
            _ => unreachable!("only parameters and gains are fields"),
        };
        format!("p[\"{}\"]", self.keys[k])
    }

    fn nan(&self) -> String {
        "math.nan".into()
    }

    fn infinity(&self) -> String {
        "math.inf".into()
    }

    fn call(&self, f: Fun, args: &[String]) -> String {
        let args = args.join(", ");
        match f {
            Fun::Func(Func::Abs) | Fun::Func(Func::Min) | Fun::Func(Func::Max) => {
                format!("{}({args})", f.name())
            }
            Fun::Func(Func::Sign) => format!("_sign({args})"),
            _ => format!("math.{}({args})", f.name()),
        }
    }

    fn load(&self, name: &str, i: usize) -> String {
        format!("{name} = x[{i}]")
    }

    fn define(&self, name: &str, expr: &str) -> String {
        format!("{name} = {expr}")
    }

    fn store(&self, i: usize, control: bool, expr: &str) -> String {
        if control {
            format!("return {expr}")
        } else {
            format!("dx[{i}] = {expr}")
        }
    }

    fn store_adapt(&self, j: usize, expr: &str) -> String {
        format!("dtheta_hat[{j}] = {expr}")
    }
}

#[derive(Serialize)]
struct Item {
    key: String,
    value: String,
    kind: &'static str,
}

#[derive(Serialize)]
struct Context {
    preamble: Vec<String>,
    doc: String,
    control_doc: String,
    dynamics_doc: String,
    n: usize,
    params: Vec<Item>,
    uses_math: bool,
    sign: bool,
    control_args: String,
    dynamics_args: String,
    control: Function,
    dynamics: Function,
    /// The reference filter, when the system has one.
    rf: Option<FilterContext>,
    /// Its docstring.
    rf_doc: String,
    /// The number of unknowns (0 unless adaptive).
    p: usize,
    /// The update law of an adaptive law.
    adapt: Option<AdaptFunction>,
}

/// The update law with its docstring.
#[derive(Serialize)]
struct AdaptFunction {
    doc: String,
    f: Function,
}

/// A docstring of `lines`, continuation lines indented by `indent` (PEP 257 layout).
fn docstring(lines: &[String], indent: &str) -> String {
    // Every quote is escaped on its own: a run of them (or one at the end) must not close
    // the docstring.
    let clean = |l: &str| l.replace('\\', "\\\\").replace('"', "\\\"");
    if lines.len() == 1 {
        return format!("\"\"\"{}\"\"\"", clean(&lines[0]));
    }
    let mut s = format!("\"\"\"{}\n", clean(&lines[0]));
    for l in &lines[1..] {
        if !l.is_empty() {
            s.push_str(indent);
            s.push_str(&clean(l));
        }
        s.push('\n');
    }
    s.push_str(indent);
    s.push_str("\"\"\"");
    s
}

fn uses_math(p: &super::Program) -> bool {
    p.nodes().iter().any(|op| match op {
        Op::Call1(f, _) | Op::Call2(f, _, _) => !matches!(
            f,
            Fun::Func(Func::Abs)
                | Fun::Func(Func::Min)
                | Fun::Func(Func::Max)
                | Fun::Func(Func::Sign)
        ),
        Op::Const(c) => !c.is_finite(),
        _ => false,
    })
}

/// A function whose docstring and signature the template writes itself.
fn bare(body: Body) -> Function {
    Function {
        doc: Vec::new(),
        signature: String::new(),
        unused: Vec::new(),
        body,
    }
}

/// The dict keys of the parameters, gains and adaptation gains: their system-file names.
fn param_keys(m: &Model) -> Vec<String> {
    let i = m.input;
    i.parameters
        .iter()
        .map(|p| p.name.clone())
        .chain(i.gains.iter().map(|g| g.name.clone()))
        .chain(
            i.adaptation
                .iter()
                .flat_map(|a| a.gains.iter().map(|g| g.name.clone())),
        )
        .collect()
}

/// The entries of `PARAMS`, in the order of [`param_keys`].
fn param_items(m: &Model, lang: &PyLang) -> Vec<Item> {
    let i = m.input;
    i.parameters
        .iter()
        .map(|q| Item {
            key: q.name.clone(),
            value: lang.literal(q.value),
            kind: "parameter",
        })
        .chain(i.gains.iter().map(|g| Item {
            key: g.name.clone(),
            value: lang.literal(g.value),
            kind: "gain",
        }))
        .chain(i.adaptation.iter().flat_map(|a| &a.gains).map(|g| Item {
            key: g.name.clone(),
            value: lang.literal(g.value),
            kind: "adaptation gain",
        }))
        .collect()
}

/// The docstrings of `control` and `dynamics`, in the imperative PEP 257 asks for.
fn function_docs(m: &Model) -> (String, String) {
    let i = m.input;
    let mut cdoc = control_doc(m, "x", m.has_reference().then_some("yr"));
    cdoc[0] = format!(
        "Return the {} control law: the input {} at state x.",
        m.header.method, i.input
    );
    cdoc.push("p: parameters and gains by name (default PARAMS)".into());
    let mut ddoc = dynamics_doc(m, "x");
    ddoc[0] = "Return the plant model: the state derivative at state x, input u.".into();
    ddoc.push("p: parameters by name (default PARAMS)".into());
    (docstring(&cdoc, "    "), docstring(&ddoc, "    "))
}

/// The update law of an adaptive law with its docstring.
fn adapt_function(m: &Model, lang: &PyLang) -> Option<AdaptFunction> {
    m.adapt_body(lang, &lang.names.states).map(|body| {
        let mut doc = super::adapt_doc(m, "x", m.has_reference().then_some("yr"));
        doc[0] = "Return the update law: the time derivative of the estimates.".into();
        doc.push("p: parameters and gains by name (default PARAMS)".into());
        AdaptFunction {
            doc: docstring(&doc, "    "),
            f: bare(body),
        }
    })
}

/// The module's docstring: what it holds, and the system's description.
fn module_doc(m: &Model) -> String {
    let mut doc = vec![format!(
        "The {} controller of {} and its plant model.",
        m.header.method, m.header.name
    )];
    if let Some(d) = m.description() {
        doc.push(String::new());
        doc.extend(super::wrap(&d, 72, ""));
    }
    docstring(&doc, "")
}

/// The docstring of the reference filter's step (empty without a filter).
fn filter_doc(rf: Option<&FilterContext>) -> String {
    match rf {
        Some(f) => {
            let mut lines = vec![
                "Return one exact step of the reference filter.".to_string(),
                String::new(),
            ];
            lines.extend(f.doc[1..].iter().cloned());
            docstring(&lines, "    ")
        }
        None => String::new(),
    }
}

pub(super) fn files(m: &Model, _opts: &Options) -> Vec<Job> {
    let names = m.names();
    let i = m.input;
    let lang = PyLang {
        names: &names,
        keys: param_keys(m),
        n_params: i.parameters.len(),
        n_gains: i.gains.len(),
    };
    let (cb, db) = m.bodies(&lang, &names.states);

    let t = if m.has_time() { "t, " } else { "" };
    let yr = if m.has_reference() { "yr, " } else { "" };
    let hat = if m.is_adaptive() { "theta_hat, " } else { "" };
    let (control_doc, dynamics_doc) = function_docs(m);
    let rf = m.filter(&lang, "REFERENCE_BANDWIDTH");
    let ctx = Context {
        preamble: m.header(),
        doc: module_doc(m),
        control_doc,
        dynamics_doc,
        n: m.n(),
        params: param_items(m, &lang),
        uses_math: uses_math(&m.control)
            || uses_math(&m.dynamics)
            || m.adapt.as_ref().is_some_and(uses_math)
            || rf.is_some(),
        sign: m.calls_sign(),
        p: m.p_count(),
        control_args: format!("{t}x, {yr}{hat}p=PARAMS"),
        dynamics_args: format!("{t}x, u, p=PARAMS"),
        control: bare(cb),
        dynamics: bare(db),
        rf_doc: filter_doc(rf.as_ref()),
        rf,
        adapt: adapt_function(m, &lang),
    };
    let context = tera::Context::from_serialize(&ctx).expect("the Python context serialises");
    let module = ident::python_module(&m.header.name);
    vec![Job {
        template: "python/NAME.py.tera",
        path: format!("{module}.py"),
        context,
    }]
}
