"""An aiohttp application served from an asyncio loop on a thread of its own: the display's and the study's.

Why a thread: the ROS node (or the CLI) that owns the server must never
block on a browser, and a slow browser must never block ROS. Both servers
bind through this class, so both report an address they cannot bind in
the same words, learn the port the system chose for port 0, and give it to
their :class:`~oeg_ros.human.guard.Guard` before serving a request.
"""

from __future__ import annotations

import asyncio
import threading

from aiohttp import web

from oeg_ros.core.errors import UsageError
from oeg_ros.human.guard import Guard


class ThreadedSite:
    """Serve :meth:`app` on ``host:port``; ``what`` names the server in errors."""

    what = "the server"

    def __init__(self, host: str, port: int, guard: Guard, thread_name: str) -> None:
        self.host, self.port, self.guard = host, port, guard
        self.loop = asyncio.new_event_loop()
        self._runner: web.AppRunner | None = None
        self._thread = threading.Thread(target=self.loop.run_forever, name=thread_name, daemon=True)

    @property
    def url(self) -> str:
        """The URL to open, with its token when one is needed."""
        return self.guard.url()

    def app(self) -> web.Application:
        raise NotImplementedError

    def start(self) -> str:
        """Bind and serve; return :attr:`url`. UsageError when the address cannot be bound."""
        self._thread.start()
        try:
            asyncio.run_coroutine_threadsafe(self._start(), self.loop).result(timeout=30)
        except OSError as err:
            self.stop()
            raise UsageError(f"{self.what} cannot listen on {self.host}:{self.port}: {err.strerror or err}") from None
        return self.url

    async def _start(self) -> None:
        self._runner = web.AppRunner(self.app(), access_log=None, shutdown_timeout=2.0)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port)
        await site.start()
        server = getattr(site, "_server", None)
        if self.port == 0 and server is not None and server.sockets:  # an ephemeral port: the one chosen
            self.port = server.sockets[0].getsockname()[1]
        self.guard.bind(self.port)

    def before_stop(self) -> None:
        """Called on the caller's thread before the runner's cleanup (e.g. to close open WebSockets)."""

    def stop(self) -> None:
        if self.loop.is_running():
            self.before_stop()
            if self._runner is not None:
                try:
                    asyncio.run_coroutine_threadsafe(self._runner.cleanup(), self.loop).result(timeout=5)
                except Exception:  # noqa: BLE001 - shutting down anyway
                    pass
            self.loop.call_soon_threadsafe(self.loop.stop)
            self._thread.join(timeout=5)
