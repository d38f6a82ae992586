"""The questions a person asks about a plan step: "Why?", "Why not X?", "What next?" (docs/semantics.md, "Questions").

Pure reasoning, no ROS and no planner library: the session, the node and
``oeg ask`` all answer through this module, so the three agree.

* :class:`Causality`: the facts a step makes true that a later step or the
  goal needs (the plan's causal links), in M^R.
* :func:`why_not`: the contrastive verdict for a foil X at step t, judged in
  M^R from the state before step t, and the smallest set of untold
  differences that makes the person's model agree with the robot's choice.
  Costs are optimal costs proved by the oracle; a planner timeout (or
  crash) becomes ``Status.NOT_SURE``, never a guess.
* :func:`applicable_steps`: the ground actions a model thinks applicable in
  a state (the display's menu of foils).

Step indices are 0-based positions in the whole trajectory the caller
passes (prefix included); index ``len(plan)`` is the end of the plan.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from enum import Enum
from itertools import combinations
from typing import Any

from oeg_ros.core.errors import PlannerError
from oeg_ros.core.features import Change, apply_changes, mentions
from oeg_ros.core.model import ActionSchema, Atom, Model, State, Step, atom_text, forced_states, objects_of_type
from oeg_ros.core.oracle import Oracle


class Status(str, Enum):
    """Whether an answer is proved: NOT_SURE when a planner call needed for it failed or ran out of time."""

    ANSWERED = "answered"
    NOT_SURE = "not_sure"


class Verdict(str, Enum):
    IMPOSSIBLE = "impossible"
    COSTLIER = "costlier"
    AS_GOOD = "as_good"
    CHEAPER = "cheaper"


# -- "Why?" -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Link:
    """A fact a step makes true and who needs it: a later step (``step``) or the goal (``step`` None)."""

    atom: Atom
    step: int | None

    def to_json(self, offset: int = 0) -> dict[str, Any]:
        """JSON form; ``offset`` turns trajectory indices into the caller's (the current plan's)."""
        if self.step is None:
            return {"atom": atom_text(self.atom), "goal": True}
        return {"atom": atom_text(self.atom), "step": self.step - offset}


class Causality:
    """The causal links of one plan in one model (the states and ground steps computed once)."""

    def __init__(self, model: Model, plan: Sequence[Step]) -> None:
        self.model, self.plan = model, tuple(plan)
        self.states = forced_states(model, self.plan)
        self._ground = [model.ground(s) for s in self.plan]

    def links(self, t: int) -> tuple[Link, ...]:
        """Return what step t is for: each fact it adds, with its consumers (docs/semantics.md, "Questions").

        A later step a_j consumes p when p is a precondition of a_j, true in
        the state before a_j, false before a_t, and no step between a_t and
        a_j adds p again (else that step is the one a_j relies on). The goal
        consumes every p that a_t adds, that is in G and true at the end, as
        the reference semantics words it (so a step that re-adds a goal fact
        also names the goal).
        """
        if t >= len(self.plan):
            return ()
        out: list[Link] = []
        add = self._ground[t].add
        for p in sorted(add - self.states[t]):
            for j in range(t + 1, len(self.plan)):
                g = self._ground[j]
                if p in g.pre and p in self.states[j]:
                    out.append(Link(p, j))
                if p in g.add:
                    break  # re-added: needs from here on are a_j's
        out.extend(Link(p, None) for p in sorted(add & self.model.goal & self.states[-1]))
        return tuple(sorted(out, key=lambda link: (link.step is None, link.step or 0, link.atom)))

    def chain(self, t: int, limit: int = 6) -> tuple[Link, ...]:
        """Follow step t's purpose towards a goal: each hop the earliest consumer, a goal as soon as one is met."""
        out: list[Link] = []
        here = t
        for _ in range(limit):
            links = self.links(here)
            if not links:
                break
            goal = next((link for link in links if link.step is None), None)
            nxt = goal or links[0]
            out.append(nxt)
            if nxt.step is None:
                break
            here = nxt.step
        return tuple(out)


# -- "Why not X?" ---------------------------------------------------------------------------


@dataclass(frozen=True)
class WhyNot:
    """The answer to "why not ``foil`` at step ``step``?" (docs/semantics.md, "Questions")."""

    step: int
    foil: Step
    status: Status
    verdict: Verdict | None  # None only when NOT_SURE before the verdict was proved
    robot_cost: int
    foil_cost: int | None  # None when impossible, when no plan starting with X reaches the goal, or unproved
    unmet: tuple[str, ...] = ()
    changes: tuple[Change, ...] = ()
    agrees: bool = False  # the person's model (M^H + E) already finds X impossible / the robot's choice better
    reason: str = ""  # why NOT_SURE

    @property
    def extra(self) -> int | None:
        return None if self.foil_cost is None else self.foil_cost - self.robot_cost

    def to_json(self, offset: int = 0) -> dict[str, Any]:
        return {
            "kind": "why_not",
            "step": self.step - offset,
            "foil": {"action": self.foil.action, "args": list(self.foil.args)},
            "status": self.status.value,
            "verdict": None if self.verdict is None else self.verdict.value,
            "robot_cost": self.robot_cost,
            "foil_cost": self.foil_cost,
            "unmet": list(self.unmet),
            "changes": [c.to_json() for c in self.changes],
        }


