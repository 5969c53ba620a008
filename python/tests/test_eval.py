"""Law.control and Law.dynamics against the generated Python module, and at scale."""

import inspect
import math
import time

import numpy as np
import pytest

import baclns_codegen as b
from conftest import EXAMPLES, EXTRA, ROOT, example_id, import_file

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


@pytest.mark.parametrize("path", EXAMPLES + EXTRA, ids=example_id)
def test_control_and_dynamics_equal_generated_python(path, tmp_path):
    law = b.load(path).derive()
    module = generated_module(law, tmp_path)
    rng = np.random.default_rng(15)
    n = law.n
    x = rng.uniform(-2.0, 2.0, size=(ROWS, n))
    t = rng.uniform(0.0, 10.0, size=ROWS)
    u = rng.uniform(-5.0, 5.0, size=ROWS)
    yr = rng.uniform(-1.0, 1.0, size=(ROWS, n + 1)) if law.external_reference else None
    adaptive = law.estimates is not None
    # Estimates around the nominal values of the unknowns.
    theta_hat = None
    if adaptive:
        nominal = np.array([law.parameters[name] for name in law.unknown])
        theta_hat = nominal * rng.uniform(0.5, 1.5, size=(ROWS, len(nominal)))
    got_u = law.control(x, t=t, yr=yr, theta_hat=theta_hat)
    got_f = law.dynamics(x, u, t=t)
    got_a = law.adapt(x, theta_hat, t=t, yr=yr) if adaptive else None
    assert got_u.shape == (ROWS,)
    assert got_f.shape == (ROWS, n)
    assert hasattr(module, "adapt") == adaptive
    bad = []
    for k in range(ROWS):
        row = {"t": float(t[k]), "x": list(x[k]), "u": float(u[k])}
        if yr is not None:
            row["yr"] = list(yr[k])
        if adaptive:
            row["theta_hat"] = list(theta_hat[k])
        want_u = call(module.control, **row)
        if not close(got_u[k], want_u):
            bad.append(("control", k, got_u[k], want_u))
        want_f = call(module.dynamics, **row)
        if not close(got_f[k], want_f):
            bad.append(("dynamics", k, got_f[k], want_f))
        if adaptive:
            want_a = call(module.adapt, **row)
            if not close(got_a[k], want_a):
                bad.append(("adapt", k, got_a[k], want_a))
        # One row at a time gives the same values as the whole array.
        if k < 10:
            one = {"t": t[k], "yr": None if yr is None else yr[k],
                   "theta_hat": None if theta_hat is None else theta_hat[k]}
            single = law.control(x[k], **one)
            assert isinstance(single, float)
            assert single == got_u[k] or (math.isnan(single) and math.isnan(got_u[k]))
            assert np.array_equal(law.dynamics(x[k], u[k], t=t[k]), got_f[k], equal_nan=True)
            if adaptive:
                assert np.array_equal(law.adapt(x[k], **one), got_a[k], equal_nan=True)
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


def test_vectorised_sin_and_cos_against_math():
    """The kernel computes sin and cos four at a time (python/src/vmath.rs): within 2 ulp
    of the C library (Python's math), 1e-24 near their zeros, for |x| <= 65536; beyond
    that, and for inf and NaN, the C library's own values."""
    law = b.load(ROOT / "python" / "tests" / "systems" / "trig.toml").derive()
    rng = np.random.default_rng(4)
    k = np.arange(-41000, 41001)
    special = [0.0, -0.0, 5e-324, 1e-300, 1e-8, np.pi, np.pi / 2, 65535.9, 65536.0,
               np.nextafter(65536.0, np.inf), 1e6, -1e15, 1e300, np.inf, -np.inf, np.nan]
    x1 = np.concatenate([
        rng.uniform(-4, 4, 100_000),
        rng.uniform(-65536, 65536, 100_000),
        k * (np.pi / 2),                        # near the zeros of sin and cos
        special,
    ])
    # dynamics = [x2 + sin(x1), u + cos(x1)] at x2 = u = 0
    got = law.dynamics(np.column_stack([x1, np.zeros_like(x1)]), 0.0)
    for column, f in ((0, math.sin), (1, math.cos)):
        want = np.array([f(v) if math.isfinite(v) else math.nan for v in x1])
        err = np.abs(got[:, column] - want)
        bound = 2 * np.spacing(np.abs(want)) + 1e-24
        bad = ~((err <= bound) | (np.isnan(want) & np.isnan(got[:, column])))
        assert not bad.any(), list(zip(x1[bad][:5], got[bad, column][:5], want[bad][:5]))
        beyond = ~(np.abs(x1) <= 65536)
        assert np.array_equal(got[beyond, column], want[beyond], equal_nan=True)
    # One state alone gives its value in an array.
    for i in range(0, len(x1), 997):
        assert np.array_equal(law.dynamics([x1[i], 0.0], 0.0), got[i], equal_nan=True)


