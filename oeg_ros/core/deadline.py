"""A safe explanation for a step whose check did not finish in time (docs/deadlines.md).

Why: the robot must not stand still for ever while a proof runs. When the
explainer has to clear step t before its check is decided, SEMANTICS.md
("Deadlines: a safe explanation") allows any untold set E_safe after which
a_t is explicable *without the missing proof*. Two kinds qualify here:

* a set S for which a check that already *completed* proved a_t explicable
  in M^H + E_{t-1} + S (the judge's memo holds only completed checks, so
  reading it never asks the planner and never trusts a search cut short);
* every untold relevant difference: afterwards the human model agrees with
  M^R on every transition that matters, where a_t is explicable by
  construction (π* is optimal there, or has the robot's own regrets).

The smallest proved set wins (ties as in docs/semantics.md); without one,
all that remain are given. Pure function of what the reconciler holds, so
the session calls it under its lock, in any thread, without a planner call.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from oeg_ros.core.features import Change, mentions
from oeg_ros.core.strategies import Reconciler, sort_changes


@dataclass(frozen=True)
class Safe:
    """The changes to give under a deadline, and whether a completed check proved exactly them (else: all left)."""

    changes: tuple[Change, ...]
    proved: bool


def safe_changes(rec: Reconciler, known: Iterable[Change], k: int) -> Safe:
    """Return a safe explanation for step ``k`` (0-based, of ``rec.plan``) given what the human knows.

    ``known`` is E_{t-1} (everything told or learned so far). The result
    never repeats a known change and only ever holds relevant differences.
    """
    told = frozenset(known)
    action = rec.plan[k].action if k < len(rec.plan) else None
    rest = frozenset(c for c in rec.relevant if c not in told)
    best: tuple[tuple[int, int, list[str]], frozenset[Change]] | None = None
    for changes, model in rec.models():
        if not told <= changes:
            continue
        extra = changes - told
        if not extra <= rest or rec.judge.proved(model, k) is not True:
            continue
        key = (len(extra), sum(not mentions(c, action) for c in extra), sorted(c.key for c in extra))
        if best is None or key < best[0]:
            best = (key, extra)
    if best is not None and len(best[1]) < len(rest):
        return Safe(sort_changes(best[1], action), True)
    return Safe(sort_changes(rest, action), False)
