//! Input errors as users see them: every file of `tests/systems/bad/` through the real binary,
//! plus generated inputs too large to commit, and the usage errors of the command line.
//!
//! Each bad file holds one problem and starts with `# expect: <what the error is about>`. The
//! binary must exit with status 1, print nothing on stdout and exactly one `error: ...` line
//! (optionally followed by one `  hint: ...` line) on stderr, naming the file and the key, and
//! for expression errors the column. The exact stderr is snapshotted in
//! `snapshots/error__<file stem>.snap`; review changes with `cargo insta review`, and CI runs
//! with `INSTA_UPDATE=no`.

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use baclns_codegen::internal::expr::parse::MAX_DEPTH;

/// The committed bad inputs, relative to the crate root (the binary's working directory).
const BAD_DIR: &str = "tests/systems/bad";

/// Generous for a debug build on a slow machine; a hang fails instead of blocking the suite.
const TIME_LIMIT: Duration = Duration::from_secs(120);

/// What one run of the binary did.
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
}

/// Runs the binary with the crate root as the working directory, killing it after `limit`.
fn run_within(args: &[&str], limit: Duration) -> Run {
    let start = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_baclns-codegen"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary starts");
    let mut out_pipe = child.stdout.take().expect("piped stdout");
    let mut err_pipe = child.stderr.take().expect("piped stderr");
    let out_reader = std::thread::spawn(move || {
        let mut buf = Vec::new();
        let _ = out_pipe.read_to_end(&mut buf);
        buf
    });
    let err_reader = std::thread::spawn(move || {
        let mut buf = Vec::new();
        let _ = err_pipe.read_to_end(&mut buf);
        buf
    });
    let status = loop {
        if let Some(status) = child.try_wait().expect("waiting for the binary") {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "`baclns-codegen {}` did not finish within {limit:?}",
                args.join(" ")
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let text = |b: Vec<u8>| String::from_utf8(b).expect("the binary prints UTF-8");
    Run {
        code: status.code(),
        stdout: text(out_reader.join().expect("stdout reader")),
        stderr: text(err_reader.join().expect("stderr reader")),
    }
}

fn run(args: &[&str]) -> Run {
    run_within(args, TIME_LIMIT)
}

/// Everything wrong with `run` as the report of an input error about `file`; empty when it
/// is one. (Collected rather than asserted so that one run reports every bad file.)
fn input_error_problems(what: &str, file: &str, run: &Run) -> Vec<String> {
    let mut problems = Vec::new();
    let mut problem =
        |p: String| problems.push(format!("{what}: {p}\n--- stderr ---\n{}", run.stderr));
    if run.code != Some(1) {
        problem(format!("exit status {:?}, expected 1", run.code));
    }
    if !run.stdout.is_empty() {
        problem(format!("stdout is not empty: {:?}", run.stdout));
    }
    for bad in [
        "panicked",
        "RUST_BACKTRACE",
        "internal error",
        "stack overflow",
    ] {
        if run.stderr.contains(bad) {
            problem(format!("stderr contains {bad:?}"));
        }
    }
    let lines: Vec<&str> = run.stderr.lines().collect();
    let shape_ok = run.stderr.ends_with('\n')
        && match lines.as_slice() {
            [e] => e.starts_with("error: "),
            [e, h] => e.starts_with("error: ") && h.starts_with("  hint: "),
            _ => false,
        };
    if !shape_ok {
        problem("stderr is not one `error:` line and at most one `  hint:` line".to_string());
    }
    if !run.stderr.starts_with(&format!("error: {file}: ")) {
        problem(format!("the message does not start with `error: {file}: `"));
    }
    problems
}

/// The `# expect:` text of a bad file (which may be invalid UTF-8 after its first line).
fn expectation(path: &Path) -> Option<String> {
    let bytes = std::fs::read(path).expect("the bad file is readable");
    let first = bytes.split(|&b| b == b'\n').next()?;
    let first = std::str::from_utf8(first).ok()?;
    first
        .strip_prefix("# expect: ")
        .map(|e| e.trim().to_string())
        .filter(|e| !e.is_empty())
}

/// Whether `s` (the message after the file name) starts with a key (`dynamics.x2: `,
/// `controller.gains[1]: `, `dynamics.x2, column 5: `) or, for errors below the level of keys
/// (TOML syntax, encoding), with a line and column.
fn names_a_key_or_position(s: &str) -> bool {
    if s.starts_with("line ") {
        return s
            .split_once(": ")
            .is_some_and(|(pos, _)| pos.contains(", column "));
    }
    let key_end = s.find([':', ',']).unwrap_or(0);
    key_end > 0
        && s[..key_end]
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_.[]\"".contains(c))
}

