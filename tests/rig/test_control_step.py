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
