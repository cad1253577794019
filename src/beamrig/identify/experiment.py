"""One identification: the log's segments, the modes, the fitted model, the config block.

Segments (``/step`` rows in the RUNNING phase, t from the first of them):

* ``excitation: hold`` (a tap test) and logs without an excitation: the free decay starts
  ``SETTLE_PERIODS`` after |w(0) − W| first reaches ``TAP_FRACTION`` of its largest value
  (the tap; or the start of a ringing run, whose largest value may come at any time when it
  is lightly damped) and runs to the end;
* ``excitation: chirp:F0:F1:T:AMP``: the chirp is the first T seconds (the base's
  response W to the logged command U gives the carriage mass), the free decay starts
  ``SETTLE_PERIODS`` loop periods after it (the hold takes over) and runs to the end.

The outputs are the tip sensor's relative displacement w(0) − W and rotation φ(0) (SI):
with the base held they are the clamped beam's free response.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BeamrigError, LogFormatError
from ..rig.phase import Phase
from .era import Mode, free_decay_modes
from .fit import BeamFit, MassFit, fit_base_mass, fit_eps_time, frf_bands

DEFAULT_MODES = 4  #: modes sought in the free decay
SETTLE_PERIODS = 20  #: loop periods after the chirp (or the tap) before the free decay is taken
TAP_FRACTION = 0.8  #: the tap is where |w(0) − W| first reaches this fraction of its largest
MIN_SAMPLES = 200  #: fewest samples of a free decay


@dataclass
class Identification:
    """What ``beamrig identify`` reports (:meth:`summary`) and writes (:meth:`config_block`)."""

    path: Path
    excitation: str | None
    modes: list[Mode]
    beam: BeamFit
    mass: MassFit | None
    physical: dict[str, float] | None  #: the logged model.physical (L, ρA used)
    logged: dict[str, float] = field(default_factory=dict)  #: the log's own ε, m

    def summary(self) -> dict[str, Any]:
        b, m = self.beam, self.mass
        out: dict[str, Any] = {
            "file": str(self.path), "excitation": self.excitation,
            "modes": [{"hz": md.hz, "zeta": md.zeta, "hz_std": md.hz_std, "zeta_std": md.zeta_std,
                       "model_hz": mh} for md, mh in zip(self.modes, b.model_hz)],
            "eps": b.eps, "eps_std": b.eps_std,
            "time_unit_s": b.time_unit_s, "time_unit_std_s": b.time_unit_std_s,
            "base_mass": None if m is None else m.base_mass,
            "base_mass_std": None if m is None else m.base_mass_std,
            "residual": b.residual,
            "frf_residual": None if m is None else m.residual,
            "logged_eps": self.logged.get("eps"), "logged_base_mass": self.logged.get("base_mass"),
        }
        phys = self.fitted_physical()
        if phys is not None:
            out["physical"] = phys
        return out

    def fitted_physical(self) -> dict[str, float] | None:
        """With the logged L and ρA: EI = ρA L⁴/T², κGA = EI/(ε L²), M = m ρA L/ε (kg)."""
        if self.physical is None:
            return None
        length, rho_a = self.physical["length"], self.physical["rho_A"]
        ei = rho_a * length ** 4 / self.beam.time_unit_s ** 2
        out = {"length": length, "rho_A": rho_a, "EI": ei, "kappa_G_A": ei / (self.beam.eps * length ** 2)}
        out["base_mass"] = (self.physical["base_mass"] if self.mass is None
                            else self.mass.base_mass * rho_a * length / self.beam.eps)
        if self.mass is not None:
            out["base_mass_std"] = self.mass.base_mass_std * rho_a * length / self.beam.eps
        return out

    def config_block(self) -> str:
        """A YAML ``model:`` block (and the identified modes as comments)."""
        lines = [f"# beamrig identify {self.path.name} ({self.excitation or 'free decay'}):"]
        for k, md in enumerate(self.modes, 1):
            lines.append(f"#   mode {k}: {md.hz:.6g} Hz (± {md.hz_std:.2g}), zeta {md.zeta:.4g} (± {md.zeta_std:.2g})")
        lines.append(f"#   eps {self.beam.eps:.6g} (± {self.beam.eps_std:.2g}), time unit "
                     f"{self.beam.time_unit_s:.6g} s, frequency residual {self.beam.residual:.2g}")
        lines.append("model:")
        phys = self.fitted_physical()
        if phys is not None:
            lines.append("  physical:")
            lines += [f"    {k}: {v:.9g}" for k, v in phys.items() if k != "base_mass_std"]
        else:
            base = self.mass.base_mass if self.mass is not None else self.logged.get("base_mass")
            lines += [f"  eps: {self.beam.eps:.9g}", f"  base_mass: {base:.9g}"]
        return "\n".join(lines) + "\n"


def identify(path: str | Path, *, modes: int = DEFAULT_MODES) -> Identification:
    """Identify the beam in the log at ``path`` (see the module docstring).

    BLAS runs on one thread here: the matrices are small (≤ 480², ~50 eigenproblems of
    160²), and on a busy 2-core host OpenBLAS' threads spin against each other (measured:
    a 12 s tap test took 30 s with two threads, 1.5 s with one).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _identify(path, modes)


