"""Who may talk to a web server of the package: Host, Origin, a token, and how many questions per second.

Any web page a person opens can make their browser connect to a server on
127.0.0.1 (a WebSocket is not bound by the same-origin policy), and a page
on a name the attacker controls can rebind that name to 127.0.0.1 (DNS
rebinding). So every HTTP and WebSocket request is checked here, before
any handler runs (:meth:`Guard.middleware`):

- ``Host`` must name this server: the configured host, a loopback name
  (``localhost``, ``127.0.0.1``, ``::1``) or a name allowed by parameter,
  with the port the server listens on. A rebound name fails this check.
- ``Origin``, when the client sends one (browsers always do for a
  WebSocket and for a POST), must be ``http(s)://`` one of those names and
  that port. A page of another site fails this check.
- No other site may frame a page (``X-Frame-Options``, ``frame-ancestors``):
  clicks cannot be tricked out of a person through a frame either.
- Bound to anything but loopback, the server asks for a token: ``?token=``
  in the URL (printed at start), after which a cookie of this port carries
  it (``HttpOnly``, ``SameSite=Strict``) so the page's own assets, API
  calls and WebSocket need nothing more.

:class:`RateLimiter` (a token bucket per client) bounds what one browser
may ask per second; the servers call it per question or answer.

The display (:mod:`oeg_ros.human.web`) and the study
(:mod:`oeg_ros.human.study.server`) use the same :class:`Guard`.
"""

from __future__ import annotations

import hmac
import ipaddress
import secrets
import socket
import time
from collections import Counter, OrderedDict
from collections.abc import Awaitable, Callable, Iterable
from dataclasses import dataclass

from aiohttp import web
from yarl import URL

from oeg_ros.core.errors import UsageError

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
WILDCARDS = frozenset({"0.0.0.0", "::", ""})
TOKEN_PARAM = "token"
Handler = Callable[[web.Request], Awaitable[web.StreamResponse]]


def is_loopback(host: str) -> bool:
    """Tell whether binding to ``host`` serves this machine only."""
    name = host.strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False  # a name that resolves elsewhere (or anywhere): treat as reachable from outside


def new_token() -> str:
    return secrets.token_urlsafe(18)


def split_hosts(text: str | Iterable[str]) -> tuple[str, ...]:
    """Return the host names of a comma-separated parameter (or an iterable), lower-case, without port or brackets."""
    items = text.split(",") if isinstance(text, str) else list(text)
    out = []
    for h in (i.strip() for i in items if i.strip()):
        if h.count(":") > 1 and not h.startswith("["):
            out.append(h.lower())  # a bare IPv6 address
            continue
        try:
            out.append((URL(f"http://{h}").host or h).strip("[]").lower())
        except ValueError:
            raise UsageError(f"{h!r} is not a host name") from None
    return tuple(out)


@dataclass(frozen=True)
class Refusal:
    """Why a request was refused (the reason is sent back, and counted)."""

    kind: str  # host | origin | token
    message: str


