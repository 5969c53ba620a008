"""simulate() against `baclns-codegen simulate`, and code generation."""

import json
import sys

import numpy as np
import pytest

import baclns_codegen as b
from conftest import ROOT, import_or_require, run

PENDULUM = ROOT / "examples" / "pendulum.toml"
ADAPTIVE = ROOT / "examples" / "adaptive" / "pendulum_adaptive.toml"


def test_simulation_equals_cli_csv(rust_cli, tmp_path):
    out = run([rust_cli, "simulate", str(PENDULUM), "-o", str(tmp_path)])
    assert out.returncode == 0, out.stderr
    sim = b.simulate(b.load(PENDULUM))
    assert sim.csv() == (tmp_path / "pendulum.csv").read_text()
    sim.to_csv(tmp_path / "again.csv")
    assert (tmp_path / "again.csv").read_text() == (tmp_path / "pendulum.csv").read_text()
    # The metrics table is the one the command prints (before its `files:` line).
    assert out.stdout.startswith(sim.table)


@pytest.mark.parametrize("path", [PENDULUM, ADAPTIVE], ids=lambda p: p.name)
def test_metrics_equal_cli_json(path, rust_cli, tmp_path):
    out = run([rust_cli, "simulate", str(path), "--format", "json", "-o", str(tmp_path)])
    assert out.returncode == 0, out.stderr
    want = json.loads((tmp_path / f"{path.stem}.json").read_text())
    sim = b.simulate(path)
    assert sim.metrics == want["metrics"]
    assert sim.states == want["states"]


