"""One identification: the log's segments, the modes, the fitted model, the config block.

Segments (``/step`` rows in the RUNNING phase, t from the first of them):

* ``excitation: hold`` (a tap test) and logs without an excitation: the free decay starts
  at the release (:mod:`.segment`: the end of a held deflection, or the crest of the first
  swing after a tap) and runs to the end, or to a second tap; ``--start``/``--end`` choose it;
* ``excitation: chirp:F0:F1:T:AMP``: the chirp is the first T seconds (the base's
  response W to the logged command U gives the carriage mass), the free decay starts
  ``SETTLE_PERIODS`` loop periods after it (the hold takes over) and runs to the end.

The outputs are the tip sensor's relative displacement w(0) − W and rotation φ(0) (SI):
with the base held they are the clamped beam's free response.

What the fit determines: a parameter whose fit ends at a bound or whose value is not
``DETERMINED`` σ above zero is reported ``determined: false`` and never written; κGA
(from ε) and the carriage mass (from a chirp) then come from ``base`` (the material's
config) or are left out of the block with a comment saying why.
"""

from __future__ import annotations

import math

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BeamrigError, LogFormatError
from ..rig.phase import Phase
from ..units import beam_masses, compliance_unit, kg_per_mass_unit, stiffnesses_from_fit
from .era import Mode, free_decay_modes
from .fit import (
    DETERMINED,
    EULER_BERNOULLI_RATIO,
    BeamFit,
    MassFit,
    fit_base_mass,
    fit_eps_time,
    frf_bands,
)
from .segment import Segment, choose

DEFAULT_MODES = 4  #: modes sought in the free decay
SETTLE_PERIODS = 20  #: loop periods after the chirp before the free decay is taken
MIN_SAMPLES = 200  #: fewest samples of a free decay


