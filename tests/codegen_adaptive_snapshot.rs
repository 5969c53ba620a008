//! Snapshots of the generated sources of the adaptive examples, one `#[test]` per
//! (example, target, variant), as `snapshots/codegen_snapshots__<example>@<target><variant>.snap`
//! (the naming of `codegen_sources_snapshot.rs`). Review changes with `cargo insta review`.

mod common;

use std::path::Path;

use baclns_codegen::internal::codegen::{generate, Float, Options, Target};
use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::Derived;

fn snapshot(stem: &str, target: Target, opts: &Options, variant: &str) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/adaptive")
        .join(format!("{stem}.toml"));
    let d = Derived::load(&path, None).unwrap_or_else(|e| panic!("{e}"));
    let law = d.lower(Construction::Auto).expect("lowered");
    let text =
        common::file_set_text(&generate(&law, &d.header(), target, opts).expect("generated"));
    let mut settings = common::snapshot_settings();
    settings.set_snapshot_suffix(format!("{target}{variant}"));
    settings.set_omit_expression(true);
    settings.bind(|| insta::assert_snapshot!(format!("codegen_snapshots__{stem}"), text));
}

macro_rules! example {
    ($module:ident) => {
        mod $module {
            use super::*;

            #[test]
            fn c() {
                snapshot(stringify!($module), Target::C, &Options::default(), "");
            }

            #[test]
            fn c_single() {
                let opts = Options {
                    single_file: true,
                    ..Options::default()
                };
                snapshot(stringify!($module), Target::C, &opts, "_single");
            }

            #[test]
            fn c_f32() {
                let opts = Options {
                    float: Float::F32,
                    ..Options::default()
                };
                snapshot(stringify!($module), Target::C, &opts, "_f32");
            }

            #[test]
            fn rust() {
                snapshot(stringify!($module), Target::Rust, &Options::default(), "");
            }

            #[test]
            fn rust_f32_no_std() {
                let opts = Options {
                    float: Float::F32,
                    no_std: true,
                    ..Options::default()
                };
                snapshot(stringify!($module), Target::Rust, &opts, "_f32_no_std");
            }

            #[test]
            fn matlab() {
                snapshot(stringify!($module), Target::Matlab, &Options::default(), "");
            }

            #[test]
            fn ros2() {
                snapshot(stringify!($module), Target::Ros2, &Options::default(), "");
            }

            #[test]
            fn python() {
                snapshot(stringify!($module), Target::Python, &Options::default(), "");
            }
        }
    };
}

example!(kkk_scalar);
example!(parametric_chain3);
example!(pendulum_adaptive);