/// The settings every snapshot of this file uses: the shared ones, without the expression
/// (the description says what was run).
fn snapshot_settings() -> insta::Settings {
    let mut settings = common::snapshot_settings();
    settings.set_omit_expression(true);
    settings
}

#[test]
fn every_bad_file_is_an_input_error_with_a_snapshot() {
    let mut problems: Vec<String> = Vec::new();
    let mut count = 0;
    snapshot_settings().bind(|| {
        insta::glob!("systems/bad/*.toml", |path| {
            count += 1;
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            let stem = path.file_stem().unwrap().to_string_lossy().to_string();
            let rel = format!("{BAD_DIR}/{name}");

            let Some(expect) = expectation(path) else {
                problems.push(format!("{rel}: the first line is not `# expect: <what>`"));
                return;
            };
            let check = run(&["check", &rel]);
            let check_problems = input_error_problems(&format!("check {rel}"), &rel, &check);
            // A panic or a malformed report is never snapshotted (so that accepting snapshots
            // cannot accept it).
            let well_formed = check_problems.is_empty();
            problems.extend(check_problems);
            let after_file = check
                .stderr
                .get(format!("error: {rel}: ").len()..)
                .unwrap_or("");
            if !names_a_key_or_position(after_file) {
                problems.push(format!(
                    "{rel}: the message names neither a key nor a line and column: {}",
                    check.stderr
                ));
            }
            // An expectation that mentions a column is an expression error: the message must
            // carry that column right after the key.
            if expect.contains("column") && !after_file.contains(", column ") {
                problems.push(format!("{rel}: no column in the message: {}", check.stderr));
            }

            // `law` validates and derives exactly like `check`, so it fails the same way.
            let law = run(&["law", &rel]);
            problems.extend(input_error_problems(&format!("law {rel}"), &rel, &law));
            if law.stderr != check.stderr {
                problems.push(format!(
                    "{rel}: `law` and `check` disagree:\n{}\n{}",
                    law.stderr, check.stderr
                ));
            }

            let mut settings = insta::Settings::clone_current();
            // The snapshot is `error__<stem>`, not glob!'s `<name>@<file>`.
            settings.remove_snapshot_suffix();
            settings.set_description(format!(
                "`baclns-codegen check {rel}` exits with status 1; expected: {expect}"
            ));
            if well_formed {
                settings.bind(|| insta::assert_snapshot!(format!("error__{stem}"), check.stderr));
            }
        });
    });
    assert!(count >= 35, "only {count} bad files");
    assert!(problems.is_empty(), "\n{}", problems.join("\n\n"));
}

// ----- generated inputs ------------------------------------------------------------------------

/// A fresh scratch directory for generated system files.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("errors-{name}"));
    std::fs::create_dir_all(&dir).expect("create the scratch directory");
    dir
}

/// A valid two-state chain whose second equation is `u + <term>`.
fn two_state_system(term: &str) -> String {
    format!(
        "name = \"generated\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n\n[dynamics]\nx1 = \"x2\"\nx2 = \"u + {term}\"\n"
    )
}

/// `x1 + x1 + ... + x1` with `count` terms.
fn repeated_sum(count: usize) -> String {
    let mut s = String::with_capacity(count * 5);
    s.push_str("x1");
    for _ in 1..count {
        s.push_str(" + x1");
    }
    s
}

