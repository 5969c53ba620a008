//! The code paths the fuzz targets drive (`fuzz/fuzz_targets/*.rs`), shared with
//! `tests/pipeline_fuzz_regressions.rs` so that every input the fuzzers found interesting
//! runs through exactly the same checks in the normal test suite.
//!
//! A check either returns (the input was handled: accepted, or rejected with an input
//! error) or panics, which libFuzzer reports as a crash and the regression test as a
//! failure.

use std::path::Path;

use baclns_codegen::internal::codegen::{self, Options, Target};
use baclns_codegen::internal::design;
use baclns_codegen::internal::expr::print::{to_latex, to_string};
use baclns_codegen::internal::expr::Pool;
use baclns_codegen::internal::program::{lower_law, Construction};
use baclns_codegen::internal::report;
use baclns_codegen::internal::system::System;
use baclns_codegen::Error;

/// Term bound for the expansions tried on fuzzed expressions (small: the point is to run the
/// code, not to expand big inputs).
const FUZZ_MAX_TERMS: usize = 200;

/// Parses `data` as an expression (when it is UTF-8) and exercises what is built on the
/// parse: printing must parse back to the same node (the spec's round-trip rule), and
/// LaTeX, evaluation, differentiation, bounded expansion and the zero test must not panic.
pub fn parse_expr(data: &[u8]) {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let mut pool = Pool::new();
    let Ok(id) = pool.parse(src) else {
        return;
    };
    let printed = to_string(&pool, id);
    let back = pool
        .parse(&printed)
        .unwrap_or_else(|e| panic!("the printed form {printed:?} of {src:?} does not parse: {e}"));
    assert_eq!(
        back,
        id,
        "{src:?} prints as {printed:?}, which parses to {:?}",
        to_string(&pool, back)
    );
    let _ = to_latex(&pool, id);
    let env: Vec<f64> = (0..pool.symbol_count())
        .map(|i| 0.3 + 0.1 * i as f64)
        .collect();
    let _ = pool.eval(id, &env);
    for s in pool.free_symbols(id) {
        let _ = pool.diff(id, s);
    }
    let _ = pool.expand_bounded(id, FUZZ_MAX_TERMS);
    let _ = pool.decide_zero(id, FUZZ_MAX_TERMS);
}

/// Loads `data` as a system file (when it is UTF-8), derives its law, prints it in every
/// format and generates C code from it. Input errors are fine; an internal error (a law
/// that failed its own certificate) is a bug and panics.
pub fn load_and_derive(data: &[u8]) {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut sys) = System::from_str(src, Path::new("fuzz.toml")) else {
        return;
    };
    let law = match design::derive(&mut sys) {
        Ok(law) => law,
        Err(Error::Internal(msg)) => panic!("internal error on a valid system: {msg}\n{src}"),
        Err(_) => return,
    };
    let _ = report::law_text(&sys, &law);
    let _ = report::law_latex(&sys, &law);
    let _ = report::law_json(&sys, &law);
    let _ = report::check_summary(&sys, &law);
    let lowered = lower_law(
        &baclns_codegen::internal::spec(&sys, &law),
        Construction::Auto,
    )
    .unwrap_or_else(|e| panic!("a certified law failed to lower: {e}\n{src}"));
    if let Err(e) = codegen::generate(&lowered, Target::C, &Options::default()) {
        // The embedded templates and a validated law leave nothing to reject.
        panic!("C generation failed for a certified law: {e}\n{src}");
    }
}
