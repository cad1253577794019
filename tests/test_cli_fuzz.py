"""Fuzzed configs through every CLI entry that reads one (simulate, modes, kernel, tune,
plant, control, demo, replay --config, --set): exit 0, 1 or 2, one ``error:`` line,
never a traceback, never a hang.

Each example mutates a shipped config tree (random keys set or deleted, hostile values:
non-finite, huge, negative, wrong types, YAML specials) and runs it.  Valid examples
are run short (a coarse grid, a few thousand node-steps), so every example takes a
fraction of a second; the validation itself sees every example.
"""

from __future__ import annotations

import contextlib
import copy
import io
import signal
import subprocess
import sys

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from beamrig import config
from beamrig.cli.main import main
from beamrig.errors import ConfigError
from tests.conftest import CONFIGS

pytestmark = pytest.mark.long  # fuzzing: out of the default run, in .ci/run's -m long

BASES = {p.stem: config.read_raw(p) for p in sorted(CONFIGS.glob("*.yaml"))}


def _leaves(tree, prefix=""):
    for key, value in tree.items():
        path = f"{prefix}{key}"
        yield path
        if isinstance(value, dict):
            yield from _leaves(value, path + ".")


def _all_keys():
    """Every key of every shipped config plus every key the dataclasses know."""
    keys = {k for tree in BASES.values() for k in _leaves(tree)}
    keys |= set(_leaves(config.to_tree(config.load(CONFIGS / "paper.yaml"))))
    return sorted(keys)


KEYS = _all_keys()
SPECIAL = [".inf", "-.inf", ".nan", "1e-400", "1e400", "0", "-0.0", "NaN", "Infinity", "", "~",
           "0x10", "1_000", "1e-6", "yes", "2001-01-01", "!!binary aGk=", "[1, 2"]
scalars = st.one_of(
    st.floats(), st.floats(min_value=-10, max_value=10), st.integers(-(2**70), 2**70),
    st.integers(-3, 5), st.booleans(), st.none(), st.sampled_from(SPECIAL),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=12))
values = st.one_of(scalars, st.lists(scalars, max_size=3),
                   st.dictionaries(st.text(max_size=6), scalars, max_size=3))
known = st.sampled_from(KEYS)
paths = st.one_of(known, known, known, st.text("abcdefghijklmnop._", min_size=1, max_size=20))
mutations = st.lists(st.tuples(st.sampled_from(["set", "delete"]), paths, values),
                     min_size=1, max_size=3)


def mutate(tree: dict, ops) -> dict:
    tree = copy.deepcopy(tree)
    for op, path, value in ops:
        parts = path.split(".")
        node = tree
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        if op == "set":
            node[parts[-1]] = value
        else:
            node.pop(parts[-1], None)
    return tree


def runnable(tree: dict) -> dict | None:
    """The tree to run: invalid ones as they are (refused at once), valid ones cut to a
    few thousand node-steps (``time.duration`` shortened), None for a fine grid."""
    try:
        cfg = config.from_dict(copy.deepcopy(tree))
    except ConfigError:
        return tree
    if cfg.nodes > 81:
        return None
    steps = max(1, 20_000 // cfg.nodes)
    if cfg.steps > steps:
        tree = mutate(tree, [("set", "time.duration", steps * cfg.time.dt)])
    return tree


class Hang(BaseException):
    """Not an Exception: the CLI's guard must not turn it into an error line."""


@contextlib.contextmanager
def time_limit(seconds: int):
    def alarm(signum, frame):
        raise Hang(f"no result within {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with time_limit(60), contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, err.getvalue()


def check(code: int, err: str) -> None:
    assert code in (0, 1, 2), err
    assert "Traceback" not in err and "internal error" not in err, err
    errors = [line for line in err.splitlines() if line.startswith("error: ")]
    if code == 2:  # a bad input: one line (1 is a failed run: a live fault or a divergence)
        assert len(errors) == 1, err


FUZZ = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.filter_too_much, HealthCheck.too_slow])


@pytest.fixture(autouse=True)
def private_kernel_cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("BEAMRIG_CACHE_DIR", str(tmp_path_factory.mktemp("kernels")))


def test_validation_raises_only_config_errors():
    """Many examples, no run: the one gate every command passes."""

    @settings(max_examples=400, deadline=None)
    @given(st.sampled_from(sorted(BASES)), mutations)
    def body(base, ops):
        try:
            config.from_dict(mutate(BASES[base], ops))
        except ConfigError as exc:
            assert len(str(exc)) < 400 and "\n" not in str(exc)

    body()


def fuzz_command(tmp_path, argv, max_examples: int) -> None:
    """Run ``argv(path)`` on mutated configs written to ``path``."""
    path = tmp_path / "fuzz.yaml"

    @settings(FUZZ, max_examples=max_examples)
    @given(st.sampled_from(sorted(BASES)), mutations)
    def body(base, ops):
        tree = runnable(mutate(BASES[base], ops))
        if tree is not None:
            path.write_text(yaml.safe_dump(tree, allow_unicode=True))
            check(*run(argv(str(path))))

    body()


@pytest.mark.parametrize("command", ["simulate", "modes", "kernel"])
def test_offline_commands(tmp_path, command):
    fuzz_command(tmp_path, lambda path: [command, path, "--json"], 40)


@pytest.mark.parametrize("command", ["plant", "control"])
def test_live_commands(tmp_path, command):
    """The live entries with a fuzzed config, no peer, a tenth of a second each."""
    fuzz_command(tmp_path, lambda path: [command, "--bus", "virtual:fuzz", "--config", path,
                                         "--duration", "0.1"], 12)


def test_tune(tmp_path):
    fuzz_command(tmp_path, lambda path: ["tune", path, "--json"], 4)


def test_demo(tmp_path):
    """The whole demo (plant thread, controller, log, figures) on a fuzzed config."""
    log = str(tmp_path / "demo.mcap")
    fuzz_command(tmp_path, lambda path: ["demo", "--in-process", "--config", path, "--duration",
                                         "0.2", "--rate", "50", "--log", log, "--force"], 3)


def test_replay_override(tmp_path):
    """``replay LOG --config OVERRIDE`` with a fuzzed override tree."""
    log = tmp_path / "run.mcap"
    assert run(["simulate", "embedded:paper", "--set", "time.duration=0.3", "--log", str(log)])[0] == 0
    path = tmp_path / "override.yaml"

    @settings(FUZZ, max_examples=15)
    @given(mutations)
    def body(ops):
        path.write_text(yaml.safe_dump(mutate({}, ops), allow_unicode=True))
        check(*run(["replay", str(log), "--config", str(path), "--json"]))

    body()


def test_set_values():
    """Random ``--set`` strings (the value parsed as YAML) on a small run."""

    @FUZZ
    @given(st.sampled_from(KEYS), st.one_of(st.sampled_from(SPECIAL), st.text(max_size=30)))
    def body(key, text):
        check(*run(["simulate", "embedded:paper", "--set", "time.duration=0.05",
                    "--set", f"{key}={text}"]))

    body()


@pytest.mark.parametrize("ops", [
    [("set", "control.c0", float("inf"))],
    [("set", "grid.dx", 1e-6)],
    [("set", "time.duration", "1e400")],
    [("delete", "model", None)],
    [("set", "observer", [1, 2])],
])
def test_console_script_handful(tmp_path, ops):
    """The real entry point in a subprocess: exit 2 and one line, within a timeout."""
    path = tmp_path / "fuzz.yaml"
    path.write_text(yaml.safe_dump(mutate(BASES["paper"], ops)))
    proc = subprocess.run([sys.executable, "-m", "beamrig", "simulate", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
