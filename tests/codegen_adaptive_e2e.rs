//! Generated code of adaptive laws, compiled and run: for every adaptive example, the C
//! (f64 file set, f64 single header, f32), Rust (f64, f32, with `std` and `no_std` + `libm`,
//! also rustfmt- and clippy-clean), Python (PEP 8-clean) and MATLAB (run in Octave) `control`
//! and `adapt` functions are
//! called at 128 random `(t, x, yr, θ̂, p)` and must agree with the lowered programs' tape
//! and with direct evaluation of the derived expressions (relative 1e-12 in f64, 1e-5 in
//! f32); the ROS 2 node, compiled against the rclcpp stand-in, keeps and integrates the
//! estimates and publishes them.
//!
//! A missing tool skips its part with a printed reason (a failure with
//! `BACLNS_REQUIRE_ALL_TOOLS=1`); `BACLNS_TEST_NO_COMPILE` skips the file.

mod codegen_support;
mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use baclns_codegen::internal::codegen::{generate, Float, Header, Options, Target};
use baclns_codegen::internal::program::{Construction, Lowered, Slot};
use baclns_codegen::internal::Derived;
use codegen_support::harness::no_compile;
use codegen_support::have_tool;
use common::SplitMix64;

const CASES: usize = 128;

fn examples() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/adaptive");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("examples/adaptive exists")
        .map(|e| e.expect("a directory entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// Random values of the control law's input slots, in slot order (which is the order of
/// the generated signatures: `t`, `x`, `yr`, `theta_hat`, then the params struct).
fn cases(law: &Lowered) -> Vec<Vec<f64>> {
    let a = law.adaptation.as_ref().expect("an adaptive law");
    let mut rng = SplitMix64(0x0ada_9715_eed5);
    (0..CASES)
        .map(|_| {
            law.control_slots
                .iter()
                .map(|slot| match *slot {
                    Slot::Time => rng.uniform(0.0, 10.0),
                    Slot::State(_) | Slot::Reference(_) | Slot::Input => rng.uniform(-1.0, 1.0),
                    Slot::Estimate(j) => {
                        let nominal = law
                            .parameters
                            .iter()
                            .find(|p| format!("{}_hat", p.name) == a.estimates[j]);
                        nominal.map_or(0.0, |p| p.value) * rng.uniform(0.5, 1.5)
                            + rng.uniform(-0.1, 0.1)
                    }
                    Slot::Param(i) => law.parameters[i].value * rng.uniform(0.8, 1.2),
                    Slot::Gain(i) => law.gains[i].value * rng.uniform(0.8, 1.2),
                    Slot::AdaptationGain(j) => a.gains[j].value * rng.uniform(0.8, 1.2),
                })
                .collect()
        })
        .collect()
}

/// `[u, dθ̂_1, …]` of every case, from the lowered programs' tapes.
fn expected(law: &Lowered, cases: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let a = law.adaptation.as_ref().expect("an adaptive law");
    let (ct, at) = (law.control.tape(), a.adapt.tape());
    cases
        .iter()
        .map(|c| {
            let mut regs = vec![0.0; ct.n_regs()];
            let mut u = [0.0];
            ct.eval(c, &mut regs, &mut u);
            let mut regs = vec![0.0; at.n_regs()];
            let mut d = vec![0.0; at.n_outputs()];
            at.eval(c, &mut regs, &mut d);
            let mut row = vec![u[0]];
            row.extend(d);
            row
        })
        .collect()
}

fn write_cases(dir: &Path, cases: &[Vec<f64>]) {
    let mut s = String::new();
    for c in cases {
        let line: Vec<String> = c.iter().map(|v| format!("{v:.17e}")).collect();
        writeln!(s, "{}", line.join(" ")).expect("writing to a string");
    }
    std::fs::write(dir.join("cases.txt"), s).expect("cases written");
}

fn parse(out: &str) -> Vec<Vec<f64>> {
    out.lines()
        .map(|l| {
            l.split_whitespace()
                .map(|v| v.parse().expect("a number"))
                .collect()
        })
        .collect()
}

fn compare(what: &str, got: &[Vec<f64>], want: &[Vec<f64>], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: case count");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.len(), w.len(), "{what}: case {k}: output count");
        for (j, (a, b)) in g.iter().zip(w).enumerate() {
            let err = (a - b).abs() / b.abs().max(1.0);
            assert!(
                err <= tol,
                "{what}: case {k}, output {j}: {a} against {b} (relative {err:.1e} > {tol:.0e})"
            );
        }
    }
}

fn workdir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join(format!("baclns-adaptive-{}", std::process::id()))
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("work folder");
    dir
}

