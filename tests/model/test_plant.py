"""The non-ideal plant (``plant:``): bit-identity without it, the exact energy balance with it,
Timoshenko convergence, modal damping, passive friction, the drive and the sensors."""

import math

import numpy as np
import pytest
import scipy.linalg

from beamrig import config
from beamrig.errors import ConfigError
from beamrig.model import modes as M
from beamrig.model.actuator import Drive
from beamrig.model.energy_scheme import EnergyScheme
from beamrig.model.plant import NonIdealPlant
from beamrig.model.sensors import SensorChain
from beamrig.model.simulation import make_plant, simulate
from beamrig.offline import simulate_configured
from tests.reference.drive_reference import Actuator

PAPER = "embedded:paper"
EFFECTS = {
    "rotary": ["plant.rotary_inertia=0.05"],
    "tip_mass": ["plant.tip_mass=0.02"],
    "kelvin_voigt": ["plant.damping.kelvin_voigt=0.01"],
    "modal": ["plant.damping.modal_ratio=0.02"],
    "friction": ["plant.friction.coulomb_N=0.002", "plant.friction.viscous_Ns_per_m=0.1"],
    "drive": ["plant.actuator.bandwidth_hz=1", "plant.actuator.delay_s=0.013",
              "plant.actuator.force_resolution=1e-4"],
}
ALL = [s for sets in EFFECTS.values() for s in sets]


def _cfg(*sets, path=PAPER):
    return config.load(path, ["sim.scheme=energy", *sets])


@pytest.mark.parametrize("block", ["plant: {}", "plant.sensor.delay_s=0"])
@pytest.mark.parametrize("observer", [False, True])
def test_without_plant_effects_every_result_is_bit_identical(block, observer):
    sets = [f"observer.enabled={str(observer).lower()}", "time.duration=2"]
    plain = config.load("embedded:paper-observer", sets)
    extra = ["plant={}"] if block == "plant: {}" else [block]
    other = config.load("embedded:paper-observer", sets + extra)
    assert other.plant is not None
    a, b = simulate_configured(plain), simulate_configured(other)
    np.testing.assert_array_equal(a.w, b.w)
    np.testing.assert_array_equal(a.force, b.force)
    assert repr(a.summary()) == repr(b.summary())  # nan-aware: the same text


@pytest.mark.parametrize("base", ["controlled", "clamped"])
def test_the_non_ideal_step_without_effects_is_the_energy_scheme(base):
    cfg = _cfg("plant={}", f"sim.base={base}")
    ideal, plant = EnergyScheme(cfg), NonIdealPlant(cfg)
    for k in range(300):
        if base == "controlled" and k % 2:
            c = cfg.control
            assert plant.step_collocated(c.c0, c.c1, 1e9) == pytest.approx(
                ideal.step_collocated(c.c0, c.c1, 1e9), abs=1e-13)
        else:
            ideal.step(0.01 * math.sin(0.1 * k))
            plant.step(0.01 * math.sin(0.1 * k))
    assert np.abs(plant.w - ideal.w).max() < 1e-13
    assert np.abs(plant.wt - ideal.wt).max() < 1e-12
    assert plant.tip_rotation == pytest.approx(ideal.tip_rotation, abs=1e-13)
    assert plant.storage() == pytest.approx(ideal.storage(), rel=1e-12)


@pytest.mark.parametrize("effect", [*EFFECTS, "all"])
def test_energy_balance_holds_to_round_off_with_every_term_reported(effect):
    sets = ALL if effect == "all" else EFFECTS[effect]
    result = simulate(_cfg(*sets, "observer.enabled=false", "time.duration=4"))
    e = result.extra
    energy = e["plant_energy"]
    balance = np.diff(energy) - (e["plant_work"][1:] - e["plant_damping_loss"][1:] - e["plant_friction_loss"][1:])
    assert np.abs(balance).max() < 1e-13 * energy[0]
    assert np.all(e["plant_damping_loss"] >= 0) and np.all(e["plant_friction_loss"] >= 0)
    damped = effect in ("kelvin_voigt", "modal", "all")
    assert (e["plant_damping_loss"].sum() > 0) == damped
    assert (e["plant_friction_loss"].sum() > 0) == (effect in ("friction", "all"))
    assert result.summary()["energy_initial"] == energy[0]


def test_coulomb_friction_is_passive_under_the_passivity_law():
    cfg = _cfg("plant.friction.coulomb_N=0.01", "plant.friction.regularisation_m_per_s=1e-3",
               "observer.enabled=false")
    plant = NonIdealPlant(cfg)
    c = cfg.control
    lyap = [plant.storage() + 0.5 * c.c0 * plant.base_position**2]
    for _ in range(cfg.steps):
        plant.step_collocated(c.c0, c.c1, c.force_limit)
        lyap.append(plant.storage() + 0.5 * c.c0 * plant.base_position**2)
    steps = np.diff(lyap)
    assert steps.max() <= 1e-15 * lyap[0]
    assert lyap[-1] < 1e-2 * lyap[0]


