//! The generated code compiles and runs with the real tools, and computes what the
//! lowered program and the canonical expressions compute.
//!
//! For each hand-built system (pendulum; a time-varying chain with an external
//! reference; a system using every function over keyword-like names), for every example
//! system file (`examples/*.toml`, derived as the CLI derives it) and each target,
//! a small harness in the target language reads 128 random cases, calls the generated
//! `control` and `dynamics`, and prints the results, which must agree with the
//! [`Tape`](baclns_codegen::internal::program::Tape) and with direct evaluation of the
//! canonical expressions to a relative 1e-12 (1e-5 for `f32`).
//!
//! A missing tool skips its test with a printed reason; with `BACLNS_REQUIRE_ALL_TOOLS=1`
//! it fails instead. `BACLNS_TEST_NO_COMPILE=1` skips every test here.

mod codegen_support;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use baclns_codegen::internal::codegen::{generate, Float, Options, Target};
use codegen_support::harness::{
    c_harness, check, fields, gen_into, no_compile, python_harness, run, workdir, write_cases,
    Layout, C_FLAGS,
};
use codegen_support::{
    coverage, example, examples, have_tool, pendulum, reserved_word_systems, skip, tracking, System,
};

const CASES: usize = 128;

fn systems() -> Vec<System> {
    let mut all = vec![pendulum(), tracking(), coverage(), limited()];
    all.extend(examples());
    all
}

/// The pendulum with `input_limits = [-3.0, 2.0]`: every target returns the law clamped
/// to the range, and the harness compares with the clamped tape.
fn limited() -> System {
    example(Path::new(LIMITED))
}

const LIMITED: &str = "tests/systems/pendulum_limits.toml";

/// The limits of [`limited`] are tight: at the random states of these tests the law leaves
/// the range on both sides often, so the clamp is exercised on both sides in every target.
#[test]
fn the_limited_system_saturates_on_both_sides() {
    let sys = limited();
    let (lo, hi) = sys.input_limits.expect("the system has input limits");
    let unclamped = System {
        input_limits: None,
        ..sys.clone()
    };
    let cases = sys.cases(CASES, 1);
    let (tape, _) = codegen_support::harness::expected(&unclamped, &cases);
    let below = tape.iter().filter(|row| row[0] < lo).count();
    let above = tape.iter().filter(|row| row[0] > hi).count();
    assert!(
        below >= CASES / 8 && above >= CASES / 8,
        "{below} cases below {lo}, {above} above {hi}, of {CASES}"
    );
    let (clamped, _) = codegen_support::harness::expected(&sys, &cases);
    for (c, u) in clamped.iter().zip(&tape) {
        assert_eq!(c[0], u[0].max(lo).min(hi));
    }
}

/// The systems of a test at `float`: in double precision also a six-state chain whose
/// law is emitted as the Taylor-mode program (`tests/systems/sin_chain_6.toml`), so every
/// target runs that lowering too. It is left out in single precision: its law cancels
/// terms a few hundred times larger than its value, so `f32` code agrees only to about
/// 1.5e-5 (observed), not the 1e-5 these tests require.
fn systems_for(float: Float) -> Vec<System> {
    let mut all = systems();
    if float == Float::F64 {
        let sys = example(Path::new("tests/systems/sin_chain_6.toml"));
        assert!(
            generate(
                &sys.lowered(),
                &sys.header(),
                Target::C,
                &Options::default()
            )
            .unwrap()
            .iter()
            .any(|f| f.contents.contains("Lowering: taylor")),
            "sin_chain_6 is here for its Taylor-mode program"
        );
        all.push(sys);
    }
    all
}

