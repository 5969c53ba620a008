//! Rendering a derived law for people and tools: `law --format text|latex|json` and `check`.

use serde_json::{json, Map, Value};

use crate::design::structure::state_names;
use crate::design::text::{control_text, error_texts, expr_latex, expr_text};
use crate::design::{Law, NORMAL_FORM_MAX_TERMS};
use crate::expr::identity::Decision;
use crate::expr::print::to_latex;
use crate::system::{Method, Reference, System};

/// The name of the virtual controls: the paper's `φ` for BaCLNS, the textbook `α` else.
fn virtual_name(method: Method, latex: bool) -> &'static str {
    match (method, latex) {
        (Method::Baclns, false) => "phi",
        (Method::Baclns, true) => "\\varphi",
        (Method::Backstepping | Method::Adaptive, false) => "alpha",
        (Method::Backstepping | Method::Adaptive, true) => "\\alpha",
    }
}

/// The closing remarks of `law` and `check`: how the law was built, when not symbolically,
/// and its linearization at the origin, when there is one.
fn notes(law: &Law) -> Vec<String> {
    let mut out = Vec::new();
    if let Some(why) = &law.symbolic_skipped {
        out.push(format!("construction: Taylor mode ({why})"));
    }
    if let Some(lin) = &law.linearization {
        out.push(linearization_line(lin));
    }
    out
}

/// Why a law is not printed in full.
fn omitted(sys: &System, law: &Law) -> String {
    format!(
        "the law is too large to print as one expression ({} DAG nodes; its normal form has more than {} terms); generate code with --target instead",
        sys.pool.dag_size(&[law.control]),
        NORMAL_FORM_MAX_TERMS
    )
}

/// The update law of the `m`-th estimate, in its normal form when that was computed.
fn update_law_text(sys: &System, law: &Law, m: usize) -> Option<String> {
    let a = law.adaptation.as_ref()?;
    expr_text(sys, a.update_law_expanded[m].unwrap_or(a.update_law[m]))
}

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number)
}

