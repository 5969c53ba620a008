//! The harnesses that run generated code: a fresh work folder per test, the C and
//! Python programs that read random cases and print `control` and `dynamics`, and the
//! check of their output against the lowered program's tape and direct evaluation of the
//! canonical expressions. Shared by `codegen_compile_e2e.rs` and the property tests.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use baclns_codegen::internal::codegen::ident::Namer;
use baclns_codegen::internal::codegen::{generate, Options, Target};
use baclns_codegen::internal::program::{clamp, lower_law, Construction};

use super::{close, Case, System};

pub const C_FLAGS: &[&str] = &[
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wconversion",
    "-Wshadow",
    "-Werror",
];

pub fn no_compile(test: &str) -> bool {
    if std::env::var_os("BACLNS_TEST_NO_COMPILE").is_some() {
        eprintln!("SKIPPED {test}: BACLNS_TEST_NO_COMPILE is set");
        return true;
    }
    false
}

/// A fresh work folder for one test and system, removed when the test passes (kept for
/// inspection when it fails or when `BACLNS_KEEP_TEST_DIRS` is set).
pub struct Work(PathBuf);

impl std::ops::Deref for Work {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Work {
    fn drop(&mut self) {
        if !std::thread::panicking() && std::env::var_os("BACLNS_KEEP_TEST_DIRS").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
            // The per-process parent goes once it is empty.
            if let Some(parent) = self.0.parent() {
                let _ = std::fs::remove_dir(parent);
            }
        }
    }
}

pub fn workdir(test: &str, sys: &System) -> Work {
    let dir = std::env::temp_dir()
        .join(format!("baclns-compile-{}", std::process::id()))
        .join(format!("{test}-{}", sys.name));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Work(dir)
}

pub fn gen_into(sys: &System, target: Target, opts: &Options, dir: &Path) {
    let files = generate(&sys.lowered(), &sys.header(), target, opts).unwrap();
    baclns_codegen::write_files(dir, &files).unwrap();
}