/// Every reserved word of every target (that the system-file format accepts) as a state
/// and as a parameter: the generated C compiles in `-std=c99` strict mode, in gcc's
/// default (GNU) mode and as C++, the Rust compiles, the Python imports and runs, the
/// MATLAB runs in Octave, and the ROS 2 node compiles (and, for the system whose
/// parameters are the reserved words, declares them against the rclcpp stand-in). Each
/// tool runs once over all the systems, so the test stays fast.
#[test]
fn every_reserved_word_is_a_valid_name_in_every_target() {
    let test = "reserved_words";
    if no_compile(test) {
        return;
    }
    let systems = reserved_word_systems();
    assert!(systems.len() >= 5, "{} systems", systems.len());
    let dir = workdir(test, &systems[0]);
    let names: Vec<&str> = systems.iter().map(|s| s.name.as_str()).collect();
    for sys in &systems {
        for t in Target::ALL {
            gen_into(sys, t, &Options::default(), &dir);
        }
    }
    if have_tool("gcc", &["--version"], test) {
        let c_files: Vec<String> = names.iter().map(|n| format!("{n}.c")).collect();
        let mut strict: Vec<&str> = C_FLAGS.to_vec();
        strict.push("-fsyntax-only");
        strict.extend(c_files.iter().map(String::as_str));
        run(&dir, "gcc", &strict);
        // gcc's own default: GNU C, with its predefined `linux` and `unix` macros.
        let mut gnu = vec!["-Wall", "-Wextra", "-Werror", "-fsyntax-only"];
        gnu.extend(c_files.iter().map(String::as_str));
        run(&dir, "gcc", &gnu);
    }
    if have_tool("g++", &["--version"], test) {
        let headers: Vec<String> = names.iter().map(|n| format!("{n}.h")).collect();
        let mut cxx = vec!["-std=c++11", "-Wall", "-Wextra", "-Werror", "-fsyntax-only"];
        cxx.extend(["-x", "c++"]);
        cxx.extend(headers.iter().map(String::as_str));
        run(&dir, "g++", &cxx);
        let mock = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2_mock");
        let mock_include = format!("-I{}", mock.display());
        let mut node = vec!["-std=c++17", "-Wall", "-Wextra", "-Wshadow", "-Werror"];
        node.extend(["-fsyntax-only", &mock_include]);
        let includes: Vec<String> = names
            .iter()
            .map(|n| format!("-I{n}_controller/include"))
            .collect();
        let sources: Vec<String> = names
            .iter()
            .map(|n| format!("{n}_controller/src/{n}_controller_node.cpp"))
            .collect();
        // Each package's header is in its own folder, so one compiler run takes them all.
        node.extend(includes.iter().map(String::as_str));
        node.extend(sources.iter().map(String::as_str));
        run(&dir, "g++", &node);
        let params = systems.last().expect("the parameter system comes last");
        ros2_node_on("reserved_ros2_node", vec![params.clone()]);
    }
    if have_tool("rustc", &["--version"], test) {
        let lib: String = names
            .iter()
            .map(|n| format!("include!(\"{n}.rs\");\n"))
            .collect();
        std::fs::write(dir.join("reserved.rs"), lib).unwrap();
        run(
            &dir,
            "rustc",
            &[
                "--edition",
                "2021",
                "--crate-type",
                "lib",
                "--emit=metadata",
                "reserved.rs",
            ],
        );
    }
    if have_tool("python3", &["--version"], test) {
        let mut py = String::from("import sys\nsys.path.insert(0, '.')\n");
        for sys in &systems {
            let module = baclns_codegen::internal::codegen::ident::python_module(&sys.name);
            let n = sys.states.len();
            py.push_str(&format!(
                "import {module}\nassert {module}.control([0.0] * {n}) == 0.0\n{module}.dynamics([0.0] * {n}, 0.0)\n"
            ));
        }
        std::fs::write(dir.join("reserved.py"), py).unwrap();
        run(&dir, "python3", &["reserved.py"]);
    }
    if have_tool("octave-cli", &["--version"], test) {
        let mut m = String::new();
        for sys in &systems {
            let name = baclns_codegen::internal::codegen::ident::sanitize(&sys.name);
            let n = sys.states.len();
            m.push_str(&format!(
                "assert({name}_control(zeros({n}, 1)) == 0);\n{name}_dynamics(zeros({n}, 1), 0);\n"
            ));
        }
        std::fs::write(dir.join("reserved.m"), m).unwrap();
        run(
            &dir,
            "octave-cli",
            &["--norc", "--quiet", "--no-history", "reserved.m"],
        );
    }
}

/// The ROS parameter a system parameter is declared as: its own name, unless rclcpp
/// declares that one on every node itself.
fn ros_parameter(name: &str) -> String {
    if ["use_sim_time", "start_type_description_service"].contains(&name) {
        format!("{name}_")
    } else {
        name.to_string()
    }
}

// ----- C ----------------------------------------------------------------------------------

fn c_run(test: &str, float: Float, single: bool) {
    c_run_on(test, float, single, systems_for(float));
}

fn c_run_on(test: &str, float: Float, single: bool, systems: Vec<System>) {
    if no_compile(test) || !have_tool("gcc", &["--version"], test) {
        return;
    }
    let (ty, tol) = match float {
        Float::F64 => ("double", 1e-12),
        Float::F32 => ("float", 1e-5),
    };
    for sys in systems {
        let dir = workdir(test, &sys);
        let opts = Options {
            float,
            single_file: single,
            ..Default::default()
        };
        gen_into(&sys, Target::C, &opts, &dir);
        let header = format!("{}.h", &sys.name);
        std::fs::write(dir.join("harness.c"), c_harness(&sys, &header, ty)).unwrap();
        let mut args: Vec<&str> = C_FLAGS.to_vec();
        if float == Float::F32 {
            args.push("-Wdouble-promotion");
        }
        args.extend(["-O2", "-o", "harness", "harness.c"]);
        let c_file = format!("{}.c", &sys.name);
        if !single {
            args.push(&c_file);
        }
        args.push("-lm");
        run(&dir, "gcc", &args);
        let cases = sys.cases(CASES, 11);
        write_cases(&dir, &cases);
        let out = run(&dir, dir.join("harness").to_str().unwrap(), &[]);
        check(&sys, test, &out, &cases, tol);
        // The header is also usable from C++ (`extern "C"`, no designated initialisers).
        if float == Float::F64 && have_tool("g++", &["--version"], test) {
            let cxx = [
                "-std=c++11",
                "-Wall",
                "-Wextra",
                "-Wpedantic",
                "-Wshadow",
                "-Werror",
            ];
            let mut args: Vec<&str> = cxx.to_vec();
            args.extend(["-O2", "-o", "harness_cpp", "-x", "c++", "harness.c"]);
            if !single {
                let mut c_args: Vec<&str> = C_FLAGS.to_vec();
                c_args.extend(["-O2", "-c", "-o", "law.o", &c_file]);
                run(&dir, "gcc", &c_args);
                args.extend(["-x", "none", "law.o"]);
            }
            args.push("-lm");
            run(&dir, "g++", &args);
            let out = run(&dir, dir.join("harness_cpp").to_str().unwrap(), &[]);
            check(&sys, &format!("{test} (C++)"), &out, &cases, tol);
        }
    }
}

