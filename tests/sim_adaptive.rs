//! Simulations of adaptive laws: plant and estimator together.
//!
//! - every adaptive example converges (`z → 0`) with `V = ½Σz² + ½Σ(θ − θ̂)²/γ`
//!   non-increasing, and so do runs whose true unknowns are drawn within ±50 % of nominal
//!   (fixed seed);
//! - the exports carry the estimates after `reference`, the metrics their errors, and the
//!   plots `NAME_estimates.svg`;
//! - `--method backstepping` on the same file runs the nominal law, which diverges on the
//!   mismatched plant of the KKK example where the adaptive law converges;
//! - a firmware-style C loop of the generated `control` + `adapt` (the estimates
//!   integrated at the control tick, the input held between ticks) converges on that example.

mod codegen_support;
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use baclns_codegen::internal::codegen::{generate, Options, Target};
use baclns_codegen::internal::design;
use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::sim::{simulate, Metrics};
use baclns_codegen::internal::system::System;
use baclns_codegen::internal::Derived;
use baclns_codegen::{Method, SimRequest, Simulation};
use codegen_support::harness::no_compile;
use codegen_support::have_tool;
use common::SplitMix64;

fn example(stem: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/adaptive")
        .join(format!("{stem}.toml"))
}

const EXAMPLES: [&str; 3] = ["kkk_scalar", "parametric_chain3", "pendulum_adaptive"];

/// Whether the run converged: the plant's error coordinates end below `tol`, from a start
/// above it, and `V` never rose (beyond the tolerance of the metrics).
fn assert_converged(what: &str, m: &Metrics, z_final: &[f64], tol: f64) {
    assert!(
        m.lyapunov.non_increasing,
        "{what}: V rose (first at t = {:?}, by {})",
        m.lyapunov.first_increase, m.lyapunov.max_increase
    );
    assert!(
        m.lyapunov.final_value < m.lyapunov.initial,
        "{what}: V did not decrease"
    );
    for (i, z) in z_final.iter().enumerate() {
        assert!(z.abs() < tol, "{what}: z{} = {z} at t_final", i + 1);
    }
}

#[test]
fn every_example_converges_with_v_non_increasing() {
    for stem in EXAMPLES {
        let sim = Simulation::load(example(stem), &SimRequest::default()).expect("loads");
        let run = sim.run(None).unwrap_or_else(|e| panic!("{stem}: {e}"));
        let m = &run.metrics;
        assert_eq!(m.estimates.len(), if stem == "kkk_scalar" { 1 } else { 2 });
        // The estimates start at initial_estimate (or the nominal values).
        let csv = &run.files[0].contents;
        let last: Vec<f64> = csv
            .lines()
            .last()
            .expect("rows")
            .split(',')
            .map(|v| v.parse().expect("a number"))
            .collect();
        let header: Vec<&str> = csv.lines().next().expect("a header").split(',').collect();
        let z: Vec<f64> = header
            .iter()
            .zip(&last)
            .filter(|(h, _)| h.starts_with('z'))
            .map(|(_, v)| *v)
            .collect();
        assert_converged(stem, m, &z, 5e-3);
    }
}

#[test]
fn runs_with_true_unknowns_within_half_of_nominal_converge() {
    let mut rng = SplitMix64(0x5eed_ada9);
    for stem in EXAMPLES {
        for draw in 0..4 {
            let mut sys = System::from_file(example(stem)).expect("valid");
            let law = design::derive(&mut sys).expect("derived");
            // Every unknown's true value within ±50 % of its nominal value.
            let truths: Vec<(String, f64)> = sys
                .unknowns
                .iter()
                .map(|u| {
                    let p = sys.unknown_parameter(u);
                    (p.name.clone(), p.value * rng.uniform(0.5, 1.5))
                })
                .collect();
            sys.simulation
                .plant_parameters
                .retain(|(n, _)| !truths.iter().any(|t| t.0 == *n));
            sys.simulation
                .plant_parameters
                .extend(truths.iter().cloned());
            let plant = baclns_codegen::internal::law_loop(&sys, &law, Construction::Auto)
                .expect("lowered");
            let mut options = baclns_codegen::internal::run_options(&sys);
            options
                .initial_state
                .extend_from_slice(&sys.simulation.initial_estimate);
            let traj = simulate(&plant, &options)
                .unwrap_or_else(|e| panic!("{stem} with {truths:?}: {e}"));
            let m = Metrics::compute(&traj);
            let k = traj.len() - 1;
            let z = &traj.errors(k)[..traj.plant_n()];
            assert_converged(&format!("{stem} draw {draw}, true {truths:?}"), &m, z, 5e-3);
        }
    }
}

