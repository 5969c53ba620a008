//! The system-file expression grammar → [`Pool`].
//!
//! ```text
//! expr    := term (('+' | '-') term)*            left-associative
//! term    := unary (('*' | '/') unary)*          left-associative
//! unary   := ('-' | '+') unary | power
//! power   := atom (('^' | '**') unary)?          right-associative: 2^3^2 = 2^(3^2), 2^-1 is allowed
//! atom    := number | identifier | '(' expr ')' | function '(' expr (',' expr)* ')'
//! number  := digits ['.' digits] [('e' | 'E') ['+' | '-'] digits]   also '.5' and '5.'
//! ```
//!
//! So `-x^2` is `-(x^2)` and `-2*x` is `(-2)*x`. Decimal numbers become exact rationals
//! (`0.5` is `1/2`, `1e-3` is `1/1000`); the written exponent of a number is limited to
//! ±[`MAX_EXPONENT`]. `pi` and `e` are the constants; every other identifier is a
//! symbol and is reported, with its column, in [`Parsed::idents`].
//!
//! The parser is an operator-precedence (shunting-yard) loop over explicit stacks, so it
//! never recurses: nesting (parentheses, calls, unary signs and `^` chains) is limited to
//! [`MAX_DEPTH`] levels as a policy, not to protect the call stack. Chains of `+`/`-` and
//! `*`/`/` are gathered into one operand list and canonicalised once, so parsing is linear
//! in the length of the input even for sums of many distinct terms.

use std::fmt;

use num_bigint::BigInt;
use num_traits::Zero;

use super::{ExprId, Func, Pool, Rational};

/// The deepest nesting of parentheses, calls, unary signs and `^` chains the parser accepts.
pub const MAX_DEPTH: usize = 256;

/// The largest magnitude of the written exponent of a number (`1e1000` is accepted,
/// `1e1001` is not).
pub const MAX_EXPONENT: u32 = 1000;

/// A syntax error with the 1-based character column where it was detected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseError {
    /// 1-based character column in the source string.
    pub column: usize,
    /// What is wrong, lowercase, no trailing period.
    pub message: String,
}

impl ParseError {
    fn new(column: usize, message: impl Into<String>) -> ParseError {
        ParseError {
            column,
            message: message.into(),
        }
    }
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (column {})", self.message, self.column)
    }
}

impl std::error::Error for ParseError {}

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
    /// Every symbol-free subexpression as written (numbers, `pi`, `e`, and operators and
    /// calls whose operands are all symbol-free), with the 1-based character column where
    /// it starts, inner ones before the outer ones that contain them.
    pub constants: Vec<Spanned>,
    /// Every denominator written with `/`, with the column where it starts, in the order
    /// the parser finishes them (inner before outer).
    pub denominators: Vec<Spanned>,
}

/// A subexpression with the 1-based character column where it starts in the source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Spanned {
    /// The canonical expression.
    pub id: ExprId,
    /// 1-based character column of its first character.
    pub column: usize,
}

/// Parses `src` into `pool` and returns the canonical expression.
///
/// # Errors
/// A [`ParseError`] with the 1-based character column of the offending token when `src`
/// is not an expression of the grammar (see the [module docs](self)).
///
/// # Examples
/// ```
/// use baclns_codegen::internal::expr::{parse::parse, print::to_string, Pool};
/// let mut pool = Pool::new();
/// let id = parse(&mut pool, "2*x + 3*x").unwrap();
/// assert_eq!(to_string(&pool, id), "5*x");
/// assert_eq!(parse(&mut pool, "x*x").unwrap(), parse(&mut pool, "x^2").unwrap());
/// ```
pub fn parse(pool: &mut Pool, src: &str) -> Result<ExprId, ParseError> {
    parse_spanned(pool, src).map(|p| p.id)
}