/// The 10 MB expression: a valid system whose `x2` equation is `u + x1 + x1 + ... + x1`.
/// It is accepted (the parser is linear and collects the sum into one term), so `law` prints a
/// law in which the terms have been added up, within the time limit and without a panic.
#[test]
fn a_ten_megabyte_expression_is_accepted() {
    let terms = 10 * 1024 * 1024 / 5;
    let file = scratch("large").join("large_expression.toml");
    let src = two_state_system(&repeated_sum(terms));
    std::fs::write(&file, &src).unwrap();

    let out = run(&["law", file.to_str().unwrap(), "--format", "json"]);
    assert!(!out.stderr.contains("panicked"), "{}", out.stderr);
    assert_eq!(out.code, Some(0), "{}", out.stderr);
    let json: serde_json::Value = serde_json::from_str(&out.stdout).expect("valid JSON");
    let law = json["law"].as_str().expect("the law is a string");
    // The law cancels the drift 2097152*x1 and adds the cross term -x1 of the textbook
    // design: u = -2097153*x1 - k1*k2*x1 - k1*x2 - k2*x2.
    assert!(law.contains(&format!("-{}*x1", terms + 1)), "{law}");
    assert!(
        law.len() < 1000,
        "the sum was not collected: {} bytes",
        law.len()
    );
}

/// The same 10 MB expression with an unknown identifier at its very end: the error names the
/// key and the exact column, ten million characters in.
#[test]
fn a_ten_megabyte_expression_reports_a_late_column() {
    let terms = 10 * 1024 * 1024 / 5;
    let file = scratch("large").join("large_expression_bad.toml");
    let sum = repeated_sum(terms);
    // "u + " then the sum, then " + ", then the bad name.
    let column = 4 + sum.len() + 3 + 1;
    std::fs::write(&file, two_state_system(&format!("{sum} + nope"))).unwrap();

    let path = file.to_str().unwrap();
    let out = run(&["check", path]);
    let problems = input_error_problems("10 MB expression", path, &out);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    let first = out.stderr.lines().next().unwrap();
    assert_eq!(
        first,
        format!("error: {path}: dynamics.x2, column {column}: the equation of x2 uses the unknown identifier 'nope'")
    );
}

/// 100 000 levels of nesting of every kind the parser nests: the depth limit is reported at the
/// column of the first level beyond it, and nothing overflows the stack.
#[test]
fn deep_nesting_is_a_depth_error_not_a_stack_overflow() {
    const LEVELS: usize = 100_000;
    let dir = scratch("deep");
    // (name, the `x2` term, the column of its first nesting level within the term, the width
    // of one level).
    let cases: [(&str, String, usize, usize); 4] = [
        (
            "parentheses",
            format!("{}x1{}", "(".repeat(LEVELS), ")".repeat(LEVELS)),
            1,
            1,
        ),
        ("unary_minus", format!("{}x1", "-".repeat(LEVELS)), 1, 1),
        (
            "calls",
            format!("{}x1{}", "sin(".repeat(LEVELS), ")".repeat(LEVELS)),
            1,
            4,
        ),
        // `x1^x1^...`: each `^` nests, and the first `^` is at column 3 of the term.
        ("powers", format!("{}x1", "x1^".repeat(LEVELS)), 3, 3),
    ];
    for (name, term, first, width) in cases {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, two_state_system(&term)).unwrap();
        let path = file.to_str().unwrap();
        let out = run(&["check", path]);
        let problems = input_error_problems(name, path, &out);
        assert!(problems.is_empty(), "{}", problems.join("\n"));
        // "u + " is 4 columns; the level MAX_DEPTH + 1 is rejected.
        let column = 4 + first + MAX_DEPTH * width;
        assert_eq!(
            out.stderr,
            format!(
                "error: {path}: dynamics.x2, column {column}: expression nested too deeply (more than {MAX_DEPTH} levels)\n"
            ),
            "{name}"
        );
    }

    // The same in the reference, which has its own key.
    let file = dir.join("reference.toml");
    std::fs::write(
        &file,
        format!(
            "{}\n[controller]\nreference = \"{}t{}\"\n",
            two_state_system("x1"),
            "(".repeat(LEVELS),
            ")".repeat(LEVELS)
        ),
    )
    .unwrap();
    let path = file.to_str().unwrap();
    let out = run(&["check", path]);
    assert_eq!(
        out.stderr,
        format!(
            "error: {path}: controller.reference, column {}: expression nested too deeply (more than {MAX_DEPTH} levels)\n",
            MAX_DEPTH + 1
        )
    );
    assert_eq!(out.code, Some(1));
}

