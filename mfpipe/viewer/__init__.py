"""`mfpipe view`: the paper's interactive loop in a browser page served from this machine.

The server is aiohttp: one well-kept dependency that gives both HTTP and WebSocket on asyncio
(no ASGI server beside it, as Starlette would need uvicorn). The renderers run in one worker
thread (the backends are not thread-safe); the page gets a frame only when one is done and only
after it acknowledged the last one. Modules: protocol (the page's messages, parsed strictly),
orbit (the camera the page moves, within limits), controls (the effect toggles and sliders),
renderers (the full-size renderer and the smaller one drawn while dragging), view (the state
the messages change), loop (drawing and streaming), pages (delivery to each page), frames
(encoding), legend_image, watch (the live pipeline file), save (downloads), redact (errors as
a page may read them), guard (Host, Origin, token, headers), server (routes), command (the
`mfpipe view` options and serving), notebook (mfpipe.show: a widget over the kernel's comm),
static/ (the page and the widget's script).
Importing this package imports none of them (the command line's --help stays light).
"""

from __future__ import annotations

from typing import Any

__all__ = ["make_app"]


def __getattr__(name: str) -> Any:
    """make_app, imported on first use (aiohttp is imported only then)."""
    if name == "make_app":
        from mfpipe.viewer.server import make_app

        return make_app
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
