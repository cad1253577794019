"""control --excite: the spec, the hold's gains, the command (chirp, hold, limits)."""

from __future__ import annotations

import math

import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.errors import ConfigError
from beamrig.model.modes import clamped_frequencies
from beamrig.rig.excitation import Excitation, ExcitationSpec, hold_gains, sampled_radius
from beamrig.rig.loop_config import rig_config


def _bench():
    return rig_config(config.load("embedded:bench"))


def test_the_spec_parses_and_bad_ones_name_the_flag():
    assert ExcitationSpec.parse("hold").kind == "hold"
    spec = ExcitationSpec.parse("chirp:1:60:10:0.5")
    assert (spec.f0_hz, spec.f1_hz, spec.duration_s, spec.amplitude_n) == (1.0, 60.0, 10.0, 0.5)
    assert str(spec) == "chirp:1:60:10:0.5"
    for bad in ("tap", "chirp:1:60:10", "chirp:a:60:10:1", "chirp:60:1:10:1", "chirp:1:60:0:1",
                "chirp:1:60:10:-1", "chirp:1:nan:10:1"):
        with pytest.raises(ConfigError, match="--excite"):
            ExcitationSpec.parse(bad)


def test_a_bad_excite_is_exit_2_before_the_bus_opens(capsys):
    assert main(["control", "--bus", "virtual:never", "--excite", "chirp:1:2"]) == 2
    assert capsys.readouterr().err.startswith("error: --excite")


def test_the_hold_is_stiff_and_its_sampled_loop_stable():
    cfg = _bench()
    gains = hold_gains(cfg, ExcitationSpec.parse("hold"))
    scale = cfg.scaling
    k = gains.hold_n_per_m * scale.length_m / scale.force_N  # back to model units
    b = gains.hold_ns_per_m * scale.length_m / (scale.force_N * scale.time_s)
    assert sampled_radius(cfg, k, b) <= 1.0 + 1e-3
    # at 1 kHz bench.yaml gets the full hold, (ε + m)(10 Ω1)²; a much stiffer one is unstable
    omega1 = clamped_frequencies(cfg.model.eps, cfg.model.base_mass, cfg.nodes)[0]
    assert k == pytest.approx((cfg.model.eps + cfg.model.base_mass) * (10 * omega1) ** 2, rel=1e-12)
    assert sampled_radius(cfg, 100 * k, b) > 1.01


def test_a_slow_loop_gets_a_softer_but_stable_hold():
    slow = rig_config(config.load("embedded:paper-observer", ["rig.rate_hz=50"]))
    fast = rig_config(config.load("embedded:paper-observer", ["rig.rate_hz=1000"]))
    spec = ExcitationSpec.parse("hold")
    assert hold_gains(slow, spec).hold_n_per_m < hold_gains(fast, spec).hold_n_per_m


def test_the_chirp_then_the_hold_within_the_force_limit():
    cfg = _bench()
    exc = Excitation(cfg, ExcitationSpec.parse("chirp:1:60:2:0.5"))
    assert exc.chirp_cycles == 2000
    # at rest on the centre the chirp is the sine alone
    u = [exc(k, 0.0) for k in range(2000)]
    t = [k / 1000 for k in range(2000)]
    expected = [0.5 * math.sin(2 * math.pi * (ti + 0.5 * 59 * ti * ti / 2)) for ti in t]
    assert max(abs(a - b) for a, b in zip(u, expected)) < 1e-12
    # then the hold: about where the chirp left the base, pushing back on a displacement
    assert exc(2000, 0.0) == 0.0
    gains = exc.gains
    assert exc(2001, 1e-5) == pytest.approx(-gains.hold_n_per_m * 1e-5 - gains.hold_ns_per_m * 1e-5 / 1e-3)
    assert exc(2002, 1.0) == -20.0  # saturated at control.force_limit (20 N)
    assert exc.metadata()["excitation"] == "chirp:1:60:2:0.5"