def _timoshenko(nodes: int, mu: float) -> np.ndarray:
    dx = 1.0 / (nodes - 1)
    cfg = _cfg(f"grid.dx={dx}", f"time.dt={dx / 2}", f"plant.rotary_inertia={mu}")
    return M.plant_clamped_frequencies(cfg)[:3]


def test_timoshenko_frequencies_converge_at_second_order():
    w = [_timoshenko(n, 0.05) for n in (11, 21, 41, 81)]
    orders = np.log2(np.abs(w[1] - w[0]) / np.abs(w[2] - w[1]))
    assert np.all((1.8 < orders) & (orders < 2.2)), orders
    orders = np.log2(np.abs(w[2] - w[1]) / np.abs(w[3] - w[2]))
    assert np.all((1.8 < orders) & (orders < 2.2)), orders


def test_timoshenko_tends_to_the_shear_beam_as_mu_goes_to_zero():
    shear = M.clamped_frequencies(1.0, 0.05, 21)[:3]
    gaps = [np.abs(_timoshenko(21, mu) / shear - 1.0).max() for mu in (1e-2, 1e-3, 1e-4)]
    assert gaps[0] > 1e-3  # μ matters …
    assert gaps[1] < gaps[0] / 5 and gaps[2] < gaps[1] / 5  # … and its effect is O(μ)
    assert gaps[2] < 1e-4


def test_modal_ratio_damps_every_clamped_mode_at_zeta_omega():
    zeta = 0.03
    cfg = _cfg(f"plant.damping.modal_ratio={zeta}", "sim.base=clamped")
    lam = np.linalg.eigvals(M.plant_system(cfg, 0.0, 0.0, clamped=True))
    np.testing.assert_allclose(-lam.real / np.abs(lam), zeta, rtol=1e-8)
    # free decay of the first mode in the time-stepper: energy ∝ e^{−2ζω t}
    plant = NonIdealPlant(cfg)
    mats = plant.matrices
    k, m = mats.stiffness[:-1, :-1], mats.mass[:-1, :-1]
    omega2, vecs = scipy.linalg.eigh(k, m)
    n = mats.x.size
    shape = np.zeros(n)
    shape[:-1] = vecs[:, 0]
    plant._z[:] = 0.0
    plant._z[:n] = shape
    plant._z[2 * n:3 * n] = mats.phi_of_w @ shape
    omega = math.sqrt(omega2[0])
    period = 2 * math.pi / omega
    e0 = plant.storage()
    steps = round(10 * period / plant.dt)
    for _ in range(steps):
        plant.step(0.0)
    rate = -math.log(plant.storage() / e0) / (2 * steps * plant.dt)
    assert rate == pytest.approx(zeta * omega, rel=0.03)


@pytest.mark.parametrize("tau, delay, q", [(0.05, 0.0, 0.0), (None, 0.025, 0.0), (0.03, 0.037, 0.01),
                                           (0.02, 0.03, 0.0)])
def test_the_drive_kernel_equals_the_reference(tau, delay, q):
    dt = 0.01
    fast, slow = Drive(dt, tau, delay, q), Actuator(dt, tau, delay, q)
    commands = np.random.default_rng(1).normal(size=200)
    np.testing.assert_allclose([fast.mean_force(u) for u in commands],
                               [slow.mean_force(u) for u in commands], rtol=1e-13, atol=1e-15)
    assert fast.force == pytest.approx(slow.force, rel=1e-13)


def test_the_drive_lags_delays_and_quantises_exactly():
    dt, tau = 0.01, 0.05
    lag = Drive(dt, tau, 0.0, 0.0)
    means = [lag.mean_force(1.0) for _ in range(20)]
    t = dt * np.arange(1, 21)
    np.testing.assert_allclose(lag.force, 1 - math.exp(-0.2 / tau), rtol=1e-12)
    exact_mean = 1 - tau / dt * (np.exp(-(t - dt) / tau) - np.exp(-t / tau))
    np.testing.assert_allclose(means, exact_mean, rtol=1e-12)
    delayed = Drive(dt, None, 2.5 * dt, 0.0)
    out = [delayed.mean_force(u) for u in (1.0, 2.0, 3.0, 4.0, 5.0)]
    assert out == pytest.approx([0.0, 0.0, 0.5, 1.5, 2.5])  # half of step n−3, half of n−2
    assert Drive(dt, None, 0.0, 0.25).mean_force(0.4) == 0.5


def test_the_sensor_chain_delays_biases_and_quantises():
    cfg = _cfg("plant.sensor.delay_s=0.02", "plant.sensor.bias.W=0.5", "plant.sensor.quantisation.w0=0.25")
    chain = SensorChain(cfg)  # dt = 0.01: two steps of delay
    reads = [chain.read(float(k), 0.0, float(k)) for k in range(5)]
    assert [r[0] for r in reads] == [0.0, 0.0, 0.0, 1.0, 2.0]
    assert [r[2] for r in reads] == [0.5, 0.5, 0.5, 1.5, 2.5]


