//! The bridge from a validated [`System`] and its derived [`Law`] to [`CodegenInput`].

use super::CodegenInput;
use crate::design::Law;
use crate::report;
use crate::system::{Reference, System};

/// Longest law text copied into the header comment of generated files; longer laws are
/// described instead (the code below the comment is the law).
pub const HEADER_LAW_MAX_CHARS: usize = 1_500;

/// Bound on the expanded form of a plant equation offered to the lowering.
const DYNAMICS_EXPANSION_MAX_TERMS: usize = 200;

impl<'a> CodegenInput<'a> {
    /// Everything the back ends need from a system and its law.
    ///
    /// The law is offered in both its factored (DAG) and expanded forms, and so is every plant
    /// equation, so the lowering can emit whichever costs fewer operations. `t` becomes an
    /// argument when the law or the plant depends on it; an external reference adds `yr`.
    pub fn from_law(sys: &'a mut System, law: &Law) -> CodegenInput<'a> {
        let dynamics_expanded: Vec<_> = sys
            .dynamics
            .clone()
            .into_iter()
            .map(|d| {
                sys.pool
                    .expand_bounded(d, DYNAMICS_EXPANSION_MAX_TERMS)
                    .ok()
                    .filter(|&e| e != d)
            })
            .collect();
        let sys: &'a System = sys;
        let t = sys.time;
        let uses_time = sys.pool.depends_on(law.control, t)
            || sys.dynamics.iter().any(|&d| sys.pool.depends_on(d, t));
        let law_text = match report::control_text(sys, law) {
            Some(text) if text.len() <= HEADER_LAW_MAX_CHARS => format!("{} = {text}", sys.input.name),
            _ => format!(
                "{} = (a {}-node expression DAG, too long to repeat here; `baclns-codegen law {}` prints it where printable)",
                sys.input.name,
                sys.pool.dag_size(&[law.control]),
                sys.file.display()
            ),
        };
        CodegenInput {
            pool: &sys.pool,
            name: sys.name.clone(),
            description: sys.description.clone(),
            source_file: sys.file.display().to_string(),
            method: law.method.name().to_string(),
            law_text,
            states: sys.states.iter().map(|s| (s.name.clone(), s.sym)).collect(),
            input: (sys.input.name.clone(), sys.input.sym),
            parameters: sys
                .parameters
                .iter()
                .map(|p| (p.name.clone(), p.sym, p.value))
                .collect(),
            gains: sys
                .gains
                .iter()
                .map(|g| (g.name.clone(), g.sym, g.value))
                .collect(),
            time: uses_time.then_some(t),
            reference: match &sys.reference {
                Reference::External { yr } => Some(yr.clone()),
                Reference::Expr(_) => None,
            },
            control: law.control,
            control_expanded: law.control_normal,
            dynamics: sys.dynamics.clone(),
            dynamics_expanded,
        }
    }
}
