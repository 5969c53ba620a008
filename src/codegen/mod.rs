//! Code generation: a derived law and its plant model → C, Rust, Python, MATLAB and ROS 2
//! sources.
//!
//! The pipeline has three stages:
//!
//! 1. [`lower`] turns the control law and the plant dynamics into two straight-line
//!    [`Program`]s (one per output set) with common subexpressions as temporaries,
//!    powers as multiplications, subtraction for negative coefficients and constants
//!    folded. The same programs are what the simulation evaluates ([`lower::Tape`]).
//!    The control law is lowered in both of its constructions, the symbolic recursion's
//!    DAG and the Taylor-mode one, and the cheaper is kept ([`Lowering`],
//!    [`lower_control`]); [`Programs::selection`] and every header say which and why.
//! 2. A back end (one file per target: `c.rs`, `rust.rs`, `python.rs`, `matlab.rs`,
//!    `ros2.rs`) prints every statement of both programs in its language and fills a
//!    context of plain strings and lists.
//! 3. Tera templates (`templates/<target>/`, embedded, overridable with
//!    [`Options::templates_dir`]) lay the strings out; they only loop and substitute.
//!
//! [`generate`] returns the files in memory, in path order; [`write::write_files`] writes
//! them, touching only files whose content changed. Output is byte-identical for identical
//! input: nothing here iterates a hash map into the output.
//!
//! # Adding a target
//!
//! 1. Add a variant to [`Target`] (and to [`Target::ALL`], `name`, `FromStr`).
//! 2. Add keyword lists to [`ident`].
//! 3. Write `codegen/<lang>.rs`: implement the private `Lang` trait (how leaves,
//!    literals, calls and statements print) and a `files` function that returns the
//!    (template, output path, context) triples.
//! 4. Write `templates/<lang>/`, with repeated pieces in `<lang>/macros.tera`, and list
//!    the templates in `templates.rs`.
//! 5. Add the target to `tests/compile_generated.rs` and the snapshot tests.

pub mod from_law;
pub mod ident;
pub mod lower;
pub mod write;

mod c;
mod matlab;
mod python;
mod ros2;
mod rust;
mod templates;

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use serde::Serialize;

use crate::expr::{ExprId, Pool, SymId};
use lower::{BinOp, Form, Fun, LowerOptions, Op, Output, Program};

/// Everything the back ends need, independent of how the law was derived.
///
/// Symbols are [`SymId`]s of `pool`; `control` and `dynamics` are expressions of `pool`.
#[derive(Clone, Debug)]
pub struct CodegenInput<'a> {
    /// The pool holding every expression below.
    pub pool: &'a Pool,
    /// The system's name as written (`pendulum`).
    pub name: String,
    /// The system's one-line description, copied into the header comment.
    pub description: Option<String>,
    /// The system file as the user named it (it appears in the preamble).
    pub source_file: String,
    /// The design method: `"backstepping"` or `"baclns"`.
    pub method: String,
    /// The law in plain text (`"tau = ..."`) for the header comment.
    pub law_text: String,
    /// The states in order, with their symbols.
    pub states: Vec<(String, SymId)>,
    /// The control input and its symbol.
    pub input: (String, SymId),
    /// The parameters in file order: name, symbol, nominal value.
    pub parameters: Vec<(String, SymId, f64)>,
    /// The gains `k1..kn`: name, symbol, nominal value.
    pub gains: Vec<(String, SymId, f64)>,
    /// The time symbol, when the law or the plant depends on `t` (then `t` comes first in
    /// every signature).
    pub time: Option<SymId>,
    /// The symbols of the reference and its first `n` derivatives (`yr[0..=n]`), when
    /// `reference = "external"`.
    pub reference: Option<Vec<SymId>>,
    /// The control law `u` in terms of time, states, reference, parameters and gains.
    pub control: ExprId,
    /// An equal alternative form of `control` (its expanded normal form), emitted instead
    /// when it takes fewer operations.
    pub control_expanded: Option<ExprId>,
    /// The plant model `ẋ_i` in terms of time, states, the input and parameters.
    pub dynamics: Vec<ExprId>,
    /// Alternative forms of the `dynamics` entries (empty, or one `Option` per state).
    pub dynamics_expanded: Vec<Option<ExprId>>,
    /// The same law built by the Taylor-mode construction
    /// ([`design::taylor`](crate::design::taylor)), lowered too and emitted instead when
    /// it takes fewer operations (see [`Lowering`]); `None` when there is none.
    pub control_taylor: Option<ExprId>,
    /// Why `control` is not the symbolic recursion's DAG, when it is not: the recursion was
    /// stopped as too large and `control` is the Taylor-mode DAG itself.
    pub symbolic_unavailable: Option<String>,
}

