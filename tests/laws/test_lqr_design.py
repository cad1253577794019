"""The LQR law's design (laws/lqr_design.py) and its kernels against slow NumPy references."""

import math

import numpy as np
import pytest

from beamrig import config
from beamrig.control import SATURATED, SLEW_LIMITED
from beamrig.errors import ConfigError, NumericsError
from beamrig.laws import make_law
from beamrig.laws.lqr_design import design, design_from_config, lqr_model, projection_rows, weights
from beamrig.model.modes import closed_loop_eigenvalues
from beamrig.observer import make_observer
from beamrig.observer.modal_design import doubling

from ..conftest import CONFIGS


def _cfg(name="paper", *sets):
    return config.load(CONFIGS / f"{name}.yaml", ["control.law=lqr", *sets])


def test_the_reduced_model_with_every_mode_is_the_element_model():
    eps, m, nodes = 1.0, 0.05, 11
    model = lqr_model(eps, m, nodes, 0.01, nodes - 1)
    k = model.k
    passivity = np.zeros(2 * k + 2)
    passivity[2 * k], passivity[2 * k + 1] = 1.0, 1.75  # U = −W − 1.75 W_t
    lam = np.sort_complex(np.linalg.eigvals(model.a - np.outer(model.b, passivity)))
    ref = np.sort_complex(closed_loop_eigenvalues(eps, m, nodes, 1.0, 1.75))
    assert np.allclose(lam, ref, rtol=1e-8, atol=1e-8)


def test_the_gain_solves_the_control_riccati_equation_and_doubling_agrees():
    d = design_from_config(_cfg())
    a, b, q, r, p = d.model.ad, d.model.bd[:, None], d.q, d.r, d.riccati
    s = r + b.T @ p @ b
    rhs = a.T @ p @ a - a.T @ p @ b @ np.linalg.solve(s, b.T @ p @ a) + q
    assert np.max(np.abs(rhs - p)) <= 1e-8 * np.max(np.abs(p))
    gain = np.linalg.solve(s, b.T @ p @ a)[0]
    assert np.allclose(gain, d.gain, rtol=1e-9, atol=1e-12 * np.max(np.abs(gain)))
    p_sda = doubling(a.T, b.T, q, np.array([[r]]), d.k)
    assert np.allclose(p_sda, p, rtol=1e-6, atol=1e-9 * np.max(np.abs(p)))
    assert d.spectral_radius < 1.0


def test_energy_weights_and_the_force_limit_set_q_and_r():
    model = lqr_model(1.0, 0.05, 41, 0.01, 3)
    q, r = weights(model, 2.0, 3.0, 4.0, force_limit=10.0, e_ref=0.5, k_ref=7.0)
    qd = np.diag(q)
    assert np.allclose(qd[:3], 2.0 * 0.5 * model.modal.omega**2 / 0.5)
    assert np.allclose(qd[3:6], 2.0)
    assert qd[6] == pytest.approx(3.0 * 0.5 * 7.0 / 0.5) and qd[7] == pytest.approx(3.0 * model.base_inertia)
    assert r == pytest.approx(4.0 / 100.0)


def test_heavier_force_weight_gives_smaller_gains():
    soft = design_from_config(_cfg("paper", "control.lqr.r=100"))
    hard = design_from_config(_cfg("paper", "control.lqr.r=0.01"))
    assert np.linalg.norm(soft.gain) < np.linalg.norm(hard.gain)


@pytest.mark.parametrize("key, value", [("control.lqr.r", 0.0), ("control.lqr.q_modes", -1.0),
                                        ("control.lqr.q_base", 0.0), ("control.lqr.modes", 99),
                                        ("control.law", "pid")])
def test_bad_weights_are_refused_naming_the_key(key, value):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        config.load(CONFIGS / "paper.yaml", [f"{key}={value}"])


def test_more_modes_than_the_modal_observer_is_refused():
    cfg = _cfg("aluminium-strip", "control.lqr.modes=6", "observer.modes=4")
    with pytest.raises(ConfigError, match=r"control\.lqr\.modes"):
        make_law(cfg, make_observer(cfg))


