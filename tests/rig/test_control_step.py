"""The fused control kernel equals the observer step followed by the law, bit for bit."""

import math

import numpy as np

from beamrig import config
from beamrig.control import PassivityLaw
from beamrig.model.beam import initial_shape
from beamrig.observer import Observer
from beamrig.rig.control_step import ControlStep
from beamrig.rig.loop_config import rig_config
from tests.conftest import CONFIGS


def test_fused_step_equals_observer_then_law():
    cfg = rig_config(config.load(CONFIGS / "paper-observer.yaml", ["rig.slew_limit=20"]))
    fused = ControlStep(cfg)
    x = np.linspace(0, 1, cfg.nodes)
    obs = Observer.from_config(cfg, initial_shape=cfg.observer.initial_scale
                               * initial_shape(x, cfg.initial.shape_amplitude))
    c = cfg.control
    law = PassivityLaw(c.c0, c.c1, c.force_limit, cfg.rig.slew_limit, cfg.time.dt)
    rng = np.random.default_rng(3)
    flags_seen = 0
    for k in range(400):
        w0, phi0, base = rng.normal(scale=[0.05, 0.1, 0.02])
        active = k > 20 and k % 97 != 0
        u_fused = fused(w0, phi0, base, math.nan, active)
        obs.step(w0, phi0, base)
        if active:
            u_ref = law(obs.base_position, obs.base_velocity)
        else:
            u_ref = 0.0
            law.reset()
        assert u_fused == u_ref and fused.flags == law.flags
        assert (fused.position, fused.velocity) == (obs.base_position, obs.base_velocity)
        flags_seen |= fused.flags
    np.testing.assert_array_equal(fused.observer.shape, obs.shape)
    assert flags_seen & PassivityLaw.SLEW_LIMITED


def test_the_bound_kernel_keeps_the_arrays_reset_and_live_tuning_write_into():
    """``ControlStep.fused`` binds the observer's and the law's arrays once: every way they
    change (reset, the gains, c̃0) must write into those arrays, never replace them."""
    from beamrig.laws import law_arrays

    for sets in ([], ["control.law=lqr", "control.lqr.modes=2", "plant.damping.modal_ratio=0.005",
                      "sim.scheme=energy"]):
        step = ControlStep(rig_config(config.load(CONFIGS / "paper-observer.yaml", sets)))
        bound = step.fused.args

        def current(step=step):
            return (*step.observer.arrays, *law_arrays(step.law), step._io)

        assert all(a is b for a, b in zip(bound, current(), strict=True))
        step(0.01, 0.0, 0.001, math.nan, True)
        step.reset()
        if step.law_name == "passivity":  # (the LQR law refuses live gains)
            step.law.set_gains(c0=0.5, c1=0.7)
            step.observer.set_c0_tilde(2.0)
        assert all(a is b for a, b in zip(bound, current(), strict=True)), sets
