//! The straight-line program layer: a law and its plant as programs of binary operations
//! and calls over `f64`, with common subexpressions computed once.
//!
//! It depends on the expression arena only. Its pieces:
//!
//! - [`lower`] turns canonical expressions of a [`Pool`](crate::expr::Pool) into a
//!   [`Program`] (the rules are in the [`lower`](self::lower()) docs);
//! - [`Fun`] is the table of the functions a program calls, with their `f64` semantics;
//! - [`Tape`] evaluates a program fast (the simulation's evaluator);
//! - [`precedence`], [`needs_parens`] and [`Program::split_wide`] are the print layout
//!   every back end follows;
//! - [`Construction`] and [`lower_control`] choose between the symbolic and the
//!   Taylor-mode construction of the law;
//! - [`ReferenceFilter`] is the exact zero-order-hold step of the reference filter;
//! - [`lower_law`] lowers a whole [`LawSpec`] into the owned [`Lowered`] value that code
//!   generation prints and the simulation runs, with the one definition of the input-slot
//!   order ([`Slot`]).

mod construction;
mod filter;
mod fun;
mod ir;
mod law;
mod layout;
mod lower;
mod tape;

/// The grammar's functions, which [`Fun::Func`] wraps.
pub use crate::expr::Func;
pub use construction::{lower_control, Construction, ControlForms, Selection, UnknownConstruction};
pub use filter::ReferenceFilter;
pub use fun::Fun;
pub use ir::{BinOp, Choice, Form, Op, OpCount, Output, Program};
pub use law::{
    clamp, lower_law, AdaptationSpec, Constant, LawSpec, Lowered, LoweredAdaptation, Slot,
};
pub use layout::{needs_parens, precedence};
pub use lower::{lower, MAX_POWER};
pub use tape::Tape;

/// Why a law could not be lowered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProgramError {
    /// An expression mentions a symbol that is not an input of its function.
    #[error("the {function} mentions `{symbol}`, which is not one of its inputs")]
    UnknownSymbol {
        /// The function being lowered (`control law`, `plant dynamics`, …).
        function: &'static str,
        /// The symbol's name.
        symbol: String,
    },
    /// The requested construction of the control law has no law to lower.
    #[error("the {construction} construction of the law is not available: {reason}")]
    ConstructionUnavailable {
        /// What was asked for.
        construction: Construction,
        /// Why it is not available.
        reason: String,
    },
    /// A constant of a lowered function is not a finite `f64` (`1e200*1e200` made by the
    /// design's exact arithmetic), or is not 0 but rounds to 0: the generated code would
    /// compute with `inf`, `NaN` or a lost term.
    #[error("the {function} needs the constant {value}, which {problem}")]
    Constant {
        /// The function being lowered (`control law`, `plant dynamics`, …).
        function: String,
        /// The system-file key the constant belongs to (`dynamics.x2`, `dynamics` when
        /// it comes from the design as a whole).
        key: String,
        /// The constant as printed.
        value: String,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// The lists of a [`LawSpec`] do not fit together (for instance a dynamics list of
    /// the wrong length).
    #[error("invalid law to lower: {0}")]
    Input(String),
}

impl ProgramError {
    /// The error with the function it arose in named.
    fn in_function(self, function: &'static str) -> ProgramError {
        match self {
            ProgramError::UnknownSymbol { symbol, .. } => {
                ProgramError::UnknownSymbol { function, symbol }
            }
            ProgramError::Constant {
                value,
                problem,
                key,
                ..
            } => ProgramError::Constant {
                function: function.to_string(),
                key,
                value,
                problem,
            },
            other => other,
        }
    }
}