def test_adaptive_simulation(rust_cli, tmp_path):
    out = run([rust_cli, "simulate", str(ADAPTIVE), "-o", str(tmp_path)])
    assert out.returncode == 0, out.stderr
    law = b.load(ADAPTIVE).derive()
    sim = b.simulate(law)
    assert sim.csv() == (tmp_path / "pendulum_adaptive.csv").read_text()
    assert out.stdout.startswith(sim.table)
    # The estimates are the last columns of x, from [simulation] initial_estimate.
    m = len(sim)
    assert sim.states == ["theta", "omega", "a_hat", "b_hat"]
    assert sim.x.shape == (m, 4) and sim.z.shape == (m, 4)
    np.testing.assert_array_equal(sim.theta_hat, sim.x[:, 2:])
    np.testing.assert_array_equal(sim.theta_hat[0], [8.0, 0.3])
    # u is the law at the stored states and estimates.
    np.testing.assert_allclose(
        sim.u, law.control(sim.x[:, :2], t=sim.t, theta_hat=sim.theta_hat), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(sim.V, 0.5 * (sim.z**2).sum(axis=1), rtol=1e-12, atol=1e-15)
    other = b.simulate(law, t_final=1.0, initial_estimate=[9.81, 0.1], initial_state=[0.2, 0.0])
    np.testing.assert_array_equal(other.x[0], [0.2, 0.0, 9.81, 0.1])
    with pytest.raises(ValueError, match="initial_estimate: expected 2 values"):
        b.simulate(law, initial_estimate=[1.0])
    with pytest.raises(ValueError, match="initial_estimate: the law is not adaptive"):
        b.simulate(PENDULUM, initial_estimate=[1.0])
    with pytest.raises(ValueError, match=r"initial_state: expected 2 values \(one per state\), got 4"):
        b.simulate(law, initial_state=[0.2, 0.0, 9.81, 0.1])
    assert b.simulate(PENDULUM, t_final=0.1).theta_hat is None


def test_arrays_and_metrics():
    law = b.load(PENDULUM).derive()
    sim = b.simulate(law, t_final=2.0, dt=0.01)
    m = len(sim)
    assert m == 201
    assert sim.t.shape == (m,) and sim.t[-1] == pytest.approx(2.0)
    assert sim.x.shape == (m, 2) and sim.z.shape == (m, 2)
    assert sim.u.shape == (m,) and sim.V.shape == (m,)
    np.testing.assert_allclose(sim.x[0], [0.5, 0.0])
    # u is the law at the stored states (the simulation runs the same program, with the C
    # library's sin where Law.control computes four at a time: docs/python.md),
    # V = 1/2 |z|^2.
    np.testing.assert_allclose(sim.u, law.control(sim.x), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(sim.V, 0.5 * (sim.z**2).sum(axis=1), rtol=1e-12, atol=1e-15)
    assert set(sim.metrics) >= {"states", "z1", "control", "lyapunov"}
    assert set(sim.metrics["states"]) == {"theta", "omega"}
    assert sim.metrics["lyapunov"]["non_increasing"] is True
    assert b.simulate(PENDULUM, t_final=2.0, dt=0.01).csv() == sim.csv()


def test_overrides():
    system = b.load(PENDULUM)
    open_loop = b.simulate(system, open_loop=True, t_final=1.0, initial_state=[0.1, 0.0])
    assert np.all(open_loop.u == 0.0)
    np.testing.assert_allclose(open_loop.x[0], [0.1, 0.0])
    euler = b.simulate(system, integrator="euler", t_final=1.0)
    rk4 = b.simulate(system, t_final=1.0)
    assert not np.array_equal(euler.x, rk4.x)
    heavy = b.simulate(system, t_final=1.0, plant_parameters={"m": 2.0})
    assert not np.array_equal(heavy.x, rk4.x)
    with pytest.raises(ValueError, match="unknown parameter 'mass'"):
        b.simulate(system, plant_parameters={"mass": 2.0})
    with pytest.raises(ValueError, match="unknown integrator"):
        b.simulate(system, integrator="rk45")


def test_divergence_raises_with_partial_run():
    path = ROOT / "examples" / "baclns_failures" / "unstable_drift.toml"
    with pytest.raises(b.SimulationError) as info:
        b.simulate(b.load(path), method="baclns", t_final=100.0)
    e = info.value
    assert str(e).startswith(f"{path}: simulation: the simulation diverged at t = ")
    # The samples stored before the run stopped.
    partial = e.partial
    assert isinstance(partial, b.Simulation)
    assert 0 < len(partial) and partial.t[-1] < 100.0
    assert partial.x.shape == (len(partial), 2)
    assert np.max(np.abs(partial.x[-1])) > 1e3


def test_plot():
    matplotlib = import_or_require("matplotlib")
    matplotlib.use("Agg")
    sim = b.simulate(PENDULUM, t_final=1.0)
    fig = sim.plot()
    assert [ax.get_title() for ax in fig.axes] == [
        "states", "control tau", "errors", "Lyapunov function V"]
    # The curves are the run's arrays.
    theta, omega = fig.axes[0].get_lines()
    assert theta.get_label() == "theta"
    np.testing.assert_array_equal(theta.get_ydata(), sim.x[:, 0])
    np.testing.assert_array_equal(fig.axes[3].get_lines()[0].get_ydata(), sim.V)


def test_plot_adaptive():
    matplotlib = import_or_require("matplotlib")
    matplotlib.use("Agg")
    sim = b.simulate(ADAPTIVE, t_final=1.0)
    fig = sim.plot()
    assert fig.axes[0].get_title() == "states and estimates"
    assert [line.get_label() for line in fig.axes[2].get_lines()] == [
        "z1", "z2", "a_hat error (scaled)", "b_hat error (scaled)"]
    np.testing.assert_array_equal(fig.axes[0].get_lines()[2].get_ydata(), sim.theta_hat[:, 0])


def test_plot_without_matplotlib(monkeypatch):
    sim = b.simulate(PENDULUM, t_final=0.1)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setitem(sys.modules, "matplotlib.pyplot", None)
    with pytest.raises(ImportError, match=r"Simulation.plot\(\) needs matplotlib: pip install matplotlib"):
        sim.plot()


def test_generate_and_write(rust_cli, tmp_path):
    law = b.load(PENDULUM).derive()
    files = law.generate("c")
    assert sorted(files) == ["pendulum.c", "pendulum.h"]
    out = run([rust_cli, "--target", "c", "-o", str(tmp_path / "cli"), str(PENDULUM)])
    assert out.returncode == 0, out.stderr
    for name, text in files.items():
        assert (tmp_path / "cli" / name).read_text() == text
    single = law.generate("c", single_file=True)
    assert list(single.values())[0] == run([rust_cli, "--target", "c", str(PENDULUM)]).stdout
    rust = law.generate("rust", float="f32", no_std=True)
    assert "libm::" in rust["pendulum.rs"]
    written = law.write("matlab", tmp_path / "m")
    assert sorted(p.rsplit("/", 1)[1] for p in written) == [
        "pendulum_control.m", "pendulum_dynamics.m", "pendulum_params.m"]
    with pytest.raises(ValueError, match="single precision is not available for the python target"):
        law.generate("python", float="f32")
    with pytest.raises(ValueError, match="unknown target 'fortran'"):
        law.generate("fortran")
