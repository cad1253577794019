"""``beamrig kernel``: JSON contract, overrides, figures, the refusal message."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from beamrig.cli.main import main

CONFIG = str(Path(__file__).resolve().parents[2] / "configs" / "paper.yaml")


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("BEAMRIG_CACHE_DIR", str(tmp_path / "cache"))


def run_json(capsys, *extra):
    assert main(["kernel", CONFIG, "--json", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_has_the_gains(capsys):
    out = run_json(capsys)
    assert len(out["x"]) == len(out["p_x0"]) == len(out["py_x0"]) == 41
    assert out["p00"] == pytest.approx(-0.5)
    # docs/model-and-observer.md §4, x = 0.5
    assert out["p_x0"][20] == pytest.approx(-0.3084726, abs=1e-3)
    assert out["method"] == "march" and out["max_gain"] == 1000.0


def test_set_overrides_method_eps_and_grid(capsys):
    out = run_json(capsys, "--set", "observer.kernel_method=characteristics",
                   "--set", "model.eps=0.25", "--set", "grid.dx=0.0125", "--set", "time.dt=0.005")
    assert out["method"] == "characteristics" and len(out["x"]) == 81
    assert out["p00"] == pytest.approx(-2.0)


def test_plot_writes_figures(tmp_path, capsys):
    out = run_json(capsys, "--plot", str(tmp_path / "figs"))
    names = sorted(Path(p).name for p in out["figures"])
    assert names == ["fig3_kernel_p_x0.png", "fig4_kernel_py_x0.png", "kernel_surface.png"]
    for path in out["figures"]:
        assert Path(path).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_excessive_gain_is_one_line_error(capsys):
    code = main(["kernel", CONFIG, "--set", "model.eps=0.01", "--set", "time.dt=0.002"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("error: observer kernel gain") and "max_gain = 1000" in err
    assert err.count("\n") == 1


def test_table_output(capsys):
    assert main(["kernel", CONFIG]) == 0
    out = capsys.readouterr().out
    assert "p(0,0)" in out and "-0.5" in out
