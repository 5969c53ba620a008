//! `Pool::parse` on arbitrary bytes, then printing (which must round-trip), LaTeX,
//! evaluation, differentiation, bounded expansion and the zero test.
#![no_main]

// Shared with tests/pipeline_fuzz_regressions.rs; each target uses one of its entry points.
#[allow(dead_code)]
#[path = "../../tests/fuzz_support/mod.rs"]
mod fuzz_support;

libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_support::parse_expr(data));
