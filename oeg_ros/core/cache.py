"""Every h*(M, s) known so far, keyed by an interned model id and the state.

Why a cache of its own: one planner call pays for a process start before
any search, and the strategies ask the same (model, state) many times
(every candidate explanation re-judges the same steps). Why interning: the
key of a model, its (actions, goal), is a large tuple that is expensive to
hash; it is hashed once per query to find a small integer id, and the id is
what the tables are keyed by.

What is stored, and why it is sound:

* exact answers: an optimal plan from s is the answer for (M, s), and every
  suffix of it is an optimal plan from the state it starts in;
* ``entries``: per model, the (state, cost) pairs of real answers and of
  proved lower bounds, which :mod:`oeg_ros.core.bounds` scans for lower
  bounds only (on this model and on the models it relaxes);
* ``plans_at``: the plans known to start in a state, which any model may
  try as an upper bound;
* the planner's own returned plans, kept apart: in the paper-faithful mode
  the plan itself, not its cost, is the answer.

Thread-safety: one re-entrant lock guards every table. Interning takes it
too, so two threads that meet two new models at once give them two ids; a
caller that reads and then writes (look up, derive, record) holds
:attr:`PlanCache.lock` around the whole sequence.
"""

from __future__ import annotations

import threading
from collections.abc import ItemsView

from oeg_ros.core.model import ActionSchema, Atom, Model, State, Step
from oeg_ros.core.proofs import PlanResult, Status

ModelKey = tuple[tuple[ActionSchema, ...], frozenset[Atom]]
Key = tuple[int, State]


def model_key(model: Model) -> ModelKey:
    """Return what h*(M, s) depends on: the actions and the goal (the state is given)."""
    return model.actions, model.goal


class PlanCache:
    """Known answers by (model id, state); thread-safe through :attr:`lock`."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self._ids: dict[ModelKey, int] = {}
        self._models: dict[int, Model] = {}
        self._exact: dict[Key, PlanResult] = {}
        self._returned: dict[Key, PlanResult] = {}
        self._entries: dict[int, list[tuple[State, int | None]]] = {}
        self._plans_at: dict[State, set[tuple[Step, ...]]] = {}

    # -- models -----------------------------------------------------------
    def intern(self, model: Model) -> int:
        """Return the id of ``model``'s key: equal keys share one id, different keys never do."""
        mkey = model_key(model)
        mid = self._ids.get(mkey)  # a plain read: an id, once published, never changes
        if mid is not None:
            return mid
        with self.lock:
            # Check again under the lock: another thread may have interned
            # the same key since, and the next id must be taken and published
            # in one step, or two new models could both get len(self._ids).
            mid = self._ids.get(mkey)
            if mid is None:
                mid = len(self._ids)
                self._models[mid] = model  # before the id is visible to the lock-free read
                self._ids[mkey] = mid
            return mid

    def model(self, mid: int) -> Model:
        """Return a model with id ``mid`` (the first one interned with that key)."""
        return self._models[mid]

    # -- lookups (hold the lock when several must agree) --------------------
    def exact(self, key: Key) -> PlanResult | None:
        with self.lock:
            return self._exact.get(key)

    def returned(self, key: Key) -> PlanResult | None:
        with self.lock:
            return self._returned.get(key)

    def entries(self) -> ItemsView[int, list[tuple[State, int | None]]]:
        """Return (model id, [(state, cost or None if unsolvable)]) for real answers; hold the lock."""
        return self._entries.items()

    def plans_at(self, state: State) -> set[tuple[Step, ...]]:
        """Return the plans known to start in ``state`` (for any model); hold the lock."""
        return self._plans_at.get(state, set())

    # -- recording ----------------------------------------------------------
    def add_plan(self, state: State, plan: tuple[Step, ...]) -> None:
        """Keep a plan known to be valid from ``state`` (not known optimal): an upper bound to try later."""
        with self.lock:
            self._plans_at.setdefault(state, set()).add(plan)

    def at_least(self, key: Key, cost: int) -> None:
        """Keep a proved lower bound h* >= ``cost`` for ``key``; entries are only ever read as lower bounds."""
        with self.lock:
            self._entries.setdefault(key[0], []).append((key[1], cost))

    def record(self, key: Key, model: Model, res: PlanResult, returned: bool = False) -> None:
        """Store ``res`` for ``key`` and what it implies for the states along its plan."""
        mid, state = key
        with self.lock:
            if returned:
                self._returned[key] = res
            entries = self._entries.setdefault(mid, [])
            if res.status is Status.UNSOLVABLE:
                self._exact[key] = res
                entries.append((state, None))
                return
            assert res.plan is not None and res.cost is not None
            self._plans_at.setdefault(state, set()).add(res.plan)
            # Every suffix of an optimal plan is optimal from the state it
            # starts in. A derived answer's suffixes go to the exact cache
            # only: the entries scanned for lower bounds would grow with
            # every model of the lattice.
            s, cost = state, res.cost
            for i in range(len(res.plan) + 1):
                k = (mid, s)
                known = self._exact.get(k)
                if known is None or known.derived:
                    self._exact[k] = PlanResult(Status.SOLVED, cost, res.plan[i:], derived=res.derived or i > 0)
                if not res.derived or i == 0:
                    entries.append((s, cost))
                if i < len(res.plan):
                    ga = model.ground(res.plan[i])
                    s, cost = ga.apply(s), cost - ga.cost
