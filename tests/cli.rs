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
    std::fs::write(&file, "name = \"v\"\nstates = [\"x1\", \"x2\"]\ninput = \"u\"\n[dynamics]\nx1 = \"x1*x2\"\nx2 = \"u\"\n").unwrap();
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
