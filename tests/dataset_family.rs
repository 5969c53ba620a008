//! Bad family files and bad `dataset` arguments through the real binary: exit status 1,
//! nothing on stdout, one `error:` line (and at most one `hint:` line) naming the file, the
//! key and the line and column of the value. One test per rule, each with the exact message.
#![cfg(feature = "dataset")]

use std::path::PathBuf;
use std::process::Command;

/// A valid family; each case edits one line of it.
const GOOD: &str = r#"name = "demo"
decimals = 2

[states]
n = [2, 3]

[drift]
library = ["poly", "sin"]
max_degree = 2
coefficients = [-1.0, 1.0]

[input]
forms = ["constant"]
constant = [0.5, 2.0]

[controller]
gains = [1.0, 3.0]

[simulation]
t_final = 1.0
dt = 0.01
samples = 11
"#;

fn temp_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("baclns-family-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `dataset` on `family` (written to `NAME.toml`) with `args`; returns (status, stdout,
/// stderr).
fn run(name: &str, family: &str, args: &[&str]) -> (Option<i32>, String, String) {
    let dir = temp_dir();
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, family).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_baclns-codegen"))
        .current_dir(&dir)
        .args(["dataset", "--family", &format!("{name}.toml")])
        .args(args)
        .args(["-o", &format!("out-{name}")])
        .output()
        .unwrap();
    (
        out.status.code(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

/// `GOOD` with the line starting with `from` replaced by `to` (or `to` appended when `from`
/// is empty) must fail with exactly `expected` on stderr.
fn case(name: &str, from: &str, to: &str, expected: &str) {
    let family = if from.is_empty() {
        format!("{GOOD}{to}\n")
    } else {
        let mut found = false;
        let lines: Vec<String> = GOOD
            .lines()
            .map(|l| {
                if !found && l.starts_with(from) {
                    found = true;
                    to.to_string()
                } else {
                    l.to_string()
                }
            })
            .collect();
        assert!(found, "{from}");
        lines.join("\n") + "\n"
    };
    let (code, stdout, stderr) = run(name, &family, &["--count", "10", "--seed", "1"]);
    assert_eq!(code, Some(1), "{name}: {stderr}");
    assert_eq!(stdout, "", "{name}");
    assert_eq!(stderr, format!("{expected}\n"), "{name}");
}

#[test]
fn the_good_family_writes_a_dataset() {
    let (code, stdout, stderr) = run("good", GOOD, &["--count", "10", "--seed", "1"]);
    assert_eq!(code, Some(0), "{stderr}");
    assert!(
        stdout.contains("part-00000-of-00001.parquet: ids 0..10"),
        "{stdout}"
    );
}

#[test]
fn unknown_key() {
    case(
        "unknown_key",
        "max_degree",
        "max_degre = 2",
        "error: unknown_key.toml: drift.max_degre: line 9, column 13: unknown key 'max_degre' in [drift]\n  hint: did you mean 'max_degree'? [drift] accepts library, max_degree, max_factors, min_terms, max_terms, coefficients",
    );
}

#[test]
fn unknown_top_level_table() {
    case(
        "unknown_table",
        "",
        "[plant]\nx = 1",
        "error: unknown_table.toml: plant: line 23, column 1: unknown top-level key 'plant'\n  hint: the top level accepts name, description, decimals, states, drift, input, parameters, controller, simulation",
    );
}

#[test]
fn empty_term_library() {
    case(
        "empty_library",
        "library",
        "library = []",
        "error: empty_library.toml: drift.library: line 8, column 11: the term library is empty\n  hint: list at least one of \"poly\", \"sin\", \"cos\", \"gauss\", \"tanh\"",
    );
}

#[test]
fn unknown_library_factor() {
    case(
        "unknown_factor",
        "library",
        "library = [\"poly\", \"sinh\"]",
        "error: unknown_factor.toml: drift.library[1]: line 8, column 20: unknown value \"sinh\", expected one of \"poly\", \"sin\", \"cos\", \"gauss\", \"tanh\"",
    );
}

#[test]
fn n_out_of_range() {
    case(
        "n_zero",
        "n = ",
        "n = [0, 3]",
        "error: n_zero.toml: states.n[0]: line 5, column 6: the number of states must be within 1..=32, found 0",
    );
    case(
        "n_too_large",
        "n = ",
        "n = [2, 33]",
        "error: n_too_large.toml: states.n[1]: line 5, column 9: the number of states must be within 1..=32, found 33",
    );
}

#[test]
fn inverted_and_negative_ranges() {
    case(
        "inverted_n",
        "n = ",
        "n = [3, 2]",
        "error: inverted_n.toml: states.n: line 5, column 5: states.n is the range [3, 2], whose low end is above its high end\n  hint: write [lo, hi] with lo <= hi",
    );
    case(
        "inverted_coefficients",
        "coefficients",
        "coefficients = [1.0, -1.0]",
        "error: inverted_coefficients.toml: drift.coefficients: line 10, column 16: drift.coefficients is the range [1, -1], whose low end is above its high end\n  hint: write [lo, hi] with lo <= hi",
    );
    case(
        "negative_gains",
        "gains",
        "gains = [-1.0, 3.0]",
        "error: negative_gains.toml: controller.gains[0]: line 17, column 10: controller.gains must be a range of positive numbers, found -1\n  hint: write [lo, hi] with 0 < lo <= hi",
    );
    case(
        "negative_input_constant",
        "constant",
        "constant = [-0.5, 2.0]",
        "error: negative_input_constant.toml: input.constant[0]: line 14, column 13: input.constant must be a range of positive numbers, found -0.5\n  hint: write [lo, hi] with 0 < lo <= hi",
    );
    case(
        "negative_dt",
        "dt",
        "dt = -0.01",
        "error: negative_dt.toml: simulation.dt: line 21, column 6: simulation.dt must be a positive number, found -0.01",
    );
}

#[test]
fn samples_that_do_not_divide_the_steps() {
    case(
        "samples",
        "samples",
        "samples = 7",
        "error: samples.toml: simulation.samples: line 22, column 11: 7 samples split the 100 steps of t_final / dt into 6 intervals, which do not divide them\n  hint: choose samples - 1 as a divisor of t_final / dt",
    );
}

#[test]
fn a_syntax_error_has_its_line_and_column() {
    case(
        "syntax",
        "max_degree",
        "max_degree = = 2",
        "error: syntax.toml: line 9, column 14: extra `=`, expected nothing",
    );
}

#[test]
fn count_zero() {
    let (code, stdout, stderr) = run("count", GOOD, &["--count", "0", "--seed", "1"]);
    assert_eq!((code, stdout.as_str()), (Some(1), ""));
    assert_eq!(
        stderr,
        "error: --count 0: a dataset needs at least one row\n"
    );
}

#[test]
fn shard_index_not_below_the_shard_count() {
    let (code, stdout, stderr) = run(
        "shard",
        GOOD,
        &["--count", "10", "--seed", "1", "--shard", "4/4"],
    );
    assert_eq!((code, stdout.as_str()), (Some(1), ""));
    assert_eq!(
        stderr,
        "error: --shard 4/4: the shard index I must be below K (shards are numbered 0..K-1)\n"
    );
}

#[test]
fn a_malformed_shard_is_a_usage_error() {
    let (code, _, stderr) = run(
        "shard_usage",
        GOOD,
        &["--count", "10", "--seed", "1", "--shard", "4"],
    );
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("expected I/K"), "{stderr}");
}
