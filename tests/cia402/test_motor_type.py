"""The motor type (0x6402): a linear motor's torque objects are forces (0x6076 in mN), a
rotary motor's are torques (0x6076 in mN·m) through the screw of rig.cia402.feed_m_per_rev
and gear_ratio; a rotary motor without them is refused with one line naming 0x6402 and the
keys.  The simulated drive declares either (its EDS: 0x6402 = 0, linear).

Before issue 21 nothing read 0x6402: a rotary drive's 0x6076 (mN·m) was taken as mN, every
force wrong by 2π·gear/feed (≈ 1257 for a 5 mm screw).
"""

import math

import pytest

from beamrig import config, units
from beamrig.cia402 import objects as O
from beamrig.errors import ConfigError
from tests.cia402.helpers import run_loop
from tests.rig.live import RIG_CONFIG, rig_cfg

FEED_M = 0.005  #: a 5 mm lead screw
GEAR = 2.0
RATED_MNM = 8  #: 0x6076 of the rotary drive: 8 mN·m = 8e-3 · 2π · 2 / 0.005 ≈ 20.1 N


def _rotary(node, plant):
    """The simulated drive declares a rotary motor on the screw (0x6402, 0x6091, 0x6092, 0x6076)."""
    sdo, counts_per_m = plant.drive.sim.node.sdo, plant.drive.sim.settings.counts_per_m
    sdo[O.MOTOR_TYPE].raw = 0x000A  # sinusoidal PM brushless
    sdo[O.GEAR_RATIO][1].raw, sdo[O.GEAR_RATIO][2].raw = round(GEAR), 1
    sdo[O.FEED_CONSTANT][1].raw, sdo[O.FEED_CONSTANT][2].raw = round(FEED_M * counts_per_m), 1
    sdo[O.RATED_TORQUE].raw = RATED_MNM


def _report(node) -> str:
    return " ".join(e.message for e in node.eventlog.events if e.name == "DRIVE")


def test_a_rotary_motor_converts_its_torques_through_the_screw():
    cfg = rig_cfg("rig.drive=cia402", f"rig.cia402.feed_m_per_rev={FEED_M}", f"rig.cia402.gear_ratio={GEAR}")
    applied = []

    def before(node, plant):
        _rotary(node, plant)
        apply = plant.drive.sim._apply_torque

        def recording():
            apply()
            applied.append(plant.drive.sim.force_n)

        plant.drive.sim._apply_torque = recording

    summary, node, plant, commands = run_loop(cfg, duration_s=1.0, before=before)
    assert summary["fault"] is None, summary["fault_message"]
    rated_n = RATED_MNM * 1e-3 * 2 * math.pi * GEAR / FEED_M
    assert summary["cia402_motor"] == "rotary"
    assert summary["cia402_rated_force_N"] == pytest.approx(rated_n, rel=1e-12)
    assert plant.drive.sim._rated_n() == pytest.approx(rated_n, rel=1e-12)  # both sides agree on the force
    report = _report(node)
    assert "0x6402 0x000A (sinusoidal PM brushless motor): rotary motor" in report
    assert "0x6091 gear 2/1, 0x6092 feed 5000/1" in report
    # commands and applied forces: the same 0.1 % steps of the rated force (not of 8 mN)
    step = rated_n / 1000
    assert commands and max(abs(f) for f in applied) > 10 * step
    for force in applied:
        assert abs(force / step - round(force / step)) < 1e-6


def test_a_rotary_motor_without_its_screw_is_refused_naming_0x6402_and_the_keys():
    cfg = rig_cfg("rig.drive=cia402")
    summary, _, _, commands = run_loop(cfg, duration_s=1.0, before=_rotary)
    assert summary["fault"] == "DRIVE_FAULT" and summary["cycles"] == 0 and not commands
    message = summary["fault_message"]
    assert "\n" not in message
    for word in ("0x6402 0x000A", "rotary motor", "rig.cia402.feed_m_per_rev", "rig.cia402.gear_ratio",
                 "rig.cia402.motor: linear"):
        assert word in message


def test_the_shipped_linear_drive_says_so():
    summary, node, _, _ = run_loop(rig_cfg("rig.drive=cia402"), duration_s=0.3)
    assert summary["fault"] is None and summary["cia402_motor"] == "linear"
    assert summary["cia402_rated_force_N"] == 20.0
    assert "0x6402 0x0000 (non-standard motor): linear motor, 0x6076 in mN" in _report(node)


def test_torque_and_force_through_a_screw():
    assert units.force_per_torque(0.005, 2.0) == pytest.approx(2 * math.pi * 2.0 / 0.005)
    assert units.force_to_torque(units.torque_to_force(0.3, 0.01, 3.0), 0.01, 3.0) == pytest.approx(0.3)


@pytest.mark.parametrize(("overrides", "key"), [
    (["rig.cia402.motor=rotary"], "rig.cia402.feed_m_per_rev"),
    (["rig.cia402.motor=linear", "rig.cia402.feed_m_per_rev=0.005"], "rig.cia402.feed_m_per_rev"),
    (["rig.cia402.feed_m_per_rev=0"], "rig.cia402.feed_m_per_rev"),
    (["rig.cia402.gear_ratio=-1"], "rig.cia402.gear_ratio"),
    (["rig.cia402.motor=stepper"], "rig.cia402.motor"),
])
def test_bad_motor_keys_are_one_error_naming_the_key(overrides, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        config.load(RIG_CONFIG, ["rig.drive=cia402", *overrides])
