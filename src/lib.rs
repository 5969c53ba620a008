//! # baclns-codegen
//!
//! Turns a control-affine system written in a small TOML file into a verified backstepping
//! control law (with its Lyapunov certificate) and emits it as source code.
//!
//! The pipeline is: [`system`] (parse and validate the system file) → [`design`] (find the
//! strict-feedback chain, derive the law, certify it) → [`codegen`] (lower the law to straight-line programs and
//! print them in each target language).
//! The symbolic core every stage uses is [`expr`].
#![warn(missing_docs)]

pub mod codegen;
pub mod design;
pub mod error;
pub mod expr;
pub mod report;
#[cfg(feature = "sim")]
pub mod sim;
pub mod system;

pub use error::{Error, Location, Result};
