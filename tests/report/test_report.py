"""``beamrig report``: one self-contained page with the run's numbers and figures."""

from __future__ import annotations

import base64
import io
import re
from pathlib import Path

import numpy as np
import pytest

from beamrig.cli.main import main
from beamrig.log.reader import read_log
from beamrig.plots import plot_run
from beamrig.report import PERCENTILES, render, run_metrics

from .chromium import view_page


def _images(page: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'<img [^>]*src="data:image/png;base64,([^"]+)"', page)]


def test_demo_writes_the_report_next_to_its_log(demo_run):
    log, summary = demo_run
    assert summary["report"] == str(log.with_suffix(".html"))
    page = Path(summary["report"]).read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_the_page_is_self_contained_and_embeds_every_figure(demo_run, tmp_path):
    log, _ = demo_run
    contents = read_log(log)
    page = render(contents)
    # no reference to anything outside the page: no URL, no src/href but data: URIs
    text = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", page)
    assert not re.search(r"https?://|url\(|<script|<link", text), "page refers to the network"
    assert all(v.startswith("data:") for v in re.findall(r'(?:src|href)="([^"]*)"', page))
    images = _images(page)
    expected = len(plot_run(contents, tmp_path)) + 1  # plot_run's figures + frame counters
    assert len(images) == expected >= 5
    assert all(png.startswith(b"\x89PNG\r\n\x1a\n") for png in images)


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_the_numbers_are_the_logs(demo_run):
    log, summary = demo_run
    contents = read_log(log)
    steps = contents.steps.data
    m = run_metrics(contents)
    assert m["steps"] == steps.size == summary["cycles"]  # cycles run; skipped ones are gaps
    assert m["missing_cycles"] <= summary["missed_cycles"]
    assert m["frames_ok"] == int(steps["frames_ok"][-1]) == summary["frames_ok"]
    assert m["rate_hz"] == 50
    assert m["v_hat_initial"] == pytest.approx(float(steps["v_hat"][0]))
    lateness = steps["lateness_us"].astype(float)
    for p in PERCENTILES:
        assert m["lateness_us"][f"p{p:g}"] == pytest.approx(np.percentile(lateness, p))
    page = render(contents)
    meta = contents.metadata["beamrig"]
    for text in (meta["git_revision"] or "(not a checkout)", meta["bus"], "ENABLED", "DONE",
                 f"{m['lateness_us']['p99']:.1f}", "control.c1"):
        assert text in page, text


def _cli(*args: str) -> tuple[int, str, str]:
    import contextlib
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["report", *args])
    return code, out.getvalue(), err.getvalue()


@pytest.mark.long  # 15-55 s each on the loaded host (durations, issue 24): in .ci/run's -m long
def test_cli_writes_where_asked_and_never_overwrites_silently(demo_run, tmp_path):
    log, _ = demo_run
    out = tmp_path / "page.html"
    code, stdout, _ = _cli(str(log), "-o", str(out))
    assert code == 0 and stdout.strip() == str(out) and out.stat().st_size > 10_000
    before = out.read_bytes()
    code, _, err = _cli(str(log), "-o", str(out))
    assert code == 2 and err.count("\n") == 1 and "exists already" in err
    assert out.read_bytes() == before
    code, _, err = _cli(str(log), "-o", str(log), "--force")  # never the log itself
    assert code == 2 and "is the input" in err and read_log(log).clean


@pytest.mark.parametrize("damage", ["foreign", "empty", "head_only", "missing"])
def test_a_bad_log_is_one_error_line_and_no_output(demo_run, tmp_path, damage):
    log, _ = demo_run
    bad = tmp_path / "bad.mcap"
    if damage == "foreign":
        bad.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(100))
    elif damage == "empty":
        bad.write_bytes(b"")
    elif damage == "head_only":  # truncated before the first /step
        bad.write_bytes(log.read_bytes()[:1000])
    code, stdout, err = _cli(str(bad))
    assert code == 2 and stdout == ""
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert not bad.with_suffix(".html").exists()


def test_a_truncated_log_is_reported_up_to_its_last_complete_step(demo_run, tmp_path):
    log, _ = demo_run
    data = log.read_bytes()
    cut, full = tmp_path / "cut.mcap", len(read_log(log).steps)
    for fraction in (2 / 3, 1 / 2, 1 / 3):  # where the /step chunks end depends on the run's
        cut.write_bytes(data[: int(len(data) * fraction)])  # length (a loaded host's, too)
        steps = len(read_log(cut).steps)
        if 0 < steps < full:
            break
    assert 0 < steps < full
    code, stdout, err = _cli(str(cut))
    assert code == 0 and err.startswith("warning: ") and f"{steps} complete steps" in err
    page = cut.with_suffix(".html").read_text(encoding="utf-8")
    assert "not closed cleanly" in page


def test_the_page_renders_offline_in_chromium_with_its_figures(demo_run, tmp_path):
    log, summary = demo_run
    page = Path(summary["report"])
    view = view_page(page)
    assert view.console_errors == []
    assert view.images == len(_images(page.read_text(encoding="utf-8"))) and view.images_loaded == view.images
    from PIL import Image
    pixels = np.asarray(Image.open(io.BytesIO(view.screenshot_png)).convert("L"), dtype=float)
    assert pixels.shape[0] >= 1000
    assert pixels.std() > 10.0, "the screenshot is blank"
    # the figures are drawn: the page below the summary table has many non-white pixels
    assert np.mean(pixels < 200) > 0.02
