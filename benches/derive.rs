//! Derivation benchmark: `cargo bench --bench derive`.
//!
//! For the chain `ẋ_i = sin(x_i) + x_{i+1}` (i < n), `ẋ_n = cos(x_1)·x_n + u`, n = 2..12, prints
//! the derivation time (structure, recursion, normal form attempt and certificate), the DAG
//! node count of `u`, and the normal-form term count where it was computed (it is skipped
//! above the bound, which the table says).
//!
//! A second table does the same for adaptive laws of both chain families with one unknown
//! `theta` in every equation (`+ theta*x_i`), n = 2..8 (`BENCH_ADAPTIVE_MAX_N`), adding the
//! update law's DAG and the emitted operations of `control` and `adapt`.

#[path = "../bench/chains.rs"]
mod chains;

use std::path::Path;
use std::time::Instant;

use baclns_codegen::internal::design::{self, NORMAL_FORM_MAX_TERMS};
use baclns_codegen::internal::expr::identity::Decision;
use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::system::System;

fn main() {
    let max_n: usize = std::env::var("BENCH_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(12);
    println!("| n | derive (ms) | of which certificate (ms) | DAG nodes of u | normal-form terms | exact certificate |");
    println!("|---|---|---|---|---|---|");
    for n in 2..=max_n {
        let src = chains::sin_chain(n);
        let reps = if n <= 6 { 5 } else { 1 };
        let mut best = f64::INFINITY;
        let mut best_cert = 0.0;
        let mut row = None;
        for _ in 0..reps {
            let mut sys = System::from_str(&src, Path::new("chain.toml"))
                .expect("the benchmark chain is valid");
            let start = Instant::now();
            let law = design::derive(&mut sys).expect("the benchmark chain derives");
            let ms = start.elapsed().as_secs_f64() * 1e3;
            if ms < best {
                best = ms;
                best_cert = law.certificate_ms;
            }
            row = Some((
                sys.pool.dag_size(&[law.control]),
                law.control_expanded.map(|e| sys.pool.term_count(e)),
                law.certificate.decision,
            ));
        }
        let (dag, terms, exact) = row.expect("at least one repetition");
        let terms = terms.map_or_else(
            || format!("> {NORMAL_FORM_MAX_TERMS} (not expanded)"),
            |t| t.to_string(),
        );
        let exact = match exact {
            Decision::Expansion => "proven (expansion)",
            Decision::Modular => "proven (modular)",
            Decision::Refuted => "REFUTED",
            Decision::Undecided => "undecided (numeric only)",
        };
        println!("| {n} | {best:.2} | {best_cert:.2} | {dag} | {terms} | {exact} |");
    }
    adaptive_table();
}

fn decision(d: Decision) -> &'static str {
    match d {
        Decision::Expansion => "proven (expansion)",
        Decision::Modular => "proven (modular)",
        Decision::Refuted => "REFUTED",
        Decision::Undecided => "undecided (numeric only)",
    }
}

/// Adaptive laws of the chain families: derivation time, DAG sizes, emitted operations.
fn adaptive_table() {
    let max_n: usize = std::env::var("BENCH_ADAPTIVE_MAX_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8);
    println!();
    println!("Adaptive laws, one unknown theta in every equation (+ theta*x_i):");
    println!();
    println!("| family | n | derive (ms) | of which certificate (ms) | DAG nodes of u | DAG nodes of the update law | ops of control | ops of adapt | exact certificate |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (family, make) in [
        ("sin", chains::sin_chain as fn(usize) -> String),
        ("square", chains::square_chain),
    ] {
        for n in 2..=max_n {
            let src = chains::adaptive(&make(n), n);
            let mut sys = System::from_str(&src, Path::new("chain.toml"))
                .expect("the adaptive benchmark chain is valid");
            let start = Instant::now();
            let law = design::derive(&mut sys).expect("the adaptive benchmark chain derives");
            let ms = start.elapsed().as_secs_f64() * 1e3;
            let a = law.adaptation.as_ref().expect("adaptive");
            let u_dag = sys.pool.dag_size(&[law.control]);
            let adapt_dag = sys.pool.dag_size(&a.update_law);
            let d = baclns_codegen::internal::Derived { sys, law };
            let lowered = d.lower(Construction::Auto).expect("lowers");
            let adapt_ops = lowered
                .adaptation
                .as_ref()
                .map_or(0, |a| a.adapt.op_count().total());
            println!(
                "| {family} | {n} | {ms:.1} | {:.1} | {u_dag} | {adapt_dag} | {} | {adapt_ops} | {} |",
                d.law.certificate_ms,
                lowered.control.op_count().total(),
                decision(d.law.certificate.decision)
            );
        }
    }
}
