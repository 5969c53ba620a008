//! Derivation against the BaCLNS package: `bash bench/baclns_derive.sh` (or
//! `cargo bench --bench baclns_derive` with `BACLNS_BENCH_PYTHON` pointing at a Python that
//! has `baclns` and `sympy`; without it only our side is timed).
//!
//! Both tools derive the same recursion (`method = "baclns"`) on the paper's six systems and
//! on two chains for n = 2..8 (`BENCH_MAX_N`): `ẋ_i = x_i² + x_{i+1}`, `ẋ_n = x_1 x_n + u`
//! and `ẋ_i = sin(x_i) + x_{i+1}`, `ẋ_n = cos(x_1) x_n + u`. BaCLNS gets
//! `BACLNS_BENCH_CAP` seconds per case (default 120). Ours is timed from the validated
//! system to the certified law (best of several runs), its operation count is that of the
//! lowered control program the back ends print, and BaCLNS's is `sympy.count_ops` over
//! `sympy.cse` of its law. Prints one markdown table with the ratios.

#[path = "../bench/derive_support.rs"]
mod derive_support;

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use baclns_codegen::codegen::{lower_input, CodegenInput};
use baclns_codegen::design;
use baclns_codegen::expr::print::to_string;
use baclns_codegen::system::System;

/// What BaCLNS did on one case.
struct Theirs {
    seconds: f64,
    timed_out: bool,
    cse_ops: Option<u64>,
}

/// Runs `bench/baclns_derive.py` on `sys` with `python`.
fn baclns(python: &str, sys: &System, cap: u64) -> Result<Theirs, String> {
    let spec = serde_json::json!({
        "states": sys.states.iter().map(|s| s.name.clone()).collect::<Vec<_>>(),
        "input": sys.input.name,
        "dynamics": sys.dynamics.iter().map(|&d| to_string(&sys.pool, d)).collect::<Vec<_>>(),
        "symbols": sys.parameters.iter().map(|p| p.name.clone()).collect::<Vec<_>>(),
        "cap_seconds": cap,
    });
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/baclns_derive.py");
    let mut child = Command::new(python)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("{python}: {e}"))?;
    child
        .stdin
        .take()
        .expect("piped stdin")
        .write_all(spec.to_string().as_bytes())
        .map_err(|e| e.to_string())?;
    let out = child.wait_with_output().map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).map_err(|e| format!("{e}: {:?}", out.stdout))?;
    Ok(Theirs {
        seconds: v["seconds"].as_f64().unwrap_or(f64::NAN),
        timed_out: v["timed_out"].as_bool().unwrap_or(false),
        cse_ops: v["cse_ops"].as_u64(),
    })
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
        let input = CodegenInput::from_law(&mut sys, &law);
        ops = lower_input(&input)
            .expect("a certified law lowers")
            .control
            .op_count()
            .total();
    }
    (best, ops)
}

fn main() {
    let python = std::env::var("BACLNS_BENCH_PYTHON").ok();
    let cap: u64 = std::env::var("BACLNS_BENCH_CAP")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(120);
    let max_n: usize = std::env::var("BENCH_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8);
    let mut cases = derive_support::paper_systems();
    for n in 2..=max_n {
        cases.push((
            format!("x_i^2 chain n={n}"),
            derive_support::square_chain(n),
        ));
    }
    for n in 2..=max_n {
        cases.push((format!("sin chain n={n}"), derive_support::sin_chain(n)));
    }
    println!("| system | BaCLNS derive (s) | ours (ms) | speed-up | BaCLNS cse ops | our ops | ops ratio |");
    println!("|---|---|---|---|---|---|---|");
    for (name, src) in cases {
        let (ms, our_ops) = ours(&src, 5);
        let sys = System::from_str(&src, Path::new("bench.toml")).expect("a valid system");
        let (theirs, speedup, their_ops, ratio) = match &python {
            None => ("not run".to_string(), "-".into(), "-".into(), "-".into()),
            Some(py) => match baclns(py, &sys, cap) {
                Err(e) => (
                    format!("failed: {}", e.lines().last().unwrap_or("")),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                ),
                Ok(t) if t.timed_out => (
                    format!("> {cap} (capped)"),
                    format!("> {:.0}x", cap as f64 * 1e3 / ms),
                    "-".into(),
                    "-".into(),
                ),
                Ok(t) => (
                    format!("{:.3}", t.seconds),
                    format!("{:.0}x", t.seconds * 1e3 / ms),
                    t.cse_ops.map_or("-".into(), |o| o.to_string()),
                    t.cse_ops
                        .map_or("-".into(), |o| format!("{:.2}", our_ops as f64 / o as f64)),
                ),
            },
        };
        println!("| {name} | {theirs} | {ms:.2} | {speedup} | {their_ops} | {our_ops} | {ratio} |");
    }
}
