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
    if dir.is_some() {
        // Tera has no recursion limit: a template that includes itself, or a macro that
        // calls itself, would overflow the stack. Only overrides can do that.
        if let Some((template, cycle)) = recursion(&sources) {
            return Err(CodegenError::Template {
                template,
                message: format!(
                    "the templates call each other without end ({}); an override may not include itself or call its own macros recursively",
                    cycle.join(" -> ")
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

/// The tags (`{% … %}`) and expressions (`{{ … }}`) of a template, in order.
fn tags(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find(['{']) {
        let after = &rest[start..];
        let close = if after.starts_with("{%") {
            "%}"
        } else if after.starts_with("{{") {
            "}}"
        } else {
            rest = &rest[start + 1..];
            continue;
        };
        match after[2..].find(close) {
            Some(end) => {
                out.push(after[2..2 + end].trim_matches(|c: char| c == '-' || c.is_whitespace()));
                rest = &after[2 + end + 2..];
            }
            None => break,
        }
    }
    out
}

/// The double-quoted strings of a tag.
fn quoted(tag: &str) -> Vec<&str> {
    tag.split('"').skip(1).step_by(2).collect()
}

/// The first cycle of includes and macro calls among `sources`, as the template it starts
/// in and the chain of templates and macros (`file`, `file::macro`).
fn recursion(sources: &[(&str, String)]) -> Option<(String, Vec<String>)> {
    use std::collections::BTreeMap;
    // Node → the nodes it uses: a template's top level, or one of its macros.
    let mut edges: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (file, text) in sources {
        let mut aliases: BTreeMap<&str, &str> = BTreeMap::new();
        let mut node = file.to_string();
        for tag in tags(text) {
            let mut words = tag.split_whitespace();
            match words.next() {
                Some("import") => {
                    let names = quoted(tag);
                    if let (Some(target), Some(alias)) =
                        (names.first(), tag.split_whitespace().last())
                    {
                        aliases.insert(alias, target);
                    }
                }
                Some("macro") => {
                    let name = words.next().unwrap_or("").split('(').next().unwrap_or("");
                    node = format!("{file}::{name}");
                }
                Some("endmacro") => node = file.to_string(),
                Some("include") => {
                    let targets = quoted(tag).into_iter().map(str::to_string);
                    edges.entry(node.clone()).or_default().extend(targets);
                }
                _ => {}
            }
            // Macro calls `ns::name(` anywhere in the tag.
            let mut rest = tag;
            while let Some(at) = rest.find("::") {
                let ns = rest[..at]
                    .rsplit(|c: char| !(c.is_alphanumeric() || c == '_'))
                    .next()
                    .unwrap_or("");
                let name: String = rest[at + 2..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let target = if ns == "self" {
                    Some(*file)
                } else {
                    aliases.get(ns).copied()
                };
                if let Some(target) = target {
                    edges
                        .entry(node.clone())
                        .or_default()
                        .push(format!("{target}::{name}"));
                }
                rest = &rest[at + 2..];
            }
        }
    }
    // Depth-first search for a back edge.
    fn visit(
        node: &str,
        edges: &BTreeMap<String, Vec<String>>,
        path: &mut Vec<String>,
        done: &mut std::collections::BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == node) {
            let mut cycle = path[i..].to_vec();
            cycle.push(node.to_string());
            return Some(cycle);
        }
        if done.contains(node) {
            return None;
        }
        path.push(node.to_string());
        for next in edges.get(node).into_iter().flatten() {
            if let Some(c) = visit(next, edges, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(node.to_string());
        None
    }
    let mut done = std::collections::BTreeSet::new();
    for start in edges.keys() {
        if let Some(cycle) = visit(start, &edges, &mut Vec::new(), &mut done) {
            let template = cycle[0].split("::").next().unwrap_or("").to_string();
            return Some((template, cycle));
        }
    }
    None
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
