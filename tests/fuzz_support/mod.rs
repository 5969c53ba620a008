//! The code paths the fuzz targets drive (`fuzz/fuzz_targets/*.rs`), shared with
//! `tests/pipeline_fuzz_regressions.rs` so that every input the fuzzers found interesting
//! runs through exactly the same checks in the normal test suite.
//!
//! A check either returns (the input was handled: accepted, or rejected with an input
//! error) or panics, which libFuzzer reports as a crash and the regression test as a
//! failure.

use std::path::Path;

use baclns_codegen::internal::codegen::{self, Options, Target};
use baclns_codegen::internal::design;
use baclns_codegen::internal::expr::print::{to_latex, to_string};
use baclns_codegen::internal::expr::Pool;
use baclns_codegen::internal::program::Construction;
use baclns_codegen::internal::report;
use baclns_codegen::internal::system::System;
use baclns_codegen::Error;

/// Term bound for the expansions tried on fuzzed expressions (small: the point is to run the
/// code, not to expand big inputs).
const FUZZ_MAX_TERMS: usize = 200;

/// Parses `data` as an expression (when it is UTF-8) and exercises what is built on the
/// parse: printing must parse back to the same node (the spec's round-trip rule), and
/// LaTeX, evaluation, differentiation, bounded expansion and the zero test must not panic.
pub fn parse_expr(data: &[u8]) {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let mut pool = Pool::new();
    let Ok(id) = pool.parse(src) else {
        return;
    };
    let printed = to_string(&pool, id);
    let back = pool
        .parse(&printed)
        .unwrap_or_else(|e| panic!("the printed form {printed:?} of {src:?} does not parse: {e}"));
    assert_eq!(
        back,
        id,
        "{src:?} prints as {printed:?}, which parses to {:?}",
        to_string(&pool, back)
    );
    let _ = to_latex(&pool, id);
    let env: Vec<f64> = (0..pool.symbol_count())
        .map(|i| 0.3 + 0.1 * i as f64)
        .collect();
    let _ = pool.eval(id, &env);
    for s in pool.free_symbols(id) {
        let _ = pool.diff(id, s);
    }
    let _ = pool.expand_bounded(id, FUZZ_MAX_TERMS);
    let _ = pool.decide_zero(id, FUZZ_MAX_TERMS);
}

/// Loads `data` as a system file (when it is UTF-8), derives its law, prints it in every
/// format and generates C code from it. Input errors are fine; an internal error (a law
/// that failed its own certificate) is a bug and panics.
pub fn load_and_derive(data: &[u8]) {
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut sys) = System::from_str(src, Path::new("fuzz.toml")) else {
        return;
    };
    let law = match design::derive(&mut sys) {
        Ok(law) => law,
        Err(Error::Internal(msg)) => panic!("internal error on a valid system: {msg}\n{src}"),
        Err(_) => return,
    };
    let _ = report::law_text(&sys, &law);
    let _ = report::law_latex(&sys, &law);
    let _ = report::law_json(&sys, &law);
    let _ = report::check_summary(&sys, &law);
    let derived = baclns_codegen::internal::Derived { sys, law };
    let lowered = derived
        .lower(Construction::Auto)
        .unwrap_or_else(|e| panic!("a certified law failed to lower: {e}\n{src}"));
    if let Err(e) = codegen::generate(&lowered, &derived.header(), Target::C, &Options::default()) {
        // The embedded templates and a validated law leave nothing to reject.
        panic!("C generation failed for a certified law: {e}\n{src}");
    }
}

// ----- generate_all ------------------------------------------------------------------------

/// The parts of a `generate_all` input, separated by NUL bytes (which no name, description
/// or file name can hold): the system name, the description (none when empty), the file
/// name (any bytes; `/` separates folders), the two state names, then up to
/// [`MAX_FUZZ_PARAMETERS`] parameter names. Missing parts take the defaults of
/// [`DEFAULT_PARTS`], so short inputs still describe a system that derives.
const DEFAULT_PARTS: [&[u8]; 5] = [b"fuzzsys", b"", b"fuzz.toml", b"x1", b"x2"];

/// At most this many parameters (the dynamics use each once).
const MAX_FUZZ_PARAMETERS: usize = 4;

