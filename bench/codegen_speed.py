"""Generated-code speed against the other code generators: run by bench/codegen_speed.sh.

For each case (the sin chain n = 3, 5, 7, 9 of bench/chains.rs with unit gains and the
textbook law, and the BaCLNS paper's six systems with their own laws) this script

1. asks baclns-codegen for its C header (`--target c`, and for the chains also
   `--lowering symbolic` and `--lowering taylor`) and for the law (`law --format json`);
2. takes the same law as a SymPy expression: for the chains derived by the textbook
   recursion in SymPy (unexpanded, as a user of SymPy would write it; the law JSON of
   n = 9 has no printable law), for the paper systems parsed from the JSON `law` string;
3. generates code for that expression with every other tool that imports: SymPy `cse` +
   `ccode` (C), wrenfold (C++ and Rust), SymForce (C++) and CasADi (C, after `casadi.cse`);
4. writes one C harness (each function in its own translation unit, called through a
   pointer, so none is inlined into the timing loop), compiles it with `gcc -O2` (C++ with
   `g++ -O2`, Rust with `rustc -C opt-level=2`), checks that every function agrees with
   ours at 1000 random points (relative 1e-9) and times ns/call over 512 random states,
   round-robin over the functions, best of REPS passes;
5. prints one markdown table.

Every function takes `(const double *x, const double *p)`: x the states in system-file
order, p the parameters in system-file order and then the gains k1..kn, which is the
layout of baclns-codegen's `params_t`.
"""

import argparse
import inspect
import json
import os
import platform
import re
import subprocess
import sys
import time
from importlib.metadata import PackageNotFoundError, version

import sympy as sp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from system_grammar import FUNCTIONS  # noqa: E402
from sympy.parsing.sympy_parser import (  # noqa: E402
    convert_xor,
    parse_expr,
    standard_transformations,
)

CHAINS = [3, 5, 7, 9]
PAPER = [
    "paper_linear_2d",
    "paper_linear_3d",
    "paper_nonlinear_2d",
    "paper_jerk",
    "paper_pendulum",
    "paper_vanderpol",
]
# Column order of the table; "ours" is `--lowering auto`, what a user gets.
TOOLS = ["ours", "before", "ours_symbolic", "ours_taylor", "ours_rust", "sympy",
         "wrenfold_cpp", "wrenfold_rust", "symforce", "casadi"]
HEAD = {
    "ours": "ours (C)",
    "before": "ours before (C)",
    "ours_symbolic": "ours, symbolic",
    "ours_taylor": "ours, Taylor",
    "ours_rust": "ours (Rust)",
    "sympy": "SymPy cse (C)",
    "wrenfold_cpp": "wrenfold (C++)",
    "wrenfold_rust": "wrenfold (Rust)",
    "symforce": "SymForce (C++)",
    "casadi": "CasADi (C)",
}
OURS = {"ours", "before", "ours_symbolic", "ours_taylor", "ours_rust"}


def run(cmd, **kw):
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        raise SystemExit(f"error: `{' '.join(cmd)}` failed (exit {proc.returncode})")
    return proc.stdout


def chain_toml(n):
    """The sin chain of bench/chains.rs (`chain(n, sin, cos)`), byte for byte."""
    states = ", ".join(f'"x{i}"' for i in range(1, n + 1))
    s = f'name = "chain{n}"\nstates = [{states}]\ninput = "u"\n[dynamics]\n'
    for i in range(1, n):
        s += f'x{i} = "sin(x{i}) + x{i + 1}"\n'
    s += f'x{n} = "cos(x1)*x{n} + u"\n'
    return s


