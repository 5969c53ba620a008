//! The closed-loop side of the BaCLNS benchmarks (`benches/sim.rs`, `benches/baclns.rs`):
//! timing our runs, and running the same closed loop through BaCLNS's `simulate_system`
//! (`bench/baclns_sim.py`).

use std::hint::black_box;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use baclns_codegen::internal::design;
use baclns_codegen::internal::expr::ExprId;
use baclns_codegen::internal::report;
use baclns_codegen::internal::sim::{simulate, ClosedLoop, Integrator, SimOptions, Trajectory};
use baclns_codegen::internal::system::System;

/// The best time of a run of `sys` (after a warm-up), and the last trajectory.
pub fn time_runs(sys: &impl ClosedLoop, options: &SimOptions) -> (f64, Trajectory) {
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

/// An example system with its law, ready to run.
pub struct Example {
    /// The validated system.
    pub sys: System,
    /// Its law.
    pub law: design::Law,
}

impl Example {
    /// Loads and derives `file` (relative to the crate root).
    pub fn load(file: &str) -> Example {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let mut sys = System::from_file(&path).expect("the example is valid");
        let law = design::derive(&mut sys).expect("the example has a law");
        Example { sys, law }
    }

    /// The file's `[simulation]` settings with `integrator`.
    pub fn options(&self, integrator: Integrator) -> SimOptions {
        SimOptions {
            integrator,
            ..baclns_codegen::internal::run_options(&self.sys)
        }
    }

    /// Whether the closed loop depends on `t` (BaCLNS's simulate_system cannot take that).
    pub fn time_varying(&self) -> bool {
        let t = self.sys.time;
        let exprs: Vec<ExprId> = std::iter::once(self.law.control)
            .chain(self.sys.dynamics.iter().copied())
            .collect();
        exprs.iter().any(|&e| self.sys.pool.depends_on(e, t))
    }

    /// The problem as `bench/baclns_sim.py` reads it.
    pub fn spec(&self) -> serde_json::Value {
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
pub struct Baclns {
    /// Explicit-Euler steps per second of its run.
    pub steps_per_second: f64,
    /// x(t_final).
    pub final_state: Vec<f64>,
    /// "baclns 0.1.1, sympy …, numpy …".
    pub versions: String,
}

/// The Python with BaCLNS installed, if there is one.
pub fn baclns_python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("BACLNS_BENCH_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/bench-venv/bin/python");
    venv.exists().then_some(venv)
}

/// Runs `ex` through BaCLNS's `simulate_system` with `python`.
pub fn run_baclns(python: &Path, ex: &Example) -> Result<Baclns, String> {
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

/// A rate with a k/M suffix.
pub fn rate(r: f64) -> String {
    if r >= 1e6 {
        format!("{:.2} M", r / 1e6)
    } else if r >= 1e3 {
        format!("{:.1} k", r / 1e3)
    } else {
        format!("{r:.0}")
    }
}