BAD_VALUES = [
    ("plant.rotary_inertia=-0.1", "plant.rotary_inertia: must be >= 0"),
    ("plant.tip_mass=-1", "plant.tip_mass: must be >= 0"),
    ("plant.tip_mass_kg=0.1", "plant.tip_mass_kg: needs model.physical"),
    ("plant.damping.kelvin_voigt=-1e-3", "plant.damping.kelvin_voigt: must be >= 0"),
    ("plant.damping.modal_ratio=2", "plant.damping.modal_ratio: must be <= 1"),
    ("plant.damping.modal_ratio=-0.1", "plant.damping.modal_ratio: must be >= 0"),
    ("plant.actuator.bandwidth_hz=0", "plant.actuator.bandwidth_hz: must be > 0"),
    ("plant.actuator.delay_s=-0.01", "plant.actuator.delay_s: must be >= 0"),
    ("plant.actuator.delay_s=1e4", "plant.actuator.delay_s: 10000 s is more than"),
    ("plant.actuator.force_resolution=-1", "plant.actuator.force_resolution: must be >= 0"),
    ("plant.friction.coulomb_N=-1", "plant.friction.coulomb_N: must be >= 0"),
    ("plant.friction.viscous_Ns_per_m=-1", "plant.friction.viscous_Ns_per_m: must be >= 0"),
    ("plant.friction.regularisation_m_per_s=0", "plant.friction.regularisation_m_per_s: must be > 0"),
    *((f"plant.sensor.{kind}.{ch}=-1e-6", f"plant.sensor.{kind}.{ch}: must be >= 0")
      for kind in ("noise", "quantisation") for ch in ("w0", "phi0", "W")),
    *((f"plant.sensor.bias.{ch}=.nan", f"plant.sensor.bias.{ch}: must be a finite number")
      for ch in ("w0", "phi0", "W")),
    ("plant.sensor.delay_s=-1", "plant.sensor.delay_s: must be >= 0"),
    ("plant.sensor.seed=-1", "plant.sensor.seed: must be >= 0"),
    ("plant.sensor.gain=1", "plant.sensor.gain: unknown key"),
    ("plant.actuator.bandwidth_hz=fast", "plant.actuator.bandwidth_hz: must be a number"),
    ("plant.tip_mass=1", None),  # together with tip_mass_kg below
]


@pytest.mark.parametrize("setting, message", BAD_VALUES[:-1])
def test_each_plant_key_refuses_a_bad_value_naming_it(setting, message):
    with pytest.raises(ConfigError, match="^embedded:paper: " + message.replace("(", r"\(")):
        _cfg(setting)


def test_plant_keys_that_conflict_or_the_paper_scheme_cannot_represent_are_refused():
    with pytest.raises(ConfigError, match="plant.tip_mass: give tip_mass .* or tip_mass_kg"):
        config.load("embedded:aluminium-strip", ["plant.tip_mass=1e-5", "plant.tip_mass_kg=0.01"])
    with pytest.raises(ConfigError, match="plant.damping.kelvin_voigt: the paper scheme cannot represent it"):
        config.load(PAPER, ["plant.damping.kelvin_voigt=0.01"])
    cfg = config.load(PAPER, ["plant.sensor.noise.W=1e-6"])  # sensors are not the scheme's
    assert type(make_plant(cfg)).__name__ == "PaperScheme"


def test_tip_mass_in_kg_is_scaled_like_the_base_mass():
    strip = config.load("embedded:aluminium-strip", ["plant.tip_mass_kg=0.5"])  # = the carriage's mass
    plant = NonIdealPlant(strip)
    added = plant.matrices.mass[0, 0] - EnergyScheme(strip).matrices.mass[0, 0]
    assert added == pytest.approx(strip.model.base_mass, rel=1e-12)


@pytest.mark.parametrize("base", ["controlled", "clamped"])
def test_the_plant_kernel_equals_the_dense_numpy_reference(base):
    from tests.reference.plant_effects_reference import PlantReference

    sets = ["plant.rotary_inertia=0.02", "plant.tip_mass=0.01", "plant.damping.kelvin_voigt=0.003",
            "plant.damping.modal_ratio=0.01", "plant.friction.coulomb_N=0.003",
            "plant.friction.viscous_Ns_per_m=0.05", "plant.friction.regularisation_m_per_s=0.01",
            f"sim.base={base}"]
    cfg = _cfg(*sets)
    fast = NonIdealPlant(cfg)
    slow = PlantReference(fast.matrices, fast._rot, dt=cfg.time.dt, eta=0.003, zeta=0.01, cv=0.05,
                          fc=0.003, vs=0.01, clamped=base == "clamped")
    n = cfg.nodes
    slow.w, slow.v = fast.w.copy(), fast.wt.copy()
    slow.phi = fast.phi[:-1].copy()
    for k in range(300):
        u = 0.05 * math.sin(0.05 * k)
        fast.step(u)
        slow.step(u)
    assert np.abs(fast.w - slow.w).max() < 1e-12
    assert np.abs(fast.wt - slow.v).max() < 1e-11
    assert np.abs(fast.phi[:-1] - slow.phi).max() < 1e-12
    assert np.abs(fast._z[3 * n:-1] - slow.psi).max() < 1e-11