class Guard:
    """Check Host, Origin and token on every request of one server (see the module's docstring).

    ``token``: ``None`` makes one when ``host`` is not loopback (and none
    when it is); ``""`` asks for none even off loopback (the caller said
    so). ``port`` may be 0 until the server has bound: call :meth:`bind`.
    """

    def __init__(self, host: str, port: int, allowed_hosts: str | Iterable[str] = (), token: str | None = None
                 ) -> None:
        self.host, self.port = host, port
        names = set(LOOPBACK_NAMES) | set(split_hosts(allowed_hosts))
        if host.strip("[]").lower() in WILDCARDS:
            names.add(socket.gethostname().lower())  # the machine's own name; other names by parameter
        else:
            names.add(host.strip("[]").lower())
        self.names = frozenset(names)
        if token is None:
            token = "" if is_loopback(host) else new_token()
        if token and len(token) < 16:
            raise UsageError("a web token must have at least 16 characters (leave it empty to have one made)")
        self.token = token
        self.refused: Counter[str] = Counter()

    @property
    def cookie(self) -> str:
        # Cookies are not kept apart by port: name it after the port, so two servers of one host do not mix.
        return f"oeg_token_{self.port}"

    def bind(self, port: int) -> None:
        """Take the port the server really listens on (after binding port 0)."""
        self.port = port

    def url(self, path: str = "/") -> str:
        """The URL to open: with the token when one is needed."""
        # Bound to every address: name the machine, which other machines can reach (and which is allowed).
        host = socket.gethostname().lower() if self.host.strip("[]").lower() in WILDCARDS else self.host
        if ":" in host and not host.startswith("["):
            host = f"[{host}]"
        query = f"?{TOKEN_PARAM}={self.token}" if self.token else ""
        return f"http://{host}:{self.port}{path}{query}"

    def describe(self) -> str:
        """One line on what is allowed (logged at start)."""
        token = "a token in the URL is required" if self.token else "no token (loopback only)"
        return f"accepts Host/Origin {', '.join(sorted(self.names))} on port {self.port}; {token}"

    # -- the checks -------------------------------------------------------------------
    def _named(self, url: URL) -> bool:
        return (url.host or "").strip("[]").lower() in self.names and url.port == self.port

    def check(self, request: web.Request) -> Refusal | None:
        """Return why ``request`` may not be served, or None."""
        host = request.headers.get("Host", "")
        try:
            ok = bool(host) and self._named(URL(f"http://{host}"))
        except ValueError:
            ok = False
        if not ok:
            return Refusal("host", f"Host {host[:80]!r} is not this server (allowed: {', '.join(sorted(self.names))}"
                                   f" on port {self.port}; more with the allowed-hosts parameter)")
        origin = request.headers.get("Origin")
        if origin is not None:
            try:
                parsed = URL(origin)
                ok = parsed.scheme in ("http", "https") and self._named(parsed)
            except ValueError:
                ok = False
            if not ok:
                return Refusal("origin", f"Origin {origin[:80]!r} is not this server's page")
        if self.token and not self._has_token(request):
            return Refusal("token", f"this server needs its token: open the URL it printed (…/?{TOKEN_PARAM}=…)")
        return None

    def _has_token(self, request: web.Request) -> bool:
        given = request.query.get(TOKEN_PARAM) or request.cookies.get(self.cookie) or ""
        return hmac.compare_digest(given.encode(), self.token.encode())

    @web.middleware
    async def middleware(self, request: web.Request, handler: Handler) -> web.StreamResponse:
        """aiohttp middleware: refuse with 403 and the reason, or serve (and set the token's cookie)."""
        refusal = self.check(request)
        if refusal is not None:
            self.refused[refusal.kind] += 1
            raise web.HTTPForbidden(text=f"forbidden: {refusal.message}\n")
        response = await handler(request)
        if not response.prepared:  # (a WebSocket's handshake is sent by its handler)
            # No other site may frame the page either: a framed "Why?" or "Submit" could be clicked by trickery.
            response.headers["X-Frame-Options"] = "DENY"
            response.headers["Content-Security-Policy"] = "frame-ancestors 'none'"
            if self.token and request.query.get(TOKEN_PARAM):
                response.set_cookie(self.cookie, self.token, httponly=True, samesite="Strict", path="/")
        return response


class RateLimiter:
    """A token bucket per client: ``burst`` at once, then ``rate`` per second; bounded in clients.

    The key is what the server calls a browser (a WebSocket connection, a
    participant); the least recently seen clients are forgotten beyond
    ``max_clients`` (a forgotten client starts with a full bucket again).
    """

    def __init__(self, rate: float, burst: int, clock: Callable[[], float] = time.monotonic,
                 max_clients: int = 4096) -> None:
        if rate <= 0 or burst < 1:
            raise UsageError(f"a rate limit needs a positive rate and a burst of at least 1, not {rate}/{burst}")
        self.rate, self.burst, self.clock, self.max_clients = rate, burst, clock, max_clients
        self._buckets: OrderedDict[object, tuple[float, float]] = OrderedDict()  # key -> (tokens, last time)
        self.limited = 0

    def allow(self, key: object) -> bool:
        """Take one token of ``key``'s bucket; False (counted) when it is empty."""
        now = self.clock()
        tokens, last = self._buckets.pop(key, (float(self.burst), now))
        tokens = min(float(self.burst), tokens + (now - last) * self.rate)
        ok = tokens >= 1.0
        self._buckets[key] = (tokens - 1.0 if ok else tokens, now)
        while len(self._buckets) > self.max_clients:
            self._buckets.popitem(last=False)
        self.limited += int(not ok)
        return ok

    def forget(self, key: object) -> None:
        self._buckets.pop(key, None)
