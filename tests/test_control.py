import math

import pytest

from beamrig.control import PassivityLaw


def test_law_is_the_paper_law_inside_limits():
    law = PassivityLaw(1.0, 1.75, force_limit=10.0)
    assert law(0.1, -0.2) == pytest.approx(-0.1 + 0.35)
    assert law.flags == 0


def test_saturation_and_slew_flags():
    law = PassivityLaw(1.0, 1.0, force_limit=0.5, slew_limit=100.0, dt=0.001)
    u = law(-10.0, 0.0)  # wants +10: slew allows 0.1 per step
    assert u == pytest.approx(0.1) and law.flags == PassivityLaw.SLEW_LIMITED
    for _ in range(10):
        u = law(-10.0, 0.0)
    assert u == 0.5 and law.flags & PassivityLaw.SATURATED
    law.reset()
    assert law.last == 0.0 and law.flags == 0


def test_no_slew_limit_by_default():
    law = PassivityLaw(2.0, 0.0, force_limit=math.inf)
    assert law(-1e6, 0.0) == 2e6
