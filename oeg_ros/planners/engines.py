"""Optimal planner calls without unified-planning: a SAS+ task on stdin, a portfolio of searches.

Why: a call through UP pays for PDDL writing, the driver's start and the
Python translator before any search, and most of the oracle's calls are on
states along one plan in one model. Here the model is ground in Python
(:mod:`oeg_ros.planners.sas`) and handed to the search binary that up-symk
ships; SymK's binary also contains Fast Downward's A* and heuristics.

Which search proves h* fastest depends on the model: bidirectional
symbolic search on some, forward symbolic search or A*/LM-cut where it
stalls, and A*/LM-cut on small tasks, where a symbolic search spends longer
allocating its BDD tables than A* needs (figures: docs/bench/tuning.md).
So every call runs :data:`PORTFOLIO`, two searches at a time on
a 2-core machine (A* hands its core to forward search after
:data:`HANDOVER_S`), each search in its own process group; the first proof
wins and the others are killed. Every configuration is complete
(:attr:`oeg_ros.planners.portfolio.Search.complete`), so whichever wins, what
it proves holds; a plan counts only when it is valid in the model and costs
what the search says. A plan the caller already knows becomes the symbolic
searches' bound: they then only have to prove that nothing is cheaper; a
greedy scout (:data:`oeg_ros.planners.portfolio.SCOUT`) tightens that bound
while the translator runs. The processes themselves are run by
:mod:`oeg_ros.planners.portfolio`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

from oeg_ros.core import proofs
from oeg_ros.core.model import Model, State, validate
from oeg_ros.core.proofs import Backend, Claim, Incumbent, PlanResult, Proof, Status
from oeg_ros.planners.portfolio import PORTFOLIO, SCOUT, SCOUT_S, Outcome, Search, run_portfolio, search_bin_dir
from oeg_ros.planners.sas import TooLarge, ground_task, to_pddl, to_sas

# A*/LM-cut wins the small calls at once; forward symbolic search wins only
# where bidirectional search stalls. A third search would take a third of
# each core of a 2-core machine from the other two, so after HANDOVER_S A*
# hands its core over to forward search. Shorter loses calls A* would have
# won; longer starves the hard calls (the figures: docs/bench/tuning.md).
HANDOVER_S = 2.0
DEFAULT_DELAYS = {"sym-fw": HANDOVER_S}
DEFAULT_STOPS = {"astar-lmcut-ss": HANDOVER_S}
# After a call on a model took longer than this, the search that won it
# starts alone on that model's next calls (see DirectBackend._schedule):
# lower lets one noisy call fix a schedule, higher keeps hard models sharing cores.
LEARN_AFTER_S = 5.0
MAX_LEARNED = 4096


class DirectBackend:
    """The oracle's backend: ground in Python, run the portfolio, check the plan.

    Anything the direct path does not handle (no search binary, a task over
    the grounding limit, a failed or implausible answer) goes to
    ``fallback``, the unified-planning engine, so the answer never depends on
    this path being complete.
    """

    def __init__(self, fallback: Backend, searches: Sequence[Search] = PORTFOLIO, limit: int = 200_000,
                 scout: bool = True) -> None:
        self.fallback = fallback
        self.searches = tuple(searches)
        self._names = {s.name for s in self.searches}
        self.scout = scout
        self.limit = limit
        self.bin_dir = search_bin_dir()
        self.fallbacks = 0
        self.wins: dict[str, int] = {}
        self._lock = threading.Lock()
        self._learned: dict[tuple[object, ...], tuple[str, float]] = {}

    def _schedule(self, key: tuple[object, ...]) -> tuple[dict[str, float], dict[str, float]]:
        """Return when each search starts and stops, chosen per model from what was measured on it.

        Calls on one model are alike (states along one plan), so after a
        hard call the search that proved it starts alone, and the others
        join only once this call has run as long as that one did (and none
        is stopped): a 2-core machine then gives the winner a whole core.
        """
        with self._lock:
            won = self._learned.get(key)
        if won is None:
            return dict(DEFAULT_DELAYS), dict(DEFAULT_STOPS)
        name, secs = won
        return {s.name: 0.0 if s.name == name else secs for s in self.searches}, {}

    def _learn(self, key: tuple[object, ...], name: str, secs: float) -> None:
        with self._lock:
            self.wins[name] = self.wins.get(name, 0) + 1
            if secs >= LEARN_AFTER_S:
                if len(self._learned) >= MAX_LEARNED:
                    self._learned.clear()
                self._learned[key] = (name, secs)

    def version(self) -> str:
        def when(s: Search) -> str:
            if s.name in DEFAULT_DELAYS:
                return f" (after {DEFAULT_DELAYS[s.name]:g} s)"
            return f" (for {DEFAULT_STOPS[s.name]:g} s)" if s.name in DEFAULT_STOPS else ""

        names = ", ".join(s.config + when(s) for s in self.searches)
        scout = f"; scout {SCOUT.config} for {SCOUT_S:g} s" if self.scout else ""
        return f"portfolio {names}{scout} (up-symk search binary)"

    takes_incumbent = True  # takes an incumbent, and answers below() (see oeg_ros.core.proofs.Backend)

    def __call__(self, model: Model, state: State, timeout: float, incumbent: Incumbent | None = None) -> PlanResult:
        """Return an optimal plan from ``state`` (or UNSOLVABLE); ``incumbent``: a valid plan and its cost."""
        start = time.monotonic()
        out = self._run(model, state, timeout, None if incumbent is None else incumbent[0], below=False)
        if isinstance(out, PlanResult):
            return out
        if out.failure is Status.TIMEOUT:
            return PlanResult(Status.TIMEOUT, message=f"planner portfolio {out.why}")
        proof = self._checked(model, state, out)
        message = out.why
        if proof is not None and incumbent is not None:
            if proof.low > incumbent[0]:
                proof = None  # "nothing as cheap as a valid plan": the encoding and the model disagree
            else:
                # Validated by the caller: with "nothing cheaper" it is optimal.
                met = proof & proofs.upper(incumbent[0], incumbent[1])
                if met.exact and met.plan is incumbent[1] and proof.plan is None:
                    message = f"{message} (bound {incumbent[0]})"
                    check = validate(model, incumbent[1], state)
                    if not (check.valid and check.cost == incumbent[0]):
                        met = proofs.NOTHING  # the caller's plan is not what it said: no answer from it
                proof = met
        exact = None if proof is None else proof.answer(message)
        return exact if exact is not None else self._fall_back(model, state, timeout, start)

    def below(self, model: Model, state: State, timeout: float, bound: int) -> PlanResult:
        """Tell whether some plan from ``state`` costs less than ``bound``: a BOUNDED (or exact) answer.

        The answer's proof either holds a plan cheaper than ``bound`` (found
        by any search, the greedy scout's too: an upper bound only), or
        proves that nothing costs less (a complete search given the bound,
        or an optimal plan that costs ``bound`` or more). The scout answers
        most "yes" cases at once; a "no" needs the proof.
        """
        start = time.monotonic()
        out = self._run(model, state, timeout, bound, below=True)
        if isinstance(out, PlanResult):
            return out
        if out.failure is Status.TIMEOUT:
            return PlanResult(Status.TIMEOUT, message=f"planner portfolio {out.why}")
        proof = self._checked(model, state, out)
        if proof is not None and (proof.high < bound or proof.low >= bound):
            return proof.answer(out.why) or PlanResult(Status.BOUNDED, message=out.why, bounds=proof)
        return self._fall_back(model, state, timeout, start)  # an optimal plan decides it instead

    @staticmethod
    def _checked(model: Model, state: State, out: Outcome) -> Proof | None:
        """Return the outcome's proof about (model, state), or None when its plan is not what the search says.

        The plan must be valid in the model and cost what its plan file
        states (the cost the search optimised): otherwise the encoding and
        the model disagree, and nothing from this run is an answer.
        """
        proof = out.proof
        if out.failure is not None or proof.claim is Claim.NOTHING:
            return None
        if proof.plan is not None:
            check = validate(model, proof.plan, state)
            if not check.valid or check.cost != proof.high:
                return None
        return Proof(proof.low, proof.high, proof.plan, proof.by, model, state)

    def _run(self, model: Model, state: State, timeout: float, bound: int | None, below: bool) -> Outcome | PlanResult:
        """Run the portfolio on (model, state); a PlanResult when no search had to run (or could)."""
        start = time.monotonic()
        if model.goal <= state:
            return PlanResult(Status.SOLVED, 0, ())
        if self.bin_dir is None:
            return self._fall_back(model, state, timeout, start)
        try:
            task = ground_task(model, state, self.limit)
        except TooLarge:
            return self._fall_back(model, state, timeout, start)
        if task.unsolvable:
            return PlanResult(Status.UNSOLVABLE)
        pddl = to_pddl(model, state) if any(s.translated for s in self.searches) else None
        key = (model.actions, model.goal)
        delays, stops = self._schedule(key)
        out = run_portfolio(to_sas(task), pddl, self.searches, timeout, self.bin_dir, delays, bound, stops,
                            scout=SCOUT if self.scout else None, below=below)
        if out.failure is None and out.winner in self._names:
            self._learn(key, out.winner, time.monotonic() - start - out.began)
        return out

    def _fall_back(self, model: Model, state: State, timeout: float, start: float) -> PlanResult:
        self.fallbacks += 1
        left = timeout - (time.monotonic() - start)
        if left <= 0:
            return PlanResult(Status.TIMEOUT, message=f"planner timed out after {timeout:g} s")
        return self.fallback(model, state, left)
