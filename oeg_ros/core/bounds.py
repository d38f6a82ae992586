"""Bounds on h*(M, s) from what the cache knows, so that a planner call can be skipped.

Why: most queries of a strategy are on models between M^H and M^R that
differ from an already answered one by a change or two, from states along
one plan. Two facts bound the answer without a call:

* lower: a model M0 that *relaxes* M (fewer preconditions and deletes, more
  adds, fewer goals, no dearer actions), from a superset state s0 ⊇ s, has
  h*_M0(s0) <= h*_M(s); and M0 unsolvable from s0 means M unsolvable from s.
  This holds for STRIPS models without negative preconditions only. With a
  ``(not p)`` in either model a larger state can be dearer (p may block the
  cheap way), so a lower bound then comes only from M itself at s itself;
* upper: a plan valid in M from s (a hint such as the rest of the robot's
  plan, or a plan known to start in s) costs at least h*_M(s).

Both come back as one :class:`oeg_ros.core.proofs.Proof`; when they meet,
h* is known. Both scans run under the cache's lock.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from oeg_ros.core.cache import PlanCache, model_key
from oeg_ros.core.model import Model, State, Step, repair, validate
from oeg_ros.core.proofs import NOTHING, Proof, lower, upper

CACHE = "cache"  # the ``by`` of every proof derived here


def relaxes(m0: Model, m: Model) -> bool:
    """Tell whether every plan of ``m`` from s is a plan of ``m0`` from any s0 ⊇ s, no dearer.

    Actions are paired by name: a human domain may list them in another
    order than the robot's. An action of ``m`` that ``m0`` lacks (or declares
    with other parameters) makes ``m0`` no relaxation. Under negation only
    ``m`` itself qualifies, and then only from s itself (see :class:`Bounds`).
    """
    if m0.uses_negation or m.uses_negation:
        return model_key(m0) == model_key(m)
    if not m0.goal <= m.goal:
        return False
    relaxed = m0.action_map
    for a in m.actions:
        a0 = relaxed.get(a.name)
        if a0 is None or a0.params != a.params:
            return False
        if a0.never and not a.never:
            return False  # a durative action m0 can never run is no relaxation of one m can
        if not (a0.pre <= a.pre and a0.add >= a.add and a0.cost <= a.cost):
            return False
        # A delete the action adds back changes nothing (deletes first, then adds).
        if not (a0.delete - a0.add) <= (a.delete - a.add):
            return False
    return True


class Bounds:
    """What a :class:`PlanCache` proves about h*(M, s); memoises ``relaxes`` per id pair."""

    def __init__(self, cache: PlanCache) -> None:
        self.cache = cache
        self._relax: dict[tuple[int, int], bool] = {}

    def of(
        self, model: Model, mid: int, state: State, hints: Iterable[Sequence[Step]], given: Proof = NOTHING
    ) -> Proof:
        """Return the bounds on h*(model, state) that the cache and ``hints`` prove, with ``given`` (the caller's).

        An exact answer comes back when the two sides meet (``low`` ∞: no plan).
        """
        # With negation only M's own answers at this very state bound it (see above).
        same_state_only = model.uses_negation
        with self.cache.lock:
            low: float = given.low
            for k0, entries in self.cache.entries():
                if not self._relaxes(k0, mid, model):
                    continue
                for s0, c0 in entries:
                    if s0 == state or (s0 > state and not same_state_only):
                        if c0 is None:
                            return lower(math.inf, CACHE)
                        low = max(low, c0)
            candidates = (*map(tuple, hints), *self.cache.plans_at(state))
        proof = given & lower(low, CACHE)
        best = self._cheapest(model, state, candidates)
        if best is not None:
            proof &= upper(best[0], best[1])
        # Derived, not proved by a call: "cache" marks it (and its exact answer) so.
        return Proof(proof.low, proof.high, proof.plan, CACHE, model, state)

    def _relaxes(self, k0: int, k: int, model: Model) -> bool:
        rk = (k0, k)
        ok = self._relax.get(rk)
        if ok is None:
            # relaxes() itself admits, under negation, only the model itself.
            ok = self._relax[rk] = relaxes(self.cache.model(k0), model)
        return ok

    @staticmethod
    def _cheapest(model: Model, state: State, plans: Iterable[tuple[Step, ...]]) -> tuple[int, tuple[Step, ...]] | None:
        best: tuple[int, tuple[Step, ...]] | None = None
        for plan in plans:
            v = validate(model, plan, state)
            if not v.valid and v.failed_step is not None:
                # A plan of a more permissive model often fails only for an
                # argument the effects do not depend on: reground it.
                fixed = repair(model, plan, state)
                if fixed is not None:
                    plan, v = fixed, validate(model, fixed, state)
            if v.valid and (best is None or v.cost < best[0]):
                best = (v.cost, plan)
        return best
