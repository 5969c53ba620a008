"""Law.control on 10^6 pendulum states against a Python loop over the generated module.

Run with the package installed (pip install ./python) from the repository root:

    python bench/python_control.py [ROWS]

Times the native, vectorised `Law.control` (best of 7) and a Python loop calling the
generated `pendulum.control` once per row (best of 3; the rows are Python lists, made
before timing), and prints both with their ratio, as wall time and as the process's CPU
time (the native call runs on every core; the loop on one). The results of the two are
compared first (relative difference <= 1e-12). docs/benchmarks.md has the measurements.
"""

import importlib.util
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

import baclns_codegen as b

ROOT = pathlib.Path(__file__).resolve().parents[1]


def timed(f, repeat):
    """The best wall and CPU seconds of `repeat` calls of f."""
    wall, cpu = [], []
    for _ in range(repeat):
        c, w = time.process_time(), time.perf_counter()
        f()
        wall.append(time.perf_counter() - w)
        cpu.append(time.process_time() - c)
    return min(wall), min(cpu)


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
    rows_list = x.tolist()
    control = module.control

    u = law.control(x)
    loop = np.array([control(row) for row in rows_list])
    diff = np.max(np.abs(u - loop) / np.maximum(1.0, np.abs(loop)))
    assert diff <= 1e-12, diff

    native = timed(lambda: law.control(x), 7)
    python = timed(lambda: [control(row) for row in rows_list], 3)
    print(f"rows: {rows}; cores: {os.cpu_count()}; load average (1, 5, 15 min): "
          + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    print(f"max relative difference: {diff:.1e}")
    print("                                         wall        CPU")
    print(f"Law.control (native, vectorised)  {native[0] * 1e3:8.1f} ms {native[1] * 1e3:8.1f} ms")
    print(f"Python loop over generated module {python[0] * 1e3:8.0f} ms {python[1] * 1e3:8.0f} ms")
    print(f"ratio                             {python[0] / native[0]:8.0f} x  "
          f"{python[1] / native[1]:8.0f} x")


if __name__ == "__main__":
    main()
