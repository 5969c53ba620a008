//! The crate's one error type.

use std::fmt;
use std::path::PathBuf;

use crate::codegen::CodegenError;
use crate::program::ProgramError;
use text::escaped;

/// Where in a system file something went wrong: the file, the TOML key (dotted, e.g.
/// `dynamics.x2`) and, for expressions, the 1-based character column inside the string.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Location {
    /// The system file as the user named it.
    pub file: PathBuf,
    /// The dotted TOML key, when the problem belongs to one.
    pub key: Option<String>,
    /// The 1-based column inside the key's expression string, for expression errors.
    pub column: Option<usize>,
}

impl Location {
    /// A location for a whole file.
    pub fn file(file: impl Into<PathBuf>) -> Location {
        Location {
            file: file.into(),
            key: None,
            column: None,
        }
    }

    /// A location for a key of a file.
    pub fn key(file: impl Into<PathBuf>, key: impl Into<String>) -> Location {
        Location {
            file: file.into(),
            key: Some(key.into()),
            column: None,
        }
    }

    /// The same location at `column` of the key's expression.
    pub fn at_column(mut self, column: usize) -> Location {
        self.column = Some(column);
        self
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", shown(&self.file))?;
        if let Some(k) = &self.key {
            write!(f, ": {}", escaped(k))?;
        }
        if let Some(c) = self.column {
            write!(f, ", column {c}")?;
        }
        Ok(())
    }
}

/// Everything that can go wrong, each variant naming what failed and where.
///
/// `Display` is one lowercase line without a trailing period, followed by an indented
/// `hint:` line when there is an actionable hint.
///
/// `Debug` prints the same text, so a build script whose `main` returns
/// `Result<(), baclns_codegen::Error>` (or that calls `.unwrap()`) shows the message the
/// command line prints; `{:#?}` shows the variant and its fields.
#[derive(thiserror::Error)]
pub enum Error {
    /// The system file could not be read.
    #[error("{}: cannot read the file: {source}", shown(file))]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// An output file could not be written.
    #[error("{}: cannot write the file: {source}", shown(file))]
    Write {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The system file (or a design request) is invalid: the message says what is wrong,
    /// the location where.
    #[error("{location}: {}{}", escaped(message), hint_line(hint))]
    Invalid {
        /// Where the problem is.
        location: Location,
        /// What is wrong, lowercase, no trailing period.
        message: String,
        /// What to do about it, when there is something specific.
        hint: Option<String>,
    },
    /// A simulation could not be completed: it diverged (the message gives the time and
    /// the state), the law was singular along the run, or a `[simulation]` setting is out
    /// of range for the integrator.
    #[error("{}: simulation: {}", shown(file), escaped(message))]
    Simulation {
        /// The system file.
        file: PathBuf,
        /// What happened, lowercase, no trailing period.
        message: String,
    },
    /// An option the target does not offer (single precision for Python, one
    /// self-contained file for ROS 2).
    #[error("{}{capability} is not available for the {target} target{}", location.as_ref().map(|l| format!("{l}: ")).unwrap_or_default(), hint_line(hint))]
    Unsupported {
        /// The system file it was asked for, when there is one.
        location: Option<Location>,
        /// The target.
        target: crate::Target,
        /// What was asked for.
        capability: crate::Capability,
        /// What to do instead.
        hint: Option<String>,
    },
    /// A [`Config`](crate::Config) cannot run as set up: for instance it has no output
    /// folder because `OUT_DIR` is unset outside a build script.
    #[error("{}{}", escaped(message), hint_line(hint))]
    Config {
        /// What is wrong, lowercase, no trailing period.
        message: String,
        /// What to do about it, when there is something specific.
        hint: Option<String>,
    },
    /// An internal invariant failed (for instance a derived law whose certificate does not
    /// hold). This is a bug in baclns-codegen, never a problem of the input.
    #[error("internal error (please report it): {}", escaped(.0))]
    Internal(String),
}

impl fmt::Debug for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if !f.alternate() {
            return fmt::Display::fmt(self, f);
        }
        match self {
            Error::Read { file, source } => f
                .debug_struct("Read")
                .field("file", file)
                .field("source", source)
                .finish(),
            Error::Write { file, source } => f
                .debug_struct("Write")
                .field("file", file)
                .field("source", source)
                .finish(),
            Error::Invalid {
                location,
                message,
                hint,
            } => f
                .debug_struct("Invalid")
                .field("location", location)
                .field("message", message)
                .field("hint", hint)
                .finish(),
            Error::Simulation { file, message } => f
                .debug_struct("Simulation")
                .field("file", file)
                .field("message", message)
                .finish(),
            Error::Unsupported {
                location,
                target,
                capability,
                hint,
            } => f
                .debug_struct("Unsupported")
                .field("location", location)
                .field("target", target)
                .field("capability", capability)
                .field("hint", hint)
                .finish(),
            Error::Config { message, hint } => f
                .debug_struct("Config")
                .field("message", message)
                .field("hint", hint)
                .finish(),
            Error::Internal(message) => f.debug_tuple("Internal").field(message).finish(),
        }
    }
}

