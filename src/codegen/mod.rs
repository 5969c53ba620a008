//! Code generation: a lowered law and its plant model ([`Lowered`]) → C, Rust, Python,
//! MATLAB and ROS 2 sources.
//!
//! The programs come lowered ([`crate::program`]); this module only prints them:
//!
//! 1. The backend table ([`backend`]) has one entry per [`Target`]: its name, comment
//!    marker, capabilities, reserved words, templates and the printer that fills them.
//! 2. A printer (one file per target: `c.rs`, `rust.rs`, `python.rs`, `matlab.rs`,
//!    `ros2.rs`) prints every statement of both programs in its language ([`Lang`]) and
//!    fills a context of plain strings and lists.
//! 3. Tera templates (`templates/<target>/`, embedded, overridable with
//!    [`Options::templates_dir`]) lay the strings out; they only loop and substitute.
//!
//! [`generate`] returns the files in memory, in path order. Output is byte-identical for
//! identical input: nothing here iterates a hash map into the output.
//!
//! Adding a target is three steps, written out in `docs/architecture.md`.

mod backend;
mod header;
pub mod ident;
mod lang;
mod target;

mod c;
mod matlab;
mod python;
mod ros2;
mod rust;
mod templates;

use std::path::PathBuf;

use serde::Serialize;

use crate::program::{Construction, Fun, Func, Lowered, Program, Slot};
use backend::BACKENDS;
pub use header::Header;
use lang::{body, float_digits, Body, Lang, Out};
pub use target::{Capability, Target, UnknownTarget};

/// The floating-point type of generated code.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Default)]
pub enum Float {
    /// Single precision (C `float` with `sinf` etc., Rust `f32`).
    F32,
    /// Double precision.
    #[default]
    F64,
}

/// Options of [`generate`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Options {
    /// The floating-point type (C and Rust; the other targets are always double).
    pub float: Float,
    /// Rust only: call `libm` instead of `std`'s float methods, for `#![no_std]` crates.
    pub no_std: bool,
    /// A folder whose `<target>/<template>` files replace the embedded templates of the
    /// same name (`c/NAME.h.tera`, …); templates it lacks stay embedded.
    pub templates_dir: Option<PathBuf>,
    /// Emit one self-contained file (C: a header of `static inline` functions; MATLAB: the
    /// three functions one after another; not possible for ROS 2).
    pub single_file: bool,
    /// Which construction of the control law to emit (default: the cheaper one).
    pub construction: Construction,
}

/// One generated file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GeneratedFile {
    /// The path relative to the output folder.
    pub path: PathBuf,
    /// The file's text.
    pub contents: String,
}