/// Parses `src`, also reporting where each identifier occurs.
///
/// # Errors
/// As [`parse`].
///
/// # Examples
/// ```
/// use baclns_codegen::internal::expr::{parse::parse_spanned, Pool};
/// let mut pool = Pool::new();
/// let p = parse_spanned(&mut pool, "k1*sin(θ)").unwrap_err();
/// assert_eq!((p.column, p.message.as_str()), (8, "unexpected character 'θ'"));
/// let p = parse_spanned(&mut pool, "k1*sin(x) + pi").unwrap();
/// let names: Vec<_> = p.idents.iter().map(|i| (i.name.as_str(), i.column)).collect();
/// assert_eq!(names, [("k1", 1), ("x", 8)]);
/// ```
pub fn parse_spanned(pool: &mut Pool, src: &str) -> Result<Parsed, ParseError> {
    if src.trim().is_empty() {
        return Err(ParseError::new(1, "empty expression"));
    }
    Parser {
        pool,
        lexer: Lexer::new(src),
        ops: Vec::new(),
        op_cols: Vec::new(),
        vals: Vec::new(),
        meta: Vec::new(),
        depth: 0,
        idents: Vec::new(),
        constants: Vec::new(),
        denominators: Vec::new(),
    }
    .run()
}

impl Pool {
    /// Parses an expression of the system-file grammar into this pool; see [`parse`].
    ///
    /// # Errors
    /// As [`parse`].
    pub fn parse(&mut self, src: &str) -> Result<ExprId, ParseError> {
        parse(self, src)
    }
}

// ----- lexer ----------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Tok {
    Num,
    Ident,
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    LParen,
    RParen,
    Comma,
    End,
}

#[derive(Clone, Copy, Debug)]
struct Token<'a> {
    kind: Tok,
    /// The token as written (empty at the end of input).
    text: &'a str,
    /// 1-based character column of its first character.
    col: usize,
}

impl Token<'_> {
    /// The token for a message: `'x'`, `'**'` or `end of input`.
    fn describe(&self) -> String {
        match self.kind {
            Tok::End => "end of input".to_string(),
            _ => format!("'{}'", self.text),
        }
    }
}

struct Lexer<'a> {
    src: &'a str,
    /// Byte offset of the next character.
    pos: usize,
    /// 1-based character column of the next character.
    col: usize,
    peeked: Option<Token<'a>>,
}

fn is_ident_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_'
}