/// The `law --format json` object of interfaces.md, extended with `reference`,
/// `certificate`, `warnings` and `description`.
pub fn law_json(sys: &System, law: &Law) -> Value {
    let mut params = Map::new();
    for p in &sys.parameters {
        params.insert(p.name.clone(), num(p.value));
    }
    let mut gains = Map::new();
    for g in &sys.gains {
        gains.insert(g.name.clone(), num(g.value));
    }
    let chain = state_names(sys, &law.chain.order);
    let opt = |s: Option<String>| s.map_or(Value::Null, Value::String);
    let mut obj = Map::new();
    obj.insert("name".into(), json!(sys.name));
    if let Some(d) = &sys.description {
        obj.insert("description".into(), json!(d));
    }
    obj.insert("method".into(), json!(law.method.name()));
    obj.insert(
        "states".into(),
        json!(sys
            .states
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()),
    );
    obj.insert("input".into(), json!(sys.input.name));
    obj.insert("parameters".into(), Value::Object(params));
    obj.insert("gains".into(), Value::Object(gains));
    obj.insert("chain".into(), json!(chain));
    obj.insert(
        "reference".into(),
        match &sys.reference {
            Reference::External { .. } => json!("external"),
            Reference::Expr(r) => opt(expr_text(sys, *r)),
        },
    );
    obj.insert(
        "errors".into(),
        Value::Array(error_texts(sys, law).into_iter().map(opt).collect()),
    );
    obj.insert(
        "virtual_controls".into(),
        Value::Array(
            law.virtual_controls
                .iter()
                .map(|&a| opt(expr_text(sys, a)))
                .collect(),
        ),
    );
    match control_text(sys, law) {
        Some(t) => obj.insert("law".into(), json!(format!("{} = {t}", sys.input.name))),
        None => {
            obj.insert("law_omitted".into(), json!(omitted(sys, law)));
            obj.insert("law".into(), Value::Null)
        }
    };
    if let Some(a) = &law.adaptation {
        let names = |syms: &[crate::expr::SymId]| -> Vec<String> {
            syms.iter().map(|&s| sys.pool.name(s).to_string()).collect()
        };
        obj.insert("unknown".into(), json!(names(&a.theta)));
        obj.insert("estimates".into(), json!(names(&a.estimates)));
        let mut gains = Map::new();
        for u in &sys.unknowns {
            gains.insert(u.gain.name.clone(), num(u.gain.value));
        }
        obj.insert("adaptation_gains".into(), Value::Object(gains));
        let mut update = Map::new();
        for (m, name) in names(&a.estimates).into_iter().enumerate() {
            update.insert(name, opt(update_law_text(sys, law, m)));
        }
        obj.insert("update_law".into(), Value::Object(update));
    }
    obj.insert("lyapunov".into(), opt(expr_text(sys, law.lyapunov)));
    obj.insert(
        "lyapunov_derivative".into(),
        opt(expr_text(sys, law.lyapunov_derivative)),
    );
    let c = &law.certificate;
    obj.insert(
        "certificate".into(),
        json!({
            "statement": c.statement,
            "holds": c.holds(),
            "exact": c.exact(),
            "exact_method": match c.decision {
                Decision::Expansion | Decision::Refuted => json!("expansion"),
                Decision::Modular => json!("modular"),
                Decision::Undecided => Value::Null,
            },
            "points": c.points,
            "max_residual": num(c.max_residual),
        }),
    );
    if let (Some(why), Some(Value::Object(cert))) = (&c.exact_skipped, obj.get_mut("certificate")) {
        cert.insert("numeric_only".into(), json!(true));
        cert.insert("exact_skipped".into(), json!(why));
    }
    if let Some(why) = &law.symbolic_skipped {
        obj.insert("construction".into(), json!("taylor"));
        obj.insert("symbolic_skipped".into(), json!(why));
    }
    if let Some(lin) = &law.linearization {
        obj.insert(
            "origin_linearization".into(),
            json!({
                "jacobian": lin.jacobian.iter().map(|r| r.iter().map(|v| num(*v)).collect::<Vec<_>>()).collect::<Vec<_>>(),
                "eigenvalues": lin.eigenvalues.iter().map(|(re, im)| json!([num(*re), num(*im)])).collect::<Vec<_>>(),
                "stable": lin.is_stable(),
            }),
        );
    }
    obj.insert("warnings".into(), json!(law.warnings));
    Value::Object(obj)
}

/// `law --format text`.
pub fn law_text(sys: &System, law: &Law) -> String {
    let mut out = String::new();
    let chain = state_names(sys, &law.chain.order);
    out.push_str(&format!(
        "# {}: {} law, chain {}\n",
        sys.name,
        law.method.name(),
        chain.join(" -> ")
    ));
    let or_omitted = |s: Option<String>| s.unwrap_or_else(|| "(too large to print)".into());
    for (i, e) in error_texts(sys, law).into_iter().enumerate() {
        out.push_str(&format!(
            "{} = {}\n",
            sys.pool.name(law.z[i]),
            or_omitted(e)
        ));
    }
    let vname = virtual_name(law.method, false);
    for (i, &a) in law.virtual_controls.iter().enumerate() {
        out.push_str(&format!(
            "{vname}{} = {}\n",
            i + 1,
            or_omitted(expr_text(sys, a))
        ));
    }
    match control_text(sys, law) {
        Some(t) => out.push_str(&format!("{} = {t}\n", sys.input.name)),
        None => out.push_str(&format!("# {}\n", omitted(sys, law))),
    }
    if let Some(a) = &law.adaptation {
        for (m, &hat) in a.estimates.iter().enumerate() {
            out.push_str(&format!(
                "d({})/dt = {}\n",
                sys.pool.name(hat),
                or_omitted(update_law_text(sys, law, m))
            ));
        }
    }
    out.push_str(&format!(
        "V = {}\n",
        or_omitted(expr_text(sys, law.lyapunov))
    ));
    out.push_str(&format!(
        "dV/dt = {}\n",
        or_omitted(expr_text(sys, law.lyapunov_derivative))
    ));
    out.push_str(&format!("# certificate: {}\n", law.certificate.summary()));
    for note in notes(law) {
        out.push_str(&format!("# {note}\n"));
    }
    out
}

