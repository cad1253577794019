"""Replay a run log: re-run the observer and the law on the logged measurements.

A package, not a module of ``log/``: replay runs the live loop's computation
(:class:`~beamrig.rig.control_step.ControlStep`), so it sits above ``rig/``, while
``log/`` (file format, writer, reader) stays a leaf that imports neither.  Three
concepts, one module each: which config a replay runs (:mod:`.what_if`), the
recomputation and its comparison (:mod:`.run`), and the cross-checks that keep a
damaged or edited log from replaying as exact (:mod:`.consistency`).
"""

from .run import ReplayResult, Trace, plot_replay, replay
from .what_if import FIXED_KEYS, config_tree, loop_rate, what_if_config

__all__ = ["FIXED_KEYS", "ReplayResult", "Trace", "config_tree", "loop_rate", "plot_replay",
           "replay", "what_if_config"]
