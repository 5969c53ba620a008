//! Which construction of the control law a program computes: the symbolic recursion's
//! DAG or the Taylor-mode one, and the choice between them.

use std::fmt;
use std::str::FromStr;

use super::{lower, Latency, Output, Program, ProgramError};
use crate::expr::{ExprId, Pool, SymId};

/// Which construction of the control law the generated code (and the simulation)
/// evaluates.
///
/// Both compute the same function: the symbolic recursion differentiates the DAG of each
/// virtual control (its size grows geometrically with the number of states), the
/// Taylor-mode construction carries truncated Taylor series along the flow (its size grows
/// like `n³`).
///
/// It parses from `auto`, `symbolic` and `taylor` ([`FromStr`]).
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug, Default)]
pub enum Construction {
    /// Lower both and emit the one the [latency model](super::Latency) estimates faster
    /// (then the one with fewer operations, then the symbolic one).
    #[default]
    Auto,
    /// The symbolic law: its factored DAG or its expanded normal form, whichever is cheaper.
    Symbolic,
    /// The Taylor-mode DAG.
    Taylor,
}

impl Construction {
    /// Every choice, in command-line order.
    pub const ALL: [Construction; 3] = [
        Construction::Auto,
        Construction::Symbolic,
        Construction::Taylor,
    ];

    /// The name (`auto`, `symbolic`, `taylor`).
    pub fn name(self) -> &'static str {
        match self {
            Construction::Auto => "auto",
            Construction::Symbolic => "symbolic",
            Construction::Taylor => "taylor",
        }
    }
}

