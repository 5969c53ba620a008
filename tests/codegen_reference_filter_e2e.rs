//! The reference filter: its exact step against a numerical matrix exponential of the
//! filter's companion matrix, every target's generated `reference_filter` compiled and
//! run against that step, and a simulated step response through the filter.

mod codegen_support;
mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use baclns_codegen::internal::program::ReferenceFilter;
use baclns_codegen::{Config, Float, Target};
use codegen_support::have_tool;
use common::SplitMix64;
use nalgebra::DMatrix;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// `e^{M dt}` of the augmented `[[A, b], [0, 0]]` applied to `[w; r]`: the exact step.
fn expm_step(f: &ReferenceFilter, w: &[f64], r: f64, dt: f64) -> Vec<f64> {
    let m = f.n + 1;
    let (a, b) = f.companion();
    let mut big = DMatrix::zeros(m + 1, m + 1);
    for i in 0..m {
        for j in 0..m {
            big[(i, j)] = a[i * m + j] * dt;
        }
        big[(i, m)] = b[i] * dt;
    }
    let e = big.exp();
    (0..m)
        .map(|i| (0..m).map(|j| e[(i, j)] * w[j]).sum::<f64>() + e[(i, m)] * r)
        .collect()
}

/// The largest difference relative to the size of the derivative it belongs to
/// (`|w_k|` scales like `ω^k`).
fn relative_error(got: &[f64], want: &[f64], omega: f64) -> f64 {
    got.iter()
        .zip(want)
        .enumerate()
        .map(|(k, (g, w))| (g - w).abs() / (1.0 + omega.powi(k as i32)).max(w.abs()))
        .fold(0.0, f64::max)
}

#[test]
fn the_exact_step_equals_the_matrix_exponential() {
    let mut rng = SplitMix64(7);
    for n in 1..=5 {
        for &omega in &[0.5, 2.0, 30.0] {
            // The sum's terms grow like (ω dt)^k / k! before e^{-ω dt} shrinks them, so the
            // rounding grows with ω dt (see `ReferenceFilter`): 1e-12 up to ω dt = 2.
            for &(omega_dt, tol) in &[
                (1e-3, 1e-12),
                (0.05, 1e-12),
                (0.5, 1e-12),
                (2.0, 1e-12),
                (5.0, 1e-10),
            ] {
                let f = ReferenceFilter {
                    bandwidth: omega,
                    n,
                };
                let dt = omega_dt / omega;
                let w: Vec<f64> = (0..=n)
                    .map(|k| rng.uniform(-1.0, 1.0) * omega.powi(k as i32))
                    .collect();
                let r = rng.uniform(-1.0, 1.0);
                let want = expm_step(&f, &w, r, dt);
                let mut got = w.clone();
                f.step(&mut got, r, dt);
                let e = relative_error(&got, &want, omega);
                assert!(
                    e < tol,
                    "n = {n}, omega = {omega}, omega dt = {omega_dt}: {got:?} vs {want:?} ({e:e})"
                );
            }
        }
    }
}

#[test]
fn a_held_setpoint_is_reached_with_zero_derivatives() {
    let f = ReferenceFilter {
        bandwidth: 2.0,
        n: 3,
    };
    let mut w = vec![0.0; 4];
    for _ in 0..2000 {
        f.step(&mut w, 1.5, 0.01);
    }
    assert!(
        (w[0] - 1.5).abs() < 1e-12 && w[1..].iter().all(|d| d.abs() < 1e-10),
        "{w:?}"
    );
}

/// A filter step to check: `(w, r, dt)` and the in-crate result.
type Case = (Vec<f64>, f64, f64, Vec<f64>);

/// Cases `(w, r, dt)` for the jerk example (n = 3, ω = 2) and the in-crate step of each.
fn cases() -> (ReferenceFilter, Vec<Case>) {
    let f = ReferenceFilter {
        bandwidth: 2.0,
        n: 3,
    };
    let mut rng = SplitMix64(11);
    let cases = (0..64)
        .map(|i| {
            let w: Vec<f64> = (0..4)
                .map(|k| rng.uniform(-1.0, 1.0) * 2f64.powi(k))
                .collect();
            let r = 3.0 * rng.uniform(-1.0, 1.0);
            let dt = [1e-4, 1e-3, 0.01, 0.1, 1.0][i % 5];
            let mut next = w.clone();
            f.step(&mut next, r, dt);
            (w, r, dt, next)
        })
        .collect();
    (f, cases)
}

fn generate(target: Target, float: Float, dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    Config::new()
        .target(target)
        .float(float)
        .out_dir(dir)
        .compile(&[Path::new(ROOT).join("examples/jerk_setpoint.toml")])
        .expect("the example generates");
}

fn workdir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("baclns-filter-{}-{name}", std::process::id()))
}

/// Each case on a line: `w0 w1 w2 w3 r dt`.
fn case_lines(cases: &[Case]) -> String {
    let mut s = String::new();
    for (w, r, dt, _) in cases {
        for v in w {
            write!(s, "{v:e} ").unwrap();
        }
        writeln!(s, "{r:e} {dt:e}").unwrap();
    }
    s
}

fn compare(out: &str, tol: f64, what: &str) {
    let (f, cases) = cases();
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), cases.len(), "{what}: {out}");
    for (line, (_, _, _, want)) in lines.iter().zip(&cases) {
        let got: Vec<f64> = line
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        let e = relative_error(&got, want, f.bandwidth);
        assert!(e < tol, "{what}: {got:?} vs {want:?} ({e:e})");
    }
}

