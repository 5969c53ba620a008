//! Identifier sanitising for every target.
//!
//! A system-file name is any `[A-Za-z_][A-Za-z0-9_]*`, so it can be a keyword of a target
//! language (`int`, `lambda`, `end`, `fn`), a function the generated code calls (`sin`,
//! `math`, `pow`), a name the generated code itself uses (`x`, `p`, `u`, `dx`, `_tmp0`),
//! or start with an underscore where the target forbids or reserves that. Such a name gets
//! a trailing underscore (`int` → `int_`, repeated until unique); a name that may not start
//! with an underscore gets a `v` in front (`_a` → `v_a` in MATLAB). Every other name is
//! kept exactly, so generated code reads like the system file.

use std::collections::HashSet;

use super::Target;

/// How one target turns user names into identifiers (an entry of the backend table).
#[derive(Clone, Copy, Debug)]
pub(super) struct Rules {
    /// The target's keywords and the names its generated code calls, in lists.
    pub(super) keywords: &'static [&'static [&'static str]],
    /// Whether `_X…` and `__…` are reserved (C and C++).
    pub(super) reserve_c_prefixes: bool,
    /// Whether an identifier may start with `_` (not in MATLAB).
    pub(super) leading_underscore: bool,
}

/// Names every target's generated code uses for itself: arguments, locals, helpers.
const GENERATED: &[&str] = &[
    "x", "p", "u", "t", "yr", "dx", "N", "Params", "PARAMS", "control", "dynamics", "sign",
];

pub(super) const C_KEYWORDS: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
    "bool",
    "true",
    "false",
    "NULL",
];

/// C++ keywords beyond C's (for the ROS 2 header and node).
pub(super) const CPP_KEYWORDS: &[&str] = &[
    "alignas",
    "alignof",
    "and",
    "and_eq",
    "asm",
    "bitand",
    "bitor",
    "catch",
    "char16_t",
    "char32_t",
    "class",
    "compl",
    "concept",
    "consteval",
    "constexpr",
    "constinit",
    "const_cast",
    "co_await",
    "co_return",
    "co_yield",
    "decltype",
    "delete",
    "dynamic_cast",
    "explicit",
    "export",
    "friend",
    "mutable",
    "namespace",
    "new",
    "noexcept",
    "not",
    "not_eq",
    "nullptr",
    "operator",
    "or",
    "or_eq",
    "private",
    "protected",
    "public",
    "reinterpret_cast",
    "requires",
    "static_assert",
    "static_cast",
    "template",
    "this",
    "thread_local",
    "throw",
    "try",
    "typeid",
    "typename",
    "using",
    "virtual",
    "wchar_t",
    "xor",
    "xor_eq",
    "std",
    "rclcpp",
    "Params",
    "PARAMS_DEFAULT",
];

/// `<math.h>` names the C output calls, and macros it may use.
pub(super) const C_MATH: &[&str] = &[
    "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "exp", "log", "fabs",
    "sqrt", "atan2", "fmin", "fmax", "pow", "sinf", "cosf", "tanf", "asinf", "acosf", "atanf",
    "sinhf", "coshf", "tanhf", "expf", "logf", "fabsf", "sqrtf", "atan2f", "fminf", "fmaxf",
    "powf", "INFINITY", "NAN", "HUGE_VAL",
];

pub(super) const RUST_KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "Self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen", "union", "f32",
    "f64", "core", "std", "libm", "Default", "NOMINAL",
];

pub(super) const PYTHON_KEYWORDS: &[&str] = &[
    "False", "None", "True", "and", "as", "assert", "async", "await", "break", "class", "continue",
    "def", "del", "elif", "else", "except", "finally", "for", "from", "global", "if", "import",
    "in", "is", "lambda", "nonlocal", "not", "or", "pass", "raise", "return", "try", "while",
    "with", "yield", "math", "abs", "min", "max", "float", "list", "print", "_sign",
];

pub(super) const MATLAB_KEYWORDS: &[&str] = &[
    "break",
    "case",
    "catch",
    "classdef",
    "continue",
    "else",
    "elseif",
    "end",
    "for",
    "function",
    "global",
    "if",
    "otherwise",
    "parfor",
    "persistent",
    "return",
    "spmd",
    "switch",
    "try",
    "while",
    "unwind_protect",
    "unwind_protect_cleanup",
    "end_try_catch",
    "endfunction",
    "endif",
    "endwhile",
    "endfor",
    "do",
    "until",
    // functions the generated code calls, and common constants
    "sin",
    "cos",
    "tan",
    "asin",
    "acos",
    "atan",
    "sinh",
    "cosh",
    "tanh",
    "exp",
    "log",
    "abs",
    "sign",
    "sqrt",
    "atan2",
    "min",
    "max",
    "power",
    "zeros",
    "struct",
    "nargin",
    "pi",
    "e",
    "i",
    "j",
    "Inf",
    "NaN",
    "eps",
    "true",
    "false",
];