/// The simulation runs the programs the generated code computes: at random states, the
/// closed loop the simulation integrates (`u(t, x)` and `f(t, x, u)`, nominal parameters,
/// `y_r = 0` for an external reference) equals the generated C to a relative 1e-12.
#[test]
fn simulation_evaluates_what_the_generated_c_computes() {
    use baclns_codegen::internal::program::Construction;
    use baclns_codegen::internal::sim::{ClosedLoop, LawLoop};
    use baclns_codegen::internal::Derived;

    let test = "sim_equals_c";
    if no_compile(test) || !have_tool("gcc", &["--version"], test) {
        return;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for path in codegen_support::example_files() {
        let path = path.strip_prefix(root).unwrap();
        let sys = example(path);
        let lowered = Derived::load(path, None)
            .and_then(|d| d.lower(Construction::Auto))
            .unwrap();
        let nominal: Vec<f64> = lowered.parameters.iter().map(|p| p.value).collect();
        let sim = LawLoop::new(&lowered, &nominal);
        let dir = workdir(test, &sys);
        gen_into(&sys, Target::C, &Options::default(), &dir);
        let header = format!("{}.h", &sys.name);
        std::fs::write(dir.join("harness.c"), c_harness(&sys, &header, "double")).unwrap();
        let mut args: Vec<&str> = C_FLAGS.to_vec();
        let c_file = format!("{}.c", &sys.name);
        args.extend(["-O2", "-o", "harness", "harness.c", &c_file, "-lm"]);
        run(&dir, "gcc", &args);
        let values: Vec<f64> = lowered
            .parameters
            .iter()
            .chain(&lowered.gains)
            .map(|c| c.value)
            .collect();
        let mut cases = sys.cases(CASES, 23);
        for case in &mut cases {
            case.yr.iter_mut().for_each(|y| *y = 0.0);
            case.params.clone_from(&values);
        }
        write_cases(&dir, &cases);
        let out = run(&dir, dir.join("harness").to_str().unwrap(), &[]);
        let got = codegen_support::harness::parse(&out);
        assert_eq!(got.len(), cases.len(), "{}", sys.name);
        for (row, case) in got.iter().zip(&cases) {
            let u = sim.control(case.t, &case.x);
            let mut dx = vec![0.0; case.x.len()];
            sim.dynamics(case.t, &case.x, case.u, &mut dx);
            let close = |a: f64, b: f64| codegen_support::close(a, b, 1e-12);
            assert!(
                close(row[0], u),
                "{}: C u = {}, simulated {u} at {case:?}",
                sys.name,
                row[0]
            );
            for (i, (&c, &d)) in row[1..].iter().zip(&dx).enumerate() {
                assert!(
                    close(c, d),
                    "{}: C dx[{i}] = {c}, simulated {d} at {case:?}",
                    sys.name
                );
            }
        }
    }
}

#[test]
fn c_f64_file_set_compiles_and_agrees() {
    c_run("c_f64_file_set", Float::F64, false);
}

#[test]
fn c_f64_single_header_compiles_and_agrees() {
    c_run("c_f64_single_header", Float::F64, true);
}

#[test]
fn c_f32_file_set_compiles_and_agrees() {
    c_run("c_f32_file_set", Float::F32, false);
}

#[test]
fn c_f32_single_header_compiles_and_agrees() {
    c_run("c_f32_single_header", Float::F32, true);
}

#[test]
fn c_f32_compiles_for_cortex_m4_without_double_math() {
    let test = "c_f32_cortex_m4";
    if no_compile(test) || !have_tool("arm-none-eabi-gcc", &["--version"], test) {
        return;
    }
    let arm: &[&str] = &[
        "-mcpu=cortex-m4",
        "-mthumb",
        "-mfloat-abi=hard",
        "-mfpu=fpv4-sp-d16",
        "-O2",
        "-c",
    ];
    for sys in systems() {
        for single in [false, true] {
            let dir = workdir(&format!("{test}-{single}"), &sys);
            let opts = Options {
                float: Float::F32,
                single_file: single,
                ..Default::default()
            };
            gen_into(&sys, Target::C, &opts, &dir);
            let src = if single {
                // Instantiate the static inline functions.
                let n = &sys.name;
                let upper = n.to_uppercase();
                let t = if sys.time { "0.5f, " } else { "" };
                let yr = if sys.reference {
                    format!("const float yr[{upper}_N + 1] = {{0.0f}};\n    ")
                } else {
                    String::new()
                };
                let yra = if sys.reference { "yr, " } else { "" };
                let use_c = format!(
                    "#include \"{n}.h\"\n\nfloat use(const float x[{upper}_N], float dx[{upper}_N]);\n\nfloat use(const float x[{upper}_N], float dx[{upper}_N]) {{\n    {yr}{n}_dynamics({t}x, 0.25f, &{upper}_PARAMS_DEFAULT, dx);\n    return {n}_control({t}x, {yra}&{upper}_PARAMS_DEFAULT);\n}}\n"
                );
                std::fs::write(dir.join("use.c"), use_c).unwrap();
                "use.c".to_string()
            } else {
                format!("{}.c", &sys.name)
            };
            let mut args: Vec<&str> = C_FLAGS.to_vec();
            args.push("-Wdouble-promotion");
            args.extend(arm);
            args.extend(["-o", "out.o", &src]);
            run(&dir, "arm-none-eabi-gcc", &args);
            if have_tool("arm-none-eabi-nm", &["--version"], test) {
                let syms = run(&dir, "arm-none-eabi-nm", &["-u", "out.o"]);
                for line in syms.lines() {
                    let s = line.split_whitespace().last().unwrap_or("");
                    assert!(
                        !s.starts_with("__aeabi_d"),
                        "{}: double-precision helper {s} in f32 code",
                        sys.name
                    );
                    let double_math = [
                        "sin", "cos", "tan", "exp", "log", "pow", "sqrt", "atan2", "fabs", "fmin",
                        "fmax",
                    ];
                    assert!(
                        !double_math.contains(&s),
                        "{}: double-precision call {s} in f32 code",
                        sys.name
                    );
                }
            }
        }
    }
}

// ----- Rust -------------------------------------------------------------------------------

fn rust_harness(sys: &System, ty: &str) -> String {
    let l = Layout::of(sys);
    let module = baclns_codegen::internal::codegen::ident::sanitize(&sys.name);
    let mut s = format!("#[path = \"generated.rs\"]\nmod generated;\nuse generated::{module} as sys;\n\nfn main() {{\n");
    s.push_str("    let text = std::fs::read_to_string(\"cases.txt\").unwrap();\n    for line in text.lines() {\n");
    s.push_str("        let v: Vec<f64> = line.split_whitespace().map(|s| s.parse().unwrap()).collect();\n");
    writeln!(
        s,
        "        let x: [{ty}; sys::N] = std::array::from_fn(|i| v[{} + i] as {ty});",
        l.x(0)
    )
    .unwrap();
    if sys.reference {
        writeln!(
            s,
            "        let yr: [{ty}; sys::N + 1] = std::array::from_fn(|i| v[{} + i] as {ty});",
            l.yr(0)
        )
        .unwrap();
    }
    s.push_str("        assert_eq!(sys::Params::default(), sys::Params::NOMINAL);\n");
    s.push_str("        let p = sys::Params {\n");
    for (k, f) in fields(sys).iter().enumerate() {
        writeln!(s, "            {f}: v[{}] as {ty},", l.param(k)).unwrap();
    }
    s.push_str("        };\n");
    let t = if sys.time {
        format!("v[0] as {ty}, ")
    } else {
        String::new()
    };
    let yr = if sys.reference { "&yr, " } else { "" };
    writeln!(s, "        let u = sys::control({t}&x, {yr}&p);").unwrap();
    writeln!(
        s,
        "        let dx = sys::dynamics({t}&x, v[{}] as {ty}, &p);",
        l.u()
    )
    .unwrap();
    s.push_str("        let mut out = format!(\"{:?}\", u as f64);\n        for d in dx {\n            out.push_str(&format!(\" {:?}\", d as f64));\n        }\n        println!(\"{out}\");\n    }\n}\n");
    s
}

/// The `libm` rlib this test binary was built with (a dev-dependency).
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

fn rust_run(test: &str, float: Float, no_std: bool) {
    rust_run_on(test, float, no_std, systems_for(float));
}

fn rust_run_on(test: &str, float: Float, no_std: bool, systems: Vec<System>) {
    if no_compile(test) || !have_tool("rustc", &["--version"], test) {
        return;
    }
    let libm = if no_std {
        match libm_rlib() {
            Some(p) => Some(p),
            None => {
                skip(
                    test,
                    "the libm rlib of the dev-dependency was not found next to the test binary",
                );
                return;
            }
        }
    } else {
        None
    };
    let (ty, tol) = match float {
        Float::F64 => ("f64", 1e-12),
        Float::F32 => ("f32", 1e-5),
    };
    for sys in systems {
        let dir = workdir(test, &sys);
        let opts = Options {
            float,
            no_std,
            ..Default::default()
        };
        let files = generate(&sys.lowered(), &sys.header(), Target::Rust, &opts).unwrap();
        assert_eq!(files.len(), 1);
        std::fs::write(dir.join("generated.rs"), &files[0].contents).unwrap();
        std::fs::write(dir.join("harness.rs"), rust_harness(&sys, ty)).unwrap();
        let mut args = vec!["--edition", "2021", "-O", "-o", "harness", "harness.rs"];
        let extern_arg;
        let deps_arg;
        if let Some(libm) = &libm {
            extern_arg = format!("libm={}", libm.display());
            deps_arg = format!("dependency={}", libm.parent().unwrap().display());
            args.extend(["--extern", &extern_arg, "-L", &deps_arg]);
        }
        run(&dir, "rustc", &args);
        let cases = sys.cases(CASES, 13);
        write_cases(&dir, &cases);
        let out = run(&dir, dir.join("harness").to_str().unwrap(), &[]);
        check(&sys, test, &out, &cases, tol);
    }
}

#[test]
fn rust_f64_compiles_and_agrees() {
    rust_run("rust_f64", Float::F64, false);
}

#[test]
fn rust_f32_compiles_and_agrees() {
    rust_run("rust_f32", Float::F32, false);
}

#[test]
fn rust_no_std_libm_compiles_and_agrees() {
    rust_run("rust_no_std_f64", Float::F64, true);
    rust_run("rust_no_std_f32", Float::F32, true);
}

#[test]
fn rust_output_is_rustfmt_and_clippy_clean() {
    let test = "rust_fmt_clippy";
    if no_compile(test)
        || !have_tool("rustfmt", &["--version"], test)
        || !have_tool("clippy-driver", &["--version"], test)
    {
        return;
    }
    let libm = libm_rlib();
    let systems = systems_for(Float::F64);
    for (float, no_std) in [
        (Float::F64, false),
        (Float::F32, false),
        (Float::F64, true),
        (Float::F32, true),
    ] {
        if no_std && libm.is_none() {
            skip(
                test,
                "the libm rlib of the dev-dependency was not found next to the test binary",
            );
            continue;
        }
        // Every system's module in one library crate: one clippy run per variant.
        let dir = workdir(&format!("{test}-{float:?}-{no_std}"), &systems[0]);
        let opts = Options {
            float,
            no_std,
            ..Default::default()
        };
        let attr = if no_std { "#![no_std]\n" } else { "" };
        let mut lib = format!("{attr}//! Generated code under test.\n");
        let mut sources = Vec::new();
        for (i, sys) in systems.iter().enumerate() {
            let files = generate(&sys.lowered(), &sys.header(), Target::Rust, &opts).unwrap();
            let file = format!("generated{i}.rs");
            std::fs::write(dir.join(&file), &files[0].contents).unwrap();
            lib.push_str(&format!(
                "\n/// The generated file of `{}`.\n#[path = \"{file}\"]\npub mod generated{i};\n",
                sys.name
            ));
            sources.push(file);
        }
        let mut fmt_args = vec!["--edition", "2021", "--check"];
        fmt_args.extend(sources.iter().map(String::as_str));
        run(&dir, "rustfmt", &fmt_args);
        std::fs::write(dir.join("lib.rs"), lib).unwrap();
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
        let extern_arg;
        let deps_arg;
        if no_std {
            let libm = libm.as_ref().unwrap();
            extern_arg = format!("libm={}", libm.display());
            deps_arg = format!("dependency={}", libm.parent().unwrap().display());
            args.extend(["--extern", &extern_arg, "-L", &deps_arg]);
        }
        run(&dir, "clippy-driver", &args);
    }
}

// ----- Python -----------------------------------------------------------------------------

#[test]
fn python_runs_and_agrees() {
    python_run_on("python", systems_for(Float::F64));
}

fn python_run_on(test: &str, systems: Vec<System>) {
    if no_compile(test) || !have_tool("python3", &["--version"], test) {
        return;
    }
    for sys in systems {
        let dir = workdir(test, &sys);
        gen_into(&sys, Target::Python, &Options::default(), &dir);
        std::fs::write(dir.join("harness.py"), python_harness(&sys)).unwrap();
        let cases = sys.cases(CASES, 17);
        write_cases(&dir, &cases);
        let out = run(&dir, "python3", &["harness.py"]);
        check(&sys, test, &out, &cases, 1e-12);
    }
}

/// Counts the operations of `control` and `dynamics` with Python's own parser and
/// compares them with the "Total ops" comment of each function (the input limits' clamp
/// is not counted there, so it is not counted here).
const OP_COUNTER: &str = r##"
import ast, re, sys
src = open(sys.argv[1]).read()
for fn in ast.parse(src).body:
    if not isinstance(fn, ast.FunctionDef) or fn.name not in ("control", "dynamics"):
        continue
    c = {"add_sub": 0, "mul": 0, "div": 0, "calls": 0}
    for node in ast.walk(fn):
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, (ast.Add, ast.Sub)):
                c["add_sub"] += 1
            elif isinstance(node.op, ast.Mult):
                if not isinstance(node.left, ast.List):
                    c["mul"] += 1
            elif isinstance(node.op, ast.Div):
                c["div"] += 1
            else:
                raise SystemExit("unexpected operator in " + fn.name)
        elif isinstance(node, ast.UnaryOp) and not isinstance(node.operand, ast.Constant):
            c["add_sub"] += 1
        elif isinstance(node, ast.Call):
            c["calls"] += 1
        # The input limits' clamp min(max(u, lo), hi) is outside the counts.
        if (isinstance(node, ast.Return) and isinstance(node.value, ast.Call)
                and getattr(node.value.func, "id", None) == "min"
                and isinstance(node.value.args[0], ast.Call)
                and getattr(node.value.args[0].func, "id", None) == "max"):
            c["calls"] -= 2
    body = ast.get_source_segment(src, fn)
    m = re.search(r"# Total ops: (\d+) \((\d+) add/sub, (\d+) mul, (\d+) div, (\d+) calls?\)", body)
    want = dict(zip(["total", "add_sub", "mul", "div", "calls"], map(int, m.groups())))
    got = dict(c, total=sum(c.values()))
    if got != want:
        raise SystemExit("%s: counted %s, comment says %s" % (fn.name, got, want))
    print(fn.name, got["total"])
