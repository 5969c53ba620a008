"""Law.control on 10^6 pendulum states against a Python loop over the generated module.

Run with the package installed (pip install ./python) from the repository root:

    python bench/python_control.py [ROWS]

Prints the best of 5 runs of the native, vectorised `Law.control`, and one run of a
Python loop calling the generated `pendulum.control` once per row, with their ratio. The
results of both are compared (relative difference <= 1e-12).
"""

import importlib.util
import pathlib
import sys
import tempfile
import time

import numpy as np

import baclns_codegen as b

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main():
    rows = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    law = b.load(ROOT / "examples" / "pendulum.toml").derive()
    with tempfile.TemporaryDirectory() as tmp:
        (name, source), = law.generate("python").items()
        path = pathlib.Path(tmp) / name
        path.write_text(source)
        spec = importlib.util.spec_from_file_location("pendulum_generated", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)

    x = np.random.default_rng(0).uniform(-3.0, 3.0, size=(rows, 2))
    native = []
    for _ in range(5):
        start = time.perf_counter()
        u = law.control(x)
        native.append(time.perf_counter() - start)
    best = min(native)

    rows_list = x.tolist()
    control = module.control
    start = time.perf_counter()
    loop = [control(row) for row in rows_list]
    python = time.perf_counter() - start

    diff = np.max(np.abs(u - np.array(loop)) / np.maximum(1.0, np.abs(u)))
    assert diff <= 1e-12, diff
    print(f"rows: {rows}")
    print(f"Law.control (native, vectorised): {best * 1e3:.1f} ms (best of 5; all: "
          + ", ".join(f"{t * 1e3:.1f}" for t in native) + ")")
    print(f"Python loop over the generated module: {python * 1e3:.0f} ms")
    print(f"ratio: {python / best:.0f}x")


if __name__ == "__main__":
    main()
