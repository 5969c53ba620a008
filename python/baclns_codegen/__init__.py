"""Verified backstepping control laws from a TOML system file, in Python.

The native part of this package is the baclns-codegen library itself (Rust), so a law
derived here is exactly the law the ``baclns-codegen`` command prints, certified the
same way, and ``Law.control`` evaluates the straight-line program the generated code
computes.

Quick start::

    import baclns_codegen as b

    system = b.load("examples/pendulum.toml")     # or b.loads(toml_text)
    law = system.derive()                         # derive and certify
    print(law.law)                                # tau = b*omega + g*l*m*sin(theta) - ...
    u = law.control([[0.5, 0.0], [0.1, -0.2]])    # vectorised over rows of states
    run = b.simulate(system, t_final=5.0)         # NumPy arrays run.t, run.x, run.u, ...
    files = law.generate("c")                     # {"pendulum.c": ..., "pendulum.h": ...}

Contents:

- ``load(path)``, ``loads(text)`` -> ``System``; a bad file raises ``SystemFileError``
  (a ``ValueError`` with ``file``, ``key``, ``line`` and ``column``).
- ``System.derive(method=None)`` -> ``Law``: the law, errors, virtual controls, Lyapunov
  function and derivative (strings in the system-file grammar), ``latex``,
  ``certificate``, ``warnings``, ``to_dict()`` (``law --format json``), ``to_sympy()``.
- ``Law.control(x, t, yr, theta_hat)``, ``Law.dynamics(x, u, t)``, ``Law.adapt(x,
  theta_hat, t, yr)`` (adaptive laws): native, vectorised evaluation.
- ``Law.generate(target, ...)``, ``Law.write(target, out_dir, ...)``: code generation.
- ``simulate(system, **overrides)`` -> ``Simulation`` (``SimulationError`` when a run
  cannot complete).
- ``dataset(family, count, seed, output, shard=None, shards=None)`` ->
  ``DatasetReport``: certified rows in Parquet, as the ``dataset`` command writes them.

The ``baclns-codegen`` command installed with this package is the Rust command line.
See docs/python.md in the repository for a walkthrough.
"""

from ._native import (
    TARGETS,
    DatasetReport,
    Law,
    Simulation,
    SimulationError,
    System,
    SystemFileError,
    __version__,
    dataset,
    load,
    loads,
    simulate,
)

__all__ = [
    "TARGETS",
    "DatasetReport",
    "Law",
    "Simulation",
    "SimulationError",
    "System",
    "SystemFileError",
    "__version__",
    "dataset",
    "load",
    "loads",
    "simulate",
]
