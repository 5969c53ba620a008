//! Printing in the system-file grammar and in LaTeX.
//!
//! [`to_string`] prints the canonical node so that parsing the text back into the same
//! pool gives the same [`ExprId`]; [`to_latex`] prints LaTeX math for documents.
//!
//! # Conventions of the system-file printer
//! * Integers are plain (`12`, `-3`); other rationals are exact fractions `p/q` (never
//!   decimals). Huge integers are written out in full.
//! * Sums keep the canonical term order, except that the numeric term is written last and,
//!   when the first term is negative, the first positive term is moved to the front:
//!   `x + 1`, `1 - x`, `y - x`, `-x - y`. Negative terms are subtracted: `a - 3*b`.
//! * Products start with their coefficient: `3*x`, `-x*y`, `2/3*x`. Factors with negative
//!   exponents form a denominator, which also takes the denominator of the coefficient:
//!   `x/y`, `-2*x/(3*y^2)`, `1/sqrt(x)`, `1/(x + 1)`.
//! * `x^(1/2)` is `sqrt(x)` and `exp(1)` is `e`; other powers use `^` with the base
//!   parenthesised unless it is a number, symbol, call or `pi` (`(-2)^x`, `(x + 1)^2`) and the
//!   exponent parenthesised unless it is one of those or another power (`x^(1/3)`,
//!   `x^(-2)`, `2^x^2`, which reads as `2^(x^2)`).
//! * Everything else gets only the parentheses the grammar needs.
//!
//! Symbol names are printed as they are interned; a symbol named like a constant or a
//! function (`pi`, `sin`) or not spelled as an identifier cannot round-trip (the system
//! file validation rejects such names).
//!
//! Both printers walk the expression with an explicit work stack, not by recursion, so
//! deeply nested expressions cannot overflow the call stack; the output is built in one
//! buffer in time linear in its length.

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::cmp::Ordering;
use std::fmt;

use num_bigint::BigInt;
use num_traits::{One, Signed, Zero};

use super::{ExprId, Func, Node, Pool, Rational};

/// `id` in the system-file grammar; parses back to the same node.
///
/// # Examples
/// ```
/// use baclns_codegen::internal::expr::{print::to_string, Pool};
/// let mut pool = Pool::new();
/// let id = pool.parse("(x + 1)^-1 - 2*y*x^(1/2) + 0.5").unwrap();
/// assert_eq!(to_string(&pool, id), "1/(x + 1) - 2*sqrt(x)*y + 1/2");
/// assert_eq!(pool.parse(&to_string(&pool, id)).unwrap(), id);
/// ```
pub fn to_string(pool: &Pool, id: ExprId) -> String {
    Printer {
        pool,
        syntax: Syntax::Text,
    }
    .render(id)
}

/// `id` as LaTeX math (without surrounding `$`).
///
/// Names made of letters and then digits get the digits as a subscript (`x1` → `x_{1}`),
/// Greek letter names become the letters (`theta` → `\theta`, `omega2` → `\omega_{2}`),
/// other multi-letter names are upright (`\mathrm{mass}`); products are juxtaposed
/// (`k_{1} x_{1}^{2}`, with `\cdot` before a factor that starts with a digit), quotients
/// are `\frac`, and `exp(a)` is `e^{a}`.
///
/// # Examples
/// ```
/// use baclns_codegen::internal::expr::{print::to_latex, Pool};
/// let mut pool = Pool::new();
/// let id = pool.parse("-k1*x1^2 + sin(theta)/sqrt(2*l)").unwrap();
/// assert_eq!(to_latex(&pool, id), r"\frac{\sin\left(\theta\right)}{\sqrt{2 l}} - k_{1} x_{1}^{2}");
/// ```
pub fn to_latex(pool: &Pool, id: ExprId) -> String {
    Printer {
        pool,
        syntax: Syntax::Latex,
    }
    .render(id)
}

/// The [`Display`](fmt::Display) of an expression in the system-file grammar, from
/// [`Pool::display`].
#[derive(Clone, Copy)]
pub struct ExprDisplay<'a> {
    pool: &'a Pool,
    id: ExprId,
}

