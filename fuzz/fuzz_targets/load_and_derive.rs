//! A system file from arbitrary bytes: validation, derivation with its certificate, the
//! reports, and C code generation.
#![no_main]

// Shared with tests/pipeline_fuzz_regressions.rs; each target uses one of its entry points.
#[allow(dead_code)]
#[path = "../../tests/fuzz_support/mod.rs"]
mod fuzz_support;

libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_support::load_and_derive(data));