/// Which construction of the control law the generated code (and the simulation)
/// evaluates.
///
/// Both compute the same function: the symbolic recursion differentiates the DAG of each
/// virtual control (its size roughly doubles per state), the Taylor-mode construction
/// carries truncated Taylor series along the flow (its size grows like `n³`).
///
/// It parses from `auto`, `symbolic` and `taylor` ([`FromStr`], and `clap::ValueEnum`
/// with the `cli` feature).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum Lowering {
    /// Lower both and emit the one with fewer operations (the symbolic one on a tie).
    #[default]
    Auto,
    /// The symbolic law: its factored DAG or its expanded normal form, whichever is cheaper.
    Symbolic,
    /// The Taylor-mode DAG.
    Taylor,
}

impl Lowering {
    /// Every choice, in command-line order.
    pub const ALL: [Lowering; 3] = [Lowering::Auto, Lowering::Symbolic, Lowering::Taylor];

    /// The name used on the command line (`auto`, `symbolic`, `taylor`).
    pub fn name(self) -> &'static str {
        match self {
            Lowering::Auto => "auto",
            Lowering::Symbolic => "symbolic",
            Lowering::Taylor => "taylor",
        }
    }
}

impl fmt::Display for Lowering {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A lowering name that is not one of [`Lowering::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown lowering `{0}`, expected one of auto, symbolic, taylor")]
pub struct UnknownLowering(pub String);

impl FromStr for Lowering {
    type Err = UnknownLowering;
    fn from_str(s: &str) -> Result<Lowering, UnknownLowering> {
        Lowering::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| UnknownLowering(s.to_string()))
    }
}

/// Which lowering of the control law a [`Programs`] holds, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    /// What was asked for.
    pub requested: Lowering,
    /// What was emitted: [`Lowering::Symbolic`] or [`Lowering::Taylor`], never `Auto`.
    pub chosen: Lowering,
    /// Total operations of the symbolic program, when it was lowered.
    pub symbolic_ops: Option<usize>,
    /// Total operations of the Taylor-mode program, when it was lowered.
    pub taylor_ops: Option<usize>,
    /// Why there is no symbolic law, when there is none.
    pub symbolic_unavailable: Option<String>,
}

impl Selection {
    /// One line saying which lowering was emitted and why, e.g.
    /// `taylor: 812 ops vs symbolic 4007 ops`.
    pub fn reason(&self) -> String {
        let ops = |o: Option<usize>| o.map_or_else(|| "?".to_string(), |o| o.to_string());
        let (mine, other_name, other) = match self.chosen {
            Lowering::Taylor => (self.taylor_ops, "symbolic", self.symbolic_ops),
            _ => (self.symbolic_ops, "taylor", self.taylor_ops),
        };
        let head = format!("{}: {} ops", self.chosen, ops(mine));
        if self.requested != Lowering::Auto {
            return format!("{head} (requested with --lowering {})", self.requested);
        }
        match (other, &self.symbolic_unavailable) {
            (_, Some(why)) => format!("{head} (no symbolic law: {why})"),
            (Some(o), None) if Some(o) == mine => format!("{head}, {other_name} {o} ops (tie)"),
            (Some(o), None) => format!("{head} vs {other_name} {o} ops"),
            (None, None) => format!("{head} (no Taylor-mode law for this input)"),
        }
    }
}

/// The forms of a control law offered to [`lower_control`].
#[derive(Clone, Copy, Debug)]
pub struct ControlForms<'s> {
    /// The law as derived ([`CodegenInput::control`]).
    pub control: ExprId,
    /// Its expanded normal form ([`CodegenInput::control_expanded`]).
    pub expanded: Option<ExprId>,
    /// The Taylor-mode DAG ([`CodegenInput::control_taylor`]).
    pub taylor: Option<ExprId>,
    /// Why `control` is not symbolic ([`CodegenInput::symbolic_unavailable`]).
    pub symbolic_unavailable: Option<&'s str>,
}

/// Lowers the control law as `lowering` asks: with [`Lowering::Auto`], both the symbolic
/// law (factored or expanded, whichever is cheaper) and the Taylor-mode DAG, keeping the one
/// with fewer operations. This is the selection [`lower_input`] makes for the code
/// generator and the simulation makes for its control evaluator.
///
/// # Errors
/// [`CodegenError::UnknownSymbol`] when the law mentions a symbol that is not in `inputs`;
/// [`CodegenError::LoweringUnavailable`] when a forced lowering has no law.
pub fn lower_control(
    pool: &Pool,
    inputs: &[SymId],
    forms: &ControlForms,
    lowering: Lowering,
    options: &LowerOptions,
) -> Result<(Program, Selection), CodegenError> {
    let unknown = |e: lower::LowerError| match e {
        lower::LowerError::UnknownSymbol { name } => CodegenError::UnknownSymbol {
            function: "control law",
            symbol: name,
        },
    };
    // When the symbolic recursion was stopped, `control` is the Taylor-mode DAG.
    let symbolic = match forms.symbolic_unavailable {
        Some(_) => None,
        None => Some(Output {
            factored: forms.control,
            expanded: forms.expanded,
        }),
    };
    let taylor = match forms.symbolic_unavailable {
        Some(_) => Some(forms.taylor.unwrap_or(forms.control)),
        None => forms.taylor,
    };
    let lower_one = |out: Output| lower::lower_with(pool, inputs, &[out], options).map_err(unknown);
    let mut selection = Selection {
        requested: lowering,
        chosen: Lowering::Symbolic,
        symbolic_ops: None,
        taylor_ops: None,
        symbolic_unavailable: forms.symbolic_unavailable.map(str::to_string),
    };
    let unavailable = |reason: String| CodegenError::LoweringUnavailable { lowering, reason };
    let want_symbolic = matches!(lowering, Lowering::Auto | Lowering::Symbolic);
    let want_taylor = matches!(lowering, Lowering::Auto | Lowering::Taylor);
    let sp = match symbolic {
        Some(out) if want_symbolic => Some(lower_one(out)?),
        None if lowering == Lowering::Symbolic => {
            return Err(unavailable(format!(
                "there is no symbolic law ({})",
                forms.symbolic_unavailable.unwrap_or("not derived")
            )))
        }
        _ => None,
    };
    let tp = match taylor {
        Some(t) if want_taylor => Some(lower_one(Output::from(t))?),
        None if lowering == Lowering::Taylor => {
            return Err(unavailable(
                "no Taylor-mode law was constructed for this input".into(),
            ))
        }
        _ => None,
    };
    selection.symbolic_ops = sp.as_ref().map(|p| p.op_count().total());
    selection.taylor_ops = tp.as_ref().map(|p| p.op_count().total());
    let program = match (sp, tp) {
        (Some(s), Some(t)) => {
            if t.op_count().total() < s.op_count().total() {
                selection.chosen = Lowering::Taylor;
                t
            } else {
                s
            }
        }
        (Some(s), None) => s,
        (None, Some(t)) => {
            selection.chosen = Lowering::Taylor;
            t
        }
        (None, None) => unreachable!("auto always has the symbolic or the Taylor-mode law"),
    };
    Ok((program, selection))
}

/// A target language.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Target {
    /// C99: `NAME.h` + `NAME.c`, or one header of `static inline` functions.
    C,
    /// Rust: one file with `pub mod NAME`.
    Rust,
    /// Python 3, standard library only.
    Python,
    /// MATLAB / GNU Octave function files.
    Matlab,
    /// A ROS 2 (rclcpp, ament_cmake) package `NAME_controller`.
    Ros2,
}

impl Target {
    /// Every target, in CLI order.
    pub const ALL: [Target; 5] = [
        Target::C,
        Target::Rust,
        Target::Python,
        Target::Matlab,
        Target::Ros2,
    ];

    /// The name used on the command line and in template folders (`c`, `rust`, …).
    pub fn name(self) -> &'static str {
        match self {
            Target::C => "c",
            Target::Rust => "rust",
            Target::Python => "python",
            Target::Matlab => "matlab",
            Target::Ros2 => "ros2",
        }
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A target name that is not one of [`Target::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown target `{0}`, expected one of c, rust, python, matlab, ros2")]
pub struct UnknownTarget(pub String);

impl FromStr for Target {
    type Err = UnknownTarget;
    fn from_str(s: &str) -> Result<Target, UnknownTarget> {
        Target::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| UnknownTarget(s.to_string()))
    }
}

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
    /// Emit one self-contained file for standard output (C: a header of `static inline`
    /// functions; MATLAB: the three functions one after another; not possible for ROS 2).
    pub single_file: bool,
    /// Which construction of the control law to emit (default: the cheaper one).
    pub lowering: Lowering,
}

