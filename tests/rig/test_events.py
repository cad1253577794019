"""The rate-limited event log: first of a name recorded, repeats counted, a closing tally."""

from beamrig.rig.events import EventLog


def test_repeats_within_the_window_are_counted_and_reported_with_the_next_record():
    sunk = []
    log = EventLog(lambda *event: sunk.append(event), window_s=1.0)
    assert log.add(0.0, "warning", "EMCY", "a") is not None
    for k in range(1, 100):
        assert log.add(k * 0.005, "warning", "EMCY", "a") is None
    later = log.add(1.5, "warning", "EMCY", "b")
    assert later.message == "b (+99 more since 0.000 s)"
    assert log.add(1.6, "info", "OTHER", "c") is not None  # another name is not held back
    assert log.counts() == {"EMCY": 101, "OTHER": 1}
    assert [e[1] for e in sunk] == ["EMCY", "EMCY", "OTHER"]


def test_flush_records_one_tally_per_name_and_keeps_the_worst_level():
    log = EventLog(window_s=10.0)
    log.add(0.0, "info", "X", "first")
    log.add(0.1, "info", "X", "again")
    log.add(0.2, "error", "X", "worse")
    log.flush()
    tally = log.events[-1]
    assert (tally.name, tally.level) == ("X", "error")
    assert tally.message == "2 more between 0.000 s and 0.200 s (3 in all)"
    log.flush()
    assert len(log.events) == 2  # nothing held any more


def test_memory_is_bounded_whatever_the_names():
    log = EventLog(window_s=0.0, max_events=10)
    for k in range(1000):
        log.add(float(k), "warning", f"N{k % 3}", "m")
    log.flush()
    assert len(log.events) <= 10 + 3
    assert sum(log.counts().values()) == 1000


def test_one_event_type_and_every_literal_event_name_is_in_the_vocabulary():
    """Live nodes and the log reader share beamrig.log.event.Event; a name given as a literal at
    an ``event(level, NAME, …)`` call is an EventName (a new kind of event is added there)."""
    import ast
    from pathlib import Path

    from beamrig.log import reader
    from beamrig.log.event import Event, EventName
    from beamrig.rig import events

    assert reader.Event is events.Event is Event
    src = Path(events.__file__).parents[1]
    names = {member.value for member in EventName}
    literal = []
    for path in sorted(src.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("event", "_event", "_log_event") and len(node.args) == 3
                    and isinstance(node.args[1], ast.Constant)):
                literal.append((f"{path.relative_to(src)}:{node.lineno}", node.args[1].value))
    assert [(where, name) for where, name in literal if name not in names] == []


def test_an_event_keeps_its_name_as_a_plain_string_and_an_unknown_name_still_reads():
    from beamrig.log.event import Event, EventName

    log = EventLog()
    event = log.add(0.25, "info", EventName.DONE, "duration reached")
    assert type(event.name) is str and event.name == "DONE" and event.kind is EventName.DONE
    assert event.t_ns == 250_000_000 and event.line().endswith("DONE: duration reached")
    old = Event(1_700_000_000_123_456_789, "warning", "SOME_RETIRED_NAME", "from an old log")
    assert old.kind is None and old.log_time_ns == 1_700_000_000_123_456_789  # ns kept exactly
    assert EventName.drive_emcy("TRAVEL_LIMIT") == "DRIVE_TRAVEL_LIMIT"
    assert EventName.cia402_emcy(0x7300) == "CIA402_EMCY_7300"
