"""Who may use the viewer's server, checked as Jupyter's server checks it.

- Host: a request whose Host header is not a loopback name, the bound address or an
  --allow-origin host gets 403 (a foreign name pointing at 127.0.0.1, DNS rebinding, is
  refused). Bound to every address (0.0.0.0), any IP literal is accepted too: a rebinding
  needs a name.
- Origin: a WebSocket from a page of another origin is refused (browsers always send it; a
  client without one, a script, is let through to the token check).
- Token: in the query (the printed URL) or in the HttpOnly, SameSite=Strict cookie the first
  visit with it sets, so the page can drop it from the address bar; compared in constant time.
- Headers: a Content-Security-Policy (no script or style but the page's own, by their hashes;
  frame-ancestors 'none': no other page frames it), Referrer-Policy: no-referrer,
  and a Server header without versions. The page's icon is served without the token.
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
from collections.abc import Awaitable, Callable, Iterable
from dataclasses import dataclass
from urllib.parse import urlsplit

from aiohttp import web

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
WILDCARD = frozenset({"", "0.0.0.0", "::"})
"""Bind addresses that mean every address of the machine."""

CSP = (
    "default-src 'none'; script-src {script}; style-src {style}; img-src 'self' blob:; "
    "connect-src 'self'; base-uri 'none'; form-action 'none'"
)
"""The page's Content-Security-Policy, before its frame-ancestors part: only the page's own
style and script (by their hashes) run."""

Handler = Callable[[web.Request], Awaitable[web.StreamResponse]]


def host_name(value: str) -> str | None:
    """The host of a Host header or origin netloc ('[::1]:8765' -> '::1'), lower case; None
    for one that does not parse."""
    try:
        parts = urlsplit("//" + value)
        _ = parts.port  # a port that is not a number raises
    except ValueError:
        return None
    return parts.hostname


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class Guard:
    """The server's checks: its token, the Host names and origins it answers."""

    token: str
    bound: str = "127.0.0.1"
    """The address the server listens on."""
    origins: frozenset[str] = frozenset()
    """Origins allowed besides the server's own ('*': any), from --allow-origin."""
    style: str = "'none'"
    script: str = "'none'"
    """The CSP sources of the page's inline style and script (their hashes)."""

    @classmethod
    def of(
        cls,
        token: str,
        bound: str,
        origins: Iterable[str] = (),
        style: str = "'none'",
        script: str = "'none'",
    ) -> Guard:
        """A guard with origins normalised (no trailing slash)."""
        return cls(token, bound, frozenset(o.rstrip("/") for o in origins), style, script)

    @property
    def cookie(self) -> str:
        """The cookie's name: one per server (a hash of its token, not the token)."""
        return "mfpipe-view-" + hashlib.sha256(self.token.encode()).hexdigest()[:12]

    def host_allowed(self, host: str) -> bool:
        """Whether a request with this Host header is answered."""
        name = host_name(host)
        if name is None:
            return False
        if name in LOOPBACK_NAMES or name == self.bound.lower() or "*" in self.origins:
            return True
        if any(host_name(urlsplit(o).netloc) == name for o in self.origins):
            return True
        return self.bound in WILDCARD and _is_ip(name)

    def origin_allowed(self, origin: str | None, host: str) -> bool:
        """Whether a WebSocket from a page of origin (None: not a browser) may connect to
        the server reached as host."""
        if origin is None or "*" in self.origins or origin.rstrip("/") in self.origins:
            return True
        return urlsplit(origin).netloc.lower() == host.lower()

    def token_given(self, request: web.Request) -> str | None:
        """How the request proves the token: 'query', 'cookie', or None."""
        given = {"query": request.query.get("token"), "cookie": request.cookies.get(self.cookie)}
        for how, value in given.items():
            if value is not None and hmac.compare_digest(value.encode(), self.token.encode()):
                return how
        return None

    def headers(self) -> dict[str, str]:
        """The headers every response carries."""
        csp = CSP.format(script=self.script, style=self.style)
        return {
            "Content-Security-Policy": csp + "; frame-ancestors 'none'",
            "Referrer-Policy": "no-referrer",
            "X-Content-Type-Options": "nosniff",
            "Server": "mfpipe",
        }


def middleware(guard: Guard, public: frozenset[str]) -> Callable:
    """The checks as aiohttp middleware; the paths in public need no token."""

    @web.middleware
    async def check(request: web.Request, handler: Handler) -> web.StreamResponse:
        if not guard.host_allowed(request.host):
            raise web.HTTPForbidden(text="403: this viewer answers only on its own address")
        if request.path in public:
            return await handler(request)
        how = guard.token_given(request)
        if how is None:
            raise web.HTTPForbidden(text="403: this viewer's URL has a token; use the one printed")
        if request.path == "/ws" and not guard.origin_allowed(
            request.headers.get("Origin"), request.host
        ):
            raise web.HTTPForbidden(text="403: a page of another origin may not connect")
        response = await handler(request)
        if how == "query" and request.path == "/":
            response.set_cookie(guard.cookie, guard.token, httponly=True, samesite="Strict")
        return response

    return check


async def add_headers(guard: Guard, request: web.Request, response: web.StreamResponse) -> None:
    """on_response_prepare: the guard's headers on every response."""
    response.headers.update(guard.headers())