/// Everything that can go wrong while generating code.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    /// The option combination is not available for the target.
    #[error("{capability} is not available for the {target} target{}", hint.as_ref().map(|h| format!("\n  hint: {h}")).unwrap_or_default())]
    Unsupported {
        /// The target.
        target: Target,
        /// What was asked for.
        capability: Capability,
        /// What to do instead.
        hint: Option<String>,
    },
    /// A template failed to parse or render.
    #[error("template `{template}`: {message}")]
    Template {
        /// The template's name.
        template: String,
        /// Tera's message with its causes.
        message: String,
    },
    /// A template override could not be read.
    #[error("{}: cannot read the template: {source}", path.display())]
    ReadTemplate {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// Statements never get wider than this (estimated), so every target's lines stay within
/// PEP 8's 79 and rustfmt's 100 columns.
const MAX_STATEMENT_WIDTH: usize = 60;

/// The widest spelling of a slot over every target, for the statement-width estimate.
fn slot_width(law: &Lowered, slot: Slot) -> usize {
    let widest = |name: &str| ident::sanitize(name).len();
    match slot {
        Slot::Time | Slot::Input => 1,
        Slot::State(i) => widest(&law.states[i]),
        Slot::Reference(_) => 6,
        // `p["name"]`
        Slot::Param(i) => widest(&law.parameters[i].name) + 5,
        Slot::Gain(i) => widest(&law.gains[i].name) + 5,
        // `theta_hat[j]`, MATLAB's `theta_hat(j)`
        Slot::Estimate(j) => 11 + j.to_string().len(),
        Slot::AdaptationGain(j) => {
            let a = law.adaptation.as_ref().expect("an adaptation gain slot");
            widest(&a.gains[j].name) + 5
        }
    }
}

/// A program with statements split to [`MAX_STATEMENT_WIDTH`].
fn printable(law: &Lowered, program: &Program, slots: &[Slot]) -> Program {
    let widths: Vec<usize> = slots.iter().map(|&s| slot_width(law, s)).collect();
    program.split_wide(MAX_STATEMENT_WIDTH, &widths)
}

/// Parses the embedded templates of `target` now, for this process, so that the first
/// [`generate`] for `target` does not: [`Config`](crate::Config) runs it on a second thread
/// while the law is derived, since parsing the templates (Tera's parser: about 2 ms for the
/// C templates) takes longer than deriving a small system. A parse error (impossible for
/// the embedded templates, which the tests render) is left for [`generate`] to report.
pub fn preload_templates(target: Target) {
    let _ = templates::engine(target.backend(), None);
}

/// Generates the sources of `target` for `law`, with `header` at the top of every file.
///
/// # Errors
/// [`CodegenError::Unsupported`] for options the target does not have (single precision
/// outside C and Rust, a single file for ROS 2), and template errors (only possible with
/// [`Options::templates_dir`]).
pub fn generate(
    law: &Lowered,
    header: &Header,
    target: Target,
    opts: &Options,
) -> Result<Vec<GeneratedFile>, CodegenError> {
    let backend = target.backend();
    if opts.float == Float::F32 && !backend.f32 {
        let able: Vec<&str> = BACKENDS.iter().filter(|b| b.f32).map(|b| b.name).collect();
        return Err(CodegenError::Unsupported {
            target,
            capability: Capability::SinglePrecision,
            hint: Some(format!(
                "single precision is for the {} targets; this target computes in double precision",
                able.join(" and ")
            )),
        });
    }
    if opts.single_file {
        if let Err(why) = backend.single_file {
            return Err(CodegenError::Unsupported {
                target,
                capability: Capability::SingleFile,
                hint: Some(format!("{why}: write it to a folder")),
            });
        }
    }
    let model = Model {
        input: law,
        header,
        control: printable(law, &law.control, &law.control_slots),
        dynamics: printable(law, &law.dynamics, &law.dynamics_slots),
        adapt: law
            .adaptation
            .as_ref()
            .map(|a| printable(law, &a.adapt, &a.adapt_slots)),
    };
    let tera = templates::engine(backend, opts.templates_dir.as_deref())?;
    let jobs = (backend.files)(&model, opts);
    let mut files = Vec::with_capacity(jobs.len());
    for job in jobs {
        let contents = templates::render(&tera, job.template, &job.context)?;
        files.push(GeneratedFile {
            path: PathBuf::from(job.path),
            contents,
        });
    }
    if opts.single_file && files.len() > 1 {
        let mut contents = String::new();
        for f in &files {
            contents.push_str(&format!(
                "{} ==== {} ====\n",
                backend.comment,
                f.path.display()
            ));
            contents.push_str(&f.contents);
        }
        let path = files[0].path.clone();
        return Ok(vec![GeneratedFile { path, contents }]);
    }
    files.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(files)
}

/// One file to render.
struct Job {
    template: &'static str,
    path: String,
    context: tera::Context,
}

/// A lowered law with its programs split for printing: what every back end starts from.
struct Model<'a> {
    input: &'a Lowered,
    /// What the header of every file states about the law's origin.
    header: &'a Header,
    /// The control program, split to the statement width.
    control: Program,
    /// The plant program, split to the statement width.
    dynamics: Program,
    /// The update law of an adaptive law, split to the statement width.
    adapt: Option<Program>,
}

