"""One settling-time definition, named with whose norm it is (issue 28, item 7)."""

import math

from beamrig.model.beam import SETTLING_DEFINITION, describe_settling


def test_a_settling_time_names_its_norm_and_definition():
    assert describe_settling("plant ‖w‖", 7.9234) == "plant ‖w‖ settles (2 %) at 7.92 s"
    assert "2 % of its maximum" in SETTLING_DEFINITION


def test_a_run_that_did_not_settle_says_within_what_time():
    # it printed "settling time None s" (and nan) for short runs
    assert describe_settling("plant ‖w‖", None, 3.14) == "plant ‖w‖ not settled within 3.14 s"
    assert describe_settling("estimate ‖ŵ‖", math.nan, 2.0) == "estimate ‖ŵ‖ not settled within 2 s"