impl Error {
    /// An [`Error::Invalid`] without a hint.
    pub fn invalid(location: Location, message: impl Into<String>) -> Error {
        Error::Invalid {
            location,
            message: message.into(),
            hint: None,
        }
    }

    /// An [`Error::Invalid`] with a hint.
    pub fn invalid_hint(
        location: Location,
        message: impl Into<String>,
        hint: impl Into<String>,
    ) -> Error {
        Error::Invalid {
            location,
            message: message.into(),
            hint: Some(hint.into()),
        }
    }
}

impl From<CodegenError> for Error {
    fn from(e: CodegenError) -> Error {
        match e {
            CodegenError::ReadTemplate { path, source } => Error::Read { file: path, source },
            CodegenError::Unsupported {
                target,
                capability,
                hint,
            } => Error::Unsupported {
                location: None,
                target,
                capability,
                hint,
            },
            CodegenError::Template { template, message } => Error::Invalid {
                location: Location::file(&template),
                message,
                hint: None,
            },
        }
    }
}

impl From<ProgramError> for Error {
    fn from(e: ProgramError) -> Error {
        match e {
            ProgramError::ConstructionUnavailable { .. } => Error::Invalid {
                location: Location::default(),
                message: e.to_string(),
                hint: Some("the automatic choice emits whichever construction exists".into()),
            },
            ProgramError::Constant { ref key, .. } => Error::Invalid {
                location: Location {
                    key: Some(key.clone()),
                    ..Location::default()
                },
                message: e.to_string(),
                hint: Some("the constants of the law come from those of the equations (and their products, powers and quotients); rescale the states, the input or the parameters so that they stay within the range of f64".into()),
            },
            // A derived law only mentions its own symbols: anything else is a bug.
            ProgramError::UnknownSymbol { .. } | ProgramError::Input(_) => {
                Error::Internal(e.to_string())
            }
        }
    }
}

impl Error {
    /// The error located in the system file `file`, where it has no location of its own.
    pub(crate) fn in_file(self, file: &std::path::Path) -> Error {
        match self {
            Error::Invalid {
                location,
                message,
                hint,
            } if location.file.as_os_str().is_empty() => Error::Invalid {
                location: Location {
                    file: file.to_path_buf(),
                    ..location
                },
                message,
                hint,
            },
            Error::Unsupported {
                location: None,
                target,
                capability,
                hint,
            } => Error::Unsupported {
                location: Some(Location::file(file)),
                target,
                capability,
                hint,
            },
            other => other,
        }
    }
}

/// A path as messages show it: control and other unprintable characters (a file name may
/// hold line breaks) written as `<U+XXXX>`, so a message stays one line.
fn shown(path: &std::path::Path) -> String {
    escaped(&path.display().to_string())
}

