"""``Simulation.plot()``: the run's states, control, errors and V (matplotlib is optional)."""


def plot(sim):
    """See ``Simulation.plot``."""
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - exercised without matplotlib installed
        raise ImportError(
            "Simulation.plot() needs matplotlib: pip install matplotlib "
            "(or pip install 'baclns-codegen[plot]')"
        ) from e
    t = sim.t
    # An adaptive law's estimates are the last columns of x and z.
    p = 0 if sim.theta_hat is None else sim.theta_hat.shape[1]
    n = len(sim.states) - p
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True, constrained_layout=True)
    ax = axes[0][0]
    for i, name in enumerate(sim.states):
        ax.plot(t, sim.x[:, i], label=name, linestyle="--" if i >= n else "-")
    ax.set_title("states" if p == 0 else "states and estimates")
    ax.legend()
    ax = axes[0][1]
    ax.plot(t, sim.u)
    ax.set_title(f"control {sim.input}")
    ax = axes[1][0]
    for i in range(n + p):
        label = f"z{i + 1}" if i < n else f"{sim.states[i]} error (scaled)"
        ax.plot(t, sim.z[:, i], label=label, linestyle="--" if i >= n else "-")
    ax.set_title("errors")
    ax.legend()
    ax = axes[1][1]
    ax.plot(t, sim.V)
    ax.set_title("Lyapunov function V")
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{sim.name}: {sim.law}", fontsize="small")
    return fig
