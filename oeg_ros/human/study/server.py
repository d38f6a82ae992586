"""The participants' web app (``oeg study serve``): a page, its assets and a small JSON API, with aiohttp.

A participant's progress is nothing but their answers in the store, so the
server keeps no session: any request with the participant's code gets the
state that the answers imply, and a closed browser or a restarted server
resumes where the last acknowledged answer left off. The code is the only
key to a participant's data; the API never lists participants.

API (JSON; every POST carries ``code`` but ``join``):

- ``GET /api/study``: the texts, the picture's URL, the TLX items.
- ``POST /api/join {"consent": true}``: a new participant, its code and state.
- ``POST /api/state``: the state (resume).
- ``POST /api/intro``: the introduction was read.
- ``POST /api/predict {"step": k, "choice": "(action args)" | null}``: the
  action expected next (null: "I do not know"); the reply says what the
  robot did, and the page asks for the state when it shows the next step
  (the step's time runs from then).
- ``POST /api/tlx {"item": name, "value": 0..100}``; ``POST /api/comment {"text": ...}``.

Every request passes :class:`oeg_ros.human.guard.Guard` (the display's
rules), and each participant's answers a :class:`RateLimiter`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from aiohttp import web

from oeg_ros.core.errors import UsageError
from oeg_ros.human.guard import Guard, RateLimiter
from oeg_ros.human.serving import ThreadedSite
from oeg_ros.human.study.config import TLX, TLX_ITEMS, TLX_STEP, Study
from oeg_ros.human.study.scenario import Scenario
from oeg_ros.human.study.store import AlreadyAnswered, Answer, Participant, Store, StudyFull

ASSETS = Path(__file__).resolve().parent / "assets"
COMMENT_MAX = 5000
ANSWERS_PER_S = 3.0  # one participant's answers per second after a burst: a person is slower


class OutOfTurn(UsageError):
    """An answer to a question that is not the participant's current one."""


def said(explanation: dict[str, Any]) -> dict[str, Any]:
    """What the page gets of an explanation: not its narration, which names the step's action."""
    return {k: explanation[k] for k in ("step", "sentence", "features")}


def progress(scenario: Scenario, p: Participant, answers: list[Answer]) -> dict[str, Any]:
    """The participant's state, as their answers imply it."""
    intro = any(a.kind == "intro" for a in answers)
    predicted = {int(a.item): a.value for a in answers if a.kind == "predict"}
    tlx = {a.item: a.value for a in answers if a.kind == "tlx"}
    k, n = len(predicted), scenario.steps
    state: dict[str, Any] = {"code": p.code, "steps": n}
    if p.finished is not None:
        return {**state, "phase": "done"}
    if not intro:
        return {**state, "phase": "intro"}
    if k < n:
        history = [{"step": i, "robot": scenario.plan[i], "choice": predicted[i]} for i in range(k)]
        return {**state, "phase": "task", "step": k, "options": scenario.options(k), "history": history,
                "explanations": [said(e) for e in scenario.explanations(p.condition, k)]}
    missing = [item for item in TLX_ITEMS if item not in tlx]
    if missing:
        return {**state, "phase": "tlx", "item": missing[0], "answered": len(tlx)}
    return {**state, "phase": "comment"}


