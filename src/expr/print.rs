//! Printing in the system-file grammar and in LaTeX. (Being written.)

use super::{ExprId, Pool};

/// `id` in the system-file grammar; parses back to the same node.
pub fn to_string(pool: &Pool, id: ExprId) -> String {
    format!("{:?}", pool[id])
}

/// `id` as LaTeX math.
pub fn to_latex(pool: &Pool, id: ExprId) -> String {
    format!("{:?}", pool[id])
}
