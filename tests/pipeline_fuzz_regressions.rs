//! Every input the fuzzers kept (`tests/fuzz_regressions/<target>/`), run through the same
//! code as the fuzz targets in `fuzz/` (`tests/fuzz_support`): the minimised corpus of
//! interesting inputs and every crash or timeout found, which must now be handled.

mod fuzz_support;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Generous for a debug build; the fuzzers ran with a 10 s timeout in release mode.
const PER_INPUT_LIMIT: Duration = Duration::from_secs(60);

/// Runs `check` on every file of `tests/fuzz_regressions/<target>/`, reporting all failures.
fn run_corpus(target: &str, check: fn(&[u8])) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    files.sort();
    assert!(
        files.len() >= 10,
        "{}: the corpus is missing",
        dir.display()
    );
    let mut failures = Vec::new();
    for file in &files {
        let data = std::fs::read(file).expect("a corpus file");
        let start = Instant::now();
        if let Err(panic) = catch_unwind(AssertUnwindSafe(|| check(&data))) {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("{}: panicked: {msg}", file.display()));
        }
        let elapsed = start.elapsed();
        if elapsed > PER_INPUT_LIMIT {
            failures.push(format!("{}: took {elapsed:?}", file.display()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn parse_expr_corpus() {
    run_corpus("parse_expr", fuzz_support::parse_expr);
}

#[test]
fn load_and_derive_corpus() {
    run_corpus("load_and_derive", fuzz_support::load_and_derive);
}
