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


# ---------------------------------------------------------------- hostile input (issue 10)

def assert_one_error_line(code, out, err, expected_code=2, *needles):
    assert code == expected_code, err
    assert out == "" and err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err


@pytest.fixture
def random_config(tmp_path):
    path = tmp_path / "random.yaml"
    path.write_bytes(bytes(range(128, 256)) * 8)
    return path


@pytest.mark.parametrize("argv, needle", [
    (["simulate", "embedded:paper", "--set", "time.duration=.inf"], "time.duration"),
    (["simulate", "embedded:paper", "--set", "observer.noise_seed=-1"], "observer.noise_seed"),
    (["simulate", "embedded:paper", "--set", "control.c0=.inf"], "control.c0"),
    (["simulate", "embedded:paper", "--set", "control.c1=.nan"], "control.c1"),
    (["simulate", "embedded:paper", "--set", "observer.c0_tilde=-.inf"], "observer.c0_tilde"),
    (["simulate", "embedded:paper", "--set", "grid.dx=1e-5"], "1281 nodes"),
    (["modes", "embedded:paper", "--set", "grid.dx=1e-4"], "grid.dx"),
    (["kernel", "embedded:paper", "--set", "grid.dx=1e-4"], "grid.dx"),
    (["simulate", "embedded:paper", "--set", "control.c0=[&a [1], *a]"], "anchors and aliases"),
    (["simulate", "embedded:paper", "--set", "control.c0=[1, 2"], "--set control.c0:1:"),
    (["control", "--bus", "virtual:cli-cpu", "--set", "rig.cpu=-1"], "rig.cpu"),
    (["plant", "--bus", "virtual:cli-seed", "--faults", "seed=-1"], "--faults seed"),
    (["plant", "--bus", "virtual:cli-noise", "--noise", "nan,0,0"], "--noise"),
    (["plant", "--bus", "virtual:cli-noise", "--noise", "0,inf,0"], "--noise"),
])
def test_bad_input_is_one_line(capsys, argv, needle):
    assert_one_error_line(*run_cli(capsys, *argv), 2, needle)


def test_random_bytes_config_is_one_line(capsys, random_config, tmp_path):
    assert_one_error_line(*run_cli(capsys, "simulate", str(random_config)), 2, "random.yaml",
                          "not a text (UTF-8) config")
    assert_one_error_line(*run_cli(capsys, "plant", "--bus", "virtual:cli-rand", "--config",
                                   str(random_config)), 2, "random.yaml")
    log = tmp_path / "run.mcap"
    assert run_cli(capsys, "simulate", "embedded:paper", "--set", "time.duration=0.5",
                   "--log", str(log))[0] == 0
    assert_one_error_line(*run_cli(capsys, "replay", str(log), "--config", str(random_config)), 2,
                          "random.yaml")


