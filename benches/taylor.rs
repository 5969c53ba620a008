//! Taylor-mode lowering benchmark: `cargo bench --bench taylor`.
//!
//! For the chains `ẋ_i = sin(x_i) + x_{i+1}`, `ẋ_n = cos(x_1)·x_n + u` ("sin") and
//! `ẋ_i = x_i² + x_{i+1}`, `ẋ_n = x_1·x_n + u` ("square"), n = 2..16 and 32, prints the DAG
//! node count of `u` and the construction time (best of a few runs) of the symbolic
//! recursion (`design::backstepping::derive`, without normal form and certificate; up to
//! n = 14, beyond it grows too big) and of the Taylor lowering (`design::taylor`), each in a
//! fresh system. `BENCH_SYMBOLIC_MAX_N` overrides the symbolic limit.
//!
//! A second table per family runs the whole pipeline, `design::derive` (recursion — stopped
//! at `design::SYMBOLIC_MAX_NODES`, then the Taylor-mode construction —, normal form,
//! certificate) and `codegen::lower_input_with`, and prints the operation counts of the
//! control program of both lowerings, what `--lowering auto` emits, the derive time and how
//! the certificate was decided; then the growth of the emitted count from n = 8 to n = 16
//! (the goal is at most ×(16/8)³·1.5 = ×12). `BENCH_PIPELINE_MAX_N` bounds its rows
//! (default 32).

#[path = "../bench/chains.rs"]
mod chains;

use std::path::Path;
use std::time::Instant;

use baclns_codegen::internal::design::{self, backstepping, taylor, Chain};
use baclns_codegen::internal::program::{lower_law, Construction};
use baclns_codegen::internal::system::System;
use chains::{sin_chain, square_chain};

/// Best-of-`reps` milliseconds and the DAG size of `u` for one lowering.
fn measure(src: &str, reps: usize, taylor_mode: bool) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut size = 0;
    for _ in 0..reps {
        let mut sys =
            System::from_str(src, Path::new("chain.toml")).expect("the benchmark chain is valid");
        let chain = Chain::detect(&mut sys).expect("a strict-feedback chain");
        let start = Instant::now();
        let u = if taylor_mode {
            taylor::backstepping_control(&mut sys, &chain).expect("the Taylor lowering")
        } else {
            backstepping::derive(&mut sys, chain)
                .expect("the symbolic recursion")
                .control
        };
        best = best.min(start.elapsed().as_secs_f64() * 1e3);
        size = sys.pool.dag_size(&[u]);
    }
    (best, size)
}

/// One row of the pipeline table: derive, then lower both ways.
fn pipeline_row(src: &str) -> (Option<usize>, usize, usize, f64, String) {
    let mut sys =
        System::from_str(src, Path::new("chain.toml")).expect("the benchmark chain is valid");
    let start = Instant::now();
    let law = design::derive(&mut sys).expect("the law");
    let derive_ms = start.elapsed().as_secs_f64() * 1e3;
    let how = match (&law.symbolic_skipped, law.certificate.exact()) {
        (Some(_), _) if law.certificate.exact_skipped.is_some() => {
            "Taylor law; numeric certificate only"
        }
        (Some(_), Some(true)) => "Taylor law (symbolic stopped); certificate exact",
        (None, Some(true)) => "symbolic law; certificate exact",
        _ => "certificate NOT decided exactly",
    }
    .to_string();
    let input = baclns_codegen::internal::spec(&sys, &law);
    let ops = |l: Construction| {
        lower_law(&input, l)
            .ok()
            .map(|p| p.control.op_count().total())
    };
    let symbolic = ops(Construction::Symbolic);
    let taylor = ops(Construction::Taylor).expect("the Taylor-mode program");
    let auto = ops(Construction::Auto).expect("the automatic choice");
    (symbolic, taylor, auto, derive_ms, how)
}

fn pipeline(name: &str, family: fn(usize) -> String, ns: &[usize]) {
    let max_n: usize = std::env::var("BENCH_PIPELINE_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(32);
    println!(
        "\n{name} chain: control program operation counts (design::derive, then lower_input_with)"
    );
    println!(
        "| n | symbolic ops | Taylor ops | emitted (auto) | derive (ms) | law and certificate |"
    );
    println!("|---|---|---|---|---|---|");
    let mut emitted: Vec<(usize, usize)> = Vec::new();
    for &n in ns.iter().filter(|&&n| n <= max_n) {
        let (symbolic, taylor, auto, ms, how) = pipeline_row(&family(n));
        let symbolic = symbolic.map_or_else(|| "— (not built)".to_string(), |s| s.to_string());
        println!("| {n} | {symbolic} | {taylor} | {auto} | {ms:.0} | {how} |");
        emitted.push((n, auto));
    }
    let at = |n: usize| emitted.iter().find(|e| e.0 == n).map(|e| e.1);
    if let (Some(a), Some(b)) = (at(8), at(16)) {
        println!(
            "emitted growth n = 8 -> 16: {a} -> {b} ops, x{:.2} (goal <= x12)",
            b as f64 / a as f64
        );
    }
}

fn main() {
    let symbolic_max: usize = std::env::var("BENCH_SYMBOLIC_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(14);
    let ns: Vec<usize> = (2..=16).chain([32]).collect();
    for (name, family) in [
        ("sin", sin_chain as fn(usize) -> String),
        ("square", square_chain),
    ] {
        println!("\n{name} chain");
        println!("| n | symbolic DAG nodes | symbolic (ms) | Taylor DAG nodes | Taylor (ms) | Taylor growth vs n/2 |");
        println!("|---|---|---|---|---|---|");
        let mut taylor_sizes: Vec<(usize, usize)> = Vec::new();
        for &n in &ns {
            let src = family(n);
            let reps = if n <= 8 {
                5
            } else if n <= 16 {
                3
            } else {
                1
            };
            let symbolic = if n <= symbolic_max {
                let (ms, size) = measure(&src, if n <= 10 { reps } else { 1 }, false);
                (size.to_string(), format!("{ms:.2}"))
            } else {
                ("—".to_string(), "—".to_string())
            };
            let (ms, size) = measure(&src, reps, true);
            let growth = taylor_sizes.iter().find(|(m, _)| 2 * m == n).map_or_else(
                || "—".to_string(),
                |(_, s)| format!("×{:.2}", size as f64 / *s as f64),
            );
            taylor_sizes.push((n, size));
            println!(
                "| {n} | {} | {} | {size} | {ms:.2} | {growth} |",
                symbolic.0, symbolic.1
            );
        }
    }
    for (name, family) in [
        ("sin", sin_chain as fn(usize) -> String),
        ("square", square_chain),
    ] {
        pipeline(name, family, &ns);
    }
}
