//! A system with fuzzed names, description and file path (the dynamics fixed, so most
//! inputs derive), generated for every target: the texts reach only comments and strings,
//! and the Python, package.xml and ROS 2 parameter files are well formed.
#![no_main]

// Shared with tests/fuzz_regressions.rs; each target uses one of its entry points.
#[allow(dead_code)]
#[path = "../../tests/fuzz_support/mod.rs"]
mod fuzz_support;

libfuzzer_sys::fuzz_target!(|data: &[u8]| fuzz_support::generate_all(data));
