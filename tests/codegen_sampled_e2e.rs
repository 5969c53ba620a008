//! The sampled-data analysis against the generated C running as firmware runs it: the
//! control evaluated once per tick and held, the plant integrated between ticks by RK4 of
//! the generated dynamics. Above the analysed `Ts*` the loop must diverge, at `Ts*/2` it
//! must converge, and the in-crate sampled simulation must follow the C loop tick for tick.

mod codegen_support;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use baclns_codegen::internal::design::sampled::{self, Analysis, MaxPeriod, Sampled};
use baclns_codegen::internal::sim::{simulate, SimOptions};
use baclns_codegen::internal::Derived;
use baclns_codegen::{Config, Construction, Integrator, Target};
use codegen_support::have_tool;

/// RK4 steps per tick, in the C loop and the simulation alike.
const SUBSTEPS: usize = 4;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The C harness: `loop TS H TICKS x0...` prints, per tick, the state at the tick and the
/// control held over it; it stops early (printing `diverged`) when `|x| > 1e6`.
fn harness(name: &str, n: usize) -> String {
    let upper = name.to_uppercase();
    let mut s = String::new();
    writeln!(
        s,
        "#include \"{name}.h\"\n#include <math.h>\n#include <stdio.h>\n#include <stdlib.h>\n"
    )
    .unwrap();
    writeln!(
        s,
        r#"static void f(const double x[{upper}_N], double u, double dx[{upper}_N]) {{
    {name}_dynamics(x, u, &{upper}_PARAMS_DEFAULT, dx);
}}

int main(int argc, char **argv) {{
    double h = strtod(argv[1], NULL);
    long ticks = strtol(argv[2], NULL, 10);
    double x[{upper}_N], k1[{upper}_N], k2[{upper}_N], k3[{upper}_N], k4[{upper}_N], tmp[{upper}_N];
    for (int i = 0; i < {n}; i++) x[i] = strtod(argv[3 + i], NULL);
    for (long j = 0; j < ticks; j++) {{
        /* One tick: the law once, held over {SUBSTEPS} RK4 steps (the simulation's order of
           operations, so the two agree to rounding). */
        double u = {name}_control(x, &{upper}_PARAMS_DEFAULT);
        printf("%.17g", u);
        for (int i = 0; i < {n}; i++) printf(" %.17g", x[i]);
        printf("\n");
        for (int s = 0; s < {SUBSTEPS}; s++) {{
            f(x, u, k1);
            for (int i = 0; i < {n}; i++) tmp[i] = x[i] + 0.5 * h * k1[i];
            f(tmp, u, k2);
            for (int i = 0; i < {n}; i++) tmp[i] = x[i] + 0.5 * h * k2[i];
            f(tmp, u, k3);
            for (int i = 0; i < {n}; i++) tmp[i] = x[i] + h * k3[i];
            f(tmp, u, k4);
            double h6 = h / 6.0;
            for (int i = 0; i < {n}; i++) x[i] += h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }}
        for (int i = 0; i < {n}; i++) {{
            if (!(fabs(x[i]) <= 1e6)) {{
                printf("diverged\n");
                return 0;
            }}
        }}
    }}
    return 0;
}}"#
    )
    .unwrap();
    s
}

/// One run of the compiled loop: the `(u, x)` of every tick, and whether it diverged.
struct Run {
    ticks: Vec<(f64, Vec<f64>)>,
    diverged: bool,
}

impl Run {
    /// The largest distance of the state from `eq` at the last tick.
    fn last_distance(&self, eq: &[f64]) -> f64 {
        distance(&self.ticks.last().expect("at least one tick").1, eq)
    }
}

