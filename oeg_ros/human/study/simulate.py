"""Dry runs of a study: simulated participants answer through the same HTTP API as people.

A simulated participant is the project's mock human (:mod:`oeg_ros.core.prediction`):
at step k it takes in what it was told, predicts an optimal plan of its
model from the state the robot's steps have led to (ties broken in the
robot's favour, as the mock human does) and picks that plan's first action
when it is among the choices (else "I do not know"). :class:`Mind` bounds
its memory: it keeps only the last ``keep`` changes it was told, and at
most ``per_message`` of one message (the first ones said), so an up-front
explanation longer than that is partly lost, and online pieces are not.

The workload answers of a simulated participant are synthetic (seeded
noise around a level that grows with its wrong predictions); they exercise
the storage and the analysis and say nothing about people.
"""

from __future__ import annotations

import asyncio
import random
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from math import ceil
from pathlib import Path
from typing import Any

import aiohttp

from oeg_ros import api
from oeg_ros.core.errors import UsageError
from oeg_ros.core.features import Change, apply_changes
from oeg_ros.core.model import Model, Step, forced_states, parse_plan
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.prediction import predicted_plan
from oeg_ros.human.guard import Guard
from oeg_ros.human.study.config import TLX_ITEMS, TLX_STEP, Study
from oeg_ros.human.study.scenario import Scenario, load_or_build
from oeg_ros.human.study.server import StudyApp, StudyServer
from oeg_ros.human.study.store import Store


@dataclass(frozen=True)
class Mind:
    """How much a simulated participant remembers (None: everything)."""

    keep: int | None = None  # K: the last K changes it was told
    per_message: int | None = None  # M: at most M changes of one message

    def label(self) -> str:
        if self.keep is None and self.per_message is None:
            return "mock human (remembers everything)"
        return f"bounded memory (last {self.keep if self.keep is not None else 'all'} changes, " \
               f"{self.per_message if self.per_message is not None else 'all'} per message)"


class Participant:
    """One simulated participant's head: its model, what it remembers, its predictions."""

    def __init__(self, human: Model, plan: Sequence[Step], oracle: Oracle, mind: Mind, plan_mode: bool,
                 rng: random.Random) -> None:
        self.human, self.plan, self.oracle, self.mind = human, tuple(plan), oracle, mind
        self.plan_mode, self.rng = plan_mode, rng
        self.memory: deque[Change] = deque(maxlen=mind.keep)
        self.heard: set[tuple[int, str]] = set()
        self.wrong = 0

    def hear(self, explanations: Sequence[dict[str, Any]]) -> None:
        """Take in the explanations not heard yet (each one message)."""
        for e in explanations:
            key = (e["step"], e["sentence"])
            if key in self.heard:
                continue
            self.heard.add(key)
            changes = [Change.from_json(f) for f in e["features"]]
            for c in changes[: self.mind.per_message]:
                if c in self.memory:
                    self.memory.remove(c)
                self.memory.append(c)

    def predict(self, k: int, options: Sequence[str]) -> str | None:
        model = apply_changes(self.human, list(self.memory))
        state = forced_states(model, self.plan)[k]
        guess = predicted_plan(self.oracle, model, state, self.plan[k:], self.plan_mode)
        choice = guess[0].text() if guess else None
        return choice if choice in options else None

    def tlx(self) -> dict[str, int]:
        """Synthetic ratings (see the module's docstring)."""
        level = 20 + 60 * self.wrong / max(1, len(self.plan))
        out = {}
        for item in TLX_ITEMS:
            value = self.rng.gauss(level, 12)
            out[item] = int(min(100, max(0, TLX_STEP * round(value / TLX_STEP))))
        return out


async def _post(session: aiohttp.ClientSession, url: str, body: dict[str, Any]) -> dict[str, Any]:
    for _ in range(20):
        async with session.post(url, json=body) as r:
            if r.status == 429:
                await asyncio.sleep(1.0)
                continue
            data = await r.json()
            if r.status != 200:
                raise UsageError(f"the study server refused a simulated answer ({r.status}): {data.get('error')}")
            return dict(data)
    raise UsageError("the study server kept refusing a simulated participant as too fast")


