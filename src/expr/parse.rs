//! The system-file expression grammar → [`Pool`](super::Pool). (Being written.)

use super::{ExprId, Pool};

/// A syntax error with the 1-based character column where it was detected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based character column in the source string.
    pub column: usize,
    /// What is wrong, lowercase, no trailing period.
    pub message: String,
}

/// One occurrence of an identifier in the source (symbols only, not function names).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ident {
    /// The identifier as written.
    pub name: String,
    /// 1-based character column of its first character.
    pub column: usize,
}

/// A parsed expression with the identifiers it mentions, in source order.
#[derive(Debug, Clone)]
pub struct Parsed {
    /// The canonical expression.
    pub id: ExprId,
    /// Every identifier occurrence (not function names, not `pi`/`e`), in source order.
    pub idents: Vec<Ident>,
}

/// Parses `src`.
pub fn parse(pool: &mut Pool, src: &str) -> Result<ExprId, ParseError> {
    parse_spanned(pool, src).map(|p| p.id)
}

/// Parses `src`, also reporting where each identifier occurs.
pub fn parse_spanned(_pool: &mut Pool, _src: &str) -> Result<Parsed, ParseError> {
    Err(ParseError { column: 1, message: "parser not written yet".into() })
}