impl fmt::Display for ExprDisplay<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&to_string(self.pool, self.id))
    }
}

impl fmt::Debug for ExprDisplay<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl Pool {
    /// Displays `id` in the system-file grammar (as [`to_string`] does), for `format!`.
    ///
    /// # Examples
    /// ```
    /// use baclns_codegen::internal::expr::Pool;
    /// let mut pool = Pool::new();
    /// let id = pool.parse("x*x - 2*x*x").unwrap();
    /// assert_eq!(format!("v = {}", pool.display(id)), "v = -x^2");
    /// ```
    pub fn display(&self, id: ExprId) -> ExprDisplay<'_> {
        ExprDisplay { pool: self, id }
    }
}

// ----- the shared engine -------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq, Eq)]
enum Syntax {
    Text,
    Latex,
}

/// How tightly a printed form binds, loose to tight. A form printed where a tighter one is
/// required gets parentheses.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Prec {
    /// `a + b`, `a - b`.
    Sum,
    /// `a*b`, `a/b`, `2/3`, `-x*y` (which reads `(-x)*y`).
    Product,
    /// `-x`, `-3`, `-x^2`.
    Unary,
    /// `a^b` (and, in LaTeX, `\frac{a}{b}` and `e^{a}`).
    Power,
    /// Numbers ≥ 0, symbols, `pi`, calls, `sqrt(..)`.
    Atom,
}

/// Something to print: a node as stored, or a view of one that does not exist in the
/// pool (the printer cannot add nodes).
#[derive(Clone, Debug)]
enum Item<'a> {
    /// A node of the pool.
    Expr(ExprId),
    /// A number.
    Num(Rational),
    /// `coeff * factors` (the factors of a canonical product, without its coefficient).
    Product(Rational, &'a [ExprId]),
    /// `base ^ -exp` for a stored power `base ^ exp` with a negative exponent: one
    /// factor of a denominator.
    PowNeg(ExprId, ExprId),
}

enum Piece<'a> {
    Str(&'static str),
    Owned(String),
    /// An item, parenthesised when it binds more loosely than the given precedence.
    Sub(Item<'a>, Prec),
    /// The rendering of a shared node starts here (the output length is recorded).
    Begin,
    /// The rendering of a shared node ends here: what was written since the matching
    /// [`Piece::Begin`] is its text, copied at its later uses.
    End(ExprId),
}

use Piece::{Begin, End, Owned, Str, Sub};

struct Printer<'a> {
    pool: &'a Pool,
    syntax: Syntax,
}

fn int_is(r: &Rational, n: i64) -> bool {
    r.is_integer() && *r.numer() == BigInt::from(n)
}

fn is_half(r: &Rational) -> bool {
    *r.numer() == BigInt::one() && *r.denom() == BigInt::from(2)
}

impl<'a> Printer<'a> {
    fn render(&self, root: ExprId) -> String {
        // A node used more than once is written out at every use (the printed tree repeats
        // shared subexpressions); its text is rendered once and copied after that, so the
        // work is linear in the output rather than in the output times the depth.
        let shared = self.shared_nodes(root);
        let mut done: HashMap<ExprId, (usize, usize)> = HashMap::default();
        let mut starts: Vec<usize> = Vec::new();
        let mut out = String::new();
        let mut stack: Vec<Piece<'a>> = vec![Sub(Item::Expr(root), Prec::Sum)];
        let (open, close) = match self.syntax {
            Syntax::Text => ("(", ")"),
            Syntax::Latex => (r"\left(", r"\right)"),
        };
        while let Some(piece) = stack.pop() {
            match piece {
                Str(s) => out.push_str(s),
                Owned(s) => out.push_str(&s),
                Begin => starts.push(out.len()),
                End(id) => {
                    let start = starts.pop().expect("every End follows its Begin");
                    done.insert(id, (start, out.len()));
                }
                Sub(item, min) => {
                    let paren = self.prec(&item) < min;
                    let id = match item {
                        Item::Expr(id) if shared.contains(&id) => Some(id),
                        _ => None,
                    };
                    if let Some(&(a, b)) = id.and_then(|id| done.get(&id)) {
                        if paren {
                            out.push_str(open);
                        }
                        // (`String::extend_from_within` is newer than the MSRV.)
                        let text = out[a..b].to_string();
                        out.push_str(&text);
                        if paren {
                            out.push_str(close);
                        }
                        continue;
                    }
                    if paren {
                        stack.push(Str(close));
                    }
                    if let Some(id) = id {
                        stack.push(End(id));
                    }
                    let pieces = self.expand(&item);
                    stack.extend(pieces.into_iter().rev());
                    if id.is_some() {
                        stack.push(Begin);
                    }
                    if paren {
                        stack.push(Str(open));
                    }
                }
            }
        }
        out
    }