#[test]
fn exports_carry_the_estimates_and_plots_them() {
    let sim =
        Simulation::load(example("pendulum_adaptive"), &SimRequest::default()).expect("loads");
    let run = sim.run(None).expect("runs");
    let header = run.files[0].contents.lines().next().expect("a header");
    assert_eq!(header, "t,theta,omega,u,reference,a_hat,b_hat,z1,z2,V");
    let names: Vec<String> = run
        .files
        .iter()
        .map(|f| f.path.display().to_string())
        .collect();
    assert!(
        names.contains(&"pendulum_adaptive_estimates.svg".to_string()),
        "{names:?}"
    );
    assert!(
        names.contains(&"pendulum_adaptive_phase.svg".to_string()),
        "{names:?}"
    );
    let svg = &run
        .files
        .iter()
        .find(|f| f.path.display().to_string().ends_with("_estimates.svg"))
        .expect("the estimates plot")
        .contents;
    assert!(
        svg.contains("a_hat") && svg.contains("true value 12"),
        "{svg}"
    );
    assert!(
        run.table.contains("estimate a_hat: 8 at t = 0"),
        "{}",
        run.table
    );
    let json_request = SimRequest {
        format: baclns_codegen::ExportFormat::Json,
        ..SimRequest::default()
    };
    let sim = Simulation::load(example("pendulum_adaptive"), &json_request).expect("loads");
    let run = sim.run(None).expect("runs");
    let json: serde_json::Value = serde_json::from_str(&run.files[0].contents).expect("JSON");
    let est = &json["metrics"]["estimates"]["a_hat"];
    assert_eq!(est["true_value"], 12.0);
    assert_eq!(est["initial"], 8.0);
}

#[test]
fn the_nominal_law_diverges_where_the_adaptive_law_converges() {
    let path = example("kkk_scalar");
    let nominal = SimRequest {
        method: Some(Method::Backstepping),
        ..SimRequest::default()
    };
    let sim = Simulation::load(&path, &nominal).expect("loads");
    let err = sim
        .run(None)
        .expect_err("the nominal law diverges on the mismatched plant");
    assert!(err.to_string().contains("diverged"), "{err}");
    let sim = Simulation::load(&path, &SimRequest::default()).expect("loads");
    let run = sim.run(None).expect("the adaptive law converges");
    assert!(run.metrics.lyapunov.non_increasing);
    assert!(run.metrics.z1.final_value.abs() < 1e-6, "{}", run.table);
}

/// A firmware-style loop: every `dt` the controller reads the state, integrates its
/// estimates by one Euler step of the generated `adapt`, evaluates the generated `control`
/// and holds the input until the next tick; the plant (the generated `dynamics` with the
/// true parameters) is integrated by RK4 in between.
#[test]
fn a_c_firmware_loop_of_control_and_adapt_converges() {
    let test = "a_c_firmware_loop_of_control_and_adapt_converges";
    if no_compile(test) || !have_tool("gcc", &["--version"], test) {
        return;
    }
    let path = example("kkk_scalar");
    let d = Derived::load(&path, None).expect("derives");
    let law = d.lower(Construction::Auto).expect("lowers");
    let dir = std::env::temp_dir().join(format!("baclns-adaptive-firmware-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a work folder");
    for f in generate(&law, &d.header(), Target::C, &Options::default()).expect("generated") {
        std::fs::write(dir.join(&f.path), f.contents).expect("written");
    }
    let truth = d.sys.plant_param_values()[0];
    let main = format!(
        r#"#include <math.h>
#include <stdio.h>
#include "kkk_scalar.h"

static void step(double x[2], double u, const kkk_scalar_params_t *plant, double h) {{
    double k1[2], k2[2], k3[2], k4[2], y[2];
    int i;
    kkk_scalar_dynamics(x, u, plant, k1);
    for (i = 0; i < 2; i++) y[i] = x[i] + 0.5 * h * k1[i];
    kkk_scalar_dynamics(y, u, plant, k2);
    for (i = 0; i < 2; i++) y[i] = x[i] + 0.5 * h * k2[i];
    kkk_scalar_dynamics(y, u, plant, k3);
    for (i = 0; i < 2; i++) y[i] = x[i] + h * k3[i];
    kkk_scalar_dynamics(y, u, plant, k4);
    for (i = 0; i < 2; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}}

int main(void) {{
    const double dt = 1e-3;
    kkk_scalar_params_t plant = KKK_SCALAR_PARAMS_DEFAULT;
    double x[2] = {{2.0, 0.0}};
    double theta_hat[KKK_SCALAR_P] = {{KKK_SCALAR_PARAMS_DEFAULT.theta}};
    double peak = 0.0;
    long k;
    plant.theta = {truth:?};
    for (k = 0; k < 20000; k++) {{
        double d[KKK_SCALAR_P];
        const double u = kkk_scalar_control(x, theta_hat, &KKK_SCALAR_PARAMS_DEFAULT);
        kkk_scalar_adapt(x, theta_hat, &KKK_SCALAR_PARAMS_DEFAULT, d);
        theta_hat[0] += dt * d[0];
        step(x, u, &plant, dt);
        if (fabs(x[0]) > peak) peak = fabs(x[0]);
    }}
    printf("%.17g %.17g %.17g %.17g\n", x[0], x[1], theta_hat[0], peak);
    return 0;
}}
"#
    );
    std::fs::write(dir.join("main.c"), main).expect("written");
    let out = Command::new("gcc")
        .current_dir(&dir)
        .args([
            "-std=c99",
            "-O2",
            "-Wall",
            "-Werror",
            "-o",
            "firmware",
            "main.c",
            "kkk_scalar.c",
            "-lm",
        ])
        .output()
        .expect("gcc runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new(dir.join("firmware")).output().expect("runs");
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|w| w.parse().expect("a number"))
        .collect();
    assert!(
        v[0].abs() < 1e-4 && v[1].abs() < 1e-4,
        "not converged: {text}"
    );
    assert!(v[2].is_finite() && v[3] < 10.0, "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
