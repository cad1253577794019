"""The modal observer: kernel vs NumPy reference, exact discretisation, DARE, static
correction, bad input, and the error it reaches (ε = 1 beside the backstepping observer;
ε = 4.24e-6, the aluminium strip, down to its sensor-noise floor)."""

import json
import math

import numpy as np
import pytest

from beamrig import config
from beamrig.errors import ConfigError, NumericsError
from beamrig.model.beam import initial_shape
from beamrig.model.energy_scheme import EnergyScheme
from beamrig.observer import ModalObserver, make_observer, observer_kind
from beamrig.observer.modal_design import discretise, modal_model, process_covariance
from beamrig.offline.observed import simulate_observed
from beamrig.rig.loop_config import rig_config
from tests.conftest import CONFIGS
from tests.reference.modal_reference import ReferenceModalObserver, integrate_step

OBSERVER_CFG = CONFIGS / "paper-observer.yaml"
#: the 500 × 30 × 2 mm 6061 strip on a 0.5 kg carriage (configs/aluminium-strip.yaml's beam)
STRIP = {"length": 0.5, "rho_A": 0.162, "kappa_G_A": 1.3e6, "EI": 1.378, "base_mass": 0.5}


def strip_config(*overrides: str, seconds: float = 2.0, rate_hz: float = 1000.0):
    """The strip with the energy plant stepping one 1 kHz loop period."""
    cfg = config.load(OBSERVER_CFG, [
        "model.eps=null", "model.base_mass=null", f"model.physical={STRIP}", "sim.scheme=energy",
        "control.c0=null", "control.c1=null", "control.force_limit=null",
        "control.physical={stiffness_N_per_m: 80, damping_Ns_per_m: 5, force_limit_N: 20}",
        "time.dt=0.01", "time.duration=0.01", *overrides])
    s = cfg.scaling
    return config.replaced(cfg, {"time.dt": s.time_from_si(1.0 / rate_hz),
                                 "time.duration": s.time_from_si(seconds)})


def test_step_equals_numpy_reference():
    x = np.linspace(0.0, 1.0, 41)
    start = 1.5 * initial_shape(x, 0.1)
    obs = ModalObserver(eps=1.0, nodes=41, dt=0.01, modes=8, process_noise=1e-3,
                        noise=(1e-4, 1e-3, 1e-5), initial_shape=start)
    ref = ReferenceModalObserver(obs.design, obs.model, start)
    rng = np.random.default_rng(7)
    for _ in range(300):
        w0, phi0, base = rng.normal(scale=[0.05, 0.1, 0.02])
        obs.step(w0, phi0, base)
        ref.step(w0, phi0, base)
        np.testing.assert_allclose(obs.shape, ref.shape, rtol=1e-10, atol=1e-13)
    assert obs.base_position == base and obs.base_velocity == (base - obs.previous_shape[-1]) / 0.01


def test_discretisation_is_exact_for_a_linear_input():
    model = modal_model(1.0, 21, 0.05, modes=3)
    a, hold, ramp = discretise(model, 0.05)
    n = 2 * model.k
    for j in range(n):  # the state transition, column by column
        e = np.zeros(n)
        e[j] = 1.0
        np.testing.assert_allclose(a[:, j], integrate_step(model.omega, model.forcing, 0.05, e, 0, 0),
                                   atol=1e-11)
    zero = np.zeros(n)
    np.testing.assert_allclose(hold, integrate_step(model.omega, model.forcing, 0.05, zero, 1, 0), atol=1e-11)
    np.testing.assert_allclose(ramp, integrate_step(model.omega, model.forcing, 0.05, zero, 0, 1), atol=1e-11)


def test_gain_solves_the_riccati_equation_even_without_noise():
    obs = ModalObserver(eps=1.0, nodes=41, dt=0.01, modes=8, process_noise=0.0)  # all σ = 0: floored
    d = obs.design
    p, a, c, r = d.prior, d.a, d.c, d.measurement
    assert np.all(np.isfinite(d.gain)) and np.all(np.linalg.eigvalsh(r) > 0)
    sw = obs.sigmas[2]
    q = (process_covariance(obs.model, 0.01, 0.0)
         + sw**2 * (np.outer(d.hold, d.hold) + np.outer(d.ramp, d.ramp)))
    s = c @ p @ c.T + r
    riccati = a @ p @ a.T - a @ p @ c.T @ np.linalg.solve(s, c @ p @ a.T) + q
    # measured 3e-6 relative: with no process noise Q is only the floored encoder's, 1e-12
    assert np.abs(riccati - p).max() <= 1e-4 * np.abs(p).max()
    np.testing.assert_allclose(d.gain, p @ c.T @ np.linalg.inv(s), rtol=1e-9, atol=0)
    closed = (np.eye(a.shape[0]) - d.gain @ c) @ a  # the filter is stable
    assert np.abs(np.linalg.eigvals(closed)).max() < 1.0


