//! Text from the input never becomes code: the system file's path (which may hold line
//! breaks) and its description reach generated files only inside comments, docstrings
//! and strings, whatever characters they hold. Each generated file is compiled, imported
//! or parsed where the tool is installed, and its lines are checked for the injected code.

mod codegen_support;

use std::path::{Path, PathBuf};

use baclns_codegen::{Config, Target};
use codegen_support::harness::{no_compile, run, C_FLAGS};
use codegen_support::have_tool;

/// Code in each target's syntax that must never appear as a line of generated code.
const INJECTED: &[&str] = &[
    "print(\"INJECTED\")",
    "#error INJECTED",
    "compile_error!(\"INJECTED\");",
    "message(FATAL_ERROR INJECTED)",
    "disp('INJECTED')",
    "use_sim_time: true",
];

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("baclns-hostile-{}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const SYSTEM: &str = r#"
name = "hostile"
states = ["x1", "x2"]
input = "u"

[parameters]
a = 1.0

[dynamics]
x1 = "x2"
x2 = "a*sin(x1) + u"

[controller]
gains = [1.0, 2.0]
"#;

/// Generates every target for `file` into `out/<target>/`, and returns the files.
fn generate_all(file: &Path, out: &Path) -> Vec<(Target, PathBuf)> {
    let mut files = Vec::new();
    for t in Target::ALL {
        let dir = out.join(t.name());
        let generated = Config::new().target(t).generate(&[file]).unwrap();
        baclns_codegen::write_files(&dir, &generated).unwrap();
        files.extend(generated.iter().map(|f| (t, dir.join(&f.path))));
    }
    files
}

/// No line of any generated file is (or ends a comment into) injected code.
fn assert_no_injected_line(files: &[(Target, PathBuf)]) {
    for (t, f) in files {
        let text = std::fs::read_to_string(f).unwrap();
        for line in text.lines() {
            let trimmed = line.trim_start();
            for bad in INJECTED {
                assert!(
                    !trimmed.starts_with(bad),
                    "{t}: {} has the injected line `{line}`",
                    f.display()
                );
            }
            let comment = ["//", "#", "%"].iter().any(|m| trimmed.starts_with(m));
            assert!(
                !(comment && (line.ends_with('\\') || line.ends_with("??/"))),
                "{t}: {}: a comment line continues onto the next: `{line}`",
                f.display()
            );
        }
        for c in text.chars() {
            assert!(
                c == '\n' || !c.is_control() && !matches!(c, '\u{2028}' | '\u{2029}'),
                "{t}: {} holds {c:?}",
                f.display()
            );
        }
    }
}

/// Compiles, imports or parses what the installed tools can check; none may run or
/// include injected code.
fn check_with_tools(test: &str, out: &Path) {
    if no_compile(test) {
        return;
    }
    if have_tool("gcc", &["--version"], test) {
        let dir = out.join("c");
        let mut args: Vec<&str> = C_FLAGS.to_vec();
        args.extend(["-Wcomment", "-Wtrigraphs", "-fsyntax-only", "hostile.c"]);
        run(&dir, "gcc", &args);
    }
    if have_tool("rustc", &["--version"], test) {
        let dir = out.join("rust");
        run(
            &dir,
            "rustc",
            &[
                "--edition",
                "2021",
                "--crate-type",
                "lib",
                "--emit=metadata",
                "hostile.rs",
            ],
        );
    }
    if have_tool("python3", &["--version"], test) {
        let dir = out.join("python");
        let printed = run(
            &dir,
            "python3",
            &["-c", "import sys; sys.path.insert(0, '.'); import hostile; print(hostile.__doc__ is not None)"],
        );
        assert_eq!(printed.trim(), "True", "importing printed {printed:?}");
        let launch = out.join("ros2/hostile_controller/launch");
        run(
            &launch,
            "python3",
            &["-m", "py_compile", "hostile_controller.launch.py"],
        );
        let yaml = out.join("ros2/hostile_controller/config/hostile_controller.yaml");
        if have_tool("python3", &["-c", "import yaml"], test) {
            let keys = run(
                out,
                "python3",
                &[
                    "-c",
                    "import sys, yaml; d = yaml.safe_load(open(sys.argv[1])); print(sorted(d), sorted(d['hostile_controller']['ros__parameters']))",
                    yaml.to_str().unwrap(),
                ],
            );
            assert_eq!(
                keys.trim(),
                "['hostile_controller'] ['a', 'k1', 'k2']",
                "the parameter file holds exactly the system's parameters"
            );
        }
    }
}

#[test]
fn a_path_with_line_breaks_stays_inside_comments() {
    let test = "hostile_path";
    let dir = scratch(test);
    let name = format!("sys\n{}\n.toml", INJECTED.join("\n"));
    let file = dir.join(name);
    std::fs::write(&file, SYSTEM).unwrap();
    let out = dir.join("out");
    let files = generate_all(&file, &out);
    assert_no_injected_line(&files);
    let c = std::fs::read_to_string(out.join("c/hostile.h")).unwrap();
    assert!(c.contains("sys<U+000A>print(\"INJECTED\")<U+000A>"), "{c}");
    check_with_tools(test, &out);
}

#[test]
fn descriptions_with_quotes_and_backslashes_stay_in_their_comments_and_docstrings() {
    let test = "hostile_description";
    let dir = scratch(test);
    // Runs of quotes close Python docstrings; a backslash (or `??/`) at the end of a
    // wrapped line continues a C comment onto the next line.
    let description = format!(
        "q \"\"\"\" and \"\"\"\"\" and ''' {} {} ends with a quote \\\"",
        "x\\\\ ".repeat(40),
        "y??/ ".repeat(30)
    );
    assert_eq!(description.matches('"').count(), 10);
    let toml_string = description.replace('\\', "\\\\").replace('"', "\\\"");
    let src = SYSTEM.replace(
        "states =",
        &format!("description = \"{toml_string}\"\nstates ="),
    );
    let file = dir.join("hostile.toml");
    std::fs::write(&file, src).unwrap();
    let out = dir.join("out");
    let files = generate_all(&file, &out);
    assert_no_injected_line(&files);
    check_with_tools(test, &out);
    if !no_compile(test) && have_tool("python3", &["--version"], test) {
        let doc = run(
            &out.join("python"),
            "python3",
            &["-c", "import sys; sys.path.insert(0, '.'); import hostile; print(hostile.__doc__.count('\"'))"],
        );
        // Every quote of the description is in the module's docstring.
        assert_eq!(doc.trim(), "10", "{doc}");
    }
}