/// The system a `generate_all` input describes.
#[derive(Debug, Clone)]
pub struct FuzzSystem {
    pub name: String,
    pub description: Option<String>,
    /// The file's path below the scratch folder, as raw bytes.
    pub file: Vec<u8>,
    pub states: [String; 2],
    pub parameters: Vec<String>,
}

impl FuzzSystem {
    /// Splits `data` into the parts listed at [`DEFAULT_PARTS`].
    pub fn from_bytes(data: &[u8]) -> FuzzSystem {
        let parts: Vec<&[u8]> = data.split(|&b| b == 0).collect();
        let part = |i: usize| -> &[u8] { parts.get(i).copied().unwrap_or(DEFAULT_PARTS[i]) };
        let text = |i: usize| String::from_utf8_lossy(part(i)).into_owned();
        let description = text(1);
        FuzzSystem {
            name: text(0),
            description: (!description.is_empty()).then_some(description),
            file: part(2).to_vec(),
            states: [text(3), text(4)],
            parameters: parts
                .iter()
                .skip(5)
                .take(MAX_FUZZ_PARAMETERS)
                .map(|p| String::from_utf8_lossy(p).into_owned())
                .collect(),
        }
    }

    /// The system file: the fuzzed names and description, and a fixed chain
    /// `s1' = s2`, `s2' = u + p1*sin(s1) + p2*s2 + …` that derives for any names.
    pub fn toml(&self) -> String {
        let [s1, s2] = &self.states;
        let mut t = format!("name = {}\n", toml_string(&self.name));
        if let Some(d) = &self.description {
            t.push_str(&format!("description = {}\n", toml_string(d)));
        }
        t.push_str(&format!(
            "states = [{}, {}]\ninput = \"u\"\n\n[parameters]\n",
            toml_string(s1),
            toml_string(s2)
        ));
        let mut rhs = String::from("u");
        for (i, p) in self.parameters.iter().enumerate() {
            t.push_str(&format!("{} = {}\n", toml_string(p), 1.0 + 0.5 * i as f64));
            let factor = [format!("sin({s1})"), s2.clone()][i % 2].clone();
            rhs.push_str(&format!(" + {p}*{factor}"));
        }
        t.push_str(&format!(
            "\n[dynamics]\n{} = {}\n{} = {}\n\n[controller]\ngains = [2.0, 3.0]\n",
            toml_string(s1),
            toml_string(s2),
            toml_string(s2),
            toml_string(&rhs)
        ));
        t
    }

    /// The file's path inside `dir`: `/` separates folders, a component holds any other
    /// byte (at most 200 of them), and `.`/`..`/empty components get a prefix.
    pub fn path_in(&self, dir: &Path) -> std::path::PathBuf {
        use std::os::unix::ffi::OsStrExt;
        let mut path = dir.to_path_buf();
        let components: Vec<&[u8]> = self.file.split(|&b| b == b'/').collect();
        let n = components.len().min(4);
        for c in components.iter().take(n) {
            let c = &c[..c.len().min(200)];
            let mut name = Vec::new();
            if c.is_empty() || c == b"." || c == b".." {
                name.extend_from_slice(b"f_");
            }
            name.extend_from_slice(c);
            path.push(std::ffi::OsStr::from_bytes(&name));
        }
        path
    }
}

/// `s` as a TOML basic string.
fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", u32::from(c))),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A scratch folder of its own for every call (the regression test runs in threads).
fn scratch_dir() -> std::path::PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "baclns-fuzz-generate-{}-{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch folder");
    dir
}

/// Every target's files for `file`, or the input error; derived once, as
/// `Config::generate` does for each target.
fn generate_every_target(file: &Path) -> Result<Vec<(Target, codegen::GeneratedFile)>, Error> {
    let derived = baclns_codegen::internal::Derived::load(file, None)?;
    let lowered = derived.lower(Construction::Auto)?;
    let header = derived.header();
    let mut files = Vec::new();
    for t in Target::ALL {
        let generated = codegen::generate(&lowered, &header, t, &Options::default())
            .unwrap_or_else(|e| panic!("{t} generation failed for a certified law: {e}"));
        files.extend(generated.into_iter().map(|f| (t, f)));
    }
    Ok(files)
}