/// The `hint:` line of a message, when there is a hint.
fn hint_line(hint: &Option<String>) -> String {
    hint.as_ref()
        .map(|h| format!("\n  hint: {}", escaped(h)))
        .unwrap_or_default()
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub mod text {
    //! Which characters of a free text (the description, the file's own path) may reach
    //! generated code, and how the others are written.
    //!
    //! Generated code puts such texts into comments, docstrings, XML and YAML. A line break of
    //! any kind (`\n`, `\r`, U+0085, U+2028, U+2029) would end a comment and turn the rest of
    //! the text into code; NUL, other control characters and non-characters make Python, XML
    //! and YAML files invalid; bidirectional controls reorder how code is displayed ("Trojan
    //! Source", refused by rustc and flagged by gcc). Only printable characters pass.

    /// Whether `c` may appear in text copied into generated code: not a control character
    /// (C0, DEL, C1), not a line or paragraph separator, not a bidirectional or other
    /// invisible formatting control, not a non-character.
    pub fn is_printable(c: char) -> bool {
        let u = u32::from(c);
        !(c.is_control()
            || matches!(u, 0x2028 | 0x2029)
            // Bidirectional marks, embeddings, overrides and isolates.
            || matches!(u, 0x061C | 0x200E | 0x200F | 0x202A..=0x202E | 0x2066..=0x2069)
            // Zero-width and invisible formatting characters, and the byte-order mark.
            || matches!(u, 0x200B..=0x200D | 0x2060..=0x2064 | 0xFEFF | 0x00AD)
            // Non-characters.
            || matches!(u, 0xFDD0..=0xFDEF)
            || (u & 0xFFFE) == 0xFFFE)
    }

    /// `text` with every character that is not [`is_printable`] written as `<U+XXXX>`, so the
    /// result is one line of printable characters that still names what was there.
    pub fn escaped(text: &str) -> String {
        let mut out = String::with_capacity(text.len());
        for c in text.chars() {
            if is_printable(c) {
                out.push(c);
            } else {
                out.push_str(&format!("<U+{:04X}>", u32::from(c)));
            }
        }
        out
    }

    /// The first character of `text` that is not printable, with its 1-based column.
    pub fn first_unprintable(text: &str) -> Option<(usize, char)> {
        text.chars()
            .enumerate()
            .find(|(_, c)| !is_printable(*c))
            .map(|(i, c)| (i + 1, c))
    }

    #[cfg(test)]
    mod tests {
        use super::*;

        #[test]
        fn line_breaks_controls_and_bidi_are_not_printable() {
            for c in [
                '\n',
                '\r',
                '\t',
                '\0',
                '\u{7f}',
                '\u{85}',
                '\u{2028}',
                '\u{2029}',
                '\u{202e}',
                '\u{2066}',
                '\u{200b}',
                '\u{feff}',
                '\u{fdd0}',
                '\u{fffe}',
                '\u{1ffff}',
            ] {
                assert!(!is_printable(c), "{c:?}");
            }
            for c in ['a', ' ', 'é', '—', '→', '"', '\\', '中', '😀'] {
                assert!(is_printable(c), "{c:?}");
            }
            assert_eq!(escaped("a\nb\u{2028}"), "a<U+000A>b<U+2028>");
            assert_eq!(first_unprintable("ab\u{202e}c"), Some((3, '\u{202e}')));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_is_the_message_and_alternate_debug_the_fields() {
        let e = Error::invalid_hint(
            Location::key("sys.toml", "dynamics.x").at_column(3),
            "unexpected `)`",
            "remove it",
        );
        let text = "sys.toml: dynamics.x, column 3: unexpected `)`\n  hint: remove it";
        assert_eq!(e.to_string(), text);
        assert_eq!(format!("{e:?}"), text);
        let fields = format!("{e:#?}");
        assert!(fields.starts_with("Invalid {"), "{fields}");
        assert!(fields.contains("column: Some(\n"), "{fields}");
    }
}