@dataclass(frozen=True)
class Parameter:
    """One identified quantity: its value, 1-σ, whether the data fix it, and why not."""

    value: float | None
    std: float | None
    determined: bool
    why: str

    def summary(self) -> dict[str, Any]:
        return {"value": self.value, "std": self.std, "determined": self.determined, "why": self.why}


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
    segment: Segment | None = None
    tip_mass_kg: float | None = None
    base: dict[str, float] | None = None  #: --base-config's model.physical (κGA, M when not determined)
    base_name: str | None = None
    warnings: list[str] = field(default_factory=list)

    def parameters(self) -> dict[str, Parameter]:
        b, m = self.beam, self.mass
        out = {"eps": Parameter(b.eps, b.eps_std, b.eps_determined, b.eps_why)}
        t_ok = b.time_unit_s > DETERMINED * b.time_unit_std_s
        out["time_unit_s"] = Parameter(b.time_unit_s, b.time_unit_std_s, t_ok,
                                       "from f of the matched modes" if t_ok else
                                       "time_unit_std_s is not well below the time unit")
        if m is None:
            out["base_mass"] = Parameter(None, None, False, "no chirp in this log: the carriage "
                                         "mass moves no mode of the clamped beam")
        else:
            ok = m.base_mass > DETERMINED * m.base_mass_std
            out["base_mass"] = Parameter(m.base_mass, m.base_mass_std, ok, "from the chirp's |W/U|" if ok
                                         else "base_mass_std is not well below base_mass")
        phys = self._fitted_si()
        if phys is not None:
            ei, kga, mass_kg, mass_std = phys
            out["EI"] = Parameter(ei, 2 * ei * b.time_unit_std_s / b.time_unit_s, t_ok,
                                  "EI = rho_A L^4 / T^2")
            out["kappa_G_A"] = Parameter(kga, None if not math.isfinite(b.eps_std) else
                                         kga * b.eps_std / b.eps, b.eps_determined,
                                         "kappa_G_A = EI/(eps L^2)" if b.eps_determined else
                                         f"eps not determined ({b.eps_why})")
            out["base_mass_kg"] = Parameter(mass_kg, mass_std, out["base_mass"].determined,
                                            out["base_mass"].why)
        return out

    def _fitted_si(self):
        if self.physical is None:
            return None
        length, rho_a = self.physical["length"], self.physical["rho_A"]
        ei, kga = stiffnesses_from_fit(length, rho_a, self.beam.eps, self.beam.time_unit_s)
        if self.mass is None:
            return ei, kga, None, None
        per = kg_per_mass_unit(length, rho_a, self.beam.eps)
        return ei, kga, self.mass.base_mass * per, self.mass.base_mass_std * per

    def summary(self) -> dict[str, Any]:
        b, m = self.beam, self.mass
        out: dict[str, Any] = {
            "file": str(self.path), "excitation": self.excitation,
            "segment": None if self.segment is None else self.segment.summary(),
            "modes": [{"hz": md.hz, "zeta": md.zeta, "hz_std": md.hz_std, "zeta_std": md.zeta_std,
                       "model_hz": mh, "model": n}
                      for md, mh, n in zip(self.modes, b.model_hz, b.numbers)],
            "gaps": b.gaps,
            "eps": b.eps, "eps_std": b.eps_std,
            "time_unit_s": b.time_unit_s, "time_unit_std_s": b.time_unit_std_s,
            "base_mass": None if m is None else m.base_mass,
            "base_mass_std": None if m is None else m.base_mass_std,
            "residual": b.residual,
            "frf_residual": None if m is None else m.residual,
            "logged_eps": self.logged.get("eps"), "logged_base_mass": self.logged.get("base_mass"),
            "tip_mass_kg": self.tip_mass_kg,
            "parameters": {k: p.summary() for k, p in self.parameters().items()},
            "warnings": list(self.warnings),
        }
        phys = self.fitted_physical()
        if phys is not None:
            out["physical"] = phys
        return out

    def fitted_physical(self) -> dict[str, float | None] | None:
        """With the logged L and ρA: EI = ρA L⁴/T²; κGA = EI/(ε L²) and M (kg) where the fit
        determines them, else --base-config's, else None (see :meth:`sources`)."""
        if self.physical is None:
            return None
        params = self.parameters()
        out: dict[str, float | None] = {"length": self.physical["length"], "rho_A": self.physical["rho_A"],
                                        "EI": params["EI"].value}
        for key, name in (("kappa_G_A", "kappa_G_A"), ("base_mass", "base_mass_kg")):
            p = params[name]
            out[key] = p.value if p.determined else (None if self.base is None else self.base[key])
        if self.mass is not None:
            out["base_mass_std"] = params["base_mass_kg"].std
        return out

    def sources(self) -> dict[str, str]:
        """Where each written physical value comes from, or why it is left out."""
        params, out = self.parameters(), {}
        for key, name in (("kappa_G_A", "kappa_G_A"), ("base_mass", "base_mass_kg")):
            p = params[name]
            if p.determined:
                out[key] = "identified"
            elif self.base is not None:
                out[key] = f"from --base-config {self.base_name} (not determined: {p.why})"
            else:
                out[key] = (f"not determined ({p.why}); left out: keep your config's "
                            f"(the material's), or give --base-config")
        return out

    def config_block(self) -> str:
        """A YAML ``model:`` block (``plant.tip_mass_kg`` with a tip mass; the modes as comments)."""
        seg = self.segment
        lines = [f"# beamrig identify {self.path.name} ({self.excitation or 'free decay'})"
                 + ("" if seg is None else f", free decay {seg.start_s:.3f}–{seg.end_s:.3f} s: {seg.why}")]
        for md, n in zip(self.modes, self.beam.numbers):
            lines.append(f"#   mode {n}: {md.hz:.6g} Hz (± {md.hz_std:.2g}), zeta {md.zeta:.4g} (± {md.zeta_std:.2g})")
        for n in self.beam.gaps:
            lines.append(f"#   mode {n}: not found in the decay (a gap; not fitted)")
        lines.append(f"#   eps {self.beam.eps:.6g} (± {self.beam.eps_std:.2g}"
                     f"{'' if self.beam.eps_determined else ', not determined'}), time unit "
                     f"{self.beam.time_unit_s:.6g} s, frequency residual {self.beam.residual:.2g}")
        lines += [f"# warning: {w}" for w in self.warnings]
        lines.append("model:")
        phys = self.fitted_physical()
        params = self.parameters()
        if phys is not None:
            lines.append("  physical:")
            sources = self.sources()
            for k, v in phys.items():
                if k == "base_mass_std":
                    continue
                if k in sources and sources[k] != "identified":
                    lines.append(f"    # {k}: {sources[k]}")
                if v is not None:
                    lines.append(f"    {k}: {v:.9g}")
        else:
            if params["eps"].determined:
                lines.append(f"  eps: {self.beam.eps:.9g}")
            else:
                lines.append(f"  # eps: not determined ({params['eps'].why}); left out")
            if params["base_mass"].determined:
                lines.append(f"  base_mass: {self.mass.base_mass:.9g}")
            else:
                lines.append(f"  # base_mass: not determined ({params['base_mass'].why}); left out")
        if self.tip_mass_kg:
            note = "the simulated plant's beam (sim.scheme: energy); the controller's model has no tip mass"
            lines += [f"plant:  # {note}", f"  tip_mass_kg: {self.tip_mass_kg:.9g}"]
        return "\n".join(lines) + "\n"