def test_argument_checks():
    law = b.load(ROOT / "examples" / "pendulum.toml").derive()
    with pytest.raises(ValueError, match=r"expected shape \(2,\) or \(m, 2\)"):
        law.control(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="t: expected a number or an array of shape"):
        law.control(np.zeros((4, 2)), t=np.zeros(3))
    with pytest.raises(ValueError, match="not external"):
        law.control([0.0, 0.0], yr=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r'theta_hat: the law is not adaptive \(method "backstepping"\)'):
        law.control([0.0, 0.0], theta_hat=[1.0])
    with pytest.raises(ValueError, match="adapt: the law is not adaptive"):
        law.adapt([0.0, 0.0], [1.0])
    # Lists and integer arrays are accepted.
    assert law.control([[1, 0]])[0] == law.control(np.array([1.0, 0.0]))
    # t and u: a number (also a NumPy scalar or a 0-d array) for every row, or one per row.
    x = np.random.default_rng(2).uniform(-1, 1, size=(5, 2))
    f = law.dynamics(x, np.full(5, 0.25), t=np.full(5, 1.5))
    for u, t in ((0.25, 1.5), (np.float64(0.25), 1), (np.array(0.25), np.array(1.5)), ([0.25] * 5, None)):
        assert np.array_equal(law.dynamics(x, u, t=t), f)
    assert np.array_equal(law.control(x, t=2.0), law.control(x))
    with pytest.raises(ValueError, match=r"u: expected a number or an array of shape \(5,\), got shape \[1\]"):
        law.dynamics(x, [0.25])
    external = b.load(ROOT / "examples" / "jerk_external.toml").derive()
    with pytest.raises(ValueError, match="external reference"):
        external.control([0.0, 0.0, 0.0])


def test_adaptive_arguments():
    law = b.load(ROOT / "examples" / "adaptive" / "pendulum_adaptive.toml").derive()
    x = np.random.default_rng(5).uniform(-1, 1, size=(6, 2))
    with pytest.raises(ValueError, match=r"theta_hat: the law is adaptive: pass the estimates of a_hat, b_hat \(2 values, or an \(6, 2\) array\)"):
        law.control(x, t=0.5)
    with pytest.raises(ValueError, match=r"theta_hat: expected shape \(2,\) or \(6, 2\), got \[3\]"):
        law.control(x, t=0.5, theta_hat=[1.0, 2.0, 3.0])
    # One vector of estimates for every row, or one row of estimates per state.
    th = [9.0, 0.2]
    u = law.control(x, t=0.5, theta_hat=th)
    assert np.array_equal(u, law.control(x, t=0.5, theta_hat=np.tile(th, (6, 1))))
    a = law.adapt(x, th, t=0.5)
    assert a.shape == (6, 2)
    assert law.adapt(x[0], th, t=0.5).shape == (2,)
    # The estimates enter the control.
    assert not np.array_equal(u, law.control(x, t=0.5, theta_hat=[12.0, 0.05]))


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
