//! Generates the controllers of `../controllers/` in single precision, calling `libm`
//! instead of `std`, for this `#![no_std]` crate.

use baclns_codegen::{Config, Float, Target};

fn main() -> Result<(), baclns_codegen::Error> {
    Config::new()
        .target(Target::Rust)
        .float(Float::F32)
        .no_std(true)
        .compile(&[
            "../controllers/pendulum.toml",
            "../controllers/jerk_tracking.toml",
        ])
}
