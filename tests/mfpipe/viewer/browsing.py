"""What the viewer's browser tests share: `mfpipe view` in its own process, the system
Chromium, and waiting for a page state.

Waits poll page.evaluate from here: Playwright's wait_for_function compiles its predicate in
the page, which the page's Content-Security-Policy (no eval) forbids, as it should.
"""

from __future__ import annotations

import base64
import io
import re
import shutil
import signal
import subprocess
import sys
import time
from typing import Any

import numpy as np
import pytest
from PIL import Image
from playwright import sync_api as playwright

from tests.helpers import unavailable

WAIT_MS = 60_000
"""Longest wait for a page state (generous: two cores shared with other work)."""
POLL_S = 0.05
"""How often a wait looks at the page."""
URL = re.compile(r"(http://127\.0\.0\.1:\d+/\?token=\S+)")


def chromium() -> str:
    """The system Chromium's executable (.ci/run installs it); a failure under CI if missing."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        unavailable("no system Chromium (apt-get install chromium)")
    assert path is not None
    return path


def start_view(arguments: list[str]) -> tuple[subprocess.Popen, str]:
    """`mfpipe view --no-browser --port 0 ARGUMENTS` in its own process (its own render
    thread, as users run it) and the URL it prints once it listens, with its token."""
    command = [sys.executable, "-m", "mfpipe", "view", "--no-browser", "--port", "0"]
    process = subprocess.Popen([*command, *arguments], stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    lines = []
    for line in process.stderr:  # the URL line comes once the server listens
        lines.append(line)
        if found := URL.search(line):
            assert not any("view: warning" in line for line in lines)  # 127.0.0.1: no host warning
            return process, found.group(1)
    process.wait(timeout=60)
    pytest.fail("mfpipe view printed no URL:\n" + "".join(lines))


def stop_view(process: subprocess.Popen) -> str:
    """SIGINT to the server, which exits 0; the rest of what it printed (its pipe closed)."""
    process.send_signal(signal.SIGINT)
    assert process.wait(timeout=60) == 0
    assert process.stderr is not None
    with process.stderr:
        return process.stderr.read()


def wait_for(
    page: playwright.Page | playwright.Frame, expression: str, timeout_ms: int = WAIT_MS
) -> Any:
    """The value of a JavaScript expression in the page once it is truthy (else a failure)."""
    deadline = time.monotonic() + timeout_ms / 1000.0
    while True:
        value = page.evaluate(expression)
        if value:
            return value
        if time.monotonic() > deadline:
            state = page.evaluate("JSON.stringify(window.mfpipe)")
            pytest.fail(f"the page never had {expression}; its state: {state[:2000]}")
        time.sleep(POLL_S)


IMAGE_PIXELS = """(selector) => {
  const image = document.querySelector(selector);
  const canvas = document.createElement("canvas");
  [canvas.width, canvas.height] = [image.naturalWidth, image.naturalHeight];
  canvas.getContext("2d").drawImage(image, 0, 0);
  return canvas.toDataURL("image/png");
}"""
"""An image element's picture at its own size, as a PNG data URL (the page's overlays and
its scaling to the window left out)."""


def shown(page: playwright.Page, selector: str = "#image") -> np.ndarray:
    """The picture an image element shows, (H, W, 3) uint8 at the image's own size."""
    url = page.evaluate(IMAGE_PIXELS, selector)
    png = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