def chain_law(n):
    """The textbook backstepping law of the sin chain, derived in SymPy: z1 = x1,
    alpha_i = -z_{i-1} - f_i - k_i z_i + d(alpha_{i-1})/dt, u = alpha_n (g_i = 1)."""
    x = sp.symbols(f"x1:{n + 1}")
    k = sp.symbols(f"k1:{n + 1}")
    xdot = [sp.sin(x[i]) + x[i + 1] for i in range(n - 1)]
    drift = [sp.sin(x[i]) for i in range(n - 1)] + [sp.cos(x[0]) * x[n - 1]]
    z = [x[0]]
    alpha = None
    for i in range(n):
        adot = 0 if i == 0 else sum(sp.diff(alpha, x[j]) * xdot[j] for j in range(i))
        cross = z[i - 1] if i > 0 else 0
        alpha = -cross - drift[i] - k[i] * z[i] + adot
        if i < n - 1:
            z.append(x[i + 1] - alpha)
    return alpha


def parse_law(text, names):
    local = dict(FUNCTIONS)
    local.update({s: sp.Symbol(s) for s in names})
    tr = standard_transformations + (convert_xor,)
    return parse_expr(text.split("=", 1)[1], local_dict=local, transformations=tr)


def header_counts(text):
    """(ops, critical path or None) of the control function from a generated header."""
    m = re.search(r"^//\s+control\s+(\d+) \(([^)]*)\)(.*)$", text, re.M)
    ops = int(m.group(1))
    cp = re.search(r"Critical paths[^:]*: control (\d+)", text) or re.search(
        r"Critical path: (\d+) ops", text)  # the first function is the control law
    return ops, (int(cp.group(1)) if cp else None)


class Case:
    def __init__(self, name, system, law_json, law_expr):
        self.name = name
        self.system = system
        self.states = law_json["states"]
        self.params = list(law_json["parameters"].keys()) + list(law_json["gains"].keys())
        self.nominal = list(law_json["parameters"].values()) + list(law_json["gains"].values())
        self.law = law_expr
        self.xs = [sp.Symbol(s) for s in self.states]
        self.ps = [sp.Symbol(p) for p in self.params]
        self.c_name = law_json["name"]
        self.funcs = {}  # tool -> C symbol
        self.ops = {}  # tool -> (ops, critical path)


def sym_args(case):
    return case.xs + case.ps


def prologue_c(case, scalar="double"):
    lines = [f"    const {scalar} {s} = x[{i}];" for i, s in enumerate(case.states)]
    lines += [f"    const {scalar} {s} = p[{i}];" for i, s in enumerate(case.params)]
    return "\n".join(lines)


def gen_ours(case, tool, bin_, work, lowering):
    args = [bin_, "--target", "c", case.system]
    if lowering:
        args += ["--lowering", lowering]
    header = run(args)
    hname = f"{tool}_{case.name}.h"
    with open(os.path.join(work, hname), "w") as f:
        f.write(header)
    fn = f"{tool}_{case.name}"
    with open(os.path.join(work, fn + ".c"), "w") as f:
        f.write(f'#include "{hname}"\n')
        f.write(f"double {fn}(const double *x, const double *p) {{\n")
        f.write(f"    return {case.c_name}_control(x, (const {case.c_name}_params_t *)p);\n}}\n")
    case.funcs[tool] = fn
    case.ops[tool] = header_counts(header)
    return [fn + ".c"]


def rust_ours(case, bin_):
    """Our Rust module and an extern "C" wrapper, as Rust source."""
    src = run([bin_, "--target", "rust", case.system])
    fields = re.search(r"pub struct Params \{(.*?)\}", src, re.S)
    names = re.findall(r"pub (\w+): f64", fields.group(1)) if fields else []
    init = ", ".join(f"{nm}: p[{i}]" for i, nm in enumerate(names))
    n = len(case.states)
    fn = f"ours_rust_{case.name}"
    p_build = f"let p = unsafe {{ std::slice::from_raw_parts(p, {len(names)}) }};\n" if names else ""
    params = f"{case.c_name}::Params {{ {init} }}" if names else f"{case.c_name}::Params {{}}"
    wrapper = (
        f"#[no_mangle]\npub extern \"C\" fn {fn}(x: *const f64, p: *const f64) -> f64 {{\n"
        f"    let x: &[f64; {n}] = unsafe {{ &*(x as *const [f64; {n}]) }};\n"
        f"    {p_build}    let p = {params};\n"
        f"    {case.c_name}::control(x, &p)\n}}\n"
    )
    case.funcs["ours_rust"] = fn
    return f"mod ours_{case.name} {{\n{src}\npub use self::{case.c_name}::*;\n}}\n" \
        f"use ours_{case.name}::{case.c_name};\n{wrapper}"


