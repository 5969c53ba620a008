//! The embedded Tera templates and the one engine that renders them.
//!
//! Templates are compiled into the library with `include_str!`, so generation works from a
//! registry build without any file next to the binary. [`Options::templates_dir`]
//! (`--templates DIR`) replaces any of them by `DIR/<name>`; the rest stay embedded.
//! Autoescaping is off and an undefined variable is an error.
//!
//! [`Options::templates_dir`]: super::Options::templates_dir

use std::path::Path;

use super::CodegenError;

macro_rules! embedded {
    ($($name:literal),* $(,)?) => {
        &[$(($name, include_str!(concat!("../../templates/", $name)))),*]
    };
}

/// Every template, by name (its path under `templates/`).
pub(crate) const TEMPLATES: &[(&str, &str)] = embedded![
    "common/macros.tera",
    "c/macros.tera",
    "c/NAME.h.tera",
    "c/NAME.c.tera",
    "c/NAME_inline.h.tera",
    "rust/macros.tera",
    "rust/NAME.rs.tera",
    "python/macros.tera",
    "python/NAME.py.tera",
    "matlab/macros.tera",
    "matlab/NAME_control.m.tera",
    "matlab/NAME_dynamics.m.tera",
    "matlab/NAME_params.m.tera",
    "ros2/macros.tera",
    "ros2/package.xml.tera",
    "ros2/CMakeLists.txt.tera",
    "ros2/README.md.tera",
    "ros2/include/NAME_controller/NAME.hpp.tera",
    "ros2/src/NAME_controller_node.cpp.tera",
    "ros2/launch/NAME_controller.launch.py.tera",
    "ros2/config/NAME_controller.yaml.tera",
];

/// The engine of the embedded templates, parsed once per process.
static EMBEDDED: std::sync::OnceLock<tera::Tera> = std::sync::OnceLock::new();

/// An engine: the shared one of the embedded templates, or one with overrides.
pub(crate) enum Engine {
    Shared(&'static tera::Tera),
    Owned(Box<tera::Tera>),
}

impl std::ops::Deref for Engine {
    type Target = tera::Tera;
    fn deref(&self) -> &tera::Tera {
        match self {
            Engine::Shared(t) => t,
            Engine::Owned(t) => t,
        }
    }
}

/// The engine with every template, `dir` overriding embedded ones of the same name.
pub(crate) fn engine(dir: Option<&Path>) -> Result<Engine, CodegenError> {
    match dir {
        None => {
            if let Some(t) = EMBEDDED.get() {
                return Ok(Engine::Shared(t));
            }
            let t = build(None)?;
            Ok(Engine::Shared(EMBEDDED.get_or_init(|| t)))
        }
        Some(d) => Ok(Engine::Owned(Box::new(build(Some(d))?))),
    }
}

fn build(dir: Option<&Path>) -> Result<tera::Tera, CodegenError> {
    let mut sources: Vec<(&str, String)> = Vec::with_capacity(TEMPLATES.len());
    for (name, text) in TEMPLATES {
        let text = match dir {
            Some(d) if d.join(name).is_file() => {
                let path = d.join(name);
                std::fs::read_to_string(&path)
                    .map_err(|source| CodegenError::ReadTemplate { path, source })?
            }
            _ => (*text).to_string(),
        };
        sources.push((name, text));
    }
    if let Some(d) = dir {
        if !d.is_dir() {
            return Err(CodegenError::ReadTemplate {
                path: d.to_path_buf(),
                source: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no such template folder",
                ),
            });
        }
    }
    let mut tera = tera::Tera::default();
    tera.autoescape_on(vec![]);
    tera.add_raw_templates(sources)
        .map_err(|e| template_error("(parsing)", &e))?;
    Ok(tera)
}

/// Renders one template.
pub(crate) fn render(
    tera: &tera::Tera,
    name: &str,
    context: &tera::Context,
) -> Result<String, CodegenError> {
    tera.render(name, context)
        .map_err(|e| template_error(name, &e))
}

fn template_error(name: &str, e: &tera::Error) -> CodegenError {
    let mut message = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        message.push_str(": ");
        message.push_str(&s.to_string());
        source = s.source();
    }
    CodegenError::Template {
        template: name.to_string(),
        message,
    }
}
