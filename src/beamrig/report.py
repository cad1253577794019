"""A run's report: one self-contained HTML page from its MCAP log.

Everything the page shows comes from the log (:func:`beamrig.log.reader.read_log`):
the run summary (config, git describe, versions, rates, faults and events, settling
time, energy), the figures :func:`beamrig.plots.plot_run` draws for ``beamrig demo``,
a frame-counter figure, timing percentiles and the frame counters.  Figures are
embedded as base64 PNG (``data:`` URIs) and the style sheet is inline, so the page
needs no network and no other file to be viewed, mailed or archived.
"""

from __future__ import annotations

import base64
import html
import math
import struct
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .errors import LogFormatError
from .log.info import FAULT_LEVELS, summarize
from .log.reader import LogContents
from .model.beam import SETTLING_DEFINITION, grid_norm, settling_time

#: Timing quantities of ``/step`` and the percentiles the page tabulates.
TIMING_FIELDS = (("lateness_us", "wake-up lateness"), ("latency_us", "sensor → command"),
                 ("compute_us", "compute"))
PERCENTILES = (50.0, 99.0, 99.9)

_STYLE = """
body{font:14px/1.45 system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222;padding:0 1em}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ddd;padding:2px 8px;text-align:left}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
.fault{color:#b00;font-weight:bold}.ok{color:#070;font-weight:bold}.warn{color:#a60}
.figures{display:grid;grid-template-columns:repeat(auto-fit,minmax(460px,1fr));gap:1em}
figure{margin:0}figure.wide{grid-column:1/-1}figure img{max-width:100%;border:1px solid #eee}
figcaption{color:#555;font-size:.9em}details{margin:.5em 0}
.level-error,.level-fatal{color:#b00}.level-warning{color:#a60}
"""


def run_metrics(contents: LogContents) -> dict[str, Any]:
    """The numbers of the summary: rates, settling time, energy, counters, timing.

    Settling time is the paper's: the last time the grid norm ‖ŵ‖ = √(Σᵢ ŵᵢ²) of the
    logged observer estimate is above 2 % of its maximum (None if it never settled
    or the log has no shapes).  Energy is the estimate's storage function V̂.
    """
    steps = contents.steps.data
    if steps.size == 0:
        raise LogFormatError(f"{contents.path}: no /step records: nothing to report")
    names = steps.dtype.names
    t = steps["t"]
    cycles = steps["cycle"].astype(np.int64) if "cycle" in names else np.arange(steps.size)
    out: dict[str, Any] = {
        "steps": int(steps.size),
        "missing_cycles": int(cycles[-1] - cycles[0] + 1 - steps.size),
        "duration_s": float(t[-1] - t[0]) if steps.size > 1 else 0.0,
        "rate_hz": _config_value(contents, ("rig", "rate_hz")),
        "measured_rate_hz": float(1.0 / np.median(np.diff(t))) if steps.size > 1 else None,
    }
    if "v_hat" in names:
        v = steps["v_hat"][np.isfinite(steps["v_hat"])]
        out.update(v_hat_initial=_num(v[0]) if v.size else None,
                   v_hat_max=_num(v.max()) if v.size else None,
                   v_hat_final=_num(v[-1]) if v.size else None)
    if "u_n" in names:
        out["max_abs_u_n"] = _num(np.max(np.abs(steps["u_n"])))
    out["settling_time_s"] = _settling(contents)
    last = steps[-1]
    for name in ("frames_ok", "frames_lost", "frames_bad"):
        if name in names:
            out[name] = int(last[name])
    for name in ("overrun", "saturated", "slew_limited"):
        if name in names:
            out[f"{name}_cycles"] = int(np.count_nonzero(steps[name]))
    for name in ("tip_status", "encoder_status"):
        if name in names:
            out[f"{name}_missing_cycles"] = int(np.count_nonzero(steps[name]))
    for name, _ in TIMING_FIELDS:
        if name in names:
            data = steps[name][np.isfinite(steps[name])].astype(float)
            out[name] = ({f"p{p:g}": float(np.percentile(data, p)) for p in PERCENTILES}
                         | {"max": float(data.max())}) if data.size else None
    return out


