"""``log export --format mat|parquet``, read back with scipy.io.loadmat and pyarrow and
compared value by value with the log."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.io import loadmat

from beamrig.cli.main import main
from beamrig.log.export_arrays import channel_columns, unit_name
from beamrig.log.reader import read_log
from beamrig.log.schema import STEP_FIELDS


def test_every_step_column_name_carries_its_unit():
    names = {f.name: unit_name(f.name, f.unit) for f in STEP_FIELDS}
    assert names["t"] == "t_s" and names["w0_m"] == "w0_m" and names["u"] == "u_model"
    assert names["u_n"] == "u_n" and names["lateness_us"] == "lateness_us" and names["cycle"] == "cycle"
    assert names["wt0_mps"] == "wt0_mps" and names["w_hat_1"] == "w_hat_1_model"
    assert len(set(names.values())) == len(names)


def _text(value) -> str:
    """A MAT char array as loadmat gives it back ('' comes back as an empty array)."""
    return value if isinstance(value, str) else "" if np.asarray(value).size == 0 else str(value)


def test_export_mat_reads_back_with_loadmat_value_for_value(written_log, tmp_path, capsys):
    out = tmp_path / "run.mat"
    assert main(["log", "export", str(written_log.path), "--format", "mat", "-o", str(out)]) == 0
    assert "records" in capsys.readouterr().out
    contents = read_log(written_log.path)
    mat = loadmat(out, squeeze_me=False, simplify_cells=True)
    expected = channel_columns(contents)
    assert set(expected) | {"run"} <= set(mat)
    for channel, columns in expected.items():
        got = mat[channel]
        assert set(got) == {c.name for c in columns} | {"units", "descriptions"}, channel
        for c in columns:
            assert _text(got["units"][c.name]) == c.unit
            if c.values.dtype == object:
                values = got[c.name]
                values = [values] if isinstance(values, str) else list(np.ravel(values))
                assert [_text(v) for v in values] == list(c.values), (channel, c.name)
                continue
            values = np.asarray(got[c.name])
            want = c.values
            assert values.size == want.size, (channel, c.name)
            np.testing.assert_array_equal(values.reshape(want.shape), want.astype(values.dtype),
                                          err_msg=f"{channel}.{c.name}")
    assert len(mat["step"]["cycle"]) == len(contents.steps) == len(written_log.steps)
    np.testing.assert_array_equal(np.ravel(mat["step"]["t_s"]), [s["t"] for s in written_log.steps])
    np.testing.assert_array_equal(np.asarray(mat["shape"]["w_hat_model"]), np.asarray(written_log.shapes))
    assert json.loads(mat["run"]["config_json"]) == contents.config
    assert mat["run"]["source"] == str(written_log.path)


def test_export_parquet_reads_back_with_pyarrow_value_for_value(written_log, tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "run.parquet"
    assert main(["log", "export", str(written_log.path), "--format", "parquet", "-o", str(out)]) == 0
    contents = read_log(written_log.path)
    table = pq.read_table(out)
    step = channel_columns(contents)["step"]
    assert table.column_names == [c.name for c in step]
    for c in step:
        field = table.schema.field(c.name)
        assert field.metadata[b"unit"].decode() == c.unit
        values = table.column(c.name).to_numpy()
        assert values.dtype == c.values.dtype, c.name
        np.testing.assert_array_equal(values, c.values, err_msg=c.name)
    np.testing.assert_array_equal(table.column("u_n").to_numpy(), [s["u_n"] for s in written_log.steps])
    meta = table.schema.metadata
    assert json.loads(meta[b"beamrig.config"]) == contents.config
    assert json.loads(meta[b"beamrig.metadata"]) == contents.metadata["beamrig"]


def test_export_mat_and_parquet_refuse_an_existing_output(written_log, tmp_path, capsys):
    for fmt in ("mat", "parquet"):
        out = tmp_path / f"x.{fmt}"
        out.write_text("keep me")
        assert main(["log", "export", str(written_log.path), "--format", fmt, "-o", str(out)]) == 2
        assert "exists" in capsys.readouterr().err and out.read_text() == "keep me"
