"""rig/stall_recorder.py: each kind of late iteration gets its cause from what the kernel counted."""

import gc
import sys
import threading
import time

import pytest

from beamrig.rig.stall_recorder import Stall, StallRecorder

pytestmark = pytest.mark.quiet  # wall-clock timing: runs alone under the default run's -n 2 (tests/conftest.py)

_made: list[StallRecorder] = []


@pytest.fixture(autouse=True)
def closed_after_each_test():
    """Every recorder a test starts is closed after it (as the nodes do in their ``finally``)."""
    yield
    while _made:
        _made.pop().close()


def _made_recorder(*args, **kwargs) -> StallRecorder:
    recorder = StallRecorder(*args, **kwargs)
    _made.append(recorder)
    return recorder

GAP_S = 0.03  #: each provoked stall; the threshold below is a third of it


def _recorder(name="loop"):
    recorder = _made_recorder(name, threshold_ms=GAP_S * 1e3 / 3)
    recorder.start()
    recorder.tick()
    return recorder


def _spin(seconds):
    end = time.thread_time() + seconds  # CPU time: a descheduled spinner still spins this long
    while time.thread_time() < end:
        pass


def test_a_sleep_is_blocked_or_woken_late():
    recorder = _recorder()
    time.sleep(GAP_S)
    recorder.tick()
    (stall,) = recorder.stalls
    assert stall.gap_ms >= GAP_S * 1e3 and stall.cpu_ms < 0.5 * stall.gap_ms
    # on a busy host the kernel may also have taken its CPU when it woke
    assert stall.cause() == ("preempted" if stall.involuntary else "blocked or woken late"), stall


def test_own_work_is_own_work():
    recorder = _recorder()
    _spin(GAP_S)
    recorder.tick()
    (stall,) = recorder.stalls
    assert stall.cpu_ms >= 0.8 * GAP_S * 1e3, stall
    # a busy host preempts the spinner too: own work is the cause where the CPU time is most of the gap
    assert stall.cause() == ("own work" if stall.cpu_ms > 0.5 * stall.gap_ms else "preempted"), stall


def test_a_counting_thread_says_how_much_it_handled_over_the_gap():
    recorder = _made_recorder("serving", threshold_ms=GAP_S * 1e3 / 3, counts_items=True)
    recorder.start()
    recorder.tick()
    recorder.items += 3  # e.g. three frames handled in the late iteration
    time.sleep(GAP_S)
    recorder.tick()
    (stall,) = recorder.stalls
    assert stall.items == 3
    assert _recorder("plain").items == 0 and not _recorder("plain").counts_items


def test_cpu_time_with_nothing_handled_and_no_sleep_is_the_machines():
    # what the VM did to the plant's serving loop: 5.8 ms of CPU charged, no frame handled
    charged = Stall("plant-serving", 0.0, 1, gap_ms=5.6, cpu_ms=5.8, voluntary=0, involuntary=0,
                    minor_faults=0, major_faults=0, collections=0, items=0)
    assert charged.cause() == "charged, no work done (the machine)"
    worked = Stall("plant-serving", 0.0, 1, gap_ms=5.6, cpu_ms=5.8, voluntary=0, involuntary=0,
                   minor_faults=0, major_faults=0, collections=0, items=40)
    assert worked.cause() == "own work"
    uncounted = Stall("controller", 0.0, 1, gap_ms=5.6, cpu_ms=5.8, voluntary=0, involuntary=0,
                      minor_faults=0, major_faults=0, collections=0)
    assert uncounted.cause() == "own work"  # a thread that counts nothing: no way to tell


def test_a_garbage_collection_is_named():
    recorder = _recorder()
    gc.collect()
    time.sleep(GAP_S)
    recorder.tick()
    (stall,) = recorder.stalls
    assert stall.collections >= 1 and stall.cause() == "garbage collection"


@pytest.fixture
def long_switch_interval():
    old = sys.getswitchinterval()
    sys.setswitchinterval(0.2)  # the GIL changes hands only when its holder waits or after 0.2 s
    yield
    sys.setswitchinterval(old)


def test_a_thread_that_holds_the_gil_is_named(long_switch_interval):
    """The loop thread sleeps 1 ms; meanwhile a Python thread spins with the GIL: the loop
    thread's gap is the other thread's CPU time, and the record names it."""
    go, recorded = threading.Event(), threading.Event()

    def hog():
        go.wait(10)
        _spin(3 * GAP_S)
        recorded.wait(10)  # alive until the tick: a dead thread's CPU clock cannot be read

    recorder = _made_recorder("loop", threshold_ms=GAP_S * 1e3 / 3)
    thread = threading.Thread(target=hog, name="hog")
    recorder.start()
    thread.start()
    recorder.watch(thread)
    recorder.tick()
    go.set()
    time.sleep(0.001)  # gives the GIL to the hog, which keeps it while it spins
    recorder.tick()
    recorded.set()
    thread.join()
    (stall,) = recorder.stalls
    assert stall.others_ms["hog"] >= 0.8 * 3 * GAP_S * 1e3, stall  # all its spin fell in the gap
    if stall.others_ms["hog"] > 0.5 * stall.gap_ms:  # else a busy host preempted the hog for longer
        assert stall.cause() == "thread hog ran (the GIL)", stall


def test_an_off_recorder_records_nothing():
    recorder = StallRecorder("loop", threshold_ms=0.0)
    recorder.start()
    recorder.tick()
    time.sleep(GAP_S)
    recorder.tick()
    assert recorder.report() == [] and not recorder.enabled


def test_the_records_are_bounded_and_json():
    recorder = _made_recorder("loop", threshold_ms=1e-6)  # every tick is late
    recorder.start()
    for _ in range(1000):
        recorder.tick()
    report = recorder.report()
    assert 0 < len(report) <= 200 and set(report[0]) == {*Stall.__dataclass_fields__, "cause"}


def test_the_gc_callback_lives_only_while_a_recorder_is_open():
    """What a run changes in its process it gives back: the collection counter is installed by
    the first started recorder and removed with the last one closed (twice: idempotent)."""
    before = list(gc.callbacks)
    first, second = StallRecorder("a", threshold_ms=1.0), StallRecorder("b", threshold_ms=1.0)
    first.start()
    second.start()
    assert len(gc.callbacks) == len(before) + 1
    first.close()
    first.close()
    assert len(gc.callbacks) == len(before) + 1  # the second still counts
    second.close()
    assert gc.callbacks == before
