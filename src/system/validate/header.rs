//! The keys that describe the system: `name`, `description` and `license`, which the
//! generated files copy into function names, comments and metadata.

use super::super::file::RawSystem;
use super::super::{text, MAX_DESCRIPTION_CHARS, MAX_NAME_CHARS};
use super::Validator;
use crate::error::{Error, Result};

impl Validator<'_> {
    /// The keys that describe the system: `name` (an identifier of at most
    /// [`MAX_NAME_CHARS`] characters), `description` and `license`.
    pub(super) fn check_header(&self, raw: &RawSystem) -> Result<()> {
        self.check_identifier("name", "system name", &raw.name)?;
        if raw.name.len() > MAX_NAME_CHARS {
            return Err(Error::invalid_hint(
                self.at("name"),
                format!(
                    "the system name has {} characters, more than the {MAX_NAME_CHARS} allowed",
                    raw.name.len()
                ),
                "MATLAB limits function names (NAME_dynamics) to 63 characters; shorten the name",
            ));
        }
        if let Some(d) = &raw.description {
            self.check_description(d)?;
        }
        if let Some(l) = &raw.license {
            self.check_license(l)?;
        }
        Ok(())
    }

    /// The license is an SPDX license expression: license identifiers (letters, digits,
    /// `.`, `-`, an optional trailing `+`, or `LicenseRef-…`) joined by `AND`, `OR` and
    /// `WITH`, with parentheses. It is copied into a comment line of every generated file.
    fn check_license(&self, l: &str) -> Result<()> {
        let bad = |column: usize, what: String| {
            Err(Error::invalid_hint(
                self.at("license").at_column(column),
                what,
                "write an SPDX license expression such as \"MIT\" or \"Apache-2.0 OR MIT\"",
            ))
        };
        if l.trim().is_empty() {
            return bad(1, "the license is empty".into());
        }
        if l.chars().count() > 200 {
            return bad(201, "the license is longer than 200 characters".into());
        }
        // Tokens with their 1-based columns; an operand must follow an operator or `(`.
        let mut expect_operand = true;
        let mut depth = 0usize;
        let chars: Vec<char> = l.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            if c == ' ' {
                i += 1;
                continue;
            }
            let column = i + 1;
            if c == '(' || c == ')' {
                if c == '(' {
                    if !expect_operand {
                        return bad(
                            column,
                            "the license has `(` where an operator belongs".into(),
                        );
                    }
                    depth += 1;
                } else {
                    if expect_operand || depth == 0 {
                        return bad(
                            column,
                            "the license has an unbalanced or misplaced `)`".into(),
                        );
                    }
                    depth -= 1;
                }
                i += 1;
                continue;
            }
            let start = i;
            while i < chars.len()
                && (chars[i].is_ascii_alphanumeric() || matches!(chars[i], '.' | '-' | '+' | ':'))
            {
                i += 1;
            }
            if i == start {
                return bad(
                    column,
                    format!(
                        "the license contains `{}`, which no SPDX expression has",
                        text::escaped(&c.to_string())
                    ),
                );
            }
            let word: String = chars[start..i].iter().collect();
            match word.as_str() {
                "AND" | "OR" | "WITH" => {
                    if expect_operand {
                        return bad(
                            column,
                            format!("the license has `{word}` where a license belongs"),
                        );
                    }
                    expect_operand = true;
                }
                _ => {
                    if !expect_operand {
                        return bad(
                            column,
                            format!("the license has `{word}` where AND, OR or WITH belongs"),
                        );
                    }
                    expect_operand = false;
                }
            }
        }
        if expect_operand || depth != 0 {
            return bad(
                chars.len() + 1,
                "the license expression is incomplete".into(),
            );
        }
        Ok(())
    }

    /// The description is one line of at most [`MAX_DESCRIPTION_CHARS`] printable
    /// characters ([`text::is_printable`]): it is copied into comments, docstrings, XML and
    /// YAML of the generated code.
    fn check_description(&self, d: &str) -> Result<()> {
        if d.contains(['\n', '\r']) {
            return Err(Error::invalid_hint(
                self.at("description"),
                "the description must be a single line",
                "it is copied into a one-line header comment of the generated code",
            ));
        }
        if let Some((column, c)) = text::first_unprintable(d) {
            return Err(Error::invalid_hint(
                self.at("description").at_column(column),
                format!(
                    "the description contains U+{:04X}, which is not a printable character",
                    u32::from(c)
                ),
                "use only printable characters: control, formatting and bidirectional characters would reach the comments of the generated code",
            ));
        }
        let chars = d.chars().count();
        if chars > MAX_DESCRIPTION_CHARS {
            return Err(Error::invalid_hint(
                self.at("description"),
                format!(
                    "the description has {chars} characters, more than the {MAX_DESCRIPTION_CHARS} allowed"
                ),
                "shorten it: it is copied into the header comment of every generated file",
            ));
        }
        Ok(())
    }
}