def _settling(contents: LogContents) -> float | None:
    shapes = contents.shapes
    if len(shapes) < 2:
        return None
    t0_ns = contents.steps.log_time_ns[0]
    t = (shapes.log_time_ns - t0_ns) / 1e9 + float(contents.steps.data["t"][0])
    value = settling_time(t, grid_norm(shapes.data))
    return value if math.isfinite(value) else None


def _config_value(contents: LogContents, keys: tuple[str, ...]) -> Any:
    node: Any = contents.config or {}
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _num(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def render(contents: LogContents) -> str:
    """The report page of ``contents`` as one HTML string (figures embedded)."""
    metrics = run_metrics(contents)
    info = summarize(contents)
    with tempfile.TemporaryDirectory(prefix="beamrig-report-") as tmp:
        figures = [(path.stem, _data_uri(path), _wide(path)) for path in _figures(contents, Path(tmp))]
    faults = info["faults"]
    title = f"beamrig run {html.escape(contents.path.name)}"
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{title}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{title}</h1>",
        f'<p>Result: <span class="{"fault" if faults else "ok"}">'
        f'{f"{faults} fault(s)" if faults else "no faults"}</span>; '
        + ("log closed cleanly" if contents.clean else
           '<span class="warn">log not closed cleanly: '
           f'{html.escape(str(contents.stopped_because or contents.close_reason))}</span>')
        + ".</p>",
        "<h2>Run</h2>", _table(_run_rows(contents, info, metrics)),
        "<h2>Figures</h2>", '<div class="figures">',
        *(f'<figure{" class=wide" if wide else ""}><img alt="{html.escape(name)}" src="{uri}">'
          f"<figcaption>{html.escape(name)}</figcaption></figure>" for name, uri, wide in figures),
        "</div>",
        "<h2>Events</h2>", _events(info["events"]),
        "<h2>Timing</h2>", _timing_table(metrics),
        "<h2>Frame counters</h2>", _table(_counter_rows(metrics)),
        "<h2>Channels</h2>", _channels(info["channels"]),
        "<h2>Config</h2>", _config(contents),
        "</body></html>",
    ]
    return "\n".join(parts)


def _figures(contents: LogContents, outdir: Path) -> list[Path]:
    """``plot_run``'s figures of the run, then the frame counters over time."""
    from .plots import plot_run, pyplot, save

    written = plot_run(contents, outdir)
    steps = contents.steps.data
    counters = [n for n in ("frames_lost", "frames_bad") if n in steps.dtype.names]
    if counters:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(7, 3))
        for name in counters:
            ax.step(steps["t"], steps[name], where="post", label=name)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("frames since start")
        ax.set_title("Frame counters")
        ax.legend(fontsize=8)
        save(fig, outdir, "run_frame_counters.png", written)
        plt.close("all")
    return written


def _wide(path: Path) -> bool:
    """A PNG more than twice as wide as high (a row of histograms) spans the page."""
    width, height = struct.unpack(">II", path.read_bytes()[16:24])  # the IHDR chunk
    return width > 2 * height


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def _fmt(value: Any) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _table(rows: list[tuple[str, Any]]) -> str:
    cells = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(_fmt(v))}</td></tr>"
                    for k, v in rows)
    return f"<table>{cells}</table>"


