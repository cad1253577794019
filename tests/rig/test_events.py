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
