"""Times the BaCLNS package's derivation of one law and counts the operations of its CSE.

Reads a problem from standard input as JSON:

    {"states": ["x1", "x2"], "input": "u",
     "dynamics": ["x2", "(u - b*x2 - m*g*l*sin(x1)) / (m*l^2)"],
     "symbols": ["m", "l", "b", "g"],       # parameters, kept symbolic like the gains
     "cap_seconds": 120}

calls baclns.generic_backstepping_controller on it (states renamed to x1..xn and the input
to u, which the package requires) and prints one JSON line:
{"seconds", "timed_out", "cse_ops", "law_ops", "versions"}, where cse_ops is
sympy.count_ops over the replacements and reduced expression of sympy.cse(law) and
law_ops the count of the law as BaCLNS returns it. Run by benches/baclns.rs (see
bench/baclns.sh), not by hand.
"""

import json
import signal
import sys
import time
from importlib.metadata import version

import sympy as sp
from sympy.parsing.sympy_parser import (
    convert_xor,
    parse_expr,
    standard_transformations,
)

import baclns

# The system-file grammar's functions and constants, by their names there.
FUNCTIONS = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos,
    "atan": sp.atan, "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh, "exp": sp.exp,
    "log": sp.log, "sqrt": sp.sqrt, "abs": sp.Abs, "atan2": sp.atan2, "pow": sp.Pow,
    "min": sp.Min, "max": sp.Max, "sign": sp.sign, "pi": sp.pi, "e": sp.E,
}


class Timeout(Exception):
    pass


def on_alarm(_signum, _frame):
    raise Timeout()


def main():
    spec = json.load(sys.stdin)
    n = len(spec["states"])
    x = sp.symbols(f"x1:{n + 1}")
    u = sp.Symbol("u")
    names = dict(FUNCTIONS)
    names.update({c: sp.Symbol(c) for c in spec["symbols"]})
    names.update({s: sp.Symbol(s) for s in spec["states"]})
    names[spec["input"]] = sp.Symbol(spec["input"])
    rename = {sp.Symbol(s): x[i] for i, s in enumerate(spec["states"])}
    rename[sp.Symbol(spec["input"])] = u
    tr = standard_transformations + (convert_xor,)
    equations = [
        parse_expr(d, local_dict=names, transformations=tr).xreplace(rename)
        for d in spec["dynamics"]
    ]
    gains = [sp.Symbol(f"k{i}") for i in range(1, n + 1)]

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(int(spec["cap_seconds"]))
    start = time.perf_counter()
    try:
        law, _, _ = baclns.generic_backstepping_controller(n, equations, "u", gains)
        timed_out = False
    except Timeout:
        law, timed_out = None, True
    seconds = time.perf_counter() - start
    signal.alarm(0)

    cse_ops = law_ops = None
    if law is not None:
        replacements, reduced = sp.cse(law)
        cse_ops = sum(sp.count_ops(e) for _, e in replacements) + sum(
            sp.count_ops(e) for e in reduced
        )
        law_ops = sp.count_ops(law)
    print(json.dumps({
        "seconds": seconds,
        "timed_out": timed_out,
        "cse_ops": cse_ops,
        "law_ops": law_ops,
        "versions": {p: version(p) for p in ("baclns", "sympy")},
    }))


if __name__ == "__main__":
    main()
