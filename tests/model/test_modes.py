"""Natural frequencies converge under refinement; the closed loop is stable."""

import numpy as np
import pytest

from beamrig.model.modes import clamped_frequencies, closed_loop_eigenvalues


def test_clamped_frequencies_converge_second_order():
    levels = [clamped_frequencies(1.0, 0.05, n)[:4] for n in (21, 41, 81, 161)]
    diffs = np.array([np.abs(a - b) for a, b in zip(levels, levels[1:])])
    ratios = diffs[:-1] / diffs[1:]
    assert np.all(ratios > 3.5), ratios  # ≈ 4: second order
    assert np.all(np.diff(levels[-1]) > 0)


def test_closed_loop_is_stable_and_damps_the_first_mode():
    lam = closed_loop_eigenvalues(1.0, 0.05, 41, 1.0, 1.75)
    assert lam.size == 82
    assert np.all(lam.real < 0)
    # high modes barely damped with a base mass (docs/model-and-observer.md §1)
    assert lam.real.max() > -1e-2


def test_mode_table_quantities():
    from beamrig.model.modes import damping_ratios, decay_times, describe, mode_list
    from beamrig.units import Scaling

    lam = np.array([-0.5 - 3j, -0.5 + 3j, -2.0 + 0j, -0.0 + 7j])
    modes = mode_list(lam)
    np.testing.assert_array_equal(modes, [-2.0, -0.5 + 3j, 7j])  # one per mode, by frequency
    np.testing.assert_allclose(damping_ratios(modes), [1.0, 0.5 / np.hypot(0.5, 3), 0.0])
    np.testing.assert_allclose(decay_times(modes)[:2], np.log(50) / np.array([2.0, 0.5]))
    assert np.isinf(decay_times(modes)[2])
    rows = describe(modes, Scaling(time_s=0.1))  # model time unit 0.1 s
    assert rows[1]["hz"] == pytest.approx(3 / (2 * np.pi * 0.1))
    assert rows[1]["decay_time_s"] == pytest.approx(0.1 * np.log(50) / 0.5)
    assert rows[2]["decay_time_s"] is None


def test_convergence_flags_follow_the_grid():
    """Low modes agree with the half-spacing grid within 1 %, the grid's top modes do not;
    a coarser grid converges fewer modes."""
    from beamrig.model.modes import converged

    fine = converged(1.0, 0.05, 41, 1.0, 1.75)
    coarse = converged(1.0, 0.05, 11, 1.0, 1.75)
    assert fine[:6].all() and not fine[-1]
    assert coarse.sum() < fine.sum()
