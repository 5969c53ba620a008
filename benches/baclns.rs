//! baclns-codegen against the BaCLNS package: `bash bench/baclns.sh` (or
//! `cargo bench --bench baclns` with `BACLNS_BENCH_PYTHON` pointing at a Python that
//! has `baclns`, `sympy` and `numpy`, or the venv `target/bench-venv` that script makes;
//! without either only our side is timed).
//!
//! Both tools derive the same recursion (`method = "baclns"`) on the paper's six systems and
//! on two chains for n = 2..8 (`BENCH_MAX_N`): `ẋ_i = x_i² + x_{i+1}`, `ẋ_n = x_1 x_n + u`
//! and `ẋ_i = sin(x_i) + x_{i+1}`, `ẋ_n = cos(x_1) x_n + u`. BaCLNS gets
//! `BACLNS_BENCH_CAP` seconds per case (default 120). Ours is timed from the validated
//! system to the certified law (best of several runs), its operation count is that of the
//! lowered control program the back ends print, and BaCLNS's is `sympy.count_ops` over
//! `sympy.cse` of its law. On the paper's six systems both tools also run the closed loop
//! at the file's `[simulation]` settings with explicit Euler (BaCLNS's only integrator):
//! ours through `LawLoop` (best of several runs), BaCLNS through `simulate_system` on the
//! same law (one run). The whole-process columns time what a user runs: our command line
//! (`baclns-codegen law --format json FILE`, mean of 50 runs) against BaCLNS's Python
//! process (interpreter start-up, imports, parsing and the derivation, without the
//! operation counts). `BACLNS_BENCH_SIM=0` leaves the simulations out. Prints one markdown
//! table with the ratios, after a line naming the date, the machine and the BaCLNS side's
//! versions.

#[path = "../bench/chains.rs"]
mod chains;
#[path = "../bench/paper.rs"]
mod paper;
#[path = "../bench/sim_support.rs"]
mod sim_support;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use baclns_codegen::internal::design;
use baclns_codegen::internal::expr::print::to_string;
use baclns_codegen::internal::program::{lower_law, Construction};
use baclns_codegen::internal::sim::Integrator;
use baclns_codegen::internal::system::System;
use sim_support::{baclns_python, rate, run_baclns, time_runs, Example};

/// What BaCLNS did on one case.
struct Theirs {
    seconds: f64,
    /// The whole process as a user runs it: interpreter start-up, imports, parsing and
    /// the derivation (the time of the CSE and operation counts taken out).
    process_seconds: f64,
    timed_out: bool,
    cse_ops: Option<u64>,
    versions: Option<String>,
}

/// Runs `bench/baclns_derive.py` on `sys` with `python`.
fn baclns(python: &Path, sys: &System, cap: u64) -> Result<Theirs, String> {
    let spec = serde_json::json!({
        "states": sys.states.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "input": sys.input.name,
        "dynamics": sys.dynamics.iter().map(|&d| to_string(&sys.pool, d)).collect::<Vec<_>>(),
        "symbols": sys.parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
        "cap_seconds": cap,
    });
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/baclns_derive.py");
    let start = Instant::now();
    let mut child = Command::new(python)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("{}: {e}", python.display()))?;
    child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(spec.to_string().as_bytes())
        .map_err(|e| e.to_string())?;
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    let wall = start.elapsed().as_secs_f64();
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| format!("{e}: {:?}", out.stdout))?;
    let versions = v["versions"].as_object().map(|o| {
        o.iter()
            .map(|(k, v)| format!("{k} {}", v.as_str().unwrap_or("?")))
            .collect::<Vec<_>>()
            .join(", ")
    });
    Ok(Theirs {
        seconds: v["seconds"].as_f64().unwrap_or(f64::NAN),
        process_seconds: wall - v["count_seconds"].as_f64().unwrap_or(0.0),
        timed_out: v["timed_out"].as_bool().unwrap_or(false),
        cse_ops: v["cse_ops"].as_u64(),
        versions,
    })
}

/// Runs of the command line per case for the whole-process column.
const CLI_RUNS: usize = 50;

/// Our whole process as a user runs it: `baclns-codegen law --format json FILE`, the
/// mean wall time of [`CLI_RUNS`] runs in ms (the bench profile's binary: release code).
fn ours_cli(src: &str, dir: &Path, name: &str) -> f64 {
    let file = dir.join(format!("{}.toml", name.replace([' ', '^', '='], "_")));
    std::fs::write(&file, src).expect("the bench writes its system files");
    let run = || {
        let out = Command::new(env!("CARGO_BIN_EXE_baclns-codegen"))
            .args(["law", "--format", "json"])
            .arg(&file)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .expect("the command line runs");
        assert!(out.success(), "{name}: law failed");
    };
    run();
    let start = Instant::now();
    for _ in 0..CLI_RUNS {
        run();
    }
    start.elapsed().as_secs_f64() * 1e3 / CLI_RUNS as f64
}

/// Our derivation time (best of `reps`, ms) and the op count of the generated control law.
fn ours(src: &str, reps: usize) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut ops = 0;
    for _ in 0..reps {
        let mut sys = System::from_str(src, Path::new("bench.toml")).expect("a valid system");
        let start = Instant::now();
        let law = design::derive(&mut sys).expect("the benchmark systems derive");
        best = best.min(start.elapsed().as_secs_f64() * 1e3);
        let input = baclns_codegen::internal::spec(&sys, &law);
        ops = lower_law(&input, Construction::Auto)
            .expect("a certified law lowers")
            .control
            .op_count()
            .total();
    }
    (best, ops)
}

