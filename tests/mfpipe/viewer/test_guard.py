"""Who may use the viewer's server (mfpipe.viewer.guard), checked as Jupyter checks it: the
Host header (DNS rebinding), a WebSocket's Origin (foreign pages), the token in the query or
in the cookie its first visit sets, and the headers on every response. The middleware runs in
a small aiohttp app here; the viewer's own app: test_viewer_server.py."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable

import pytest
from aiohttp import web
from aiohttp.test_utils import TestClient, TestServer

from mfpipe.viewer.guard import Guard, add_headers, middleware

TOKEN = "a-token-of-the-server"


@pytest.mark.parametrize(
    ("bound", "host", "allowed"),
    [
        ("127.0.0.1", "127.0.0.1:8765", True),
        ("127.0.0.1", "localhost:8765", True),
        ("127.0.0.1", "LOCALHOST", True),
        ("127.0.0.1", "[::1]:8765", True),
        ("127.0.0.1", "evil.example", False),
        ("127.0.0.1", "evil.example:8765", False),
        ("127.0.0.1", "127.0.0.1.evil.example:8765", False),
        ("127.0.0.1", "192.168.1.5:8765", False),
        ("127.0.0.1", "127.0.0.1:port", False),
        ("127.0.0.1", "", False),
        ("myhost.lan", "myhost.lan:8765", True),
        ("0.0.0.0", "192.168.1.5:8765", True),
        ("0.0.0.0", "[fe80::1]:8765", True),
        ("0.0.0.0", "evil.example:8765", False),
    ],
)
def test_host_header(bound: str, host: str, allowed: bool) -> None:
    """Loopback names and the bound address are answered; other names are not (a page of
    evil.example whose name points at 127.0.0.1); bound to every address, IP literals are."""
    assert Guard.of(TOKEN, bound).host_allowed(host) is allowed


def test_allow_origin_adds_hosts_and_origins() -> None:
    """--allow-origin http://proxy.example:9000 answers that host and accepts that origin's
    WebSockets; * accepts any."""
    guard = Guard.of(TOKEN, "127.0.0.1", ["http://proxy.example:9000/"])
    assert guard.host_allowed("proxy.example:9000") and not guard.host_allowed("other.example")
    assert guard.origin_allowed("http://proxy.example:9000", "127.0.0.1:8765")
    assert not guard.origin_allowed("http://other.example", "127.0.0.1:8765")
    anyone = Guard.of(TOKEN, "127.0.0.1", ["*"])
    assert anyone.host_allowed("other.example") and anyone.origin_allowed("http://x", "y")


@pytest.mark.parametrize(
    ("origin", "allowed"),
    [
        (None, True),
        ("http://127.0.0.1:8765", True),
        ("http://localhost:8765", False),
        ("http://evil.example", False),
        ("null", False),
    ],
)
def test_websocket_origin(origin: str | None, allowed: bool) -> None:
    """A WebSocket from the page's own origin, or from a client that is no browser (no
    Origin), may connect; from another origin (another port, a file, a sandbox) it may not."""
    assert Guard.of(TOKEN, "127.0.0.1").origin_allowed(origin, "127.0.0.1:8765") is allowed


def run_guarded(guard: Guard, test: Callable[[TestClient], Awaitable[None]]) -> None:
    """test against an app with the guard's middleware and headers: / and /ws answer 200,
    /favicon.svg is public."""

    async def ok(request: web.Request) -> web.Response:
        return web.Response(text="ok")

    app = web.Application(middlewares=[middleware(guard, frozenset({"/favicon.svg"}))])
    for path in ("/", "/ws", "/favicon.svg"):
        app.router.add_get(path, ok)
    app.on_response_prepare.append(lambda request, response: add_headers(guard, request, response))

    async def main() -> None:
        async with TestClient(TestServer(app)) as client:
            await test(client)

    asyncio.run(main())


def test_token_cookie_host_origin_and_headers() -> None:
    """Without the token: 403; with it in the query: 200 and an HttpOnly, SameSite=Strict
    cookie, which alone is then enough; a foreign Host or a foreign Origin on /ws: 403 even
    with the token; the icon needs no token; every response, 403s included, carries the CSP
    (frame-ancestors 'none'), Referrer-Policy no-referrer and a Server header without versions."""
    guard = Guard.of(TOKEN, "127.0.0.1", style="'sha256-s'", script="'sha256-j'")

    async def test(client: TestClient) -> None:
        assert (await client.get("/")).status == 403
        first = await client.get(f"/?token={TOKEN}")
        assert first.status == 200
        cookie = first.headers["Set-Cookie"]
        assert f"{guard.cookie}={TOKEN}" in cookie and "HttpOnly" in cookie
        assert "SameSite=Strict" in cookie and "Path=/" in cookie
        assert (await client.get("/")).status == 200  # the test client keeps the cookie
        client.session.cookie_jar.clear()
        assert (await client.get("/")).status == 403
        evil = {"Host": "evil.example"}
        assert (await client.get(f"/?token={TOKEN}", headers=evil)).status == 403
        foreign = {"Origin": "http://evil.example"}
        assert (await client.get(f"/ws?token={TOKEN}", headers=foreign)).status == 403
        assert (await client.get(f"/ws?token={TOKEN}")).status == 200
        for response in (await client.get("/favicon.svg"), await client.get("/")):
            headers = response.headers
            csp = headers["Content-Security-Policy"]
            assert "script-src 'sha256-j'" in csp and "style-src 'sha256-s'" in csp
            assert "frame-ancestors 'none'" in csp and "default-src 'none'" in csp
            assert headers["Referrer-Policy"] == "no-referrer" and headers["Server"] == "mfpipe"

    run_guarded(guard, test)


def test_cookie_names_differ_per_server() -> None:
    """Two servers (two tokens) on one host set cookies of different names, so one does not
    overwrite the other's; the name does not hold the token."""
    first, second = Guard.of(TOKEN, "127.0.0.1"), Guard.of(TOKEN + "2", "127.0.0.1")
    assert first.cookie != second.cookie and TOKEN not in first.cookie