fn linearization_line(lin: &crate::design::linearization::Linearization) -> String {
    let verdict = if lin.is_stable() {
        "locally exponentially stable".to_string()
    } else if lin.unstable_count() > 0 {
        format!(
            "UNSTABLE ({} eigenvalue(s) with positive real part)",
            lin.unstable_count()
        )
    } else {
        "not decided by the linearization (eigenvalues on the imaginary axis)".to_string()
    };
    format!(
        "linearization at the origin: eigenvalues {}, {verdict}",
        lin.eigenvalues_text()
    )
}

/// The longest right-hand side, in characters of LaTeX, that `law --format latex` keeps on
/// one line; longer ones are broken into an `aligned` block at their top-level `+` / `-`.
pub const LATEX_LINE_MAX: usize = 100;

/// The top-level terms of the LaTeX sum `s`: it is cut before every ` + ` / ` - ` outside
/// braces and `\left ... \right` pairs, and each piece after the first keeps its operator
/// (`"a", "+ b", "- c"`).
fn latex_terms(s: &str) -> Vec<&str> {
    let bytes = s.as_bytes();
    let mut depth: i64 = 0;
    let mut cuts = vec![0];
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'{' => depth += 1,
            b'}' => depth -= 1,
            b'\\' if s[i..].starts_with("\\left") => depth += 1,
            b'\\' if s[i..].starts_with("\\right") => depth -= 1,
            // The backslash of a command, or an escaped character: skip the next byte so
            // that `\{` or `\}` do not count as braces.
            b'\\' => i += 1,
            b' ' if depth == 0
                && i > 0
                && (s[i..].starts_with(" + ") || s[i..].starts_with(" - ")) =>
            {
                cuts.push(i + 1);
            }
            _ => {}
        }
        i += 1;
    }
    cuts.push(s.len());
    cuts.windows(2)
        .map(|w| s[w[0]..w[1]].trim_end())
        .filter(|t| !t.is_empty())
        .collect()
}

/// `rhs` as it goes after `&=` in the `align*` of `law --format latex`: unchanged when it
/// has at most `LATEX_LINE_MAX` characters (or no top-level `+` / `-` to break at), else
/// an `aligned` block whose lines pack as many top-level terms as fit in
/// `LATEX_LINE_MAX` characters (a single longer term gets a line of its own), unless
/// that leaves a line longer than three quarters of the whole. A continuation line starts
/// with `{}` so that its sign stays a binary operator.
fn latex_broken(rhs: String) -> String {
    if rhs.chars().count() <= LATEX_LINE_MAX {
        return rhs;
    }
    let terms = latex_terms(&rhs);
    if terms.len() < 2 {
        return rhs;
    }
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for term in terms {
        if cur.is_empty() {
            cur.push_str(term);
        } else if cur.chars().count() + 1 + term.chars().count() <= LATEX_LINE_MAX {
            cur.push(' ');
            cur.push_str(term);
        } else {
            lines.push(std::mem::take(&mut cur));
            cur.push_str(term);
        }
    }
    lines.push(cur);
    // A break that leaves the longest line nearly as long as the whole (one long
    // parenthesised term after a short one) only adds lines.
    let longest = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    if 4 * longest > 3 * rhs.chars().count() {
        return rhs;
    }
    let body: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("&{l}")
            } else {
                format!("&{{}} {l}")
            }
        })
        .collect();
    format!(
        "\\begin{{aligned}}[t]\n{}\n\\end{{aligned}}",
        body.join(" \\\\\n")
    )
}

