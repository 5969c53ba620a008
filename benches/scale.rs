//! Scale up to the spec's maximum of 32 states: `cargo bench --bench scale`.
//!
//! For the two benchmark chains (`ẋ_i = x_i² + x_{i+1}`, `ẋ_n = x_1 x_n + u` and
//! `ẋ_i = sin(x_i) + x_{i+1}`, `ẋ_n = cos(x_1) x_n + u`) under both design methods, and
//! n = 2, 4, 8, 12, 16, 24, 32 (`BENCH_MAX_N` caps it), prints one markdown table: the time
//! to load and derive (certificate included), to lower, and to generate the C code, the
//! DAG size of the law, the emitted operation count, the generated source size and the
//! peak resident memory. Each case runs in a fresh child process (this same binary,
//! re-executed) so that its peak RSS (`VmHWM` of `/proc/self/status`) is its own.
//!
//! The last column is the growth of the total time against the previous row of the same
//! chain, as the exponent `p` of `t ∝ n^p`: polynomial growth keeps `p` bounded as n
//! grows, exponential growth would make it climb with n.

#[path = "../bench/chains.rs"]
mod chains;

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use baclns_codegen::internal::codegen::{generate, Options, Target};
use baclns_codegen::internal::design;
use baclns_codegen::internal::program::{lower_law, Construction};
use baclns_codegen::internal::system::System;

/// The environment variable that makes the binary run one case and print its numbers.
const CHILD: &str = "BACLNS_SCALE_CASE";

const SIZES: [usize; 7] = [2, 4, 8, 12, 16, 24, 32];

/// One case's numbers, as the child prints them (whitespace-separated).
struct Measured {
    derive_ms: f64,
    lower_ms: f64,
    generate_ms: f64,
    dag_nodes: usize,
    ops: usize,
    source_bytes: usize,
    lowering: String,
    peak_rss_kb: u64,
}

/// The system file of `chain` ("square" or "sin") with `n` states under `method`.
fn source(chain: &str, n: usize, method: &str) -> String {
    let src = match chain {
        "square" => chains::square_chain(n),
        "sin" => chains::sin_chain(n),
        other => panic!("unknown chain {other}"),
    };
    chains::with_method(&src, method)
}

/// This process's peak resident set (kB).
fn peak_rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// Runs one case in this process and prints its numbers on one line.
fn child(spec: &str) {
    let mut parts = spec.split_whitespace();
    let (chain, n, method) = (
        parts.next().expect("chain"),
        parts.next().and_then(|n| n.parse().ok()).expect("n"),
        parts.next().expect("method"),
    );
    let src = source(chain, n, method);
    let start = Instant::now();
    let mut sys = System::from_str(&src, Path::new("scale.toml")).expect("a valid chain");
    let law = design::derive(&mut sys).expect("the chains derive");
    let derive_ms = start.elapsed().as_secs_f64() * 1e3;
    let dag_nodes = sys.pool.dag_size(&[law.control]);
    let input = baclns_codegen::internal::spec(&sys, &law);
    let start = Instant::now();
    let programs = lower_law(&input, Construction::Auto).expect("a certified law lowers");
    let lower_ms = start.elapsed().as_secs_f64() * 1e3;
    let start = Instant::now();
    let header = baclns_codegen::internal::header(&sys, &law);
    let files = generate(&programs, &header, Target::C, &Options::default()).expect("C generation");
    let generate_ms = start.elapsed().as_secs_f64() * 1e3;
    let source_bytes: usize = files.iter().map(|f| f.contents.len()).sum();
    let lowering = programs.selection.chosen.to_string();
    println!(
        "{derive_ms} {lower_ms} {generate_ms} {dag_nodes} {} {source_bytes} {lowering} {}",
        programs.control.op_count().total(),
        peak_rss_kb()
    );
}

/// Runs one case in a child process.
fn measure(chain: &str, n: usize, method: &str) -> Measured {
    let exe = std::env::current_exe().expect("the bench's own path");
    let out = Command::new(exe)
        .env(CHILD, format!("{chain} {n} {method}"))
        .output()
        .expect("the bench can re-run itself");
    assert!(
        out.status.success(),
        "{chain} n={n} {method}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let f: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(f.len(), 8, "{chain} n={n} {method}: {text}");
    let num = |i: usize| -> f64 { f[i].parse().expect("a number") };
    Measured {
        derive_ms: num(0),
        lower_ms: num(1),
        generate_ms: num(2),
        dag_nodes: num(3) as usize,
        ops: num(4) as usize,
        source_bytes: num(5) as usize,
        lowering: f[6].to_string(),
        peak_rss_kb: num(7) as u64,
    }
}

fn main() {
    if let Ok(spec) = std::env::var(CHILD) {
        child(&spec);
        return;
    }
    let max_n: usize = std::env::var("BENCH_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(32);
    println!("| chain | method | n | derive (ms) | lower (ms) | generate C (ms) | DAG nodes of u | emitted ops (lowering) | C source (kB) | peak RSS (MB) | growth p, t ∝ n^p |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let mut worst = (0u64, String::new());
    for method in ["backstepping", "baclns"] {
        for chain in ["square", "sin"] {
            let mut prev: Option<(usize, f64)> = None;
            for n in SIZES.into_iter().filter(|&n| n <= max_n) {
                let m = measure(chain, n, method);
                let total = m.derive_ms + m.lower_ms + m.generate_ms;
                let growth = match prev {
                    Some((pn, pt)) if pt > 0.0 => {
                        format!("{:.2}", (total / pt).ln() / (n as f64 / pn as f64).ln())
                    }
                    _ => "-".to_string(),
                };
                println!(
                    "| {chain} | {method} | {n} | {:.1} | {:.1} | {:.1} | {} | {} ({}) | {:.0} | {:.1} | {growth} |",
                    m.derive_ms,
                    m.lower_ms,
                    m.generate_ms,
                    m.dag_nodes,
                    m.ops,
                    m.lowering,
                    m.source_bytes as f64 / 1e3,
                    m.peak_rss_kb as f64 / 1024.0
                );
                if m.peak_rss_kb > worst.0 {
                    worst = (m.peak_rss_kb, format!("{chain} chain, {method}, n = {n}"));
                }
                prev = Some((n, total));
            }
        }
    }
    println!();
    println!(
        "Largest peak RSS: {:.1} MB ({}).",
        worst.0 as f64 / 1024.0,
        worst.1
    );
}
