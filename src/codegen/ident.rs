//! Identifier sanitising, with one rule for every target.
//!
//! A system-file name is any `[A-Za-z_][A-Za-z0-9_]*`, so it can be a keyword of a target
//! language (`int`, `lambda`, `end`, `fn`), a function or macro the generated code or its
//! headers define (`sin`, `math`, `M_PI`, `errno`, `None`), a name the generated code
//! itself uses (`x`, `p`, `u`, `dx`, `_tmp0`, `PENDULUM_N`), or start with an underscore
//! where a target forbids or reserves that. Such a name gets a trailing underscore
//! (`int` → `int_`, repeated until unique); a name starting with an underscore gets a `v`
//! in front (`_a` → `v_a`). The rule is the same in every target: a name reserved in any
//! target's table (the backend table's `Rules`) is renamed everywhere, so a state has one
//! spelling in the C, Rust, Python, MATLAB and ROS 2 code of a system. Every other name is
//! kept exactly, so generated code reads like the system file.

use std::collections::HashSet;

/// The names one target reserves (an entry of the backend table).
#[derive(Clone, Copy, Debug)]
pub(super) struct Rules {
    /// The target's keywords, and the functions and macros its generated code and the
    /// headers it includes define, in lists.
    pub(super) keywords: &'static [&'static [&'static str]],
    /// The names the generated code of a system defines for itself (macros, types,
    /// functions), from the system's name.
    pub(super) generated: fn(&str) -> Vec<String>,
}

/// Names every target's generated code uses for itself: arguments, locals, helpers.
const GENERATED: &[&str] = &[
    "x",
    "p",
    "u",
    "t",
    "yr",
    "dx",
    "N",
    "Params",
    "PARAMS",
    "control",
    "dynamics",
    "sign",
    "theta_hat",
    "dtheta_hat",
    "adapt",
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
    // C23 keywords (and GNU's in gcc's default mode).
    "alignas",
    "alignof",
    "constexpr",
    "nullptr",
    "static_assert",
    "thread_local",
    "typeof",
    "typeof_unqual",
    "asm",
    // Object-like macros of the standard headers a firmware file includes next to ours
    // (`<complex.h>`, `<stdio.h>`, `<errno.h>`), and gcc's predefined `linux` and `unix`.
    "I",
    "complex",
    "imaginary",
    "EOF",
    "stdin",
    "stdout",
    "stderr",
    "errno",
    "EDOM",
    "ERANGE",
    "EILSEQ",
    "linux",
    "unix",
];

/// C++ keywords beyond C's (the C header is also compiled as C++; the ROS 2 header and
/// node are C++), and the names of the ROS 2 node's namespaces.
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
    // Parameters rclcpp declares on every node itself.
    "use_sim_time",
    "start_type_description_service",
];

/// `<math.h>` names the C output calls, and macros it may use.
pub(super) const C_MATH: &[&str] = &[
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
    "fabs",
    "sqrt",
    "atan2",
    "fmin",
    "fmax",
    "pow",
    "sinf",
    "cosf",
    "tanf",
    "asinf",
    "acosf",
    "atanf",
    "sinhf",
    "coshf",
    "tanhf",
    "expf",
    "logf",
    "fabsf",
    "sqrtf",
    "atan2f",
    "fminf",
    "fmaxf",
    "powf",
    "INFINITY",
    "NAN",
    "HUGE_VAL",
    "HUGE_VALF",
    "HUGE_VALL",
    "FP_NAN",
    "FP_INFINITE",
    "FP_ZERO",
    "FP_SUBNORMAL",
    "FP_NORMAL",
    "FP_ILOGB0",
    "FP_ILOGBNAN",
    "FP_FAST_FMA",
    "FP_FAST_FMAF",
    "FP_FAST_FMAL",
    "math_errhandling",
    "MATH_ERRNO",
    "MATH_ERREXCEPT",
    "MAXFLOAT",
    "M_E",
    "M_LOG2E",
    "M_LOG10E",
    "M_LN2",
    "M_LN10",
    "M_PI",
    "M_PI_2",
    "M_PI_4",
    "M_1_PI",
    "M_2_PI",
    "M_2_SQRTPI",
    "M_SQRT2",
    "M_SQRT1_2",
    "signgam",
];

pub(super) const RUST_KEYWORDS: &[&str] = &[
    "as", "break", "const", "continue", "crate", "else", "enum", "extern", "false", "fn", "for",
    "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut", "pub", "ref", "return",
    "self", "Self", "static", "struct", "super", "trait", "true", "type", "unsafe", "use", "where",
    "while", "async", "await", "dyn", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "typeof", "unsized", "virtual", "yield", "try", "gen", "union", "f32",
    "f64", "core", "std", "libm", "Default", "NOMINAL", "None", "Some", "Ok", "Err",
];

