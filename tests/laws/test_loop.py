"""The linear sampled loop (laws/loop.py): read off the kernels, its modes, margins and the refusal."""

import math

import numpy as np
import pytest

from beamrig import config
from beamrig.control import FORCE_LIMIT, MAX_STEP
from beamrig.errors import ConfigError
from beamrig.laws import make_law, offline_command
from beamrig.laws.loop import STABILITY_TOLERANCE, check_stable, linear_loop
from beamrig.observer import make_observer

from ..conftest import CONFIGS

DAMPED = ["plant.damping.modal_ratio=0.005", "sim.scheme=energy"]


def _cfg(name, *sets):
    return config.load(CONFIGS / f"{name}.yaml", list(sets))


@pytest.mark.parametrize("name, law", [("paper", "passivity"), ("paper", "lqr"),
                                       ("aluminium-strip", "lqr")])
def test_the_linear_controller_is_the_kernels(name, law):
    """F, H, L reproduce the observer and law kernels' commands on random measurements."""
    cfg = _cfg(name, f"control.law={law}")
    loop = linear_loop(cfg)
    observer = make_observer(cfg)
    lw = make_law(cfg, observer)
    lw.state[FORCE_LIMIT] = lw.state[MAX_STEP] = math.inf
    command = offline_command(lw, observer)
    observer.reset()
    observer.step(0.0, 0.0, 0.0)
    o = np.zeros(loop.f.shape[0])
    rng = np.random.default_rng(1)
    scale = 1e-2 if name == "paper" else 1e-4
    for _ in range(40):
        z = scale * rng.standard_normal(3)
        observer.step(*z)
        o = loop.f @ o + loop.h @ z
        u = command()
        assert loop.law @ o == pytest.approx(u, rel=1e-7, abs=1e-12 * (1 + abs(u)))


def test_the_collocated_law_is_stable_on_the_undamped_paper_beam():
    assert linear_loop(_cfg("paper")).spectral_radius() <= 1.0 + STABILITY_TOLERANCE


def test_an_lqg_loop_unstable_on_the_plant_is_refused_naming_the_eigenvalue():
    """Undamped, the first mode above K grows (spillover); the plant's damping cures it."""
    with pytest.raises(ConfigError, match=r"control\.lqr: .*closed-loop eigenvalue z = .*Hz growing"):
        check_stable(_cfg("paper", "control.law=lqr", "control.lqr.modes=2"))
    loop = check_stable(_cfg("paper", "control.law=lqr", "control.lqr.modes=2", *DAMPED))
    assert loop.spectral_radius() < 1.0


def test_gain_margin_is_where_the_loop_turns_unstable_and_the_delay_margin_is_a_delay():
    cfg = _cfg("aluminium-strip", "plant.damping.modal_ratio=0.005")  # passivity: 14.8 samples
    loop = linear_loop(cfg)
    m = loop.margins()
    assert m.gain_upper is not None and 1.0 < m.gain_upper < 100.0
    assert loop.spectral_radius(0.99 * m.gain_upper) <= 1.0 < loop.spectral_radius(1.01 * m.gain_upper)
    assert m.delay is not None and m.delay > 0
    samples = m.delay / cfg.time.dt
    assert 2 < samples < 100
    for delay, stable in ((math.floor(samples), True), (math.ceil(samples), False)):
        radius = float(np.max(np.abs(np.linalg.eigvals(loop.delayed(delay)))))  # exact delay line
        assert (radius <= 1.0) is stable, (delay, radius)


def test_the_paper_beams_lqr_delay_margin_matches_the_plants_delay():
    cfg = _cfg("paper", "control.law=lqr", "control.lqr.modes=2", *DAMPED)
    m = linear_loop(cfg).margins()
    time_s = cfg.scaling.time_s
    for factor, stable in ((0.8, True), (1.2, False)):  # the plant's own delay at the actuator
        delayed = linear_loop(_cfg("paper", "control.law=lqr", "control.lqr.modes=2", *DAMPED,
                                   f"plant.actuator.delay_s={factor * m.delay * time_s}"))
        assert (delayed.spectral_radius() <= 1.0 + STABILITY_TOLERANCE) is stable


@pytest.mark.parametrize("delay_ms, stable", [(0.1, True), (0.5, True), (14.0, True), (16.0, False)])
def test_the_plants_delay_is_exact_at_any_fraction_of_the_period(delay_ms, stable):
    """The strip's passivity loop at 1 kHz: its delay margin is 14.8 periods (the exact delay
    line); a sub-period delay is a split hold, not a Padé approximant (whose companion form
    broke the matrix exponential: |z| = 21 at 0.5 ms)."""
    cfg = _cfg("aluminium-strip", "plant.damping.modal_ratio=0.005",
               f"plant.actuator.delay_s={delay_ms * 1e-3}")
    radius = linear_loop(cfg).spectral_radius()
    assert (radius <= 1.0) is stable, radius
