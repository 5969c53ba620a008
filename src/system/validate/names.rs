//! Names: identifiers, the names the grammar reserves (`t`, `pi`, `e`, functions, gains
//! `k1..kn`, `yr0..yrn`) and the declaration of states, the input and parameters.

use std::collections::HashMap;

use super::Validator;
use crate::error::{Error, Result};
use crate::expr::Func;

/// The hint for every name that is not an identifier.
const IDENT_HINT: &str = "an identifier is a letter or '_' followed by letters, digits and '_'";

/// Whether `s` is an identifier `[A-Za-z_][A-Za-z0-9_]*`.
pub(super) fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Whether `s` is a function name of the expression grammar.
fn is_function_name(s: &str) -> bool {
    Func::from_name(s).is_some() || s == "sqrt" || s == "pow"
}

/// What a declared or reserved name is, for clash messages.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Role {
    State,
    Input,
    Parameter,
}

impl Role {
    pub(super) fn word(self) -> &'static str {
        match self {
            Role::State => "state",
            Role::Input => "input",
            Role::Parameter => "parameter",
        }
    }
}

/// Lists names for hints: `a, b, c`, or "none".
pub(super) fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

/// `i` when `name` is `prefix` followed by the decimal `i` without leading zeros (`k3`).
pub(super) fn numbered(name: &str, prefix: &str) -> Option<usize> {
    let digits = name.strip_prefix(prefix)?;
    let i: usize = digits.parse().ok()?;
    (digits == i.to_string()).then_some(i)
}

impl Validator<'_> {
    /// `name`, a `what` (e.g. "state name") at `key`, must be an identifier.
    pub(super) fn check_identifier(&self, key: &str, what: &str, name: &str) -> Result<()> {
        if name.is_empty() {
            return Err(Error::invalid_hint(
                self.at(key),
                format!("{what} is empty"),
                IDENT_HINT,
            ));
        }
        if !is_identifier(name) {
            return Err(Error::invalid_hint(
                self.at(key),
                format!("{what} '{name}' is not an identifier"),
                IDENT_HINT,
            ));
        }
        Ok(())
    }

    /// Declares `name` as a `role` written at `key`: it must be an identifier, not
    /// reserved, and not declared before.
    pub(super) fn declare<'n>(
        &self,
        key: &str,
        name: &'n str,
        role: Role,
        declared: &mut HashMap<&'n str, Role>,
    ) -> Result<()> {
        self.check_identifier(key, &format!("{} name", role.word()), name)?;
        let n = self.n;
        let what = format!("{} '{name}'", role.word());
        let clash = |other: String, hint: String| {
            Err(Error::invalid_hint(
                self.at(key),
                format!("{what} clashes with {other}"),
                hint,
            ))
        };
        if name == "t" {
            return clash(
                "the time variable t".into(),
                "t is reserved for time; rename it".into(),
            );
        }
        if name == "pi" || name == "e" {
            return clash(
                format!("the built-in constant {name}"),
                "pi and e are reserved for the constants; rename it".into(),
            );
        }
        if is_function_name(name) {
            return clash(
                format!("the function {name}"),
                "function names of the expression grammar cannot name symbols; rename it".into(),
            );
        }
        if numbered(name, "k").is_some_and(|i| (1..=n).contains(&i)) {
            return clash(
                format!("the gain {name}"),
                if n == 1 {
                    format!("the gain is named k1; rename the {}", role.word())
                } else {
                    format!("the gains are named k1..k{n}; rename the {}", role.word())
                },
            );
        }
        if self.external && numbered(name, "yr").is_some_and(|i| i <= n) {
            return clash(
                format!("the reference component {name}"),
                format!(
                    "with reference = \"external\", yr0..yr{n} name the reference and its derivatives; rename the {}",
                    role.word()
                ),
            );
        }
        if let Some(&other) = declared.get(name) {
            if other == role {
                return Err(Error::invalid(
                    self.at(key),
                    format!("{what} is listed twice"),
                ));
            }
            return clash(
                format!("the {} '{name}'", other.word()),
                "names must be unique; rename one of them".into(),
            );
        }
        declared.insert(name, role);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identifiers() {
        assert!(is_identifier("_x1"));
        assert!(!is_identifier("1x"));
        assert!(!is_identifier("a-b"));
        assert!(!is_identifier(""));
    }
}
