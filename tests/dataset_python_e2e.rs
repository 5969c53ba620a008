//! The dataset read by its users' tools: pyarrow and Hugging Face `datasets`
//! (`tests/python/check_dataset.py`), and the Ray driver `examples/dataset_ray.py` on a local
//! Ray (`tests/python/check_dataset_ray.py`).
//!
//! The Python is `BACLNS_PYTHON` (`.ci/run` sets it to a virtual environment with pyarrow,
//! datasets and ray), else `python3`. Without the packages a test skips with a printed
//! reason, and fails under `BACLNS_REQUIRE_ALL_TOOLS=1`.
#![cfg(feature = "dataset")]

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

fn python() -> String {
    std::env::var("BACLNS_PYTHON").unwrap_or_else(|_| "python3".to_string())
}

/// Whether `python` imports `modules`; otherwise skips (or fails when every tool is required).
fn have(modules: &str) -> bool {
    let ok = Command::new(python())
        .args(["-c", &format!("import {modules}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        let why = format!("{} cannot import {modules}", python());
        if std::env::var_os("BACLNS_REQUIRE_ALL_TOOLS").is_some_and(|v| v == "1") {
            panic!("{why} (BACLNS_REQUIRE_ALL_TOOLS=1)");
        }
        eprintln!("skipping: {why}");
    }
    ok
}

fn work_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("baclns-py-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One check at a time: both derive on every core.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs `script` and fails on its failure. Its time is printed, not asserted (a busy machine
/// is not a bug): `.ci/run`'s log shows it against the 3-minute budget of the Ray check.
fn run_check(script: &str, name: &str) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let start = Instant::now();
    let out = Command::new(python())
        .arg(root.join("tests/python").join(script))
        .arg(env!("CARGO_BIN_EXE_baclns-codegen"))
        .arg(root.join("tests/dataset/family.toml"))
        .arg(work_dir(name))
        .current_dir(&root)
        .output()
        .unwrap();
    let elapsed = start.elapsed();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{script} failed\n--- stdout ---\n{stdout}\n--- stderr ---\n{stderr}"
    );
    eprintln!("{stdout}");
    eprintln!("{script} took {:.1} s", elapsed.as_secs_f64());
}

#[test]
fn pyarrow_and_datasets_read_the_rows_and_every_law_rechecks() {
    if have("pyarrow, datasets") {
        run_check("check_dataset.py", "read");
    }
}

#[test]
fn ray_shards_equal_a_single_process_run() {
    if have("pyarrow, ray") {
        run_check("check_dataset_ray.py", "ray");
    }
}