def identify(path: str | Path, *, modes: int = DEFAULT_MODES, tip_mass_kg: float | None = None,
             start_s: float | None = None, end_s: float | None = None,
             base_config: str | Path | None = None) -> Identification:
    """Identify the beam in the log at ``path`` (see the module docstring).

    ``tip_mass_kg``: the sensor and its mount at the tip, in the identification model;
    ``start_s``/``end_s``: the free decay chosen by hand (s from the first RUNNING cycle);
    ``base_config``: a config whose ``model.physical`` gives κGA and the carriage mass
    where the log does not determine them.

    BLAS runs on one thread here: the matrices are small (≤ 480², ~50 eigenproblems of
    160²), and on a busy 2-core host OpenBLAS' threads spin against each other (measured:
    a 12 s tap test took 30 s with two threads, 1.5 s with one).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        return _identify(path, modes, tip_mass_kg, start_s, end_s, base_config)


def _base(base_config) -> dict[str, float] | None:
    if base_config is None:
        return None
    from .. import config

    cfg = config.load(base_config)
    p = cfg.model.physical
    if p is None:
        raise BeamrigError(f"--base-config {base_config}: has no model.physical block "
                           "(kappa_G_A and base_mass in SI)")
    return {k: v for k, v in asdict(p).items() if k != "EI"}  # the data EI is fitted beside


def _identify(path, modes, tip_mass_kg, start_s, end_s, base_config) -> Identification:
    from ..log.reader import read_log
    from ..replay.what_if import logged_config

    if modes < 1:
        raise BeamrigError(f"--modes must be ≥ 1, got {modes}")
    if tip_mass_kg is not None and not (math.isfinite(tip_mass_kg) and tip_mass_kg >= 0):
        raise BeamrigError(f"--tip-mass-kg must be a finite mass ≥ 0 kg, got {tip_mass_kg}")
    base = _base(base_config)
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
    physical = None
    if cfg.model.physical is not None:
        p = cfg.model.physical
        physical = {k: v for k, v in asdict(p).items() if k in ("length", "rho_A", "base_mass")}
    tip = 0.0
    if tip_mass_kg:
        ref = physical or base
        if ref is None:
            raise BeamrigError("--tip-mass-kg: needs L and rho_A (model.physical in the log's "
                               "config, or --base-config)")
        tip = beam_masses(tip_mass_kg, ref["length"], ref["rho_A"])
    first = 0
    if chirp is not None:
        n_chirp = round(chirp[2] / dt)
        first = min(n_chirp + SETTLE_PERIODS, running.size - 1)
    segment = choose(rel, [running["w0_m"], running["phi0_rad"]], dt, first=first,
                     start_s=start_s, end_s=end_s, context=f"{path}: ")
    if segment.end - segment.start < MIN_SAMPLES:
        raise LogFormatError(f"{path}: the free decay {segment.start_s:.3f}–{segment.end_s:.3f} s "
                             f"({segment.why}) has {segment.end - segment.start} samples, need "
                             f"≥ {MIN_SAMPLES} (record longer after the {'chirp' if chirp else 'tap'})")
    sl = slice(segment.start, segment.end)
    found = free_decay_modes(np.vstack([rel[sl], running["phi0_rad"][sl]]), dt, modes)
    hz = np.array([m.hz for m in found])
    beam = fit_eps_time(hz, np.array([m.hz_std for m in found]), cfg.model.eps, tip)
    warnings = [f"the chosen segment holds a {f.text()}" for f in segment.found]
    if beam.gaps:
        warnings.append(f"model mode(s) {', '.join(map(str, beam.gaps))} not found in the decay "
                        "(a gap, not fitted): tap elsewhere, or record longer")
    if not tip_mass_kg and beam.numbers[:2] == (1, 2):
        ratio = hz[1] / hz[0]
        spread = math.hypot(found[0].hz_std / hz[0], found[1].hz_std / hz[1])
        if ratio > EULER_BERNOULLI_RATIO * (1 + 3 * spread + 1e-3):
            warnings.append(f"f2/f1 = {ratio:.4g} is above the Euler–Bernoulli {EULER_BERNOULLI_RATIO:g}, "
                            "which no beam without a tip mass exceeds (shear lowers it): give the "
                            "sensor's and its mount's mass, --tip-mass-kg M")
    mass = None
    if chirp is not None:
        f0, f1, _, _ = chirp
        bands, mag = frf_bands(running["base_w_m"][:n_chirp], running["u_n"][:n_chirp], dt, f0, f1)
        s = None if physical is None else compliance_unit(physical["length"], physical["rho_A"], beam.eps,
                                                          beam.time_unit_s)
        zeta = float(np.mean([m.zeta for m in found]))
        mass = fit_base_mass(bands, mag, beam.eps, beam.time_unit_s, zeta, s, cfg.model.base_mass, tip)
    return Identification(path=Path(path), excitation=spec, modes=found, beam=beam, mass=mass,
                          physical=physical,
                          logged={"eps": cfg.model.eps, "base_mass": cfg.model.base_mass},
                          segment=segment, tip_mass_kg=tip_mass_kg, base=base,
                          base_name=None if base_config is None else str(base_config),
                          warnings=warnings)


def _chirp(spec: str | None, path) -> tuple[float, float, float, float] | None:
    if spec is None or spec == "hold":
        return None
    from ..rig.excitation import ExcitationSpec
    try:
        s = ExcitationSpec.parse(spec)
    except BeamrigError as exc:
        raise LogFormatError(f"{path}: the logged excitation {spec[:80]!r} is not valid: {exc}") from exc
    return (s.f0_hz, s.f1_hz, s.duration_s, s.amplitude_n) if s.kind == "chirp" else None
