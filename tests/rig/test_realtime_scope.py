"""A run's real-time settings are undone when it ends (rig/scheduler.py RealtimeScope).

The process-wide ones (mlockall, the frozen heap) and a thread left at SCHED_FIFO would
leak into pytest itself if a check failed, so the checks that apply them run in a child
interpreter and report what they saw.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from beamrig.errors import RealtimeRefusedError
from beamrig.protocol import frames as F
from beamrig.rig.scheduler import RealtimeRequest, RealtimeScope
from tests.conftest import ROOT


def _fifo_permitted() -> str | None:
    """Why SCHED_FIFO cannot be tested here, or None."""
    if not hasattr(os, "SCHED_FIFO"):
        return "no SCHED_FIFO on this platform"
    if len(os.sched_getaffinity(0)) < 2:
        return "one CPU only: pinning could not be told from the default"
    probe = subprocess.run([sys.executable, "-c",
                            "import os; os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))"],
                           capture_output=True, text=True)
    if probe.returncode:
        return f"SCHED_FIFO refused here: {probe.stderr.strip().splitlines()[-1]}"
    return None


needs_fifo = pytest.mark.skipif(bool(_fifo_permitted()), reason=_fifo_permitted() or "")


def _child(script: str) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), str(ROOT),
                                                       os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(script)], capture_output=True,
                          text=True, timeout=300, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


_STATE = """
import gc, json, os
def state():
    with open("/proc/self/status") as f:
        locked = [int(l.split()[1]) for l in f if l.startswith("VmLck:")][0]
    return {"policy": os.sched_getscheduler(0), "priority": os.sched_getparam(0).sched_priority,
            "cpus": sorted(os.sched_getaffinity(0)), "locked_kib": locked,
            "frozen": gc.get_freeze_count()}
"""


@needs_fifo
def test_the_scope_applies_every_setting_and_undoes_each_one():
    seen = _child(_STATE + """
from beamrig.rig.scheduler import RealtimeRequest, RealtimeScope
cpu = max(os.sched_getaffinity(0))
before = state()
with RealtimeScope(RealtimeRequest(priority=10, cpu=cpu, lock_memory=True)) as scope:
    inside = state()
    report = scope.report
after = state()
print(json.dumps({"before": before, "inside": inside, "after": after, "report": report, "cpu": cpu}))
""")
    before, inside, after = seen["before"], seen["inside"], seen["after"]
    assert all(line.endswith(": set") for line in seen["report"]), seen["report"]
    assert inside["policy"] == os.SCHED_FIFO and inside["priority"] == 10
    assert inside["cpus"] == [seen["cpu"]] and inside["locked_kib"] > 0 and inside["frozen"] > 0
    assert after == before


def test_the_scope_is_idempotent_and_reports_what_was_refused():
    scope = RealtimeScope(RealtimeRequest(cpu=10_000, timer_slack_ns=None), freeze=False)
    affinity = os.sched_getaffinity(0)
    with scope:
        assert scope.enter() == scope.report  # a second entry changes nothing
        assert [o.name for o in scope.refused] == ["CPU affinity 10000"]
        assert scope.refused[0].reason == "Invalid argument"
    scope.exit()  # a second exit: nothing to undo
    assert os.sched_getaffinity(0) == affinity


@pytest.mark.quiet  # wall-clock timing: runs alone under -n 2 (tests/conftest.py)
@needs_fifo
@pytest.mark.parametrize("ending", ["normal", "fault", "exception"])
def test_nothing_leaks_from_a_controller_or_plant_run(ending):
    """After ControllerNode.run and PlantNode.run return — normally, on a fault or on an
    exception inside the loop — the calling threads are as before, and a 400×400 solve
    (OpenBLAS's workers are created after the run, inheriting the caller's policy and CPU)
    finishes within seconds."""
    seen = _child(_STATE + f"""
import threading, time
import numpy as np
from tests.rig.live import realtime_cfg, run_pair
cpu = max(os.sched_getaffinity(0))
cfg = realtime_cfg("rig.realtime_priority=10", f"rig.cpu={{cpu}}", "rig.lock_memory=true")
ending = {ending!r}
plant_state = {{}}
from beamrig.rig.plant_node import PlantNode
original = PlantNode.run
def wrapped(self, *a, **k):
    plant_state["before"] = state()
    try:
        return original(self, *a, **k)
    finally:
        plant_state["after"] = state()