/// Builds a system file from `data` ([`FuzzSystem`]), generates every target from it and
/// checks the output, returning the generated Python sources (for a real `compile()` in
/// the tests). An input the library refuses must be refused with [`Error::Invalid`] naming
/// the file; for one it accepts:
/// - no file holds a control character other than `\n`, nor U+2028/U+2029;
/// - outside comments, docstrings and string literals the code is the same as that of the
///   same system without a description and in a plain `fuzz.toml`: the description and
///   the path reach only comments and strings, and no line break of theirs survives (this
///   is stronger than looking for the description in code lines, which short descriptions
///   such as `l` match by chance, and also catches a wrapped one or a part of one);
/// - the Python files are well formed as far as a tokenizer-free look can tell;
/// - `package.xml` parses, with the package's name and the description;
/// - the ROS 2 parameter file parses, and its `ros__parameters` are exactly the system's
///   parameters (an rclcpp-owned name with a trailing `_`) and gains, in order.
pub fn generate_all_checked(data: &[u8]) -> Vec<(String, String)> {
    let sys = FuzzSystem::from_bytes(data);
    let dir = scratch_dir();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        check_system(&sys, &dir.join("fuzzed"), &dir.join("plain"))
    }));
    let _ = std::fs::remove_dir_all(&dir);
    match result {
        Ok(python) => python,
        Err(panic) => std::panic::resume_unwind(panic),
    }
}

/// [`generate_all_checked`] for the fuzz target (the regression test calls that itself).
#[allow(dead_code)]
pub fn generate_all(data: &[u8]) {
    let _ = generate_all_checked(data);
}

fn check_system(sys: &FuzzSystem, dir: &Path, plain_dir: &Path) -> Vec<(String, String)> {
    let src = sys.toml();
    let file = sys.path_in(dir);
    if let Some(parent) = file.parent() {
        if std::fs::create_dir_all(parent).is_err() {
            return Vec::new();
        }
    }
    // A file name the file system refuses (too long in all) is not the library's concern.
    if std::fs::write(&file, &src).is_err() {
        return Vec::new();
    }
    let files = match generate_every_target(&file) {
        Ok(files) => files,
        Err(Error::Invalid { location, .. }) => {
            assert_eq!(location.file, file, "the error names another file\n{src}");
            return Vec::new();
        }
        Err(e) => panic!("not an input error: {e}\n{src}"),
    };
    let plain = FuzzSystem {
        description: None,
        file: b"fuzz.toml".to_vec(),
        ..sys.clone()
    };
    let plain_file = plain.path_in(plain_dir);
    std::fs::create_dir_all(plain_file.parent().unwrap()).unwrap();
    std::fs::write(&plain_file, plain.toml()).unwrap();
    let plain_files = generate_every_target(&plain_file)
        .unwrap_or_else(|e| panic!("the system without its description fails: {e}\n{src}"));
    assert_eq!(files.len(), plain_files.len(), "{src}");

    let mut python = Vec::new();
    for ((t, f), (_, p)) in files.iter().zip(&plain_files) {
        let shown = format!("{t}: {}", f.path.display());
        assert_eq!(
            f.path, p.path,
            "{shown}: the file's name depends on the path\n{src}"
        );
        for c in f.contents.chars() {
            assert!(
                c == '\n' || !c.is_control() && !matches!(c, '\u{2028}' | '\u{2029}'),
                "{shown} holds {c:?}\n{src}"
            );
        }
        let ext = f.path.extension().and_then(|e| e.to_str()).unwrap_or("");
        let name = f.path.file_name().and_then(|e| e.to_str()).unwrap_or("");
        let lexer = match (ext, name) {
            ("c" | "h" | "hpp" | "cpp" | "rs", _) => Some(Lexer::CLike),
            ("py", _) => Some(Lexer::Python),
            ("m", _) => Some(Lexer::Matlab),
            ("yaml", _) | (_, "CMakeLists.txt") => Some(Lexer::Hash),
            _ => None,
        };
        if let Some(lexer) = lexer {
            let code = code_of(lexer, &f.contents)
                .unwrap_or_else(|e| panic!("{shown}: {e}\n{src}\n{}", f.contents));
            let plain_code = code_of(lexer, &p.contents).unwrap();
            if code != plain_code {
                let diff = code
                    .iter()
                    .zip(&plain_code)
                    .find(|(a, b)| a != b)
                    .map(|(a, b)| format!("`{a}` instead of `{b}`"))
                    .unwrap_or_else(|| "a different number of lines".into());
                panic!(
                    "{shown}: the description or the path reaches code: {diff}\n{src}\n{}",
                    f.contents
                );
            }
        }
        if ext == "py" {
            python.push((shown.clone(), f.contents.clone()));
        }
        if name == "package.xml" {
            check_package_xml(sys, f, &shown, &src);
        }
        if ext == "yaml" {
            check_parameter_file(sys, f, &shown, &src);
        }
    }
    python
}