/// One generated file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GeneratedFile {
    /// The path relative to the output folder.
    pub path: PathBuf,
    /// The file's text.
    pub contents: String,
}

/// Everything that can go wrong while generating or writing code.
#[derive(Debug, thiserror::Error)]
pub enum CodegenError {
    /// An output mentions a symbol that is not an argument of the generated function.
    #[error("the {function} mentions `{symbol}`, which is not one of its inputs")]
    UnknownSymbol {
        /// `control law` or `plant dynamics`.
        function: &'static str,
        /// The symbol's name.
        symbol: String,
    },
    /// The option combination is not available for the target.
    #[error("{what} is not available for the {target} target{}", hint.as_ref().map(|h| format!("\n  hint: {h}")).unwrap_or_default())]
    Unsupported {
        /// The target.
        target: Target,
        /// What was asked for.
        what: String,
        /// What to do instead.
        hint: Option<String>,
    },
    /// The input is inconsistent (for instance a dynamics list of the wrong length).
    #[error("invalid code generation input: {0}")]
    Input(String),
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
    /// The requested lowering of the control law has no law to lower.
    #[error("the {lowering} lowering is not available: {reason}")]
    LoweringUnavailable {
        /// What was asked for.
        lowering: Lowering,
        /// Why it is not available.
        reason: String,
    },
    /// An output file could not be written.
    #[error("{}: cannot write the file: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
}