"##;

#[test]
fn python_is_pep8_clean_and_op_counts_match_the_code() {
    let test = "python_pep8_ops";
    if no_compile(test) || !have_tool("python3", &["--version"], test) {
        return;
    }
    let pycodestyle = have_tool("python3", &["-m", "pycodestyle", "--version"], test);
    for sys in systems_for(Float::F64) {
        let dir = workdir(test, &sys);
        gen_into(&sys, Target::Python, &Options::default(), &dir);
        let file = format!(
            "{}.py",
            baclns_codegen::internal::codegen::ident::python_module(&sys.name)
        );
        std::fs::write(dir.join("count.py"), OP_COUNTER).unwrap();
        let out = run(&dir, "python3", &["count.py", &file]);
        assert_eq!(out.lines().count(), 2, "{out}");
        if pycodestyle {
            run(
                &dir,
                "python3",
                &["-m", "pycodestyle", "--max-line-length=79", &file],
            );
        }
    }
}

// ----- MATLAB / Octave --------------------------------------------------------------------

fn octave_harness(sys: &System) -> String {
    let l = Layout::of(sys);
    let name = baclns_codegen::internal::codegen::ident::sanitize(&sys.name);
    let n = l.n;
    let mut s = String::from("cases = load('cases.txt');\nfid = fopen('out.txt', 'w');\nfor r = 1:size(cases, 1)\n  v = cases(r, :);\n");
    writeln!(s, "  p = {name}_params();").unwrap();
    for (k, f) in fields(sys).iter().enumerate() {
        writeln!(s, "  p.{f} = v({});", l.param(k) + 1).unwrap();
    }
    writeln!(s, "  x = v({}:{})';", l.x(0) + 1, l.x(0) + n).unwrap();
    let mut cargs = Vec::new();
    let mut dargs = Vec::new();
    if sys.time {
        cargs.push("v(1)".to_string());
        dargs.push("v(1)".to_string());
    }
    cargs.push("x".into());
    dargs.push("x".into());
    if sys.reference {
        writeln!(s, "  yr = v({}:{})';", l.yr(0) + 1, l.yr(0) + n + 1).unwrap();
        cargs.push("yr".into());
    }
    dargs.push(format!("v({})", l.u() + 1));
    cargs.push("p".into());
    dargs.push("p".into());
    writeln!(
        s,
        "  u = {name}_control({});\n  dx = {name}_dynamics({});",
        cargs.join(", "),
        dargs.join(", ")
    )
    .unwrap();
    // The default parameters give the same result as passing them.
    let default_args = cargs[..cargs.len() - 1].join(", ");
    writeln!(s, "  if r == 1\n    assert({name}_control({default_args}) == {name}_control({default_args}, {name}_params()));\n  end").unwrap();
    writeln!(s, "  assert(isequal(size(dx), [{n} 1]));").unwrap();
    s.push_str("  fprintf(fid, '%.17g', u);\n  fprintf(fid, ' %.17g', dx);\n  fprintf(fid, '\\n');\nend\nfclose(fid);\n");
    s
}