/// The keywords and reserved names of a target (generated names excluded).
pub fn keywords(target: Target) -> Vec<&'static str> {
    target.backend().ident.keywords.concat()
}

/// Whether `name` is reserved in `target`: a keyword, a called function, a generated name
/// (including the temporaries `_tmpK` / `tmpK`), or an identifier the language reserves.
pub fn is_reserved(target: Target, name: &str) -> bool {
    let rules = target.backend().ident;
    if rules.keywords.iter().any(|list| list.contains(&name)) || GENERATED.contains(&name) {
        return true;
    }
    let tmp = name
        .strip_prefix("_tmp")
        .or_else(|| name.strip_prefix("tmp"));
    if tmp.is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit())) {
        return true;
    }
    rules.reserve_c_prefixes && reserved_c_prefix(name)
}

fn reserved_c_prefix(name: &str) -> bool {
    let b = name.as_bytes();
    b.len() > 1 && b[0] == b'_' && (b[1] == b'_' || b[1].is_ascii_uppercase())
}

/// The spelling of `name` in `target`, ignoring collisions with other user names.
pub fn sanitize(target: Target, name: &str) -> String {
    let rules = target.backend().ident;
    let mut s = name.to_string();
    if !rules.leading_underscore && s.starts_with('_') {
        s.insert(0, 'v');
    }
    if rules.reserve_c_prefixes && reserved_c_prefix(&s) {
        s.insert(0, 'v');
    }
    while is_reserved(target, &s) {
        s.push('_');
    }
    s
}

/// The name of the Python module generated for system `name`: its [`sanitize`]d spelling,
/// with `_` appended while that is a standard-library module. A `math.py` or `random.py`
/// next to the user's code would shadow the standard module (the generated code itself
/// imports `math`), so such a system gets `math_.py`, as keywords get `lambda_`.
///
/// # Examples
/// ```
/// use baclns_codegen::internal::codegen::ident::python_module;
///
/// assert_eq!(python_module("pendulum"), "pendulum");
/// assert_eq!(python_module("random"), "random_");
/// assert_eq!(python_module("class"), "class_");
/// ```
pub fn python_module(name: &str) -> String {
    let mut s = sanitize(Target::Python, name);
    while PYTHON_STDLIB_MODULES.binary_search(&s.as_str()).is_ok() {
        s.push('_');
    }
    s
}

/// The public top-level modules of CPython's standard library (`sys.stdlib_module_names`
/// of Python 3.11 without the `_private` ones), sorted for binary search.
const PYTHON_STDLIB_MODULES: &[&str] = &[
    "abc",
    "aifc",
    "antigravity",
    "argparse",
    "array",
    "ast",
    "asynchat",
    "asyncio",
    "asyncore",
    "atexit",
    "audioop",
    "base64",
    "bdb",
    "binascii",
    "bisect",
    "builtins",
    "bz2",
    "cProfile",
    "calendar",
    "cgi",
    "cgitb",
    "chunk",
    "cmath",
    "cmd",
    "code",
    "codecs",
    "codeop",
    "collections",
    "colorsys",
    "compileall",
    "concurrent",
    "configparser",
    "contextlib",
    "contextvars",
    "copy",
    "copyreg",
    "crypt",
    "csv",
    "ctypes",
    "curses",
    "dataclasses",
    "datetime",
    "dbm",
    "decimal",
    "difflib",
    "dis",
    "distutils",
    "doctest",
    "email",
    "encodings",
    "ensurepip",
    "enum",
    "errno",
    "faulthandler",
    "fcntl",
    "filecmp",
    "fileinput",
    "fnmatch",
    "fractions",
    "ftplib",
    "functools",
    "gc",
    "genericpath",
    "getopt",
    "getpass",
    "gettext",
    "glob",
    "graphlib",
    "grp",
    "gzip",
    "hashlib",
    "heapq",
    "hmac",
    "html",
    "http",
    "idlelib",
    "imaplib",
    "imghdr",
    "imp",
    "importlib",
    "inspect",
    "io",
    "ipaddress",
    "itertools",
    "json",
    "keyword",
    "lib2to3",
    "linecache",
    "locale",
    "logging",
    "lzma",
    "mailbox",
    "mailcap",
    "marshal",
    "math",
    "mimetypes",
    "mmap",
    "modulefinder",
    "msilib",
    "msvcrt",
    "multiprocessing",
    "netrc",
    "nis",
    "nntplib",
    "nt",
    "ntpath",
    "nturl2path",
    "numbers",
    "opcode",
    "operator",
    "optparse",
    "os",
    "ossaudiodev",
    "pathlib",
    "pdb",
    "pickle",
    "pickletools",
    "pipes",
    "pkgutil",
    "platform",
    "plistlib",
    "poplib",
    "posix",
    "posixpath",
    "pprint",
    "profile",
    "pstats",
    "pty",
    "pwd",
    "py_compile",
    "pyclbr",
    "pydoc",
    "pydoc_data",
    "pyexpat",
    "queue",
    "quopri",
    "random",
    "re",
    "readline",
    "reprlib",
    "resource",
    "rlcompleter",
    "runpy",
    "sched",
    "secrets",
    "select",
    "selectors",
    "shelve",
    "shlex",
    "shutil",
    "signal",
    "site",
    "smtpd",
    "smtplib",
    "sndhdr",
    "socket",
    "socketserver",
    "spwd",
    "sqlite3",
    "sre_compile",
    "sre_constants",
    "sre_parse",
    "ssl",
    "stat",
    "statistics",
    "string",
    "stringprep",
    "struct",
    "subprocess",
    "sunau",
    "symtable",
    "sys",
    "sysconfig",
    "syslog",
    "tabnanny",
    "tarfile",
    "telnetlib",
    "tempfile",
    "termios",
    "textwrap",
    "this",
    "threading",
    "time",
    "timeit",
    "tkinter",
    "token",
    "tokenize",
    "tomllib",
    "trace",
    "traceback",
    "tracemalloc",
    "tty",
    "turtle",
    "turtledemo",
    "types",
    "typing",
    "unicodedata",
    "unittest",
    "urllib",
    "uu",
    "uuid",
    "venv",
    "warnings",
    "wave",
    "weakref",
    "webbrowser",
    "winreg",
    "winsound",
    "wsgiref",
    "xdrlib",
    "xml",
    "xmlrpc",
    "zipapp",
    "zipfile",
    "zipimport",
    "zlib",
    "zoneinfo",
];