def test_rigid_translation_is_reproduced_exactly():
    """The static (residual-flexibility) correction: w ≡ W at rest stays ŵ ≡ W with K ≪ N."""
    for eps in (1.0, 4.24e-6):
        obs = ModalObserver(eps=eps, nodes=41, dt=0.01, modes=3, process_noise=1e-3,
                            initial_shape=np.full(41, 0.2))
        for _ in range(50):
            obs.step(0.2, 0.0, 0.2)
        np.testing.assert_allclose(obs.shape, 0.2, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"modes": 41}, "observer.modes: must be in 1..40"),
    ({"modes": 0}, "observer.modes: must be in 1..40"),
    ({"dt": 50.0}, "observer.modes: no clamped-base mode below 0.5 x the loop's Nyquist"),
    ({"dt": 0.1, "modes": 40}, "observer.modes: mode 40 (omega = "),
    ({"process_noise": -1.0}, "observer.process_noise: must be >= 0"),
])
def test_bad_modal_input_names_the_key(kwargs, message):
    args = {"eps": 1.0, "nodes": 41, "dt": 0.01, "process_noise": 1e-3, **kwargs}
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(".", r"\.")):
        ModalObserver(**args)


def test_bad_config_values_name_the_key():
    for override, key in (("observer.modes=41", "observer.modes: 41 exceeds the 40"),
                          ("observer.process_noise=-1e-3", "observer.process_noise: must be >= 0"),
                          ("observer.kind=kalman", "observer.kind: must be one of")):
        with pytest.raises(ConfigError, match=key):
            config.load(OBSERVER_CFG, [override])


def test_backstepping_requested_for_the_strip_is_the_max_gain_error():
    cfg = strip_config("observer.kind=backstepping")
    with pytest.raises(NumericsError, match="exceeds observer.max_gain"):
        make_observer(cfg)
    assert observer_kind(strip_config()) == "modal"


def test_auto_picks_backstepping_for_the_paper_and_modal_for_the_strip():
    expected = {"paper": "backstepping", "paper-observer": "backstepping", "bench": "backstepping",
                "aluminium-strip": "modal"}
    for path in sorted(CONFIGS.glob("*.yaml")):
        cfg = config.load(path)
        assert observer_kind(cfg) == expected[path.stem], path.name
        assert observer_kind(rig_config(cfg)) == expected[path.stem], path.name  # the live loop


def test_auto_is_the_backstepping_run_bit_for_bit():
    auto = simulate_observed(config.load(OBSERVER_CFG))
    explicit = simulate_observed(config.load(OBSERVER_CFG, ["observer.kind=backstepping"]))
    assert auto.extra["observer_kind"] == explicit.extra["observer_kind"] == "backstepping"
    np.testing.assert_array_equal(auto.extra["observer_w_hat"], explicit.extra["observer_w_hat"])
    np.testing.assert_array_equal(auto.force, explicit.force)
    assert auto.settling_time == 6.42 and auto.extra["observer_error_settling_time_s"] == 4.89


def test_modal_and_backstepping_on_the_paper_run():
    """Same plant run (ŵ(1) ≡ W: identical forces); error settling times side by side."""
    runs = {kind: simulate_observed(config.load(OBSERVER_CFG, [f"observer.kind={kind}"]))
            for kind in ("backstepping", "modal")}
    np.testing.assert_array_equal(runs["modal"].force, runs["backstepping"].force)
    settle = {k: r.extra["observer_error_settling_time_s"] for k, r in runs.items()}
    # measured: backstepping 4.89, modal (K = 40, every mode of the grid) 3.12
    assert settle["backstepping"] == pytest.approx(4.89)
    assert 1.0 < settle["modal"] < settle["backstepping"]
    for r in runs.values():
        assert r.extra["observer_error_final"] < 1e-3 * r.extra["observer_error_initial"]
    assert runs["modal"].extra["observer_kind"] == "modal"


