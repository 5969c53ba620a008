//! The dependency rules of `docs/architecture.md` (its section "Dependency rules"), checked
//! against the code: every path of `src/**/*.rs` that starts with `crate::`, `super::` or
//! (in `main.rs`) `baclns_codegen::`, outside comments, strings and `#[cfg(test)]` items,
//! is resolved to the module of `src/` it names, and each one that breaks a rule is reported
//! with its file and line. The rules are read from the document, so the document and this
//! test cannot drift apart; a rule about a module that does not exist (yet) is skipped, with
//! a printed note.
//!
//! The test reads files only: it needs no build of anything but itself.

use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};

/// The root of the crate.
fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The name that stands for the crate root: `lib.rs` as a file, and as an import every item
/// of the root that is not a module (`crate::Error`, the re-exports).
const ROOT: &str = "lib";

// ----- the rules ---------------------------------------------------------------------------

/// What a rule says about its modules.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// `from` imports these modules and no other.
    ImportsOnly(Vec<String>),
    /// `from` imports none of these modules.
    NeverImports(Vec<String>),
    /// Only these modules import `from` (here the module imported).
    OnlyImportedBy(Vec<String>),
}

/// One rule of the document.
#[derive(Debug, Clone, PartialEq)]
struct Rule {
    /// The module the rule is about: the importer, or for [`Kind::OnlyImportedBy`] the
    /// module imported.
    subject: String,
    kind: Kind,
    /// The rule's line in the document, as written (for the failure message).
    text: String,
}

impl Rule {
    /// Whether an import of `to` by `from` breaks this rule.
    fn forbids(&self, from: &str, to: &str) -> bool {
        match &self.kind {
            Kind::ImportsOnly(allowed) => from == self.subject && !allowed.iter().any(|a| a == to),
            Kind::NeverImports(banned) => from == self.subject && banned.iter().any(|b| b == to),
            Kind::OnlyImportedBy(importers) => {
                to == self.subject && !importers.iter().any(|i| i == from)
            }
        }
    }
}

/// The names in backquotes in `s`, in order.
fn quoted_names(s: &str) -> Vec<String> {
    s.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

/// Reads one rule: a list item `` `A` imports only `B`, `C`: why ``, `` `A` never imports
/// `B`, `C`: why `` or `` only `A`, `B` import `C`: why ``. The rule ends at the first colon
/// outside backquotes.
fn parse_rule(item: &str) -> Result<Rule, String> {
    let mut inside = false;
    let end = item
        .char_indices()
        .find(|&(_, c)| {
            if c == '`' {
                inside = !inside;
            }
            c == ':' && !inside
        })
        .map(|(i, _)| i)
        .ok_or_else(|| format!("no `: why` after the rule: {item}"))?;
    let head = &item[..end];
    let names = quoted_names(head);
    let words: String = head
        .split('`')
        .step_by(2)
        .collect::<Vec<_>>()
        .join(" ")
        .replace(',', " ")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let bad = || format!("not one of the three forms of a rule: {item}");
    let (subject, kind) = match words.as_str() {
        "imports only" | "imports only and" => {
            let (subject, rest) = names.split_first().ok_or_else(bad)?;
            (subject.clone(), Kind::ImportsOnly(rest.to_vec()))
        }
        "never imports" | "never imports and" | "never imports nor" => {
            let (subject, rest) = names.split_first().ok_or_else(bad)?;
            (subject.clone(), Kind::NeverImports(rest.to_vec()))
        }
        "only import" | "only imports" | "only and import" => {
            let (subject, rest) = names.split_last().ok_or_else(bad)?;
            (subject.clone(), Kind::OnlyImportedBy(rest.to_vec()))
        }
        _ => return Err(bad()),
    };
    if names.len() < 2 {
        return Err(bad());
    }
    Ok(Rule {
        subject,
        kind,
        text: item.to_string(),
    })
}

/// The rules of the section "Dependency rules" of `doc`: its list items, each one rule
/// (an item may continue on indented lines).
fn parse_rules(doc: &str) -> Result<Vec<Rule>, String> {
    let mut lines = doc
        .lines()
        .skip_while(|l| l.trim() != "## Dependency rules");
    if lines.next().is_none() {
        return Err("no section `## Dependency rules`".to_string());
    }
    let mut items: Vec<String> = Vec::new();
    for line in lines.take_while(|l| !l.starts_with("## ")) {
        if let Some(item) = line.strip_prefix("- ") {
            items.push(item.trim().to_string());
        } else if line.starts_with("  ") && !line.trim().is_empty() {
            if let Some(last) = items.last_mut() {
                last.push(' ');
                last.push_str(line.trim());
            }
        }
    }
    items.iter().map(|i| parse_rule(i)).collect()
}

// ----- the source files --------------------------------------------------------------------

/// A source file of `src/` and where it sits in the module tree.
struct SourceFile {
    /// The path relative to the crate root, with `/`.
    name: String,
    /// Its top-level module: the first component below `src/` (`design` for
    /// `src/design/report.rs`), or `lib` / `main` for the two crate roots.
    module: String,
    /// How deep the file's own module is below its crate root (`src/design/mod.rs` 1,
    /// `src/design/report.rs` 2, `src/lib.rs` 0).
    depth: usize,
}

/// Every `.rs` file below `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("a directory entry").path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            out.extend(rust_files(&path));
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
    out
}

