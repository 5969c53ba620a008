//! Generates the controllers of `controllers/` into `OUT_DIR` on every build that needs it.
//!
//! `Config::compile` prints `cargo:rerun-if-changed` for each system file, so Cargo reruns
//! this script only when one of them (or this script) changes, and it rewrites a generated
//! file only when its content changes.

fn main() -> Result<(), baclns_codegen::Error> {
    baclns_codegen::compile(
        &[
            "controllers/pendulum.toml",
            "controllers/jerk_tracking.toml",
        ],
        baclns_codegen::Target::Rust,
    )
}