impl From<CodegenError> for crate::Error {
    fn from(e: CodegenError) -> crate::Error {
        match e {
            CodegenError::Write { path, source } => crate::Error::Write { file: path, source },
            CodegenError::ReadTemplate { path, source } => {
                crate::Error::Read { file: path, source }
            }
            CodegenError::Unsupported { target, what, hint } => crate::Error::Invalid {
                location: crate::Location::default(),
                message: format!("{what} is not available for the {target} target"),
                hint,
            },
            CodegenError::Template { template, message } => crate::Error::Invalid {
                location: crate::Location::file(&template),
                message,
                hint: None,
            },
            CodegenError::LoweringUnavailable { lowering, reason } => crate::Error::Invalid {
                location: crate::Location::default(),
                message: format!("the {lowering} lowering is not available: {reason}"),
                hint: Some("--lowering auto emits whichever lowering exists".into()),
            },
            other => crate::Error::Internal(other.to_string()),
        }
    }
}

/// What an input slot of a generated function holds.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Slot {
    /// Time `t`.
    Time,
    /// State `x[i]`.
    State(usize),
    /// Reference derivative `yr[j]`.
    Reference(usize),
    /// The control input `u` (plant model only).
    Input,
    /// Parameter `i`, in file order.
    Param(usize),
    /// Gain `k_{i+1}`.
    Gain(usize),
}

