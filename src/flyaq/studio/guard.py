"""What every request to the studio must pass, and what every response carries (an ASGI middleware).

The studio edits files on the user's machine, so only the page it opened may talk to it:

- **Host**: only the address it listens on (and ``localhost`` for a loopback address): a DNS-rebinding page,
  whose requests name its own host, is refused;
- **token**: a random session token (``secrets.token_urlsafe(32)``) is in the URL the studio prints and opens;
  that first request sets it as an HttpOnly, SameSite=Strict cookie and is redirected to the bare URL; every
  other request needs the cookie or an ``X-Flyaq-Token`` header, compared in constant time;
- **origin**: a request with an ``Origin`` other than the studio's own, or that the browser marks as coming from
  another site (``Sec-Fetch-Site``: a page on another port of localhost is "same-site"), is refused;
- **methods**: GET, HEAD and POST only (no CORS preflight is ever answered: no CORS at all), and a POST's body is
  JSON, which an HTML form cannot send;
- **responses**: a strict Content-Security-Policy (no inline script or style, nothing from elsewhere except the
  configured tile host), no sniffing, no framing, no referrer, no caching.

A refused request gets 403 (405 for a method) with a one-line plain-text reason and the same headers.
"""

from __future__ import annotations

import secrets
from urllib.parse import parse_qs

__all__ = ["Guard", "content_security_policy", "COOKIE", "HEADER"]

COOKIE = "flyaq_studio"
HEADER = b"x-flyaq-token"


def content_security_policy(tile_origin: str | None = None) -> str:
    """The studio's policy: its own scripts, stylesheets, images (and data: images) and requests only."""
    images = "'self' data:" + (f" {tile_origin}" if tile_origin else "")
    return ("default-src 'none'; script-src 'self'; style-src 'self'; "
            f"img-src {images}; connect-src 'self'; font-src 'self'; base-uri 'none'; form-action 'none'; "
            "frame-ancestors 'none'")


def _cookie(headers: dict) -> str | None:
    for part in headers.get(b"cookie", b"").decode("latin-1").split(";"):
        name, _, value = part.strip().partition("=")
        if name == COOKIE:
            return value
    return None


class Guard:
    """ASGI middleware around the studio's application (see the module docstring)."""

    def __init__(self, app, *, token: str, hosts, tile_origin: str | None = None):
        self.app = app
        self.token = token
        self.hosts = {h.lower() for h in hosts}
        self.origins = {f"http://{h}" for h in self.hosts}
        self.csp = content_security_policy(tile_origin)
        self.extra = [(b"content-security-policy", self.csp.encode()),
                      (b"x-content-type-options", b"nosniff"), (b"x-frame-options", b"DENY"),
                      (b"referrer-policy", b"no-referrer"), (b"cross-origin-opener-policy", b"same-origin"),
                      (b"cross-origin-resource-policy", b"same-origin"), (b"cache-control", b"no-store")]

    def _valid(self, value) -> bool:
        return isinstance(value, str) and secrets.compare_digest(value.encode(), self.token.encode())

    def _refusal(self, scope, headers) -> tuple[int, str] | None:
        if headers.get(b"host", b"").decode("latin-1").lower() not in self.hosts:
            return 403, "forbidden: unknown Host (the studio answers only at the address it printed)"
        origin = headers.get(b"origin")
        if origin is not None and origin.decode("latin-1").lower() not in self.origins:
            return 403, "forbidden: request from another origin"
        if headers.get(b"sec-fetch-site", b"same-origin") not in (b"same-origin", b"none"):
            return 403, "forbidden: request from another site"
        if scope["method"] not in ("GET", "HEAD", "POST"):
            return 405, "method not allowed"
        if scope["method"] == "POST":
            kind = headers.get(b"content-type", b"").split(b";")[0].strip().lower()
            if kind != b"application/json":
                return 403, "forbidden: the studio's requests are JSON"
        return None

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            if scope["type"] == "lifespan":
                await self.app(scope, receive, send)
            return
        headers = {}
        for k, v in scope.get("headers", []):
            headers.setdefault(k.lower(), v)
        refusal = self._refusal(scope, headers)
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        if refusal is None and scope["path"] == "/" and scope["method"] == "GET" and "token" in query:
            if self._valid(query["token"][0]):
                await self._send(send, 303, "", [(b"location", b"/"), (b"set-cookie", (
                    f"{COOKIE}={self.token}; HttpOnly; SameSite=Strict; Path=/").encode())])
                return
            refusal = 403, "forbidden: wrong session token"
        if refusal is None and not (self._valid(_cookie(headers)) or
                                    self._valid(headers.get(HEADER, b"").decode("latin-1"))):
            refusal = 403, "forbidden: no valid session token (open the URL flyaq studio printed)"
        if refusal is not None:
            await self._send(send, *refusal)
            return

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                message = dict(message)
                names = {k.lower() for k, _ in message.get("headers", [])}
                message["headers"] = [*message.get("headers", []),
                                      *[(k, v) for k, v in self.extra if k not in names]]
            await send(message)

        await self.app(scope, receive, send_with_headers)

    async def _send(self, send, status, text, headers=()):
        body = (text + "\n").encode() if text else b""
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"text/plain; charset=utf-8"),
                                (b"content-length", str(len(body)).encode()), *headers, *self.extra]})
        await send({"type": "http.response.body", "body": body})
