"""Law.control and Law.dynamics against the generated Python module, and at scale."""

import inspect
import math
import time

import numpy as np
import pytest

import baclns_codegen as b
from conftest import EXAMPLES, ROOT, example_id, import_file

ROWS = 1000


def generated_module(law, tmp_path):
    files = law.generate("python")
    (name, source), = files.items()
    path = tmp_path / name
    path.write_text(source)
    return import_file(path, f"generated_{law.name}")


def call(f, **values):
    """f called with the arguments it takes, by name (`t` comes first only when time
    enters, docs/interfaces); None where Python's math raises (the native code, like C,
    gives NaN or inf instead)."""
    names = [n for n in inspect.signature(f).parameters if n != "p"]
    missing = [n for n in names if n not in values]
    assert not missing, f"the generated function takes {missing}, not given"
    try:
        return f(**{n: values[n] for n in names})
    except (ValueError, ZeroDivisionError, OverflowError):
        return None


def close(got, want):
    if want is None:
        return not np.all(np.isfinite(got))
    want = np.asarray(want, dtype=float)
    both_nan = np.isnan(got) & np.isnan(want)
    ok = np.abs(got - want) <= 1e-12 * np.maximum(1.0, np.abs(want))
    return bool(np.all(ok | both_nan))


@pytest.mark.parametrize("path", EXAMPLES, ids=example_id)
def test_control_and_dynamics_equal_generated_python(path, tmp_path):
    law = b.load(path).derive()
    module = generated_module(law, tmp_path)
    rng = np.random.default_rng(15)
    n = law.n
    x = rng.uniform(-2.0, 2.0, size=(ROWS, n))
    t = rng.uniform(0.0, 10.0, size=ROWS)
    u = rng.uniform(-5.0, 5.0, size=ROWS)
    yr = rng.uniform(-1.0, 1.0, size=(ROWS, n + 1)) if law.external_reference else None
    got_u = law.control(x, t=t, yr=yr)
    got_f = law.dynamics(x, u, t=t)
    assert got_u.shape == (ROWS,)
    assert got_f.shape == (ROWS, n)
    bad = []
    for k in range(ROWS):
        row = {"t": float(t[k]), "x": list(x[k]), "u": float(u[k])}
        if yr is not None:
            row["yr"] = list(yr[k])
        want_u = call(module.control, **row)
        if not close(got_u[k], want_u):
            bad.append(("control", k, got_u[k], want_u))
        want_f = call(module.dynamics, **row)
        if not close(got_f[k], want_f):
            bad.append(("dynamics", k, got_f[k], want_f))
        # One row at a time gives the same values as the whole array.
        if k < 10:
            single = law.control(x[k], t=t[k], yr=None if yr is None else yr[k])
            assert isinstance(single, float)
            assert single == got_u[k] or (math.isnan(single) and math.isnan(got_u[k]))
            assert np.array_equal(law.dynamics(x[k], u[k], t=t[k]), got_f[k], equal_nan=True)
    assert not bad, bad[:5]


def test_million_states_vectorised(tmp_path):
    law = b.load(ROOT / "examples" / "pendulum.toml").derive()
    module = generated_module(law, tmp_path)
    rng = np.random.default_rng(6)
    x = rng.uniform(-3.0, 3.0, size=(1_000_000, 2))
    start = time.perf_counter()
    u = law.control(x)
    elapsed = time.perf_counter() - start
    assert u.shape == (1_000_000,)
    assert np.all(np.isfinite(u))
    # A sample of the rows against the generated module.
    for k in rng.integers(0, len(x), size=200):
        assert close(u[k], module.control(list(x[k])))
    # The time is reported, not asserted (docs/benchmarks.md has the measurements).
    print(f"Law.control on 10^6 pendulum states: {elapsed * 1e3:.1f} ms")
    f = law.dynamics(x, u)
    assert f.shape == (1_000_000, 2)
    assert np.array_equal(f[:, 0], x[:, 1])


def test_argument_checks():
    law = b.load(ROOT / "examples" / "pendulum.toml").derive()
    with pytest.raises(ValueError, match=r"expected shape \(2,\) or \(m, 2\)"):
        law.control(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="t: expected a number or an array of shape"):
        law.control(np.zeros((4, 2)), t=np.zeros(3))
    with pytest.raises(ValueError, match="not external"):
        law.control([0.0, 0.0], yr=[0.0, 0.0, 0.0])
    with pytest.raises(TypeError, match="theta_hat"):
        law.control([0.0, 0.0], theta_hat=[1.0])
    # Lists and integer arrays are accepted.
    assert law.control([[1, 0]])[0] == law.control(np.array([1.0, 0.0]))
    external = b.load(ROOT / "examples" / "jerk_external.toml").derive()
    with pytest.raises(ValueError, match="external reference"):
        external.control([0.0, 0.0, 0.0])


def test_input_limits_clamp():
    path = ROOT / "examples" / "ship_autopilot.toml"
    law = b.load(path).derive()
    assert law.input_limits is not None, "ship_autopilot.toml should have input_limits"
    lo, hi = law.input_limits
    rng = np.random.default_rng(1)
    # Far from the origin the law saturates both ways; near it, it does not.
    x = np.vstack([rng.uniform(-50, 50, size=(500, law.n)),
                   rng.uniform(-1e-3, 1e-3, size=(500, law.n))])
    u = law.control(x)
    assert u.min() == lo and u.max() == hi
    inside = (u > lo) & (u < hi)
    assert np.all(inside[500:])
