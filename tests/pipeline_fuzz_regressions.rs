//! Every input the fuzzers kept (`tests/fuzz_regressions/<target>/`), run through the same
//! code as the fuzz targets in `fuzz/` (`tests/fuzz_support`): the minimised corpus of
//! interesting inputs and every crash or timeout found, which must now be handled.

mod common;
mod fuzz_support;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

#[global_allocator]
static GLOBAL: common::Counting = common::Counting;

/// The most work one input may take, counted as the allocations of the thread that checks
/// it and the bytes they ask for (a count does not depend on the machine or its load, as a
/// time would). The fuzzers' timeouts were unbounded work on big numbers and expansions,
/// and that allocates: replayed with `FOLD_MAX_BITS` and the expansion's coefficient bound
/// set back to their values before those fixes (16 384 bits, unbounded), the corpus has
/// inputs of 0.8 to 5.8 million allocations and 64 MB to 8.7 GB (4 s to 19 min in a debug
/// build), each above one of these bounds, where today's largest makes 0.18 million and
/// 4.8 MB.
const MAX_ALLOCATIONS: usize = 1_000_000;
/// See [`MAX_ALLOCATIONS`].
const MAX_BYTES: usize = 50 << 20;

/// Runs `check` on every file of `tests/fuzz_regressions/<target>/`, reporting all failures.
fn run_corpus(target: &str, check: &dyn Fn(&[u8])) {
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
    common::count_this_thread();
    for file in &files {
        let data = std::fs::read(file).expect("a corpus file");
        let (allocations, bytes) = (common::allocations(), common::allocated_bytes());
        if let Err(panic) = catch_unwind(AssertUnwindSafe(|| check(&data))) {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            failures.push(format!("{}: panicked: {msg}", file.display()));
        }
        let allocations = common::allocations() - allocations;
        let bytes = common::allocated_bytes() - bytes;
        if allocations > MAX_ALLOCATIONS || bytes > MAX_BYTES {
            failures.push(format!(
                "{}: {allocations} allocations of {bytes} bytes in all, more than \
                 {MAX_ALLOCATIONS} or {MAX_BYTES}: a fixed timeout is back, or the work \
                 per input grew (see MAX_ALLOCATIONS)",
                file.display()
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn parse_expr_corpus() {
    run_corpus("parse_expr", &fuzz_support::parse_expr);
}

#[test]
fn load_and_derive_corpus() {
    run_corpus("load_and_derive", &fuzz_support::load_and_derive);
}

/// The generate_all corpus; the fuzz target only looks at the Python files, so here
/// Python itself compiles them (in one process, when python3 is installed).
#[test]
fn generate_all_corpus() {
    let python = std::sync::Mutex::new(Vec::new());
    run_corpus("generate_all", &|data| {
        let files = fuzz_support::generate_all_checked(data);
        python.lock().unwrap().extend(files);
    });
    let python = python.into_inner().unwrap();
    assert!(!python.is_empty(), "no input of the corpus generates code");
    let ok = std::process::Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!("python3 is not installed: the generated Python is not compiled");
        return;
    }
    let dir = std::env::temp_dir().join(format!("baclns-fuzz-python-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut args = vec![
        "-c".to_string(),
        "import sys\nfor f in sys.argv[1:]:\n    compile(open(f, encoding='utf-8').read(), f, 'exec')".to_string(),
    ];
    let mut shown = Vec::new();
    for (i, (name, source)) in python.iter().enumerate() {
        let file = dir.join(format!("{i}.py"));
        std::fs::write(&file, source).unwrap();
        args.push(file.display().to_string());
        shown.push(format!("{i}.py: {name}"));
    }
    let out = std::process::Command::new("python3")
        .args(&args)
        .output()
        .expect("python3 runs");
    assert!(
        out.status.success(),
        "generated Python does not compile:\n{}\n{}",
        String::from_utf8_lossy(&out.stderr),
        shown.join("\n")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
