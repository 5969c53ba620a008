"""Times the BaCLNS package's derivation of one law and counts the operations of its CSE.

Reads a problem from standard input as JSON:

    {"states": ["x1", "x2"], "input": "u",
     "dynamics": ["x2", "(u - b*x2 - m*g*l*sin(x1)) / (m*l^2)"],
     "symbols": ["m", "l", "b", "g"],       # parameters, kept symbolic like the gains
     "cap_seconds": 120}

calls baclns.generic_backstepping_controller on it (states renamed to x1..xn and the input
to u, which the package requires) and prints one JSON line:
{"seconds", "timed_out", "cse_ops", "law_ops", "count_seconds", "versions"}, where cse_ops
is sympy.count_ops over the replacements and reduced expression of sympy.cse(law), law_ops
the count of the law as BaCLNS returns it, and count_seconds the time those counts took
(the bench subtracts it from the process's time for BaCLNS's whole-process column). Run by benches/baclns.rs (see
bench/baclns.sh), not by hand.
"""

import json
import signal
import sys
import time
from importlib.metadata import version

import sympy as sp

import baclns
from system_grammar import parser


class Timeout(Exception):
    pass


def on_alarm(_signum, _frame):
    raise Timeout()


def main():
    spec = json.load(sys.stdin)
    n = len(spec["states"])
    _, _, parse = parser(spec["states"], spec["input"], spec["symbols"])
    equations = [parse(d) for d in spec["dynamics"]]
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
    counting = time.perf_counter()
    if law is not None:
        replacements, reduced = sp.cse(law)
        cse_ops = sum(sp.count_ops(e) for _, e in replacements) + sum(
            sp.count_ops(e) for e in reduced
        )
        law_ops = sp.count_ops(law)
    count_seconds = time.perf_counter() - counting
    print(json.dumps({
        "seconds": seconds,
        "timed_out": timed_out,
        "cse_ops": cse_ops,
        "law_ops": law_ops,
        "count_seconds": count_seconds,
        "versions": {p: version(p) for p in ("baclns", "sympy")},
    }))


if __name__ == "__main__":
    main()
