"""derive() against `baclns-codegen law`, on every example."""

import json
import sys

import numpy as np

import pytest

import baclns_codegen as b
from conftest import EXAMPLES, ROOT, example_id, import_or_require, run


@pytest.mark.parametrize("path", EXAMPLES, ids=example_id)
def test_derive_equals_law_json(path, rust_cli):
    out = run([rust_cli, "law", str(path), "--format", "json"])
    assert out.returncode == 0, out.stderr
    want = json.loads(out.stdout)
    law = b.load(path).derive()
    assert law.to_dict() == want
    # The attributes are the JSON fields.
    assert law.law == want["law"]
    assert law.errors == want["errors"]
    assert law.virtual_controls == want["virtual_controls"]
    assert law.lyapunov == want["lyapunov"]
    assert law.lyapunov_derivative == want["lyapunov_derivative"]
    assert law.certificate == want["certificate"]
    assert law.warnings == want["warnings"]
    assert law.chain == want["chain"]
    assert law.states == want["states"]
    # The text and LaTeX renderings are the command's.
    for fmt, value in (("text", law.text), ("latex", law.latex)):
        out = run([rust_cli, "law", str(path), "--format", fmt])
        assert value == out.stdout


def test_pendulum_law_and_certificate():
    law = b.load(ROOT / "examples" / "pendulum.toml").derive()
    assert law.law == (
        "tau = b*omega + g*l*m*sin(theta) - k1*k2*l^2*m*theta - k1*l^2*m*omega"
        " - k2*l^2*m*omega - l^2*m*theta"
    )
    assert law.lyapunov == "1/2*z1^2 + 1/2*z2^2"
    assert law.lyapunov_derivative == "-k1*z1^2 - k2*z2^2"
    assert law.certificate["holds"] is True
    assert law.certificate["exact"] is True
    assert law.certificate["exact_method"] == "expansion"
    assert law.latex.startswith("\\begin{align*}")
    assert law.method == "backstepping"


def test_method_override():
    path = ROOT / "examples" / "pendulum.toml"
    system = b.load(path)
    assert system.derive("baclns").method == "baclns"
    with pytest.raises(ValueError, match="unknown method 'fancy', expected one of backstepping, baclns, adaptive"):
        system.derive("fancy")
    # The pendulum names no unknown: it has no adaptive law.
    with pytest.raises(b.SystemFileError) as info:
        system.derive("adaptive")
    assert info.value.file == str(path)


def test_adaptive_law_fields():
    law = b.load(ROOT / "examples" / "adaptive" / "pendulum_adaptive.toml").derive()
    assert law.method == "adaptive"
    assert law.unknown == ["a", "b"]
    assert law.estimates == ["a_hat", "b_hat"]
    assert law.adaptation_gains == {"gamma_a": 20.0, "gamma_b": 2.0}
    assert set(law.update_law) == {"a_hat", "b_hat"}
    plain = b.load(ROOT / "examples" / "pendulum.toml").derive()
    assert (plain.unknown, plain.estimates, plain.adaptation_gains, plain.update_law) == (None,) * 4


def test_loads_and_system_attributes():
    text = (ROOT / "examples" / "pendulum.toml").read_text()
    system = b.loads(text)
    assert system.file == "<string>"
    assert system.name == "pendulum"
    assert system.states == ["theta", "omega"]
    assert system.input == "tau"
    assert system.parameters == {"m": 1.0, "l": 1.0, "b": 0.1, "g": 9.81}
    assert system.gains == {"k1": 2.0, "k2": 3.0}
    assert b.loads(text, file="mine.toml").file == "mine.toml"
    assert system.derive().law == b.load(ROOT / "examples" / "pendulum.toml").derive().law


def test_to_sympy_evaluates_like_control():
    sympy = import_or_require("sympy")
    law = b.load(ROOT / "examples" / "pendulum.toml").derive()
    exprs = law.to_sympy()
    rhs = exprs["law"].rhs
    values = {**law.parameters, **law.gains, "theta": 0.3, "omega": -0.7}
    subs = {sympy.Symbol(k, real=True): v for k, v in values.items()}
    assert float(rhs.subs(subs)) == pytest.approx(law.control([0.3, -0.7]), rel=1e-12)
    z1, z2 = sympy.symbols("z1 z2", real=True)
    k1, k2 = sympy.symbols("k1 k2", real=True)
    assert sympy.simplify(exprs["lyapunov_derivative"] - (-k1 * z1**2 - k2 * z2**2)) == 0
    assert exprs["errors"][0] == sympy.Symbol("theta", real=True)
    assert "update_law" not in exprs


def test_to_sympy_update_law():
    sympy = import_or_require("sympy")
    law = b.load(ROOT / "examples" / "adaptive" / "pendulum_adaptive.toml").derive()
    exprs = law.to_sympy()
    assert set(exprs["update_law"]) == {"a_hat", "b_hat"}
    # The update law evaluated by SymPy equals Law.adapt.
    x, th, t = [0.3, -0.2], [9.0, 0.2], 0.7
    values = {**law.parameters, **law.gains, **law.adaptation_gains,
              "theta": x[0], "omega": x[1], "a_hat": th[0], "b_hat": th[1], "t": t}
    subs = {sympy.Symbol(k, real=True): v for k, v in values.items()}
    want = [float(exprs["update_law"][name].subs(subs)) for name in law.estimates]
    np.testing.assert_allclose(law.adapt(x, th, t=t), want, rtol=1e-12)


def test_to_sympy_without_sympy(monkeypatch):
    law = b.load(ROOT / "examples" / "pendulum.toml").derive()
    monkeypatch.setitem(sys.modules, "sympy", None)  # `import sympy` raises ImportError
    with pytest.raises(ImportError, match=r"Law.to_sympy\(\) needs SymPy: pip install sympy"):
        law.to_sympy()