impl fmt::Display for Construction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A construction name that is not one of [`Construction::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown construction `{0}`, expected one of auto, symbolic, taylor")]
pub struct UnknownConstruction(pub String);

impl FromStr for Construction {
    type Err = UnknownConstruction;
    fn from_str(s: &str) -> Result<Construction, UnknownConstruction> {
        Construction::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| UnknownConstruction(s.to_string()))
    }
}

/// Which construction of the control law a program holds, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Selection {
    /// What was asked for.
    pub requested: Construction,
    /// What was emitted: [`Construction::Symbolic`] or [`Construction::Taylor`], never
    /// `Auto`.
    pub chosen: Construction,
    /// Total operations of the symbolic program, when it was lowered.
    pub symbolic_ops: Option<usize>,
    /// Total operations of the Taylor-mode program, when it was lowered.
    pub taylor_ops: Option<usize>,
    /// The latency model's figures of the symbolic program, when it was lowered.
    pub symbolic_latency: Option<Latency>,
    /// The latency model's figures of the Taylor-mode program, when it was lowered.
    pub taylor_latency: Option<Latency>,
    /// Why there is no symbolic law, when there is none.
    pub symbolic_unavailable: Option<String>,
}

impl Selection {
    /// One line saying which construction was emitted and why, e.g.
    /// `taylor: 812 ops, critical path 40 (~420 cycles) vs symbolic 4007 ops, critical path 75 (~2010 cycles)`.
    pub fn reason(&self) -> String {
        let figures = |o: Option<usize>, l: Option<Latency>| {
            let ops = o.map_or_else(|| "?".to_string(), |o| o.to_string());
            match l {
                Some(l) => format!(
                    "{ops} ops, critical path {} (~{} cycles)",
                    l.critical_path,
                    l.cycles()
                ),
                None => format!("{ops} ops"),
            }
        };
        let symbolic = (self.symbolic_ops, self.symbolic_latency);
        let taylor = (self.taylor_ops, self.taylor_latency);
        let (mine, other_name, other) = match self.chosen {
            Construction::Taylor => (taylor, "symbolic", symbolic),
            _ => (symbolic, "taylor", taylor),
        };
        let head = format!("{}: {}", self.chosen, figures(mine.0, mine.1));
        if self.requested != Construction::Auto {
            return format!("{head} (requested)");
        }
        match (other.0, &self.symbolic_unavailable) {
            (_, Some(why)) => format!("{head} (no symbolic law: {why})"),
            (Some(_), None) if other == mine => {
                format!("{head}, {other_name} {} (tie)", figures(other.0, other.1))
            }
            (Some(_), None) => format!("{head} vs {other_name} {}", figures(other.0, other.1)),
            (None, None) => format!("{head} (no Taylor-mode law for this input)"),
        }
    }
}

/// The forms of a control law offered to [`lower_control`].
#[derive(Clone, Copy, Debug)]
pub struct ControlForms<'s> {
    /// The law as derived.
    pub control: ExprId,
    /// Its expanded normal form, when it was computed.
    pub expanded: Option<ExprId>,
    /// The Taylor-mode DAG, when it was built.
    pub taylor: Option<ExprId>,
    /// Why `control` is not symbolic (then it is the Taylor-mode DAG itself).
    pub symbolic_unavailable: Option<&'s str>,
}

/// Lowers the control law as `construction` asks: with [`Construction::Auto`], both the
/// symbolic law (factored or expanded, whichever is cheaper) and the Taylor-mode DAG,
/// keeping the one the [latency model](super::Latency) estimates faster (then the one with
/// fewer operations, then the symbolic one).
///
/// # Errors
/// [`ProgramError::UnknownSymbol`] when the law mentions a symbol that is not in `inputs`;
/// [`ProgramError::ConstructionUnavailable`] when a requested construction has no law.
pub fn lower_control(
    pool: &Pool,
    inputs: &[SymId],
    forms: &ControlForms,
    construction: Construction,
) -> Result<(Program, Selection), ProgramError> {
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
    let lower_one =
        |out: Output| lower(pool, inputs, &[out]).map_err(|e| e.in_function("control law"));
    let mut selection = Selection {
        requested: construction,
        chosen: Construction::Symbolic,
        symbolic_ops: None,
        taylor_ops: None,
        symbolic_latency: None,
        taylor_latency: None,
        symbolic_unavailable: forms.symbolic_unavailable.map(str::to_string),
    };
    let unavailable = |reason: String| ProgramError::ConstructionUnavailable {
        construction,
        reason,
    };
    let want_symbolic = matches!(construction, Construction::Auto | Construction::Symbolic);
    let want_taylor = matches!(construction, Construction::Auto | Construction::Taylor);
    let sp = match symbolic {
        Some(out) if want_symbolic => Some(lower_one(out)?),
        None if construction == Construction::Symbolic => {
            return Err(unavailable(format!(
                "there is no symbolic law ({})",
                forms.symbolic_unavailable.unwrap_or("not derived")
            )))
        }
        _ => None,
    };
    let tp = match taylor {
        Some(t) if want_taylor => Some(lower_one(Output::from(t))?),
        None if construction == Construction::Taylor => {
            return Err(unavailable(
                "no Taylor-mode law was constructed for this input".into(),
            ))
        }
        _ => None,
    };
    selection.symbolic_ops = sp.as_ref().map(|p| p.op_count().total());
    selection.taylor_ops = tp.as_ref().map(|p| p.op_count().total());
    selection.symbolic_latency = sp.as_ref().map(Program::latency);
    selection.taylor_latency = tp.as_ref().map(Program::latency);
    // The latency model's estimate decides, then the operation count; the symbolic
    // program on a tie.
    let rank = |p: &Program| (p.latency().cycles(), p.op_count().total());
    let program = match (sp, tp) {
        (Some(s), Some(t)) => {
            if rank(&t) < rank(&s) {
                selection.chosen = Construction::Taylor;
                t
            } else {
                s
            }
        }
        (Some(s), None) => s,
        (None, Some(t)) => {
            selection.chosen = Construction::Taylor;
            t
        }
        (None, None) => unreachable!("auto always has the symbolic or the Taylor-mode law"),
    };
    Ok((program, selection))
}