async def take_part(base: str, head: Participant, comment: str = "") -> str:
    """Go through the whole study as a participant does, over HTTP; return the participant's code."""
    async with aiohttp.ClientSession(cookie_jar=aiohttp.CookieJar(unsafe=True)) as s:
        async with s.get(base) as r:  # the page (and the token's cookie, when the server asks for one)
            r.raise_for_status()
        root = base.split("?")[0]
        state = await _post(s, f"{root}api/join", {"consent": True})
        code = state["code"]
        state = await _post(s, f"{root}api/intro", {"code": code})
        while state["phase"] == "task":
            k = state["step"]
            head.hear(state["explanations"])
            choice = head.predict(k, state["options"])
            reply = await _post(s, f"{root}api/predict", {"code": code, "step": k, "choice": choice})
            head.wrong += int(choice != reply["robot"])
            head.hear(reply.get("after", []))
            state = await _post(s, f"{root}api/state", {"code": code})  # the page's "Next"
        for item, value in head.tlx().items():
            state = await _post(s, f"{root}api/tlx", {"code": code, "item": item, "value": value})
        await _post(s, f"{root}api/comment", {"code": code, "text": comment or f"simulated: {head.mind.label()}"})
    return str(code)


def sized(study: Study, participants: int) -> Study:
    """The study with enough slots for ``participants`` (the balanced order is kept)."""
    per = max(study.participants_per_condition, ceil(participants / len(study.conditions)))
    return replace(study, participants_per_condition=per)


def simulate(study: Study, db: str, participants: int, oracle: Callable[[], Oracle], seed: int = 0,
             mind: Mind = Mind(), progress: Callable[[str], None] | None = None) -> list[str]:
    """Fill ``db`` with ``participants`` simulated participants, through a real server on 127.0.0.1."""
    say = progress or (lambda _m: None)
    study = sized(study, participants)
    store = Store(db)
    try:
        scenario = load_or_build(study, store, oracle, say)
        server = StudyServer(StudyApp(study, scenario, store, Guard("127.0.0.1", 0), answers_per_s=1e6),
                             "127.0.0.1", 0)
        server.start()
        try:
            codes = asyncio.run(_run_all(server.url, study, scenario, oracle(), participants, seed, mind, say))
        finally:
            server.stop()
    finally:
        store.close()
    return codes


async def _run_all(url: str, study: Study, scenario: Scenario, oracle: Oracle, n: int, seed: int, mind: Mind,
                   say: Callable[[str], None]) -> list[str]:
    _, human = api.load_pair(study.robot_domain, study.robot_problem, study.human_domain, study.human_problem)
    plan = parse_plan("\n".join(scenario.plan), "the study's robot plan")
    codes = []
    for i in range(n):
        head = Participant(human, plan, oracle, mind, scenario.data["explicability"] == "plan",
                           random.Random(f"{seed}:{i}"))
        codes.append(await take_part(url, head))
        say(f"simulated participant {i + 1}/{n} done ({mind.label()})")
    return codes


def memory_sweep(study: Study, sizes: Sequence[int], folder: str, oracle: Callable[[], Oracle],
                 keep: int | None = None, per_condition: int = 1,
                 progress: Callable[[str], None] | None = None) -> dict[str, dict[int, float]]:
    """Return the mean prediction share of each condition for each message memory M (one database per M)."""
    from oeg_ros.human.study.analysis import load, summarize

    out: dict[str, dict[int, float]] = {c: {} for c in study.conditions}
    shared = oracle()  # one oracle: every M asks the same h* queries again
    for m in sizes:
        db = f"{folder}/memory-{m}.sqlite"
        for stale in (db, f"{db}-wal", f"{db}-shm"):  # a sweep starts afresh
            Path(stale).unlink(missing_ok=True)
        simulate(study, db, per_condition * len(study.conditions), lambda: shared, mind=Mind(keep, m),
                 progress=progress)
        data = load(db)
        for cond, row in summarize(data, min_steps=0).items():
            out[cond][m] = row["share"]["mean"]
    return out