impl Model<'_> {
    fn n(&self) -> usize {
        self.input.states.len()
    }

    fn has_time(&self) -> bool {
        self.input.time
    }

    /// The printed bodies of the control and the dynamics functions in `lang`, with the
    /// states spelled `states`.
    fn bodies(&self, lang: &dyn Lang, states: &[String]) -> (Body, Body) {
        let (cn, dn) = output_names(self);
        let control = body(
            &self.control,
            &self.input.control_slots,
            lang,
            Out::Control,
            states,
            &cn,
            self.input.input_limits,
        );
        let dynamics = body(
            &self.dynamics,
            &self.input.dynamics_slots,
            lang,
            Out::Dynamics,
            states,
            &dn,
            None,
        );
        (control, dynamics)
    }

    /// The printed body of the update law `adapt` in `lang`, for an adaptive law.
    fn adapt_body(&self, lang: &dyn Lang, states: &[String]) -> Option<Body> {
        let (p, a) = (self.adapt.as_ref()?, self.input.adaptation.as_ref()?);
        let names: Vec<String> = a.estimates.iter().map(|e| format!("d{e}/dt")).collect();
        Some(body(
            p,
            &a.adapt_slots,
            lang,
            Out::Adapt,
            states,
            &names,
            None,
        ))
    }

    /// Whether the law is adaptive (the control law reads `theta_hat`, and `adapt` is
    /// generated).
    fn is_adaptive(&self) -> bool {
        self.adapt.is_some()
    }

    /// The number of unknowns `P` (0 for a law that is not adaptive).
    fn p_count(&self) -> usize {
        self.input
            .adaptation
            .as_ref()
            .map_or(0, |a| a.estimates.len())
    }

    /// Every user name that the generated code spells differently, as `name -> spelling`,
    /// in the order of the system file (states, parameters, gains): the same in every
    /// target.
    fn renames(&self) -> Vec<String> {
        let names = self.names();
        let i = self.input;
        let adapt_gains: Vec<&String> = i
            .adaptation
            .iter()
            .flat_map(|a| a.gains.iter().map(|g| &g.name))
            .collect();
        let originals = i
            .states
            .iter()
            .chain(i.parameters.iter().map(|p| &p.name))
            .chain(i.gains.iter().map(|g| &g.name))
            .chain(adapt_gains);
        let spelled = names
            .states
            .iter()
            .chain(&names.params)
            .chain(&names.gains)
            .chain(&names.adapt_gains);
        originals
            .zip(spelled)
            .filter(|(a, b)| a != b)
            .map(|(a, b)| format!("{a} -> {b}"))
            .collect()
    }

    /// The input's names spelled for the target.
    fn names(&self) -> Names {
        Names::new(self.input, &self.header.name)
    }

    fn has_reference(&self) -> bool {
        self.input.external_reference
    }

    /// `theta, omega` as a list for docs.
    fn state_list(&self) -> String {
        self.input.states.join(", ")
    }
}

/// `text` made safe for any line comment: line breaks become spaces and a trailing
/// backslash (a line continuation in C and C++) is dropped.
fn one_line(text: &str) -> String {
    let parts: Vec<&str> = text
        .split(['\n', '\r'])
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    parts
        .join(" ")
        .trim_end_matches('\\')
        .trim_end()
        .to_string()
}

/// `line` made safe as the text of a line comment in every target: a C or C++ line
/// comment that ends with a backslash (or with the trigraph `??/` under `-std=c99`)
/// continues onto the next line, so a final backslash is written `<U+005C>`.
fn comment_safe(mut line: String) -> String {
    if line.ends_with('\\') {
        line.pop();
        line.push_str("<U+005C>");
    } else if line.ends_with("??/") {
        line.pop();
        line.push_str("<U+002F>");
    }
    line
}

/// Preamble text stays within this width, so that with a comment marker of up to three
/// characters every line fits in 79 columns.
const PREAMBLE_WIDTH: usize = 76;

/// Wraps `text` at spaces (or, for an overlong word, after an operator) to `width`,
/// indenting continuation lines with `indent`.
fn wrap(text: &str, width: usize, indent: &str) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    let mut words: Vec<String> = text
        .split(' ')
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect();
    words.reverse();
    while let Some(word) = words.pop() {
        let prefix_len = if lines.is_empty() { 0 } else { indent.len() };
        let sep = usize::from(!line.is_empty());
        if prefix_len + line.chars().count() + sep + word.chars().count() <= width {
            if sep == 1 {
                line.push(' ');
            }
            line.push_str(&word);
            continue;
        }
        if !line.is_empty() {
            lines.push(std::mem::take(&mut line));
            words.push(word);
            continue;
        }
        // A word longer than a line: break it after an operator or comma if possible, in
        // one pass over its characters (a long word costs time linear in its length).
        let chars: Vec<char> = word.chars().collect();
        let mut start = 0;
        loop {
            let prefix_len = if lines.is_empty() { 0 } else { indent.len() };
            let left = chars.len() - start;
            if prefix_len + left <= width {
                break;
            }
            let take = width.saturating_sub(prefix_len).max(8).min(left);
            let cut = (start + 1..start + take)
                .rev()
                .find(|&k| matches!(chars[k - 1], '*' | '/' | '+' | '-' | ',' | '(' | '^'))
                .unwrap_or(start + take);
            lines.push(chars[start..cut].iter().collect());
            start = cut;
        }
        if start < chars.len() {
            words.push(chars[start..].iter().collect());
        }
    }
    if !line.is_empty() || lines.is_empty() {
        lines.push(line);
    }
    for l in lines.iter_mut().skip(1) {
        l.insert_str(0, indent);
    }
    lines
}

