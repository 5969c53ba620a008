//! The backend table: everything the generator knows about a target, in one entry per
//! target. Nothing outside this table (and the [`Target`] enum it extends) matches on a
//! target.

use super::{c, ident, matlab, python, ros2, rust, Job, Model, Options, Target};

/// Embeds templates by their path under `templates/`.
macro_rules! embedded {
    ($($name:literal),* $(,)?) => {
        &[$(($name, include_str!(concat!("../../templates/", $name)))),*]
    };
}

/// One target: its name, comment syntax, capabilities, identifier rules, templates and
/// printer.
pub(super) struct Backend {
    /// The variant this entry describes.
    pub(super) target: Target,
    /// The name on the command line and of the template folder.
    pub(super) name: &'static str,
    /// The line-comment marker (`//`, `#`, `%`).
    pub(super) comment: &'static str,
    /// Whether the target can compute in single precision.
    pub(super) f32: bool,
    /// Whether the target's files can be emitted as one self-contained file, and why not
    /// when they cannot.
    pub(super) single_file: Result<(), &'static str>,
    /// How user names are made valid identifiers.
    pub(super) ident: ident::Rules,
    /// The target's templates (the shared `common/` ones are always available too).
    pub(super) templates: &'static [(&'static str, &'static str)],
    /// The printer: the files to render, each with its template and context.
    pub(super) files: fn(&Model, &Options) -> Vec<Job>,
}

/// Templates every target may import.
pub(super) const COMMON_TEMPLATES: &[(&str, &str)] = embedded!["common/macros.tera"];

/// Every target, in command-line order.
pub(super) const BACKENDS: [Backend; 5] = [
    Backend {
        target: Target::C,
        name: "c",
        comment: "//",
        f32: true,
        single_file: Ok(()),
        ident: ident::Rules {
            keywords: &[ident::C_KEYWORDS, ident::C_MATH, ident::CPP_KEYWORDS],
            generated: ident::c_generated,
        },
        templates: embedded![
            "c/macros.tera",
            "c/NAME.h.tera",
            "c/NAME.c.tera",
            "c/NAME_inline.h.tera",
        ],
        files: c::files,
    },
    Backend {
        target: Target::Rust,
        name: "rust",
        comment: "//",
        f32: true,
        single_file: Ok(()),
        ident: ident::Rules {
            keywords: &[ident::RUST_KEYWORDS],
            generated: ident::none_generated,
        },
        templates: embedded!["rust/macros.tera", "rust/NAME.rs.tera"],
        files: rust::files,
    },
    Backend {
        target: Target::Python,
        name: "python",
        comment: "#",
        f32: false,
        single_file: Ok(()),
        ident: ident::Rules {
            keywords: &[ident::PYTHON_KEYWORDS],
            generated: ident::none_generated,
        },
        templates: embedded!["python/macros.tera", "python/NAME.py.tera"],
        files: python::files,
    },
    Backend {
        target: Target::Matlab,
        name: "matlab",
        comment: "%",
        f32: false,
        single_file: Ok(()),
        ident: ident::Rules {
            keywords: &[ident::MATLAB_KEYWORDS],
            generated: ident::matlab_generated,
        },
        templates: embedded![
            "matlab/macros.tera",
            "matlab/NAME_control.m.tera",
            "matlab/NAME_dynamics.m.tera",
            "matlab/NAME_params.m.tera",
            "matlab/NAME_reference_filter.m.tera",
            "matlab/NAME_adapt.m.tera",
        ],
        files: matlab::files,
    },
    Backend {
        target: Target::Ros2,
        name: "ros2",
        comment: "//",
        f32: false,
        single_file: Err("a ROS 2 package is a folder of files"),
        ident: ident::Rules {
            keywords: &[ident::C_KEYWORDS, ident::C_MATH, ident::CPP_KEYWORDS],
            generated: ident::none_generated,
        },
        templates: embedded![
            "ros2/macros.tera",
            "ros2/package.xml.tera",
            "ros2/CMakeLists.txt.tera",
            "ros2/README.md.tera",
            "ros2/include/NAME_controller/NAME.hpp.tera",
            "ros2/src/NAME_controller_node.cpp.tera",
            "ros2/launch/NAME_controller.launch.py.tera",
            "ros2/config/NAME_controller.yaml.tera",
        ],
        files: ros2::files,
    },
];