/// How a language writes comments and strings, as far as the generated code uses them.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Lexer {
    /// `//` and `/* */` comments, `"` strings with `\` escapes (C, C++, Rust).
    CLike,
    /// `#` comments, `'`/`"` strings and `"""`/`'''` docstrings.
    Python,
    /// `%` comments, `'` strings (a `'` after a name or a closing bracket transposes).
    Matlab,
    /// `#` comments and `"` strings (YAML, CMake).
    Hash,
}

/// The code of `text` without comments and the contents of strings and docstrings: one
/// entry per line with code left, trimmed. An error for a string or comment left open,
/// and (Python) for brackets that do not balance.
fn code_of(lexer: Lexer, text: &str) -> Result<Vec<String>, String> {
    #[derive(PartialEq)]
    enum State {
        Code,
        Block,
        Str(char),
        Triple(char),
    }
    let mut state = State::Code;
    let mut lines = Vec::new();
    let mut depth: i64 = 0;
    for (no, line) in text.lines().enumerate() {
        let chars: Vec<char> = line.chars().collect();
        let mut code = String::new();
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            let next = chars.get(i + 1).copied();
            match state {
                State::Block => {
                    if c == '*' && next == Some('/') {
                        state = State::Code;
                        i += 1;
                    }
                }
                State::Str(q) => {
                    if c == '\\' && lexer != Lexer::Matlab {
                        i += 1;
                    } else if c == q {
                        if lexer == Lexer::Matlab && next == Some(q) {
                            i += 1;
                        } else {
                            state = State::Code;
                            code.push(q);
                        }
                    }
                }
                State::Triple(q) => {
                    if c == '\\' {
                        i += 1;
                    } else if c == q && next == Some(q) && chars.get(i + 2) == Some(&q) {
                        // (Only the opening quotes are kept: a docstring of one line and
                        // one of several then read the same.)
                        state = State::Code;
                        i += 2;
                    }
                }
                State::Code => {
                    let comment = match lexer {
                        Lexer::CLike => c == '/' && next == Some('/'),
                        Lexer::Python | Lexer::Hash => c == '#',
                        Lexer::Matlab => c == '%',
                    };
                    if comment {
                        break;
                    }
                    if lexer == Lexer::CLike && c == '/' && next == Some('*') {
                        state = State::Block;
                        i += 2;
                        continue;
                    }
                    let quote = match lexer {
                        Lexer::CLike | Lexer::Hash => c == '"',
                        Lexer::Python => c == '"' || c == '\'',
                        Lexer::Matlab => {
                            c == '\''
                                && !code
                                    .chars()
                                    .last()
                                    .is_some_and(|p| p.is_alphanumeric() || "_)]}'.".contains(p))
                        }
                    };
                    if quote {
                        if lexer == Lexer::Python && next == Some(c) && chars.get(i + 2) == Some(&c)
                        {
                            state = State::Triple(c);
                            code.push_str("\"\"\"");
                            i += 3;
                            continue;
                        }
                        state = State::Str(c);
                        code.push(c);
                    } else {
                        if lexer == Lexer::Python {
                            match c {
                                '(' | '[' | '{' => depth += 1,
                                ')' | ']' | '}' => depth -= 1,
                                _ => {}
                            }
                            if depth < 0 {
                                return Err(format!("line {}: an unopened bracket", no + 1));
                            }
                        }
                        code.push(c);
                    }
                }
            }
            i += 1;
        }
        if let State::Str(_) = state {
            return Err(format!("line {}: a string left open", no + 1));
        }
        if lexer == Lexer::Python && state == State::Code && depth == 0 {
            let indent = line.len() - line.trim_start().len();
            if !code.trim().is_empty() && (indent % 4 != 0 || line.starts_with('\t')) {
                return Err(format!("line {}: indented by {indent}", no + 1));
            }
        }
        let code = code.trim();
        if !code.is_empty() {
            lines.push(code.to_string());
        }
    }
    match state {
        State::Code if depth == 0 => Ok(lines),
        State::Code => Err("brackets left open".into()),
        _ => Err("a comment or string left open at the end".into()),
    }
}