/// Gives every user name of one scope a distinct, valid spelling in a target.
///
/// # Examples
/// ```
/// use baclns_codegen::internal::codegen::ident::Namer;
/// use baclns_codegen::Target;
///
/// let mut n = Namer::new(Target::Python);
/// assert_eq!(n.name("theta"), "theta");
/// assert_eq!(n.name("lambda"), "lambda_");
/// assert_eq!(n.name("lambda_"), "lambda__");
/// ```
#[derive(Debug, Clone)]
pub struct Namer {
    target: Target,
    /// A set, not a list: a file may have many thousands of parameters.
    taken: HashSet<String>,
}

impl Namer {
    /// A namer with no name taken yet.
    pub fn new(target: Target) -> Namer {
        Namer {
            target,
            taken: HashSet::new(),
        }
    }

    /// The spelling of `name`: sanitised, then suffixed with `_` until no name given out
    /// before has it.
    pub fn name(&mut self, name: &str) -> String {
        let mut s = sanitize(self.target, name);
        while self.taken.contains(&s) || is_reserved(self.target, &s) {
            s.push('_');
        }
        self.taken.insert(s.clone());
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keywords_get_an_underscore() {
        assert_eq!(sanitize(Target::C, "int"), "int_");
        assert_eq!(sanitize(Target::C, "sin"), "sin_");
        assert_eq!(sanitize(Target::Rust, "fn"), "fn_");
        assert_eq!(sanitize(Target::Rust, "self"), "self_");
        assert_eq!(sanitize(Target::Python, "lambda"), "lambda_");
        assert_eq!(python_module("math"), "math_");
        assert_eq!(python_module("random_"), "random_");
        assert!(
            PYTHON_STDLIB_MODULES.windows(2).all(|w| w[0] < w[1]),
            "sorted"
        );
        assert_eq!(sanitize(Target::Matlab, "end"), "end_");
        assert_eq!(sanitize(Target::Ros2, "class"), "class_");
        assert_eq!(sanitize(Target::C, "theta"), "theta");
    }

    #[test]
    fn generated_names_and_reserved_forms() {
        for t in Target::ALL {
            assert_eq!(sanitize(t, "x"), "x_");
            assert_eq!(sanitize(t, "dx"), "dx_");
            assert_eq!(
                sanitize(t, "_tmp3"),
                if t == Target::Matlab {
                    "v_tmp3"
                } else {
                    "_tmp3_"
                }
            );
        }
        assert_eq!(sanitize(Target::Matlab, "tmp3"), "tmp3_");
        assert_eq!(sanitize(Target::Matlab, "_a"), "v_a");
        assert_eq!(sanitize(Target::C, "_Foo"), "v_Foo");
        assert_eq!(sanitize(Target::C, "__a"), "v__a");
        assert_eq!(sanitize(Target::Rust, "_a"), "_a");
    }

    #[test]
    fn namer_keeps_names_distinct() {
        let mut n = Namer::new(Target::C);
        assert_eq!(n.name("int"), "int_");
        assert_eq!(n.name("int_"), "int__");
        assert_eq!(n.name("y"), "y");
    }
}
