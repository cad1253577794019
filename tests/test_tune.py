"""The slender strip end to end: modes against Euler–Bernoulli, tune, and tuned runs."""

import json

import numpy as np
import pytest
from scipy.linalg import eig

from beamrig import config
from beamrig.errors import ConfigError
from beamrig.cli.main import main
from beamrig.model.fem import assemble
from beamrig.model.modes import clamped_frequencies, closed_loop_eigenvalues, mode_list
from beamrig.model.simulation import simulate
from beamrig.model.tuning import force_check, slowest_decay, tune, tuned_modes

STRIP = "embedded:aluminium-strip"
# 500 × 30 × 2 mm 6061 aluminium, from the datasheet values (not from the config)
E, G, RHO, KAPPA, L, B, T = 68.9e9, 26e9, 2700.0, 5 / 6, 0.5, 0.03, 0.002


def test_strip_config_is_the_strip():
    p = config.load(STRIP).model.physical
    area, inertia = B * T, B * T**3 / 12
    assert p.EI == pytest.approx(E * inertia, rel=1e-3)
    assert p.kappa_G_A == pytest.approx(KAPPA * G * area, rel=1e-3)
    assert p.rho_A == pytest.approx(RHO * area, rel=1e-3)
    assert config.load(STRIP).model.eps == pytest.approx(4.3e-6, rel=0.02)


def test_strip_modes_match_euler_bernoulli():
    """Clamped–free Euler–Bernoulli: f_k = (β_k L)²/(2π) √(EI/(ρA L⁴)), β_k L = 1.8751, 4.6941, 7.8548.

    At ε = 4e-6 shear and rotary effects are below 0.1 % for these modes; the 41-node
    grid adds its own second-order error (0.7 % on the third)."""
    cfg = config.load(STRIP)
    scale = cfg.scaling
    hz = scale.frequency_to_hz(clamped_frequencies(cfg.model.eps, cfg.model.base_mass, cfg.nodes)[:3])
    euler_bernoulli = (np.array([1.8751, 4.6941, 7.8548]) ** 2 / (2 * np.pi)
                       * np.sqrt(E * B * T**3 / 12 / (RHO * B * T * L**4)))
    assert np.all(np.abs(hz / euler_bernoulli - 1) < [1e-3, 3e-3, 1e-2]), hz / euler_bernoulli - 1
    assert hz[0] == pytest.approx(6.53, abs=0.01)


@pytest.fixture(scope="module")
def strip_tuned():
    cfg = config.load(STRIP, ["observer.enabled=false", "control.physical.stiffness_N_per_m=80",
                              "control.physical.damping_Ns_per_m=5"])  # untuned gains
    return cfg, tune(cfg, 2)


def test_tune_improves_the_slowest_mode_within_the_force_limit(strip_tuned):
    cfg, result = strip_tuned
    assert result.decay_rate > 5 * result.decay_rate_before > 0
    assert result.force.simulated and result.force.max_abs_force <= cfg.control.force_limit
    # a local optimum: nudging either gain by 10 % does not beat it
    for f0, f1 in ((1.1, 1), (1 / 1.1, 1), (1, 1.1), (1, 1 / 1.1)):
        lam = closed_loop_eigenvalues(cfg.model.eps, cfg.model.base_mass, cfg.nodes,
                                      f0 * result.c0, f1 * result.c1)
        assert slowest_decay(mode_list(lam), 2) <= result.decay_rate * (1 + 1e-3)


def test_tuned_simulation_decays_at_the_closed_loop_eigenvalue(strip_tuned):
    """Project a `simulate` run on the first beam mode's left eigenvector: its decay rate is −Re λ."""
    cfg, result = strip_tuned
    run_cfg = config.replaced(cfg, {"control.c0": result.c0, "control.c1": result.c1,
                                    "time.duration": 35.0})
    run = simulate(run_cfg)
    assert np.max(np.abs(run.force)) < run_cfg.control.force_limit  # the law never saturated
    mats = assemble(cfg.model.eps, cfg.model.base_mass, cfg.nodes)
    n = cfg.nodes
    k = mats.stiffness.copy()
    k[-1, -1] += result.c0
    d = np.zeros((n, n))
    d[-1, -1] = result.c1
    minv = np.linalg.inv(mats.mass)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ d]])
    lam, left = eig(a, left=True, right=False)
    omega1 = clamped_frequencies(cfg.model.eps, cfg.model.base_mass, n)[0]
    first = np.argmin(np.abs(lam - 1j * omega1))  # the first beam mode (the base mode is apart)
    q = np.abs(np.concatenate([run.w, run.wt], axis=1) @ left[:, first].conj())
    slope = np.polyfit(run.t, np.log(q), 1)[0]
    assert -slope == pytest.approx(-lam[first].real, rel=0.05)
    assert -lam[first].real == pytest.approx(result.decay_rate, rel=0.05)  # it is the slowest


def test_force_check_finds_the_simulated_maximum():
    cfg = config.load(STRIP, ["observer.enabled=false", "control.physical.force_limit_N=0.5"])
    check = force_check(cfg, 3 * cfg.control.c0, 3 * cfg.control.c1)
    run = simulate(config.replaced(cfg, {"control.c0": 3 * cfg.control.c0,
                                         "control.c1": 3 * cfg.control.c1,
                                         "control.force_limit": 1.0}))
    assert check.simulated
    assert check.max_abs_force == pytest.approx(np.max(np.abs(run.force)), rel=1e-12)
    assert check.max_abs_force <= check.bound


