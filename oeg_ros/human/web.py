"""The live display's web server: a page, its assets and one WebSocket, with aiohttp (no ROS).

The server runs its own asyncio loop on a thread of its own, so the ROS
node that feeds it never blocks on a browser and a slow browser never
blocks ROS. Every asset is a file of the package (``display_assets/``):
the page loads nothing from the internet.

WebSocket ``/ws``: the server sends a ``snapshot`` on connect, then every
event of :class:`oeg_ros.human.display_state.DisplayState`; the page sends
``{"type": "question", "plan_id": ..., "step": n}`` when "Why?" is clicked
(with ``kind`` and ``foil`` for "Why not…?" and "What next?"),
which is checked against ``human_question.json`` and handed to
``on_question`` (the node publishes it on ``/human/question``).

Every request passes :class:`oeg_ros.human.guard.Guard` (Host, Origin, a
token off loopback) and each page's questions a :class:`RateLimiter`.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from aiohttp import WSMsgType, web

from oeg_ros.core.errors import UsageError
from oeg_ros.human.guard import Guard, RateLimiter
from oeg_ros.human.serving import ThreadedSite
from oeg_ros.protocol import messages

ASSETS = Path(__file__).resolve().parent / "display_assets"
MAX_CLIENTS = 32  # browsers at once: bounds the memory a forgotten tab can hold
MAX_QUEUED = 1000  # events queued for one browser before it is dropped as too slow
QUESTIONS_PER_S = 2.0  # "Why?" clicks one page may send per second, after a burst of QUESTION_BURST
QUESTION_BURST = 5

Snapshot = Callable[[], dict[str, Any]]
Question = Callable[[dict[str, Any]], None]


class DisplayServer(ThreadedSite):
    """Serve the display on ``host:port`` and push events to every connected browser."""

    what = "display"

    def __init__(self, host: str, port: int, snapshot: Snapshot, on_question: Question,
                 assets: Path = ASSETS, allowed_hosts: str | tuple[str, ...] = (), token: str | None = None,
                 questions_per_s: float = QUESTIONS_PER_S) -> None:
        super().__init__(host, port, Guard(host, port, allowed_hosts, token), "display-web")
        self.limiter = RateLimiter(questions_per_s, QUESTION_BURST)
        self.snapshot, self.on_question = snapshot, on_question
        self.assets = assets
        self.clients: set[asyncio.Queue[dict[str, Any] | None]] = set()
        self.questions = 0
        self.rejected = 0

    def start(self) -> str:
        """Bind and serve; return the page's URL. UsageError when the address cannot be bound."""
        if not (self.assets / "index.html").is_file():
            raise UsageError(f"display assets not found in {self.assets}")
        return super().start()

    def app(self) -> web.Application:
        app = web.Application(middlewares=[self.guard.middleware])
        app.router.add_get("/", self._index)
        app.router.add_get("/state", self._state)
        app.router.add_get("/ws", self._ws)
        app.router.add_static("/assets/", self.assets, show_index=False)
        return app

    def push(self, events: list[dict[str, Any]]) -> None:
        """Send events to every browser (thread-safe, never blocks)."""
        if events and self.loop.is_running():
            self.loop.call_soon_threadsafe(self._fan_out, events)

    def _fan_out(self, events: list[dict[str, Any]]) -> None:
        for q in list(self.clients):
            if q.qsize() + len(events) > MAX_QUEUED:
                self.clients.discard(q)
                q.put_nowait(None)  # too slow: close it; it reconnects and gets a snapshot
                continue
            for ev in events:
                q.put_nowait(ev)

    def before_stop(self) -> None:
        # Close every page's socket first, so the runner's cleanup has no handler left to wait for.
        self.loop.call_soon_threadsafe(self._close_all)

    def _close_all(self) -> None:
        for q in list(self.clients):
            q.put_nowait(None)
        self.clients.clear()

    # -- handlers -------------------------------------------------------------------
    async def _index(self, request: web.Request) -> web.FileResponse:
        return web.FileResponse(self.assets / "index.html")

    async def _state(self, request: web.Request) -> web.Response:
        return web.json_response(self.snapshot())

    async def _ws(self, request: web.Request) -> web.WebSocketResponse:
        # No permessage-deflate: the events are small, and Chromium's compressed frames were seen to
        # end the connection on the first message it sent (aiohttp 3.14).
        # No heartbeat either: a loaded machine must not drop a live page (a closed tab closes its TCP socket).
        ws = web.WebSocketResponse(max_msg_size=64 * 1024, compress=False)
        if len(self.clients) >= MAX_CLIENTS:
            raise web.HTTPServiceUnavailable(text="too many display clients")
        await ws.prepare(request)
        queue: asyncio.Queue[dict[str, Any] | None] = asyncio.Queue()
        # One writer per socket: the snapshot, the events and the replies all go through its queue.
        queue.put_nowait(self.snapshot())
        self.clients.add(queue)
        sender = asyncio.ensure_future(self._send(ws, queue))
        try:
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    queue.put_nowait(self._question(msg.data) if self.limiter.allow(id(queue)) else self._flood())
        finally:
            self.clients.discard(queue)
            self.limiter.forget(id(queue))
            sender.cancel()
        return ws

    async def _send(self, ws: web.WebSocketResponse, queue: asyncio.Queue[dict[str, Any] | None]) -> None:
        while True:
            ev = await queue.get()
            if ev is None:
                await ws.close()
                return
            await ws.send_json(ev)

    def _flood(self) -> dict[str, Any]:
        self.rejected += 1
        return {"type": "error", "message": f"too many questions: at most {self.limiter.rate:g} per second"}

    def _question(self, text: str) -> dict[str, Any]:
        """Check a browser's question and pass it on; return the reply for that browser."""
        try:
            data = json.loads(text)
            if not isinstance(data, dict) or data.get("type") != "question":
                raise messages.MessageError("expected {\"type\": \"question\", \"plan_id\": ..., \"step\": n}")
            question = {"plan_id": data.get("plan_id"), "step": data.get("step")}
            # "Why not…?" and "What next?" (docs/questions.md); no kind: "Why?"
            question.update({k: data[k] for k in ("kind", "foil") if k in data})
            messages.validate("human_question", question)
            self.on_question(question)
        except (ValueError, messages.MessageError) as err:
            self.rejected += 1
            return {"type": "error", "message": str(err)[:300]}
        except Exception as err:  # noqa: BLE001 - e.g. the node shutting down: tell the browser, keep serving
            self.rejected += 1
            return {"type": "error", "message": f"question not sent: {type(err).__name__}: {err}"[:300]}
        self.questions += 1
        return {"type": "asked", "plan_id": question["plan_id"], "index": question["step"],
                "kind": question.get("kind", "why")}