def test_yaml_error_is_one_line_with_position(capsys, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model:\n  eps: 1.0\n   base_mass: 2\n")
    assert_one_error_line(*run_cli(capsys, "simulate", str(bad)), 2,
                          f"{bad}:3:13: not valid YAML: mapping values are not allowed here")


@pytest.mark.parametrize("command", [["control", "--bus", "virtual:cli-rate"],
                                     ["plant", "--bus", "virtual:cli-rate"], ["demo"]])
@pytest.mark.parametrize("rate", ["0", "-5", "inf", "nan", "fast"])
def test_rate_must_be_finite_positive(capsys, command, rate):
    with pytest.raises(SystemExit) as info:
        main([*command, "--rate", rate])
    out, err = capsys.readouterr()
    assert_one_error_line(info.value.code, out, err, 2, "--rate", "finite number > 0")


@pytest.mark.parametrize("argv", [["simulate"], ["nope"], ["simulate", "x", "--bogus"],
                                  ["plant"], ["modes", "x", "--count", "many"]])
def test_argparse_errors_are_one_line(capsys, argv):
    with pytest.raises(SystemExit) as info:
        main(argv)
    out, err = capsys.readouterr()
    assert_one_error_line(info.value.code, out, err, 2)


@pytest.mark.parametrize("command", ["simulate", "modes", "kernel", "control", "plant", "demo",
                                     "replay"])
def test_set_has_help_everywhere(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert "override one config key" in capsys.readouterr().out


def test_unexpected_exception_is_one_line_exit_3(capsys, monkeypatch):
    import beamrig.cli.simulate as simulate

    def broken(args):
        raise RuntimeError("a bug\nover two lines")

    monkeypatch.setattr(simulate, "run", broken)
    code, out, err = run_cli(capsys, "simulate", "embedded:paper")
    assert code == 3 and out == ""
    assert err == ("error: internal error: RuntimeError: a bug over two lines "
                   "(run with --debug for the traceback)\n")
    with pytest.raises(RuntimeError):
        main(["--debug", "simulate", "embedded:paper"])


def test_diverging_simulation_is_exit_1_naming_step(capsys):
    code, out, err = run_cli(capsys, "simulate", "embedded:paper", "--set",
                             "initial.shape_amplitude=1e300", "--json")
    assert_one_error_line(code, out, err, 1, "simulation diverged at step", "displacement w")


def test_log_is_not_overwritten_without_force(capsys, tmp_path):
    log = tmp_path / "keep.mcap"
    log.write_bytes(b"precious")
    argv = ["simulate", "embedded:paper", "--set", "time.duration=0.5", "--log", str(log)]
    assert_one_error_line(*run_cli(capsys, *argv), 2, "exists already", "--force")
    assert log.read_bytes() == b"precious"
    assert_one_error_line(*run_cli(capsys, "control", "--bus", "virtual:cli-force", "--duration",
                                   "0.1", "--log", str(log)), 2, "exists already")
    assert log.read_bytes() == b"precious"
    assert run_cli(capsys, *argv, "--force")[0] == 0
    assert log.read_bytes()[:8] != b"precious"


def test_modes_with_overflowing_gain_is_one_line(capsys):
    assert_one_error_line(*run_cli(capsys, "modes", "embedded:paper", "--set", "control.c1=1e308"),
                          2, "modes:", "control.c1")


def test_diverging_observer_is_exit_1_not_instant_settling(capsys):
    """A blown-up estimate used to report observer_error_settling_time_s 0.0."""
    code, out, err = run_cli(capsys, "simulate", "embedded:paper-observer", "--set",
                             "observer.c0_tilde=1e300", "--json")
    assert_one_error_line(code, out, err, 1, "simulation diverged at step", "estimate")


@pytest.mark.parametrize("command", [["control", "--bus", "virtual:cli-dur"],
                                     ["plant", "--bus", "virtual:cli-dur"], ["demo"]])
@pytest.mark.parametrize("duration", ["0", "-1", "inf", "nan"])
def test_duration_must_be_finite_positive(capsys, command, duration):
    with pytest.raises(SystemExit) as info:
        main([*command, "--duration", duration])
    out, err = capsys.readouterr()
    assert_one_error_line(info.value.code, out, err, 2, "--duration", "finite number > 0")


def test_subcommand_that_does_not_import_is_exit_3(capsys, monkeypatch):
    import importlib

    real = importlib.import_module

    def broken(name, *args):
        if name.endswith(".cli.kernel"):
            raise ImportError("no module named numbr")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", broken)
    code, out, err = run_cli(capsys, "simulate", "embedded:paper")
    assert code == 3 and err.startswith("error: internal error: ImportError: no module named numbr")


@pytest.mark.parametrize("spec", ["seed=" + "9" * 5000, "drop=" + "1" * 500, "x" * 500,
                                  "delay_s=" + "x" * 500])
def test_long_faults_values_are_cut(capsys, spec):
    code, out, err = run_cli(capsys, "plant", "--bus", "virtual:cli-long", "--faults", spec)
    assert_one_error_line(code, out, err, 2, "--faults")
    assert len(err) < 300


def test_log_directory_names_never_collide(tmp_path):
    """Two runs logged into one directory within the same second get two files."""
    from beamrig.cli.live import log_path

    first = log_path(str(tmp_path))
    first.touch()
    second = log_path(str(tmp_path) + "/")
    assert second != first and second.parent == tmp_path and not second.exists()


# ---------------------------------------------------------------- issue 28, item 7

def test_a_web_address_as_scheduler_is_a_clean_argument_error():
    run = subprocess.run([sys.executable, "-m", "beamrig", "sweep", "embedded:paper", "--vary",
                          "control.c0=1:2:2", "--scheduler", "http://localhost:8787"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2  # was "internal error: ValueError", exit 3
    assert "not a dask scheduler address" in run.stderr and "tcp://" in run.stderr


def test_a_closed_output_pipe_is_a_quiet_exit(tmp_path):
    import os

    # a reader that is gone before the first write: every write fails with EPIPE
    read, write = os.pipe()
    os.close(read)
    run = subprocess.run([sys.executable, "-m", "beamrig", "modes", "embedded:paper"], stdout=write,
                         stderr=subprocess.PIPE, text=True, timeout=120)
    os.close(write)
    assert run.returncode == 141 and run.stderr == ""  # was "error: [Errno 32] Broken pipe", exit 2