fn distance(x: &[f64], eq: &[f64]) -> f64 {
    x.iter()
        .zip(eq)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

fn run_loop(exe: &Path, h: f64, ticks: usize, x0: &[f64]) -> Run {
    let mut args = vec![format!("{h:e}"), ticks.to_string()];
    args.extend(x0.iter().map(|v| format!("{v:e}")));
    let out = Command::new(exe)
        .args(&args)
        .output()
        .expect("the loop runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut run = Run {
        ticks: Vec::new(),
        diverged: false,
    };
    for line in text.lines() {
        if line == "diverged" {
            run.diverged = true;
            break;
        }
        let v: Vec<f64> = line.split(' ').map(|s| s.parse().unwrap()).collect();
        run.ticks.push((v[0], v[1..].to_vec()));
    }
    run
}

/// Compiles the generated C of `example` with the loop harness.
fn build(example: &str, dir: &Path) -> PathBuf {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let path = Path::new(ROOT).join("examples").join(example);
    Config::new()
        .target(Target::C)
        .out_dir(dir)
        .compile(&[&path])
        .expect("the example generates");
    let d = Derived::load(&path, None).unwrap();
    let name = d.sys.name.clone();
    std::fs::write(dir.join("loop.c"), harness(&name, d.sys.n())).unwrap();
    let exe = dir.join("loop");
    let out = Command::new("gcc")
        .args(["-std=c99", "-O2", "-Wall", "-Werror", "-o"])
        .arg(&exe)
        .arg(dir.join("loop.c"))
        .arg(dir.join(format!("{name}.c")))
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// Ticks for the linearized loop to grow (`rho > 1`) or shrink (`rho < 1`) by `factor`.
fn ticks_for(rho: f64, factor: f64) -> usize {
    ((factor.ln() / rho.ln()).abs().ceil() as usize).clamp(100, 2_000_000)
}

fn check_example(example: &str) {
    let test = format!("sampled_firmware_loop_{example}");
    if !have_tool("gcc", &["--version"], &test) {
        return;
    }
    let path = Path::new(ROOT).join("examples").join(example);
    let d = Derived::load(&path, None).unwrap();
    let Analysis::Done(Sampled {
        equilibrium,
        linear,
        max_period: MaxPeriod::Found(ts_star),
        ..
    }) = sampled::analyse(&d.sys, &d.law, None)
    else {
        panic!("{example}: no Ts* found");
    };
    let dir = std::env::temp_dir().join(format!("baclns-sampled-{}-{example}", std::process::id()));
    let exe = build(example, &dir);
    // A small perturbation of the equilibrium: where the linearization decides.
    let delta = 1e-3;
    let x0: Vec<f64> = equilibrium.iter().map(|e| e + delta).collect();

    // Above Ts*: the perturbation grows (or the run blows up).
    let ts_up = 1.5 * ts_star;
    let rho_up = linear.spectral_radius(ts_up);
    assert!(rho_up > 1.0, "{example}: rho({ts_up}) = {rho_up}");
    let run = run_loop(&exe, ts_up / SUBSTEPS as f64, ticks_for(rho_up, 1e4), &x0);
    assert!(
        run.diverged || run.last_distance(&equilibrium) > 100.0 * delta,
        "{example}: at Ts = 1.5 Ts* = {ts_up} (rho {rho_up}) the C loop did not diverge: distance {} after {} ticks",
        run.last_distance(&equilibrium),
        run.ticks.len()
    );

    // At Ts*/2: it converges.
    let ts = 0.5 * ts_star;
    let rho = linear.spectral_radius(ts);
    assert!(rho < 1.0, "{example}: rho({ts}) = {rho}");
    let ticks = ticks_for(rho, 1e-4);
    let h = ts / SUBSTEPS as f64;
    let run = run_loop(&exe, h, ticks, &x0);
    assert!(
        !run.diverged && run.last_distance(&equilibrium) < 1e-2 * delta,
        "{example}: at Ts = Ts*/2 = {ts} (rho {rho}) the C loop did not converge: distance {} after {ticks} ticks",
        run.last_distance(&equilibrium)
    );

    // The sampled simulation runs the same tick sequence.
    let compared = ticks.min(2000);
    let plant =
        baclns_codegen::internal::law_loop(&d.sys, &d.law, Construction::default()).unwrap();
    let options = SimOptions {
        t_final: compared as f64 * SUBSTEPS as f64 * h,
        dt: h,
        integrator: Integrator::Rk4,
        initial_state: x0.clone(),
        sample_period: Some(SUBSTEPS as f64 * h),
        ..SimOptions::default()
    };
    let traj = simulate(&plant, &options).expect("the sampled simulation runs");
    let n = d.sys.n();
    let mut worst: f64 = 0.0;
    for (j, (u, x)) in run.ticks.iter().take(compared).enumerate() {
        let k = j * SUBSTEPS;
        let scale = 1.0 + u.abs();
        worst = worst.max((traj.u[k] - u).abs() / scale);
        for (s, c) in traj.x[k * n..(k + 1) * n].iter().zip(x) {
            worst = worst.max((s - c).abs() / (1.0 + c.abs()));
        }
    }
    assert!(
        worst <= 1e-9,
        "{example}: the sampled simulation and the C loop differ by {worst:e} (relative) over {compared} ticks"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn flexible_joint_diverges_above_ts_star_and_converges_below() {
    check_example("flexible_joint.toml");
}

#[test]
fn pendulum_diverges_above_ts_star_and_converges_below() {
    check_example("pendulum.toml");
}

#[test]
fn van_der_pol_diverges_above_ts_star_and_converges_below() {
    check_example("paper_vanderpol.toml");
}

#[test]
fn jerk_chain_diverges_above_ts_star_and_converges_below() {
    check_example("paper_jerk.toml");
}
