"""Headless Chromium driven over the DevTools protocol (with ``websockets``): open a
page offline, collect console errors and exceptions, count loaded images, screenshot.

Chromium missing: the tests skip with the reason, except in CI (``CI=true``), where
``tools/ensure-chromium`` has installed it and its absence is a failure.
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

import pytest

_NAMES = ("chromium", "chromium-browser", "google-chrome")


def chromium_or_skip() -> str:
    """The Chromium executable; skip (or fail under ``CI=true``) when there is none."""
    for name in _NAMES:
        path = shutil.which(name)
        if path:
            return path
    reason = "headless Chromium not installed (apt-get install chromium, or tools/ensure-chromium)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(reason + " — required in CI")
    pytest.skip(reason)


@dataclass
class PageView:
    """What the browser saw."""

    console_errors: list[str] = field(default_factory=list)
    images: int = 0  #: <img> elements
    images_loaded: int = 0  #: of those, decoded with a nonzero size
    screenshot_png: bytes = b""


def view_page(path: Path, *, width: int = 1200, height: int = 1600, timeout_s: float = 60.0) -> PageView:
    """Load ``path`` in headless Chromium with the network switched off."""
    from websockets.sync.client import connect

    exe = chromium_or_skip()
    with tempfile.TemporaryDirectory(prefix="beamrig-chromium-", ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen(
            [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             "--hide-scrollbars", f"--user-data-dir={profile}", f"--window-size={width},{height}",
             "--remote-debugging-port=0", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            port = _devtools_port(proc, timeout_s)
            page_ws = _page_target(port, timeout_s)
            with connect(page_ws, max_size=None, open_timeout=timeout_s) as ws:
                return _drive(ws, path, timeout_s)
        finally:
            proc.kill()
            proc.wait(10)


def _devtools_port(proc: subprocess.Popen, timeout_s: float) -> int:
    deadline = time.monotonic() + timeout_s
    for line in proc.stderr:
        m = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", line)
        if m:
            return int(m.group(1))
        if time.monotonic() > deadline:
            break
    raise RuntimeError("chromium did not report its DevTools port")


def _page_target(port: int, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while True:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=timeout_s) as r:
            pages = [t for t in json.load(r) if t.get("type") == "page"]
        if pages:
            return pages[0]["webSocketDebuggerUrl"]
        if time.monotonic() > deadline:
            raise RuntimeError("chromium has no page target")
        time.sleep(0.1)


def _drive(ws, path: Path, timeout_s: float) -> PageView:
    view = PageView()
    ids = iter(range(1, 1 << 30))
    events: list[dict] = []

    def call(method: str, **params):
        msg_id = next(ids)
        ws.send(json.dumps({"id": msg_id, "method": method, "params": params}))
        deadline = time.monotonic() + timeout_s
        while True:
            msg = json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic())))
            if msg.get("id") == msg_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            events.append(msg)

    for domain in ("Runtime", "Log", "Page", "Network"):
        call(f"{domain}.enable")
    call("Network.emulateNetworkConditions", offline=True, latency=0,
         downloadThroughput=-1, uploadThroughput=-1)
    call("Page.navigate", url=path.resolve().as_uri())
    deadline = time.monotonic() + timeout_s
    while not any(e.get("method") == "Page.loadEventFired" for e in events):
        events.append(json.loads(ws.recv(timeout=max(0.1, deadline - time.monotonic()))))
    counts = call("Runtime.evaluate", returnByValue=True, expression=(
        "[document.images.length,"
        " Array.from(document.images).filter(i => i.complete && i.naturalWidth > 0).length]"))
    view.images, view.images_loaded = counts["result"]["value"]
    shot = call("Page.captureScreenshot", format="png")
    view.screenshot_png = base64.b64decode(shot["data"])
    for e in events:
        method, params = e.get("method"), e.get("params", {})
        if method == "Runtime.exceptionThrown":
            view.console_errors.append(str(params.get("exceptionDetails", {}).get("text")))
        elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
            view.console_errors.append(str(params.get("args")))
        elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
            view.console_errors.append(params["entry"].get("text", ""))
        elif method == "Network.loadingFailed":
            view.console_errors.append(f"load failed: {params.get('errorText')}")
    return view