def _identify(path: str | Path, modes: int) -> Identification:
    from ..log.reader import read_log
    from ..replay.what_if import logged_config

    if modes < 1:
        raise BeamrigError(f"--modes must be ≥ 1, got {modes}")
    contents = read_log(path)
    if contents.config is None:
        raise LogFormatError(f"{path}: no /config message (the log's head is missing)")
    cfg = logged_config(contents.config, f"{path}: the logged /config")
    steps = contents.steps.data
    running = steps[steps["phase"] == int(Phase.RUNNING)] if len(steps) else steps
    if running.size < MIN_SAMPLES:
        raise LogFormatError(f"{path}: {running.size} running /step records, need ≥ {MIN_SAMPLES}")
    t = running["t"] - running["t"][0]
    dt = float(np.median(np.diff(t)))
    spec = contents.metadata.get("beamrig", {}).get("excitation")
    chirp = _chirp(spec, path)
    rel = running["w0_m"] - running["base_w_m"]
    if chirp is not None:
        n_chirp = round(chirp[2] / dt)
        start = min(n_chirp + SETTLE_PERIODS, running.size)
    else:  # the tap: the first sample at TAP_FRACTION of the largest, then the contact's end
        mag = np.abs(rel - np.median(rel))
        start = int(np.argmax(mag >= TAP_FRACTION * mag.max())) + SETTLE_PERIODS
    if running.size - start < MIN_SAMPLES:
        raise LogFormatError(f"{path}: the free decay has {running.size - start} samples, "
                             f"need ≥ {MIN_SAMPLES} (record longer after the "
                             f"{'chirp' if chirp else 'tap'})")
    y = np.vstack([rel[start:], running["phi0_rad"][start:]])
    found = free_decay_modes(y, dt, modes)
    hz = np.array([m.hz for m in found])
    beam = fit_eps_time(hz, np.array([m.hz_std for m in found]), cfg.model.eps)
    physical = None
    if cfg.model.physical is not None:
        p = cfg.model.physical
        physical = {"length": p.length, "rho_A": p.rho_A, "base_mass": p.base_mass}
    mass = None
    if chirp is not None:
        f0, f1, _, _ = chirp
        bands, mag = frf_bands(running["base_w_m"][:n_chirp], running["u_n"][:n_chirp], dt, f0, f1)
        s = None if physical is None else beam.eps * beam.time_unit_s ** 2 / (physical["rho_A"] * physical["length"])
        zeta = float(np.mean([m.zeta for m in found]))
        mass = fit_base_mass(bands, mag, beam.eps, beam.time_unit_s, zeta, s, cfg.model.base_mass)
    return Identification(path=Path(path), excitation=spec, modes=found, beam=beam, mass=mass,
                          physical=physical,
                          logged={"eps": cfg.model.eps, "base_mass": cfg.model.base_mass})


def _chirp(spec: str | None, path) -> tuple[float, float, float, float] | None:
    if spec is None or spec == "hold":
        return None
    from ..rig.excitation import ExcitationSpec
    try:
        s = ExcitationSpec.parse(spec)
    except BeamrigError as exc:
        raise LogFormatError(f"{path}: the logged excitation {spec[:80]!r} is not valid: {exc}") from exc
    return (s.f0_hz, s.f1_hz, s.duration_s, s.amplitude_n) if s.kind == "chirp" else None
