"""Observer gain kernel: exact boundary data, accuracy, order, the two methods, the bound, the cache."""

from __future__ import annotations

import math

import numpy as np
import pytest

from beamrig.errors import ConfigError, NumericsError
from beamrig.observer import kernel_cache
from beamrig.observer.kernel import solve_kernel
from beamrig.observer.kernel_characteristics import characteristics
from beamrig.observer.kernel_march import march
from tests.reference.kernel_reference import characteristics_reference, march_reference

METHODS = ["march", "characteristics"]

# docs/model-and-observer.md §4, ε = 1, Richardson-extrapolated (both solvers agree to 1e-7)
REF_X = [0.0, 0.2, 0.4, 0.5, 0.6, 0.8, 1.0]
REF_P = [-0.5, -0.4265558, -0.3504601, -0.3084726, -0.2620848, -0.1499613, 0.0]
REF_PY = [0.125, 0.1876525, 0.2149196, 0.2134864, 0.2005575, 0.1341250, 0.0]


@pytest.fixture
def cache_dir(tmp_path):
    return tmp_path / "kernels"


def solve(eps, dx, method, **kw):
    return solve_kernel(eps, dx, method, cache=False, **kw)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("eps", [1.0, 0.25, 0.1])
def test_boundary_data_are_exact(method, eps):
    b = 1 / math.sqrt(eps)
    k = solve(eps, 0.025, method)
    x = k.x
    assert k.p00 == pytest.approx(-b * b / 2, rel=1e-14)
    assert np.diag(k.p) == pytest.approx(b * b / 2 * (x - 1), rel=1e-12, abs=1e-14)
    assert np.all(k.p[-1, :] == 0.0)
    assert k.p_x0[-1] == 0.0 and k.py_x0[-1] == pytest.approx(0.0, abs=1e-12)
    # p_y(0, 0) = b⁴/8 to second order (characteristics computes it from the integrals)
    assert k.py_x0[0] == pytest.approx(b**4 / 8, rel=2e-3)


@pytest.mark.parametrize("method", METHODS)
def test_diagonal_derivatives(method):
    """One-sided differences at the diagonal approach p_y(x,x) = b⁴/8 (x−1)², p_x = b²/2 − p_y."""
    eps, b = 0.25, 2.0
    errors = []
    for n in (40, 80):
        k = solve(eps, 1 / n, method)
        h, p = 1 / n, k.p
        i = np.arange(2, n - 1)
        x = i * h
        py = (3 * p[i, i] - 4 * p[i, i - 1] + p[i, i - 2]) / (2 * h)  # second-order backward in y
        px = (-3 * p[i, i] + 4 * p[i + 1, i] - p[i + 2, i]) / (2 * h)  # forward in x
        errors.append(max(np.max(np.abs(py - b**4 / 8 * (x - 1) ** 2)),
                          np.max(np.abs(px - (b * b / 2 - b**4 / 8 * (x - 1) ** 2)))))
    assert errors[1] < 0.02 and errors[0] / errors[1] > 3.0


@pytest.mark.parametrize("method", METHODS)
def test_reference_values_at_eps_1(method):
    k = solve(1.0, 0.025, method)
    idx = [round(v * 40) for v in REF_X]
    assert np.max(np.abs(k.p_x0[idx] - REF_P)) < 1e-3
    assert np.max(np.abs(k.py_x0[idx] - REF_PY)) < 1e-3


def _pde_residual(p: np.ndarray, b: float) -> float:
    """Max residual of (28) with a 2h-spaced stencil (not the solver's) on interior points."""
    n = p.shape[0] - 1
    h = 1 / n
    x = np.linspace(0, 1, n + 1)
    worst = 0.0
    for j in range(2, n):
        for i in range(j + 2, n - 1):
            pyy = (p[i, j + 2] - 2 * p[i, j] + p[i, j - 2]) / (4 * h * h)
            pxx = (p[i + 2, j] - 2 * p[i, j] + p[i - 2, j]) / (4 * h * h)
            integral = np.trapezoid(p[j:i + 1, j] * np.sinh(b * (x[i] - x[j:i + 1])), dx=h)
            res = pyy - pxx - b * b * p[i, j] + b**3 * np.sinh(b * (x[i] - x[j])) - b**3 * integral
            worst = max(worst, abs(res))
    return worst


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("eps", [1.0, 0.25])
def test_pde_residual_second_order(method, eps):
    b = 1 / math.sqrt(eps)
    coarse, fine = (_pde_residual(solve(eps, 1 / n, method).p, b) for n in (40, 80))
    assert fine < coarse
    assert coarse / fine > 3.2  # → 4 for second order


@pytest.mark.parametrize("method", METHODS)
def test_convergence_to_reference_is_second_order(method):
    idx = np.array(REF_X)
    errs = []
    for n in (20, 40, 80):
        k = solve(1.0, 1 / n, method)
        i = np.round(idx * n).astype(int)
        errs.append(np.max(np.abs(k.p_x0[i] - REF_P)) + np.max(np.abs(k.py_x0[i] - REF_PY)))
    # the reference itself is good to ~2e-4: compare the first two levels only
    assert errs[0] / errs[1] > 3.0


