//! Derivation benchmark: `cargo bench --bench derive`.
//!
//! For the chain `ẋ_i = sin(x_i) + x_{i+1}` (i < n), `ẋ_n = cos(x_1)·x_n + u`, n = 2..12, prints
//! the derivation time (structure, recursion, normal form attempt and certificate), the DAG
//! node count of `u`, and the normal-form term count where it was computed (it is skipped
//! above the bound, which the table says).

#[path = "../bench/chains.rs"]
mod chains;

use std::path::Path;
use std::time::Instant;

use baclns_codegen::internal::design::{self, NORMAL_FORM_MAX_TERMS};
use baclns_codegen::internal::expr::identity::Decision;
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
}