fn run(dir: &Path, program: &str, args: &[&str]) -> String {
    let out = Command::new(program)
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"));
    assert!(
        out.status.success(),
        "{program} {args:?} in {}:\n{}{}",
        dir.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

fn write_files(dir: &Path, law: &Law, target: Target, opts: &Options) {
    for f in generate(law, &law.header, target, opts).expect("generated") {
        let path = dir.join(&f.path);
        std::fs::create_dir_all(path.parent().expect("a parent")).expect("folder");
        std::fs::write(path, f.contents).expect("written");
    }
}

/// A C program that reads the cases and prints `control` and `adapt` of each; with
/// `cpp_namespace`, a C++ program for the ROS 2 law header of that namespace.
fn c_harness(law: &Law, include: &str, ty: &str) -> String {
    c_harness_for(law, include, ty, None)
}

fn c_harness_for(law: &Law, include: &str, ty: &str, cpp_namespace: Option<&str>) -> String {
    let (prefix, upper, params_t, pref) = match cpp_namespace {
        Some(ns) => (
            format!("{ns}::"),
            format!("{ns}::"),
            format!("{ns}::Params"),
            "p",
        ),
        None => (
            format!("{}_", law.header.name),
            format!("{}_", law.header.name.to_uppercase()),
            format!("{}_params_t", law.header.name),
            "&p",
        ),
    };
    let a = law.adaptation.as_ref().expect("adaptive");
    let fmt = if ty == "float" { "%f" } else { "%lf" };
    let mut s = format!(
        "#include <stdio.h>\n#include \"{include}\"\n\nint main(void) {{\n    FILE *f = fopen(\"cases.txt\", \"r\");\n    if (!f) return 1;\n    for (;;) {{\n"
    );
    let mut call = Vec::new();
    let read = |s: &mut String, lhs: String| {
        writeln!(s, "        if (fscanf(f, \"{fmt}\", &{lhs}) != 1) break;").expect("string");
    };
    if law.time {
        s.push_str(&format!("        {ty} t;\n"));
        read(&mut s, "t".into());
        call.push("t".to_string());
    }
    s.push_str(&format!("        {ty} x[{upper}N];\n"));
    for i in 0..law.n() {
        read(&mut s, format!("x[{i}]"));
    }
    call.push("x".into());
    if law.external_reference {
        s.push_str(&format!("        {ty} yr[{upper}N + 1];\n"));
        for j in 0..=law.n() {
            read(&mut s, format!("yr[{j}]"));
        }
        call.push("yr".into());
    }
    s.push_str(&format!("        {ty} theta_hat[{upper}P];\n"));
    for j in 0..a.estimates.len() {
        read(&mut s, format!("theta_hat[{j}]"));
    }
    call.push("theta_hat".into());
    s.push_str(&format!("        {params_t} p;\n"));
    let fields = law
        .parameters
        .iter()
        .chain(&law.gains)
        .chain(&a.gains)
        .map(|c| c.name.clone());
    for field in fields {
        read(&mut s, format!("p.{field}"));
    }
    call.push(pref.into());
    let args = call.join(", ");
    s.push_str(&format!(
        "        {ty} dth[{upper}P];\n        {prefix}adapt({args}, dth);\n        printf(\"%.17g\", (double){prefix}control({args}));\n"
    ));
    s.push_str(&format!(
        "        for (int j = 0; j < (int){upper}P; j++) printf(\" %.17g\", (double)dth[j]);\n        printf(\"\\n\");\n    }}\n    fclose(f);\n    return 0;\n}}\n"
    ));
    s
}

/// A lowered law with the header of its generated files (which names them).
struct Law {
    header: Header,
    lowered: Lowered,
}

impl std::ops::Deref for Law {
    type Target = Lowered;
    fn deref(&self) -> &Lowered {
        &self.lowered
    }
}

fn lowered(path: &Path) -> (Derived, Law) {
    let d = Derived::load(path, None).unwrap_or_else(|e| panic!("{e}"));
    let lowered = d.lower(Construction::Auto).expect("lowered");
    let header = d.header();
    (d, Law { header, lowered })
}

/// The tape agrees with direct evaluation of the derived expressions (so comparing the
/// generated code with the tape compares it with the law itself).
#[test]
fn the_tape_is_the_derived_law() {
    for path in examples() {
        let (d, law) = lowered(&path);
        let a = d.law.adaptation.as_ref().expect("adaptive");
        let want = expected(&law, &cases(&law));
        let slots = &law.control_slots;
        let syms = law.control.inputs().to_vec();
        for (k, c) in cases(&law).iter().enumerate() {
            let mut env = vec![f64::NAN; d.sys.pool.symbol_count()];
            for (s, v) in syms.iter().zip(c) {
                env[s.index()] = *v;
            }
            assert_eq!(slots.len(), c.len());
            let mut got = vec![d.sys.pool.eval(d.law.control, &env)];
            got.extend(a.update_law.iter().map(|&e| d.sys.pool.eval(e, &env)));
            compare(
                &format!("{} case {k}", path.display()),
                &[got],
                &want[k..=k],
                1e-12,
            );
        }
    }
}

#[test]
fn c_control_and_adapt_agree_with_the_law() {
    if no_compile("c_control_and_adapt_agree_with_the_law")
        || !have_tool(
            "gcc",
            &["--version"],
            "c_control_and_adapt_agree_with_the_law",
        )
    {
        return;
    }
    for path in examples() {
        let (_, law) = lowered(&path);
        let cs = cases(&law);
        let want = expected(&law, &cs);
        for (variant, float, single) in [
            ("f64", Float::F64, false),
            ("f64_header", Float::F64, true),
            ("f32", Float::F32, false),
        ] {
            let dir = workdir(&format!("{}-c-{variant}", law.header.name));
            let opts = Options {
                float,
                single_file: single,
                ..Options::default()
            };
            write_files(&dir, &law, Target::C, &opts);
            write_cases(&dir, &cs);
            let ty = if float == Float::F32 {
                "float"
            } else {
                "double"
            };
            std::fs::write(
                dir.join("main.c"),
                c_harness(&law, &format!("{}.h", law.header.name), ty),
            )
            .expect("harness written");
            let mut args: Vec<String> = [
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Wpedantic",
                "-Wconversion",
                "-Werror",
                "-o",
                "harness",
                "main.c",
            ]
            .map(String::from)
            .to_vec();
            if float == Float::F32 {
                args.push("-Wdouble-promotion".into());
            }
            if !single {
                args.push(format!("{}.c", law.header.name));
            }
            args.push("-lm".into());
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            run(&dir, "gcc", &args);
            let out = run(&dir, "./harness", &[]);
            let tol = if float == Float::F32 { 1e-5 } else { 1e-12 };
            // f32 reads its inputs rounded to single precision, so it is compared with the
            // law at those rounded inputs.
            let want = if float == Float::F32 {
                let rounded: Vec<Vec<f64>> = cs
                    .iter()
                    .map(|c| c.iter().map(|&v| f64::from(v as f32)).collect())
                    .collect();
                expected(&law, &rounded)
            } else {
                want.clone()
            };
            compare(
                &format!("{} C {variant}", law.header.name),
                &parse(&out),
                &want,
                tol,
            );
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}

#[test]
fn python_control_and_adapt_agree_with_the_law() {
    let test = "python_control_and_adapt_agree_with_the_law";
    if no_compile(test) || !have_tool("python3", &["--version"], test) {
        return;
    }
    for path in examples() {
        let (_, law) = lowered(&path);
        let cs = cases(&law);
        let want = expected(&law, &cs);
        let dir = workdir(&format!("{}-python", law.header.name));
        write_files(&dir, &law, Target::Python, &Options::default());
        write_cases(&dir, &cs);
        let a = law.adaptation.as_ref().expect("adaptive");
        let n = law.n();
        let p = a.estimates.len();
        let keys: Vec<String> = law
            .parameters
            .iter()
            .chain(&law.gains)
            .chain(&a.gains)
            .map(|c| format!("{:?}", c.name))
            .collect();
        let mut args = Vec::new();
        let mut k = 0;
        let mut take = |count: usize| {
            let s = format!("v[{k}:{}]", k + count);
            k += count;
            s
        };
        if law.time {
            args.push(format!("{}[0]", take(1)));
        }
        args.push(take(n));
        if law.external_reference {
            args.push(take(n + 1));
        }
        args.push(take(p));
        let rest = take(keys.len());
        args.push(format!("dict(zip([{}], {rest}))", keys.join(", ")));
        let script = format!(
            "import {name}\nfor line in open('cases.txt'):\n    v = [float(s) for s in line.split()]\n    args = ({},)\n    u = {name}.control(*args)\n    d = {name}.adapt(*args)\n    print(' '.join(repr(float(w)) for w in [u] + list(d)))\n",
            args.join(", "),
            name = law.header.name
        );
        std::fs::write(dir.join("harness.py"), script).expect("harness written");
        let out = run(&dir, "python3", &["harness.py"]);
        compare(
            &format!("{} Python", law.header.name),
            &parse(&out),
            &want,
            1e-12,
        );
        if have_tool("pycodestyle", &["--version"], test) {
            run(&dir, "pycodestyle", &[&format!("{}.py", law.header.name)]);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// The `libm` rlib this test binary was built with (a dev-dependency), for `no_std`.
fn libm_rlib() -> Option<PathBuf> {
    let deps = std::env::current_exe().ok()?.parent()?.to_path_buf();
    let mut found: Vec<(std::time::SystemTime, PathBuf)> = std::fs::read_dir(&deps)
        .ok()?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            n.starts_with("liblibm-") && n.ends_with(".rlib")
        })
        .filter_map(|p| Some((p.metadata().ok()?.modified().ok()?, p)))
        .collect();
    found.sort();
    found.pop().map(|(_, p)| p)
}

/// A Rust program that reads the cases and prints `control` and `adapt` of each.
fn rust_harness(law: &Law, ty: &str) -> String {
    let a = law.adaptation.as_ref().expect("adaptive");
    let (n, p) = (law.n(), a.estimates.len());
    let mut s = format!(
        "#[path = \"generated.rs\"]\nmod generated;\nuse generated::{} as m;\n\nfn main() {{\n    for line in std::fs::read_to_string(\"cases.txt\").unwrap().lines() {{\n        let v: Vec<{ty}> = line.split_whitespace().map(|w| w.parse::<f64>().unwrap() as {ty}).collect();\n",
        law.header.name
    );
    let mut k = 0;
    let mut args = Vec::new();
    if law.time {
        args.push(format!("v[{k}]"));
        k += 1;
    }
    let arr = |k: usize, len: usize| {
        let items: Vec<String> = (k..k + len).map(|i| format!("v[{i}]")).collect();
        format!("&[{}]", items.join(", "))
    };
    args.push(arr(k, n));
    k += n;
    if law.external_reference {
        args.push(arr(k, n + 1));
        k += n + 1;
    }
    args.push(arr(k, p));
    k += p;
    let fields: Vec<String> = law
        .parameters
        .iter()
        .chain(&law.gains)
        .chain(&a.gains)
        .enumerate()
        .map(|(i, c)| format!("{}: v[{}]", c.name, k + i))
        .collect();
    s.push_str(&format!(
        "        let p = m::Params {{ {} }};\n",
        fields.join(", ")
    ));
    args.push("&p".into());
    let args = args.join(", ");
    s.push_str(&format!(
        "        let u = m::control({args});\n        let d = m::adapt({args});\n        let mut out = format!(\"{{:?}}\", u as f64);\n        for w in d {{\n            out.push_str(&format!(\" {{:?}}\", w as f64));\n        }}\n        println!(\"{{out}}\");\n    }}\n}}\n"
    ));
    s
}

#[test]
fn rust_control_and_adapt_agree_with_the_law() {
    let test = "rust_control_and_adapt_agree_with_the_law";
    if no_compile(test) || !have_tool("rustc", &["--version"], test) {
        return;
    }
    let libm = libm_rlib();
    for path in examples() {
        let (_, law) = lowered(&path);
        let cs = cases(&law);
        for (float, no_std) in [
            (Float::F64, false),
            (Float::F32, false),
            (Float::F64, true),
            (Float::F32, true),
        ] {
            if no_std && libm.is_none() {
                codegen_support::skip(test, "the libm rlib of the dev-dependency was not found");
                continue;
            }
            let dir = workdir(&format!("{}-rust-{float:?}-{no_std}", law.header.name));
            let opts = Options {
                float,
                no_std,
                ..Options::default()
            };
            let files = generate(&law, &law.header, Target::Rust, &opts).expect("generated");
            std::fs::write(dir.join("generated.rs"), &files[0].contents).expect("written");
            let ty = if float == Float::F32 { "f32" } else { "f64" };
            std::fs::write(dir.join("harness.rs"), rust_harness(&law, ty)).expect("written");
            let mut args = vec!["--edition", "2021", "-O", "-o", "harness", "harness.rs"];
            let (extern_arg, deps_arg) = match (&libm, no_std) {
                (Some(libm), true) => (
                    format!("libm={}", libm.display()),
                    format!("dependency={}", libm.parent().expect("a folder").display()),
                ),
                _ => (String::new(), String::new()),
            };
            if no_std {
                args.extend(["--extern", &extern_arg, "-L", &deps_arg]);
            }
            run(&dir, "rustc", &args);
            write_cases(&dir, &cs);
            let out = run(&dir, "./harness", &[]);
            let (want, tol) = if float == Float::F32 {
                let rounded: Vec<Vec<f64>> = cs
                    .iter()
                    .map(|c| c.iter().map(|&v| f64::from(v as f32)).collect())
                    .collect();
                (expected(&law, &rounded), 1e-5)
            } else {
                (expected(&law, &cs), 1e-12)
            };
            compare(
                &format!("{} Rust {float:?} no_std={no_std}", law.header.name),
                &parse(&out),
                &want,
                tol,
            );
            if have_tool("rustfmt", &["--version"], test) {
                run(
                    &dir,
                    "rustfmt",
                    &["--edition", "2021", "--check", "generated.rs"],
                );
            }
            if have_tool("clippy-driver", &["--version"], test) {
                let attr = if no_std { "#![no_std]\n" } else { "" };
                std::fs::write(
                    dir.join("lib.rs"),
                    format!("{attr}//! Generated code under test.\n\n/// The generated file.\npub mod generated;\n"),
                )
                .expect("written");
                let mut args = vec![
                    "--edition",
                    "2021",
                    "--crate-type",
                    "lib",
                    "--crate-name",
                    "generated_test",
                    "--emit=metadata",
                    "-D",
                    "warnings",
                    "-W",
                    "missing_docs",
                    "lib.rs",
                ];
                if no_std {
                    args.extend(["--extern", &extern_arg, "-L", &deps_arg]);
                }
                run(&dir, "clippy-driver", &args);
            }
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
}

#[test]
fn octave_control_and_adapt_agree_with_the_law() {
    let test = "octave_control_and_adapt_agree_with_the_law";
    if no_compile(test) || !have_tool("octave-cli", &["--version"], test) {
        return;
    }
    for path in examples() {
        let (_, law) = lowered(&path);
        let cs = cases(&law);
        let want = expected(&law, &cs);
        let dir = workdir(&format!("{}-octave", law.header.name));
        write_files(&dir, &law, Target::Matlab, &Options::default());
        write_cases(&dir, &cs);
        let a = law.adaptation.as_ref().expect("adaptive");
        let (n, p) = (law.n(), a.estimates.len());
        let mut k = 1;
        let mut take = |count: usize| {
            let s = format!("v({k}:{})'", k + count - 1);
            k += count;
            s
        };
        let mut args = Vec::new();
        if law.time {
            args.push(take(1));
        }
        args.push(take(n));
        if law.external_reference {
            args.push(take(n + 1));
        }
        args.push(take(p));
        let mut script = format!(
            "c = dlmread('cases.txt');\nfor r = 1:rows(c)\n  v = c(r, :);\n  q = {}_params();\n",
            law.header.name
        );
        for (i, c) in law
            .parameters
            .iter()
            .chain(&law.gains)
            .chain(&a.gains)
            .enumerate()
        {
            script.push_str(&format!("  q.{} = v({});\n", c.name, k + i));
        }
        let args = args.join(", ");
        script.push_str(&format!(
            "  u = {name}_control({args}, q);\n  d = {name}_adapt({args}, q);\n  printf('%.17g', u);\n  printf(' %.17g', d);\n  printf('\\n');\nend\n",
            name = law.header.name
        ));
        std::fs::write(dir.join("harness.m"), script).expect("harness written");
        let out = run(&dir, "octave-cli", &["--no-gui", "--quiet", "harness.m"]);
        compare(
            &format!("{} Octave", law.header.name),
            &parse(&out),
            &want,
            1e-12,
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// A driver for the generated ROS 2 node against `tests/ros2_mock`: the estimates start at
/// the nominal values and are published with every control; the second state, 0.01 s
/// later, integrates the update law over that interval before the control is computed.
fn ros2_driver(law: &Law) -> String {
    let base = law.header.name.to_lowercase();
    let pkg = format!("{base}_controller");
    let class: String = base
        .split('_')
        .filter(|w| !w.is_empty())
        .map(|w| w[..1].to_uppercase() + &w[1..])
        .collect::<String>()
        + "ControllerNode";
    let a = law.adaptation.as_ref().expect("adaptive");
    let n = law.n();
    let declared = law.parameters.len() + law.gains.len() + a.gains.len();
    let xs: Vec<String> = (0..n)
        .map(|i| format!("{:?}", 0.3 - 0.25 * i as f64))
        .collect();
    let nominal: Vec<String> = a.nominal.iter().map(|v| format!("{v:?}")).collect();
    let mut s = format!(
        "#include <cmath>\n#include <cstdio>\n\n#define main generated_node_main\n#include \"{pkg}_node.cpp\"\n#undef main\n\nnamespace ns = {pkg};\n\n"
    );
    s.push_str("static int fail(const char * what, int line)\n{\n  std::fprintf(stderr, \"FAILED line %d: %s\\n\", line, what);\n  return 1;\n}\n\n#define CHECK(c) do {if (!(c)) {return fail(#c, __LINE__);}} while (0)\n\n");
    s.push_str("static bool same(double a, double b)\n{\n  return std::fabs(a - b) <= 1e-14 * std::fmax(1.0, std::fabs(b));\n}\n\nint main()\n{\n");
    s.push_str(&format!("  auto node = std::make_shared<ns::{class}>();\n  auto & r = rclcpp::recorder();\n  CHECK(r.declared.size() == {declared});\n"));
    for g in &a.gains {
        s.push_str(&format!(
            "  CHECK(r.declared.count(\"{}\") == 1);\n",
            g.name
        ));
    }
    s.push_str("  auto & control = *r.publishers.at(\"control\");\n  auto & estimates = *r.array_publishers.at(\"~/theta_hat\");\n  auto & state = *r.subscriptions.at(\"state\");\n");
    s.push_str(&format!(
        "  std_msgs::msg::Float64MultiArray msg;\n  msg.data = {{{xs}}};\n  const double x[ns::N] = {{{xs}}};\n  double theta_hat[ns::P] = {{{nominal}}};\n  const ns::Params p = ns::PARAMS_DEFAULT;\n",
        xs = xs.join(", "),
        nominal = nominal.join(", ")
    ));
    let mut args = Vec::new();
    if law.time {
        args.push("r.clock_seconds".to_string());
    }
    args.push("x".into());
    if law.external_reference {
        let yr: Vec<String> = (0..=n)
            .map(|j| format!("{:?}", 0.1 * (j as f64 + 1.0)))
            .collect();
        s.push_str(&format!(
            "  const double yr[ns::N + 1] = {{{yr}}};\n  std_msgs::msg::Float64MultiArray ref;\n  ref.data = {{{yr}}};\n  r.subscriptions.at(\"reference\")->callback(ref);\n",
            yr = yr.join(", ")
        ));
        args.push("yr".into());
    }
    args.push("theta_hat".into());
    args.push("p".into());
    let args = args.join(", ");
    s.push_str(&format!(
        "  r.clock_seconds = 1.0;\n  state.callback(msg);\n  CHECK(control.count == 1 && same(control.last.data, ns::control({args})));\n  CHECK(estimates.count == 1 && estimates.last.data.size() == ns::P);\n  for (std::size_t j = 0; j < ns::P; ++j) {{CHECK(estimates.last.data[j] == theta_hat[j]);}}\n"
    ));
    s.push_str(&format!(
        "  r.clock_seconds = 1.01;\n  double d[ns::P];\n  ns::adapt({args}, d);\n  for (std::size_t j = 0; j < ns::P; ++j) {{theta_hat[j] += 0.01 * d[j];}}\n  state.callback(msg);\n  CHECK(control.count == 2 && same(control.last.data, ns::control({args})));\n  for (std::size_t j = 0; j < ns::P; ++j) {{CHECK(same(estimates.last.data[j], theta_hat[j]));}}\n"
    ));
    for g in &a.gains {
        s.push_str(&format!(
            "  CHECK(!rclcpp::set_parameters({{rclcpp::Parameter(\"{}\", -1.0)}}).successful);\n",
            g.name
        ));
    }
    s.push_str("  std::printf(\"ok\\n\");\n  return 0;\n}\n");
    s
}

#[test]
fn ros2_node_keeps_integrates_and_publishes_the_estimates() {
    let test = "ros2_node_keeps_integrates_and_publishes_the_estimates";
    if no_compile(test) || !have_tool("g++", &["--version"], test) {
        return;
    }
    let mock = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2_mock");
    for path in examples() {
        let (_, law) = lowered(&path);
        let dir = workdir(&format!("{}-ros2", law.header.name));
        write_files(&dir, &law, Target::Ros2, &Options::default());
        let pkg = format!("{}_controller", law.header.name.to_lowercase());
        // The law header alone, as C++, against the law at the random cases.
        let cs = cases(&law);
        write_cases(&dir, &cs);
        let header = format!("{pkg}/{}.hpp", law.header.name.to_lowercase());
        std::fs::write(
            dir.join("law.cpp"),
            c_harness_for(&law, &header, "double", Some(&pkg)),
        )
        .expect("harness written");
        let include_dir = format!("-I{pkg}/include");
        run(
            &dir,
            "g++",
            &[
                "-std=c++17",
                "-Wall",
                "-Wextra",
                "-Wpedantic",
                "-Wconversion",
                "-Werror",
                &include_dir,
                "-o",
                "law",
                "law.cpp",
            ],
        );
        let out = run(&dir, "./law", &[]);
        compare(
            &format!("{} ROS 2 law header", law.header.name),
            &parse(&out),
            &expected(&law, &cs),
            1e-12,
        );
        std::fs::write(dir.join("driver.cpp"), ros2_driver(&law)).expect("driver written");
        let include = format!("-I{pkg}/include");
        let src = format!("-I{pkg}/src");
        let mock_include = format!("-I{}", mock.display());
        run(
            &dir,
            "g++",
            &[
                "-std=c++17",
                "-Wall",
                "-Wextra",
                "-Wpedantic",
                "-Wconversion",
                "-Wshadow",
                "-Werror",
                &mock_include,
                &include,
                &src,
                "-o",
                "driver",
                "driver.cpp",
            ],
        );
        let out = run(&dir, "./driver", &[]);
        assert_eq!(out.trim(), "ok", "{}", law.header.name);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
