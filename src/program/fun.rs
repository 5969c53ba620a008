//! The functions a lowered program calls: the grammar's functions and the two calls that
//! powers lower to, with the one `f64` semantics every evaluator and back end shares.

use crate::expr::eval::apply;
use crate::expr::Func;

/// A function called by a lowered program.
///
/// The grammar's [`Func`]s keep their meaning (and their `f64` semantics,
/// [`crate::expr::eval::apply`]); `sqrt` and `pow` exist only here, because the expression
/// arena writes them as powers (`a^(1/2)`, `a^b`).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Fun {
    /// A function of the system-file grammar.
    Func(Func),
    /// square root
    Sqrt,
    /// `pow(base, exponent)`
    Pow,
}

impl Fun {
    /// Every function: the grammar's in their order, then `sqrt` and `pow`.
    pub fn all() -> impl Iterator<Item = Fun> {
        Func::ALL
            .into_iter()
            .map(Fun::Func)
            .chain([Fun::Sqrt, Fun::Pow])
    }

    /// The function's name in the system-file grammar (also its C `double` name, except
    /// for `abs`, `min`, `max` and `sign`).
    pub fn name(self) -> &'static str {
        match self {
            Fun::Func(f) => f.name(),
            Fun::Sqrt => "sqrt",
            Fun::Pow => "pow",
        }
    }

    /// How many arguments the function takes (1 or 2).
    pub fn arity(self) -> usize {
        match self {
            Fun::Func(f) => f.arity(),
            Fun::Sqrt => 1,
            Fun::Pow => 2,
        }
    }

    /// Applies the function in `f64`, with the semantics every back end emits (`b` is
    /// ignored by one-argument functions).
    #[inline]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Fun::Func(f) => apply(f, a, b),
            Fun::Sqrt => a.sqrt(),
            Fun::Pow => a.powf(b),
        }
    }
}

impl From<Func> for Fun {
    fn from(f: Func) -> Fun {
        Fun::Func(f)
    }
}