def gen_sympy(case, work):
    reps, (reduced,) = sp.cse(case.law)
    body = [prologue_c(case)]
    for s, e in reps:
        body.append(f"    const double {s} = {sp.ccode(e)};")
    body.append(f"    return {sp.ccode(reduced)};")
    fn = f"sympy_{case.name}"
    with open(os.path.join(work, fn + ".c"), "w") as f:
        f.write("#include <math.h>\n")
        f.write(f"double {fn}(const double *x, const double *p) {{\n")
        f.write("\n".join(body) + "\n}\n")
    case.funcs["sympy"] = fn
    case.ops["sympy"] = (int(sum(sp.count_ops(e) for _, e in reps) + sp.count_ops(reduced)), None)
    return [fn + ".c"]


def annotated(names, annotation, body):
    """A function of the scalar arguments `names` (annotated for the tool), calling body."""
    def func(*args, **kwargs):
        return body(*args, *[kwargs[nm] for nm in names[len(args):]])
    func.__signature__ = inspect.Signature(
        [inspect.Parameter(nm, inspect.Parameter.POSITIONAL_OR_KEYWORD, annotation=annotation)
         for nm in names])
    func.__annotations__ = {nm: annotation for nm in names}
    return func


def wrenfold_function(case, generator):
    import wrenfold as wf
    from wrenfold import code_generation as cg
    from wrenfold.sympy_conversion import from_sympy
    wlaw = from_sympy(case.law)
    wvars = [from_sympy(s) for s in sym_args(case)]
    names = case.states + case.params
    func = annotated(names, wf.FloatScalar,
                     lambda *a: wlaw.subs(list(zip(wvars, a))))
    return cg.generate_function(func, generator, name=f"wf_{case.name}")


def gen_wrenfold_cpp(case, work):
    from wrenfold import code_generation as cg
    code = wrenfold_function(case, cg.CppGenerator())
    fn = f"wrenfold_cpp_{case.name}"
    args = ", ".join([f"x[{i}]" for i in range(len(case.states))]
                     + [f"p[{i}]" for i in range(len(case.params))])
    with open(os.path.join(work, fn + ".cpp"), "w") as f:
        f.write("#include <cmath>\n#include <cstdint>\n\n")
        f.write(code)
        f.write(f'\nextern "C" double {fn}(const double *x, const double *p) {{\n'
                f"    return wf_{case.name}<double>({args});\n}}\n")
    case.funcs["wrenfold_cpp"] = fn
    m = re.search(r"// total: (\d+)", code)
    case.ops["wrenfold_cpp"] = (int(m.group(1)) if m else None, None)
    return [fn + ".cpp"]


def rust_wrenfold(case):
    from wrenfold import code_generation as cg
    code = wrenfold_function(case, cg.RustGenerator())
    fn = f"wrenfold_rust_{case.name}"
    args = ", ".join([f"x[{i}]" for i in range(len(case.states))]
                     + [f"p[{i}]" for i in range(len(case.params))])
    case.funcs["wrenfold_rust"] = fn
    case.ops["wrenfold_rust"] = case.ops.get("wrenfold_cpp")
    return code + (
        f"\n#[no_mangle]\npub extern \"C\" fn {fn}(x: *const f64, p: *const f64) -> f64 {{\n"
        f"    let x = unsafe {{ std::slice::from_raw_parts(x, {len(case.states)}) }};\n"
        f"    let p = unsafe {{ std::slice::from_raw_parts(p, {max(1, len(case.params))}) }};\n"
        f"    let _ = p;\n"
        f"    wf_{case.name}({args})\n}}\n")


