#!/usr/bin/env python3
"""Passivity (tuned) against LQR (tuned) at the same max |U|: the table of docs/lqr.md and the README.

``tools/lqr_comparison.py [--out docs/figures/lqr] [--workers N] [--beams NAME …] [--table]``
(≈ 20 min on 2 busy cores; ``--table`` prints the table of an existing comparison.json).
Per beam (the paper's, ``embedded:paper-observer`` on the energy scheme at its Δt = 0.01, i.e.
a 100 Hz loop; the aluminium strip, ``embedded:aluminium-strip``, 1 kHz), each plant with
ζ = 0.005 of modal damping (``plant.damping.modal_ratio``, as docs/studies.md's robustness
study: undamped, the LQG loop's first mode above K grows and is refused):

1. passivity: ``beamrig tune`` (K = 2) → c0, c1; the observer-based run from the initial shape
   gives its max |U|;
2. LQR: ``beamrig tune --law lqr`` (K = 2 in the objective) with ``control.force_limit`` set to
   that max |U| (the same force budget; the LQR runs with it as its limit: r is per limit²),
   its run from the initial shape;
3. per law: the slowest 2 % decay of the first two modes and the base (the linear sampled loop),
   the tip's settling (last time |w(0)| > 2 % of its peak) from the initial shape (offline run,
   saturation and all) and from a tap (unit tip velocity, the linear loop), max |U|, the gain and
   delay margins at the actuator, ±20 % on the plant's stiffness (EI) and beam mass (the linear
   loop: stable? slowest decay), and the ``robustness`` command's stability boundaries for the
   drive's delay and bandwidth (one offline run per grid value).

Writes ``comparison.json`` into ``--out`` (``--beams`` runs only some, the others keep their
rows) and prints the markdown table.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from beamrig import config
from beamrig.config import replaced
from beamrig.laws.loop import STABILITY_TOLERANCE, linear_controller, linear_loop, plant_discrete
from beamrig.laws.tuning import band_decay, tune_lqr
from beamrig.model.tuning import tune
from beamrig.offline import simulate_configured
from beamrig.rig.loop_config import rig_config
from beamrig.study.robustness import RobustnessPoint, boundaries
from beamrig.study.runner import run_grid

DAMPING = {"plant.damping.modal_ratio": 0.005}
BEAMS = {
    "paper beam": ("embedded:paper-observer", {"sim.scheme": "energy", "rig.rate_hz": 100.0,
                                               "control.lqr.modes": 2},
                   {"plant.actuator.delay_s": [0.0, 0.005, 0.01, 0.02, 0.03, 0.05],
                    "plant.actuator.bandwidth_hz": [0.1, 0.2, 0.5, 1.0, 3.0, 10.0]}),
    "aluminium strip": ("embedded:aluminium-strip", {},
                        {"plant.actuator.delay_s": [0.0, 0.0005, 0.001, 0.002, 0.005, 0.01],
                         "plant.actuator.bandwidth_hz": [5.0, 10.0, 20.0, 50.0, 100.0, 300.0]}),
}
OBJECTIVE_MODES = 2
FRACTION = 0.02


def tip_settling(t: np.ndarray, tip: np.ndarray) -> float | None:
    """The last time |w(0)| is above 2 % of its peak (None: still above at the end)."""
    above = np.nonzero(np.abs(tip) > FRACTION * np.max(np.abs(tip)))[0]
    if above.size and above[-1] == tip.size - 1:
        return None
    return float(t[above[-1]]) if above.size else 0.0


def band(cfg) -> float:
    from beamrig.model.modes import clamped_frequencies

    omega = clamped_frequencies(cfg.model.eps, cfg.model.base_mass, cfg.nodes)
    return 0.5 * (omega[OBJECTIVE_MODES - 1] + omega[OBJECTIVE_MODES])


def tap_settling(cfg, steps: int) -> float | None:
    """Tip settling (s) after a tap, unit tip velocity, the estimate at rest: the linear loop."""
    loop, observer, law, slots = linear_controller(cfg)
    n = cfg.nodes
    dof = n  # no rotary inertia in these plants
    start = np.zeros(loop.plant_states + loop.f.shape[0])
    start[dof] = 1.0  # w_t(0)
    a = loop.closed()
    tip = np.empty(steps + 1)
    s = start
    for j in range(steps + 1):
        tip[j] = s[0]
        s = a @ s
    t = cfg.scaling.time_to_si(np.arange(steps + 1) * cfg.time.dt)
    return tip_settling(t, tip)


def mismatch(cfg, stiffness: float, mass: float) -> dict:
    """The loop with the plant's stiffness and beam mass scaled (the controller's model unchanged)."""
    loop = linear_loop(cfg)
    scaled = replaced(cfg, {"plant": None}) if cfg.plant is not None else cfg
    ad, bd, c = _scaled_plant(scaled, cfg, stiffness, mass)
    other = replace(loop, ad=ad, bd=bd, c=c, plant_states=ad.shape[0])
    radius = other.spectral_radius()
    stable = radius <= 1.0 + STABILITY_TOLERANCE
    decay = cfg.scaling.rate_to_si(band_decay(other, band(cfg))) if stable else None
    return {"stable": bool(stable), "slowest_decay_per_s": decay, "spectral_radius": radius}


def _scaled_plant(plain, cfg, stiffness: float, mass: float):
    """A_d, B_d, C of the element model with K × stiffness and the beam's mass × mass, and the
    plant's modal damping ζ on its own modes (the plant: block's damping, scaled with them)."""
    import scipy.linalg

    from beamrig.model.fem import assemble

    n = cfg.nodes
    mats = assemble(cfg.model.eps, cfg.model.base_mass, n)
    m = mats.mass.copy()
    m[-1, -1] -= cfg.model.base_mass
    m = mass * m
    m[-1, -1] += cfg.model.base_mass
    k = stiffness * mats.stiffness
    zeta = cfg.plant.damping.modal_ratio if cfg.plant is not None else 0.0
    omega2, phi = scipy.linalg.eigh(k[:-1, :-1], m[:-1, :-1])
    d = np.zeros((n, n))
    mphi = m[:-1, :-1] @ phi
    d[:-1, :-1] = mphi @ np.diag(2.0 * zeta * np.sqrt(np.clip(omega2, 0.0, None))) @ mphi.T
    minv = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ d]])
    b = np.r_[np.zeros(n), minv[:, -1]]
    size = 2 * n
    aug = np.zeros((size + 1, size + 1))
    aug[:size, :size], aug[:size, size] = a, b
    e = scipy.linalg.expm(aug * cfg.time.dt)
    _, _, c = plant_discrete(plain)
    return e[:size, :size], e[:size, size], c


def law_row(cfg, grids: dict, workers: int) -> dict:
    """Every column of one law's row (``cfg`` at the loop's Δt, its gains or weights set)."""
    scale = cfg.scaling
    run = simulate_configured(cfg)
    t_s = scale.time_to_si(run.t)
    loop = linear_loop(cfg)
    m = loop.margins()
    decay = scale.rate_to_si(band_decay(loop, band(cfg)))
    out = {
        "slowest_decay_2pct_s": math.log(1.0 / FRACTION) / decay if decay > 0 else None,
        "tip_settling_initial_shape_s": tip_settling(t_s, run.tip),
        "tip_settling_tap_s": tap_settling(cfg, cfg.steps),
        "max_abs_force_N": scale.force_to_si(float(np.max(np.abs(run.force)))),
        "gain_margin": m.gain_upper,
        "delay_margin_s": None if m.delay is None else scale.time_to_si(m.delay),
        "mismatch": {f"{what} {sign:+.0%}": mismatch(cfg, *(1 + sign, 1.0) if what == "EI" else (1.0, 1 + sign))
                     for what in ("EI", "mass") for sign in (-0.2, 0.2)},
    }
    task = RobustnessPoint(cfg)
    for key, values in grids.items():
        rows = run_grid(task, [{key: v} for v in values], workers=workers)
        bound = boundaries([key], rows, None)[0]
        out[key] = {"unstable_at": bound["unstable_at"], "stability_changes": bound["stability_changes"],
                    "settling_s": [r.get("settling_time_s") for r in rows]}
    return out


def beam_rows(name: str, workers: int) -> dict:
    source, sets, grids = BEAMS[name]
    base = config.load(source)
    cfg = rig_config(replaced(base, {**DAMPING, **sets}))  # time.dt = the loop's period
    print(f"{name}: tuning the passivity law", file=sys.stderr, flush=True)
    tuned = tune(cfg, OBJECTIVE_MODES)
    passivity = replaced(cfg, {"control.c0": tuned.c0, "control.c1": tuned.c1, "control.law": "passivity"})
    p_run = simulate_configured(passivity)
    budget = float(np.max(np.abs(p_run.force)))  # the passivity law's max |U|, model units
    print(f"{name}: tuning the LQR within max |U| = {budget:.4g}", file=sys.stderr, flush=True)
    lqr_cfg = replaced(passivity, {"control.law": "lqr", "control.c0": tuned.c0, "control.c1": tuned.c1,
                                   "control.force_limit": budget})
    weights = tune_lqr(lqr_cfg, OBJECTIVE_MODES)
    # the weights are per force_limit² (R = r/F²): the LQR keeps the budget as its limit, which
    # its unsaturated command from the initial shape stays within (the tuning's constraint)
    lqr = replaced(lqr_cfg, {"control.lqr.r": weights.r, "control.lqr.q_base": weights.q_base})
    scale = cfg.scaling
    rows = {}
    for label, law_cfg in (("passivity", passivity), ("lqr", lqr)):
        print(f"{name}: {label} row", file=sys.stderr, flush=True)
        rows[label] = law_row(law_cfg, grids, workers)
    return {"config": source, "sets": {**DAMPING, **sets}, "rate_hz": cfg.rig.rate_hz,
            "passivity_gains": {"c0": tuned.c0, "c1": tuned.c1},
            "lqr_weights": {"q_modes": weights.q_modes, "q_base": weights.q_base, "r": weights.r,
                            "modes": weights.lqr_modes},
            "force_budget_N": scale.force_to_si(budget), "rows": rows}


def observer_difference(results: dict) -> dict:
    """The paper beam's tuned LQR on its backstepping observer (the estimate projected on the
    modes, q̇ a backward difference) against the modal observer's own states (observer.kind:
    modal, K = the LQR's), same weights, same plant."""
    r = results["paper beam"]
    source, sets, _ = BEAMS["paper beam"]
    weights = r["lqr_weights"]
    base = config.load(source)
    budget = base.scaling.force_from_si(r["force_budget_N"])  # r is per limit²
    cfg = rig_config(replaced(base, {
        **DAMPING, **sets, "control.law": "lqr", "control.lqr.r": weights["r"],
        "control.lqr.q_base": weights["q_base"], "control.lqr.modes": weights["modes"],
        "control.force_limit": budget}))
    scale = cfg.scaling
    out = {}
    for kind, kind_sets in (("backstepping", {"observer.kind": "backstepping"}),
                            ("modal", {"observer.kind": "modal", "observer.modes": weights["modes"]})):
        c = replaced(cfg, kind_sets)
        loop = linear_loop(c)
        m = loop.margins()
        decay = scale.rate_to_si(band_decay(loop, band(c)))
        run = simulate_configured(c)
        out[kind] = {"slowest_decay_2pct_s": math.log(1.0 / FRACTION) / decay if decay > 0 else None,
                     "tip_settling_initial_shape_s": tip_settling(scale.time_to_si(run.t), run.tip),
                     "max_abs_force_N": scale.force_to_si(float(np.max(np.abs(run.force)))),
                     "gain_margin": m.gain_upper,
                     "delay_margin_s": None if m.delay is None else scale.time_to_si(m.delay),
                     "spectral_radius": loop.spectral_radius()}
    return out


