//! Compiles the command line of the main crate (`../src/main.rs`) into the native module,
//! so that the `baclns-codegen` command of the wheel runs the same code as the Rust
//! binary (docs/python.md says why the wheel does not ship the binary itself).
//!
//! The file is copied into `OUT_DIR` with two mechanical edits, and `src/lib.rs`
//! `include!`s it: its inner doc comment (`//!`, not allowed inside `include!`) is dropped,
//! and `fn main` takes the parsed command line instead of parsing `std::env::args`, which
//! in a Python process are the interpreter's. Both edits fail the build loudly when the
//! source no longer has the expected shape.

use std::path::PathBuf;

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").expect("set by cargo"));
    let main_rs = manifest.join("../src/main.rs");
    println!("cargo:rerun-if-changed={}", main_rs.display());
    let src = std::fs::read_to_string(&main_rs)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", main_rs.display()));
    let body: String = src
        .lines()
        .filter(|l| !l.starts_with("//!"))
        .map(|l| format!("{l}\n"))
        .collect();
    const MAIN: &str = "fn main() -> ExitCode {\n    let cli = Cli::parse();\n";
    assert!(
        body.matches(MAIN).count() == 1,
        "src/main.rs no longer starts `main` with `let cli = Cli::parse();`: update python/build.rs"
    );
    let body = body.replace(MAIN, "fn main_with(cli: Cli) -> ExitCode {\n");
    let out = PathBuf::from(std::env::var_os("OUT_DIR").expect("set by cargo")).join("cli.rs");
    std::fs::write(&out, body).unwrap_or_else(|e| panic!("cannot write {}: {e}", out.display()));
}