def _run_rows(contents: LogContents, info: dict, m: dict) -> list[tuple[str, Any]]:
    meta = contents.metadata.get("beamrig", {})
    return [
        ("file", str(contents.path)), ("start time (UTC)", info["start_time"]),
        ("git describe", meta.get("git_revision") or "(not a checkout)"),
        ("beamrig", info["versions"].get("beamrig")), ("host", info["host"]),
        ("bus", meta.get("bus")), ("observer", meta.get("observer_kind")),
        ("law", meta.get("law", "passivity")),
        ("loop rate [Hz] (config / measured)", f"{_fmt(m['rate_hz'])} / {_fmt(m['measured_rate_hz'])}"),
        ("steps", m["steps"]), ("missing cycles (gaps in /step)", m["missing_cycles"]),
        ("duration [s]", m["duration_s"]),
        ("settling time of the estimate ‖ŵ‖ (the observer's shape; "
         f"{SETTLING_DEFINITION}) [s]",
         f"not settled within {_fmt(m['duration_s'])} s (or no shapes)"
         if m["settling_time_s"] is None else m["settling_time_s"]),
        ("V̂ initial / max / final", f"{_fmt(m.get('v_hat_initial'))} / {_fmt(m.get('v_hat_max'))}"
                                    f" / {_fmt(m.get('v_hat_final'))}"),
        ("max |U| [N]", m.get("max_abs_u_n")),
        ("faults (error/fatal events)", info["faults"]),
        ("messages dropped by the hand-off", info["dropped_messages"]),
        ("close reason", info["close_reason"] or "(none: writer did not finish the file)"),
    ]


def _counter_rows(m: dict) -> list[tuple[str, Any]]:
    names = ("frames_ok", "frames_lost", "frames_bad", "overrun_cycles", "saturated_cycles",
             "slew_limited_cycles", "tip_status_missing_cycles", "encoder_status_missing_cycles")
    return [(name, m[name]) for name in names if name in m]


def _timing_table(m: dict) -> str:
    head = "".join(f"<th>p{p:g}</th>" for p in PERCENTILES) + "<th>max</th>"
    rows = []
    for name, label in TIMING_FIELDS:
        values = m.get(name)
        if values:
            cells = "".join(f'<td class="num">{v:.1f}</td>' for v in values.values())
            rows.append(f"<tr><th>{html.escape(label)} [µs]</th>{cells}</tr>")
    return f"<table><tr><th></th>{head}</tr>{''.join(rows)}</table>"


def _events(events: list[dict]) -> str:
    if not events:
        return "<p>No events.</p>"
    rows = "".join(
        f'<tr class="level-{html.escape(e["level"])}"><td class="num">{e["t_s"]:.3f}</td>'
        f'<td>{html.escape(e["level"])}</td><td>{html.escape(e["name"])}</td>'
        f'<td>{html.escape(e["message"])}</td></tr>' for e in events)
    faults = sum(e["level"] in FAULT_LEVELS for e in events)
    return (f"<p>{len(events)} event(s), {faults} fault(s).</p><table><tr><th>t [s]</th>"
            f"<th>level</th><th>name</th><th>message</th></tr>{rows}</table>")


def _channels(channels: list[dict]) -> str:
    rows = "".join(f"<tr><td>{html.escape(c['topic'])}</td><td>{html.escape(c['schema'])}</td>"
                   f"<td>{html.escape(c['encoding'])}</td><td class=\"num\">{c['messages']}</td></tr>"
                   for c in channels)
    return f"<table><tr><th>topic</th><th>schema</th><th>encoding</th><th>messages</th></tr>{rows}</table>"


def _config(contents: LogContents) -> str:
    flat = contents.metadata.get("config", {})
    if not flat:
        return "<p>No config in the log.</p>"
    return "<details open><summary>config as logged (model units)</summary>" + \
        _table(sorted(flat.items())) + "</details>"


def write_report(contents: LogContents, path: str | Path, *, overwrite: bool = False) -> Path:
    """Render the report of ``contents`` into ``path`` (never the log itself, never partial)."""
    from .log.output import atomic_output

    page = render(contents)
    path = Path(path)
    with atomic_output(path, inputs=[contents.path], overwrite=overwrite) as tmp:
        tmp.write_text(page, encoding="utf-8")
    return path