fn source_file(path: &Path) -> SourceFile {
    let rel = path.strip_prefix(root().join("src")).expect("below src/");
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let stem = |s: &str| s.trim_end_matches(".rs").to_string();
    let (module, depth) = match parts.as_slice() {
        [one] if one == "lib.rs" || one == "main.rs" => (stem(one), 0),
        [one] => (stem(one), 1),
        [first, .., last] => {
            let depth = if last == "mod.rs" {
                parts.len() - 1
            } else {
                parts.len()
            };
            (first.clone(), depth)
        }
        [] => unreachable!("a file has a name"),
    };
    SourceFile {
        name: format!("src/{}", parts.join("/")),
        module,
        depth,
    }
}

/// The top-level modules of `src/`: each `src/NAME.rs` (but the crate roots) and each folder.
fn modules(src: &Path) -> BTreeSet<String> {
    std::fs::read_dir(src)
        .expect("src/ reads")
        .filter_map(|e| {
            let path = e.expect("a directory entry").path();
            let name = path.file_name()?.to_string_lossy().into_owned();
            if path.is_dir() {
                Some(name)
            } else {
                let stem = name.strip_suffix(".rs")?;
                (stem != "lib" && stem != "main").then(|| stem.to_string())
            }
        })
        .collect()
}

// ----- reading a file ----------------------------------------------------------------------

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// `src` with comments, string and character literals blanked out (newlines kept, so that
/// positions keep their line).
fn strip_comments_and_strings(src: &str) -> Vec<char> {
    let s: Vec<char> = src.chars().collect();
    let mut out = s.clone();
    let blank = |out: &mut Vec<char>, from: usize, to: usize| {
        for c in &mut out[from..to] {
            if *c != '\n' {
                *c = ' ';
            }
        }
    };
    let mut i = 0;
    while i < s.len() {
        let at = |k: usize| s.get(k).copied().unwrap_or('\0');
        let start = i;
        if at(i) == '/' && at(i + 1) == '/' {
            while i < s.len() && s[i] != '\n' {
                i += 1;
            }
            blank(&mut out, start, i);
        } else if at(i) == '/' && at(i + 1) == '*' {
            let mut depth = 0;
            while i < s.len() {
                if at(i) == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if at(i) == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            blank(&mut out, start, i);
        } else if at(i) == 'r'
            && (i == 0
                || !is_ident(at(i - 1))
                || (at(i - 1) == 'b' && (i < 2 || !is_ident(at(i - 2)))))
            && (at(i + 1) == '"'
                || (at(i + 1) == '#' && {
                    let mut k = i + 1;
                    while at(k) == '#' {
                        k += 1;
                    }
                    at(k) == '"'
                }))
        {
            // A raw string: r"…", r#"…"#, br"…".
            let mut hashes = 0;
            i += 1;
            while at(i) == '#' {
                hashes += 1;
                i += 1;
            }
            i += 1;
            loop {
                if i >= s.len() {
                    break;
                }
                if s[i] == '"' && (1..=hashes).all(|h| at(i + h) == '#') {
                    i += 1 + hashes;
                    break;
                }
                i += 1;
            }
            blank(&mut out, start, i);
        } else if at(i) == '"' {
            i += 1;
            while i < s.len() && s[i] != '"' {
                i += if s[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            blank(&mut out, start, i.min(s.len()));
        } else if at(i) == '\'' && (at(i + 1) == '\\' || at(i + 2) == '\'') {
            // A character literal ('x', '\n', '\'', '\u{…}'); a lifetime ('a) has no
            // closing quote.
            i += if at(i + 1) == '\\' { 3 } else { 2 };
            while i < s.len() && s[i] != '\'' {
                i += 1;
            }
            i += 1;
            blank(&mut out, start, i.min(s.len()));
        } else {
            i += 1;
        }
    }
    out
}

/// The end of the item that starts at `i` (just past its `;`, or past the `}` that closes
/// its body).
fn item_end(s: &[char], mut i: usize) -> usize {
    let mut depth = 0usize;
    while i < s.len() {
        match s[i] {
            '(' | '[' | '{' => depth += 1,
            ')' | ']' => depth = depth.saturating_sub(1),
            '}' => {
                depth = depth.saturating_sub(1);
                if depth == 0 {
                    return i + 1;
                }
            }
            ';' if depth == 0 => return i + 1,
            _ => {}
        }
        i += 1;
    }
    s.len()
}

/// Blanks out every item under `#[cfg(test)]` (the test modules, test-only imports and
/// functions), keeping newlines.
fn strip_test_items(s: &mut [char]) {
    let attr: Vec<char> = "#[cfg(test)]".chars().collect();
    let mut i = 0;
    while i + attr.len() <= s.len() {
        if s[i..i + attr.len()] != attr[..] {
            i += 1;
            continue;
        }
        let end = item_end(s, i + attr.len());
        for c in &mut s[i..end] {
            if *c != '\n' {
                *c = ' ';
            }
        }
        i = end;
    }
}

/// One path into the crate, as written.
#[derive(Debug, Clone, PartialEq)]
struct CratePath {
    /// The segments, from `crate`, `super` or `baclns_codegen` on (`self` left out).
    segments: Vec<String>,
    /// The 1-based line of its first segment after the prefix.
    line: usize,
    /// How many inline (non-test) modules of the file enclose it.
    inline_depth: usize,
}

/// Reads the use tree or path that starts at `i`: `a::b`, `a::{b, c::d}`, `a::*`, and moves
/// `i` past it. Returns each leaf path as its segments, each with its position.
fn parse_tree(s: &[char], i: &mut usize) -> Vec<Vec<(usize, String)>> {
    let skip_ws = |i: &mut usize| {
        while *i < s.len() && s[*i].is_whitespace() {
            *i += 1;
        }
    };
    skip_ws(i);
    if *i < s.len() && s[*i] == '{' {
        *i += 1;
        let mut out = Vec::new();
        loop {
            skip_ws(i);
            if *i >= s.len() {
                return out;
            }
            if s[*i] == '}' {
                *i += 1;
                return out;
            }
            let before = *i;
            out.extend(parse_tree(s, i));
            // Past `as alias` to the next branch.
            while *i < s.len() && s[*i] != ',' && s[*i] != '}' {
                *i += 1;
            }
            if *i < s.len() && s[*i] == ',' {
                *i += 1;
            }
            if *i == before {
                *i += 1;
            }
        }
    }
    let start = *i;
    if *i < s.len() && s[*i] == '*' {
        *i += 1;
        return vec![vec![(start, "*".to_string())]];
    }
    while *i < s.len() && is_ident(s[*i]) {
        *i += 1;
    }
    if *i == start {
        return vec![Vec::new()];
    }
    let ident: String = s[start..*i].iter().collect();
    let after = *i;
    skip_ws(i);
    if *i + 1 < s.len() && s[*i] == ':' && s[*i + 1] == ':' {
        *i += 2;
        let mut leaves = parse_tree(s, i);
        for leaf in &mut leaves {
            leaf.insert(0, (start, ident.clone()));
        }
        leaves
    } else {
        *i = after;
        vec![vec![(start, ident)]]
    }
}

/// Every path into the crate in the (stripped) text `s`.
fn crate_paths(s: &[char]) -> Vec<CratePath> {
    let line_of = |pos: usize| 1 + s[..pos].iter().filter(|&&c| c == '\n').count();
    let mut out = Vec::new();
    // The brace depths at which the enclosing inline modules opened.
    let mut inline: Vec<usize> = Vec::new();
    let mut depth = 0usize;
    let mut i = 0;
    while i < s.len() {
        match s[i] {
            '{' => {
                depth += 1;
                i += 1;
                continue;
            }
            '}' => {
                depth = depth.saturating_sub(1);
                if inline.last() == Some(&depth) {
                    inline.pop();
                }
                i += 1;
                continue;
            }
            c if !is_ident(c) => {
                i += 1;
                continue;
            }
            _ => {}
        }
        // A word: `mod name {` opens an inline module; `crate::`, `super::` and
        // `baclns_codegen::` start a path.
        let start = i;
        while i < s.len() && is_ident(s[i]) {
            i += 1;
        }
        let word: String = s[start..i].iter().collect();
        let preceded_by_ident = start > 0 && is_ident(s[start - 1]);
        if preceded_by_ident {
            continue;
        }
        if word == "mod" {
            let mut k = i;
            while k < s.len() && s[k].is_whitespace() {
                k += 1;
            }
            while k < s.len() && is_ident(s[k]) {
                k += 1;
            }
            while k < s.len() && s[k].is_whitespace() {
                k += 1;
            }
            if k < s.len() && s[k] == '{' {
                inline.push(depth);
            }
            continue;
        }
        if !matches!(word.as_str(), "crate" | "super" | "baclns_codegen") {
            continue;
        }
        let mut k = i;
        while k < s.len() && s[k].is_whitespace() {
            k += 1;
        }
        if !(k + 1 < s.len() && s[k] == ':' && s[k + 1] == ':') {
            continue;
        }
        let mut j = start;
        for leaf in parse_tree(s, &mut j) {
            let leaf: Vec<(usize, String)> =
                leaf.into_iter().filter(|(_, x)| x != "self").collect();
            // The line of the first segment after the prefix (a group spans lines).
            let pos = leaf.get(1).or(leaf.first()).map_or(start, |(p, _)| *p);
            out.push(CratePath {
                segments: leaf.into_iter().map(|(_, x)| x).collect(),
                line: line_of(pos),
                inline_depth: inline.len(),
            });
        }
        i = j.max(i);
    }
    out
}

/// The top-level module a path names, seen from `file`: the module after `crate::` (after
/// `internal::` for the hidden re-exports), `lib` for an item of the crate root, the file's
/// own module for a `super::` that stays inside it. `None` for paths that name nothing in
/// `src/` (a `crate::` of `main.rs`'s own crate).
fn target(file: &SourceFile, path: &CratePath, modules: &BTreeSet<String>) -> Option<String> {
    let segs = &path.segments;
    let from_root = |rest: &[String]| -> String {
        match rest {
            [first, second, ..] if first == "internal" && modules.contains(second) => {
                second.clone()
            }
            [first, ..] if modules.contains(first) => first.clone(),
            _ => ROOT.to_string(),
        }
    };
    let in_main = file.module == "main";
    match segs.first().map(String::as_str) {
        Some("baclns_codegen") => Some(from_root(&segs[1..])),
        Some("crate") if in_main => None,
        Some("crate") => Some(from_root(&segs[1..])),
        Some("super") => {
            let ups = segs.iter().take_while(|s| *s == "super").count();
            let depth = file.depth + path.inline_depth;
            if ups < depth {
                Some(file.module.clone())
            } else if in_main {
                None
            } else {
                Some(from_root(&segs[ups..]))
            }
        }
        _ => None,
    }
}

/// An import that breaks a rule.
struct Violation {
    file: String,
    line: usize,
    from: String,
    to: String,
    path: String,
    rule: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}:{}: `{}` imports `{}` ({}), against: {}",
            self.file, self.line, self.from, self.to, self.path, self.rule
        )
    }
}