PlantNode.run = wrapped
during = None
if ending == "fault":
    during = lambda node, plant: (time.sleep(0.5), plant.stop())  # the plant goes silent
elif ending == "exception":
    def during(node, plant):
        time.sleep(0.5)
        def boom(*a, **k):
            raise RuntimeError("injected")
        node.compute.update_energy = boom
before = state()
summary, node, plant = run_pair(cfg, duration_s=1.5, during=during)
after = state()
t = time.monotonic()
a = np.random.default_rng(0).standard_normal((400, 400))
np.linalg.solve(a, a @ np.ones(400))
solve_s = time.monotonic() - t
print(json.dumps({{"before": before, "after": after, "plant": plant_state, "solve_s": solve_s,
                  "fault": summary.get("fault"),
                  "realtime": summary.get("realtime")}}))
""")
    assert all(line.endswith(": set") for line in seen["realtime"]), seen["realtime"]
    if ending != "normal":
        assert seen["fault"], seen
    assert seen["after"] == seen["before"]
    assert seen["plant"]["after"]["policy"] == seen["plant"]["before"]["policy"]
    assert seen["plant"]["after"]["cpus"] == seen["plant"]["before"]["cpus"]
    assert seen["solve_s"] < 30


def test_required_realtime_names_each_refused_setting_and_changes_nothing():

    scope = RealtimeScope(RealtimeRequest(cpu=10_000, timer_slack_ns=None), latency_us=None)
    affinity = os.sched_getaffinity(0)
    with pytest.raises(RealtimeRefusedError) as refused:
        scope.check_granted()
    assert refused.value.refused == [("CPU affinity 10000", "Invalid argument")]
    assert "rig.require_realtime" in str(refused.value) and "CPU affinity 10000 refused" in str(refused.value)
    assert os.sched_getaffinity(0) == affinity
    RealtimeScope(RealtimeRequest(cpu=min(affinity), timer_slack_ns=None)).check_granted()  # granted: quiet


@pytest.mark.parametrize("command", ["control", "plant"])
def test_required_realtime_refuses_to_start_with_exit_2(command, tmp_path):
    args = [sys.executable, "-m", "beamrig", command, "--bus", f"virtual:rt-{os.getpid()}", "--duration", "1",
            "--set", "rig.require_realtime=true", "--set", "rig.cpu=1000"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("error: rig.require_realtime: refused to start") and "CPU affinity 1000 refused" in last
    assert "plant: ready" not in proc.stderr


def test_required_realtime_refused_at_the_real_entry_still_refuses_the_run(monkeypatch):
    """The probe ran before the drive's start-up (up to minutes with a CiA 402 boot and homing);
    a setting refused when the loop really enters was reported and the loop ran anyway."""
    import threading

    from beamrig.protocol.bus import open_bus
    from beamrig.rig.controller import ControllerNode
    from beamrig.rig.plant_node import PlantNode
    from tests.rig.live import rig_cfg, unique_bus

    monkeypatch.setattr(RealtimeScope, "check_granted", lambda self: None)  # the probe granted it
    cfg = rig_cfg("rig.require_realtime=true", "rig.cpu=1000")
    affinity = os.sched_getaffinity(0)
    bus = unique_bus()
    with open_bus(bus) as plant_bus, open_bus(bus) as control_bus:
        plant = PlantNode(cfg, plant_bus)
        thread = threading.Thread(target=plant.run, daemon=True)
        thread.start()
        node = ControllerNode(cfg, control_bus, duration_s=1.0)
        try:
            with pytest.raises(RealtimeRefusedError) as refused:
                node.run()
        finally:
            plant.stop()
            thread.join(5)
    assert refused.value.refused == [("CPU affinity 1000", "Invalid argument")]
    assert node.stats.count == 0 and plant.drive.state is not F.DriveState.ENABLED
    assert os.sched_getaffinity(0) == affinity  # what was applied is undone