fn is_ident_continue(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

impl<'a> Lexer<'a> {
    fn new(src: &'a str) -> Lexer<'a> {
        Lexer {
            src,
            pos: 0,
            col: 1,
            peeked: None,
        }
    }

    fn peek_char(&self) -> Option<char> {
        self.src[self.pos..].chars().next()
    }

    fn peek_char_at(&self, n: usize) -> Option<char> {
        self.src[self.pos..].chars().nth(n)
    }

    fn bump(&mut self) {
        if let Some(c) = self.peek_char() {
            self.pos += c.len_utf8();
            self.col += 1;
        }
    }

    /// Skips ASCII digits (the only characters a number is made of besides `.eE+-`).
    fn digits(&mut self) -> usize {
        let mut n = 0;
        while self.peek_char().is_some_and(|c| c.is_ascii_digit()) {
            self.bump();
            n += 1;
        }
        n
    }

    fn peek(&mut self) -> Result<Token<'a>, ParseError> {
        if self.peeked.is_none() {
            self.peeked = Some(self.lex()?);
        }
        Ok(self.peeked.expect("just filled"))
    }

    fn next(&mut self) -> Result<Token<'a>, ParseError> {
        match self.peeked.take() {
            Some(t) => Ok(t),
            None => self.lex(),
        }
    }

    fn lex(&mut self) -> Result<Token<'a>, ParseError> {
        while self.peek_char().is_some_and(char::is_whitespace) {
            self.bump();
        }
        let (start, col) = (self.pos, self.col);
        let Some(c) = self.peek_char() else {
            return Ok(Token {
                kind: Tok::End,
                text: "",
                col,
            });
        };
        let kind = if c.is_ascii_digit()
            || (c == '.' && self.peek_char_at(1).is_some_and(|d| d.is_ascii_digit()))
        {
            self.number(start, col)?;
            Tok::Num
        } else if is_ident_start(c) {
            while self.peek_char().is_some_and(is_ident_continue) {
                self.bump();
            }
            Tok::Ident
        } else {
            self.bump();
            match c {
                '+' => Tok::Plus,
                '-' => Tok::Minus,
                '/' => Tok::Slash,
                '^' => Tok::Caret,
                '(' => Tok::LParen,
                ')' => Tok::RParen,
                ',' => Tok::Comma,
                '*' if self.peek_char() == Some('*') => {
                    self.bump();
                    Tok::Caret
                }
                '*' => Tok::Star,
                _ => return Err(ParseError::new(col, format!("unexpected character '{c}'"))),
            }
        };
        Ok(Token {
            kind,
            text: &self.src[start..self.pos],
            col,
        })
    }

    /// Scans a number starting at `start` (already known to begin with a digit or `.digit`).
    fn number(&mut self, start: usize, col: usize) -> Result<(), ParseError> {
        self.digits();
        if self.peek_char() == Some('.') {
            self.bump();
            self.digits();
        }
        if let Some('e' | 'E') = self.peek_char() {
            let sign = matches!(self.peek_char_at(1), Some('+' | '-'));
            let digit_at = if sign { 2 } else { 1 };
            if self
                .peek_char_at(digit_at)
                .is_some_and(|d| d.is_ascii_digit())
            {
                self.bump();
                if sign {
                    self.bump();
                }
                self.digits();
            } else if sign || !self.peek_char_at(1).is_some_and(is_ident_continue) {
                // `1e`, `1e+`, `1e)`: an exponent was started but has no digits. (`2ex` is
                // left to the parser: a number followed by an identifier.)
                self.bump();
                if sign {
                    self.bump();
                }
                return Err(ParseError::new(
                    col,
                    format!(
                        "malformed number '{}': the exponent has no digits",
                        &self.src[start..self.pos]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The exact value of a decimal numeral such as `2`, `0.5`, `.5`, `1e-3`, `6.02E23` or
/// `-2.5`. The one reading of decimals in the crate: the lexer's number tokens (unsigned, as
/// unary minus is an operator) and the shortest round-trip spelling of a TOML float (the
/// validation of parameter and gain values) both mean exactly the digits written.
///
/// # Errors
/// The message for an exponent beyond ±[`MAX_EXPONENT`] (or a fraction too long to scale).
pub(crate) fn decimal_value(text: &str) -> Result<Rational, String> {
    if let Some(magnitude) = text.strip_prefix('-') {
        return decimal_value(magnitude).map(|r| -r);
    }
    let (mantissa, exponent) = match text.find(['e', 'E']) {
        Some(i) => (&text[..i], Some(&text[i + 1..])),
        None => (text, None),
    };
    let (int_part, frac_part) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let mut exp: i64 = 0;
    if let Some(e) = exponent {
        let (negative, digits) = match e.as_bytes().first() {
            Some(b'-') => (true, &e[1..]),
            Some(b'+') => (false, &e[1..]),
            _ => (false, e),
        };
        let digits = digits.trim_start_matches('0');
        let magnitude = match digits.len() {
            0 => Some(0),
            1..=6 => digits.parse::<u32>().ok(),
            _ => None,
        };
        match magnitude {
            Some(m) if m <= MAX_EXPONENT => exp = if negative { -i64::from(m) } else { i64::from(m) },
            _ => {
                return Err(format!(
                    "number '{text}' is out of range: its exponent must be between -{MAX_EXPONENT} and {MAX_EXPONENT}"
                ))
            }
        }
    }
    let digits = format!("{int_part}{frac_part}");
    let digits = digits.trim_start_matches('0');
    let mant = decimal_digits(digits.as_bytes());
    if mant.is_zero() {
        return Ok(Rational::zero());
    }
    let scale =
        exp - i64::try_from(frac_part.len()).map_err(|_| format!("malformed number '{text}'"))?;
    let ten_to = |k: i64| -> BigInt {
        num_traits::pow(BigInt::from(10), usize::try_from(k).unwrap_or(usize::MAX))
    };
    Ok(if scale >= 0 {
        Rational::from_integer(mant * ten_to(scale))
    } else {
        Rational::new(mant, ten_to(-scale))
    })
}

/// The integer written with the ASCII digits `d`, converted by halves so that long
/// literals (which the printer writes for huge constants) take near-linear time; the
/// digit-by-digit conversion is quadratic.
fn decimal_digits(d: &[u8]) -> BigInt {
    const CHUNK: usize = 512;
    if d.len() <= CHUNK {
        return BigInt::parse_bytes(d, 10).unwrap_or_else(BigInt::zero);
    }
    let lo_len = d.len() / 2;
    let (hi, lo) = d.split_at(d.len() - lo_len);
    decimal_digits(hi) * num_traits::pow(BigInt::from(10), lo_len) + decimal_digits(lo)
}

// ----- parser ---------------------------------------------------------------------------

/// What a call name refers to.
#[derive(Clone, Copy, Debug)]
enum Callee {
    Sqrt,
    Pow,
    F(Func),
}

impl Callee {
    fn lookup(name: &str) -> Option<Callee> {
        match name {
            "sqrt" => Some(Callee::Sqrt),
            "pow" => Some(Callee::Pow),
            _ => Func::from_name(name).map(Callee::F),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Callee::Sqrt => "sqrt",
            Callee::Pow => "pow",
            Callee::F(f) => f.name(),
        }
    }

    fn arity(self) -> usize {
        match self {
            Callee::Sqrt => 1,
            Callee::Pow => 2,
            Callee::F(f) => f.arity(),
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum Op {
    Add,
    Sub,
    Mul,
    Div,
    Neg,
    Pos,
    Pow,
    /// An open `(` at this column.
    Paren(usize),
    /// An open call: the callee, the column of its name, of its `(`, and the commas seen.
    Call {
        callee: Callee,
        name_col: usize,
        paren_col: usize,
        commas: usize,
    },
}

impl Op {
    /// Binding strength; parentheses and calls are barriers (0).
    fn prec(self) -> u8 {
        match self {
            Op::Paren(_) | Op::Call { .. } => 0,
            Op::Add | Op::Sub => 1,
            Op::Mul | Op::Div => 2,
            Op::Neg | Op::Pos => 3,
            Op::Pow => 4,
        }
    }

    /// Whether the operator counts towards the nesting depth.
    fn nests(self) -> bool {
        matches!(
            self,
            Op::Paren(_) | Op::Call { .. } | Op::Neg | Op::Pos | Op::Pow
        )
    }
}

/// An operand: an expression, or a pending sum / product whose operands are canonicalised
/// together once the chain ends (this keeps long chains linear).
enum Val {
    One(ExprId),
    Sum(Vec<ExprId>),
    Prod(Vec<ExprId>),
}

struct Parser<'p, 'a> {
    pool: &'p mut Pool,
    lexer: Lexer<'a>,
    ops: Vec<Op>,
    /// The column of each operator on `ops`.
    op_cols: Vec<usize>,
    vals: Vec<Val>,
    /// For each operand on `vals`: the column where it starts and whether it is symbol-free.
    meta: Vec<Meta>,
    /// How many operators on `ops` nest (see [`Op::nests`]).
    depth: usize,
    idents: Vec<Ident>,
    constants: Vec<Spanned>,
    denominators: Vec<Spanned>,
}

/// Where an operand starts and whether it is symbol-free.
#[derive(Clone, Copy, Debug)]
struct Meta {
    column: usize,
    constant: bool,
}

impl Parser<'_, '_> {
    fn run(mut self) -> Result<Parsed, ParseError> {
        let mut expect_operand = true;
        loop {
            let tok = self.lexer.next()?;
            if expect_operand {
                expect_operand = self.operand(tok)?;
                continue;
            }
            match tok.kind {
                Tok::Plus | Tok::Minus | Tok::Star | Tok::Slash | Tok::Caret => {
                    let (op, right_assoc) = match tok.kind {
                        Tok::Plus => (Op::Add, false),
                        Tok::Minus => (Op::Sub, false),
                        Tok::Star => (Op::Mul, false),
                        Tok::Slash => (Op::Div, false),
                        _ => (Op::Pow, true),
                    };
                    let p = op.prec();
                    while let Some(&top) = self.ops.last() {
                        if top.prec() > p || (top.prec() == p && !right_assoc) {
                            self.reduce()?;
                        } else {
                            break;
                        }
                    }
                    self.push(op, tok.col)?;
                    expect_operand = true;
                }
                Tok::RParen => {
                    self.reduce_to_barrier()?;
                    self.op_cols.pop();
                    match self.ops.pop() {
                        Some(Op::Paren(col)) => {
                            self.depth -= 1;
                            // The parenthesized operand starts at its `(`.
                            if let Some(m) = self.meta.last_mut() {
                                m.column = col;
                            }
                        }
                        Some(Op::Call {
                            callee,
                            name_col,
                            commas,
                            ..
                        }) => {
                            self.depth -= 1;
                            self.finish_call(callee, name_col, commas + 1)?;
                        }
                        _ => return Err(ParseError::new(tok.col, "unexpected ')'")),
                    }
                }
                Tok::Comma => {
                    self.reduce_to_barrier()?;
                    match self.ops.last_mut() {
                        Some(Op::Call { commas, .. }) => *commas += 1,
                        _ => return Err(ParseError::new(tok.col, "unexpected ','")),
                    }
                    expect_operand = true;
                }
                Tok::End => {
                    self.reduce_to_barrier()?;
                    if let Some(&(Op::Paren(col) | Op::Call { paren_col: col, .. })) =
                        self.ops.last()
                    {
                        return Err(ParseError::new(
                            col,
                            format!("unbalanced parenthesis: '(' at column {col} is never closed"),
                        ));
                    }
                    let v = self.vals.pop().expect("an operand before the end");
                    let m = self.meta.pop().expect("a column for every operand");
                    debug_assert!(self.vals.is_empty() && self.ops.is_empty());
                    let id = self.finish(v, m);
                    return Ok(Parsed {
                        id,
                        idents: self.idents,
                        constants: self.constants,
                        denominators: self.denominators,
                    });
                }
                Tok::Num | Tok::Ident | Tok::LParen => {
                    return Err(ParseError::new(
                        tok.col,
                        format!(
                            "expected an operator, found {} (write '*' for a product)",
                            tok.describe()
                        ),
                    ))
                }
            }
        }
    }

    /// Handles `tok` where an operand is expected; returns whether an operand is still
    /// expected afterwards.
    fn operand(&mut self, tok: Token<'_>) -> Result<bool, ParseError> {
        match tok.kind {
            Tok::Num => {
                let v = decimal_value(tok.text).map_err(|m| ParseError::new(tok.col, m))?;
                let id = self.pool.num(v);
                self.push_val(Val::One(id), tok.col, true);
                Ok(false)
            }
            Tok::Ident => {
                let name = tok.text;
                if self.lexer.peek()?.kind == Tok::LParen {
                    let callee = Callee::lookup(name).ok_or_else(|| {
                        let what = match name {
                            "pi" | "e" => format!("'{name}' is a constant, not a function"),
                            _ => format!("unknown function '{name}'"),
                        };
                        ParseError::new(tok.col, what)
                    })?;
                    let paren = self.lexer.next()?;
                    self.push(
                        Op::Call {
                            callee,
                            name_col: tok.col,
                            paren_col: paren.col,
                            commas: 0,
                        },
                        tok.col,
                    )?;
                    return Ok(true);
                }
                let mut constant = true;
                let id = if let Some(callee) = Callee::lookup(name) {
                    let args = if callee.arity() == 1 { "x" } else { "a, b" };
                    return Err(ParseError::new(
                        tok.col,
                        format!(
                            "function '{name}' needs its argument list, as in '{name}({args})'"
                        ),
                    ));
                } else if name == "pi" {
                    self.pool.pi()
                } else if name == "e" {
                    self.pool.e()
                } else {
                    self.idents.push(Ident {
                        name: name.to_string(),
                        column: tok.col,
                    });
                    constant = false;
                    self.pool.var(name)
                };
                self.push_val(Val::One(id), tok.col, constant);
                Ok(false)
            }
            Tok::Minus => self.push(Op::Neg, tok.col).map(|()| true),
            Tok::Plus => self.push(Op::Pos, tok.col).map(|()| true),
            Tok::LParen => self.push(Op::Paren(tok.col), tok.col).map(|()| true),
            Tok::RParen => match self.ops.last() {
                Some(&Op::Call {
                    callee,
                    name_col,
                    commas: 0,
                    ..
                }) => Err(arity_error(callee, name_col, 0)),
                _ => Err(ParseError::new(
                    tok.col,
                    "expected an expression, found ')'",
                )),
            },
            Tok::End => Err(ParseError::new(
                tok.col,
                "expected an expression, found end of input",
            )),
            Tok::Star | Tok::Slash | Tok::Caret | Tok::Comma => Err(ParseError::new(
                tok.col,
                format!("expected an expression, found {}", tok.describe()),
            )),
        }
    }

    /// Pushes an operator, enforcing the nesting limit at column `col`.
    fn push(&mut self, op: Op, col: usize) -> Result<(), ParseError> {
        if op.nests() {
            if self.depth >= MAX_DEPTH {
                return Err(ParseError::new(
                    col,
                    format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
                ));
            }
            self.depth += 1;
        }
        self.ops.push(op);
        self.op_cols.push(col);
        Ok(())
    }

    /// Pushes an operand starting at `column`; a finished symbol-free one is recorded in
    /// [`Parsed::constants`] (a pending sum or product when it is finished).
    fn push_val(&mut self, v: Val, column: usize, constant: bool) {
        if let (Val::One(id), true) = (&v, constant) {
            self.constants.push(Spanned { id: *id, column });
        }
        self.vals.push(v);
        self.meta.push(Meta { column, constant });
    }

    /// Pops the top operand with its [`Meta`].
    fn pop_val(&mut self) -> (Val, Meta) {
        let v = self.vals.pop().expect("an operand for every operator");
        let m = self.meta.pop().expect("a column for every operand");
        (v, m)
    }

    /// Reduces operators until an open parenthesis or call (or the bottom) is on top.
    fn reduce_to_barrier(&mut self) -> Result<(), ParseError> {
        while self.ops.last().is_some_and(|op| op.prec() > 0) {
            self.reduce()?;
        }
        Ok(())
    }

    /// Applies the operator on top of the stack to its operands.
    fn reduce(&mut self) -> Result<(), ParseError> {
        let op = self.ops.pop().expect("an operator to reduce");
        let op_col = self.op_cols.pop().expect("a column for every operator");
        if op.nests() {
            self.depth -= 1;
        }
        let (rhs, rhs_meta) = self.pop_val();
        let rhs = self.finish(rhs, rhs_meta);
        let (v, meta) = match op {
            Op::Neg => (
                Val::One(self.pool.neg(rhs)),
                Meta {
                    column: op_col,
                    ..rhs_meta
                },
            ),
            Op::Pos => (
                Val::One(rhs),
                Meta {
                    column: op_col,
                    ..rhs_meta
                },
            ),
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow => {
                let (lhs, lhs_meta) = self.pop_val();
                let meta = Meta {
                    column: lhs_meta.column,
                    constant: lhs_meta.constant && rhs_meta.constant,
                };
                let v = match op {
                    Op::Add | Op::Sub => {
                        let t = if matches!(op, Op::Sub) {
                            self.pool.neg(rhs)
                        } else {
                            rhs
                        };
                        let mut terms = match lhs {
                            Val::Sum(ts) => ts,
                            other => vec![self.finish(other, lhs_meta)],
                        };
                        terms.push(t);
                        Val::Sum(terms)
                    }
                    Op::Mul | Op::Div => {
                        let f = if matches!(op, Op::Div) {
                            self.denominators.push(Spanned {
                                id: rhs,
                                column: rhs_meta.column,
                            });
                            self.pool.recip(rhs)
                        } else {
                            rhs
                        };
                        let mut factors = match lhs {
                            Val::Prod(fs) => fs,
                            other => vec![self.finish(other, lhs_meta)],
                        };
                        factors.push(f);
                        Val::Prod(factors)
                    }
                    _ => {
                        let base = self.finish(lhs, lhs_meta);
                        Val::One(self.pool.pow(base, rhs))
                    }
                };
                (v, meta)
            }
            Op::Paren(_) | Op::Call { .. } => unreachable!("barriers are never reduced"),
        };
        self.push_val(v, meta.column, meta.constant);
        Ok(())
    }

    /// Builds the call whose `argc` arguments are on top of the operand stack.
    fn finish_call(
        &mut self,
        callee: Callee,
        name_col: usize,
        argc: usize,
    ) -> Result<(), ParseError> {
        if argc != callee.arity() {
            return Err(arity_error(callee, name_col, argc));
        }
        let first = self.vals.len() - argc;
        let vals: Vec<Val> = self.vals.drain(first..).collect();
        let metas: Vec<Meta> = self.meta.drain(first..).collect();
        let constant = metas.iter().all(|m| m.constant);
        let args: Vec<ExprId> = vals
            .into_iter()
            .zip(metas)
            .map(|(v, m)| self.finish(v, m))
            .collect();
        let id = match callee {
            Callee::Sqrt => self.pool.sqrt(args[0]),
            Callee::Pow => self.pool.pow(args[0], args[1]),
            Callee::F(f) => self.pool.call(f, &args),
        };
        self.push_val(Val::One(id), name_col, constant);
        Ok(())
    }

    /// Canonicalises a pending sum or product (recording it when it is symbol-free).
    fn finish(&mut self, v: Val, meta: Meta) -> ExprId {
        let id = match v {
            Val::One(id) => return id,
            Val::Sum(ts) => self.pool.add(&ts),
            Val::Prod(fs) => self.pool.mul(&fs),
        };
        if meta.constant {
            self.constants.push(Spanned {
                id,
                column: meta.column,
            });
        }
        id
    }
}

fn arity_error(callee: Callee, name_col: usize, found: usize) -> ParseError {
    let n = callee.arity();
    let s = if n == 1 { "" } else { "s" };
    ParseError::new(
        name_col,
        format!(
            "function '{}' takes {n} argument{s}, found {found}",
            callee.name()
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_traits::One;

    fn r(p: i64, q: i64) -> Rational {
        Rational::new(BigInt::from(p), BigInt::from(q))
    }

    #[test]
    fn symbol_free_subexpressions_are_recorded_with_their_columns() {
        let mut pool = Pool::new();
        let p = parse_spanned(&mut pool, "x^(10^3) + -(2*3)*x + exp(1)*sin(x)").unwrap();
        let found: Vec<(String, usize)> = p
            .constants
            .iter()
            .map(|c| (pool.display(c.id).to_string(), c.column))
            .collect();
        let want = [
            ("10", 4),
            ("3", 7),
            ("1000", 4),
            ("2", 14),
            ("3", 16),
            ("6", 13),
            ("-6", 12),
            ("1", 27),
            ("e", 23),
        ];
        let want: Vec<(String, usize)> = want.iter().map(|(s, c)| (s.to_string(), *c)).collect();
        assert_eq!(found, want);
    }

    #[test]
    fn decimals_are_exact() {
        assert_eq!(decimal_value("0.5").unwrap(), r(1, 2));
        assert_eq!(decimal_value(".5").unwrap(), r(1, 2));
        assert_eq!(decimal_value("5.").unwrap(), r(5, 1));
        assert_eq!(decimal_value("1e-3").unwrap(), r(1, 1000));
        assert_eq!(decimal_value("1.25E+2").unwrap(), r(125, 1));
        assert_eq!(decimal_value("0.000").unwrap(), r(0, 1));
        assert_eq!(decimal_value("007").unwrap(), r(7, 1));
        assert_eq!(decimal_value("-2.5").unwrap(), r(-5, 2));
        assert_eq!(decimal_value("-0").unwrap(), r(0, 1));
        let avogadro = decimal_value("6.02E23").unwrap();
        assert_eq!(
            avogadro,
            Rational::from_integer("602000000000000000000000".parse().unwrap())
        );
        assert!(decimal_value("1e1000").unwrap() > Rational::one());
        assert!(decimal_value("1e1001").is_err());
        assert!(decimal_value("1e-99999999999").is_err());
        let long = format!("{}.{}", "123456789".repeat(300), "987654321".repeat(200));
        let (i, f) = long.split_once('.').unwrap();
        let want = Rational::new(
            format!("{i}{f}").parse().unwrap(),
            num_traits::pow(BigInt::from(10), f.len()),
        );
        assert_eq!(decimal_value(&long).unwrap(), want);
    }

    #[test]
    fn lexer_columns_count_characters() {
        let mut lx = Lexer::new("ä + x**2");
        assert_eq!(lx.next().unwrap_err().column, 1);
        let mut lx = Lexer::new("  x ** 2");
        let t: Vec<(Tok, usize)> = std::iter::from_fn(|| {
            let t = lx.next().unwrap();
            (t.kind != Tok::End).then_some((t.kind, t.col))
        })
        .collect();
        assert_eq!(t, [(Tok::Ident, 3), (Tok::Caret, 5), (Tok::Num, 8)]);
    }
}