/// The closed-loop columns for a paper system: BaCLNS's steps/s, ours, the ratio, and the
/// largest difference of the final states (both explicit Euler at the same settings).
fn simulation(python: Option<&Path>, name: &str, versions: &mut Option<String>) -> [String; 4] {
    let ex = Example::load(&format!("examples/{name}.toml"));
    let lp = baclns_codegen::internal::law_loop(&ex.sys, &ex.law, Construction::Auto).unwrap();
    let (best, traj) = time_runs(&lp, &ex.options(Integrator::Euler));
    let ours = traj.stats.steps as f64 / best;
    let dash = || "-".to_string();
    match python {
        None => ["not run".into(), rate(ours), dash(), dash()],
        Some(_) if ex.time_varying() => ["n/a (time-varying)".into(), rate(ours), dash(), dash()],
        Some(py) => match run_baclns(py, &ex) {
            Err(e) => {
                eprintln!("{name}: BaCLNS simulate_system failed: {e}");
                ["failed".into(), rate(ours), dash(), dash()]
            }
            Ok(b) => {
                let diff = b
                    .final_state
                    .iter()
                    .zip(traj.final_state())
                    .fold(0.0f64, |m, (a, o)| m.max((a - o).abs()));
                *versions = Some(b.versions);
                [
                    rate(b.steps_per_second),
                    rate(ours),
                    format!("{:.0}x", ours / b.steps_per_second),
                    format!("{diff:.1e}"),
                ]
            }
        },
    }
}

/// "Linux, Intel(R) Xeon(R) … (2 cores)" from /proc/cpuinfo where there is one.
fn machine() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .map(|m| m.trim_start_matches([' ', '\t', ':']).to_string())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{}, {model}, {cores} cores", std::env::consts::OS)
}

/// Today's date (UTC) from `date`, which every machine this runs on has.
fn today() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d"])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn main() {
    let python = baclns_python();
    let cap: u64 = std::env::var("BACLNS_BENCH_CAP")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120);
    let max_n: usize = std::env::var("BENCH_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8);
    let mut cases = paper::paper_systems();
    let paper = cases.len();
    for n in 2..=max_n {
        cases.push((
            format!("x_i^2 chain n={n}"),
            chains::with_method(&chains::square_chain(n), "baclns"),
        ));
    }
    for n in 2..=max_n {
        cases.push((
            format!("sin chain n={n}"),
            chains::with_method(&chains::sin_chain(n), "baclns"),
        ));
    }
    // `BACLNS_BENCH_SIM=0`: derivations only (the simulations are most of the run's time).
    let simulate = std::env::var("BACLNS_BENCH_SIM").map_or(true, |v| v != "0");
    let dir = std::env::temp_dir().join(format!("baclns-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("a temporary folder");
    let mut rows = Vec::new();
    let mut versions = None;
    for (k, (name, src)) in cases.into_iter().enumerate() {
        let (ms, our_ops) = ours(&src, 5);
        let cli_ms = ours_cli(&src, &dir, &name);
        let sys = System::from_str(&src, Path::new("bench.toml")).expect("a valid system");
        let dash = || "-".to_string();
        let (theirs, speedup, their_ops, ratio, process, process_speedup) = match &python {
            None => (
                "not run".to_string(),
                dash(),
                dash(),
                dash(),
                dash(),
                dash(),
            ),
            Some(py) => match baclns(py, &sys, cap) {
                Err(e) => (
                    format!("failed: {}", e.lines().last().unwrap_or("")),
                    dash(),
                    dash(),
                    dash(),
                    dash(),
                    dash(),
                ),
                Ok(t) if t.timed_out => (
                    format!("> {cap} (capped)"),
                    format!("> {:.0}x", cap as f64 * 1e3 / ms),
                    dash(),
                    dash(),
                    format!("> {cap}"),
                    format!("> {:.0}x", cap as f64 * 1e3 / cli_ms),
                ),
                Ok(t) => {
                    if versions.is_none() {
                        versions = t.versions.clone();
                    }
                    (
                        format!("{:.3}", t.seconds),
                        format!("{:.0}x", t.seconds * 1e3 / ms),
                        t.cse_ops.map_or(dash(), |o| o.to_string()),
                        t.cse_ops
                            .map_or(dash(), |o| format!("{:.2}", our_ops as f64 / o as f64)),
                        format!("{:.3}", t.process_seconds),
                        format!("{:.0}x", t.process_seconds * 1e3 / cli_ms),
                    )
                }
            },
        };
        let sim = if k < paper && simulate {
            simulation(python.as_deref(), &name, &mut versions)
        } else {
            ["-".into(), "-".into(), "-".into(), "-".into()]
        };
        rows.push(format!(
            "| {name} | {theirs} | {ms:.2} | {speedup} | {process} | {cli_ms:.2} | {process_speedup} | {their_ops} | {our_ops} | {ratio} | {} | {} | {} | {} |",
            sim[0], sim[1], sim[2], sim[3]
        ));
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "{}, {}; BaCLNS side: {}.",
        today(),
        machine(),
        versions.as_deref().unwrap_or("not run")
    );
    println!();
    println!("| system | BaCLNS derive (s) | ours (ms) | speed-up | BaCLNS whole process (s) | ours whole process (ms) | whole-process speed-up | BaCLNS cse ops | our ops | ops ratio | BaCLNS sim, euler (steps/s) | ours, euler (steps/s) | sim speed-up | max final-state difference |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for row in rows {
        println!("{row}");
    }
}