/// The two lowered programs of a system, with what each input slot holds.
#[derive(Clone, Debug)]
pub struct Programs {
    /// The control law (one output).
    pub control: Program,
    /// What each input slot of `control` holds: `[t], x, [yr], parameters, gains`.
    pub control_slots: Vec<Slot>,
    /// The plant model (one output per state).
    pub dynamics: Program,
    /// What each input slot of `dynamics` holds: `[t], x, u, parameters`.
    pub dynamics_slots: Vec<Slot>,
    /// Which lowering of the control law `control` is, and why.
    pub selection: Selection,
}

/// Statements never get wider than this (estimated), so every target's lines stay within
/// PEP 8's 79 and rustfmt's 100 columns.
const MAX_STATEMENT_WIDTH: usize = 60;

/// Lowers the law (with [`Lowering::Auto`]) and the plant model: the programs
/// [`generate`] prints and the simulation evaluates.
///
/// # Errors
/// [`CodegenError::UnknownSymbol`] when an expression mentions a symbol that is not an
/// input of its function, [`CodegenError::Input`] when `dynamics` does not have one entry
/// per state.
pub fn lower_input(input: &CodegenInput) -> Result<Programs, CodegenError> {
    lower_input_with(input, Lowering::Auto)
}

/// [`lower_input`] with an explicit choice of the control law's lowering
/// ([`lower_control`]).
///
/// # Errors
/// As [`lower_input`], and [`CodegenError::LoweringUnavailable`] when the forced lowering
/// has no law.
pub fn lower_input_with(
    input: &CodegenInput,
    lowering: Lowering,
) -> Result<Programs, CodegenError> {
    let n = input.states.len();
    if input.dynamics.len() != n {
        return Err(CodegenError::Input(format!(
            "{} dynamics for {} states",
            input.dynamics.len(),
            n
        )));
    }
    if !input.dynamics_expanded.is_empty() && input.dynamics_expanded.len() != n {
        return Err(CodegenError::Input(format!(
            "{} expanded dynamics for {} states",
            input.dynamics_expanded.len(),
            n
        )));
    }
    if input.gains.len() != n {
        return Err(CodegenError::Input(format!(
            "{} gains for {} states",
            input.gains.len(),
            n
        )));
    }
    if let Some(r) = &input.reference {
        if r.len() != n + 1 {
            return Err(CodegenError::Input(format!(
                "{} reference symbols for {} states",
                r.len(),
                n
            )));
        }
    }
    let mut control_slots = Vec::new();
    let mut dynamics_slots = Vec::new();
    if input.time.is_some() {
        control_slots.push(Slot::Time);
        dynamics_slots.push(Slot::Time);
    }
    for i in 0..n {
        control_slots.push(Slot::State(i));
        dynamics_slots.push(Slot::State(i));
    }
    if let Some(r) = &input.reference {
        control_slots.extend((0..r.len()).map(Slot::Reference));
    }
    dynamics_slots.push(Slot::Input);
    for i in 0..input.parameters.len() {
        control_slots.push(Slot::Param(i));
        dynamics_slots.push(Slot::Param(i));
    }
    control_slots.extend((0..n).map(Slot::Gain));

    let widths =
        |slots: &[Slot]| -> Vec<usize> { slots.iter().map(|s| slot_width(input, *s)).collect() };
    let syms =
        |slots: &[Slot]| -> Vec<SymId> { slots.iter().map(|s| slot_symbol(input, *s)).collect() };
    let unknown = |function: &'static str| {
        move |e: lower::LowerError| match e {
            lower::LowerError::UnknownSymbol { name } => CodegenError::UnknownSymbol {
                function,
                symbol: name,
            },
        }
    };

    let (control, selection) = lower_control(
        input.pool,
        &syms(&control_slots),
        &ControlForms {
            control: input.control,
            expanded: input.control_expanded,
            taylor: input.control_taylor,
            symbolic_unavailable: input.symbolic_unavailable.as_deref(),
        },
        lowering,
        &LowerOptions {
            max_width: Some(MAX_STATEMENT_WIDTH),
            input_widths: widths(&control_slots),
        },
    )?;
    let outputs: Vec<Output> = input
        .dynamics
        .iter()
        .enumerate()
        .map(|(i, &f)| Output {
            factored: f,
            expanded: input.dynamics_expanded.get(i).copied().flatten(),
        })
        .collect();
    let dynamics = lower::lower_with(
        input.pool,
        &syms(&dynamics_slots),
        &outputs,
        &LowerOptions {
            max_width: Some(MAX_STATEMENT_WIDTH),
            input_widths: widths(&dynamics_slots),
        },
    )
    .map_err(unknown("plant dynamics"))?;
    Ok(Programs {
        control,
        control_slots,
        dynamics,
        dynamics_slots,
        selection,
    })
}