class StudyApp:
    """The handlers of one study over one store."""

    def __init__(self, study: Study, scenario: Scenario, store: Store, guard: Guard,
                 answers_per_s: float = ANSWERS_PER_S) -> None:
        self.study, self.scenario, self.store, self.guard = study, scenario, store, guard
        self.assignment = study.assignment()
        self.limiter = RateLimiter(answers_per_s, 20)
        self.refused = 0

    def app(self) -> web.Application:
        app = web.Application(middlewares=[self.guard.middleware, self._errors], client_max_size=64 * 1024)
        app.router.add_get("/", self._index)
        app.router.add_get("/api/study", self._study)
        app.router.add_get("/api/picture.svg", self._picture)
        for name in ("join", "state", "intro", "predict", "tlx", "comment"):
            app.router.add_post(f"/api/{name}", getattr(self, f"_{name}"))
        app.router.add_static("/assets/", ASSETS, show_index=False)
        return app

    @web.middleware
    async def _errors(self, request: web.Request, handler: Any) -> web.StreamResponse:
        """Turn a refused answer into a JSON error naming it (the page shows it)."""
        try:
            response = await handler(request)
        except (AlreadyAnswered, OutOfTurn, StudyFull) as err:
            self.refused += 1
            return web.json_response({"error": str(err)}, status=409)
        except UsageError as err:
            self.refused += 1
            return web.json_response({"error": str(err)}, status=400)
        if request.path.startswith("/api/"):
            response.headers["Cache-Control"] = "no-store"
        return response

    # -- pages -------------------------------------------------------------------------
    async def _index(self, request: web.Request) -> web.FileResponse:
        return web.FileResponse(ASSETS / "index.html")

    async def _study(self, request: web.Request) -> web.Response:
        s = self.study
        items = [{"item": t[0], "name": t[1], "question": t[2], "low": t[3], "high": t[4]} for t in TLX]
        return web.json_response({"title": s.title, "intro": s.intro, "consent": s.consent,
                                  "steps": self.scenario.steps, "tlx": items, "tlx_step": TLX_STEP,
                                  "picture": "/api/picture.svg"})

    async def _picture(self, request: web.Request) -> web.Response:
        return web.Response(text=self.scenario.picture, content_type="image/svg+xml")

    # -- answers -----------------------------------------------------------------------
    async def _body(self, request: web.Request, need_code: bool = True) -> tuple[dict[str, Any], Participant | None]:
        try:
            data = await request.json()
        except (ValueError, UnicodeDecodeError):
            raise UsageError("the request body must be a JSON object") from None
        if not isinstance(data, dict):
            raise UsageError("the request body must be a JSON object")
        key: object = ("join", request.remote)
        p = None
        if need_code:
            code = data.get("code")
            p = self.store.participant(code) if isinstance(code, str) else None
            if p is None:
                raise web.HTTPNotFound(text=json.dumps({"error": "no participant has this code"}),
                                       content_type="application/json")
            key = p.code
        if not self.limiter.allow(key):
            raise web.HTTPTooManyRequests(text=json.dumps({"error": "too many answers at once; wait a moment"}),
                                          content_type="application/json", headers={"Retry-After": "1"})
        return data, p

    def _state_of(self, p: Participant) -> dict[str, Any]:
        state = progress(self.scenario, p, self.store.answers(p.code))
        if state["phase"] == "task":  # the step is shown now: keep when it was first shown (time per step)
            self.store.answer(p.code, "shown", str(state["step"]), None, once=False)
        return state

    def _current(self, p: Participant, phase: str) -> dict[str, Any]:
        state = progress(self.scenario, p, self.store.answers(p.code))
        if state["phase"] != phase:
            if state["phase"] == "done":
                raise AlreadyAnswered("this participant has finished the study; answers cannot be changed")
            raise OutOfTurn(f"this is not the time for that answer: the participant is at {state['phase']!r}")
        return state

    async def _join(self, request: web.Request) -> web.Response:
        data, _ = await self._body(request, need_code=False)
        if data.get("consent") is not True:
            raise UsageError("consent must be given (\"consent\": true) to take part")
        p = self.store.join(self.assignment)
        self.store.answer(p.code, "consent", "", True)
        return web.json_response(self._state_of(p))

    async def _state(self, request: web.Request) -> web.Response:
        _, p = await self._body(request)
        assert p is not None
        return web.json_response(self._state_of(p))

    async def _intro(self, request: web.Request) -> web.Response:
        _, p = await self._body(request)
        assert p is not None
        self._current(p, "intro")
        self.store.answer(p.code, "intro", "", True)
        return web.json_response(self._state_of(p))

    async def _predict(self, request: web.Request) -> web.Response:
        data, p = await self._body(request)
        assert p is not None
        state = self._current(p, "task")
        k, choice = data.get("step"), data.get("choice")
        if k != state["step"]:
            raise OutOfTurn(f"step {k!r} is not the current step {state['step']}")
        if choice is not None and choice not in state["options"]:
            raise UsageError(f"{str(choice)[:100]!r} is not one of the choices of step {k}")
        self.store.answer(p.code, "predict", str(k), choice)
        robot = self.scenario.plan[k]
        # The next state is not shown yet (the page shows what the robot did first, then asks for /api/state).
        out = {"step": k, "robot": robot, "choice": choice,
               "state": progress(self.scenario, p, self.store.answers(p.code))}
        if k == self.scenario.steps - 1:  # what the robot says before it reports done
            out["after"] = [said(e) for e in self.scenario.explanations(p.condition, k + 1) if e["step"] == k + 1]
        return web.json_response(out)

    async def _tlx(self, request: web.Request) -> web.Response:
        data, p = await self._body(request)
        assert p is not None
        state = self._current(p, "tlx")
        item, value = data.get("item"), data.get("value")
        if item != state["item"]:
            raise OutOfTurn(f"TLX item {item!r} is not the current item {state['item']!r}")
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 100 or value % TLX_STEP:
            raise UsageError(f"a TLX rating is 0..100 in steps of {TLX_STEP}, not {value!r}")
        self.store.answer(p.code, "tlx", item, value)
        return web.json_response(self._state_of(p))

    async def _comment(self, request: web.Request) -> web.Response:
        data, p = await self._body(request)
        assert p is not None
        self._current(p, "comment")
        text = data.get("text", "")
        if not isinstance(text, str) or len(text) > COMMENT_MAX:
            raise UsageError(f"the comment must be text of at most {COMMENT_MAX} characters")
        self.store.finish(p.code, text)
        return web.json_response({"code": p.code, "steps": self.scenario.steps, "phase": "done"})


class StudyServer(ThreadedSite):
    """Serve a :class:`StudyApp` on ``host:port`` from a thread of its own (the CLI and the tests)."""

    what = "the study"

    def __init__(self, handlers: StudyApp, host: str, port: int) -> None:
        super().__init__(host, port, handlers.guard, "study-web")
        self.handlers = handlers

    def app(self) -> web.Application:
        return self.handlers.app()