def gen_symforce(case, work):
    import symforce
    try:
        symforce.set_epsilon_to_symbol()  # once per process; the laws have no epsilon
    except symforce.AlreadyUsedEpsilon:
        pass
    import symforce.symbolic as sf
    from symforce import codegen
    names = case.states + case.params
    f = sp.lambdify(sym_args(case), case.law, modules=[{"sin": sf.sin, "cos": sf.cos}, "math"],
                    cse=True)
    func = annotated(names, sf.Scalar, f)
    out = os.path.join(work, f"symforce_{case.name}")
    cgen = codegen.Codegen.function(func, config=codegen.CppConfig(), name=f"sf_{case.name}")
    data = cgen.generate_function(output_dir=out, skip_directory_nesting=True)
    code = open(data.generated_files[0]).read()
    # The function has scalar arguments only, so the Eigen include is unused (and Eigen is
    # not installed): drop it.
    code = code.replace("#include <Eigen/Core>", "#include <cmath>")
    cname = re.search(r"Scalar (\w+)\(", code).group(1)
    fn = f"symforce_{case.name}"
    args = ", ".join([f"x[{i}]" for i in range(len(case.states))]
                     + [f"p[{i}]" for i in range(len(case.params))])
    with open(os.path.join(work, fn + ".cpp"), "w") as fh:
        fh.write(code)
        fh.write(f'\nextern "C" double {fn}(const double *x, const double *p) {{\n'
                 f"    return sym::{cname}<double>({args});\n}}\n")
    case.funcs["symforce"] = fn
    m = re.search(r"// Total ops: (\d+)", code)
    case.ops["symforce"] = (int(m.group(1)) if m else None, None)
    return [fn + ".cpp"]


def gen_casadi(case, work):
    import casadi as ca
    n, m = len(case.states), len(case.params)
    X = ca.SX.sym("x", n)
    P = ca.SX.sym("p", max(m, 1))
    f = sp.lambdify(sym_args(case), case.law, modules=[{"sin": ca.sin, "cos": ca.cos}, "math"],
                    cse=True)
    e = ca.cse(ca.SX(f(*[X[i] for i in range(n)], *[P[i] for i in range(m)])))
    inner = f"ca_{case.name}"
    F = ca.Function(inner, [X, P], [e])
    cg = ca.CodeGenerator(inner + ".c", {"with_header": False})
    cg.add(F)
    cg.generate(work + os.sep)
    fn = f"casadi_{case.name}"
    sz_w = max(1, F.sz_w())
    with open(os.path.join(work, fn + ".c"), "w") as fh:
        fh.write(f'#include "{inner}.c"\n')
        fh.write(f"double {fn}(const double *x, const double *p) {{\n"
                 f"    const casadi_real *arg[2] = {{x, p}};\n"
                 f"    casadi_real out;\n    casadi_real *res[1] = {{&out}};\n"
                 f"    casadi_real w[{sz_w}];\n"
                 f"    {inner}(arg, res, 0, w, 0);\n    return out;\n}}\n")
    case.funcs["casadi"] = fn
    case.ops["casadi"] = (F.n_instructions() - n - m - 1, None)
    return [fn + ".c"]


MAIN_C = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef double (*law_fn)(const double *x, const double *p);
%(decls)s

typedef struct { const char *tool; law_fn f; } entry_t;
typedef struct {
    const char *name; int n, np; const double *nominal; int nf; const entry_t *fs;
} case_t;
%(tables)s

#define M 512
static volatile double sink;

