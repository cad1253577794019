"""rig.drive / rig.cia402 keys and the --drive flag: bad values are one error line naming the key."""

import subprocess
import sys

import pytest

from beamrig import config
from beamrig.errors import ConfigError
from tests.rig.live import RIG_CONFIG


def _load(*sets):
    return config.load(RIG_CONFIG, list(sets))


def test_defaults_with_drive_cia402():
    s = _load("rig.drive=cia402").rig.cia402
    assert (s.node_id, s.mode, s.heartbeat_ms, s.abort_connection) == (16, "cst", 250, "quick_stop")
    assert _load().rig.drive == "beamrig" and _load().rig.cia402 is None


@pytest.mark.parametrize("sets, key", [
    (["rig.drive=cia402", "rig.cia402.node_id=1"], "rig.cia402.node_id"),  # EMCY 0x081
    (["rig.drive=cia402", "rig.cia402.node_id=3"], "rig.cia402.node_id"),  # heartbeat 0x703
    (["rig.drive=cia402", "rig.cia402.node_id=128"], "rig.cia402.node_id"),
    (["rig.drive=cia402", "rig.cia402.mode=csp"], "rig.cia402.mode"),
    (["rig.drive=cia402", "rig.cia402.heartbeat_ms=150"], "rig.cia402.heartbeat_ms"),
    (["rig.drive=cia402", "rig.cia402.abort_connection=none"], "rig.cia402.abort_connection"),
    (["rig.drive=cia402", "rig.cia402.rated_force_N=0"], "rig.cia402.rated_force_N"),
    (["rig.drive=cia402", "rig.cia402.max_speed=-1"], "rig.cia402.max_speed"),
    (["rig.drive=cia402", "rig.cia402.rated_force_N=1", "rig.cia402.max_force_N=100"], "rig.cia402.max_force_N"),
    (["rig.drive=cia402", "rig.cia402.bogus=1"], "rig.cia402.bogus"),
    (["rig.cia402.node_id=5"], "rig.cia402"),  # settings without rig.drive: cia402
    (["rig.drive=canopen"], "rig.drive"),
])
def test_bad_keys_name_the_key(sets, key):
    with pytest.raises(ConfigError, match=f": {key}"):
        _load(*sets)


def test_node_id_error_names_the_colliding_frame():
    with pytest.raises(ConfigError, match="0x082, beamrig's EMCY_DRIVE"):
        _load("rig.drive=cia402", "rig.cia402.node_id=2")


def _beamrig(*args):
    return subprocess.run([sys.executable, "-m", "beamrig", *args], capture_output=True, text=True, timeout=120)


def test_cli_drive_flag_errors_are_one_line_exit_2():
    out = _beamrig("control", "--bus", "virtual:x", "--drive", "cia402", "--set", "rig.cia402.node_id=2",
                   "--duration", "0.1")
    assert out.returncode == 2 and out.stderr.strip().count("\n") == 0
    assert out.stderr.startswith("error: ") and "rig.cia402.node_id" in out.stderr
    out = _beamrig("plant", "--bus", "virtual:x", "--drive", "ethercat")
    assert out.returncode == 2 and "--drive" in out.stderr


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # canopen's own logger.warn
def test_a_missing_eds_names_the_key(tmp_path):
    from beamrig.cia402.master import load_od

    with pytest.raises(ConfigError, match="rig.cia402.eds: no such file"):
        load_od(_load("rig.drive=cia402", f"rig.cia402.eds={tmp_path / 'none.eds'}").rig.cia402)
    bad = tmp_path / "bad.eds"
    bad.write_text("[1000]\nParameterName=x\n")
    with pytest.raises(ConfigError, match="rig.cia402.eds: .*not a usable EDS"):
        load_od(_load("rig.drive=cia402", f"rig.cia402.eds={bad}").rig.cia402)


def test_a_bad_eds_is_refused_before_the_loop(tmp_path):
    """The controller refuses it while it is built: an error line and exit 2, no run."""
    out = _beamrig("control", "--bus", "virtual:x", "--drive", "cia402", "--duration", "0.1",
                   "--set", f"rig.cia402.eds={tmp_path / 'none.eds'}")
    assert out.returncode == 2 and out.stderr.startswith("error: ") and "rig.cia402.eds" in out.stderr


def test_no_drive_on_the_bus_ends_the_run_naming_the_object():
    """Nobody answers: the start-up ends at boot_timeout_s, naming what it waited for (0x1000)."""
    import time

    from beamrig.cia402.master import Master
    from beamrig.errors import ProtocolError
    from beamrig.protocol.bus import open_bus
    from tests.rig.live import unique_bus

    settings = _load("rig.drive=cia402", "rig.cia402.boot_timeout_s=0.3").rig.cia402
    with open_bus(unique_bus(), filters=None) as bus:
        master = Master(bus, settings)
        master.node.sdo.RESPONSE_TIMEOUT = 0.05
        t0 = time.monotonic()
        with pytest.raises(ProtocolError, match="drive 16: no boot-up or heartbeat on 0x710 and no answer "
                                                "to an SDO read of 0x1000"):
            master.configure(period_us=20000, force_limit_N=1.0)
        assert time.monotonic() - t0 < 2.0