def test_strip_error_reaches_its_noise_floor():
    """ε = 4.24e-6 at 1 kHz, K = 4 (the default: modes below half the Nyquist frequency).

    The floor is the steady-state σ of ŵ − w that the sensor noise alone leaves
    (:meth:`ModalObserver.error_floor`: a discrete Lyapunov equation of the error
    dynamics, (I − LC)A driven by the noise through the gain and the W columns);
    in the grid norm it is √Σσ_i² = 8.5e-6 (model units; 4 µm over 41 nodes) for
    σ = 1 µm, 10 µrad, 1 µm and the default process noise.  The plant starts at rest and is moved by a smooth
    1 N, 0.1 s force pulse (in the observer's band: the energy plant keeps every mode
    it excites undamped, and the modes above K, which the filter cannot see, would
    else set the floor); the estimate starts 19 % of a tip deflection wrong.
    Measured: RMS error over the last second 7.8e-6.
    """
    cfg = strip_config("initial.shape_amplitude=0")
    scale = cfg.scaling
    sigma = np.array([scale.length_from_si(1e-6), 1e-5, scale.length_from_si(1e-6)])
    x = np.linspace(0.0, 1.0, cfg.nodes)
    obs = ModalObserver(eps=cfg.model.eps, nodes=cfg.nodes, dt=cfg.time.dt,
                        process_noise=cfg.observer.process_noise,  # the default, 1e-5
                        noise=tuple(sigma), initial_shape=1.5 * initial_shape(x, 0.1))
    assert obs.modes == 4
    floor = float(np.sqrt(np.sum(obs.error_floor() ** 2)))
    plant = EnergyScheme(cfg)
    rng = np.random.default_rng(0)
    unit = scale.force_from_si(1.0)
    error = np.empty(cfg.steps + 1)
    for k in range(cfg.steps + 1):
        if k:
            t = (k - 1) * 1e-3
            plant.step(unit * math.sin(5 * math.pi * t * 2) ** 2 if t < 0.1 else 0.0)
        z = np.array([plant.tip_displacement, plant.tip_rotation, plant.base_position])
        obs.step(*(z + sigma * rng.standard_normal(3)))
        error[k] = np.linalg.norm(plant.w - obs.shape)
    assert error[0] > 0.1
    tail = np.sqrt(np.mean(error[cfg.steps // 2:] ** 2))
    assert 1e-6 < floor < 5e-5
    assert 0.5 * floor < tail < 1.5 * floor
    assert np.abs(plant.w).max() > 100 * floor  # the beam did move


@pytest.mark.parametrize("sets, message", [
    (["observer.kind=backstepping"], "error: observer kernel gain "),
    (["observer.modes=9"], "error: observer.modes: mode 9 (omega = 752.1) is above the loop's Nyquist"),
    (["time.dt=50", "time.duration=100"], "error: observer.modes: no clamped-base mode below 0.5 x"),
])
def test_cli_bad_observer_input_is_one_line_exit_2(capsys, sets, message):
    from beamrig.cli.main import main

    argv = ["simulate", str(CONFIGS / "aluminium-strip.yaml")]
    for item in sets:
        argv += ["--set", item]
    assert main(argv) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(err) == 1 and err[0].startswith(message)
    if "kernel gain" in message:
        assert "exceeds observer.max_gain = 1000" in err[0]


def test_simulate_json_names_the_observer(capsys):
    from beamrig.cli.main import main

    assert main(["simulate", str(CONFIGS / "aluminium-strip.yaml"), "--json",
                 "--set", "time.duration=1.0"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["observer_kind"] == "modal" and out["observer_modes"] == 4


def test_doubling_solves_the_same_riccati_equation_as_scipy():
    from beamrig.observer.modal_design import doubling, _solve_dare, kalman_gain, sensor_sigmas

    model = modal_model(1.0, 41, 0.01, modes=6)
    design = kalman_gain(model, 0.01, 1e-2, sensor_sigmas((1e-4, 1e-3, 1e-4), (0, 0, 0)))
    q = process_covariance(model, 0.01, 1e-2) + 1e-8 * (np.outer(design.hold, design.hold)
                                                       + np.outer(design.ramp, design.ramp))
    r = design.measurement
    p_scipy = _solve_dare(design.a, design.c, q, r, model)
    p_sda = doubling(design.a, design.c, q, r, model.k)
    np.testing.assert_allclose(p_sda, p_scipy, rtol=1e-7, atol=1e-9 * np.abs(p_scipy).max())


@pytest.mark.parametrize("modes", [1, 2, 3, 4, 5])
def test_strip_designs_for_every_admissible_k(modes):
    """K = 3 and 5 made scipy's DARE fail its Schur reordering before the balancing."""
    cfg = config.replaced(config.load(CONFIGS / "aluminium-strip.yaml"), {"observer.modes": modes})
    obs = make_observer(cfg)
    closed = (np.eye(2 * modes) - obs.design.gain @ obs.design.c) @ obs.design.a
    assert obs.modes == modes and np.abs(np.linalg.eigvals(closed)).max() < 1.0


def test_priming_starts_at_rest_like_the_backstepping_observer():
    x = np.linspace(0.0, 1.0, 41)
    obs = ModalObserver(eps=1.0, nodes=41, dt=0.01, modes=5, process_noise=1e-5,
                        initial_shape=initial_shape(x, 0.1) + 0.02)
    obs.step(0.01, 0.0, 0.03)  # the carriage is not where the initial shape put it
    assert obs.primed and obs.base_position == 0.03 and obs.base_velocity == 0.0
    np.testing.assert_array_equal(obs.previous_shape, obs.shape)
    obs.reset(np.zeros(41))
    obs.step(0.0, 0.0, 0.0)
    assert obs.energy == 0.0 and not obs.shape.any()  # at rest and flat: no stored energy