def _fmt(value, unit: str = "", digits: int = 3) -> str:
    if value is None:
        return "—"
    return f"{value:.{digits}g}{unit}"


def _first_unstable(entry: dict) -> str:
    bad = entry["unstable_at"]
    return f"≥ {bad[0]:g}" if bad else "none in grid"


def table(results: dict) -> str:
    head = ("| beam | law | slowest 2 % decay | tip settling, initial shape | tip settling, tap "
            "| max \\|U\\| | gain margin | delay margin | unstable at delay (s) "
            "| unstable at bandwidth (Hz) | slowest 2 % decay, EI −20 % / +20 % | mass −20 % / +20 % |")
    lines = [head, "|" + "---|" * 12]
    for beam, r in results.items():
        if beam not in BEAMS:
            continue
        for law, row in r["rows"].items():
            mm = row["mismatch"]

            def pair(what: str, mm=mm) -> str:
                """2 % decay of the slowest controlled mode at −20 % / +20 % (or unstable)."""
                out = []
                for s in ("-20%", "+20%"):
                    e = mm[f"{what} {s}"]
                    decay = e["slowest_decay_per_s"]
                    out.append("**unstable**" if not e["stable"] else
                               _fmt(math.log(1.0 / FRACTION) / decay, " s") if decay and decay > 0 else "no decay")
                return " / ".join(out)
            bw = row["plant.actuator.bandwidth_hz"]["unstable_at"]
            lines.append(
                f"| {beam} | {law} | {_fmt(row['slowest_decay_2pct_s'], ' s')} "
                f"| {_fmt(row['tip_settling_initial_shape_s'], ' s')} | {_fmt(row['tip_settling_tap_s'], ' s')} "
                f"| {_fmt(row['max_abs_force_N'], ' N')} | {_fmt(row['gain_margin'])} "
                f"| {_fmt(row['delay_margin_s'] and row['delay_margin_s'] * 1e3, ' ms')} "
                f"| {_first_unstable(row['plant.actuator.delay_s'])} "
                f"| {'≤ ' + format(max(bw), 'g') if bw else 'none in grid'} | {pair('EI')} | {pair('mass')} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/figures/lqr", help="folder for comparison.json")
    ap.add_argument("--workers", type=int, default=2, help="processes for the robustness grids")
    ap.add_argument("--beams", nargs="*", default=list(BEAMS), help="which beams (default both)")
    ap.add_argument("--table", action="store_true", help="only print the table of --out's comparison.json")
    ap.add_argument("--observer-difference", action="store_true",
                    help="add the paper beam's LQR on the modal observer beside the backstepping one "
                         "(its comparison.json row must exist)")
    args = ap.parse_args()
    if args.observer_difference:
        path = Path(args.out) / "comparison.json"
        results = json.loads(path.read_text())
        results["observer_difference"] = observer_difference(results)
        path.write_text(json.dumps(results, indent=2) + "\n")
        print(json.dumps(results["observer_difference"], indent=2))
        return 0
    if args.table:
        print(table(json.loads((Path(args.out) / "comparison.json").read_text())))
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "comparison.json"
    # the beams not run this time keep their rows (one beam per run, side by side: --beams)
    results = json.loads(path.read_text()) if path.exists() else {}
    results.update({name: beam_rows(name, args.workers) for name in args.beams})
    results = {name: results[name] for name in (*BEAMS, "observer_difference") if name in results}
    path.write_text(json.dumps(results, indent=2) + "\n")
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
