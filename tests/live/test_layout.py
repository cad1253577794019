"""The shipped Foxglove layout names only topics and fields the log has."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from beamrig.log.live_schema import ENVELOPE_DTYPE, LIVE_TOPICS
from beamrig.log.schema import LOG_JSONSCHEMA, SHAPE_MSGDEF, STEP_NAMES, TOPICS

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove" / "beamrig-layout.json"
#: The fields of each numeric topic a layout may plot.
FIELDS = {"/step": set(STEP_NAMES), "/observer/shape": {"w_hat", "x"},
          "/live/step_envelope": set(ENVELOPE_DTYPE.names), "/live/step_batch": set(STEP_NAMES)}
#: Panels whose config names one topic to show whole messages of, and its schema.
WHOLE_TOPIC = {"topicToRender": ("/events", "foxglove.Log")}


def _layout() -> dict:
    return json.loads(LAYOUT.read_text(encoding="utf-8"))


def _message_paths(node) -> list[str]:
    """Every Plot series and x-axis path in a panel config."""
    found = []
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "value" and isinstance(value, str) and value.startswith("/"):
                found.append(value)
            else:
                found += _message_paths(value)
    elif isinstance(node, list):
        for item in node:
            found += _message_paths(item)
    return found


def _split(path: str) -> tuple[str, str]:
    """``/observer/shape.w_hat[:]`` → (``/observer/shape``, ``w_hat``): the longest log topic."""
    topic = max((t.topic for t in TOPICS + LIVE_TOPICS if path.startswith(t.topic + ".")), key=len, default=None)
    assert topic is not None, f"{path}: not a log topic"
    field = re.split(r"[.\[{]", path[len(topic) + 1:], maxsplit=1)[0]
    return topic, field


def _leaves(tree) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    assert set(tree) >= {"first", "second", "direction"}, tree
    return _leaves(tree["first"]) + _leaves(tree["second"])


def test_the_schema_tables_agree_with_the_schemas():
    assert {line.split()[1] for line in SHAPE_MSGDEF.splitlines()} == FIELDS["/observer/shape"]
    assert {"level", "name", "message"} <= set(LOG_JSONSCHEMA["properties"])


def _check(path: str) -> None:
    topic, field = _split(path)
    assert field in FIELDS.get(topic, ()), f"{path}: {topic} has no field {field!r}"


def test_every_topic_and_field_the_layout_plots_is_in_the_log_schema():
    paths = _message_paths(_layout()["configById"])
    assert len(paths) >= 12
    for path in paths:
        _check(path)


def test_the_layout_plots_what_the_issue_asks_for():
    paths = {_split(p) for p in _message_paths(_layout()["configById"])}
    wanted = {("/step", f) for f in ("w0_m", "phi0_rad", "base_w", "u_n", "v_hat", "lateness_us",
                                      "latency_us", "compute_us")}
    assert wanted | {("/observer/shape", "w_hat"), ("/observer/shape", "x")} <= paths
    # live, each /step series also as its window's envelope (no aliased first-of-window trace alone)
    for f in ("w0_m", "u_n", "lateness_us"):
        assert {("/live/step_envelope", f"{f}_min"), ("/live/step_envelope", f"{f}_max")} <= paths
    shape = _layout()["configById"]["Plot!shape"]  # ŵ(x) against x, not against time
    assert shape["xAxisVal"] == "currentCustom" and shape["xAxisPath"]["value"] == "/observer/shape.x[:]"


def test_whole_topic_panels_name_log_topics_with_their_schema():
    schemas = {t.topic: t.schema_name for t in TOPICS}
    shown = [(key, cfg[key]) for cfg in _layout()["configById"].values() for key in WHOLE_TOPIC if key in cfg]
    assert shown, "no events panel"
    for key, topic in shown:
        assert (topic, schemas.get(topic)) == WHOLE_TOPIC[key]


def test_the_split_tree_shows_every_panel_once():
    layout = _layout()
    leaves = _leaves(layout["layout"])
    assert sorted(leaves) == sorted(layout["configById"])
    assert 0 < layout["layout"]["splitPercentage"] < 100


@pytest.mark.parametrize("bad", ["/step.no_such_field", "/nope.x", "/observer/shape.w[:]", "/events.level",
                                 "/live/step_envelope.w0_m"])
def test_the_check_catches_a_wrong_path(bad):
    with pytest.raises(AssertionError):
        _check(bad)


def test_the_layout_has_a_stop_button_on_the_operator_channel():
    from beamrig.log.operator import STOP_TOPIC

    buttons = [cfg for key, cfg in _layout()["configById"].items() if key.startswith("Publish!")]
    assert [b["topicName"] for b in buttons] == [STOP_TOPIC]
    assert json.loads(buttons[0]["value"]) == {} and buttons[0]["buttonText"].startswith("Stop")
