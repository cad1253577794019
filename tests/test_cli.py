"""The CLI surface: JSON contracts, error lines and exit codes."""

import json
import subprocess
import sys

import pytest

from beamrig.cli.main import main


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_json_contract(capsys, paper_config_path):
    code, out, _ = run_cli(capsys, "simulate", str(paper_config_path), "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("settling_time_s", "final_l2_norm", "max_abs_force", "energy_initial",
                "energy_final", "scheme", "steps"):
        assert key in data
    assert data["scheme"] == "paper" and data["steps"] == 1000
    assert data["settling_time_s"] == pytest.approx(6.42, abs=0.02)


def test_simulate_plot_writes_pngs(capsys, paper_config_path, tmp_path):
    code, out, _ = run_cli(capsys, "simulate", str(paper_config_path), "--json",
                           "--set", "time.duration=1", "--plot", str(tmp_path))
    assert code == 0
    figures = json.loads(out)["figures"]
    assert len(figures) >= 5
    for path in figures:
        with open(path, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_modes_json_contract(capsys, paper_config_path):
    code, out, _ = run_cli(capsys, "modes", str(paper_config_path), "--json")
    data = json.loads(out)
    assert code == 0
    assert len(data["clamped"]) == 40 and len(data["closed_loop"]) == 82
    assert data["clamped"][0] == pytest.approx(1.442, abs=1e-3)
    assert all(len(pair) == 2 for pair in data["closed_loop"])


def test_bad_config_is_one_error_line(capsys, paper_config_path):
    code, out, err = run_cli(capsys, "simulate", str(paper_config_path), "--set", "grid.dx=0")
    assert code == 2 and out == ""
    assert err.startswith("error: ") and "grid.dx" in err and err.count("\n") == 1


def test_console_script_exit_code(paper_config_path):
    proc = subprocess.run([sys.executable, "-m", "beamrig", "simulate", str(paper_config_path),
                           "--set", "sim.base=wobbly"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.startswith("error:") and "sim.base" in proc.stderr
    assert "Traceback" not in proc.stderr