/// Every import of the files of `src` that breaks one of `rules`.
fn violations(src: &Path, rules: &[Rule]) -> Vec<Violation> {
    let modules = modules(src);
    let mut out = Vec::new();
    for path in rust_files(src) {
        let file = source_file(&path);
        let text = std::fs::read_to_string(&path).expect("a source file reads");
        let mut code = strip_comments_and_strings(&text);
        strip_test_items(&mut code);
        for p in crate_paths(&code) {
            let Some(to) = target(&file, &p, &modules) else {
                continue;
            };
            if to == file.module {
                continue;
            }
            for rule in rules.iter().filter(|r| r.forbids(&file.module, &to)) {
                out.push(Violation {
                    file: file.name.clone(),
                    line: p.line,
                    from: file.module.clone(),
                    to: to.clone(),
                    path: p.segments.join("::"),
                    rule: rule.text.clone(),
                });
            }
        }
    }
    out
}

#[test]
fn no_module_imports_across_a_dependency_rule() {
    let doc_path = root().join("docs/architecture.md");
    let doc = std::fs::read_to_string(&doc_path).expect("docs/architecture.md reads");
    let rules = parse_rules(&doc).unwrap_or_else(|e| panic!("docs/architecture.md: {e}"));
    assert!(
        rules.len() >= 10,
        "docs/architecture.md: only {} dependency rules",
        rules.len()
    );
    let src = root().join("src");
    let mut existing = modules(&src);
    existing.insert(ROOT.to_string());
    existing.insert("main".to_string());
    let (active, skipped): (Vec<Rule>, Vec<Rule>) = rules
        .into_iter()
        .partition(|r| existing.contains(&r.subject));
    for rule in &skipped {
        eprintln!(
            "skipped (there is no module `{}` yet): {}",
            rule.subject, rule.text
        );
    }
    let found = violations(&src, &active);
    let problems: Vec<String> = found.iter().map(|v| v.to_string()).collect();
    assert!(
        problems.is_empty(),
        "the dependency rules of docs/architecture.md:\n{}",
        problems.join("\n")
    );
}