/// Deeply nested TOML values (arrays, inline tables, dotted keys) are refused by the TOML
/// reader with a position, not a stack overflow.
#[test]
fn deeply_nested_toml_is_a_syntax_error() {
    const LEVELS: usize = 100_000;
    let dir = scratch("deep-toml");
    let base = two_state_system("x1");
    let cases = [
        (
            "arrays",
            format!(
                "{base}\n[controller]\ngains = {}{}\n",
                "[".repeat(LEVELS),
                "]".repeat(LEVELS)
            ),
        ),
        (
            "inline_tables",
            format!(
                "junk = {}1{}\n{base}",
                "{a = ".repeat(LEVELS),
                "}".repeat(LEVELS)
            ),
        ),
        (
            "dotted_key",
            format!("junk{} = 1\n{base}", ".a".repeat(LEVELS)),
        ),
    ];
    for (name, src) in cases {
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, src).unwrap();
        let path = file.to_str().unwrap();
        let out = run(&["check", path]);
        let problems = input_error_problems(name, path, &out);
        assert!(problems.is_empty(), "{}", problems.join("\n"));
        let rest = &out.stderr[format!("error: {path}: ").len()..];
        assert!(
            rest.starts_with("line ") && rest.contains(", column "),
            "{name}: {}",
            out.stderr
        );
    }
}

// ----- the command line ------------------------------------------------------------------------

/// A usage error: status 2, clap's message (pointing at `--help`) on stderr, nothing on
/// stdout, no panic.
fn assert_usage_error(args: &[&str]) {
    let out = run(args);
    assert_eq!(out.code, Some(2), "{args:?}: {}", out.stderr);
    assert!(out.stdout.is_empty(), "{args:?}: {}", out.stdout);
    assert!(
        out.stderr.starts_with("error: "),
        "{args:?}: {}",
        out.stderr
    );
    assert!(
        out.stderr.contains("try '--help'"),
        "{args:?}: {}",
        out.stderr
    );
    assert!(!out.stderr.contains("panicked"), "{args:?}: {}", out.stderr);
}

#[test]
fn usage_errors_exit_2() {
    // Without a command, clap prints the help (to stderr) instead of an `error:` line.
    let out = run(&[]);
    assert_eq!(out.code, Some(2), "{}", out.stderr);
    assert!(out.stdout.is_empty(), "{}", out.stdout);
    assert!(
        out.stderr.contains("Usage: baclns-codegen --target TARGET")
            && out.stderr.contains("baclns-codegen <COMMAND>"),
        "{}",
        out.stderr
    );

    assert_usage_error(&["frobnicate", "examples/pendulum.toml"]);
    assert_usage_error(&["check"]);
    assert_usage_error(&["law"]);
    assert_usage_error(&["law", "examples/pendulum.toml", "--format", "yaml"]);
    assert_usage_error(&["law", "examples/pendulum.toml", "--format"]);
    assert_usage_error(&["check", "examples/pendulum.toml", "--no-such-flag"]);
    assert_usage_error(&["check", "examples/pendulum.toml", "examples/pendulum.toml"]);
    // A usage error wins over an input error: the bad file is never read.
    assert_usage_error(&[
        "law",
        "tests/systems/bad/syntax_unclosed_paren.toml",
        "--format",
        "yaml",
    ]);
}

#[test]
fn a_missing_file_is_an_input_error_naming_it() {
    for cmd in ["check", "law"] {
        let file = "tests/systems/no_such_system.toml";
        let out = run(&[cmd, file]);
        let problems = input_error_problems(cmd, file, &out);
        assert!(problems.is_empty(), "{}", problems.join("\n"));
        assert!(
            out.stderr
                .starts_with(&format!("error: {file}: cannot read the file: ")),
            "{}",
            out.stderr
        );
    }
}

#[test]
fn a_directory_is_an_input_error_naming_it() {
    let out = run(&["check", BAD_DIR]);
    let problems = input_error_problems("directory", BAD_DIR, &out);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(
        out.stderr
            .starts_with(&format!("error: {BAD_DIR}: cannot read the file: ")),
        "{}",
        out.stderr
    );
}

#[test]
fn law_fails_like_check_in_every_format() {
    let rel = format!("{BAD_DIR}/dynamics_unknown_identifier.toml");
    let check = run(&["check", &rel]);
    for format in ["text", "latex", "json"] {
        let law = run(&["law", &rel, "--format", format]);
        assert_eq!(law.code, Some(1), "{format}");
        assert!(law.stdout.is_empty(), "{format}: {}", law.stdout);
        assert_eq!(law.stderr, check.stderr, "{format}");
    }
}

