"""Simulated identification logs with known ε, damping and noise (the plant has no damping yet).

* :func:`tap_test`: the clamped beam's free decay after an impulse at the tip, a modal
  superposition of the element model's clamped-base modes with a known ζ per mode;
* :func:`chirp_test`: the element model with its base free, stepped exactly (force held
  over each period, as the live loop does) under :class:`beamrig.rig.excitation.Excitation`
  (the chirp, then the hold), with modal damping of the clamped modes (the higher ones
  like the last given) acting on the displacement relative to the base (a rigid motion is not damped).

Both are written with the project's MCAP sink (as :mod:`beamrig.offline.log` writes a run),
with the rig config and the excitation in the ``beamrig`` metadata.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
from scipy.linalg import eigh, expm

from beamrig.config import Config
from beamrig.identify.fit import FIT_NODES
from beamrig.log.metadata import config_dict
from beamrig.log.output import atomic_output
from beamrig.log.schema import CDR_HEADER, STEP_STRUCT, TOPIC_ID, StepRecord
from beamrig.log.sink import RECORD_HEADER, McapSink, SinkSetup
from beamrig.model.fem import assemble
from beamrig.protocol.frames import DriveState
from beamrig.rig.excitation import Excitation, ExcitationSpec
from beamrig.rig.loop_config import rig_config
from beamrig.rig.phase import Phase

W_NOISE_M, PHI_NOISE_RAD = 1e-6, 10e-6  #: sensor noise σ (1 µm, 10 µrad)


def clamped_modes(eps: float, nodes: int = FIT_NODES):
    """(Ω_k, mass-normalised shapes on nodes 0…N−2, the φ(0) row) of the clamped beam."""
    mats = assemble(eps, 0.0, nodes)
    k, m = mats.stiffness[:-1, :-1], mats.mass[:-1, :-1]
    omega2, shapes = eigh(k, m)
    return np.sqrt(omega2), shapes, mats.phi0_row[:-1]


def tap_test(path, cfg: Config, *, zetas, seconds: float, seed: int = 1, tip_mm: float = 1.0) -> None:
    """A tap-test log of ``seconds`` at ``rig.rate_hz`` (base held exactly, W ≡ 0)."""
    cfg = rig_config(cfg)
    scale = cfg.scaling
    omega, shapes, phi_row = clamped_modes(cfg.model.eps)
    count = len(zetas)
    omega, shapes = omega[:count], shapes[:, :count]
    zetas = np.asarray(zetas)
    n = round(seconds * cfg.rig.rate_hz)
    t_model = np.arange(n) * cfg.time.dt
    wd = omega * np.sqrt(1 - zetas ** 2)
    # an impulse at the tip node: q̇_k(0) = φ_k(tip)
    q = (shapes[0] / wd)[:, None] * np.exp(-(zetas * omega)[:, None] * t_model) * np.sin(wd[:, None] * t_model)
    w_rel = shapes[0] @ q
    phi0 = (phi_row @ shapes) @ q
    gain = scale.length_from_si(tip_mm * 1e-3) / np.max(np.abs(w_rel))
    rng = np.random.default_rng(seed)
    w0_m = scale.length_to_si(gain * w_rel) + W_NOISE_M * rng.standard_normal(n)
    phi0_rad = gain * phi0 + PHI_NOISE_RAD * rng.standard_normal(n)
    base_m = W_NOISE_M * rng.standard_normal(n)
    write_log(path, cfg, t_model, w0_m, phi0_rad, base_m, np.zeros(n), {"excitation": "hold"})


def chirp_test(path, cfg: Config, spec: str, *, zetas, seconds: float, seed: int = 2,
               nodes: int = FIT_NODES) -> Excitation:
    """A chirp log: ``spec``'s chirp, then its hold, ``seconds`` in all."""
    cfg = rig_config(cfg)
    scale = cfg.scaling
    excitation = Excitation(cfg, ExcitationSpec.parse(spec))
    eps, m = cfg.model.eps, cfg.model.base_mass
    mats = assemble(eps, m, nodes)
    omega, shapes, _ = clamped_modes(eps, nodes)
    zeta_all = np.full(omega.size, zetas[-1])  # every mode damped, the higher ones like the last
    zeta_all[:len(zetas)] = zetas
    mc = mats.mass[:-1, :-1]
    # modal damping on the relative displacement r = w[:-1] − W
    damp_c = mc @ shapes @ np.diag(2 * zeta_all * omega) @ shapes.T @ mc
    rel = np.hstack([np.eye(nodes - 1), -np.ones((nodes - 1, 1))])
    damp = rel.T @ damp_c @ rel
    minv = np.linalg.inv(mats.mass)
    size = 2 * nodes
    cont = np.zeros((size + 1, size + 1))
    cont[:nodes, nodes:size] = np.eye(nodes)
    cont[nodes:size, :nodes] = -minv @ mats.stiffness
    cont[nodes:size, nodes:size] = -minv @ damp
    cont[nodes:size, size] = minv[:, -1]
    step = expm(cont * cfg.time.dt)
    ad, bd = step[:size, :size], step[:size, size]
    n = round(seconds * cfg.rig.rate_hz)
    rng = np.random.default_rng(seed)
    x = np.zeros(size)
    w0_m, phi0_rad, base_m, u_n = (np.empty(n) for _ in range(4))
    phi_row = mats.phi0_row
    for k in range(n):
        w = x[:nodes]
        w0_m[k] = scale.length_to_si(w[0]) + W_NOISE_M * rng.standard_normal()
        phi0_rad[k] = phi_row @ w + PHI_NOISE_RAD * rng.standard_normal()
        base_m[k] = scale.length_to_si(w[-1]) + W_NOISE_M * rng.standard_normal()
        u_n[k] = excitation(k, base_m[k])
        x = ad @ x + bd * scale.force_from_si(u_n[k])
    write_log(path, cfg, np.arange(n) * cfg.time.dt, w0_m, phi0_rad, base_m, u_n, excitation.metadata())
    return excitation