/// The reference filter as the templates print it (see
/// [`ReferenceFilter`](crate::program::ReferenceFilter) for the step they compute).
#[derive(Serialize, Clone, Debug)]
struct FilterContext {
    /// `ω` as a literal of the target.
    bandwidth: String,
    /// `c_0..c_{n−1}` as literals (`c_n` is folded into `last_diagonal`).
    coefficients: Vec<String>,
    /// `−n ω` as a literal.
    last_diagonal: String,
    /// `e^{−ω dt}` in the target's syntax.
    decay: String,
    /// The doc comment lines.
    doc: Vec<String>,
}

impl Model<'_> {
    /// Whether any of the printed programs calls `sign`: the targets whose language lacks
    /// it then define a helper.
    fn calls_sign(&self) -> bool {
        let calls = |p: &Program| p.calls(Fun::Func(Func::Sign));
        calls(&self.control) || calls(&self.dynamics) || self.adapt.as_ref().is_some_and(calls)
    }

    /// The reference filter in `lang`, whose bandwidth constant is called `bandwidth`;
    /// `None` without one.
    fn filter(&self, lang: &dyn Lang, bandwidth: &str) -> Option<FilterContext> {
        let f = self.input.reference_filter?;
        let c = f.coefficients();
        Some(FilterContext {
            bandwidth: lang.literal(f.bandwidth),
            coefficients: c[..f.n].iter().map(|&v| lang.literal(v)).collect(),
            last_diagonal: lang.literal(f.last_diagonal()),
            decay: lang.call(Fun::Func(Func::Exp), &[format!("-{bandwidth} * dt")]),
            doc: vec![
                "One exact zero-order-hold step of the reference filter.".to_string(),
                format!(
                    "The filter is omega^{m}/(s + omega)^{m} with omega = {} rad/s, the",
                    float_digits(f.bandwidth, Float::F64),
                    m = f.n + 1
                ),
                format!(
                    "setpoint r is held over dt; afterwards w = [y_r, y_r', ..., y_r^({})]",
                    f.n
                ),
                "is the yr array the control takes. Start at rest: w = [r0, 0, ..., 0]."
                    .to_string(),
            ],
        })
    }
}

/// A parameter or gain as the templates list it.
#[derive(Serialize, Clone, Debug)]
struct Field {
    /// The name in the system file.
    name: String,
    /// The spelling in the target.
    ident: String,
    /// The nominal value as a literal of the target.
    value: String,
    /// `parameter` or `gain`.
    kind: &'static str,
    /// One line for documentation (`parameter m of the plant model, nominal 1.0`).
    description: String,
}

/// The common state of the backends: the input's names in one target.
struct Names {
    states: Vec<String>,
    params: Vec<String>,
    gains: Vec<String>,
    /// The adaptation gains `gamma_NAME` of an adaptive law (empty otherwise).
    adapt_gains: Vec<String>,
}

impl Names {
    fn new(input: &Lowered, system: &str) -> Names {
        let mut namer = ident::Namer::new(&ident::generated(system));
        let states = input.states.iter().map(|s| namer.name(s)).collect();
        let params = input
            .parameters
            .iter()
            .map(|p| namer.name(&p.name))
            .collect();
        let gains = input.gains.iter().map(|g| namer.name(&g.name)).collect();
        let adapt_gains = input
            .adaptation
            .iter()
            .flat_map(|a| &a.gains)
            .map(|g| namer.name(&g.name))
            .collect();
        Names {
            states,
            params,
            gains,
            adapt_gains,
        }
    }

    fn fields(&self, input: &Lowered, literal: impl Fn(f64) -> String) -> Vec<Field> {
        let params = input
            .parameters
            .iter()
            .zip(&self.params)
            .map(|(p, id)| Field {
                name: p.name.clone(),
                ident: id.clone(),
                value: literal(p.value),
                kind: "parameter",
                description: format!("parameter {} of the model (nominal {:?})", p.name, p.value),
            });
        let gains = input.gains.iter().zip(&self.gains).map(|(g, id)| Field {
            name: g.name.clone(),
            ident: id.clone(),
            value: literal(g.value),
            kind: "gain",
            description: format!(
                "gain {} of the control law, positive (nominal {:?})",
                g.name, g.value
            ),
        });
        let adapt_gains = input
            .adaptation
            .iter()
            .flat_map(|a| &a.gains)
            .zip(&self.adapt_gains)
            .map(|(g, id)| Field {
                name: g.name.clone(),
                ident: id.clone(),
                value: literal(g.value),
                kind: "adaptation gain",
                description: format!(
                    "adaptation gain {} of the update law, positive (nominal {:?})",
                    g.name, g.value
                ),
            });
        params.chain(gains).chain(adapt_gains).collect()
    }

