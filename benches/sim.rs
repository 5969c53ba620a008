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

use std::hint::black_box;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use baclns_codegen::design;
use baclns_codegen::expr::ExprId;
use baclns_codegen::report;
use baclns_codegen::sim::{simulate, ClosedLoop, Integrator, LawLoop, SimOptions, Trajectory};
use baclns_codegen::system::System;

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

/// The best time of a run of `sys` (after a warm-up), and the last trajectory.
fn time_runs(sys: &impl ClosedLoop, options: &SimOptions) -> (f64, Trajectory) {
    let mut traj = simulate(sys, options).expect("the benchmark runs converge");
    let mut best = f64::INFINITY;
    let mut total = 0.0;
    let mut reps = 0;
    while reps < 5 || total < 0.5 {
        let start = Instant::now();
        traj = simulate(black_box(sys), black_box(options)).expect("the benchmark runs converge");
        let s = start.elapsed().as_secs_f64();
        best = best.min(s);
        total += s;
        reps += 1;
    }
    (best, black_box(traj))
}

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

/// An example system with its law, ready to run.
struct Example {
    sys: System,
    law: design::Law,
}

impl Example {
    fn load(file: &'static str) -> Example {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let mut sys = System::from_file(&path).expect("the example is valid");
        let law = design::derive(&mut sys).expect("the example has a law");
        Example { sys, law }
    }

    fn options(&self, integrator: Integrator) -> SimOptions {
        SimOptions {
            integrator,
            ..LawLoop::options(&self.sys)
        }
    }

    /// Whether the closed loop depends on `t` (BaCLNS's simulate_system cannot take that).
    fn time_varying(&self) -> bool {
        let t = self.sys.time;
        let exprs: Vec<ExprId> = std::iter::once(self.law.control)
            .chain(self.sys.dynamics.iter().copied())
            .collect();
        exprs.iter().any(|&e| self.sys.pool.depends_on(e, t))
    }

    /// The problem as `bench/baclns_sim.py` reads it.
    fn spec(&self) -> serde_json::Value {
        let sys = &self.sys;
        let mut constants = serde_json::Map::new();
        for p in sys.parameters.iter().chain(&sys.gains) {
            constants.insert(p.name.clone(), p.value.into());
        }
        let s = &sys.simulation;
        serde_json::json!({
            "states": sys.states.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(),
            "input": sys.input.name,
            "dynamics": sys.dynamics_source,
            "law": report::control_text(sys, &self.law).expect("a printable law"),
            "constants": constants,
            "initial_state": s.initial_state,
            "dt": s.dt,
            "t_final": s.t_final,
        })
    }
}

/// What BaCLNS reported for one problem.
struct Baclns {
    steps_per_second: f64,
    final_state: Vec<f64>,
    versions: String,
}

/// The Python with BaCLNS installed, if there is one.
fn baclns_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("BACLNS_BENCH_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-venv/bin/python");
    venv.exists().then_some(venv)
}

fn run_baclns(python: &Path, ex: &Example) -> Result<Baclns, String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/baclns_sim.py");
    let mut child = Command::new(python)
        .arg(&script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    child
        .stdin
        .take()
        .expect("piped")
        .write_all(ex.spec().to_string().as_bytes())
        .map_err(|e| e.to_string())?;
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| e.to_string())?;
    let versions = v["versions"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(k, v)| format!("{k} {}", v.as_str().unwrap_or("?")))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default();
    Ok(Baclns {
        steps_per_second: v["steps_per_second"]
            .as_f64()
            .ok_or("no steps_per_second")?,
        final_state: v["final_state"]
            .as_array()
            .ok_or("no final_state")?
            .iter()
            .map(|x| x.as_f64().unwrap_or(f64::NAN))
            .collect(),
        versions,
    })
}

fn rate(r: f64) -> String {
    if r >= 1e6 {
        format!("{:.2} M", r / 1e6)
    } else if r >= 1e3 {
        format!("{:.1} k", r / 1e3)
    } else {
        format!("{r:.0}")
    }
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
        let lp = LawLoop::new(&ex.sys, &ex.law);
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
