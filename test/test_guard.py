"""The web servers' guard: forged Origin and Host are refused, a token is asked for, questions are rate-limited.

The live display's server runs for real (its own thread, port 0), and an
aiohttp client plays a page of another site, a rebound DNS name, and a
flooding browser.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Iterator
from typing import Any

import aiohttp
import pytest

from oeg_ros.core.errors import UsageError
from oeg_ros.human.guard import Guard, RateLimiter, is_loopback, split_hosts
from oeg_ros.human.web import QUESTION_BURST, DisplayServer

PLAN = {"type": "snapshot", "plan_id": "r-1", "steps": [{"index": 0, "action": "go", "args": ["a", "b"]}]}


@pytest.fixture
def display() -> Iterator[tuple[DisplayServer, list[dict[str, Any]]]]:
    asked: list[dict[str, Any]] = []
    server = DisplayServer("127.0.0.1", 0, lambda: dict(PLAN), asked.append)
    server.start()
    try:
        yield server, asked
    finally:
        server.stop()


def run(coro: Any) -> Any:
    return asyncio.run(coro)


async def ask(url: str, headers: dict[str, str] | None = None, n: int = 1) -> list[dict[str, Any]]:
    """Connect, read the snapshot, ask ``n`` questions back to back; return every message received."""
    async with aiohttp.ClientSession() as s, s.ws_connect(url, headers=headers or {}) as ws:
        got = [await ws.receive_json(timeout=20)]
        for _ in range(n):
            await ws.send_str(json.dumps({"type": "question", "plan_id": "r-1", "step": 0}))
        for _ in range(n):
            got.append(await ws.receive_json(timeout=20))
        return got


async def status(url: str, headers: dict[str, str] | None = None) -> tuple[int, str]:
    async with aiohttp.ClientSession() as s, s.get(url, headers=headers or {}) as r:
        return r.status, await r.text()


def test_websocket_from_another_sites_page_gets_no_snapshot_and_cannot_ask(display: Any) -> None:
    server, asked = display
    with pytest.raises(aiohttp.WSServerHandshakeError) as err:
        run(ask(f"{server.url}ws", {"Origin": "http://evil.example"}))
    assert err.value.status == 403
    assert asked == [] and server.guard.refused["origin"] == 1


def test_a_rebound_host_name_is_refused_on_http_and_websocket(display: Any) -> None:
    server, asked = display
    forged = {"Host": f"attacker.example:{server.port}"}
    code, text = run(status(f"{server.url}state", forged))
    assert code == 403 and "attacker.example" in text and "is not this server" in text
    assert run(status(f"{server.url}assets/display.js", forged))[0] == 403
    with pytest.raises(aiohttp.WSServerHandshakeError):
        run(ask(f"{server.url}ws", {**forged, "Origin": f"http://attacker.example:{server.port}"}))
    # The right name on the wrong port is another server too.
    assert run(status(f"{server.url}state", {"Host": f"localhost:{server.port + 1}"}))[0] == 403
    assert asked == [] and server.guard.refused["host"] == 4


def test_the_page_itself_by_any_loopback_name_is_served_and_may_ask(display: Any) -> None:
    server, asked = display
    for name in ("127.0.0.1", "localhost"):
        origin = f"http://{name}:{server.port}"
        got = run(ask(f"{server.url}ws", {"Origin": origin, "Host": f"{name}:{server.port}"}))
        assert [g["type"] for g in got] == ["snapshot", "asked"] and got[0]["plan_id"] == "r-1"
    assert run(status(server.url))[0] == 200 and len(asked) == 2

    async def headers() -> Any:
        async with aiohttp.ClientSession() as s, s.get(server.url) as r:
            return r.headers

    got = run(headers())
    assert got["X-Frame-Options"] == "DENY" and "frame-ancestors 'none'" in got["Content-Security-Policy"]


def test_more_host_names_are_allowed_by_parameter() -> None:
    asked: list[dict[str, Any]] = []
    server = DisplayServer("127.0.0.1", 0, lambda: dict(PLAN), asked.append, allowed_hosts="robot.lab, Tablet")
    server.start()
    try:
        for name in ("robot.lab", "tablet"):
            got = run(ask(f"{server.url}ws", {"Origin": f"http://{name}:{server.port}",
                                               "Host": f"{name}:{server.port}"}))
            assert got[-1]["type"] == "asked"
        assert run(status(f"{server.url}state", {"Host": f"other.lab:{server.port}"}))[0] == 403
    finally:
        server.stop()


def test_with_a_token_nothing_is_served_without_it_and_the_url_carries_it() -> None:
    token = "t0ken-for-the-test-0123"
    server = DisplayServer("127.0.0.1", 0, lambda: dict(PLAN), lambda q: None, token=token)
    url = server.start()
    try:
        assert url.endswith(f"/?token={token}")
        base = url.split("?")[0]
        assert run(status(f"{base}state"))[0] == 403
        code, text = run(status(f"{base}state?token=wrong-token-0000000000"))
        assert code == 403 and "needs its token" in text
        with pytest.raises(aiohttp.WSServerHandshakeError):
            run(ask(f"{base}ws"))

        async def page() -> tuple[int, int, str]:
            # A browser opens the printed URL; the cookie it gets carries the token to /state and /ws
            # (aiohttp's jar keeps cookies of an IP address only when "unsafe"; browsers do keep them).
            async with aiohttp.ClientSession(cookie_jar=aiohttp.CookieJar(unsafe=True)) as s:
                async with s.get(url) as r:
                    first = r.status
                async with s.get(f"{base}state") as r:
                    second = r.status
                async with s.ws_connect(f"{base}ws") as ws:
                    kind = (await ws.receive_json(timeout=20))["type"]
                return first, second, kind

        assert run(page()) == (200, 200, "snapshot")
        assert run(ask(f"{base}ws?token={token}"))[-1]["type"] == "asked"
    finally:
        server.stop()


def test_off_loopback_a_token_is_made_and_printed_in_the_url() -> None:
    for host in ("0.0.0.0", "192.168.1.20", "robot.lab"):
        g = Guard(host, 8040)
        assert not is_loopback(host) and len(g.token) >= 16 and f"?token={g.token}" in g.url()
        assert "token in the URL is required" in g.describe()
    for host in ("127.0.0.1", "127.0.0.2", "localhost", "::1"):
        assert is_loopback(host) and Guard(host, 8040).token == ""
    assert split_hosts("robot.lab:8040, [fe80::1]:8040, fe80::2, Tablet") == ("robot.lab", "fe80::1", "fe80::2",
                                                                               "tablet")
    with pytest.raises(UsageError, match="16 characters"):
        Guard("0.0.0.0", 8040, token="short")


def test_a_flood_of_questions_from_one_page_is_cut_to_the_rate(display: Any) -> None:
    server, asked = display
    import time

    start = time.monotonic()
    got = run(ask(f"{server.url}ws", n=40))
    elapsed = time.monotonic() - start
    replies = [g["type"] for g in got[1:]]
    allowed = QUESTION_BURST + server.limiter.rate * elapsed
    assert replies.count("asked") == len(asked) <= allowed
    assert replies.count("asked") >= QUESTION_BURST, "the first burst is answered"
    assert replies.count("error") == 40 - len(asked) > 0
    assert any("too many questions" in g.get("message", "") for g in got)
    # Another page has its own budget.
    assert run(ask(f"{server.url}ws"))[-1]["type"] == "asked"


def test_rate_limiter_refills_at_its_rate_and_forgets_old_clients() -> None:
    now = [0.0]
    lim = RateLimiter(2.0, 3, clock=lambda: now[0], max_clients=2)
    assert [lim.allow("a") for _ in range(4)] == [True, True, True, False]
    now[0] = 0.5  # one token back
    assert [lim.allow("a"), lim.allow("a")] == [True, False]
    assert lim.allow("b") and lim.allow("c")  # "a" is forgotten: at most two clients are kept
    assert [lim.allow("a") for _ in range(3)] == [True, True, True]
    assert lim.limited == 2
    with pytest.raises(UsageError):
        RateLimiter(0, 1)