def test_tuned_modes_count_the_base_mode():
    lam = np.array([-1.0 + 0j, -5.0 + 0j, -0.1 + 2j, -0.2 + 5j, -0.3 + 9j])
    np.testing.assert_array_equal(tuned_modes(lam, 1), lam[:3])  # overdamped base pair + 1 mode
    lam = np.array([-0.5 + 1j, -0.1 + 2j, -0.2 + 5j])
    np.testing.assert_array_equal(tuned_modes(lam, 1), lam[:2])


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_tune_cli_json_contract(capsys):
    assert main(["tune", "embedded:paper", "--json", "--modes", "1"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("c0", "c1", "stiffness_N_per_m", "damping_Ns_per_m", "before", "after"):
        assert key in data
    assert set(data["after"][0]) >= {"hz", "zeta"}
    assert data["slowest_decay_rate_per_s"] > data["slowest_decay_rate_per_s_before"]


@pytest.mark.parametrize("argv, match", [
    (["tune", STRIP, "--set", "control.physical.force_limit_N=1e-4"], "tune: no admissible gains"),
    (["tune", STRIP, "--modes", "0"], "--modes: must be >= 1"),
])
def test_tune_bad_input_is_one_line(capsys, argv, match):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and match in err


def test_strip_runs_through_simulate_and_modes(capsys):
    assert main(["simulate", STRIP, "--set", "time.duration=6", "--json"]) == 0
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert data["scheme"] == "energy" and data["steps"] == round(6 / 0.011666)
    assert data["stiffness_N_per_m"] == pytest.approx(970.2)
    assert "warning: time.dt" in err and "resolves modes 1-3" in err
    assert main(["modes", STRIP, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    modes = data["closed_loop_modes"]
    beam = [m for m in modes if 6 < m["hz"] < 7]
    assert len(beam) == 1 and beam[0]["zeta"] > 0.02 and beam[0]["converged"]
    assert [m["above_nyquist"] for m in modes] == [m["hz"] > 500.0 for m in modes]
    assert not modes[-1]["converged"]  # the grid's last mode is never converged
    assert len(data["closed_loop"]) == 2 * data["nodes"]


def test_plant_node_runs_the_strip_and_warns(capsys):
    """The realtime plant steps the strip at the 1 kHz period (no rate refusal) and names the
    under-resolved modes."""
    code = main(["plant", "--bus", "virtual:n1-strip-plant", "--config", STRIP, "--mode", "realtime",
                 "--duration", "0.05", "--json"])
    out, err = capsys.readouterr()
    assert code == 0 and json.loads(out)["drive_fault"] == "NONE"
    assert err.startswith("warning: time.dt = 0.01167 (1 ms) resolves modes 1-3")


@pytest.mark.slow
def test_tune_respects_an_active_force_limit(strip_tuned):
    """With a 0.3 N drive the free optimum (1.2 N) is out of reach: tune stops on the limit."""
    cfg, free = strip_tuned
    limited_cfg = config.replaced(cfg, {"control.physical.force_limit_N": 0.3,
                                        "time.duration": 11.666})  # |U| peaks in the first second
    limited = tune(limited_cfg, 2)
    assert limited.force.simulated
    assert limited.force.max_abs_force <= limited_cfg.control.force_limit * (1 + 1e-12)
    assert limited.force.max_abs_force > 0.9 * limited_cfg.control.force_limit  # on the limit
    assert limited.decay_rate_before < limited.decay_rate < free.decay_rate


# ---------------------------------------------------------------- the loop's rate (issue 28, item 6)

@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_tune_designs_for_the_sampled_loop_and_names_the_modes_above_nyquist(capsys):
    """At rig.rate_hz 10 (Nyquist 5 Hz) the strip's beam modes 6.5 and 41 Hz cannot be damped
    by the loop: tune said nothing and returned the 1 kHz gains."""
    slow = config.load(STRIP, ["observer.enabled=false", "rig.rate_hz=10"])
    result = tune(slow, 2)
    assert result.excluded_modes == (1, 2) and result.rate_hz == 10
    fast = tune(config.load(STRIP, ["observer.enabled=false"]), 2)
    assert fast.excluded_modes == ()
    assert abs(result.c0 / fast.c0 - 1) > 0.5  # a different design, not the same gains
    assert main(["tune", STRIP, "--set", "observer.enabled=false", "--set", "rig.rate_hz=10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["excluded_modes"] == [1, 2] and out["nyquist_hz"] == 5.0
    assert [row["mode"] for row in out["after"]] == ["base"]


def test_tune_labels_the_base_mode():
    from beamrig.model.sampled import SampledLoop, base_mode_index
    from beamrig.model.tuning import loop_period, tuned_sampled

    cfg = config.load(STRIP)
    loop = SampledLoop(cfg.model.eps, cfg.model.base_mass, cfg.nodes, loop_period(cfg))
    lam_s, lam_c = tuned_sampled(loop, cfg.control.c0, cfg.control.c1, 2)
    scale = cfg.scaling
    base = base_mode_index(cfg.model.eps, cfg.model.base_mass, cfg.nodes, cfg.control.c0,
                           cfg.control.c1, lam_c)
    # the base on its 970 N/m spring: 3.6 Hz, well damped; the beam modes 6.5 and 41.5 Hz
    assert scale.frequency_to_hz(lam_c[base].imag) == pytest.approx(3.58, abs=0.05)
    # at 1 kHz the sampled modes are the continuous ones within a few per cent
    assert np.allclose(lam_s.imag, lam_c.imag, rtol=0.02)


def test_tunes_force_limit_error_speaks_si_for_a_physical_config():
    cfg = config.load(STRIP, ["control.physical.force_limit_N=0.0001"])
    with pytest.raises(ConfigError, match=r"N/m, .* N s/m .* N > control.physical.force_limit_N = 0.0001 N"):
        tune(cfg, 2)