@pytest.mark.parametrize("eps", [1.0, 0.25, 0.1, 0.04])
def test_methods_agree(eps):
    """The two independent solvers differ by O(Δx²): small, and 4× smaller at Δx/2."""
    diffs = []
    for n in (40, 80):
        a, c = (solve(eps, 1 / n, m, max_gain=1e4) for m in METHODS)
        diffs.append(max(np.max(np.abs(a.p - c.p)) / np.max(np.abs(a.p)),
                         np.max(np.abs(a.py_x0 - c.py_x0)) / np.max(np.abs(a.py_x0))))
    assert diffs[1] < 5e-3
    assert diffs[0] / diffs[1] > 3.5


@pytest.mark.parametrize("eps", [1.0, 0.1])
def test_march_matches_numpy_reference(eps):
    b = 1 / math.sqrt(eps)
    p, py0 = march(b, 21)
    p_ref, py0_ref = march_reference(b, 21)
    scale = np.max(np.abs(p_ref))
    assert np.max(np.abs(p - p_ref)) <= 1e-12 * scale
    assert np.max(np.abs(py0 - py0_ref)) <= 1e-12 * np.max(np.abs(py0_ref))


@pytest.mark.parametrize("eps", [1.0, 0.1])
def test_characteristics_match_numpy_reference(eps):
    b = 1 / math.sqrt(eps)
    p, py0, sweeps = characteristics(b, 13)
    assert sweeps > 0
    p_ref, py0_ref = characteristics_reference(b, 13, sweeps)
    assert np.max(np.abs(p - p_ref)) <= 1e-12 * np.max(np.abs(p_ref))
    assert np.max(np.abs(py0 - py0_ref)) <= 1e-12 * np.max(np.abs(py0_ref))


@pytest.mark.parametrize("method", METHODS)
def test_gain_bound_refuses_with_numbers(method):
    with pytest.raises(NumericsError) as info:
        solve(0.04, 0.025, method, max_gain=100.0)
    text = str(info.value)
    # max |p| ≈ 520, max |p_y(x, 0)| ≈ 4400 at ε = 0.04
    assert "max_gain = 100" in text and "max |p| = 5" in text and "|p_y(x,0)| = 44" in text


def test_default_bound_refuses_small_eps_and_overflow():
    with pytest.raises(NumericsError, match="exceeds observer.max_gain = 1000"):
        solve(0.01, 0.025, "march")  # max |p| ≈ 8e6
    with pytest.raises(NumericsError, match="(inf|nan)"):
        solve(1e-7, 0.25, "march")  # sinh overflows: refused, not returned


@pytest.mark.parametrize("kwargs", [dict(eps=0.0, dx=0.025), dict(eps=1.0, dx=0.03),
                                    dict(eps=1.0, dx=0.5), dict(eps=float("nan"), dx=0.025)])
def test_bad_arguments_are_config_errors(kwargs):
    with pytest.raises(ConfigError):
        solve(method="march", **kwargs)
    with pytest.raises(ConfigError, match="kernel_method"):
        solve(1.0, 0.025, "shooting")


def test_kernel_arrays_are_read_only():
    k = solve(1.0, 0.025, "march")
    for array in (k.x, k.p, k.p_x0, k.py_x0):
        with pytest.raises(ValueError):
            array[0] = 1.0


def test_cache_round_trip_and_keys(cache_dir):
    first = solve_kernel(1.0, 0.025, "march", cache_dir=cache_dir)
    files = sorted(cache_dir.glob("*.npz"))
    assert len(files) == 1 and kernel_cache.code_version() in files[0].name
    assert not list(cache_dir.glob(".kernel-*"))  # no temporary left behind
    again = solve_kernel(1.0, 0.025, "march", cache_dir=cache_dir)
    assert np.array_equal(first.p, again.p) and np.array_equal(first.py_x0, again.py_x0)
    solve_kernel(1.0, 0.025, "characteristics", cache_dir=cache_dir)
    solve_kernel(1.0, 0.0125, "march", cache_dir=cache_dir)
    solve_kernel(np.nextafter(1.0, 2.0), 0.025, "march", cache_dir=cache_dir)
    assert len(list(cache_dir.glob("*.npz"))) == 4


def test_cache_is_used(cache_dir):
    solve_kernel(1.0, 0.025, "march", cache_dir=cache_dir)
    (path,) = cache_dir.glob("*.npz")
    arrays = kernel_cache.load(path)
    arrays["py_x0"] = arrays["py_x0"] + 1.0  # a marker only a cache hit can return
    kernel_cache.store(path, arrays)
    assert solve_kernel(1.0, 0.025, "march", cache_dir=cache_dir).py_x0[0] == pytest.approx(1.125)


def test_corrupt_cache_entry_is_a_miss(cache_dir):
    solve_kernel(1.0, 0.025, "march", cache_dir=cache_dir)
    (path,) = cache_dir.glob("*.npz")
    path.write_bytes(b"not a zip file")
    k = solve_kernel(1.0, 0.025, "march", cache_dir=cache_dir)
    assert k.p00 == -0.5 and kernel_cache.load(path) is not None


def test_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("BEAMRIG_CACHE_DIR", str(tmp_path / "env"))
    solve_kernel(1.0, 0.025, "march")
    assert len(list((tmp_path / "env").glob("*.npz"))) == 1


def test_gain_bound_applies_to_cached_kernels(cache_dir):
    solve_kernel(0.1, 0.025, "march", cache_dir=cache_dir)  # max |p| ≈ 17
    with pytest.raises(NumericsError, match="max_gain = 10"):
        solve_kernel(0.1, 0.025, "march", cache_dir=cache_dir, max_gain=10.0)