fn run(dir: &Path, program: &str, args: &[&str]) -> String {
    let out = Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("{program}: {e}"));
    assert!(
        out.status.success(),
        "{program} {args:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn c_reference_filter_agrees_f64_and_f32() {
    if !have_tool("gcc", &["--version"], "reference_filter_c") {
        return;
    }
    let (_, cases) = cases();
    for (float, ty, fmt, tol) in [
        (Float::F64, "double", "%.17g", 1e-12),
        (Float::F32, "float", "%.9g", 1e-5),
    ] {
        let dir = workdir(&format!("c-{ty}"));
        generate(Target::C, float, &dir);
        std::fs::write(dir.join("cases.txt"), case_lines(&cases)).unwrap();
        let main = format!(
            r#"#include "jerk_setpoint.h"
#include <stdio.h>
int main(void) {{
    FILE *f = fopen("cases.txt", "r");
    double v[6];
    while (fscanf(f, "%lf %lf %lf %lf %lf %lf", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5]) == 6) {{
        {ty} w[JERK_SETPOINT_N + 1] = {{ ({ty})v[0], ({ty})v[1], ({ty})v[2], ({ty})v[3] }};
        jerk_setpoint_reference_filter(w, ({ty})v[4], ({ty})v[5]);
        printf("{fmt} {fmt} {fmt} {fmt}\n", (double)w[0], (double)w[1], (double)w[2], (double)w[3]);
    }}
    fclose(f);
    return 0;
}}
"#
        );
        std::fs::write(dir.join("main.c"), main).unwrap();
        run(
            &dir,
            "gcc",
            &[
                "-std=c99",
                "-Wall",
                "-Wextra",
                "-Wpedantic",
                "-Werror",
                "-o",
                "main",
                "main.c",
                "jerk_setpoint.c",
                "-lm",
            ],
        );
        compare(&run(&dir, "./main", &[]), tol, &format!("C {ty}"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn rust_reference_filter_agrees() {
    if !have_tool("rustc", &["--version"], "reference_filter_rust") {
        return;
    }
    let (_, cases) = cases();
    let dir = workdir("rust");
    generate(Target::Rust, Float::F64, &dir);
    std::fs::write(dir.join("cases.txt"), case_lines(&cases)).unwrap();
    std::fs::write(
        dir.join("main.rs"),
        r#"#[path = "jerk_setpoint.rs"]
mod generated;
use generated::jerk_setpoint::{reference_filter, N};
fn main() {
    for line in std::fs::read_to_string("cases.txt").unwrap().lines() {
        let v: Vec<f64> = line.split_whitespace().map(|s| s.parse().unwrap()).collect();
        let mut w = [0.0; N + 1];
        w.copy_from_slice(&v[..N + 1]);
        reference_filter(&mut w, v[N + 1], v[N + 2]);
        println!("{:e} {:e} {:e} {:e}", w[0], w[1], w[2], w[3]);
    }
}
"#,
    )
    .unwrap();
    run(
        &dir,
        "rustc",
        &["--edition", "2021", "-O", "-o", "main", "main.rs"],
    );
    compare(&run(&dir, "./main", &[]), 1e-12, "Rust");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn python_reference_filter_agrees() {
    if !have_tool("python3", &["--version"], "reference_filter_python") {
        return;
    }
    let (_, cases) = cases();
    let dir = workdir("python");
    generate(Target::Python, Float::F64, &dir);
    std::fs::write(dir.join("cases.txt"), case_lines(&cases)).unwrap();
    std::fs::write(
        dir.join("main.py"),
        "from jerk_setpoint import reference_filter\n\
         for line in open('cases.txt'):\n    \
             v = [float(s) for s in line.split()]\n    \
             w = reference_filter(v[:4], v[4], v[5])\n    \
             print(' '.join(repr(x) for x in w))\n",
    )
    .unwrap();
    compare(&run(&dir, "python3", &["main.py"]), 1e-12, "Python");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn matlab_reference_filter_agrees_in_octave() {
    if !have_tool("octave-cli", &["--version"], "reference_filter_octave") {
        return;
    }
    let (_, cases) = cases();
    let dir = workdir("octave");
    generate(Target::Matlab, Float::F64, &dir);
    std::fs::write(dir.join("cases.txt"), case_lines(&cases)).unwrap();
    std::fs::write(
        dir.join("main.m"),
        "c = load('cases.txt');\n\
         for r = 1:size(c, 1)\n  \
           w = jerk_setpoint_reference_filter(c(r, 1:4)', c(r, 5), c(r, 6));\n  \
           assert(isequal(size(w), [4 1]));\n  \
           fprintf('%.17g %.17g %.17g %.17g\\n', w);\n\
         end\n",
    )
    .unwrap();
    compare(
        &run(&dir, "octave-cli", &["--no-gui", "--quiet", "main.m"]),
        1e-12,
        "MATLAB",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_simulated_step_response_tracks_with_the_laws_guarantee() {
    let path = Path::new(ROOT).join("examples/jerk_setpoint.toml");
    let sim = baclns_codegen::Simulation::load(&path, &baclns_codegen::SimRequest::default())
        .expect("the example loads");
    let run = sim.run(None).expect("the run completes");
    let m = &run.metrics;
    // The filtered reference is followed exactly (z_1 is round-off), V never rises beyond
    // round-off, and the state settles on the setpoint.
    assert!(m.z1.max_abs < 1e-9, "{:?}", m.z1);
    assert!(m.lyapunov.non_increasing, "{:?}", m.lyapunov);
    assert!(
        (m.states[0].final_value - 1.0).abs() < 1e-3,
        "{:?}",
        m.states[0]
    );
    let notes = sim.notes().join("\n");
    assert!(
        notes.contains("reference filter"),
        "the run says where y_r comes from: {notes}"
    );
}
