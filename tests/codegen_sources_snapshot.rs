//! Snapshots of the generated sources of the hand-built systems and of every example, one
//! `#[test]` per (system, target, variant), so that one mismatch does not hide the others; a
//! multi-file set is one snapshot with `// ==== <path> ====` banners in path order. The
//! snapshots are `snapshots/codegen_snapshots__<system>@<target><variant>.snap`. Review
//! changes with `cargo insta review`.

mod codegen_support;
mod common;

use std::sync::OnceLock;

use baclns_codegen::internal::codegen::{generate, Float, Options, Target};
use codegen_support::{coverage, example, example_files, pendulum, tracking, System};

/// Generates `sys` for `target` with `opts` and snapshots it as
/// `codegen_snapshots__<name>@<target><variant>`.
fn snapshot(name: &str, sys: &System, target: Target, opts: &Options, variant: &str) {
    let text =
        common::file_set_text(&generate(&sys.lowered(), &sys.header(), target, opts).unwrap());
    // The names are spelled out in full (with the prefix of the test binary these snapshots
    // were first written by), so they do not depend on this file's name or module path.
    let mut settings = common::snapshot_settings();
    settings.set_snapshot_suffix(format!("{target}{variant}"));
    settings.set_omit_expression(true);
    settings.bind(|| insta::assert_snapshot!(format!("codegen_snapshots__{name}"), text));
}

/// The default options: f64, a file set.
fn default_opts() -> Options {
    Options::default()
}

/// C as one header of `static inline` functions.
fn single_opts() -> Options {
    Options {
        single_file: true,
        ..Default::default()
    }
}

/// Single precision.
fn f32_opts() -> Options {
    Options {
        float: Float::F32,
        ..Default::default()
    }
}

/// Single precision without `std` (Rust).
fn f32_no_std_opts() -> Options {
    Options {
        float: Float::F32,
        no_std: true,
        ..Default::default()
    }
}

/// An example system file, derived and bridged as the CLI does.
fn example_named(stem: &str) -> System {
    example(std::path::Path::new(&format!("examples/{stem}.toml")))
}

/// A module `$module` with one test per listed `$test => ($target, $options, $variant)`,
/// each snapshotting `$make` (built once per module) as `$name`.
macro_rules! snapshots {
    ($module:ident, $name:expr, $make:expr, [$($test:ident => ($target:ident, $opts:ident, $variant:literal)),* $(,)?]) => {
        mod $module {
            use super::*;

            fn sys() -> &'static System {
                static SYS: OnceLock<System> = OnceLock::new();
                SYS.get_or_init(|| $make)
            }

            $(
                #[test]
                fn $test() {
                    snapshot($name, sys(), Target::$target, &$opts(), $variant);
                }
            )*
        }
    };
}

/// Every target, the C single header and f32 variants (the examples' set).
macro_rules! every_target {
    ($module:ident, $name:expr, $make:expr $(, $extra:ident => ($target:ident, $opts:ident, $variant:literal))* $(,)?) => {
        snapshots!($module, $name, $make, [
            c => (C, default_opts, ""),
            rust => (Rust, default_opts, ""),
            python => (Python, default_opts, ""),
            matlab => (Matlab, default_opts, ""),
            ros2 => (Ros2, default_opts, ""),
            c_single => (C, single_opts, "_single"),
            c_f32 => (C, f32_opts, "_f32"),
            $($extra => ($target, $opts, $variant),)*
        ]);
    };
}

/// The targets the macros above list, which must be all of them.
#[test]
fn every_target_is_snapshotted() {
    assert_eq!(
        Target::ALL,
        [
            Target::C,
            Target::Rust,
            Target::Python,
            Target::Matlab,
            Target::Ros2
        ]
    );
}

// ----- the hand-built systems ----------------------------------------------------------------

every_target!(pendulum, "pendulum", pendulum(), rust_f32_no_std => (Rust, f32_no_std_opts, "_f32_no_std"));
every_target!(tracking, "jerk_tracking", tracking(), rust_f32_no_std => (Rust, f32_no_std_opts, "_f32_no_std"));
// The pendulum with `input_limits = [-3.0, 2.0]`: the clamp in every target, the header line.
every_target!(
    limits,
    "pendulum_limits",
    example(std::path::Path::new("tests/systems/pendulum_limits.toml")),
    rust_f32_no_std => (Rust, f32_no_std_opts, "_f32_no_std"),
);
snapshots!(coverage, "coverage", coverage(), [
    c => (C, default_opts, ""),
    rust => (Rust, default_opts, ""),
    python => (Python, default_opts, ""),
    matlab => (Matlab, default_opts, ""),
]);

// ----- every example system file, derived and bridged as the CLI does -----------------------

/// A module `examples` with an [`every_target!`] module per listed example stem
/// (`examples::<stem>::<target>`, snapshotted as `example_<stem>`), and the list itself.
macro_rules! examples {
    ($($stem:ident),* $(,)?) => {
        /// The examples that have tests, which must be every `examples/*.toml`.
        const EXAMPLES: &[&str] = &[$(stringify!($stem)),*];

        mod examples {
            use super::*;

            $(
                every_target!(
                    $stem,
                    concat!("example_", stringify!($stem)),
                    example_named(stringify!($stem))
                );
            )*
        }
    };
}

examples!(
    baclns_readme,
    double_integrator,
    flexible_joint,
    jerk_external,
    jerk_setpoint,
    jerk_tracking,
    magnetic_levitation,
    paper_jerk,
    paper_linear_2d,
    paper_linear_3d,
    paper_nonlinear_2d,
    paper_pendulum,
    paper_vanderpol,
    pendulum,
    ship_autopilot,
    varying_gain,
);

#[test]
fn every_example_is_snapshotted() {
    let stems: Vec<String> = example_files()
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(stems, EXAMPLES, "add the new example to `examples!`");
}