#[test]
fn matlab_runs_unchanged_in_octave_and_agrees() {
    octave_run_on("matlab_octave", systems_for(Float::F64));
}

fn octave_run_on(test: &str, systems: Vec<System>) {
    if no_compile(test) || !have_tool("octave-cli", &["--version"], test) {
        return;
    }
    for sys in systems {
        let dir = workdir(test, &sys);
        gen_into(&sys, Target::Matlab, &Options::default(), &dir);
        std::fs::write(dir.join("harness.m"), octave_harness(&sys)).unwrap();
        let cases = sys.cases(CASES, 19);
        write_cases(&dir, &cases);
        run(
            &dir,
            "octave-cli",
            &["--norc", "--quiet", "--no-history", "harness.m"],
        );
        let out = std::fs::read_to_string(dir.join("out.txt")).unwrap();
        check(&sys, test, &out, &cases, 1e-12);
    }
}

// ----- ROS 2 ------------------------------------------------------------------------------

fn cpp_harness(sys: &System) -> String {
    let l = Layout::of(sys);
    let base = sys.name.to_lowercase();
    let mut s = format!("#include <cstdio>\n#include <fstream>\n\n#include \"{base}_controller/{base}.hpp\"\n\nnamespace s = {base}_controller;\n\nint main()\n{{\n");
    writeln!(
        s,
        "  std::ifstream in(\"cases.txt\");\n  double v[{}];\n  for (;;) {{",
        l.cols()
    )
    .unwrap();
    s.push_str(
        "    for (double & d : v) {\n      if (!(in >> d)) {\n        return 0;\n      }\n    }\n",
    );
    s.push_str("    s::Params p = s::PARAMS_DEFAULT;\n");
    for (k, f) in fields(sys).iter().enumerate() {
        writeln!(s, "    p.{f} = v[{}];", l.param(k)).unwrap();
    }
    writeln!(s, "    double x[s::N];\n    double dx[s::N];\n    for (std::size_t i = 0; i < s::N; ++i) {{\n      x[i] = v[{} + i];\n    }}", l.x(0)).unwrap();
    if sys.reference {
        writeln!(s, "    double yr[s::N + 1];\n    for (std::size_t i = 0; i < s::N + 1; ++i) {{\n      yr[i] = v[{} + i];\n    }}", l.yr(0)).unwrap();
    }
    let t = if sys.time { "v[0], " } else { "" };
    let yr = if sys.reference { "yr, " } else { "" };
    writeln!(
        s,
        "    const double u = s::control({t}x, {yr}p);\n    s::dynamics({t}x, v[{}], p, dx);",
        l.u()
    )
    .unwrap();
    s.push_str("    std::printf(\"%.17g\", u);\n    for (std::size_t i = 0; i < s::N; ++i) {\n      std::printf(\" %.17g\", dx[i]);\n    }\n    std::printf(\"\\n\");\n  }\n}\n");
    s
}