static unsigned long long rng = 88172645463325252ULL;
static double uniform(double lo, double hi) {
    rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
    return lo + (hi - lo) * (double)(rng >> 11) / 9007199254740992.0;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Throughput: independent calls, which the core may overlap. */
static double pass(law_fn f, const double *xs, int n, const double *p, long iters) {
    double acc = 0.0, t0 = now();
    for (long it = 0; it < iters; it++)
        for (int j = 0; j < M; j++) acc += f(xs + (size_t)j * n, p);
    double t = now() - t0;
    sink = acc;
    return t;
}

/* Latency: each call's state depends on the previous call's result (`r*0.0`, which the
   compiler may not fold), as in a control loop that waits for u. */
static double pass_dep(law_fn f, const double *xs, int n, const double *p, long iters) {
    double acc = 0.0, r = 0.0, buf[64], t0 = now();
    for (long it = 0; it < iters; it++)
        for (int j = 0; j < M; j++) {
            memcpy(buf, xs + (size_t)j * n, sizeof(double) * (size_t)n);
            buf[0] += r * 0.0;
            r = f(buf, p);
            acc += r;
        }
    double t = now() - t0;
    sink = acc;
    return t;
}

int main(int argc, char **argv) {
    int reps = argc > 1 ? atoi(argv[1]) : 15;
    double target = argc > 2 ? atof(argv[2]) : 0.002;
    int bad = 0;
    for (int c = 0; c < NCASES; c++) {
        const case_t *k = &cases[c];
        double *xs = malloc(sizeof(double) * (size_t)M * (size_t)k->n);
        double p[64], q[64];
        for (int i = 0; i < k->np; i++) p[i] = k->nominal[i];
        /* 1. every function agrees with ours at random points and parameters */
        for (int t = 0; t < 1000; t++) {
            double x[64];
            for (int i = 0; i < k->n; i++) x[i] = uniform(-1.0, 1.0);
            for (int i = 0; i < k->np; i++) q[i] = k->nominal[i] * uniform(0.5, 1.5);
            double ref = k->fs[0].f(x, q);
            for (int e = 1; e < k->nf; e++) {
                double v = k->fs[e].f(x, q);
                double scale = fmax(1.0, fmax(fabs(ref), fabs(v)));
                if (!(fabs(v - ref) <= 1e-9 * scale)) {
                    if (bad < 20)
                        fprintf(stderr, "MISMATCH %%s %%s: %%.17g vs ours %%.17g\n", k->name,
                                k->fs[e].tool, v, ref);
                    bad++;
                    break;
                }
            }
        }
        /* 2. ns/call, round-robin over the functions, best of `reps` passes, for
           independent calls (throughput) and dependent ones (latency) */
        for (int j = 0; j < M * k->n; j++) xs[j] = uniform(-1.0, 1.0);
        for (int mode = 0; mode < 2; mode++) {
            double (*run)(law_fn, const double *, int, const double *, long) =
                mode == 0 ? pass : pass_dep;
            long iters[32];
            double best[32];
            for (int e = 0; e < k->nf; e++) {
                long it = 1;
                while (run(k->fs[e].f, xs, k->n, p, it) < target) it *= 2;
                iters[e] = it;
                best[e] = 1e300;
            }
            for (int r = 0; r < reps; r++)
                for (int e = 0; e < k->nf; e++) {
                    double t = run(k->fs[e].f, xs, k->n, p, iters[e]);
                    if (t < best[e]) best[e] = t;
                }
            for (int e = 0; e < k->nf; e++)
                printf("RESULT %%s %%s %%s %%.2f\n", mode == 0 ? "throughput" : "latency",
                       k->name, k->fs[e].tool, 1e9 * best[e] / ((double)iters[e] * M));
        }
        fflush(stdout);
        free(xs);
    }
    if (bad) { fprintf(stderr, "%%d mismatches\n", bad); return 1; }
    return 0;
}
"""


def write_main(cases, work):
    decls, tables = [], []
    for c in cases:
        for t in TOOLS:
            if t in c.funcs:
                decls.append(f"double {c.funcs[t]}(const double *x, const double *p);")
        nominal = ", ".join(repr(float(v)) for v in c.nominal) or "0.0"
        entries = ", ".join(f'{{"{t}", {c.funcs[t]}}}' for t in TOOLS if t in c.funcs)
        nf = sum(1 for t in TOOLS if t in c.funcs)
        tables.append(f"static const double nominal_{c.name}[] = {{{nominal}}};")
        tables.append(f"static const entry_t fs_{c.name}[] = {{{entries}}};")
    tables.append("static const case_t cases[] = {")
    for c in cases:
        nf = sum(1 for t in TOOLS if t in c.funcs)
        tables.append(f'    {{"{c.name}", {len(c.states)}, {len(c.params)}, nominal_{c.name}, '
                      f"{nf}, fs_{c.name}}},")
    tables.append("};")
    tables.append(f"#define NCASES {len(cases)}")
    with open(os.path.join(work, "main.c"), "w") as f:
        f.write(MAIN_C % {"decls": "\n".join(decls), "tables": "\n".join(tables)})


def tool_versions():
    out = {}
    for pkg in ["sympy", "wrenfold", "symforce", "casadi"]:
        try:
            out[pkg] = version(pkg)
        except PackageNotFoundError:
            out[pkg] = None
    return out


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True, help="the baclns-codegen binary")
    ap.add_argument("--root", required=True, help="the repository (for examples/)")
    ap.add_argument("--work", required=True, help="a scratch folder for the sources")
    ap.add_argument("--reps", type=int, default=200)
    ap.add_argument("--opt", default="-O2")
    ap.add_argument("--cases", default="", help="comma-separated case names (default all)")
    ap.add_argument("--baseline", help="another baseline binary, timed as the column 'before'")
    a = ap.parse_args()
    work = os.path.abspath(a.work)
    os.makedirs(work, exist_ok=True)
    versions = tool_versions()
    have = {
        "sympy": True,
        "wrenfold": versions["wrenfold"] is not None,
        "symforce": versions["symforce"] is not None,
        "casadi": versions["casadi"] is not None,
    }
    notes = [f"{pkg}: not installed (pip failed), its column is empty"
             for pkg, ok in have.items() if not ok]

    specs = [(f"chain{n}", os.path.join(work, f"chain{n}.toml"), n) for n in CHAINS]
    specs += [(p, os.path.join(a.root, "examples", p + ".toml"), None) for p in PAPER]
    if a.cases:
        keep = set(a.cases.split(","))
        specs = [s for s in specs if s[0] in keep]

    cases, c_files, cpp_files, rust_src = [], [], [], []
    gen_seconds = {}
    for name, path, n in specs:
        if n is not None:
            with open(path, "w") as f:
                f.write(chain_toml(n))
        law_json = json.loads(run([a.bin, "law", path, "--format", "json"]))
        if n is not None:
            law = chain_law(n)
        else:
            names = law_json["states"] + list(law_json["parameters"]) + list(law_json["gains"])
            law = parse_law(law_json["law"], names)
        case = Case(name, path, law_json, law)
        c_files += gen_ours(case, "ours", a.bin, work, None)
        if a.baseline:
            c_files += gen_ours(case, "before", a.baseline, work, None)
        if n is not None:
            c_files += gen_ours(case, "ours_symbolic", a.bin, work, "symbolic")
            c_files += gen_ours(case, "ours_taylor", a.bin, work, "taylor")
        rust_src.append(rust_ours(case, a.bin))
        for tool, gen, files, ok in [
            ("sympy", gen_sympy, c_files, True),
            ("wrenfold_cpp", gen_wrenfold_cpp, cpp_files, have["wrenfold"]),
            ("symforce", gen_symforce, cpp_files, have["symforce"]),
            ("casadi", gen_casadi, c_files, have["casadi"]),
        ]:
            if not ok:
                continue
            t0 = time.perf_counter()
            files += gen(case, work)
            gen_seconds[(name, tool)] = time.perf_counter() - t0
        if have["wrenfold"]:
            rust_src.append(rust_wrenfold(case))
        cases.append(case)
        print(f"generated {name}", file=sys.stderr)

    write_main(cases, work)
    with open(os.path.join(work, "rust_laws.rs"), "w") as f:
        f.write("#![allow(unused_parens, clippy::all, non_snake_case, dead_code)]\n")
        f.write("\n".join(rust_src))
    objs = []
    for src in c_files + ["main.c"]:
        obj = src.rsplit(".", 1)[0] + ".o"
        run(["gcc", a.opt, "-std=c11", "-c", src, "-o", obj], cwd=work)
        objs.append(obj)
    for src in cpp_files:
        obj = src.rsplit(".", 1)[0] + ".o"
        run(["g++", a.opt, "-std=c++17", "-c", src, "-o", obj], cwd=work)
        objs.append(obj)
    opt_level = a.opt.lstrip("-O") or "2"
    run(["rustc", "--edition", "2021", "--crate-type", "staticlib", "-C",
         f"opt-level={opt_level}", "-C", "panic=abort", "--crate-name", "rust_laws",
         "rust_laws.rs", "-o", "librust_laws.a"], cwd=work)
    run(["g++", "-o", "harness"] + objs + ["librust_laws.a", "-lm", "-lpthread", "-ldl"],
        cwd=work)

    proc = subprocess.run([os.path.join(work, "harness"), str(a.reps)], capture_output=True,
                          text=True)
    sys.stderr.write(proc.stderr)
    ns = {}
    for line in proc.stdout.splitlines():
        _, mode, case, tool, v = line.split()
        ns[(mode, case, tool)] = float(v)
    if proc.returncode != 0:
        print("error: some generated function disagrees with ours (see above)", file=sys.stderr)
        sys.exit(1)

    cc = run(["gcc", "--version"]).splitlines()[0]
    rc = run(["rustc", "--version"]).strip()
    print("Command: `bash bench/codegen_speed.sh`  ")
    print(f"Date: {time.strftime('%Y-%m-%d')}  ")
    print(f"CPU: {cpu_model()}, {os.cpu_count()} cores  ")
    print(f"Compilers: {cc}, `{a.opt}`; {rc}, `-C opt-level={opt_level}`  ")
    print("Tools: " + ", ".join(f"{k} {v}" if v else f"{k} not installed"
                                  for k, v in versions.items()))
    for note in notes:
        print(f"Note: {note}")
    for mode, what in [
        ("latency", "dependent calls (each call's state waits for the previous result, as in "
                    "a control loop)"),
        ("throughput", "independent calls (the core may overlap consecutive calls)"),
    ]:
        print()
        print(f"**{mode}**: ns/call, {what}; best of {a.reps} passes over 512 random states.")
        print()
        print_table(mode, cases, ns)
    print()
    print("Operation counts (each tool's own count; SymPy: `count_ops` over the cse output; "
          "ours: operations and critical path from the header):")
    print()
    ocols = [t for t in ["sympy", "wrenfold_cpp", "symforce", "casadi"]
             if any(t in c.ops for c in cases)]
    print("| case | ours | " + " | ".join(HEAD[t] for t in ocols) + " |")
    print("|---|" + "---:|" * (len(ocols) + 1))
    for c in cases:
        ops, cp = c.ops["ours"]
        row = [c.name, f"{ops} (critical path {cp})" if cp is not None else str(ops)]
        for t in ocols:
            o = c.ops.get(t, (None, None))[0]
            row.append("—" if o is None else str(o))
        print("| " + " | ".join(row) + " |")


def print_table(mode, cases, ns):
    cols = [t for t in TOOLS if any((mode, c.name, t) in ns for c in cases)]
    print("| case | " + " | ".join(HEAD[t] for t in cols)
          + " | fastest other | ours / fastest other |")
    print("|---|" + "---:|" * (len(cols) + 2))
    for c in cases:
        row = [c.name]
        for t in cols:
            v = ns.get((mode, c.name, t))
            row.append("—" if v is None else f"{v:.1f}")
        others = [(ns[(mode, c.name, t)], t) for t in cols
                  if t not in OURS and (mode, c.name, t) in ns]
        best = min(others)
        ratio = ns[(mode, c.name, "ours")] / best[0]
        row.append(f"{best[0]:.1f} ({HEAD[best[1]]})")
        row.append(f"{ratio:.2f}")
        print("| " + " | ".join(row) + " |")
    if (mode, "chain7", "sympy") in ns:
        r = ns[(mode, "chain7", "sympy")] / ns[(mode, "chain7", "ours")]
        print()
        print(f"chain7: SymPy cse / ours = {r:.2f} (goal ≥ 1.5)")


if __name__ == "__main__":
    main()
