//! The embedded Tera templates and the one engine that renders them.
//!
//! Templates are compiled into the library with `include_str!`, so generation works from a
//! registry build without any file next to the binary. [`Options::templates_dir`]
//! (`--templates DIR`) replaces any of them by `DIR/<name>`; the rest stay embedded.
//! Autoescaping is off and an undefined variable is an error.
//!
//! [`Options::templates_dir`]: super::Options::templates_dir

use std::path::Path;
use std::sync::OnceLock;

use super::backend::{Backend, BACKENDS, COMMON_TEMPLATES};
use super::CodegenError;

/// The engines of the embedded templates, one per target, each parsed once per process
/// and only when its target is generated.
static EMBEDDED: [OnceLock<tera::Tera>; BACKENDS.len()] =
    [const { OnceLock::new() }; BACKENDS.len()];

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

/// The engine with the templates of `backend` (and the common ones), `dir` overriding
/// embedded ones of the same name.
pub(crate) fn engine(backend: &Backend, dir: Option<&Path>) -> Result<Engine, CodegenError> {
    match dir {
        None => {
            let index = BACKENDS
                .iter()
                .position(|b| b.target == backend.target)
                .expect("the backend is an entry of the table");
            let cell = &EMBEDDED[index];
            if let Some(t) = cell.get() {
                return Ok(Engine::Shared(t));
            }
            let t = build(backend, None)?;
            Ok(Engine::Shared(cell.get_or_init(|| t)))
        }
        Some(d) => Ok(Engine::Owned(Box::new(build(backend, Some(d))?))),
    }
}

fn build(backend: &Backend, dir: Option<&Path>) -> Result<tera::Tera, CodegenError> {
    let templates = COMMON_TEMPLATES.iter().chain(backend.templates);
    let mut sources: Vec<(&str, String)> = Vec::new();
    for (name, text) in templates {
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
