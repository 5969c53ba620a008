//! Snapshots of `law --format text|latex|json` for every example system, produced by the real
//! binary. Review changes with `cargo insta review`; CI runs with `INSTA_UPDATE=no`.
//!
//! Inside `insta::glob!` a snapshot that differs is counted, not raised, and the glob fails
//! at the end listing every one, so each (example, format) is reported on its own. Keep
//! this the binary's only glob test: insta's count of failures is one per process, so two
//! globs running in parallel threads would blame each other's failures.

mod common;

use std::process::Command;

fn run_law(path: &str, format: &str) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_baclns-codegen"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(["law", path, "--format", format])
        .output()
        .expect("the binary runs");
    assert!(
        out.status.success(),
        "{path}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

#[test]
fn law_outputs() {
    common::snapshot_settings().bind(|| {
        // The adaptive examples are in a folder of their own (no target generates their
        // code yet, and the code generation tests take every `examples/*.toml`).
        insta::glob!("../examples", "{*.toml,adaptive/*.toml}", |path| {
            let name = path.file_stem().unwrap().to_string_lossy().to_string();
            let examples = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
            let inside = path.strip_prefix(&examples).expect("under examples/");
            let rel = format!("examples/{}", inside.display());
            for format in ["text", "latex", "json"] {
                insta::assert_snapshot!(format!("law__{name}.{format}"), run_law(&rel, format));
            }
        });
    });
}

/// A long law is broken over lines at its top-level `+` / `-` inside `aligned`; a short
/// one stays on one line.
#[test]
fn long_latex_laws_are_broken_over_lines() {
    let latex = run_law("examples/varying_gain.toml", "latex");
    let start = latex.find("\nu &= ").unwrap_or_else(|| panic!("{latex}")) + 1;
    let end = start
        + latex[start..]
            .find("\\end{aligned}")
            .expect("an aligned block");
    let u = &latex[start..end];
    assert!(u.starts_with("u &= \\begin{aligned}[t]\n&"), "{u}");
    let breaks = u.matches(" \\\\\n&{} ").count();
    assert!(breaks >= 3, "{breaks} breaks: {u}");
    // Lines pack terms up to 100 characters (plus `&{} ` and ` \\`); a single term
    // longer than that (two fractions here) gets a line of its own.
    for line in latex.lines() {
        let n = line.chars().count();
        assert!(n <= 125, "{n} chars: {line}");
    }
    assert!(
        latex.lines().filter(|l| l.chars().count() > 107).count() <= 2,
        "{latex}"
    );
    assert_eq!(
        latex.matches("\\begin{aligned}").count(),
        latex.matches("\\end{aligned}").count()
    );
    let short = run_law("examples/double_integrator.toml", "latex");
    assert!(!short.contains("aligned"), "{short}");
}