def _reference_estimate(law, observer):
    """x̂ the slow way: q = Φᵀ M_II (ŵ_I − d W) from each row (backstepping), or the
    filter's states (modal); W and W_t from the shape rows."""
    modal = law.design.model.modal
    k = modal.k
    now, before = observer.shape, observer.previous_shape
    if observer.kind == "modal":
        x = observer.arrays[3][5:5 + 2 * observer.modes]
        q, qd = x[:k], x[observer.modes:observer.modes + k]
    else:
        q = modal.projection @ (now[:-1] - modal.static * now[-1])
        q_before = modal.projection @ (before[:-1] - modal.static * before[-1])
        qd = (q - q_before) / observer.dt
    return np.r_[q, qd, now[-1], (now[-1] - before[-1]) / observer.dt]


def _reference_limits(u, last, max_step, limit):
    flags = 0
    if not last - max_step <= u <= last + max_step:
        u, flags = min(max(u, last - max_step), last + max_step), SLEW_LIMITED
    if abs(u) > limit:
        u, flags = math.copysign(limit, u), flags | SATURATED
    return u, flags


@pytest.mark.parametrize("name", ["paper", "aluminium-strip"])
def test_kernels_match_the_numpy_reference(name):
    cfg = _cfg(name, "observer.enabled=true")
    observer = make_observer(cfg)
    limit = 3.0 * cfg.control.force_limit if name == "paper" else 1e-6
    law = make_law(cfg, observer, slew_limit=1e3, dt=cfg.time.dt)
    law.state[2] = limit  # FORCE_LIMIT: small enough that some commands saturate
    rng = np.random.default_rng(7)
    scale = 0.01 if name == "paper" else 1e-4
    seen = set()
    for _ in range(60):
        observer.step(*(scale * rng.standard_normal(3)))
        x_ref = _reference_estimate(law, observer)
        last = law.last
        u_ref, flags_ref = _reference_limits(float(-law.design.gain @ x_ref), last,
                                             1e3 * cfg.time.dt, limit)
        u = law()
        assert np.allclose(law.xhat, x_ref, rtol=1e-10, atol=1e-12 * max(1.0, np.max(np.abs(x_ref))))
        assert u == pytest.approx(u_ref, rel=1e-9, abs=1e-15) and law.flags == flags_ref
        seen.add(flags_ref)
    assert len(seen) >= 2  # the limits acted in some steps and not in others


def test_the_modal_states_are_the_projection_of_the_modal_shape():
    cfg = _cfg("aluminium-strip")
    observer = make_observer(cfg)
    law = make_law(cfg, observer)
    rng = np.random.default_rng(3)
    for _ in range(20):
        observer.step(*(1e-4 * rng.standard_normal(3)))
    law.estimate()
    q_proj = projection_rows(law.design.model.modal) @ observer.shape
    assert np.allclose(law.xhat[:law.k], q_proj, rtol=1e-9, atol=1e-12)


def test_an_unstabilisable_design_is_refused():
    model = lqr_model(1.0, 0.05, 11, 0.01, 2)
    q = np.zeros((6, 6))  # no cost: the undamped modes are undetectable
    with pytest.raises(NumericsError, match=r"control\.lqr"):
        design(model, q, 1.0)


def test_the_law_and_its_weights_survive_every_config_round_trip():
    from beamrig.config import from_dict, replaced, to_tree
    from beamrig.replay import config_tree

    cfg = _cfg("aluminium-strip", "control.lqr.r=3.5", "control.lqr.modes=3")
    for again in (from_dict(to_tree(cfg)), replaced(cfg, {"model.eps": 1e-5, "model.base_mass": 3e-5}),
                  from_dict(config_tree(cfg.to_dict()))):
        assert again.control.law == "lqr"
        assert (again.control.lqr.r, again.control.lqr.modes) == (3.5, 3)


def test_live_tuning_of_the_passivity_gains_is_refused_under_lqr():
    """The controller turns this ConfigError into TUNE_REFUSED (rig/controller.py), not a fault."""
    cfg = _cfg("paper")
    law = make_law(cfg, make_observer(cfg))
    assert math.isnan(law.gain("c0"))
    with pytest.raises(ConfigError, match=r"rig\.tuning: .*control\.law is lqr"):
        law.set_gains(c0=2.0)
