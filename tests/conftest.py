"""Shared fixtures.  ``--bus SPEC`` points the bus tests at real hardware (e.g. can0)."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

import pytest

# One BLAS thread per test process (and the CLIs it starts): the default run's two workers
# share two cores, and OpenBLAS's spinning threads beside the other worker made
# `beamrig modes` take 55.6 s instead of 3.9 s.  Set before any test module imports numpy.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


def pytest_addoption(parser):
    parser.addoption("--bus", default=None,
                     help="run the bus tests on this --bus spec (e.g. can0, vcan0) instead of a virtual bus")


@pytest.fixture
def bus_spec(request):
    return request.config.getoption("--bus")


@pytest.fixture(scope="session")
def paper_config_path() -> Path:
    return CONFIGS / "paper.yaml"


@pytest.hookimpl(tryfirst=True)  # before -m deselects
def pytest_collection_modifyitems(config, items):
    """A ``slow`` test (more than a few seconds) is a ``long`` one: the default run leaves it
    out (pyproject.toml's addopts) and ``.ci/run`` runs it after (``-m long``)."""
    for item in items:
        if item.get_closest_marker("slow") is not None and item.get_closest_marker("long") is None:
            item.add_marker(pytest.mark.long)


@pytest.fixture(autouse=True)
def _quiet_when_marked(request, tmp_path_factory):
    """Under pytest-xdist (the default run's ``-n 2``, pyproject.toml): a test marked ``quiet``
    (it judges wall-clock timing: real-time loops, deadlines, stall records) runs alone; the
    other workers wait at their next test until it is done.  A reader-writer lock across the
    workers' processes: ``quiet`` takes it exclusively, every other test shared; the
    turnstile stops new shared holders from starving a waiting ``quiet`` test."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        yield
        return
    session_dir = tmp_path_factory.getbasetemp().parent  # shared: the workers' basetemps are in it
    quiet = request.node.get_closest_marker("quiet") is not None
    with open(session_dir / "quiet.turnstile", "a") as turnstile, open(session_dir / "quiet.lock", "a") as lock:
        fcntl.flock(turnstile, fcntl.LOCK_EX)
        if quiet:
            fcntl.flock(lock, fcntl.LOCK_EX)  # holding the turnstile: no other test starts meanwhile
        else:
            fcntl.flock(turnstile, fcntl.LOCK_UN)
            fcntl.flock(lock, fcntl.LOCK_SH)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
            if quiet:
                fcntl.flock(turnstile, fcntl.LOCK_UN)