    /// The composite nodes below `root` that more than one node (or `root` twice) refers to.
    fn shared_nodes(&self, root: ExprId) -> HashSet<ExprId> {
        let mut seen: HashSet<ExprId> = HashSet::default();
        let mut shared: HashSet<ExprId> = HashSet::default();
        let mut stack = vec![root];
        seen.insert(root);
        while let Some(id) = stack.pop() {
            for &c in self.pool.children(id).iter() {
                if !matches!(
                    self.pool[c],
                    Node::Add(_) | Node::Mul(_) | Node::Pow(..) | Node::Call(..)
                ) {
                    continue;
                }
                if seen.insert(c) {
                    stack.push(c);
                } else {
                    shared.insert(c);
                }
            }
        }
        shared
    }

    // ----- classification ---------------------------------------------------------------

    /// The rational value of a node, if it is a number.
    fn num(&self, id: ExprId) -> Option<&'a Rational> {
        match &self.pool[id] {
            Node::Num(r) => Some(r),
            _ => None,
        }
    }

    /// Splits a canonical product into its coefficient and the other factors.
    fn split_mul(&self, fs: &'a [ExprId]) -> (Rational, &'a [ExprId]) {
        match self.num(fs[0]) {
            Some(c) => (c.clone(), &fs[1..]),
            None => (Rational::one(), fs),
        }
    }

    /// Whether a node has a leading minus: a negative number or a product with a negative
    /// coefficient. Such a sum term is subtracted, and such an exponent makes a denominator
    /// (`x^(-2*y)` is `1/x^(2*y)`).
    fn negative(&self, id: ExprId) -> bool {
        match &self.pool[id] {
            Node::Num(r) => r.is_negative(),
            Node::Mul(fs) => self.num(fs[0]).is_some_and(|c| c.is_negative()),
            _ => false,
        }
    }

    /// The negation of a [`negative`](Self::negative) node, as an item.
    fn negated(&self, id: ExprId) -> Item<'a> {
        match &self.pool[id] {
            Node::Num(r) => Item::Num(-&**r),
            Node::Mul(fs) => {
                let (c, rest) = self.split_mul(fs);
                Item::Product(-c, rest)
            }
            _ => unreachable!("only negative nodes are negated"),
        }
    }

    /// Whether the factor `id` goes into a denominator: a power with a negative exponent.
    /// A zero base stays a power (`0^(-2)`): its reciprocal would not parse back to it, as
    /// `0^2` folds to `0`.
    fn is_denominator(&self, id: ExprId) -> bool {
        match &self.pool[id] {
            Node::Pow(b, e) => self.negative(*e) && !self.num(*b).is_some_and(|r| r.is_zero()),
            _ => false,
        }
    }

    fn split_factors(&self, factors: &'a [ExprId]) -> (Vec<ExprId>, Vec<ExprId>) {
        factors.iter().partition(|f| !self.is_denominator(**f))
    }

    // ----- precedence -------------------------------------------------------------------

    fn prec_num(&self, r: &Rational) -> Prec {
        match (r.is_integer(), r.is_negative(), self.syntax) {
            (true, false, _) => Prec::Atom,
            (_, true, _) => Prec::Unary,
            (false, false, Syntax::Text) => Prec::Product,
            (false, false, Syntax::Latex) => Prec::Power,
        }
    }

    fn prec(&self, item: &Item<'a>) -> Prec {
        match item {
            Item::Num(r) => self.prec_num(r),
            Item::Product(c, fs) => self.prec_product(c, fs),
            Item::PowNeg(b, e) => self.prec_power(*b, &self.negated(*e)),
            Item::Expr(id) => match &self.pool[*id] {
                Node::Num(r) => self.prec_num(r),
                Node::Pi | Node::Sym(_) => Prec::Atom,
                Node::Call(Func::Exp, args)
                    if self.syntax == Syntax::Latex && !self.is_one(args[0]) =>
                {
                    Prec::Power
                }
                Node::Call(..) => Prec::Atom,
                Node::Add(_) => Prec::Sum,
                Node::Mul(fs) => {
                    let (c, rest) = self.split_mul(fs);
                    self.prec_product(&c, rest)
                }
                Node::Pow(..) if self.is_denominator(*id) => match self.syntax {
                    Syntax::Text => Prec::Product,
                    Syntax::Latex => Prec::Power,
                },
                Node::Pow(b, e) => self.prec_power(*b, &Item::Expr(*e)),
            },
        }
    }

    fn is_one(&self, id: ExprId) -> bool {
        self.num(id).is_some_and(|r| r.is_one())
    }

    fn prec_power(&self, base: ExprId, exp: &Item<'a>) -> Prec {
        let e = match exp {
            Item::Num(r) => Some(r),
            Item::Expr(id) => self.num(*id),
            _ => None,
        };
        match e {
            Some(r) if r.is_one() => self.prec(&Item::Expr(base)),
            Some(r) if is_half(r) => Prec::Atom,
            _ => Prec::Power,
        }
    }

    fn prec_product(&self, c: &Rational, factors: &'a [ExprId]) -> Prec {
        let (num, den) = self.split_factors(factors);
        if !den.is_empty() {
            return match self.syntax {
                Syntax::Text => Prec::Product,
                Syntax::Latex if c.is_negative() => Prec::Unary,
                Syntax::Latex => Prec::Power,
            };
        }
        match num.len() {
            0 => self.prec_num(c),
            1 if c.is_one() => self.prec(&Item::Expr(num[0])),
            1 if int_is(c, -1) => Prec::Unary,
            _ => Prec::Product,
        }
    }

    // ----- expansion --------------------------------------------------------------------

    /// The pieces that print `item` (without the parentheses it may need).
    fn expand(&self, item: &Item<'a>) -> Vec<Piece<'a>> {
        match item {
            Item::Num(r) => self.number(r),
            Item::Product(c, fs) => self.product(c, fs),
            Item::PowNeg(b, e) => self.power(*b, self.negated(*e)),
            Item::Expr(id) => match &self.pool[*id] {
                Node::Num(r) => self.number(r),
                Node::Pi => vec![Str(if self.syntax == Syntax::Text {
                    "pi"
                } else {
                    r"\pi"
                })],
                Node::Sym(s) => {
                    let name = self.pool.name(*s);
                    vec![Owned(match self.syntax {
                        Syntax::Text => name.to_string(),
                        Syntax::Latex => latex_name(name),
                    })]
                }
                Node::Add(ts) => self.sum(ts),
                Node::Mul(fs) => {
                    let (c, rest) = self.split_mul(fs);
                    self.product(&c, rest)
                }
                Node::Pow(b, e) if self.is_denominator(*id) => {
                    let d = Item::PowNeg(*b, *e);
                    match self.syntax {
                        Syntax::Text => vec![Str("1/"), Sub(d, Prec::Unary)],
                        Syntax::Latex => vec![Str(r"\frac{1}{"), Sub(d, Prec::Sum), Str("}")],
                    }
                }
                Node::Pow(b, e) => self.power(*b, Item::Expr(*e)),
                Node::Call(f, args) => self.call(*f, args),
            },
        }
    }

    fn number(&self, r: &Rational) -> Vec<Piece<'a>> {
        match self.syntax {
            Syntax::Text => vec![Owned(r.to_string())],
            Syntax::Latex if r.is_integer() => vec![Owned(r.numer().to_string())],
            Syntax::Latex => {
                let sign = if r.is_negative() { "-" } else { "" };
                vec![Owned(format!(
                    r"{sign}\frac{{{}}}{{{}}}",
                    r.numer().abs(),
                    r.denom()
                ))]
            }
        }
    }

    /// A term of a sum without its numeric coefficient, as a factor list.
    fn term_rest(&self, t: &'a ExprId) -> &'a [ExprId] {
        match &self.pool[*t] {
            Node::Mul(fs) => self.split_mul(fs).1,
            _ => std::slice::from_ref(t),
        }
    }

    /// The structural order of two coefficient-free terms given as factor lists: a single
    /// factor compares as that node, a longer list as the product of its factors (the
    /// order [`Pool::cmp_structural`] gives the corresponding nodes).
    fn cmp_rest(&self, a: &[ExprId], b: &[ExprId]) -> Ordering {
        match (a, b) {
            ([x], [y]) => self.pool.cmp_structural(*x, *y),
            ([x], _) => node_rank(&self.pool[*x]).cmp(&MUL_RANK),
            (_, [y]) => MUL_RANK.cmp(&node_rank(&self.pool[*y])),
            _ => a
                .iter()
                .zip(b)
                .map(|(x, y)| self.pool.cmp_structural(*x, *y))
                .find(|o| o.is_ne())
                .unwrap_or_else(|| a.len().cmp(&b.len())),
        }
    }

    fn sum(&self, terms: &'a [ExprId]) -> Vec<Piece<'a>> {
        // Terms are ordered by what follows their coefficient, so that a term's place does
        // not depend on its sign or coefficient (`u - x1^2 + a*x1 - b*x2`); the numeric
        // term is written last, and a leading positive term is preferred to a leading minus.
        let mut order: Vec<ExprId> = Vec::with_capacity(terms.len());
        let mut rests: Vec<(&'a [ExprId], ExprId)> = terms
            .iter()
            .filter(|t| self.num(**t).is_none())
            .map(|t| (self.term_rest(t), *t))
            .collect();
        rests.sort_by(|(a, _), (b, _)| self.cmp_rest(a, b));
        order.extend(rests.into_iter().map(|(_, t)| t));
        order.extend(terms.iter().copied().filter(|t| self.num(*t).is_some()));
        if let Some(i) = order.iter().position(|t| !self.negative(*t)) {
            let t = order.remove(i);
            order.insert(0, t);
        }
        let mut out = Vec::with_capacity(2 * order.len());
        for (i, &t) in order.iter().enumerate() {
            if i == 0 {
                out.push(Sub(Item::Expr(t), Prec::Product));
            } else if self.negative(t) {
                out.push(Str(" - "));
                out.push(Sub(self.negated(t), Prec::Product));
            } else {
                out.push(Str(" + "));
                out.push(Sub(Item::Expr(t), Prec::Product));
            }
        }
        out
    }

    /// Whether a factor's LaTeX starts with a digit (then juxtaposition needs `\cdot`).
    fn latex_starts_with_digit(&self, id: ExprId) -> bool {
        match &self.pool[id] {
            Node::Num(_) => true,
            Node::Pow(b, e) => {
                !self.is_denominator(id)
                    && !self.num(*e).is_some_and(is_half)
                    && self.num(*b).is_some_and(|r| !r.is_negative())
            }
            _ => false,
        }
    }

    /// Whether an item's LaTeX starts with a digit (then juxtaposition needs `\cdot`).
    fn latex_item_starts_with_digit(&self, item: &Item<'a>) -> bool {
        match item {
            Item::Num(_) => true,
            Item::Expr(id) => self.latex_starts_with_digit(*id),
            Item::PowNeg(b, e) => {
                let half = matches!(self.negated(*e), Item::Num(r) if is_half(&r));
                !half && self.num(*b).is_some_and(|r| !r.is_negative())
            }
            Item::Product(..) => false,
        }
    }

    /// Pushes the items joined by `*` (text) or juxtaposition (LaTeX), each parenthesised
    /// unless it binds at least like a unary minus; a single item only needs `alone`.
    /// `after_number` says the first item follows a printed number.
    fn join(
        &self,
        out: &mut Vec<Piece<'a>>,
        items: Vec<Item<'a>>,
        after_number: bool,
        alone: Prec,
    ) {
        let single = items.len() == 1 && !after_number;
        for (i, item) in items.into_iter().enumerate() {
            if i > 0 || after_number {
                out.push(Str(match self.syntax {
                    Syntax::Text => "*",
                    Syntax::Latex if self.latex_item_starts_with_digit(&item) => r" \cdot ",
                    Syntax::Latex => " ",
                }));
            }
            out.push(Sub(item, if single { alone } else { Prec::Unary }));
        }
    }

    fn product(&self, c: &Rational, factors: &'a [ExprId]) -> Vec<Piece<'a>> {
        let (num, den) = self.split_factors(factors);
        let ups = |fs: &[ExprId]| -> Vec<Item<'a>> { fs.iter().map(|f| Item::Expr(*f)).collect() };
        let mut out = Vec::with_capacity(2 * factors.len() + 4);
        if den.is_empty() {
            if num.is_empty() {
                return self.number(c);
            }
            if c.is_one() {
                if num.len() == 1 {
                    return self.expand(&Item::Expr(num[0]));
                }
                self.join(&mut out, ups(&num), false, Prec::Unary);
            } else if int_is(c, -1) {
                out.push(Str("-"));
                self.join(&mut out, ups(&num), false, Prec::Unary);
            } else {
                out.push(Sub(Item::Num(c.clone()), Prec::Product));
                self.join(&mut out, ups(&num), true, Prec::Unary);
            }
            return out;
        }
        // A quotient: the coefficient's numerator goes up, its denominator down. Inside a
        // LaTeX \frac a lone numerator or denominator needs no parentheses.
        let (p, q) = (c.numer(), c.denom());
        let latex = self.syntax == Syntax::Latex;
        let alone = if latex { Prec::Sum } else { Prec::Unary };
        let p_shown = if latex { p.abs() } else { p.clone() };
        if latex {
            if p.is_negative() {
                out.push(Str("-"));
            }
            out.push(Str(r"\frac{"));
        }
        if num.is_empty() {
            out.push(Owned(p_shown.to_string()));
        } else if p_shown.is_one() {
            self.join(&mut out, ups(&num), false, alone);
        } else if p_shown == BigInt::from(-1) {
            out.push(Str("-"));
            self.join(&mut out, ups(&num), false, Prec::Unary);
        } else {
            out.push(Owned(p_shown.to_string()));
            self.join(&mut out, ups(&num), true, Prec::Unary);
        }
        out.push(Str(if latex { "}{" } else { "/" }));
        let mut downs: Vec<Item<'a>> = Vec::with_capacity(den.len() + 1);
        if !q.is_one() {
            downs.push(Item::Num(Rational::from_integer(q.clone())));
        }
        downs.extend(den.iter().map(|&d| match &self.pool[d] {
            Node::Pow(b, e) => Item::PowNeg(*b, *e),
            _ => unreachable!("denominator factors are powers"),
        }));
        let grouped = !latex && downs.len() > 1;
        if grouped {
            out.push(Str("("));
        }
        self.join(&mut out, downs, false, alone);
        if grouped {
            out.push(Str(")"));
        }
        if latex {
            out.push(Str("}"));
        }
        out
    }

    /// `base ^ exp`, with `sqrt` for the exponent 1/2 and the bare base for 1.
    fn power(&self, base: ExprId, exp: Item<'a>) -> Vec<Piece<'a>> {
        let e = match &exp {
            Item::Num(r) => Some(r),
            Item::Expr(id) => self.num(*id),
            _ => None,
        };
        match e {
            Some(r) if r.is_one() => return self.expand(&Item::Expr(base)),
            Some(r) if is_half(r) => {
                return match self.syntax {
                    Syntax::Text => vec![Str("sqrt("), Sub(Item::Expr(base), Prec::Sum), Str(")")],
                    Syntax::Latex => {
                        vec![Str(r"\sqrt{"), Sub(Item::Expr(base), Prec::Sum), Str("}")]
                    }
                }
            }
            _ => {}
        }
        match self.syntax {
            Syntax::Text => vec![
                Sub(Item::Expr(base), Prec::Atom),
                Str("^"),
                Sub(exp, Prec::Power),
            ],
            Syntax::Latex => vec![
                Sub(Item::Expr(base), Prec::Atom),
                Str("^{"),
                Sub(exp, Prec::Sum),
                Str("}"),
            ],
        }
    }

    fn call(&self, f: Func, args: &'a [ExprId]) -> Vec<Piece<'a>> {
        if f == Func::Exp && self.is_one(args[0]) {
            return vec![Str("e")];
        }
        let mut out = Vec::with_capacity(2 * args.len() + 2);
        let close = match self.syntax {
            Syntax::Text => {
                out.push(Str(f.name()));
                out.push(Str("("));
                ")"
            }
            Syntax::Latex => {
                let (open, close) = match f {
                    Func::Exp => ("e^{", "}"),
                    Func::Abs => (r"\left|", r"\right|"),
                    Func::Sin => (r"\sin\left(", r"\right)"),
                    Func::Cos => (r"\cos\left(", r"\right)"),
                    Func::Tan => (r"\tan\left(", r"\right)"),
                    Func::Asin => (r"\arcsin\left(", r"\right)"),
                    Func::Acos => (r"\arccos\left(", r"\right)"),
                    Func::Atan => (r"\arctan\left(", r"\right)"),
                    Func::Sinh => (r"\sinh\left(", r"\right)"),
                    Func::Cosh => (r"\cosh\left(", r"\right)"),
                    Func::Tanh => (r"\tanh\left(", r"\right)"),
                    Func::Log => (r"\ln\left(", r"\right)"),
                    Func::Sign => (r"\operatorname{sign}\left(", r"\right)"),
                    Func::Atan2 => (r"\operatorname{atan2}\left(", r"\right)"),
                    Func::Min => (r"\min\left(", r"\right)"),
                    Func::Max => (r"\max\left(", r"\right)"),
                };
                out.push(Str(open));
                close
            }
        };
        for (i, &a) in args.iter().enumerate() {
            if i > 0 {
                out.push(Str(", "));
            }
            out.push(Sub(Item::Expr(a), Prec::Sum));
        }
        out.push(Str(close));
        out
    }
}

/// The rank of a node kind in [`Pool::cmp_structural`] (kept in step with `Pool::rank`).
fn node_rank(node: &Node) -> u8 {
    match node {
        Node::Num(_) => 0,
        Node::Pi => 1,
        Node::Sym(_) => 2,
        Node::Call(..) => 3,
        Node::Pow(..) => 4,
        Node::Mul(_) => MUL_RANK,
        Node::Add(_) => 6,
    }
}

const MUL_RANK: u8 = 5;

// ----- LaTeX names ----------------------------------------------------------------------------

const GREEK: [&str; 40] = [
    "alpha",
    "beta",
    "gamma",
    "delta",
    "epsilon",
    "varepsilon",
    "zeta",
    "eta",
    "theta",
    "vartheta",
    "iota",
    "kappa",
    "lambda",
    "mu",
    "nu",
    "xi",
    "pi",
    "varpi",
    "rho",
    "varrho",
    "sigma",
    "varsigma",
    "tau",
    "upsilon",
    "phi",
    "varphi",
    "chi",
    "psi",
    "omega",
    "Gamma",
    "Delta",
    "Theta",
    "Lambda",
    "Xi",
    "Pi",
    "Sigma",
    "Upsilon",
    "Phi",
    "Psi",
    "Omega",
];

/// A run of letters: one letter as is, a Greek letter name as the letter, else upright.
fn latex_letters(s: &str) -> String {
    if s.chars().count() == 1 {
        s.to_string()
    } else if GREEK.contains(&s) {
        format!(r"\{s}")
    } else {
        format!(r"\mathrm{{{s}}}")
    }
}

/// `x1` → `x_{1}`, `theta` → `\theta`, `omega_ref` → `\omega_{\mathrm{ref}}`, `mass` →
/// `\mathrm{mass}`; anything else upright with escaped underscores.
fn latex_name(name: &str) -> String {
    let letters_digits = |s: &str| -> Option<(usize, bool)> {
        let split = s.find(|c: char| c.is_ascii_digit()).unwrap_or(s.len());
        let ok = split > 0
            && s[..split].chars().all(|c| c.is_ascii_alphabetic())
            && s[split..].chars().all(|c| c.is_ascii_digit());
        ok.then_some((split, split < s.len()))
    };
    if let Some((split, has_digits)) = letters_digits(name) {
        let head = latex_letters(&name[..split]);
        return if has_digits {
            format!("{head}_{{{}}}", &name[split..])
        } else {
            head
        };
    }
    if let Some((head, tail)) = name.split_once('_') {
        let plain_head = letters_digits(head).is_some_and(|(_, digits)| !digits);
        let tail_ok = !tail.is_empty() && tail.chars().all(|c| c.is_ascii_alphanumeric());
        if plain_head && tail_ok {
            let sub = if tail.chars().all(|c| c.is_ascii_digit()) {
                tail.to_string()
            } else {
                match letters_digits(tail) {
                    Some((split, true)) => {
                        format!("{}{}", latex_letters(&tail[..split]), &tail[split..])
                    }
                    Some((_, false)) => latex_letters(tail),
                    None => format!(r"\mathrm{{{tail}}}"),
                }
            };
            return format!("{}_{{{sub}}}", latex_letters(head));
        }
    }
    format!(r"\mathrm{{{}}}", name.replace('_', r"\_"))
}

#[cfg(test)]
mod tests {
    use super::{latex_name, to_latex, to_string};
    use crate::expr::Pool;

    #[test]
    fn shared_subexpressions_are_written_at_every_use() {
        // `sin(x + y)` is one node used three times, once inside a parenthesised sum: its
        // copied text must be what rendering it again would give, parentheses outside.
        let mut pool = Pool::new();
        let id = pool
            .parse("sin(x + y)*cos(sin(x + y)) + 2*(sin(x + y) + z)^3")
            .unwrap();
        assert_eq!(
            to_string(&pool, id),
            "2*(z + sin(x + y))^3 + sin(x + y)*cos(sin(x + y))"
        );
        assert_eq!(pool.parse(&to_string(&pool, id)).unwrap(), id);
        assert_eq!(
            to_latex(&pool, id),
            r"2 \left(z + \sin\left(x + y\right)\right)^{3} + \sin\left(x + y\right) \cos\left(\sin\left(x + y\right)\right)"
        );
    }

    #[test]
    fn latex_names() {
        let cases = [
            ("x", "x"),
            ("x1", "x_{1}"),
            ("k12", "k_{12}"),
            ("theta", r"\theta"),
            ("omega2", r"\omega_{2}"),
            ("Omega", r"\Omega"),
            ("mass", r"\mathrm{mass}"),
            ("yr0", r"\mathrm{yr}_{0}"),
            ("x_ref", r"x_{\mathrm{ref}}"),
            ("theta_d", r"\theta_{d}"),
            ("x_0", "x_{0}"),
            ("x_a1", "x_{a1}"),
            ("x1_dot", r"\mathrm{x1\_dot}"),
            ("_t", r"\mathrm{\_t}"),
            ("a_b_c", r"\mathrm{a\_b\_c}"),
        ];
        for (name, want) in cases {
            assert_eq!(latex_name(name), want, "{name}");
        }
    }
}
