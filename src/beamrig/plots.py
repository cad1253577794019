"""Figures (PNG) for simulations and replays; matplotlib is imported lazily.

Each function takes results and an output folder and returns the paths it wrote.
Figure numbers refer to the paper where a figure reproduces one of its figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _pyplot():
    try:
        import matplotlib
    except ModuleNotFoundError as exc:  # pragma: no cover - depends on the install
        from .errors import BeamrigError
        raise BeamrigError("--plot needs matplotlib: pip install 'beamrig[plot]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, outdir: Path, name: str, written: list[Path]) -> None:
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
    plt = _pyplot()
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
    _save(fig, outdir, f"{prefix}tip_force.png", written)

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
    _save(fig, outdir, f"{prefix}norm.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, result.storage, label="V (9)")
    ax.plot(t, result.lyapunov, label="V + c0 W²/2")
    ax.set_xlabel("t")
    ax.set_ylabel("energy")
    ax.legend(fontsize=8)
    ax.set_title(f"Storage function ({label})")
    _save(fig, outdir, f"{prefix}energy.png", written)

    fig = plt.figure(figsize=(7, 5))
    surface(fig.add_subplot(projection="3d"), x, t, result.w, f"w(x,t) ({label})", every)
    _save(fig, outdir, f"{prefix}surface.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    snapshots(ax, x, t, result.w, f"Snapshots ({label})")
    _save(fig, outdir, f"{prefix}snapshots.png", written)
    plt.close("all")
    return written


def plot_run(contents, outdir: str | Path) -> list[Path]:
    """Figures of a live run from its log: tip and force, V̂, ŵ surface, loop timing."""
    plt = _pyplot()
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
    _save(fig, outdir, "run_tip_force.png", written)

    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(t, np.maximum(steps["v_hat"], 1e-16))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("V̂ (model units)")
    ax.set_title("Estimated storage function")
    _save(fig, outdir, "run_energy.png", written)

    if len(contents.shapes) and contents.shape_x is not None:
        shapes = contents.shapes.data
        ts = (contents.shapes.log_time_ns - contents.shapes.log_time_ns[0]) / 1e9
        fig = plt.figure(figsize=(7, 5))
        surface(fig.add_subplot(projection="3d"), contents.shape_x, ts, shapes,
                "Observer estimate ŵ(x,t)", max(1, len(ts) // 200))
        _save(fig, outdir, "run_estimate_surface.png", written)

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.5))
    for ax, name, label in zip(axes, ("lateness_us", "latency_us", "compute_us"),
                               ("wake-up lateness", "sensor → command", "compute")):
        data = steps[name][np.isfinite(steps[name])]
        if data.size:
            ax.hist(data, bins=100, log=True)
        ax.set_xlabel(f"{label} [µs]")
    axes[0].set_ylabel("cycles")
    _save(fig, outdir, "run_timing.png", written)
    plt.close("all")
    return written


def plot_kernel(kernel, outdir: str | Path) -> list[Path]:
    """The observer gain kernel: the paper's figs. 3 and 4 and the surface p(x, y)."""
    plt = _pyplot()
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
        _save(fig, outdir, name, written)
    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    xx, yy = np.meshgrid(kernel.x, kernel.x, indexing="ij")
    surface = np.where(yy <= xx, kernel.p, np.nan)  # the domain is 0 <= y <= x <= 1
    ax.plot_surface(xx, yy, surface, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("p")
    ax.set_title(f"Observer gain kernel p(x, y)\n{label}", fontsize=10)
    _save(fig, outdir, "kernel_surface.png", written)
    plt.close("all")
    return written
