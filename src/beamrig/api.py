"""beamrig's Python API: what the ``beamrig`` command does, as functions.

Load a config (with overrides), simulate it offline, run the live loop against the
simulated plant, read a run log into NumPy arrays (or a pandas DataFrame), replay it
as it ran or with changed parameters.  ``docs/notebooks/first-steps.ipynb`` walks
through each.

>>> import beamrig.api as br
>>> cfg = br.load_config("embedded:paper", sets=["time.duration=2.0"])
>>> result = br.simulate(cfg)                      # doctest: +SKIP
>>> float(result.tip[-1])                          # doctest: +SKIP

Errors are :class:`beamrig.errors.BeamrigError` subclasses (``ConfigError`` names the
key; ``LogFormatError`` the file), as on the command line.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from . import config as _config
from .config import Config
from .log.reader import LogContents
from .log.reader import read_log as _read_log

__all__ = ["Config", "load_config", "simulate", "run_demo", "read_log", "log_arrays",
           "log_dataframe", "replay"]


def load_config(source: str | Path | Config = "embedded:paper", *,
                sets: Sequence[str] = (), overrides: Mapping[str, Any] | None = None) -> Config:
    """A validated, frozen config.

    Parameters
    ----------
    source
        A YAML file, ``embedded:NAME`` (a shipped config: ``paper``, ``paper-observer``,
        ``aluminium-strip``, ``bench``) or a :class:`~beamrig.config.Config` to derive from.
    sets
        ``"key.path=value"`` overrides, the value parsed as YAML (the CLI's ``--set``).
    overrides
        ``{"dotted.key": value}`` overrides applied after ``sets``.

    Returns
    -------
    Config

    Raises
    ------
    beamrig.errors.ConfigError
        A bad file, key or value; the message names the key.
    """
    cfg = source if isinstance(source, Config) else _config.load(source, list(sets))
    if isinstance(source, Config) and sets:
        cfg = _config.replaced(cfg, _config.parse_sets(list(sets)))
    if overrides:
        cfg = _config.replaced(cfg, dict(overrides))
    return cfg


def simulate(cfg: Config):
    """Run the offline closed loop (``beamrig simulate``).

    Parameters
    ----------
    cfg
        The config (``sim.scheme``: ``paper`` or ``energy``; ``observer.enabled``: the law
        on the estimate).

    Returns
    -------
    beamrig.model.simulation.SimulationResult
        ``t``, ``w`` and ``wt`` (time levels × nodes, model units), ``force``, ``x``,
        ``tip``, ``base_position``, ``storage`` …
    """
    from .offline import simulate_configured

    return simulate_configured(cfg)


def run_demo(cfg: Config | str = "embedded:paper-observer", *, log: str | Path,
             duration_s: float | None = None, rate_hz: float = 100.0,
             overwrite: bool = False, quiet: bool = True) -> dict[str, Any]:
    """Run the live loop against the simulated plant on a virtual bus (``beamrig demo
    --in-process``), in real time, logging to ``log``.

    Parameters
    ----------
    cfg
        A config or its source (see :func:`load_config`); the plant runs the energy
        scheme in lockstep with the loop.
    log
        The MCAP file to write (an existing one is refused unless ``overwrite``).
    duration_s
        Seconds of control (default: the config's ``time.duration`` in seconds).
    rate_hz
        The loop's rate.
    quiet
        Do not print the run's start-up lines.

    Returns
    -------
    dict
        The run's summary (the ``--json`` keys of ``beamrig demo``: ``cycles``,
        ``missed_cycles``, ``fault``, ``result``, ``log``, ``plant`` …).
    """
    from .rig.session import run_demo_in_process
    from .rig.verdict import judge_into

    cfg = load_config(cfg) if not isinstance(cfg, Config) else cfg
    cfg = _config.replaced(cfg, {"sim.scheme": "energy", "rig.lockstep": True})
    if duration_s is None:
        duration_s = cfg.scaling.time_to_si(cfg.time.duration)
    summary, plant = run_demo_in_process(cfg, rate_hz, duration_s, Path(log), overwrite=overwrite,
                                         announce=(lambda text: None) if quiet else print)
    summary["plant"] = plant
    judge_into(summary, cfg.rig.max_missed_fraction)
    return summary


def read_log(path: str | Path) -> LogContents:
    """Every record of a run log (complete or truncated): ``steps``, ``frames``,
    ``shapes``, ``events``, ``config``, ``metadata`` (:mod:`beamrig.log.reader`)."""
    return _read_log(path)


def log_arrays(log: str | Path | LogContents) -> dict[str, np.ndarray]:
    """The ``/step`` records as NumPy columns named with their unit (``t_s``, ``w0_m``,
    ``u_n``, ``u_model``, ``lateness_us``, ``log_time_ns`` …; see ``log export --format mat``).

    Parameters
    ----------
    log
        A log file or its :func:`read_log` contents.

    Returns
    -------
    dict of str to numpy.ndarray
        One 1-D array per column, one row per cycle.
    """
    from .log.export_arrays import step_columns

    contents = log if isinstance(log, LogContents) else _read_log(log)
    return {c.name: c.values for c in step_columns(contents)}


def log_dataframe(log: str | Path | LogContents):
    """:func:`log_arrays` as a pandas DataFrame (pandas must be installed).

    Raises
    ------
    beamrig.errors.BeamrigError
        pandas is not installed.
    """
    try:
        import pandas as pd
    except ModuleNotFoundError as exc:
        from .errors import BeamrigError

        raise BeamrigError("log_dataframe needs pandas (pip install pandas); "
                           "log_arrays gives the same columns as NumPy arrays") from exc
    return pd.DataFrame(log_arrays(log))


def replay(log: str | Path | LogContents, *, sets: Sequence[str] = (),
           override: Mapping[str, Any] | None = None):
    """Re-run observer and law on a log's measurements (``beamrig replay``).

    Parameters
    ----------
    log
        A log file or its :func:`read_log` contents.
    sets
        ``"key.path=value"`` changes: an open-loop what-if (the logged measurements,
        the new parameters); none: an exact replay (``max_abs_command_diff`` 0).
    override
        A partial config tree merged over the logged config before ``sets``.

    Returns
    -------
    beamrig.replay.ReplayResult
        ``logged`` and ``replayed`` traces (``u``, ``w_hat_1`` … per step),
        ``max_abs_command_diff``, ``changed`` keys, ``consistent``.
    """
    from .replay import replay as _replay

    return _replay(log, override=dict(override) if override else None, sets=list(sets))
