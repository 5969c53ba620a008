//! Snapshots of the generated sources of the hand-built systems, one per (system, target,
//! variant); a multi-file set is one snapshot with `// ==== <path> ====` banners in path
//! order. Review changes with `cargo insta review`.

mod codegen_support;

use baclns_codegen::internal::codegen::{generate, Float, Options, Target};
use codegen_support::{coverage, example, example_files, pendulum, tracking, System};

fn snapshot(sys: &System, target: Target, opts: &Options, variant: &str) {
    snapshot_named(&sys.name, sys, target, opts, variant);
}

fn snapshot_named(name: &str, sys: &System, target: Target, opts: &Options, variant: &str) {
    let files = generate(&sys.lowered(), target, opts).unwrap();
    let mut text = String::new();
    for f in &files {
        text.push_str(&format!("// ==== {} ====\n", f.path.display()));
        text.push_str(&f.contents);
    }
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../snapshots");
    settings.set_snapshot_suffix(format!("{target}{variant}"));
    settings.set_omit_expression(true);
    settings.bind(|| insta::assert_snapshot!(name, text));
}

fn all_targets(sys: &System) {
    for t in Target::ALL {
        snapshot(sys, t, &Options::default(), "");
    }
    let single = Options {
        single_file: true,
        ..Default::default()
    };
    snapshot(sys, Target::C, &single, "_single");
    let f32 = Options {
        float: Float::F32,
        ..Default::default()
    };
    snapshot(sys, Target::C, &f32, "_f32");
    let no_std = Options {
        float: Float::F32,
        no_std: true,
        ..Default::default()
    };
    snapshot(sys, Target::Rust, &no_std, "_f32_no_std");
}

#[test]
fn pendulum_sources() {
    all_targets(&pendulum());
}

#[test]
fn tracking_sources() {
    all_targets(&tracking());
}

#[test]
fn coverage_sources() {
    let sys = coverage();
    for t in [Target::C, Target::Rust, Target::Python, Target::Matlab] {
        snapshot(&sys, t, &Options::default(), "");
    }
}

/// Every example system file × every target (plus the C single header and f32 variants),
/// derived and bridged as the CLI does.
#[test]
fn example_sources() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    for path in example_files() {
        let sys = example(path.strip_prefix(root).unwrap());
        let stem = path.file_stem().unwrap().to_str().unwrap();
        let name = format!("example_{stem}");
        for t in Target::ALL {
            snapshot_named(&name, &sys, t, &Options::default(), "");
        }
        let single = Options {
            single_file: true,
            ..Default::default()
        };
        snapshot_named(&name, &sys, Target::C, &single, "_single");
        let f32 = Options {
            float: Float::F32,
            ..Default::default()
        };
        snapshot_named(&name, &sys, Target::C, &f32, "_f32");
    }
}