    /// The struct field (or dict key) of a parameter or gain slot.
    fn field(&self, slot: Slot) -> &str {
        match slot {
            Slot::Param(i) => &self.params[i],
            Slot::Gain(i) => &self.gains[i],
            Slot::AdaptationGain(j) => &self.adapt_gains[j],
            _ => unreachable!("only parameters and gains are fields"),
        }
    }
}

/// The output names used in form-choice comments: the input for the law, `d(x)/dt`.
fn output_names(m: &Model) -> (Vec<String>, Vec<String>) {
    let control = vec![m.input.input.clone()];
    let dynamics = m.input.states.iter().map(|s| format!("d{s}/dt")).collect();
    (control, dynamics)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_breaks_at_spaces_and_operators() {
        assert_eq!(wrap("Law: u = a + b", 80, "  "), vec!["Law: u = a + b"]);
        let w = wrap("Law: u = aaaa + bbbb + cccc", 12, "  ");
        assert_eq!(w, vec!["Law: u =", "  aaaa +", "  bbbb +", "  cccc"]);
        let w = wrap("x aaaa*bbbb*cccc*dddd", 10, "");
        assert!(w.iter().all(|l| l.chars().count() <= 10), "{w:?}");
        assert_eq!(w.concat().replace(' ', ""), "xaaaa*bbbb*cccc*dddd");
    }

    #[test]
    fn comment_text_is_one_line() {
        assert_eq!(one_line("a\nb\r\n c \\"), "a b c");
        assert_eq!(one_line("plain"), "plain");
    }

    #[test]
    fn target_names_round_trip() {
        for t in Target::ALL {
            assert_eq!(t.name().parse::<Target>().unwrap(), t);
        }
        assert!("cpp".parse::<Target>().is_err());
    }
}

/// One generated function as the templates see it.
#[derive(Serialize, Clone, Debug)]
struct Function {
    /// Doc-comment lines (without comment markers).
    doc: Vec<String>,
    /// The signature, without a trailing brace or semicolon.
    signature: String,
    /// Statements that mark unused arguments as used (C's `(void)p;`).
    unused: Vec<String>,
    /// The printed statements.
    body: Body,
}

/// The doc lines of the control function, shared by the targets.
fn control_doc(m: &Model, x: &str, yr: Option<&str>) -> Vec<String> {
    let i = m.input;
    let mut doc = vec![format!(
        "The {} control law: the input {} at state {}.",
        m.header.method, i.input, x
    )];
    doc.extend(law_arguments_doc(m, x, yr));
    doc
}

/// The argument lines that the control law and the update law share (both take the state,
/// `t`, the reference and the estimates), after a blank line.
fn law_arguments_doc(m: &Model, x: &str, yr: Option<&str>) -> Vec<String> {
    let mut doc = vec![String::new(), format!("{x} = [{}]", m.state_list())];
    if m.has_time() {
        doc.push("t: time".into());
    }
    if let Some(yr) = yr {
        doc.push(format!(
            "{yr}: the reference and its first {} time derivatives",
            m.n()
        ));
    }
    if let Some(a) = &m.input.adaptation {
        doc.push(format!(
            "theta_hat = [{}]: the estimates of the unknowns",
            a.estimates.join(", ")
        ));
    }
    doc
}

/// The doc lines of the update-law function, shared by the targets.
fn adapt_doc(m: &Model, x: &str, yr: Option<&str>) -> Vec<String> {
    let mut doc = vec![format!(
        "The update law: the time derivative of the estimates at state {x}."
    )];
    doc.extend(law_arguments_doc(m, x, yr));
    doc
}

/// The doc lines of the dynamics function, shared by the targets.
fn dynamics_doc(m: &Model, x: &str) -> Vec<String> {
    let mut doc = vec![format!(
        "The plant model: the state derivative at state {x} and input u."
    )];
    doc.push(String::new());
    doc.push(format!("{x} = [{}], u = {}", m.state_list(), m.input.input));
    if m.has_time() {
        doc.push("t: time".into());
    }
    doc
}
