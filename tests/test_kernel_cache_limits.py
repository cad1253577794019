"""The kernel cache never reads or writes an entry beyond the largest grid's size."""

from __future__ import annotations

import numpy as np
import pytest

from beamrig import config
from beamrig.observer import kernel_cache


def test_bound_is_the_largest_grid():
    n = config.MAX_NODES
    assert n * n * 8 < kernel_cache.MAX_ENTRY_BYTES < (n + 1) * (n + 1) * 8


def test_ordinary_entry_round_trips(tmp_path):
    arrays = {"p": np.arange(41.0 * 41).reshape(41, 41), "py_x0": np.arange(41.0)}
    kernel_cache.store(tmp_path / "k.npz", arrays)
    loaded = kernel_cache.load(tmp_path / "k.npz")
    assert all(np.array_equal(loaded[k], arrays[k]) for k in arrays)


def test_compressed_bomb_is_a_miss(tmp_path):
    """A small file that unpacks beyond the bound is refused before anything is read."""
    path = tmp_path / "bomb.npz"
    np.savez_compressed(path, p=np.zeros((2000, 2000)))
    assert path.stat().st_size < 1_000_000
    with pytest.warns(RuntimeWarning, match="kernel cache entry ignored"):
        assert kernel_cache.load(path) is None


def test_oversized_arrays_are_not_written(tmp_path):
    n = config.MAX_NODES + 10
    with pytest.warns(RuntimeWarning, match="kernel cache not written"):
        kernel_cache.store(tmp_path / "big.npz", {"p": np.zeros((n, n))})
    assert not (tmp_path / "big.npz").exists()


@pytest.mark.parametrize("content", [b"", b"not a zip", b"PK\x03\x04garbage"])
def test_damaged_entry_is_a_miss(tmp_path, content):
    path = tmp_path / "bad.npz"
    path.write_bytes(content)
    assert kernel_cache.load(path) is None