#[test]
fn ros2_law_header_compiles_with_gxx_and_agrees() {
    let test = "ros2_law_header";
    if no_compile(test) || !have_tool("g++", &["--version"], test) {
        return;
    }
    for sys in systems_for(Float::F64) {
        let dir = workdir(test, &sys);
        gen_into(&sys, Target::Ros2, &Options::default(), &dir);
        let pkg = format!("{}_controller", sys.name.to_lowercase());
        std::fs::write(dir.join("harness.cpp"), cpp_harness(&sys)).unwrap();
        let include = format!("-I{pkg}/include");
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
                "-O2",
                &include,
                "-o",
                "harness",
                "harness.cpp",
            ],
        );
        let cases = sys.cases(CASES, 23);
        write_cases(&dir, &cases);
        let out = run(&dir, dir.join("harness").to_str().unwrap(), &[]);
        check(&sys, test, &out, &cases, 1e-12);
    }
}

#[test]
fn ros2_package_files_are_well_formed() {
    let test = "ros2_package";
    if no_compile(test) {
        return;
    }
    let xmllint = have_tool("xmllint", &["--version"], test);
    let python = have_tool("python3", &["--version"], test);
    let pycodestyle = python && have_tool("python3", &["-m", "pycodestyle", "--version"], test);
    for sys in systems() {
        let dir = workdir(test, &sys);
        gen_into(&sys, Target::Ros2, &Options::default(), &dir);
        let pkg = format!("{}_controller", sys.name.to_lowercase());
        let root = dir.join(&pkg);
        let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
        assert!(readme.contains("not built against rclcpp here"), "{readme}");
        let node = std::fs::read_to_string(root.join(format!("src/{pkg}_node.cpp"))).unwrap();
        for (p, _) in &sys.parameters {
            let p = ros_parameter(p);
            assert!(
                node.contains(&format!("declare(\"{p}\"")),
                "parameter {p} is not declared"
            );
        }
        for g in sys.gain_names() {
            assert!(
                node.contains(&format!("declare(\"{g}\"")),
                "gain {g} is not declared"
            );
        }
        assert!(
            node.contains("ParameterDescriptor") && node.contains("add_on_set_parameters_callback")
        );
        if xmllint {
            // The format-3 schema is not installed here, so this checks well-formedness.
            let schema = Path::new("/usr/share/ros/schema/package_format3.xsd");
            if schema.is_file() {
                run(
                    &root,
                    "xmllint",
                    &[
                        "--noout",
                        "--schema",
                        schema.to_str().unwrap(),
                        "package.xml",
                    ],
                );
            } else {
                run(&root, "xmllint", &["--noout", "package.xml"]);
            }
        }
        if python {
            let launch = format!("launch/{pkg}.launch.py");
            run(&root, "python3", &["-m", "py_compile", &launch]);
            if pycodestyle {
                run(
                    &root,
                    "python3",
                    &["-m", "pycodestyle", "--max-line-length=79", &launch],
                );
            }
            // catkin_pkg (ROS's own manifest parser, which validates format 3) and PyYAML
            // check the manifest and the parameters more deeply; CI installs both and
            // requires them, locally they are optional.
            let check = format!(
                "import importlib.util as u, os, sys\nif os.environ.get('BACLNS_REQUIRE_ALL_TOOLS') and not (u.find_spec('catkin_pkg') and u.find_spec('yaml')):\n    sys.exit('catkin_pkg and PyYAML are required (BACLNS_REQUIRE_ALL_TOOLS is set)')\nif u.find_spec('catkin_pkg'):\n    from catkin_pkg.package import parse_package\n    p = parse_package('.')\n    assert p.package_format == 3 and p.name == '{pkg}', p\nif u.find_spec('yaml'):\n    import yaml\n    d = yaml.safe_load(open('config/{pkg}.yaml'))\n    ps = d['{pkg}']['ros__parameters']\n    assert all(isinstance(v, float) for v in ps.values()), ps\n    print(sorted(ps))\n"
            );
            std::fs::write(root.join("check.py"), check).unwrap();
            run(&root, "python3", &["check.py"]);
        }
    }
}

