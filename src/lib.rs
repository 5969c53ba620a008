//! # baclns-codegen
//!
//! Turns a control-affine system written in a small TOML file into a verified backstepping
//! control law (with its Lyapunov certificate) and emits it as source code: C, Rust,
//! Python, MATLAB or a ROS 2 package. It is a command-line tool and a library; this page
//! starts with the most common library use, generating Rust controllers from a build
//! script.
//!
//! ## Generating controllers in `build.rs`
//!
//! A firmware or robotics crate keeps its system files next to its sources and gets the
//! controllers compiled into it on every build, the way `prost-build` does for protobuf.
//!
//! 1. Add the build dependency. `default-features = false` leaves out the command line,
//!    the simulation, the plots and the datasets (clap, indicatif, plotters, arrow,
//!    parquet, rayon), so only the symbolic core and the code generator are built:
//!
//!    ```toml
//!    [build-dependencies]
//!    baclns-codegen = { version = "0.1", default-features = false }
//!    ```
//!
//! 2. Keep the system files in the crate, for instance `controllers/pendulum.toml`:
//!
//!    ```toml
//!    name = "pendulum"
//!    states = ["theta", "omega"]
//!    input = "tau"
//!
//!    [parameters]
//!    m = 1.0
//!    l = 1.0
//!    b = 0.1
//!    g = 9.81
//!
//!    [dynamics]
//!    theta = "omega"
//!    omega = "(tau - b*omega - m*g*l*sin(theta)) / (m*l^2)"
//!
//!    [controller]
//!    gains = [2.0, 3.0]
//!    ```
//!
//! 3. Write `build.rs`:
//!
//!    ```no_run
//!    fn main() -> Result<(), baclns_codegen::Error> {
//!        baclns_codegen::compile(&["controllers/pendulum.toml"], baclns_codegen::Target::Rust)
//!    }
//!    ```
//!
//!    This derives the law, checks its certificate and writes `$OUT_DIR/pendulum.rs`. It
//!    also prints `cargo:rerun-if-changed=controllers/pendulum.toml`, so Cargo reruns
//!    the script when the file changes and at no other time (see
//!    [`Config::emit_rerun_if_changed`]). The file is only rewritten when its content
//!    changes, so an unrelated rebuild recompiles nothing.
//!
//! 4. Include the generated module where you want it:
//!
//!    ```text
//!    include!(concat!(env!("OUT_DIR"), "/pendulum.rs"));
//!
//!    let p = pendulum::Params::NOMINAL;
//!    let x = [0.5, 0.0];
//!    let tau = pendulum::control(&x, &p);
//!    let dx = pendulum::dynamics(&x, tau, &p);
//!    ```
//!
//!    `pendulum::control` is the law and `pendulum::dynamics` the plant model; time, the
//!    reference `yr` and the parameters come in as documented in the generated file.
//!
//! A bad system file fails the build with the same message the command line prints,
//! naming the file, the TOML key and, for expressions, the column:
//!
//! ```text
//! error: failed to run custom build command for `my-firmware v0.1.0 (/src/my-firmware)`
//! ...
//!   --- stderr
//!   Error: controllers/pendulum.toml: dynamics.omega, column 35: unexpected ')'
//! ```
//!
//! For more control use [`Config`]: the float type ([`Float::F32`]), `no_std` output that
//! calls `libm` (for `#![no_std]` crates), another design method, another output folder,
//! custom templates, or [`Config::generate`] to get the files in memory without writing
//! them. The crate's `examples/downstream` folder is a complete downstream crate, with a
//! `#![no_std]` firmware crate next to it.
//!
//! ## Feature flags
//!
//! - `cli` (default): the `baclns-codegen` command line (clap, indicatif).
//! - `sim` (default): the reference simulation, [`Simulation`] (nalgebra).
//! - `plots` (default): SVG plots of a simulation run (plotters); implies `sim`.
//! - `dataset` (default): certified system–law datasets in Apache Parquet, [`Dataset`]
//!   (arrow, parquet, rayon); implies `sim`.
//!
//! Build scripts want `default-features = false`.
//!
//! ## The pipeline
//!
//! A system file is parsed and validated, the design derives its law and certifies it,
//! the law and its plant are lowered into straight-line programs, and those programs are
//! either printed in a target language ([`Config`]) or run ([`Simulation`]): the
//! simulation evaluates exactly what the generated code computes. [`law()`] and
//! [`check()`] render a derived law for people and tools. `docs/architecture.md` in the
//! repository describes the stages.
#![warn(missing_docs)]

#[cfg(feature = "cli")]
pub mod cli;
mod codegen;
mod config;
#[cfg(feature = "dataset")]
mod dataset;
mod design;
mod error;
mod expr;
mod pipeline;
mod program;
mod report;
#[cfg(feature = "sim")]
mod sim;
#[cfg(feature = "sim")]
mod simulate;
mod system;
mod write;

pub use codegen::{Capability, Float, GeneratedFile, Target, UnknownTarget};
pub use config::{compile, Config};
#[cfg(feature = "dataset")]
pub use dataset::{
    Dataset, DatasetReport, Family, PartReport, Rejected, Rejection, Row, RowCertificate,
    RowTrajectory, Shard,
};
pub use error::{Error, Location, Result};
pub use pipeline::{Derived, Warning};
pub use program::{Construction, UnknownConstruction};
pub use report::{check, check_sampled, law, LawFormat, Report};
#[cfg(feature = "sim")]
pub use sim::{ExportFormat, Integrator, Metrics, SimOptions};
#[cfg(feature = "sim")]
pub use simulate::{PartialRun, SimFailure, SimRequest, SimRun, Simulation};
pub use system::Method;
pub use write::{write_files, write_if_changed, WriteReport};

/// The crate's internals, for its own tests, benchmarks and fuzz targets. Not part of the
/// API: anything here may change in any release.
#[doc(hidden)]
pub mod internal {
    /// The crate's `codegen` module.
    pub mod codegen {
        pub use crate::codegen::*;
    }
    /// The crate's `design` module.
    pub mod design {
        pub use crate::design::*;
    }
    /// The crate's `expr` module.
    pub mod expr {
        pub use crate::expr::*;
    }
    /// The crate's `program` module.
    pub mod program {
        pub use crate::program::*;
    }
    /// The crate's `report` module.
    pub mod report {
        pub use crate::design::text::*;
        pub use crate::report::law::*;
    }
    /// The crate's `sim` module.
    #[cfg(feature = "sim")]
    pub mod sim {
        pub use crate::sim::*;
    }
    /// The crate's `system` module.
    pub mod system {
        pub use crate::system::*;
    }
    #[cfg(feature = "sim")]
    pub use crate::pipeline::run_options;
    pub use crate::pipeline::{check_f32, header, spec, Derived};
    #[cfg(feature = "sim")]
    pub use crate::simulate::{law_loop, linearization_line, loop_options, run_info, run_notes};
}