def unmet(model: Model, step: Step, state: State) -> tuple[str, ...]:
    """Return the conditions of ``step`` in ``model`` that fail in ``state``: ``(p …)`` false, ``(not (p …))`` true."""
    g = model.ground(step)
    missing = [atom_text(p) for p in sorted(g.pre - state)]
    return tuple(missing + [f"(not {atom_text(p)})" for p in sorted(g.neg_pre & state)])


class Contrast:
    """Answer "why not X?" for one plan: M^R's verdict, then the smallest untold differences for the person.

    ``relevant`` are the differences worth telling (the non-vacuous part of
    Δ); ``deadline`` (``time.monotonic()``) bounds every planner call the
    answer makes, and a call it cuts short makes the answer NOT_SURE.
    """

    def __init__(self, robot: Model, human: Model, plan: Sequence[Step], oracle: Oracle,
                 relevant: Sequence[Change], deadline: float | None = None) -> None:
        self.robot, self.human, self.plan = robot, human, tuple(plan)
        self.oracle, self.relevant, self.deadline = oracle, tuple(relevant), deadline
        self._models: dict[frozenset[Change], Model] = {}
        self._states: dict[int, list[State]] = {}

    def ask(self, t: int, foil: Step, told: Iterable[Change]) -> WhyNot:
        told = frozenset(told)
        s = self._state(self.robot, t)
        rest_cost = sum(self.robot.ground(a).cost for a in self.plan[t:])
        blocked = unmet(self.robot, foil, s)
        g = self.robot.ground(foil)
        if blocked or g.never:
            verdict, foil_cost = Verdict.IMPOSSIBLE, None
        else:
            try:
                after = self.oracle.h(self.robot, g.apply(s), deadline=self.deadline)
            except PlannerError as err:
                return WhyNot(t, foil, Status.NOT_SURE, None, rest_cost, None, reason=str(err))
            foil_cost = None if after.cost is None else g.cost + after.cost
            if foil_cost is None or foil_cost > rest_cost:
                verdict = Verdict.COSTLIER
            else:
                verdict = Verdict.AS_GOOD if foil_cost == rest_cost else Verdict.CHEAPER
        answer = WhyNot(t, foil, Status.ANSWERED, verdict, rest_cost, foil_cost, blocked)
        if verdict not in (Verdict.IMPOSSIBLE, Verdict.COSTLIER):
            return answer
        try:
            changes = self._smallest(t, foil, told, verdict)
        except PlannerError as err:
            return WhyNot(t, foil, Status.NOT_SURE, verdict, rest_cost, foil_cost, blocked, reason=str(err))
        return WhyNot(t, foil, Status.ANSWERED, verdict, rest_cost, foil_cost, blocked, changes, agrees=not changes)

    # -- the person's side ---------------------------------------------------------------------
    def _smallest(self, t: int, foil: Step, told: frozenset[Change], verdict: Verdict) -> tuple[Change, ...]:
        """Return a smallest set of untold differences after which M^H + E + it agrees (() when it already does).

        Candidates go by size, then prefer changes about the foil's own
        action, then the sorted JSON text (the project's tie order). The
        whole untold rest always qualifies: with it the human model acts as
        M^R, where the verdict was proved.
        """
        rest = [c for c in self.relevant if c not in told]
        for cand in _candidates(rest, foil.action):
            if self._agrees(self.model(told | cand), t, foil, verdict):
                return tuple(sorted(cand, key=lambda c: (not mentions(c, foil.action), c.key)))
        return tuple(rest)  # unreachable by the argument above; kept so that a bug says everything, not nothing

    def _agrees(self, model: Model, t: int, foil: Step, verdict: Verdict) -> bool:
        # Judged in the state s of M^R before step t, as the reference semantics says (not in the changed
        # human model's own forced state: an init difference alone is then never told by a why-not).
        s = self._state(self.robot, t)
        g = model.ground(foil)
        if verdict is Verdict.IMPOSSIBLE:
            return g.never or not g.applicable(s)
        # "The best plan from s starting with X costs more than the best one starting with a_t."
        if t >= len(self.plan):  # a_t is "report that I am done": free where the goal holds, else impossible
            mine: int | None = 0 if model.goal <= s else None
        else:
            mine = self._best_with(model, s, self.plan[t], hint=self.plan[t + 1:])
        if mine is None:
            return False
        theirs = self._best_with(model, s, foil)
        return theirs is None or theirs > mine

    def _best_with(self, model: Model, s: State, first: Step, hint: Sequence[Step] = ()) -> int | None:
        """Return c(first) + h*(first(s)) in ``model``, or None when first is inapplicable or leads nowhere."""
        g = model.ground(first)
        if g.never or not g.applicable(s):
            return None
        res = self.oracle.h(model, g.apply(s), hints=[hint] if hint else (), deadline=self.deadline)
        return None if res.cost is None else g.cost + res.cost

    def model(self, changes: frozenset[Change]) -> Model:
        if changes not in self._models:
            self._models[changes] = apply_changes(self.human, changes)
        return self._models[changes]

    def _state(self, model: Model, t: int) -> State:
        key = id(model)
        if key not in self._states:
            self._states[key] = forced_states(model, self.plan)
        return self._states[key][t]