fn slot_symbol(input: &CodegenInput, slot: Slot) -> SymId {
    match slot {
        Slot::Time => input.time.expect("time slot only with a time symbol"),
        Slot::State(i) => input.states[i].1,
        Slot::Reference(j) => input
            .reference
            .as_ref()
            .expect("reference slot only with a reference")[j],
        Slot::Input => input.input.1,
        Slot::Param(i) => input.parameters[i].1,
        Slot::Gain(i) => input.gains[i].1,
    }
}

/// The widest spelling of a slot over every target, for the statement-width estimate.
fn slot_width(input: &CodegenInput, slot: Slot) -> usize {
    let widest = |name: &str| {
        Target::ALL
            .iter()
            .map(|t| ident::sanitize(*t, name).len())
            .max()
            .unwrap_or(0)
    };
    match slot {
        Slot::Time | Slot::Input => 1,
        Slot::State(i) => widest(&input.states[i].0),
        Slot::Reference(_) => 6,
        // `p["name"]`
        Slot::Param(i) => widest(&input.parameters[i].0) + 5,
        Slot::Gain(i) => widest(&input.gains[i].0) + 5,
    }
}

/// Generates the sources of `target`.
///
/// # Errors
/// [`CodegenError::Unsupported`] for options the target does not have (`f32` outside C
/// and Rust, standard-output mode for ROS 2), [`CodegenError::UnknownSymbol`] for an
/// expression over a symbol that is not an input of its function, and template errors
/// (only possible with [`Options::templates_dir`]).
pub fn generate(
    input: &CodegenInput,
    target: Target,
    opts: &Options,
) -> Result<Vec<GeneratedFile>, CodegenError> {
    if opts.float == Float::F32 && !matches!(target, Target::C | Target::Rust) {
        return Err(CodegenError::Unsupported {
            target,
            what: "single precision (--float f32)".into(),
            hint: Some(
                "f32 is for the c and rust targets; this target computes in double precision"
                    .into(),
            ),
        });
    }
    if opts.single_file && target == Target::Ros2 {
        return Err(CodegenError::Unsupported {
            target,
            what: "writing to standard output".into(),
            hint: Some("a ROS 2 package is a folder of files: pass -o DIR".into()),
        });
    }
    let programs = lower_input_with(input, opts.lowering)?;
    let model = Model { input, programs };
    let tera = templates::engine(opts.templates_dir.as_deref())?;
    let jobs = match target {
        Target::C => c::files(&model, opts),
        Target::Rust => rust::files(&model, opts),
        Target::Python => python::files(&model, opts),
        Target::Matlab => matlab::files(&model, opts),
        Target::Ros2 => ros2::files(&model, opts),
    };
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
                job_comment(target),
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

fn job_comment(target: Target) -> &'static str {
    match target {
        Target::C | Target::Rust | Target::Ros2 => "//",
        Target::Python => "#",
        Target::Matlab => "%",
    }
}