/// A test driver for the generated node, compiled against `tests/ros2_mock`.
fn node_driver(sys: &System) -> String {
    let base = sys.name.to_lowercase();
    let pkg = format!("{base}_controller");
    let class: String = base
        .split('_')
        .filter(|w| !w.is_empty())
        .map(|w| w[..1].to_uppercase() + &w[1..])
        .collect::<String>()
        + "ControllerNode";
    let n = sys.states.len();
    let fields = fields(sys);
    let names: Vec<String> = sys
        .parameters
        .iter()
        .map(|p| ros_parameter(&p.0))
        .chain(sys.gain_names())
        .collect();
    let mut s = String::new();
    writeln!(s, "#include <cmath>\n#include <cstdio>\n\n#define main generated_node_main\n#include \"{pkg}_node.cpp\"\n#undef main\n").unwrap();
    writeln!(s, "namespace ns = {pkg};\n").unwrap();
    s.push_str("static int fail(const char * what, int line)\n{\n  std::fprintf(stderr, \"FAILED line %d: %s\\n\", line, what);\n  return 1;\n}\n\n");
    s.push_str("#define CHECK(c) do {if (!(c)) {return fail(#c, __LINE__);}} while (0)\n\n");
    s.push_str("static bool same(double a, double b)\n{\n  return std::fabs(a - b) <= 1e-15 * std::fmax(1.0, std::fabs(b));\n}\n\n");
    s.push_str("int main()\n{\n");
    writeln!(
        s,
        "  auto node = std::make_shared<ns::{class}>();\n  auto & r = rclcpp::recorder();"
    )
    .unwrap();
    writeln!(s, "  CHECK(r.declared.size() == {});", names.len()).unwrap();
    for (name, f) in names.iter().zip(&fields) {
        writeln!(s, "  CHECK(r.declared.count(\"{name}\") == 1 && !r.declared[\"{name}\"].description.empty());").unwrap();
        writeln!(
            s,
            "  CHECK(r.values[\"{name}\"] == ns::PARAMS_DEFAULT.{f});"
        )
        .unwrap();
    }
    s.push_str("  auto & control = *r.publishers.at(\"control\");\n  auto & state = *r.subscriptions.at(\"state\");\n");
    // Inside the `assume` ranges, where the law is defined.
    let xs: Vec<String> = (0..n)
        .map(|i| match sys.state_ranges.get(i) {
            Some(&(lo, hi)) if (lo, hi) != (-1.0, 1.0) => format!("{:?}", 0.5 * (lo + hi)),
            _ => format!("{:?}", 0.3 - 0.25 * i as f64),
        })
        .collect();
    writeln!(s, "  std_msgs::msg::Float64MultiArray msg;\n  msg.data = {{{}}};\n  const double x[ns::N] = {{{}}};", xs.join(", "), xs.join(", ")).unwrap();
    s.push_str("  r.clock_seconds = 2.5;\n  ns::Params p = ns::PARAMS_DEFAULT;\n");
    let mut args = Vec::new();
    if sys.time {
        args.push("2.5".to_string());
    }
    args.push("x".into());
    if sys.reference {
        let yr: Vec<String> = (0..=n)
            .map(|j| format!("{:?}", 0.1 * (j as f64 + 1.0)))
            .collect();
        writeln!(s, "  const double yr[ns::N + 1] = {{{}}};", yr.join(", ")).unwrap();
        s.push_str("  state.callback(msg);\n  CHECK(control.count == 0);  // no reference yet\n");
        writeln!(s, "  std_msgs::msg::Float64MultiArray ref;\n  ref.data = {{{}}};\n  r.subscriptions.at(\"reference\")->callback(ref);", yr.join(", ")).unwrap();
        args.push("yr".into());
    }
    args.push("p".into());
    let call = format!("ns::control({})", args.join(", "));
    writeln!(
        s,
        "  state.callback(msg);\n  CHECK(control.count == 1 && same(control.last.data, {call}));"
    )
    .unwrap();
    // A gain update applies; a non-positive gain and a non-double are rejected.
    let k1 = fields.last().unwrap();
    let k1_name = names.last().unwrap();
    writeln!(s, "  CHECK(rclcpp::set_parameters({{rclcpp::Parameter(\"{k1_name}\", 2.0 * p.{k1})}}).successful);\n  p.{k1} = 2.0 * p.{k1};").unwrap();
    writeln!(
        s,
        "  state.callback(msg);\n  CHECK(control.count == 2 && same(control.last.data, {call}));"
    )
    .unwrap();
    writeln!(
        s,
        "  CHECK(!rclcpp::set_parameters({{rclcpp::Parameter(\"{k1_name}\", -1.0)}}).successful);"
    )
    .unwrap();
    writeln!(
        s,
        "  CHECK(!rclcpp::set_parameters({{rclcpp::Parameter(\"{k1_name}\", 3)}}).successful);"
    )
    .unwrap();
    if let (Some(p0), Some(f0)) = (names.first(), fields.first()) {
        if sys.parameters.first().map(|q| q.0.as_str()) == Some(p0.as_str()) {
            writeln!(s, "  CHECK(rclcpp::set_parameters({{rclcpp::Parameter(\"{p0}\", 1.5 * p.{f0})}}).successful);\n  p.{f0} = 1.5 * p.{f0};").unwrap();
        }
    }
    writeln!(
        s,
        "  state.callback(msg);\n  CHECK(control.count == 3 && same(control.last.data, {call}));"
    )
    .unwrap();
    s.push_str("  msg.data.push_back(1.0);\n  state.callback(msg);\n  CHECK(control.count == 3 && r.warnings > 0);  // wrong size: ignored\n");
    s.push_str("  std::printf(\"ok\\n\");\n  return 0;\n}\n");
    s
}

#[test]
fn ros2_node_runs_against_an_rclcpp_stand_in() {
    ros2_node_on("ros2_node_stand_in", systems());
}

fn ros2_node_on(test: &str, systems: Vec<System>) {
    if no_compile(test) || !have_tool("g++", &["--version"], test) {
        return;
    }
    let mock = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2_mock");
    for sys in systems {
        let dir = workdir(test, &sys);
        gen_into(&sys, Target::Ros2, &Options::default(), &dir);
        let pkg = format!("{}_controller", sys.name.to_lowercase());
        std::fs::write(dir.join("driver.cpp"), node_driver(&sys)).unwrap();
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
        let out = run(&dir, dir.join("driver").to_str().unwrap(), &[]);
        assert_eq!(out.trim(), "ok", "{}", &sys.name);
    }
}