def _candidates(pool: Sequence[Change], action: str) -> Iterator[frozenset[Change]]:
    for size in range(len(pool) + 1):
        combos = sorted(combinations(pool, size),
                        key=lambda cs: (sum(not mentions(c, action) for c in cs), sorted(c.key for c in cs)))
        for cs in combos:
            yield frozenset(cs)


def budget(seconds: float | None) -> float | None:
    """Return the deadline (``time.monotonic()``) of a question given ``seconds`` (None: no deadline)."""
    return None if seconds is None else time.monotonic() + seconds


# -- the foils a person would think of -------------------------------------------------------


def applicable_steps(model: Model, state: State, limit: int = 200) -> tuple[Step, ...]:
    """Return up to ``limit`` ground steps applicable in ``state`` under ``model``, sorted."""
    out: list[Step] = []
    for a in sorted(model.actions, key=lambda a: a.name):
        if not a.never:
            out.extend(_applicable(model, a, state, limit - len(out)))
    return tuple(sorted(out, key=lambda s: (s.action, s.args)))


def _applicable(model: Model, a: ActionSchema, state: State, limit: int) -> list[Step]:
    """Bind ``a``'s parameters one at a time, checking each condition as soon as its parameters are bound.

    The search only visits bindings that can still succeed: grounding the
    whole product of the parameters' objects would not scale.
    """
    names = [p for p, _ in a.params]
    domains = [objects_of_type(model, typ) for _, typ in a.params]
    due: list[list[tuple[Atom, bool]]] = [[] for _ in range(len(names) + 1)]  # (atom, must hold) by position
    for p, positive in [(p, True) for p in a.pre] + [(p, False) for p in a.neg_pre]:
        due[max((names.index(x) + 1 for x in p[1:] if x in names), default=0)].append((p, positive))
    out: list[Step] = []
    binding: dict[str, str] = {}

    def extend(k: int) -> None:
        for p, positive in due[k]:
            if ((p[0], *(binding.get(x, x) for x in p[1:])) in state) != positive:
                return
        if k == len(names):
            out.append(Step(a.name, tuple(binding[n] for n in names)))
            return
        for obj in domains[k]:
            if len(out) >= limit:
                return
            binding[names[k]] = obj
            extend(k + 1)
        binding.pop(names[k], None)

    extend(0)
    return out


# -- "Why?" and "What next?" as values --------------------------------------------------------


@dataclass(frozen=True)
class Why:
    """What step ``step`` is for (``links``), and the changes that made it explicable when it was explained."""

    step: int
    links: tuple[Link, ...]
    chain: tuple[Link, ...]
    changes: tuple[Change, ...] = ()

    def to_json(self, offset: int = 0) -> dict[str, Any]:
        return {"kind": "why", "step": self.step - offset, "enables": [link.to_json(offset) for link in self.links],
                "changes": [c.to_json() for c in self.changes]}


def why(model: Model, plan: Sequence[Step], t: int, changes: Sequence[Change] = ()) -> Why:
    causality = Causality(model, plan)
    return Why(t, causality.links(t), causality.chain(t), tuple(changes))


@dataclass(frozen=True)
class WhatNext:
    """Steps ``step``..n and the end (index n), each with whether it will be explained (None: not decided yet)."""

    step: int
    upcoming: tuple[tuple[int, bool | None], ...]

    def to_json(self, texts: Sequence[str], offset: int = 0) -> dict[str, Any]:
        """JSON form, with ``texts[i]`` the words of the i-th upcoming step."""
        return {"kind": "what_next", "step": self.step - offset,
                "steps": [{"index": j - offset, "text": text, "explained": e}
                          for (j, e), text in zip(self.upcoming, texts)]}