// ----- known crashes and false alarms on well-formed input (found by mutation) -----------------

/// Runs `check` on a generated two-state system with the given equations and extra tables.
fn check_generated(name: &str, x1: &str, x2: &str, extra: &str, limit: Duration) -> Run {
    let file = scratch("regressions").join(format!("{name}.toml"));
    std::fs::write(
        &file,
        format!(
            "name = \"generated\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n{extra}\n[dynamics]\nx1 = \"{x1}\"\nx2 = \"{x2}\"\n"
        ),
    )
    .unwrap();
    run_within(&["check", file.to_str().unwrap()], limit)
}

/// Well-formed inputs with huge powers: whatever the verdict (a law, or an input error), the
/// binary must neither crash nor hang. `Pool::expand_node` used to allocate `vec![base; k]`
/// for `(sum)^k` ("capacity overflow", or an OOM abort), recurse without end on a sum to a
/// power beyond `usize`, fold `1e1000^1000` into a 3-million-bit constant, panic on
/// `2^(100000.5)` (whose integer part did not fold) and expand `(x1^2 + 1)^1000` term by
/// term just to learn that it is not zero.
#[test]
fn huge_powers_neither_crash_nor_hang() {
    let cases = [
        ("sum_to_1e400", "x2 + (x1 + 1)^1e400", "u"),
        ("coefficient_to_1e400", "x2*(x1^2 + 1)^1e400", "u"),
        ("input_coefficient_to_1e30", "x2", "u*(x1^2 + 1)^1e30"),
        ("sum_to_1e11", "x2", "u + (x1 + 1)^100000000000"),
        ("constant_1e1000_to_1000", "x2 + 1e1000^1000", "u"),
        ("coefficient_to_1000", "x2*(x1^2 + 1)^1000", "u"),
        ("half_integer_power_of_2", "x2 + 2^(100000.5)", "u"),
        (
            "sum_to_huge_half_integer",
            "x2 + (x1^2 + 1)^(1e30 + 0.5)",
            "u",
        ),
        (
            "over_huge_constant",
            "x2 + 1/(1e1000^1000) + x1/(x1^2 + 1)^1e20",
            "u",
        ),
        ("minus_one_to_1e400", "x2 + (-1)^(1e400 + 1)*x1", "u"),
    ];
    for (name, x1, x2) in cases {
        let out = check_generated(name, x1, x2, "", Duration::from_secs(30));
        assert!(
            matches!(out.code, Some(0 | 1)) && !out.stderr.contains("panicked"),
            "{name}: exit {:?}\n{}",
            out.code,
            out.stderr
        );
    }
}

/// Valid systems whose certificate used to be reported as failing ("internal error"): the
/// normal form did not cancel `exp(a)*exp(-a)` or `e*(1/e)` (products of exponentials now
/// merge), and non-finite sample values (a gain of 1e308) made the numeric check fail a
/// proof that holds (such points are now skipped, and when none is finite the exact proof
/// decides and the summary says so). Each must be certified. (A constant beyond f64, such as
/// `1e400`, is refused by validation: see `tests/systems/bad/constant_*.toml`.)
#[test]
fn certificates_of_valid_systems_hold() {
    let cases = [
        ("exp_coefficient", "x2", "u*exp(-x1^2)", ""),
        ("divided_by_e", "x2", "u/e", ""),
        ("exp_products", "x2*exp(x1)*exp(2*x1)", "u*exp(-3*x1)", ""),
        (
            "huge_gain",
            "x2",
            "u",
            "[controller]\ngains = [1e308, 1.0]\n",
        ),
    ];
    for (name, x1, x2, extra) in cases {
        let out = check_generated(name, x1, x2, extra, TIME_LIMIT);
        assert!(
            out.code == Some(0)
                && out.stdout.contains("certified")
                && !out.stdout.contains("NaN")
                && !out.stderr.contains("internal error")
                && !out.stderr.contains("panicked"),
            "{name}: exit {:?}\n{}{}",
            out.code,
            out.stdout,
            out.stderr
        );
    }
}
