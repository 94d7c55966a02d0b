"""The notebook widget's ES module (mfpipe/viewer/static/widget.js) in headless Chromium, with a
stand-in for anywidget's model: it draws the model's frame at the model's size, acknowledges
each frame once drawn, and sends a drag as orbit messages, then a rest."""

from __future__ import annotations

import base64
import io
from importlib import resources

import numpy as np
import pytest
from PIL import Image
from playwright import sync_api as playwright

MODEL = """
async ([source, png]) => {
  const bytes = Uint8Array.from(atob(png), (c) => c.charCodeAt(0));
  const state = { frame: new DataView(bytes.buffer), width: 64, height: 48,
                  meta: { frame: 1, frames: 4, format: "png", backend: "warp" } };
  const handlers = {};
  window.sent = [];
  const model = {
    get: (key) => state[key],
    on: (name, callback) => { (handlers[name] ||= []).push(callback); },
    off: () => {},
    send: (message) => { window.sent.push(message); },
  };
  const url = URL.createObjectURL(new Blob([source], { type: "text/javascript" }));
  const widget = (await import(url)).default;
  const el = document.createElement("div");
  el.id = "cell";
  document.body.append(el);
  widget.render({ model, el });
}
"""


def png(width: int, height: int) -> str:
    """A red-to-blue PNG of that size, base64."""
    pixels = np.zeros((height, width, 3), np.uint8)
    pixels[..., 0] = np.linspace(0, 255, width, dtype=np.uint8)[None, :]
    pixels[..., 2] = 255 - pixels[..., 0]
    out = io.BytesIO()
    Image.fromarray(pixels).save(out, "PNG")
    return base64.b64encode(out.getvalue()).decode()


@pytest.mark.browser
def test_widget_draws_acknowledges_and_sends_drags(browser: playwright.Browser) -> None:
    """The frame is drawn at 64 x 48 (a 32 x 24 frame too: the model's size), acknowledged
    once; a drag of the mouse sends orbit messages marked moving, summing to the drag, and a
    rest on release; the status says frame 1 of 4 and the backend."""
    source = resources.files("mfpipe.viewer").joinpath("static", "widget.js").read_text()
    page = browser.new_page(viewport={"width": 300, "height": 200})
    page.set_content("<!doctype html><html><body></body></html>")
    page.evaluate(MODEL, [source, png(32, 24)])
    page.locator("#cell[data-frame='1']").wait_for(timeout=30_000)
    image = page.locator("#cell img")
    box = image.bounding_box()
    assert box is not None and (box["width"], box["height"]) == (64, 48)
    assert page.evaluate("window.sent") == [{"type": "ack"}]
    assert page.locator("#cell .mfpipe-status").inner_text() == "frame 1 of 4 · warp"
    x, y = box["x"] + 20, box["y"] + 20
    page.mouse.move(x, y)
    page.mouse.down()
    for step in range(1, 6):
        page.mouse.move(x + 4 * step, y + step)
    page.mouse.up()
    sent = page.evaluate("window.sent")[1:]
    orbits = [m for m in sent if m["type"] == "orbit"]
    assert orbits and all(m["moving"] for m in orbits)
    assert sum(m["dx"] for m in orbits) == 20 and sum(m["dy"] for m in orbits) == 5
    assert sent[-1] == {"type": "rest"} and not any(m["type"] == "focus" for m in sent)
