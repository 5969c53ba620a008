//! Closed-loop RK4 throughput on a hand-written pendulum.
//!
//! `cargo bench --bench sim` prints steps per second. The law and the plant are written
//! by hand here; they will be switched to the generated evaluator.

use std::hint::black_box;
use std::time::Instant;

use baclns_codegen::sim::{simulate, ClosedLoop, Integrator, SimOptions};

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

fn run(label: &str, options: &SimOptions) {
    let p = Pendulum {
        m: 1.0,
        l: 1.0,
        b: 0.1,
        g: 9.81,
        k1: 2.0,
        k2: 3.0,
    };
    // Warm up once, then take the best of five.
    let _ = simulate(&p, options).expect("the pendulum run converges");
    let mut best = f64::INFINITY;
    let mut steps = 0;
    for _ in 0..5 {
        let start = Instant::now();
        let traj = simulate(black_box(&p), black_box(options)).expect("the pendulum run converges");
        best = best.min(start.elapsed().as_secs_f64());
        steps = traj.stats.steps;
        black_box(traj);
    }
    println!(
        "{label:<44} {steps:>9} steps in {:>8.3} ms: {:>7.2} M steps/s",
        best * 1e3,
        steps as f64 / best / 1e6
    );
}

fn main() {
    let base = SimOptions {
        t_final: 100.0,
        dt: 1e-4,
        integrator: Integrator::Rk4,
        initial_state: vec![0.5, 0.0],
        ..SimOptions::default()
    };
    run("pendulum rk4, every step stored", &base);
    run(
        "pendulum rk4, every 100th step stored",
        &SimOptions {
            output_every: 100,
            ..base.clone()
        },
    );
    run(
        "pendulum euler, every 100th step stored",
        &SimOptions {
            integrator: Integrator::Euler,
            output_every: 100,
            ..base.clone()
        },
    );
}