// ----- the reader itself -------------------------------------------------------------------

/// The segments and lines of the crate paths of `src`, with test items and comments out.
fn paths_of(src: &str) -> Vec<(String, usize)> {
    let mut code = strip_comments_and_strings(src);
    strip_test_items(&mut code);
    crate_paths(&code)
        .into_iter()
        .map(|p| (p.segments.join("::"), p.line))
        .collect()
}

#[test]
fn the_reader_finds_grouped_nested_and_inline_paths() {
    let src = r##"use crate::{write,
    config::{Derived, spec as s},
    design::{self, Law}};
use super::super::file::Number; // crate::not_this
fn f() -> crate::error::Result<()> { let _ = "crate::nor_this"; let c = '{'; let q = '\''; let r = r#"crate::x"#; g::<'a>(); crate::sim::run() }
/* crate::nor /* nested */ crate::this */
#[cfg(test)]
mod tests {
    use crate::codegen::Target;
}
#[cfg(test)]
use crate::program::Tape;
pub(crate) fn h() {}
"##;
    assert_eq!(
        paths_of(src),
        vec![
            ("crate::write".to_string(), 1),
            ("crate::config::Derived".to_string(), 2),
            ("crate::config::spec".to_string(), 2),
            ("crate::design".to_string(), 3),
            ("crate::design::Law".to_string(), 3),
            ("super::super::file::Number".to_string(), 4),
            ("crate::error::Result".to_string(), 5),
            ("crate::sim::run".to_string(), 5),
        ]
    );
}