/// Runs a command in `dir`, panicking with its output when it fails; returns stdout.
pub fn run(dir: &Path, program: &str, args: &[&str]) -> String {
    let out = Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {program}: {e}"));
    assert!(
        out.status.success(),
        "`{program} {}` failed in {}:\n{}\n{}",
        args.join(" "),
        dir.display(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// The case columns: t, x[n], yr[n+1], u, parameters, gains.
pub struct Layout {
    pub n: usize,
    pub np: usize,
}

impl Layout {
    pub fn of(sys: &System) -> Layout {
        Layout {
            n: sys.states.len(),
            np: sys.parameters.len(),
        }
    }
    pub fn x(&self, i: usize) -> usize {
        1 + i
    }
    pub fn yr(&self, j: usize) -> usize {
        1 + self.n + j
    }
    pub fn u(&self) -> usize {
        2 + 2 * self.n
    }
    pub fn param(&self, k: usize) -> usize {
        3 + 2 * self.n + k
    }
    pub fn cols(&self) -> usize {
        3 + 2 * self.n + self.np + self.n
    }
}

pub fn write_cases(dir: &Path, cases: &[Case]) {
    let mut s = String::new();
    for c in cases {
        let mut v = vec![c.t];
        v.extend(&c.x);
        v.extend(&c.yr);
        v.push(c.u);
        v.extend(&c.params);
        let line: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        writeln!(s, "{}", line.join(" ")).unwrap();
    }
    std::fs::write(dir.join("cases.txt"), s).unwrap();
}

/// `[u, dx...]` per case from the tape and from direct evaluation.
pub fn expected(sys: &System, cases: &[Case]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let progs = lower_law(&sys.input(), Construction::Auto).unwrap();
    let (ct, dt) = (progs.control.tape(), progs.dynamics.tape());
    let mut cregs = vec![0.0; ct.n_regs()];
    let mut dregs = vec![0.0; dt.n_regs()];
    let mut tape = Vec::new();
    let mut direct = Vec::new();
    for case in cases {
        let cin: Vec<f64> = progs
            .control_slots
            .iter()
            .map(|s| sys.slot_value(*s, case))
            .collect();
        let din: Vec<f64> = progs
            .dynamics_slots
            .iter()
            .map(|s| sys.slot_value(*s, case))
            .collect();
        let mut u = [0.0];
        let mut dx = vec![0.0; sys.states.len()];
        ct.eval(&cin, &mut cregs, &mut u);
        dt.eval(&din, &mut dregs, &mut dx);
        // Every target returns the law clamped to the input limits.
        let mut row = vec![clamp(sys.input_limits, u[0])];
        row.extend(dx);
        tape.push(row);
        let (ru, rdx) = sys.reference_values(case);
        let mut row = vec![clamp(sys.input_limits, ru)];
        row.extend(rdx);
        direct.push(row);
    }
    (tape, direct)
}

pub fn parse(out: &str) -> Vec<Vec<f64>> {
    out.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split_whitespace()
                .map(|s| {
                    s.parse::<f64>()
                        .unwrap_or_else(|_| panic!("bad number {s}"))
                })
                .collect()
        })
        .collect()
}

/// Checks a harness's output against the tape and direct evaluation.
pub fn check(sys: &System, label: &str, out: &str, cases: &[Case], tol: f64) {
    let got = parse(out);
    let (tape, direct) = expected(sys, cases);
    assert_eq!(
        got.len(),
        cases.len(),
        "{label} {}: {} result lines for {} cases",
        sys.name,
        got.len(),
        cases.len()
    );
    for (k, row) in got.iter().enumerate() {
        assert_eq!(
            row.len(),
            sys.states.len() + 1,
            "{label} {}: line {k}",
            sys.name
        );
        for (j, v) in row.iter().enumerate() {
            let what = if j == 0 {
                "control".to_string()
            } else {
                format!("dynamics[{}]", j - 1)
            };
            assert!(
                close(*v, tape[k][j], tol),
                "{label} {}: {what} = {v}, tape {} at {:?}",
                sys.name,
                tape[k][j],
                cases[k]
            );
            assert!(
                close(*v, direct[k][j], tol),
                "{label} {}: {what} = {v}, direct evaluation {} at {:?}",
                sys.name,
                direct[k][j],
                cases[k]
            );
        }
    }
}

/// The names the generator gives parameters and gains (the same in every target).
pub fn names(sys: &System) -> (Vec<String>, Vec<String>) {
    let mut n = Namer::new(&baclns_codegen::internal::codegen::ident::generated(
        &sys.name,
    ));
    let _states: Vec<String> = sys.states.iter().map(|s| n.name(s)).collect();
    let params: Vec<String> = sys.parameters.iter().map(|p| n.name(&p.0)).collect();
    let gains: Vec<String> = sys.gain_names().iter().map(|g| n.name(g)).collect();
    (params, gains)
}

pub fn fields(sys: &System) -> Vec<String> {
    let (p, g) = names(sys);
    p.into_iter().chain(g).collect()
}

pub fn c_harness(sys: &System, include: &str, ty: &str) -> String {
    let l = Layout::of(sys);
    let name = &sys.name;
    let upper = name.to_uppercase();
    let mut s = format!("#include <stdio.h>\n#include \"{include}\"\n\nint main(void) {{\n");
    writeln!(s, "    FILE *in = fopen(\"cases.txt\", \"r\");\n    double v[{}];\n    if (in == NULL) {{\n        return 1;\n    }}", l.cols()).unwrap();
    s.push_str("    for (;;) {\n");
    writeln!(s, "        for (int i = 0; i < {}; i++) {{\n            if (fscanf(in, \"%lf\", &v[i]) != 1) {{\n                fclose(in);\n                return 0;\n            }}\n        }}", l.cols()).unwrap();
    writeln!(s, "        {ty} x[{upper}_N];\n        {ty} dx[{upper}_N];").unwrap();
    writeln!(s, "        for (int i = 0; i < {upper}_N; i++) {{\n            x[i] = ({ty})v[{} + i];\n        }}", l.x(0)).unwrap();
    if sys.reference {
        writeln!(s, "        {ty} yr[{upper}_N + 1];").unwrap();
        writeln!(s, "        for (int i = 0; i < {upper}_N + 1; i++) {{\n            yr[i] = ({ty})v[{} + i];\n        }}", l.yr(0)).unwrap();
    }
    writeln!(s, "        {name}_params_t p = {upper}_PARAMS_DEFAULT;").unwrap();
    for (k, f) in fields(sys).iter().enumerate() {
        writeln!(s, "        p.{f} = ({ty})v[{}];", l.param(k)).unwrap();
    }
    let t = if sys.time {
        format!("({ty})v[0], ")
    } else {
        String::new()
    };
    let yr = if sys.reference { "yr, " } else { "" };
    writeln!(s, "        const {ty} u = {name}_control({t}x, {yr}&p);").unwrap();
    writeln!(
        s,
        "        {name}_dynamics({t}x, ({ty})v[{}], &p, dx);",
        l.u()
    )
    .unwrap();
    s.push_str("        printf(\"%.17g\", (double)u);\n");
    writeln!(s, "        for (int i = 0; i < {upper}_N; i++) {{\n            printf(\" %.17g\", (double)dx[i]);\n        }}").unwrap();
    s.push_str("        printf(\"\\n\");\n    }\n}\n");
    s
}

pub fn python_harness(sys: &System) -> String {
    let l = Layout::of(sys);
    let module = baclns_codegen::internal::codegen::ident::python_module(&sys.name);
    let keys: Vec<String> = sys
        .parameters
        .iter()
        .map(|p| p.0.to_string())
        .chain(sys.gain_names())
        .collect();
    let mut s = format!("import sys\nsys.path.insert(0, \".\")\nimport {module} as m\n\n");
    writeln!(s, "keys = {keys:?}").unwrap();
    s.push_str("assert list(m.PARAMS) == keys\n");
    s.push_str("for line in open(\"cases.txt\"):\n    v = [float(s) for s in line.split()]\n    p = dict(m.PARAMS)\n");
    writeln!(
        s,
        "    for i, k in enumerate(keys):\n        p[k] = v[{} + i]",
        l.param(0)
    )
    .unwrap();
    writeln!(s, "    x = v[{}:{}]", l.x(0), l.x(0) + l.n).unwrap();
    let mut cargs = Vec::new();
    let mut dargs = Vec::new();
    if sys.time {
        cargs.push("v[0]".to_string());
        dargs.push("v[0]".to_string());
    }
    cargs.push("x".into());
    dargs.push("x".into());
    if sys.reference {
        cargs.push(format!("v[{}:{}]", l.yr(0), l.yr(0) + l.n + 1));
    }
    dargs.push(format!("v[{}]", l.u()));
    cargs.push("p".into());
    dargs.push("p".into());
    writeln!(
        s,
        "    u = m.control({})\n    dx = m.dynamics({})",
        cargs.join(", "),
        dargs.join(", ")
    )
    .unwrap();
    s.push_str("    assert isinstance(dx, list) and len(dx) == m.N\n");
    s.push_str("    print(\" \".join(repr(float(z)) for z in [u] + dx))\n");
    s
}
