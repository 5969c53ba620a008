//! The targets, their names on the command line, and the options some of them lack.

use std::fmt;
use std::str::FromStr;

use super::backend::{Backend, BACKENDS};

/// A target language.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub enum Target {
    /// C99: `NAME.h` + `NAME.c`, or one header of `static inline` functions.
    C,
    /// Rust: one file with `pub mod NAME`.
    Rust,
    /// Python 3, standard library only.
    Python,
    /// MATLAB / GNU Octave function files.
    Matlab,
    /// A ROS 2 (rclcpp, ament_cmake) package `NAME_controller`.
    Ros2,
}

impl Target {
    /// Every target, in the order of the backend table (the command line's order).
    pub const ALL: [Target; BACKENDS.len()] = {
        let mut all = [Target::C; BACKENDS.len()];
        let mut i = 0;
        while i < BACKENDS.len() {
            all[i] = BACKENDS[i].target;
            i += 1;
        }
        all
    };

    /// The name used on the command line and in template folders (`c`, `rust`, …).
    pub fn name(self) -> &'static str {
        self.backend().name
    }

    /// The target's entry in the backend table.
    pub(super) fn backend(self) -> &'static Backend {
        BACKENDS
            .iter()
            .find(|b| b.target == self)
            .expect("every target has an entry in the backend table")
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A target name that is not one of [`Target::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown target `{name}`, expected one of {}", Target::ALL.map(Target::name).join(", "), name = .0)]
pub struct UnknownTarget(pub String);

impl FromStr for Target {
    type Err = UnknownTarget;
    fn from_str(s: &str) -> Result<Target, UnknownTarget> {
        Target::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| UnknownTarget(s.to_string()))
    }
}

/// An option that some targets lack.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
#[non_exhaustive]
pub enum Capability {
    /// Single-precision arithmetic ([`Float::F32`](super::Float::F32)).
    SinglePrecision,
    /// One self-contained file instead of the target's file set
    /// ([`Options::single_file`](super::Options::single_file)).
    SingleFile,
}

impl fmt::Display for Capability {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Capability::SinglePrecision => "single precision",
            Capability::SingleFile => "a single self-contained file",
        })
    }
}
