//! The command line as users drive it: exit codes, streams and byte-identical reruns.

use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_baclns-codegen"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn check_succeeds_on_every_example_with_a_summary_on_stdout() {
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let rel = format!("examples/{}", path.file_name().unwrap().to_string_lossy());
        let out = run(&["check", &rel]);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{rel}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8(out.stdout).unwrap();
        assert!(stdout.starts_with(&format!("{rel}: ok: ")), "{stdout}");
    }
}

#[test]
fn law_output_is_byte_identical_across_processes() {
    for format in ["text", "latex", "json"] {
        let a = run(&["law", "examples/jerk_tracking.toml", "--format", format]);
        let b = run(&["law", "examples/jerk_tracking.toml", "--format", format]);
        assert!(a.status.success());
        assert_eq!(a.stdout, b.stdout, "{format}");
        assert!(a.stderr.is_empty());
    }
}

#[test]
fn warnings_go_to_stderr_and_do_not_fail() {
    let dir = std::env::temp_dir().join(format!("baclns-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("vanish.toml");
    std::fs::write(&file, "name = \"v\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[dynamics]\nx1 = \"(x1 + 2)*x2\"\nx2 = \"u\"\n").unwrap();
    let out = run(&["law", file.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.starts_with("warning: the coefficient of x2 in dynamics.x1"),
        "{stderr}"
    );
    assert!(String::from_utf8(out.stdout).unwrap().contains("u = "));
}

#[test]
fn json_is_valid_and_has_the_interface_keys() {
    let out = run(&["law", "examples/pendulum.toml", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    for key in [
        "name",
        "method",
        "states",
        "input",
        "parameters",
        "gains",
        "chain",
        "errors",
        "virtual_controls",
        "law",
        "lyapunov",
        "lyapunov_derivative",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    assert_eq!(v["parameters"]["g"], 9.81);
    assert_eq!(v["gains"]["k2"], 3.0);
    // Parameters keep the file's order.
    let keys: Vec<&String> = v["parameters"].as_object().unwrap().keys().collect();
    assert_eq!(keys, ["m", "l", "b", "g"]);
}

/// Whether `gcc` runs; with `BACLNS_REQUIRE_ALL_TOOLS=1` its absence fails the test.
fn have_gcc(test: &str) -> bool {
    let ok = Command::new("gcc")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("BACLNS_REQUIRE_ALL_TOOLS").is_none(),
            "{test}: gcc is required (BACLNS_REQUIRE_ALL_TOOLS is set)"
        );
        eprintln!("SKIPPED {test}: gcc is not installed");
    }
    ok
}

fn scratch(test: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("baclns-cli-{}", std::process::id()))
        .join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn target_c_prints_a_header_that_compiles_on_its_own() {
    let out = run(&["--target", "c", "examples/pendulum.toml"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let header = String::from_utf8(out.stdout).unwrap();
    assert!(
        header.contains("static inline double pendulum_control("),
        "{header}"
    );
    assert!(
        header.contains("from pendulum.toml — do not edit"),
        "{header}"
    );
    if !have_gcc("target_c_prints_a_header_that_compiles_on_its_own") {
        return;
    }
    let dir = scratch("header");
    std::fs::write(dir.join("pendulum.h"), &header).unwrap();
    // The header alone as a translation unit, and included twice (the guard) by a user.
    std::fs::write(
        dir.join("main.c"),
        "#include \"pendulum.h\"\n#include \"pendulum.h\"\n#include <stdio.h>\nint main(void) {\n    const double x[PENDULUM_N] = {0.5, -0.25};\n    printf(\"%.17g\\n\", pendulum_control(x, &PENDULUM_PARAMS_DEFAULT));\n    return 0;\n}\n",
    )
    .unwrap();
    let flags = [
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Wpedantic",
        "-Wconversion",
        "-Werror",
    ];
    let alone = Command::new("gcc")
        .args(flags)
        .args(["-fsyntax-only", "-x", "c", "pendulum.h"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        alone.status.success(),
        "{}",
        String::from_utf8_lossy(&alone.stderr)
    );
    let build = Command::new("gcc")
        .args(flags)
        .args(["main.c", "-o", "main", "-lm"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(
        build.status.success(),
        "{}",
        String::from_utf8_lossy(&build.stderr)
    );
    let ran = Command::new(dir.join("main")).output().unwrap();
    let u: f64 = String::from_utf8(ran.stdout)
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    // tau = b*omega + m*g*l*sin(theta) - m*l^2*((1 + k1*k2)*theta + (k1 + k2)*omega)
    let expected = 0.1 * -0.25 + 9.81 * 0.5f64.sin() - (7.0 * 0.5 + 5.0 * -0.25);
    assert!(
        (u - expected).abs() <= 1e-12 * expected.abs(),
        "{u} vs {expected}"
    );
}

#[test]
fn every_target_is_byte_identical_across_processes() {
    let dirs = [scratch("identical-a"), scratch("identical-b")];
    for target in ["c", "rust", "python", "matlab", "ros2"] {
        for sys in ["examples/jerk_tracking.toml", "examples/jerk_external.toml"] {
            if target != "ros2" {
                let a = run(&["--target", target, sys]);
                let b = run(&["--target", target, sys]);
                assert!(a.status.success(), "{target} {sys}");
                assert_eq!(a.stdout, b.stdout, "{target} {sys}: stdout differs");
            }
            for dir in &dirs {
                let out = run(&["--target", target, "-o", dir.to_str().unwrap(), sys]);
                assert!(
                    out.status.success(),
                    "{target} {sys}: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
    }
    let listing = |d: &std::path::Path| {
        let mut files = Vec::new();
        let mut stack = vec![d.to_path_buf()];
        while let Some(p) = stack.pop() {
            for e in std::fs::read_dir(&p).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else {
                    files.push((
                        p.strip_prefix(d).unwrap().to_path_buf(),
                        std::fs::read(&p).unwrap(),
                    ));
                }
            }
        }
        files.sort();
        files
    };
    let (a, b) = (listing(&dirs[0]), listing(&dirs[1]));
    assert!(a.len() >= 10, "{} files", a.len());
    assert_eq!(a, b);
}

#[test]
fn target_with_output_writes_only_what_changed() {
    let dir = scratch("rewrite");
    let d = dir.to_str().unwrap();
    let first = run(&["--target", "c", "-o", d, "examples/pendulum.toml"]);
    assert!(first.status.success());
    assert_eq!(
        String::from_utf8(first.stderr).unwrap(),
        format!("wrote {d}/pendulum.c\nwrote {d}/pendulum.h\n")
    );
    let mtime = |f: &str| std::fs::metadata(dir.join(f)).unwrap().modified().unwrap();
    let before = (mtime("pendulum.c"), mtime("pendulum.h"));
    std::thread::sleep(std::time::Duration::from_millis(20));
    let again = run(&["--target", "c", "-o", d, "examples/pendulum.toml"]);
    assert!(again.status.success());
    assert_eq!(
        String::from_utf8(again.stderr).unwrap(),
        format!("unchanged {d}/pendulum.c\nunchanged {d}/pendulum.h\n")
    );
    assert_eq!((mtime("pendulum.c"), mtime("pendulum.h")), before);
    assert!(again.stdout.is_empty());
}

#[test]
fn target_usage_errors_exit_2_and_input_errors_exit_1() {
    for (args, code, needle) in [
        (
            &["--target", "ros2", "examples/pendulum.toml"][..],
            2,
            "pass -o DIR",
        ),
        (
            &[
                "--target",
                "python",
                "--float",
                "f32",
                "examples/pendulum.toml",
            ][..],
            2,
            "single precision",
        ),
        (
            &["--target", "java", "examples/pendulum.toml"][..],
            2,
            "possible values",
        ),
        (&["--target", "c"][..], 2, "SYS.toml"),
        (&["examples/pendulum.toml"][..], 2, "--target"),
        (&[][..], 2, "Usage: baclns-codegen --target TARGET"),
        (
            &["--target", "c", "examples/does_not_exist.toml"][..],
            1,
            "examples/does_not_exist.toml",
        ),
    ] {
        let out = run(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

/// A full disk (or a closed pipe) under standard output is an error: a build script or a
/// redirect must notice the truncated file.
#[test]
fn a_failed_write_to_standard_output_exits_1() {
    let full = std::path::Path::new("/dev/full");
    if !full.exists() {
        eprintln!("skipping: this system has no /dev/full");
        return;
    }
    for args in [
        &["--target", "c", "examples/pendulum.toml"][..],
        &["law", "examples/pendulum.toml", "--format", "json"][..],
        &["check", "examples/pendulum.toml"][..],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_baclns-codegen"))
            .args(args)
            .stdout(std::fs::File::create(full).unwrap())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let stderr = String::from_utf8(out.stderr).unwrap();
        assert!(
            stderr.starts_with("error: <standard output>: cannot write the file: "),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn check_rejects_an_unstable_sample_period_and_accepts_one_below_ts_star() {
    // examples/flexible_joint.toml: Ts* = 0.307 ms; its own period, 0.2 ms, is stable.
    let ok = run(&["check", "examples/flexible_joint.toml"]);
    assert_eq!(ok.status.code(), Some(0));
    let stdout = String::from_utf8(ok.stdout).unwrap();
    assert!(
        stdout.contains("at Ts = 0.0002 s: spectral radius 0.99")
            && stdout.contains("(stable); largest stable period Ts* = 0.0003066"),
        "{stdout}"
    );
    let below = run(&[
        "check",
        "examples/flexible_joint.toml",
        "--sample-period",
        "0.0003",
    ]);
    assert_eq!(
        below.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&below.stderr)
    );

    // At 1 kHz the sampled loop is unstable: exit 1, both numbers in the one message.
    let bad = run(&[
        "check",
        "examples/flexible_joint.toml",
        "--sample-period",
        "0.001",
    ]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(bad.stdout.is_empty());
    let stderr = String::from_utf8(bad.stderr).unwrap();
    assert!(
        stderr.starts_with("error: examples/flexible_joint.toml: controller.sample_period: ")
            && stderr.contains("spectral radius 1.009")
            && stderr.contains("Ts* = 0.0003066"),
        "{stderr}"
    );

    // A period that is not a positive number is a usage error.
    let usage = run(&[
        "check",
        "examples/flexible_joint.toml",
        "--sample-period",
        "-1",
    ]);
    assert_eq!(usage.status.code(), Some(2));
}
