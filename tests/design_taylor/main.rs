//! The Taylor-mode construction of a law (`design::taylor`) and its use downstream, in one
//! test binary so that the chain sweeps are derived once per run:
//!
//! - [`symbolic`]: the Taylor-mode construction against the symbolic recursions (the same
//!   law, numerically and by the exact identity test), for the examples, the two chain
//!   families for n = 2..12, every smooth function of the grammar, and (through the
//!   certificate) chains too long for the symbolic law;
//! - [`lowering`]: the symbolic and Taylor-mode programs agree (the same chains), the cheaper
//!   one is emitted and the header says why, long chains are still derived and their
//!   compiled C closes the loop, and a certificate that skipped its exact test says so.
//!
//! Both sweep the sin and square chains for n = 2..12; [`derived`] derives each law they
//! share once (with `design::derive_with`, as the CLI does) and hands every test its own
//! copy.

#[path = "../../bench/chains.rs"]
mod chains;
#[path = "../codegen_support/mod.rs"]
mod codegen_support;
#[path = "../common/mod.rs"]
mod common;

mod lowering;
mod symbolic;

use std::path::Path;
use std::sync::OnceLock;

use baclns_codegen::internal::design::{self, Law};
use baclns_codegen::internal::system::{Method, System};

/// The two chain families of `bench/chains.rs`.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Family {
    Sin,
    Square,
}

impl Family {
    pub fn name(self) -> &'static str {
        match self {
            Family::Sin => "sin",
            Family::Square => "square",
        }
    }

    /// The system file of the chain of length `n`.
    pub fn source(self, n: usize) -> String {
        match self {
            Family::Sin => chains::sin_chain(n),
            Family::Square => chains::square_chain(n),
        }
    }
}

/// The chain lengths both sweeps cover (the symbolic law is built up to n = 12 for these
/// chains).
pub const SWEEP: std::ops::RangeInclusive<usize> = 2..=12;

/// The chain lengths whose BaCLNS laws both sweeps use (the lowering checks only these);
/// [`symbolic`] derives the other BaCLNS laws itself, by the recursion alone, since it needs
/// no certificate.
pub const BACLNS_LOWERED: [usize; 2] = [3, 8];

/// The chain of `family` with `n` states and its law by `method` (`design::derive_with`),
/// derived once per test binary; each call returns a copy the caller may extend.
pub fn derived(family: Family, n: usize, method: Method) -> (System, Law) {
    const LENGTHS: usize = 13;
    type Cell = OnceLock<(System, Law)>;
    static LAWS: [[[Cell; 2]; LENGTHS]; 2] =
        [const { [const { [const { OnceLock::new() }; 2] }; LENGTHS] }; 2];
    assert!(SWEEP.contains(&n), "n = {n} is outside the cached sweep");
    let m = match method {
        Method::Backstepping => 0,
        Method::Baclns => 1,
        Method::Adaptive => unreachable!("adaptive laws have no Taylor-mode construction"),
    };
    let (sys, law) = LAWS[family as usize][n][m].get_or_init(|| {
        let what = format!("{} chain n = {n} ({})", family.name(), method.name());
        let src = family.source(n);
        let mut sys = System::from_str(&src, Path::new("chain.toml"))
            .unwrap_or_else(|e| panic!("{what}: {e}\n{src}"));
        let law = design::derive_with(&mut sys, method).unwrap_or_else(|e| panic!("{what}: {e}"));
        (sys, law)
    });
    (sys.clone(), law.clone())
}