/// `law --format latex`: one `align*` environment. A right-hand side longer than
/// `LATEX_LINE_MAX` characters is broken over lines (see `latex_broken`).
pub fn law_latex(sys: &System, law: &Law) -> String {
    let mut rows: Vec<String> = Vec::new();
    let n = sys.n();
    let or_too_large =
        |s: Option<String>| s.map_or_else(|| "\\text{(too large to print)}".into(), latex_broken);
    for i in 0..n {
        let lhs = format!("z_{{{}}}", i + 1);
        let rhs = or_too_large(expr_latex(sys, law.errors[i]));
        rows.push(format!("{lhs} &= {rhs}"));
    }
    let vname = virtual_name(law.method, true);
    for (i, &a) in law.virtual_controls.iter().enumerate() {
        rows.push(format!(
            "{vname}_{{{}}} &= {}",
            i + 1,
            or_too_large(expr_latex(sys, a))
        ));
    }
    let u = sys
        .pool
        .lookup_symbol(&sys.input.name)
        .expect("the input is interned");
    let uid = sys.pool.lookup_sym_expr(u);
    let ulatex = uid.map_or_else(|| sys.input.name.clone(), |id| to_latex(&sys.pool, id));
    rows.push(format!(
        "{ulatex} &= {}",
        or_too_large(expr_latex(sys, law.control_expanded.unwrap_or(law.control)))
    ));
    if let Some(a) = &law.adaptation {
        for (m, &hat) in a.estimates.iter().enumerate() {
            let lhs = sys.pool.lookup_sym_expr(hat).map_or_else(
                || sys.pool.name(hat).to_string(),
                |id| to_latex(&sys.pool, id),
            );
            let rhs = a.update_law_expanded[m].unwrap_or(a.update_law[m]);
            rows.push(format!(
                "\\dot{{{lhs}}} &= {}",
                or_too_large(expr_latex(sys, rhs))
            ));
        }
    }
    rows.push(format!(
        "V &= {}",
        or_too_large(expr_latex(sys, law.lyapunov))
    ));
    rows.push(format!(
        "\\dot{{V}} &= {}",
        or_too_large(expr_latex(sys, law.lyapunov_derivative))
    ));
    format!(
        "\\begin{{align*}}\n{}\n\\end{{align*}}\n",
        rows.join(" \\\\\n")
    )
}

/// The one-line result of `check`.
pub fn check_summary(sys: &System, law: &Law) -> String {
    let chain = state_names(sys, &law.chain.order);
    let verdict = match (law.method, law.certificate.holds()) {
        (Method::Backstepping | Method::Adaptive, true) => "certified".to_string(),
        (Method::Backstepping | Method::Adaptive, false) => "NOT certified".to_string(),
        (Method::Baclns, true) => "derived; the BaCLNS recursion gives no Lyapunov guarantee, only its last error identity".to_string(),
        (Method::Baclns, false) => "derived, but its last error identity does not hold".to_string(),
    };
    let mut out = format!(
        "{}: ok: {} law for the chain {} ({} states), {verdict}\n  {}\n",
        sys.file.display(),
        law.method.name(),
        chain.join(" -> "),
        sys.n(),
        law.certificate.summary()
    );
    for note in notes(law) {
        out.push_str(&format!("  {note}\n"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::{latex_broken, latex_terms, LATEX_LINE_MAX};

    #[test]
    fn terms_are_cut_at_top_level_signs_only() {
        let s = r"-x_{1} + \frac{a - b}{2} - k \left|y - 1\right| + \sin\left(x - y\right) - e^{-x - 1}";
        assert_eq!(
            latex_terms(s),
            [
                "-x_{1}",
                r"+ \frac{a - b}{2}",
                r"- k \left|y - 1\right|",
                r"+ \sin\left(x - y\right)",
                "- e^{-x - 1}"
            ]
        );
    }

    #[test]
    fn long_sums_are_packed_into_aligned_lines() {
        let short = "a + b".to_string();
        assert_eq!(latex_broken(short.clone()), short);
        let long: Vec<String> = (0..40).map(|i| format!("k_{{{i}}} x_{{{i}}}")).collect();
        let out = latex_broken(long.join(" - "));
        assert!(
            out.starts_with("\\begin{aligned}[t]\n&k_{0} x_{0} - "),
            "{out}"
        );
        assert!(out.ends_with("\n\\end{aligned}"), "{out}");
        let lines: Vec<&str> = out.lines().collect();
        assert!(lines.len() >= 6, "{out}");
        for l in &lines[2..lines.len() - 1] {
            assert!(l.starts_with("&{} - "), "{l}");
        }
        assert!(lines.iter().all(|l| l.len() <= LATEX_LINE_MAX + 8), "{out}");
        // No top-level sign to break at: unchanged however long.
        let one = format!("\\frac{{{}}}{{2}}", long.join(" + "));
        assert_eq!(latex_broken(one.clone()), one);
    }
}
