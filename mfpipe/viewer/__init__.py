"""`mfpipe view`: the paper's interactive loop in a browser page served from this machine.

The server is aiohttp: one well-kept dependency that gives both HTTP and WebSocket on asyncio
(no ASGI server beside it, as Starlette would need uvicorn). The renderer runs in one worker
thread (the backends are not thread-safe); the page gets a frame only when one is done and only
after it acknowledged the last one. Modules: orbit (the camera the page moves), controls (the
effect toggles and sliders), watch (the live pipeline file), save (a view as image and YAML),
view (the Renderer and its frames), server (routes, token, WebSocket), static/index.html (the
page).
"""

from __future__ import annotations

from mfpipe.viewer.server import make_app, serve

__all__ = ["make_app", "serve"]
