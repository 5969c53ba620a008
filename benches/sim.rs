//! Closed-loop simulation throughput: `cargo bench --bench sim`.
//!
//! 1. A hand-written pendulum (law and plant as Rust closures): the integrator's own cost.
//! 2. The same pendulum and two jerk systems from `examples/`, derived from their system
//!    files and run through [`LawLoop`] (the compiled evaluator the `simulate` command
//!    uses), with RK4 and Euler at the file's `[simulation]` settings.
//! 3. When a Python with the BaCLNS package is available (`BACLNS_BENCH_PYTHON`, or the
//!    venv `target/bench-venv` that `bench/baclns_sim.sh` makes), the same regulation
//!    closed loops — the same law, dt, t_final and initial state — through BaCLNS's
//!    `simulate_system` (explicit Euler, its only integrator), in one table with the
//!    ratios, and the largest difference between its final state and ours under Euler.
//!
//! Steps per second are the best of several repetitions (at least 5, and at least half a
//! second of runs) for our side, one run for BaCLNS.

#[path = "../bench/sim_support.rs"]
mod sim_support;

use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::sim::{ClosedLoop, Integrator, SimOptions};
use sim_support::{baclns_python, rate, run_baclns, time_runs, Example};

/// θ' = ω, ω' = (u − b ω − m g l sin θ) / (m l²) under the backstepping law with k = [2, 3].
struct Pendulum {
    m: f64,
    l: f64,
    b: f64,
    g: f64,
    k1: f64,
    k2: f64,
}

impl ClosedLoop for Pendulum {
    fn n(&self) -> usize {
        2
    }
    fn control(&self, _t: f64, x: &[f64]) -> f64 {
        let (m, l, b, g, k1, k2) = (self.m, self.l, self.b, self.g, self.k1, self.k2);
        b * x[1] + m * g * l * x[0].sin() - m * l * l * ((1.0 + k1 * k2) * x[0] + (k1 + k2) * x[1])
    }
    fn dynamics(&self, _t: f64, x: &[f64], u: f64, dx: &mut [f64]) {
        let (m, l, b, g) = (self.m, self.l, self.b, self.g);
        dx[0] = x[1];
        dx[1] = (u - b * x[1] - m * g * l * x[0].sin()) / (m * l * l);
    }
    fn reference(&self, _t: f64) -> f64 {
        0.0
    }
    fn errors(&self, _t: f64, x: &[f64], z: &mut [f64]) {
        z[0] = x[0];
        z[1] = x[1] + self.k1 * x[0];
    }
}

const PENDULUM: Pendulum = Pendulum {
    m: 1.0,
    l: 1.0,
    b: 0.1,
    g: 9.81,
    k1: 2.0,
    k2: 3.0,
};

fn hand_written(label: &str, options: &SimOptions) -> f64 {
    let (best, traj) = time_runs(&PENDULUM, options);
    let steps = traj.stats.steps;
    let rate = steps as f64 / best;
    println!(
        "{label:<44} {steps:>9} steps in {:>8.3} ms: {:>7.2} M steps/s",
        best * 1e3,
        rate / 1e6
    );
    rate
}

fn main() {
    let base = SimOptions {
        t_final: 100.0,
        dt: 1e-4,
        integrator: Integrator::Rk4,
        initial_state: vec![0.5, 0.0],
        ..SimOptions::default()
    };
    println!("hand-written pendulum (closures), t_final = 100, dt = 1e-4:");
    hand_written("pendulum rk4, every step stored", &base);
    hand_written(
        "pendulum rk4, every 100th step stored",
        &SimOptions {
            output_every: 100,
            ..base.clone()
        },
    );
    hand_written(
        "pendulum euler, every 100th step stored",
        &SimOptions {
            integrator: Integrator::Euler,
            output_every: 100,
            ..base.clone()
        },
    );
    let hand_rk4 = {
        let file_settings = SimOptions {
            t_final: 10.0,
            dt: 0.001,
            ..base.clone()
        };
        let (best, traj) = time_runs(&PENDULUM, &file_settings);
        traj.stats.steps as f64 / best
    };

    let python = baclns_python();
    println!();
    println!(
        "LawLoop (the simulate command's evaluator) at each file's [simulation] settings{}:",
        if python.is_some() {
            ", against BaCLNS simulate_system"
        } else {
            " (bash bench/baclns_sim.sh adds BaCLNS)"
        }
    );
    println!();
    println!("| system | law | steps (dt, t_final) | tape ops per step (rk4) | ours rk4 (steps/s) | ours euler (steps/s) | BaCLNS euler (steps/s) | rk4 / BaCLNS | euler / BaCLNS | max final-state difference, euler |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut versions = None;
    let mut pendulum_share = 0.0;
    for file in [
        "examples/pendulum.toml",
        "examples/paper_jerk.toml",
        "examples/jerk_tracking.toml",
    ] {
        let ex = Example::load(file);
        let lp = baclns_codegen::internal::law_loop(&ex.sys, &ex.law, Construction::Auto).unwrap();
        let [c, d, _, _] = lp.evaluators();
        let (rk4_s, rk4) = time_runs(&lp, &ex.options(Integrator::Rk4));
        let (euler_s, euler) = time_runs(&lp, &ex.options(Integrator::Euler));
        let steps = rk4.stats.steps;
        let (ours_rk4, ours_euler) = (steps as f64 / rk4_s, euler.stats.steps as f64 / euler_s);
        let s = &ex.sys.simulation;
        let mut row = format!(
            "| {} | {} | {steps} ({}, {}) | {} | {} | {} |",
            ex.sys.name,
            ex.law.method.name(),
            s.dt,
            s.t_final,
            4 * (c.len() + d.len()),
            rate(ours_rk4),
            rate(ours_euler)
        );
        match (&python, ex.time_varying()) {
            (Some(py), false) => match run_baclns(py, &ex) {
                Ok(b) => {
                    let diff = b
                        .final_state
                        .iter()
                        .zip(euler.final_state())
                        .fold(0.0f64, |m, (a, o)| m.max((a - o).abs()));
                    row.push_str(&format!(
                        " {} | {:.0}× | {:.0}× | {diff:.1e} |",
                        rate(b.steps_per_second),
                        ours_rk4 / b.steps_per_second,
                        ours_euler / b.steps_per_second
                    ));
                    versions = Some(b.versions);
                }
                Err(e) => {
                    eprintln!("{file}: BaCLNS failed: {e}");
                    row.push_str(" failed | | | |");
                }
            },
            (Some(_), true) => row.push_str(" n/a (time-varying law) | | | |"),
            (None, _) => row.push_str(" not run | | | |"),
        }
        println!("{row}");
        if file == "examples/pendulum.toml" {
            pendulum_share = ours_rk4 / hand_rk4;
        }
    }
    println!();
    println!(
        "The pendulum through LawLoop runs at {:.0} % of the hand-written closures' {} steps/s (rk4, same settings).",
        100.0 * pendulum_share,
        rate(hand_rk4)
    );
    if let Some(v) = versions {
        println!("BaCLNS side: {v}.");
    }
}
