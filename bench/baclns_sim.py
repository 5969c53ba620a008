"""Times the BaCLNS package's simulate_system on one closed loop.

Reads a problem from standard input as JSON:

    {"states": ["theta", "omega"], "input": "tau",
     "dynamics": ["omega", "(tau - b*omega - m*g*l*sin(theta)) / (m*l^2)"],
     "law": "b*omega + ...",               # u(x), in the system-file grammar
     "constants": {"m": 1.0, ..., "k1": 2.0, "k2": 3.0},
     "initial_state": [0.5, 0.0], "dt": 0.001, "t_final": 10.0}

runs it through baclns.simulate_system (explicit Euler, the package's only integrator)
with the same law, step, horizon and initial state, and prints one JSON line:
{"steps", "seconds", "steps_per_second", "final_state", "versions"}.

BaCLNS lambdifies the law over the symbols x1..xn and the plant over x1..xn and u, so
the states are renamed to x1..xn and the input to u before the call. Run by
benches/sim.rs (see bench/baclns_sim.sh), not by hand.
"""

import json
import os
import sys
import time

os.environ.setdefault("MPLBACKEND", "Agg")  # simulate_system imports pyplot

import numpy as np
import sympy as sp

import baclns
from system_grammar import parser


def main():
    spec = json.load(sys.stdin)
    n = len(spec["states"])
    x, _, parse = parser(spec["states"], spec["input"], spec["constants"])
    equations = [parse(d) for d in spec["dynamics"]]
    law = parse(spec["law"])
    subs = {sp.Symbol(c): v for c, v in spec["constants"].items()}
    steps = int(round(spec["t_final"] / spec["dt"]))
    t = np.linspace(0.0, spec["t_final"], steps + 1)
    gains = [sp.Symbol(f"k{i}") for i in range(1, n + 1)]

    start = time.perf_counter()
    states, _, _ = baclns.simulate_system(
        law, x, gains, spec["initial_state"], t, equations, subs
    )
    seconds = time.perf_counter() - start

    from importlib.metadata import version

    print(json.dumps({
        "steps": steps,
        "seconds": seconds,
        "steps_per_second": steps / seconds,
        "final_state": [float(s[-1]) for s in states],
        "versions": {p: version(p) for p in ("baclns", "sympy", "numpy")},
    }))


if __name__ == "__main__":
    main()
