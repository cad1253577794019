"""With the modal observer the fused control kernel equals its observer step followed by
the law, bit for bit, and a physical-unit config (the strip, auto → modal) converts SI."""

import math

import numpy as np

from beamrig import config
from beamrig.control import PassivityLaw
from beamrig.model.beam import initial_shape
from beamrig.observer import ModalObserver
from beamrig.rig.control_step import ControlStep
from beamrig.rig.loop_config import rig_config
from tests.conftest import CONFIGS


def _compare(cfg, scale_w: float, steps: int = 300) -> None:
    fused = ControlStep(cfg)
    assert fused.kind == "modal"
    x = np.linspace(0, 1, cfg.nodes)
    obs = ModalObserver.from_config(cfg, initial_shape=cfg.observer.initial_scale
                                    * initial_shape(x, cfg.initial.shape_amplitude))
    c = cfg.control
    law = PassivityLaw(c.c0, c.c1, c.force_limit, cfg.rig.slew_limit, cfg.time.dt)
    s = fused.scale
    rng = np.random.default_rng(5)
    for k in range(steps):
        w0, phi0, base = rng.normal(scale=[scale_w, 0.1 * scale_w, 0.4 * scale_w])
        active = k > 10 and k % 53 != 0
        u_n = fused(w0, phi0, base, math.nan, active)
        obs.step(s.length_from_si(w0), phi0, s.length_from_si(base))
        u = law(obs.base_position, obs.base_velocity) if active else 0.0
        if not active:
            law.reset()
        assert fused.u == u and u_n == s.force_to_si(u)
        assert (fused.position, fused.velocity) == (obs.base_position, obs.base_velocity)
    np.testing.assert_array_equal(fused.observer.shape, obs.shape)
    assert fused.v_hat == obs.energy


def test_fused_modal_step_equals_observer_then_law():
    _compare(rig_config(config.load(CONFIGS / "paper-observer.yaml",
                                    ["observer.kind=modal", "rig.slew_limit=20"])), 0.05)


def test_strip_runs_the_modal_observer_in_si():
    cfg = rig_config(config.load(CONFIGS / "aluminium-strip.yaml"))
    _compare(cfg, 1e-3)
    assert ControlStep(cfg).observer_label == "modal (K = 4)"
