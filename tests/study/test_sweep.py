"""beamrig sweep: grid order, equality with single simulate runs, failing points, Dask."""

from __future__ import annotations

import json

import pytest

from beamrig import config
from beamrig.cli.main import main
from beamrig.study import grid_points, parse_vary, run_grid
from beamrig.study.points import SimulatePoint
from beamrig.study.table import best_point, flat_rows
from beamrig.errors import ConfigError

pytestmark = pytest.mark.long  # a study: out of the default run, in .ci/run's -m long

SHORT = ["time.duration=1.0"]  # 100 steps of the paper run: a second or so per point


def _cfg():
    return config.load("embedded:paper", SHORT)


def _grid():
    return grid_points([parse_vary("control.c0=0.5:1.0:2"), parse_vary("control.c1=1.0,1.75")])


def test_parse_vary_gives_linspace_values_integers_and_lists():
    assert parse_vary("control.c1=1:2:3").values == (1.0, 1.5, 2.0)
    assert parse_vary("grid.dx=0.05:0.05:1").values == (0.05,)
    assert parse_vary("rig.cpu=0:2:3").values == (0, 1, 2)
    assert parse_vary("sim.scheme=paper,energy").values == ("paper", "energy")
    # YAML 1.1 reads 1e-4 (no dot) as a string: as in a config, it is the number it means
    assert parse_vary("plant.actuator.delay_s=1e-4:3e-4:3").values == pytest.approx((1e-4, 2e-4, 3e-4))
    assert parse_vary("observer.process_noise=1e-6,1e-5").values == (1e-6, 1e-5)
    for bad in ("control.c1", "control.c1=1:2", "control.c1=a:2:3", "control.c1=1:2:0",
                "control.c1=1:.inf:2", "=1:2:3", "control.c1=&a 1,*a"):
        with pytest.raises(ConfigError, match="--vary"):
            parse_vary(bad)


def test_grid_order_is_the_last_key_fastest():
    assert [tuple(p.values()) for p in _grid()] == [(0.5, 1.0), (0.5, 1.75), (1.0, 1.0), (1.0, 1.75)]


def test_sweep_points_equal_individual_simulate_runs(capsys):
    points = _grid()
    rows = run_grid(SimulatePoint(_cfg()), points, workers=2)
    assert [r["values"] for r in rows] == points
    for row in rows:
        sets = [f"--set={k}={v}" for k, v in row["values"].items()]
        assert main(["simulate", "embedded:paper", "--set", SHORT[0], *sets, "--json"]) == 0
        single = json.loads(capsys.readouterr().out)
        verdict = ("result", "degraded_reasons")  # the simulate command's, not a sweep row's
        assert {k: v for k, v in row.items() if k != "values"} == {
            k: v for k, v in single.items() if k not in verdict}  # bit for bit


def test_a_failing_point_is_reported_with_its_values_and_the_rest_run():
    points = grid_points([parse_vary("control.c1=-1.0,1.75")])
    rows = run_grid(SimulatePoint(_cfg()), points, workers=1)
    assert rows[0]["values"] == {"control.c1": -1.0}
    assert "control.c1" in rows[0]["error"] and "settling_time_s" not in rows[0]
    assert "error" not in rows[1] and rows[1]["steps"] == 100
    assert best_point(rows, "max_abs_force") is rows[1]
    flat = flat_rows(["control.c1"], rows)
    assert flat[0]["control.c1"] == -1.0 and flat[0]["error"] and flat[1]["error"] is None


def test_the_cli_writes_tables_and_reports_the_failing_point(tmp_path, capsys):
    status = main(["sweep", "embedded:paper", "--set", SHORT[0], "--vary", "control.c1=-1.0,1.75",
                   "--vary", "control.c0=0.5,1.0", "--workers", "2", "--metric", "max_abs_force:max",
                   "--out", str(tmp_path), "--plot", str(tmp_path / "fig"), "--json"])
    assert status == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["keys"] == ["control.c1", "control.c0"] and doc["failed"] == 2
    assert [p["values"] for p in doc["points"]] == [
        {"control.c1": -1.0, "control.c0": 0.5}, {"control.c1": -1.0, "control.c0": 1.0},
        {"control.c1": 1.75, "control.c0": 0.5}, {"control.c1": 1.75, "control.c0": 1.0}]
    assert doc["best"]["values"] == {"control.c1": 1.75, "control.c0": 1.0}
    csv = (tmp_path / "sweep.csv").read_text().splitlines()
    assert csv[0].startswith("control.c1,control.c0,scheme") and csv[0].endswith(",error")
    assert len(csv) == 5 and "must be > 0" in csv[1]
    assert doc["figures"] == [str(tmp_path / "fig" / "sweep-max_abs_force.png")]
    assert (tmp_path / "fig" / "sweep-max_abs_force.png").stat().st_size > 1000


def test_an_unknown_key_or_metric_is_a_bad_input(capsys):
    assert main(["sweep", "embedded:paper", "--vary", "control.c9=1:2:2"]) == 2
    assert "control.c9" in capsys.readouterr().err
    assert main(["sweep", "embedded:paper", "--set", SHORT[0], "--vary", "control.c1=1.0,2.0",
                 "--workers", "1", "--metric", "no_such_metric"]) == 2
    assert "no_such_metric" in capsys.readouterr().err


def test_the_dask_path_equals_the_process_pool():
    distributed = pytest.importorskip("dask.distributed")
    points = _grid()
    pool = run_grid(SimulatePoint(_cfg()), points, workers=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        on_dask = run_grid(SimulatePoint(_cfg()), points, scheduler=cluster.scheduler_address)
    assert on_dask == pool


def test_replay_points_are_what_if_replays_of_the_log(tmp_path, capsys):
    from beamrig.replay import replay
    from beamrig.study.points import ReplayPoint

    log = tmp_path / "run.mcap"
    assert main(["simulate", "embedded:paper-observer", "--set", SHORT[0], "--log", str(log), "--json"]) == 0
    capsys.readouterr()
    rows = run_grid(ReplayPoint(log), grid_points([parse_vary("control.c1=1.0,1.75")]), workers=1)
    assert rows[1]["max_abs_command_diff"] == 0.0 and rows[1]["what_if"] is False  # the logged gains
    alone = replay(log, override={"control": {"c1": 1.0}}).summary()
    assert rows[0]["max_abs_command_diff"] == alone["max_abs_command_diff"] > 0
    # a key a replay cannot change fails its point, with the reason
    fixed = run_grid(ReplayPoint(log), [{"rig.rate_hz": 50.0}], workers=1)
    assert fixed[0]["values"] == {"rig.rate_hz": 50.0} and "rig.rate_hz" in fixed[0]["error"]


def test_the_sweep_parquet_table_reads_back_with_pyarrow_value_for_value(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    from beamrig.study.table import write_tables

    keys = ["control.c1"]
    rows = run_grid(SimulatePoint(_cfg()), grid_points([parse_vary("control.c1=-1.0,1.75")]), workers=1)
    written = write_tables(tmp_path, keys, rows, {"keys": keys, "points": rows})
    assert tmp_path / "sweep.parquet" in written
    table = pq.read_table(tmp_path / "sweep.parquet")
    flat = flat_rows(keys, rows)
    assert table.column_names == list(flat[0])
    assert table.to_pylist() == flat  # every value, the failed point's None and error text too
    assert table.column("control.c1").to_pylist() == [-1.0, 1.75]
