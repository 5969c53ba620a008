//! The law's expressions printed in the system-file grammar, where they are small enough
//! to print: what the header of generated files, the reports and the dataset rows show.

use crate::design::structure::state_names;
use crate::design::Law;
use crate::expr::print::{to_latex, to_string};
use crate::expr::{ExprId, Pool};
use crate::system::{Method, System};

/// Largest tree size (nodes counted at every use) printed as one expression.
pub const PRINT_MAX_TREE: usize = 200_000;

/// The law printed as one expression: the normal form when it was computed, else the
/// factored DAG written out as a tree when that stays below [`PRINT_MAX_TREE`] nodes.
pub fn control_text(sys: &System, law: &Law) -> Option<String> {
    expr_text(sys, law.control_expanded.unwrap_or(law.control))
}

/// `id` printed in the system-file grammar, unless it is too large ([`PRINT_MAX_TREE`]).
pub fn expr_text(sys: &System, id: ExprId) -> Option<String> {
    printed(sys, id, to_string)
}

/// `id` in LaTeX, unless it is too large ([`PRINT_MAX_TREE`]).
pub fn expr_latex(sys: &System, id: ExprId) -> Option<String> {
    printed(sys, id, to_latex)
}

/// `id` written by `print`, unless writing the DAG out as a tree passes [`PRINT_MAX_TREE`]
/// nodes (shared subexpressions are repeated at every use, which can be exponential).
fn printed(sys: &System, id: ExprId, print: fn(&Pool, ExprId) -> String) -> Option<String> {
    (sys.pool.tree_size(id, PRINT_MAX_TREE + 1) <= PRINT_MAX_TREE).then(|| print(&sys.pool, id))
}

/// The error coordinates as `x_i - (α_{i-1})` (or `x_1 - (y_r)`), keeping the recursion visible
/// (the `errors` field of `law --format json`).
pub fn error_texts(sys: &System, law: &Law) -> Vec<Option<String>> {
    let n = sys.n();
    let names = state_names(sys, &law.chain.order);
    (0..n)
        .map(|i| match (law.method, i) {
            (Method::Backstepping | Method::Adaptive, 0) => {
                let r = law.reference_derivatives[0];
                if sys.pool.is_zero(r) {
                    Some(names[0].to_string())
                } else {
                    expr_text(sys, r).map(|r| format!("{} - ({r})", names[0]))
                }
            }
            (Method::Baclns, 0) => Some(names[0].to_string()),
            (_, _) => {
                let a = law.virtual_controls[i - 1];
                expr_text(sys, a).map(|a| format!("{} - ({a})", names[i]))
            }
        })
        .collect()
}