/// One file to render.
struct Job {
    template: &'static str,
    path: String,
    context: tera::Context,
}

/// The input with its lowered programs: what every back end starts from.
struct Model<'a> {
    input: &'a CodegenInput<'a>,
    programs: Programs,
}

impl Model<'_> {
    fn n(&self) -> usize {
        self.input.states.len()
    }

    fn has_time(&self) -> bool {
        self.input.time.is_some()
    }

    fn has_reference(&self) -> bool {
        self.input.reference.is_some()
    }

    /// The preamble lines (without comment markers), shared by every file.
    fn preamble(&self) -> Vec<String> {
        let i = self.input;
        let marker = format!(
            "@generated by baclns-codegen from {} — do not edit",
            i.source_file
        );
        let mut lines = if marker.chars().count() <= PREAMBLE_WIDTH {
            vec![marker]
        } else {
            // Too long for one line: the file name stays on the marker line.
            vec![
                format!("@generated by baclns-codegen from {}", i.source_file),
                "— do not edit".to_string(),
            ]
        };
        lines.push(String::new());
        match self.description() {
            Some(d) => lines.extend(wrap(
                &format!("System: {} — {}", i.name, d),
                PREAMBLE_WIDTH,
                "  ",
            )),
            None => lines.push(format!("System: {}", i.name)),
        }
        lines.push(format!("Method: {}", i.method));
        lines.extend(wrap(
            &format!("Law: {}", one_line(&i.law_text)),
            PREAMBLE_WIDTH,
            "     ",
        ));
        lines.extend(wrap(
            &format!("Lowering: {}", one_line(&self.programs.selection.reason())),
            PREAMBLE_WIDTH,
            "  ",
        ));
        lines.push("Operation counts (add/sub, mul, div, function calls):".to_string());
        lines.push(format!("  control   {}", self.programs.control.op_count()));
        lines.push(format!("  dynamics  {}", self.programs.dynamics.op_count()));
        lines
    }

    /// The description on one line, safe in any comment.
    fn description(&self) -> Option<String> {
        self.input
            .description
            .as_deref()
            .map(one_line)
            .filter(|d| !d.is_empty())
    }

    /// `theta, omega` as a list for docs.
    fn state_list(&self) -> String {
        self.input
            .states
            .iter()
            .map(|s| s.0.as_str())
            .collect::<Vec<_>>()
            .join(", ")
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
        // A word longer than a line: break it after an operator or comma if possible.
        let room = width.saturating_sub(prefix_len).max(8);
        let chars: Vec<char> = word.chars().collect();
        let cut = (1..room.min(chars.len()))
            .rev()
            .find(|&k| matches!(chars[k - 1], '*' | '/' | '+' | '-' | ',' | '(' | '^'))
            .unwrap_or(room.min(chars.len()));
        lines.push(chars[..cut].iter().collect());
        let rest: String = chars[cut..].iter().collect();
        if !rest.is_empty() {
            words.push(rest);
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

/// How a language spells expressions and statements.
trait Lang {
    /// A program input (an unpacked state, `p->m`, `t`, `yr[0]`, …).
    fn leaf(&self, slot: Slot) -> String;
    /// The name of temporary `k`.
    fn temp(&self, k: usize) -> String {
        format!("_tmp{k}")
    }
    /// A constant.
    fn literal(&self, v: f64) -> String;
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
                if lower::needs_parens(&op, &p.node(o), right) {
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
struct Body {
    /// `Total ops: 23 (…)`
    ops: String,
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
    uses: Uses,
}

#[derive(Serialize, Clone, Copy, Debug, Default)]
struct Uses {
    x: bool,
    p: bool,
    t: bool,
    yr: bool,
    u: bool,
}

/// Prints a program's statements in `lang`.
fn body(
    p: &Program,
    slots: &[Slot],
    lang: &dyn Lang,
    control: bool,
    state_names: &[String],
    output_names: &[String],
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
            Slot::Param(_) | Slot::Gain(_) => uses.p = true,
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
            lang.store(i, control, &e)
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
        forms,
        loads,
        temps_header: format!("Intermediate terms ({})", p.temps().len()),
        temps,
        outputs,
        uses,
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

/// The shortest round-trip spelling of `v` with a decimal point or exponent (`1.0`,
/// `0.1`, `6.02e23`), as an `f64` or, for `f32`, rounded to single precision.
fn float_digits(v: f64, float: Float) -> String {
    match float {
        Float::F64 => format!("{v:?}"),
        Float::F32 => format!("{:?}", v as f32),
    }
}

/// The common state of the backends: the input's names in one target.
struct Names {
    states: Vec<String>,
    params: Vec<String>,
    gains: Vec<String>,
}

impl Names {
    fn new(target: Target, input: &CodegenInput) -> Names {
        let mut namer = ident::Namer::new(target);
        let states = input.states.iter().map(|s| namer.name(&s.0)).collect();
        let params = input.parameters.iter().map(|s| namer.name(&s.0)).collect();
        let gains = input.gains.iter().map(|s| namer.name(&s.0)).collect();
        Names {
            states,
            params,
            gains,
        }
    }

    fn fields(&self, input: &CodegenInput, literal: impl Fn(f64) -> String) -> Vec<Field> {
        let params = input
            .parameters
            .iter()
            .zip(&self.params)
            .map(|(p, id)| Field {
                name: p.0.clone(),
                ident: id.clone(),
                value: literal(p.2),
                kind: "parameter",
                description: format!("parameter {} of the model (nominal {:?})", p.0, p.2),
            });
        let gains = input.gains.iter().zip(&self.gains).map(|(g, id)| Field {
            name: g.0.clone(),
            ident: id.clone(),
            value: literal(g.2),
            kind: "gain",
            description: format!(
                "gain {} of the control law, positive (nominal {:?})",
                g.0, g.2
            ),
        });
        params.chain(gains).collect()
    }

    /// The struct field (or dict key) of a parameter or gain slot.
    fn field(&self, slot: Slot) -> &str {
        match slot {
            Slot::Param(i) => &self.params[i],
            Slot::Gain(i) => &self.gains[i],
            _ => unreachable!("only parameters and gains are fields"),
        }
    }
}

/// The output names used in form-choice comments: the input for the law, `d(x)/dt`.
fn output_names(m: &Model) -> (Vec<String>, Vec<String>) {
    let control = vec![m.input.input.0.clone()];
    let dynamics = m
        .input
        .states
        .iter()
        .map(|s| format!("d{}/dt", s.0))
        .collect();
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
        i.method, i.input.0, x
    )];
    doc.push(String::new());
    doc.push(format!("{x} = [{}]", m.state_list()));
    if m.has_time() {
        doc.push("t: time".into());
    }
    if let Some(yr) = yr {
        doc.push(format!(
            "{yr}: the reference and its first {} time derivatives",
            m.n()
        ));
    }
    doc
}

/// The doc lines of the dynamics function, shared by the targets.
fn dynamics_doc(m: &Model, x: &str) -> Vec<String> {
    let mut doc = vec![format!(
        "The plant model: the state derivative at state {x} and input u."
    )];
    doc.push(String::new());
    doc.push(format!(
        "{x} = [{}], u = {}",
        m.state_list(),
        m.input.input.0
    ));
    if m.has_time() {
        doc.push("t: time".into());
    }
    doc
}
