"""Which plan a node is following: one executor run, its current plan, the plans it replaced.

Topics are open to every node on the domain, so the explainer and the mock
human each decide whom they follow instead of adopting whatever arrives:

* **One run at a time.** A plan_id is ``<run>-<seq>`` (the executor picks a
  fresh run id at start and counts its plans). A tracker follows the run it
  is told to (``follow="<run>"``), or else the run of the first plan it
  adopts; a plan of another run is a :class:`ForeignMessage`, counted and
  ignored. ``follow="*"`` lets the latest plan of any run take over, for an
  operator who restarts the executor under a running explainer.
* **Old plans stay old.** Within the run, a plan whose sequence number is
  below the current one is stale; ids that are not ``<run>-<seq>`` (another
  executor's naming; together they count as one run) are remembered
  when retired, in a bounded set.
* **Bounded.** Every per-plan structure the tracker keeps has a limit; what
  falls out is counted in :attr:`PlanTracker.evicted`, which the nodes
  publish on /diagnostics.

The explainer's :class:`~oeg_ros.protocol.session.Session` and the mock
human's :class:`~oeg_ros.human.observer.Observer` each hold one tracker.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

from oeg_ros.protocol.messages import DuplicateMessage, ForeignMessage, MessageError, OutOfTurnMessage, StaleMessage

ANY_RUN = "*"
RETIRED_LIMIT = 256
"""Plan ids remembered as retired (only ids outside the ``<run>-<seq>`` scheme need it)."""


@dataclass(frozen=True)
class PlanRef:
    """A plan_id split into its executor run and sequence number (None if not ``<run>-<seq>``)."""

    run: str
    seq: int | None

    @classmethod
    def parse(cls, plan_id: str) -> PlanRef:
        run, sep, seq = plan_id.rpartition("-")
        if sep and run and seq.isdigit():
            return cls(run, int(seq))
        return cls("", None)  # ids outside the scheme count as one run of their own


def run_of(plan_id: str) -> str:
    return PlanRef.parse(plan_id).run


def is_older(plan_id: str, than: str | None) -> bool:
    """Tell whether ``plan_id`` is an earlier plan of the same executor run as ``than``."""
    if than is None:
        return False
    a, b = PlanRef.parse(plan_id), PlanRef.parse(than)
    return a.run == b.run and a.seq is not None and b.seq is not None and a.seq < b.seq


class PlanTracker:
    """The followed run, the current plan and the retired ones, for one node."""

    def __init__(self, follow: str = "", retired_limit: int = RETIRED_LIMIT) -> None:
        self.any_run = follow == ANY_RUN
        self.run: str | None = None if follow in ("", ANY_RUN) else follow
        self.current: str | None = None
        self._retired: OrderedDict[str, None] = OrderedDict()
        self._limit = retired_limit
        self.evicted = 0

    def follows(self, plan_id: str) -> bool:
        """Tell whether ``plan_id`` belongs to the run followed (any run before the first plan)."""
        return self.any_run or self.run is None or run_of(plan_id) == self.run

    def is_stale(self, plan_id: str) -> bool:
        """Tell whether ``plan_id`` names a plan that was replaced (retired, or older in its run)."""
        return plan_id in self._retired or is_older(plan_id, self.current)

    def check_new(self, plan_id: str) -> None:
        """Raise unless ``plan_id`` could become the current plan: not current, not foreign, not stale."""
        if plan_id == self.current:
            raise DuplicateMessage(f"plan {plan_id} is already the current plan")
        self.check_followed(plan_id)
        if self.is_stale(plan_id):
            raise StaleMessage(f"plan {plan_id} was replaced already")

    def check_followed(self, plan_id: str) -> None:
        if not self.follows(plan_id):
            raise ForeignMessage(f"plan {plan_id} is of executor run {run_of(plan_id)!r}; "
                                 f"following run {self.run!r} (parameter follow_run)")

    def adopt(self, plan_id: str) -> None:
        """Make ``plan_id`` the current plan; the one it replaces is retired."""
        self.check_new(plan_id)
        if self.current is not None:
            self.retire(self.current)
        self.current = plan_id
        if self.run is None and not self.any_run:
            self.run = run_of(plan_id)

    def retire(self, plan_id: str) -> None:
        """Remember ``plan_id`` as replaced; the oldest memory goes when the set is full (counted)."""
        self._retired[plan_id] = None
        self._retired.move_to_end(plan_id)
        while len(self._retired) > self._limit:
            self._retired.popitem(last=False)
            self.evicted += 1

    def check_current(self, plan_id: str) -> None:
        """Raise unless ``plan_id`` is the current plan (ForeignMessage for another run, else StaleMessage)."""
        if plan_id == self.current:
            return
        self.check_followed(plan_id)
        what = "an old" if self.is_stale(plan_id) else "an unknown"
        raise StaleMessage(f"message for {what} plan {plan_id} (current: {self.current})")


def check_turn(what: str, plan_id: str, index: int, steps: int, done: set[int]) -> None:
    """Raise unless ``what`` (a PENDING, an EXECUTING) for step ``index`` is the one that comes next.

    ``done`` holds the steps of the current plan handled already. Only the
    step after the last of them is in turn; while ``done`` is empty any step
    is (a node that joins mid-plan, e.g. a restarted explainer, starts where
    the executor is).
    """
    if not 0 <= index <= steps:
        raise MessageError(f"step {index} is beyond the end of plan {plan_id} ({steps} steps)")
    if index in done:
        raise DuplicateMessage(f"{what} for step {index} of plan {plan_id}, which was handled already")
    nxt = max(done) + 1 if done else index
    if index != nxt:
        raise OutOfTurnMessage(f"{what} for step {index} of plan {plan_id}, but step {nxt} comes next")
