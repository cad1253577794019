"""Shared fixtures.  ``--bus SPEC`` points the bus tests at real hardware (e.g. can0)."""

from __future__ import annotations

from pathlib import Path

import pytest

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
