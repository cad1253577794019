"""Figures (PNG) for simulations, live runs, kernels and replays; matplotlib is imported lazily.

Each function takes results and an output folder and returns the paths it wrote.
Figure numbers refer to the paper where a figure reproduces one of its figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, or a one-line error naming the extra."""
    try:
        import matplotlib
    except ModuleNotFoundError as exc:  # pragma: no cover - depends on the install
        from .errors import BeamrigError
        raise BeamrigError("--plot needs matplotlib: pip install 'beamrig[plot]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, outdir: Path, name: str, written: list[Path]) -> None:
    """Write ``fig`` as ``outdir/name`` (PNG), append the path to ``written``, free the figure."""
    path = outdir / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    written.append(path)
    fig.clf()


def surface(ax, x: np.ndarray, t: np.ndarray, w: np.ndarray, title: str, every: int = 1) -> None:
    """w(x, t) as a 3-D surface (paper figs. 8, 10, 12)."""
    xx, tt = np.meshgrid(x, t[::every])
    ax.plot_surface(xx, tt, w[::every], cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("x")
    ax.set_ylabel("t")
    ax.set_zlabel("w")
    ax.set_title(title)


def snapshots(ax, x: np.ndarray, t: np.ndarray, w: np.ndarray, title: str, count: int = 9) -> None:
    """w(x) at ``count`` equally spaced times (paper figs. 15, 16)."""
    for j in np.linspace(0, t.size - 1, count).astype(int):
        ax.plot(x, w[j], label=f"t = {t[j]:.2f}")
    ax.set_xlabel("x (tip at 0, base at 1)")
    ax.set_ylabel("w")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=3)


def plot_simulation(result, outdir: str | Path, prefix: str = "") -> list[Path]:
    """Tip and force, norms, energy, surface and snapshots of one simulation."""
    plt = pyplot()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    t, x = result.t, result.x
    label = f"{result.scheme} scheme, {result.base} base"
    every = max(1, t.size // 200)

    fig, ax1 = plt.subplots(figsize=(7, 4))
    ax1.plot(t, result.tip, label="tip displacement w(0,t)")
    ax1.set_xlabel("t")
    ax1.set_ylabel("w(0,t)")
    ax2 = ax1.twinx()
    ax2.plot(t, result.force, color="C1", label="control force U(t)")
    ax2.set_ylabel("U")
    fig.legend(loc="upper right", fontsize=8)
    ax1.set_title(f"Tip displacement and control action ({label})")
    save(fig, outdir, f"{prefix}tip_force.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, result.norm, label="grid norm (46)")
    ax.plot(t, result.scaled_norm, label="√Δx-scaled norm")
    ax.axhline(0.02 * result.norm.max(), color="k", lw=0.6, ls="--", label="2 % of max")
    ts = result.settling_time
    if np.isfinite(ts):
        ax.axvline(ts, color="C3", lw=0.8, label=f"settling {ts:.2f}")
    ax.set_xlabel("t")
    ax.set_ylabel("‖w‖")
    ax.legend(fontsize=8)
    ax.set_title(f"L2 norm ({label})")
    save(fig, outdir, f"{prefix}norm.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, result.storage, label="V (9)")
    ax.plot(t, result.lyapunov, label="V + c0 W²/2")
    ax.set_xlabel("t")
    ax.set_ylabel("energy")
    ax.legend(fontsize=8)
    ax.set_title(f"Storage function ({label})")
    save(fig, outdir, f"{prefix}energy.png", written)

    fig = plt.figure(figsize=(7, 5))
    surface(fig.add_subplot(projection="3d"), x, t, result.w, f"w(x,t) ({label})", every)
    save(fig, outdir, f"{prefix}surface.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    snapshots(ax, x, t, result.w, f"Snapshots ({label})")
    save(fig, outdir, f"{prefix}snapshots.png", written)
    plt.close("all")
    return written


def plot_run(contents, outdir: str | Path) -> list[Path]:
    """Figures of a live run from its log: tip and force, V̂, ŵ surface, loop timing."""
    plt = pyplot()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    steps = contents.steps.data
    if steps.size == 0:
        return written
    t = steps["t"]

    fig, ax1 = plt.subplots(figsize=(7, 4))
    ax1.plot(t, steps["w0_m"] * 1e3, label="tip w(0) [mm]")
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("w(0) [mm]")
    ax2 = ax1.twinx()
    ax2.plot(t, steps["u_n"], color="C1", label="force command U [N]")
    ax2.set_ylabel("U [N]")
    fig.legend(loc="upper right", fontsize=8)
    ax1.set_title("Live run: tip displacement and force command")
    save(fig, outdir, "run_tip_force.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(t, np.maximum(steps["v_hat"], 1e-16))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V̂ (model units)")
    ax.set_title("Estimated storage function")
    save(fig, outdir, "run_energy.png", written)

    if len(contents.shapes) and contents.shape_x is not None:
        shapes = contents.shapes.data
        ts = (contents.shapes.log_time_ns - contents.shapes.log_time_ns[0]) / 1e9
        fig = plt.figure(figsize=(7, 5))
        surface(fig.add_subplot(projection="3d"), contents.shape_x, ts, shapes,
                "Observer estimate ŵ(x,t)", max(1, len(ts) // 200))
        save(fig, outdir, "run_estimate_surface.png", written)

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    for ax, name, label in zip(axes, ("lateness_us", "latency_us", "compute_us"),
                               ("wake-up lateness", "sensor → command", "compute")):
        data = steps[name][np.isfinite(steps[name])]
        if data.size:
            ax.hist(data, bins=100, log=True)
        ax.set_xlabel(f"{label} [µs]")
    axes[0].set_ylabel("cycles")
    save(fig, outdir, "run_timing.png", written)
    plt.close("all")
    return written


def plot_kernel(kernel, outdir: str | Path) -> list[Path]:
    """The observer gain kernel: the paper's figs. 3 and 4 and the surface p(x, y)."""
    plt = pyplot()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    label = f"ε = {kernel.eps:g}, Δx = {kernel.dx:g}, {kernel.method}"
    written: list[Path] = []
    for name, values, ylabel, title in (
        ("fig3_kernel_p_x0.png", kernel.p_x0, "p(x, 0)", "Observer gain p(x, 0) (paper fig. 3)"),
        ("fig4_kernel_py_x0.png", kernel.py_x0, "p_y(x, 0)", "Observer gain p_y(x, 0) (paper fig. 4)"),
    ):
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(kernel.x, values)
        ax.set_xlabel("x (tip at 0, base at 1)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title}\n{label}", fontsize=10)
        ax.grid(True, alpha=0.3)
        save(fig, outdir, name, written)
    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    xx, yy = np.meshgrid(kernel.x, kernel.x, indexing="ij")
    surface = np.where(yy <= xx, kernel.p, np.nan)  # the domain is 0 <= y <= x <= 1
    ax.plot_surface(xx, yy, surface, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("p")
    ax.set_title(f"Observer gain kernel p(x, y)\n{label}", fontsize=10)
    save(fig, outdir, "kernel_surface.png", written)
    plt.close("all")
    return written


def plot_observer(result, companions, outdir: str | Path) -> list[Path]:
    """The paper's figures 3, 4 and 7–16 around an observer-based run.

    ``companions`` are the runs the figures compare it with
    (:func:`beamrig.offline.observed.companion_runs`): ``collocated``, ``free`` and
    ``free_observed`` (U = 0, base clamped) and the gain ``kernel`` (None for an
    observer without one).
    """
    from .model.beam import grid_norm, initial_shape

    cfg = result.config
    plt = pyplot()
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    o = cfg.observer
    from .observers import observer_row

    label = observer_row(result.extra["observer_kind"]).figure_label.format(observer=o)
    written: list[Path] = []
    if companions.kernel is not None:  # figures 3-4; the modal observer has no kernel
        written = plot_kernel(companions.kernel, out)
    collocated, free = companions.collocated, companions.free
    free_observed = companions.free_observed
    t, x = result.t, result.x
    every = max(1, t.size // 200)
    w_hat = result.extra["observer_w_hat"]

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(x, initial_shape(x, cfg.initial.shape_amplitude), label="w(x,0) (44)")
    ax.plot(x, -initial_shape(x, cfg.initial.shape_amplitude), "--",
            label="(45): used as w_t(x,0) only with initial.velocity=paper_wt")
    ax.plot(x, w_hat[0], ":", label=f"observer start ({o.initial_scale:g}×)")
    ax.set_xlabel("x")
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 7: initial conditions (initial.velocity = {cfg.initial.velocity})")
    save(fig, out, "fig07_initial_conditions.png", written)

    for name, title, data in (("fig08_surface_uncontrolled.png", "Fig. 8: beam without controller (clamped base)",
                               free),
                              ("fig10_surface_controlled.png", "Fig. 10: beam with the controller", collocated),
                              ("fig12_surface_observer.png", "Fig. 12: beam with the observer-based controller",
                               result)):
        fig = plt.figure(figsize=(7, 5))
        surface(fig.add_subplot(projection="3d"), x, t, data.w, title, every)
        save(fig, out, name, written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, free.tip)
    ax.set_xlabel("t")
    ax.set_ylabel("w(0,t)")
    ax.set_title("Fig. 9: tip displacement, uncontrolled (clamped base)")
    save(fig, out, "fig09_tip_uncontrolled.png", written)

    fig, ax1 = plt.subplots(figsize=(7, 4))
    ax1.plot(t, result.tip, label="tip w(0,t)")
    ax2 = ax1.twinx()
    ax2.plot(t, result.force, color="C1", label="U(t)")
    ax1.set_xlabel("t")
    fig.legend(fontsize=8)
    ax1.set_title("Fig. 11: tip displacement and control action")
    save(fig, out, "fig11_tip_and_control.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, collocated.norm, label=f"plant, collocated law (settles {collocated.settling_time:.2f})")
    ax.plot(t, result.norm, "--", label=f"plant, observer-based law (settles {result.settling_time:.2f})")
    ax.plot(t, grid_norm(w_hat), ":", label="estimate ŵ")
    ax.set_xlabel("t")
    ax.set_ylabel("‖w‖ (46)")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 13: L2 norms with/without the observer")
    save(fig, out, "fig13_norms.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, result.extra["observer_error_norm"],
            label=f"{label} observer (settles "
                  f"{result.extra['observer_error_settling_time_s']:.2f})")
    ax.set_yscale("log")
    ax.set_xlabel("t")
    ax.set_ylabel("‖w − ŵ‖")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 14: observer error")
    save(fig, out, "fig14_observer_error.png", written)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    snapshots(axes[0], x, t, free.w, "Fig. 15: uncontrolled, without observer")
    snapshots(axes[1], x, t, free_observed.extra["observer_w_hat"], "uncontrolled, observer estimate")
    save(fig, out, "fig15_snapshots_uncontrolled.png", written)

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    snapshots(axes[0], x, t, collocated.w, "Fig. 16: controlled, collocated")
    snapshots(axes[1], x, t, result.w, "controlled, observer-based")
    save(fig, out, "fig16_snapshots_controlled.png", written)
    plt.close("all")
    return written
