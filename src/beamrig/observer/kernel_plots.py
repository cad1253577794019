"""Figures of the observer gain kernel: the paper's figs. 3 and 4, and the surface p(x, y).

matplotlib is imported only when a figure is drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import BeamrigError
from .kernel import Kernel


def _pyplot():
    try:
        import matplotlib
    except ModuleNotFoundError as exc:  # pragma: no cover - depends on the install
        raise BeamrigError("--plot needs matplotlib: pip install 'beamrig[plot]'") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_kernel(kernel: Kernel, outdir: str | Path) -> list[Path]:
    """Write ``fig3_kernel_p_x0.png``, ``fig4_kernel_py_x0.png``, ``kernel_surface.png``."""
    plt = _pyplot()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    label = f"ε = {kernel.eps:g}, Δx = {kernel.dx:g}, {kernel.method}"
    written = []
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
        written.append(_save(plt, fig, outdir / name))
    fig = plt.figure(figsize=(7, 5))
    ax = fig.add_subplot(projection="3d")
    xx, yy = np.meshgrid(kernel.x, kernel.x, indexing="ij")
    surface = np.where(yy <= xx, kernel.p, np.nan)  # the domain is 0 <= y <= x <= 1
    ax.plot_surface(xx, yy, surface, cmap="viridis", linewidth=0, antialiased=True)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("p")
    ax.set_title(f"Observer gain kernel p(x, y)\n{label}", fontsize=10)
    written.append(_save(plt, fig, outdir / "kernel_surface.png"))
    return written


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
