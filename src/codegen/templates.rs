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
    // What `Tera::add_raw_templates` does, with the parsing split over two threads: Tera's
    // parser takes about 0.3 µs per byte, so the 7 kB of C templates cost ~2 ms, more than
    // deriving a small system. Errors are those of `add_raw_templates`, first in list order.
    for ((name, _), template) in sources.iter().zip(parse_all(&sources)) {
        let template = template.map_err(|e| {
            template_error(
                "(parsing)",
                &tera::Error::chain(format!("Failed to parse '{name}'"), e),
            )
        })?;
        tera.templates.insert(name.to_string(), template);
    }
    tera.build_inheritance_chains()
        .and_then(|()| tera.check_macro_files())
        .map_err(|e| template_error("(parsing)", &e))?;
    Ok(tera)
}

/// Below this many bytes of templates one thread parses them all: a thread costs more
/// than it saves.
const PARALLEL_PARSE_BYTES: usize = 2048;

/// Each template parsed, in the order of `sources`: the larger half (by bytes, greedily) on
/// a second thread, the rest on this one.
fn parse_all(sources: &[(&str, String)]) -> Vec<tera::Result<tera::Template>> {
    let parse = |(name, text): &(&str, String)| tera::Template::new(name, None, text);
    let total: usize = sources.iter().map(|(_, t)| t.len()).sum();
    if total < PARALLEL_PARSE_BYTES || sources.len() < 2 {
        return sources.iter().map(parse).collect();
    }
    // Largest first, each to the thread with fewer bytes so far.
    let mut order: Vec<usize> = (0..sources.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(sources[i].1.len()));
    let (mut mine, mut theirs) = (Vec::new(), Vec::new());
    let (mut mine_bytes, mut their_bytes) = (0, 0);
    for i in order {
        if their_bytes <= mine_bytes {
            their_bytes += sources[i].1.len();
            theirs.push(i);
        } else {
            mine_bytes += sources[i].1.len();
            mine.push(i);
        }
    }
    let mut out: Vec<Option<tera::Result<tera::Template>>> =
        (0..sources.len()).map(|_| None).collect();
    std::thread::scope(|scope| {
        let other = std::thread::Builder::new()
            .name("baclns-templates".into())
            .spawn_scoped(scope, || {
                theirs
                    .iter()
                    .map(|&i| (i, parse(&sources[i])))
                    .collect::<Vec<_>>()
            });
        let theirs_done = match other {
            Ok(handle) => {
                for &i in &mine {
                    out[i] = Some(parse(&sources[i]));
                }
                handle
                    .join()
                    .expect("parsing a template does not panic (Tera returns errors)")
            }
            // No second thread: parse everything here.
            Err(_) => (0..sources.len())
                .filter(|i| !mine.contains(i))
                .map(|i| (i, parse(&sources[i])))
                .chain(mine.iter().map(|&i| (i, parse(&sources[i]))))
                .collect(),
        };
        for (i, t) in theirs_done {
            out[i] = Some(t);
        }
    });
    out.into_iter()
        .map(|t| t.expect("every template is parsed by one of the two threads"))
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The sources of every target's templates with the common ones, as `build` reads them.
    fn sources(backend: &Backend) -> Vec<(&'static str, String)> {
        COMMON_TEMPLATES
            .iter()
            .chain(backend.templates)
            .map(|(name, text)| (*name, (*text).to_string()))
            .collect()
    }

    #[test]
    fn parsing_on_two_threads_gives_the_templates_of_one() {
        for backend in BACKENDS.iter() {
            let sources = sources(backend);
            let parallel = parse_all(&sources);
            assert_eq!(parallel.len(), sources.len());
            for ((name, text), template) in sources.iter().zip(parallel) {
                let one = tera::Template::new(name, None, text).expect("embedded templates parse");
                let two = template.expect("embedded templates parse");
                assert_eq!(two.name, *name);
                assert!(two.ast == one.ast, "{name}: another syntax tree");
                assert_eq!(two.imported_macro_files, one.imported_macro_files);
            }
        }
    }

    #[test]
    fn a_parse_error_reads_as_add_raw_templates_reports_it() {
        let mut sources = sources(&BACKENDS[0]);
        let (name, text) = sources.last_mut().expect("templates");
        text.push_str("{% if %}");
        let name = name.to_string();
        let mut tera = tera::Tera::default();
        let expected = template_error(
            "(parsing)",
            &tera
                .add_raw_templates(sources.iter().map(|(n, t)| (*n, t.as_str())))
                .expect_err("the template does not parse"),
        );
        let got = parse_all(&sources)
            .into_iter()
            .zip(&sources)
            .find_map(|(t, (n, _))| t.err().map(|e| (n.to_string(), e)))
            .map(|(n, e)| {
                template_error(
                    "(parsing)",
                    &tera::Error::chain(format!("Failed to parse '{n}'"), e),
                )
            })
            .expect("the parse error");
        assert_eq!(got.to_string(), expected.to_string());
        assert!(got.to_string().contains(&name), "{got}");
    }
}