pub(super) const PYTHON_KEYWORDS: &[&str] = &[
    "False",
    "None",
    "True",
    "and",
    "as",
    "assert",
    "async",
    "await",
    "break",
    "class",
    "continue",
    "def",
    "del",
    "elif",
    "else",
    "except",
    "finally",
    "for",
    "from",
    "global",
    "if",
    "import",
    "in",
    "is",
    "lambda",
    "nonlocal",
    "not",
    "or",
    "pass",
    "raise",
    "return",
    "try",
    "while",
    "with",
    "yield",
    "math",
    "abs",
    "min",
    "max",
    "float",
    "list",
    "print",
    "_sign",
    "__debug__",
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

/// The names the C code of system `name` defines: its macros, type and functions.
pub(super) fn c_generated(name: &str) -> Vec<String> {
    let upper = name.to_uppercase();
    vec![
        format!("{upper}_N"),
        format!("{upper}_H"),
        format!("{upper}_PARAMS_DEFAULT"),
        format!("{name}_params_t"),
        format!("{name}_control"),
        format!("{name}_dynamics"),
        format!("{name}_sign"),
    ]
}

/// The names the MATLAB code of system `name` defines: its functions.
pub(super) fn matlab_generated(name: &str) -> Vec<String> {
    ["control", "dynamics", "params"]
        .iter()
        .map(|f| format!("{name}_{f}"))
        .collect()
}

/// A target whose code defines no name from the system's.
pub(super) fn none_generated(_name: &str) -> Vec<String> {
    Vec::new()
}

/// The names the generated code of system `name` defines in any target.
pub fn generated(name: &str) -> Vec<String> {
    super::BACKENDS
        .iter()
        .flat_map(|b| (b.ident.generated)(name))
        .collect()
}

/// Every name reserved in some target's table, and the names every target's generated
/// code uses for itself (not the per-system ones of [`generated`]), sorted.
pub fn all_reserved() -> Vec<&'static str> {
    let mut all: Vec<&'static str> = GENERATED.to_vec();
    for b in &super::BACKENDS {
        for list in b.ident.keywords {
            all.extend_from_slice(list);
        }
    }
    all.sort_unstable();
    all.dedup();
    all
}

/// Whether `name` is reserved in any target: a keyword, a called function or macro, a
/// generated name (including the temporaries `_tmpK` / `tmpK`), or an identifier a
/// language reserves (`_X…` and `__…` in C and C++, any leading `_` in MATLAB).
pub fn is_reserved(name: &str) -> bool {
    if GENERATED.contains(&name) || name.starts_with('_') {
        return true;
    }
    let tmp = name.strip_prefix("tmp");
    if tmp.is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit())) {
        return true;
    }
    // Every table, in one set built once: a file may have many thousands of names.
    static RESERVED: std::sync::OnceLock<HashSet<&'static str>> = std::sync::OnceLock::new();
    RESERVED
        .get_or_init(|| all_reserved().into_iter().collect())
        .contains(name)
}

/// The spelling of `name` in every target, ignoring collisions with other user names.
pub fn sanitize(name: &str) -> String {
    let mut s = name.to_string();
    if s.starts_with('_') {
        s.insert(0, 'v');
    }
    while is_reserved(&s) {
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
    let mut s = sanitize(name);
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

/// Gives every user name of one scope a distinct, valid spelling in every target.
///
/// # Examples
/// ```
/// use baclns_codegen::internal::codegen::ident::Namer;
///
/// let mut n = Namer::new(&["PENDULUM_N".to_string()]);
/// assert_eq!(n.name("theta"), "theta");
/// assert_eq!(n.name("lambda"), "lambda_");
/// assert_eq!(n.name("lambda_"), "lambda__");
/// assert_eq!(n.name("PENDULUM_N"), "PENDULUM_N_");
/// ```
#[derive(Debug, Clone)]
pub struct Namer {
    /// A set, not a list: a file may have many thousands of parameters.
    taken: HashSet<String>,
}

impl Namer {
    /// A namer with `generated` taken already: the names the generated code of this
    /// system defines for itself (its macros, types and functions).
    pub fn new(generated: &[String]) -> Namer {
        Namer {
            taken: generated.iter().cloned().collect(),
        }
    }

    /// The spelling of `name`: sanitised, then suffixed with `_` until no name given out
    /// before (or generated) has it.
    pub fn name(&mut self, name: &str) -> String {
        let mut s = sanitize(name);
        while self.taken.contains(&s) || is_reserved(&s) {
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
    fn keywords_of_any_target_get_an_underscore_everywhere() {
        assert_eq!(sanitize("int"), "int_");
        assert_eq!(sanitize("sin"), "sin_");
        assert_eq!(sanitize("fn"), "fn_");
        assert_eq!(sanitize("self"), "self_");
        assert_eq!(sanitize("lambda"), "lambda_");
        assert_eq!(sanitize("end"), "end_");
        assert_eq!(sanitize("class"), "class_");
        assert_eq!(sanitize("None"), "None_");
        assert_eq!(sanitize("M_PI"), "M_PI_");
        assert_eq!(sanitize("theta"), "theta");
        assert_eq!(python_module("math"), "math_");
        assert_eq!(python_module("random_"), "random_");
        assert!(
            PYTHON_STDLIB_MODULES.windows(2).all(|w| w[0] < w[1]),
            "sorted"
        );
    }

    #[test]
    fn generated_names_and_reserved_forms() {
        assert_eq!(sanitize("x"), "x_");
        assert_eq!(sanitize("dx"), "dx_");
        assert_eq!(sanitize("_tmp3"), "v_tmp3");
        assert_eq!(sanitize("tmp3"), "tmp3_");
        assert_eq!(sanitize("_a"), "v_a");
        assert_eq!(sanitize("_Foo"), "v_Foo");
        assert_eq!(sanitize("__a"), "v__a");
        assert_eq!(sanitize("_"), "v_");
    }

    #[test]
    fn namer_keeps_names_distinct() {
        let mut n = Namer::new(&[]);
        assert_eq!(n.name("int"), "int_");
        assert_eq!(n.name("int_"), "int__");
        assert_eq!(n.name("y"), "y");
    }
}
