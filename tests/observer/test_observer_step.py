"""Observer step and V̂ against their NumPy references; the API's time-level contract."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from beamrig.errors import ConfigError
from beamrig.observer.kernel import solve_kernel
from beamrig.observer.observer import Observer
from tests.reference.observer_reference import ReferenceObserver, storage_energy_reference


def make(eps=1.0, dx=0.025, ratio=0.9, variant="complete", shape=None):
    kernel = solve_kernel(eps, dx, cache=False)
    dt = ratio * dx * math.sqrt(eps)
    obs = Observer(kernel, eps=eps, dt=dt, dx=dx, c0_tilde=0.75, variant=variant,
                   initial_shape=shape)
    return kernel, dt, obs


@pytest.mark.parametrize("variant", ["complete", "paper"])
@pytest.mark.parametrize("eps", [1.0, 0.1])
@pytest.mark.parametrize("measured_velocity", [False, True])
def test_step_matches_numpy_reference(variant, eps, measured_velocity):
    rng = np.random.default_rng(7)
    shape = 0.1 * rng.normal(size=41)
    kernel, dt, obs = make(eps, variant=variant, shape=shape)
    ref = ReferenceObserver(kernel, eps=eps, dt=dt, c0_tilde=0.75, variant=variant,
                            initial_shape=shape)
    for _ in range(60):
        w0, phi0, W, wt0 = 0.1 * rng.normal(size=4)
        if not measured_velocity:
            wt0 = math.nan
        obs.step(w0, phi0, W, wt0)
        ref.step(w0, phi0, W, wt0)
        scale = max(1.0, np.max(np.abs(ref.cur)))
        assert np.max(np.abs(obs.shape - ref.cur)) <= 1e-12 * scale
        assert np.max(np.abs(obs.previous_shape - ref.prev)) <= 1e-12 * scale


@pytest.mark.parametrize("eps", [1.0, 0.1])
def test_energy_matches_reference(eps):
    rng = np.random.default_rng(3)
    shape = rng.normal(size=41)
    kernel, dt, obs = make(eps, shape=shape)
    obs.step(0.2, -0.1, shape[-1])
    for _ in range(3):
        obs.step(*rng.normal(size=3))
        expected = storage_energy_reference(np.array(obs.shape), np.array(obs.previous_shape), dt, eps)
        assert obs.energy == pytest.approx(expected, rel=1e-12)


def test_energy_is_invariant_to_a_rigid_shift_and_positive():
    """V depends on w only through w_x and w_t (a constant displacement stores nothing)."""
    rng = np.random.default_rng(5)
    shape = rng.normal(size=41)
    e = []
    for offset in (0.0, 3.0):
        _, _, obs = make(shape=shape + offset)
        e.append(obs.energy)
    assert e[0] > 0 and e[1] == pytest.approx(e[0], rel=1e-12)
    _, _, flat = make(shape=np.full(41, 2.0))
    assert flat.energy == pytest.approx(0.0, abs=1e-14)


def test_first_call_primes_then_each_call_advances_one_level():
    shape = np.linspace(0.3, 0.0, 41)
    _, dt, obs = make(shape=shape)
    assert not obs.primed
    obs.step(0.3, -0.3, 0.05)
    assert obs.primed
    # not advanced: the estimate still equals the initial shape except the base, set to W
    assert np.array_equal(obs.shape[:-1], shape[:-1]) and obs.base_position == 0.05
    assert obs.base_velocity == 0.0
    obs.step(0.3, -0.3, 0.07)
    assert np.array_equal(obs.previous_shape[1:-1], shape[1:-1])
    assert obs.base_position == 0.07
    assert obs.base_velocity == pytest.approx((0.07 - 0.05) / dt)
    obs.reset(shape)
    assert not obs.primed and np.array_equal(obs.shape, shape)


def test_estimated_tip_velocity_is_the_backward_difference():
    _, dt, obs = make()
    obs.step(0.0, 0.0, 0.0)
    assert obs.tip_velocity_measured == 0.0
    obs.step(0.01, 0.0, 0.0)
    assert obs.tip_velocity_measured == pytest.approx(0.01 / dt)
    obs.step(0.01, 0.0, 0.0, 5.0)
    assert obs.tip_velocity_measured == 5.0


def test_shape_is_a_read_only_live_view():
    _, _, obs = make()
    view = obs.shape
    with pytest.raises(ValueError):
        view[0] = 1.0
    obs.step(0.0, 0.0, 0.0)
    obs.step(0.0, 0.0, 0.25)
    assert view[-1] == 0.25


def test_step_allocates_nothing():
    kernel, dt, obs = make(dx=1 / 640, ratio=0.5)
    obs.step(0.0, 0.0, 0.0)
    for _ in range(10):
        obs.step(0.001, 0.0, 0.0)
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for k in range(2000):
        obs.step(0.001 * k, 0.0, 0.0)
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    assert grown < 2048  # one N = 641 row would be 5 kB


@pytest.mark.parametrize("kwargs, key", [
    (dict(eps=0.5), "model.eps"),
    (dict(dx=0.05), "grid.dx"),
    (dict(dt=0.03), "time.dt"),
    (dict(c0_tilde=0.0), "c0_tilde"),
    (dict(variant="literal"), "observer.variant"),
    (dict(initial_shape=np.zeros(40)), "initial_shape"),
])
def test_bad_arguments_name_the_key(kwargs, key):
    kernel = solve_kernel(1.0, 0.025, cache=False)
    args = dict(eps=1.0, dt=0.01, dx=0.025, c0_tilde=0.75)
    args.update(kwargs)
    with pytest.raises(ConfigError, match=key):
        Observer(kernel, **args)