#[test]
fn super_paths_resolve_from_the_files_place() {
    let modules: BTreeSet<String> = ["system", "design", "error"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let file = SourceFile {
        name: "src/system/validate/adaptive.rs".to_string(),
        module: "system".to_string(),
        depth: 3,
    };
    let path = |segs: &[&str], inline_depth: usize| CratePath {
        segments: segs.iter().map(|s| s.to_string()).collect(),
        line: 1,
        inline_depth,
    };
    let to = |p: &CratePath| target(&file, p, &modules);
    assert_eq!(
        to(&path(&["super", "super", "Method"], 0)),
        Some("system".into())
    );
    assert_eq!(
        to(&path(&["super", "super", "super", "design", "Law"], 0)),
        Some("design".into())
    );
    assert_eq!(
        to(&path(&["super", "super", "super", "super", "Error"], 1)),
        Some("lib".into())
    );
    assert_eq!(to(&path(&["crate", "Error"], 0)), Some("lib".into()));
    assert_eq!(
        to(&path(&["crate", "internal", "design", "Law"], 0)),
        Some("design".into())
    );
}

#[test]
fn rules_read_in_their_three_forms() {
    let doc = "# A\n\n## Dependency rules\n\nSome prose.\n\n\
               - `expr` imports only `error`: the algebra\n  knows nothing else.\n\
               - `design` never imports `codegen`, `sim` nor `lib`: why.\n\
               - only `lib`, `main` import `cli`: why.\n\n## Next\n\n- not a rule\n";
    let rules = parse_rules(doc).unwrap();
    assert_eq!(rules.len(), 3);
    assert_eq!(rules[0].kind, Kind::ImportsOnly(vec!["error".into()]));
    assert!(rules[0].text.ends_with("knows nothing else."));
    assert_eq!(
        rules[1].kind,
        Kind::NeverImports(vec!["codegen".into(), "sim".into(), "lib".into()])
    );
    assert_eq!(rules[2].subject, "cli");
    assert!(rules[2].forbids("config", "cli"));
    assert!(!rules[2].forbids("main", "cli"));
    assert!(rules[0].forbids("expr", "system"));
    assert!(!rules[0].forbids("expr", "error"));
    assert!(parse_rule("`a` likes `b`: why").is_err());
    assert!(parse_rule("`a` imports only `b`").is_err());
}