/// `package.xml` parses, names the package and holds the description.
fn check_package_xml(sys: &FuzzSystem, f: &codegen::GeneratedFile, shown: &str, src: &str) {
    let doc = roxmltree::Document::parse(&f.contents)
        .unwrap_or_else(|e| panic!("{shown} does not parse: {e}\n{src}\n{}", f.contents));
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "package", "{shown}\n{src}");
    let child = |tag: &str| {
        root.children()
            .find(|n| n.has_tag_name(tag))
            .and_then(|n| n.text())
            .unwrap_or_default()
            .to_string()
    };
    let package = f.path.iter().next().unwrap().to_str().unwrap();
    assert_eq!(child("name"), package, "{shown}\n{src}");
    if let Some(d) = &sys.description {
        let words: Vec<&str> = d.split_whitespace().collect();
        let text = child("description");
        assert!(
            text.split_whitespace()
                .collect::<Vec<_>>()
                .ends_with(&words)
                || d.trim_end().ends_with('\\'),
            "{shown}: the description `{text}` does not end with `{d}`\n{src}"
        );
    }
}

/// Parameters rclcpp declares on every node itself.
const RCLCPP_PARAMETERS: &[&str] = &["use_sim_time", "start_type_description_service"];

/// The parameter file parses and declares exactly the parameters and gains, in order.
fn check_parameter_file(sys: &FuzzSystem, f: &codegen::GeneratedFile, shown: &str, src: &str) {
    use yaml_rust2::{Yaml, YamlLoader};
    let docs = YamlLoader::load_from_str(&f.contents)
        .unwrap_or_else(|e| panic!("{shown} does not parse: {e}\n{src}\n{}", f.contents));
    assert_eq!(docs.len(), 1, "{shown}: one document\n{src}");
    let Yaml::Hash(top) = &docs[0] else {
        panic!("{shown}: not a mapping\n{src}\n{}", f.contents)
    };
    assert_eq!(top.len(), 1, "{shown}: one node\n{src}");
    let (_, node) = top.iter().next().unwrap();
    let Yaml::Hash(params) = &node["ros__parameters"] else {
        panic!("{shown}: no ros__parameters\n{src}\n{}", f.contents)
    };
    let keys: Vec<String> = params
        .iter()
        .map(|(k, v)| {
            assert!(matches!(v, Yaml::Real(_)), "{shown}: {k:?} is {v:?}\n{src}");
            k.as_str()
                .unwrap_or_else(|| panic!("{shown}: the key {k:?} is not a string\n{src}"))
                .to_string()
        })
        .collect();
    // A duplicate key would have been merged: the count catches it.
    let declared = f
        .contents
        .lines()
        .filter(|l| l.starts_with("    \""))
        .count();
    assert_eq!(
        declared,
        keys.len(),
        "{shown}: a parameter is declared twice\n{src}\n{}",
        f.contents
    );
    let expected = sys.parameters.len() + 2;
    assert_eq!(keys.len(), expected, "{shown}: {keys:?}\n{src}");
    for (key, p) in keys.iter().zip(&sys.parameters) {
        if RCLCPP_PARAMETERS.contains(&p.as_str()) {
            assert!(
                key.starts_with(p.as_str())
                    && key.len() > p.len()
                    && key[p.len()..].bytes().all(|b| b == b'_'),
                "{shown}: rclcpp's own {p} is declared as {key}\n{src}"
            );
        } else {
            assert_eq!(key, p, "{shown}: {keys:?}\n{src}");
        }
    }
    assert_eq!(
        keys[sys.parameters.len()..],
        ["k1", "k2"],
        "{shown}: {keys:?}\n{src}"
    );
}
