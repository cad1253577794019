"""Natural frequencies converge under refinement; the closed loop is stable."""

import numpy as np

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