def write_log(path, cfg: Config, t_model, w0_m, phi0_rad, base_m, u_n, metadata) -> None:
    """``/step`` records (RUNNING) of given measurements and commands, as a beamrig log."""
    scale = cfg.scaling
    start_ns = time.time_ns()
    with atomic_output(path, overwrite=True) as tmp:
        sink = McapSink(SinkSetup(path=str(tmp), config_json=json.dumps(config_dict(cfg)),
                                  start_time_ns=start_ns,
                                  metadata={"node": "controller", **metadata},
                                  compression="zstd", overwrite=True))
        batch = bytearray()
        for k in range(len(t_model)):
            t_s = scale.time_to_si(float(t_model[k]))
            u = scale.force_from_si(float(u_n[k]))
            record = StepRecord(
                cycle=k + 1, t=t_s, w0_m=float(w0_m[k]), phi0_rad=float(phi0_rad[k]),
                base_w_m=float(base_m[k]), wt0_mps=math.nan, w0=scale.length_from_si(float(w0_m[k])),
                phi0=float(phi0_rad[k]), base_w=scale.length_from_si(float(base_m[k])),
                tip_velocity=math.nan, tip_status=0, encoder_status=0,
                drive_status=int(DriveState.ENABLED), phase=int(Phase.RUNNING), u=u, u_n=float(u_n[k]),
                saturated=False, slew_limited=False, w_hat_1=math.nan, w_hat_t_1=math.nan,
                v_hat=math.nan, lateness_us=0.0, latency_us=0.0, compute_us=0.0, frames_ok=0,
                frames_lost=0, frames_bad=0, overrun=False)
            batch += RECORD_HEADER.pack(start_ns + round(t_s * 1e9), STEP_STRUCT.size, TOPIC_ID["/step"])
            batch += STEP_STRUCT.pack(CDR_HEADER, *record)
        sink.write_batch(bytes(batch))
        sink.finish("closed")
