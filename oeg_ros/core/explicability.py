"""Explicability of one step of the robot's plan in a human model (docs/semantics.md).

A step is explicable when it starts *some* optimal continuation of what the
human has seen (tie-robust, the default), or, in the paper-faithful ``plan``
mode, when the planner's own plan from there starts with it.

For a plan that is not optimal in M^R (another executor's satisficing
planner), a step is explicable when it wastes no more in the human's model
than it does in the robot's own (its *regret*, docs/semantics.md "Plans from other
executors"); for an optimal plan every robot regret is 0 and this is the
definition above.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from oeg_ros.core import compound
from oeg_ros.core.errors import ModelError, PlanError
from oeg_ros.core.model import GroundAction, Model, State, Step, forced_states, validate
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.proofs import after_step


class Mode(str, Enum):
    TIE_ROBUST = "tie-robust"
    PLAN = "plan"


MODES = tuple(m.value for m in Mode)  # the mode names every option and parameter accepts


class Judge:
    """Decide explicability of the steps of one robot plan, memoising per model.

    Step indices are 0-based; index ``len(plan)`` is the end of the plan
    ("after the last action"), explicable iff the goal of the model holds.
    """

    def __init__(
        self,
        oracle: Oracle,
        plan: Sequence[Step],
        mode: Mode = Mode.TIE_ROBUST,
        naive: bool = False,
        robot: Model | None = None,
    ) -> None:
        self.oracle = oracle
        # robot: M^R, whose own regret on each step the human may match. None
        # means the plan is known optimal in M^R (every robot regret is 0).
        self.regrets = Regrets(oracle, robot, plan) if robot is not None else None
        # naive: the definition read literally (two fresh h* per step, no
        # memo, no shortcuts) -- the baseline that `oeg bench --naive` measures.
        self.naive = naive
        self.plan = tuple(plan)
        self.mode = Mode(mode)
        self._states: dict[object, list[State]] = {}
        self._memo: dict[tuple[object, int], bool] = {}

    @property
    def n(self) -> int:
        return len(self.plan)

    def states(self, model: Model) -> list[State]:
        key = (model.actions, model.init)
        if key not in self._states:
            self._states[key] = forced_states(model, self.plan)
        return self._states[key]

    def explicable(self, model: Model, k: int) -> bool:
        if self.naive:
            return self._explicable(model, k)
        key = ((model.actions, model.init, model.goal), k)
        if key not in self._memo:
            self._memo[key] = self._explicable(model, k)
        return self._memo[key]

    def proved(self, model: Model, k: int) -> bool | None:
        """Return what a completed check of step ``k`` in ``model`` decided, without checking (None: never checked).

        A safe explanation under a deadline may rest only on checks already
        done (docs/deadlines.md); the memo holds exactly those.
        """
        return self._memo.get(((model.actions, model.init, model.goal), k))

    def first_inexplicable(self, model: Model, start: int = 0, stop: int | None = None) -> int | None:
        """Return the first step in ``start..stop`` (inclusive, default the end) not explicable."""
        last = self.n if stop is None else stop
        for k in range(start, last + 1):
            if not self.explicable(model, k):
                return k
        return None

    def _explicable(self, model: Model, k: int) -> bool:
        states = self.states(model)
        if k == self.n:
            return model.goal <= states[k]
        step = self.plan[k]
        ga = model.ground(step)
        if not ga.applicable(states[k]):
            return False
        if self.mode is Mode.PLAN:
            ret = self.oracle.returned_plan(model, states[k])
            return bool(ret.solvable and ret.plan and ret.plan[0] == step)
        # The human may find a_k as wasteful as M^R does, no more (0 for an optimal plan).
        slack = self.regret(k)
        lower = self._lower(model, states, k)
        if not self.naive and self._refuted(model, states, k, lower, slack):
            return False
        if (self.oracle.compound and not self.naive and not slack
                and compound.worth_it(self.oracle, model, states[k], states[k + 1], [self.plan[k:]], lower)):
            verdict = compound.explicable(self.oracle, model, states[k], step, self.plan[k + 1:])
            if verdict is not None:
                return verdict
        if self.oracle.greedy_refute and not self.naive and not slack and compound.refuted(
                self.oracle, model, self.plan, states, k, lower):
            return False
        here = self.oracle.h(model, states[k], hints=[self.plan[k:]], lower=lower)
        if not here.solvable:
            return False
        assert here.plan is not None and here.cost is not None
        if here.plan and here.plan[0] == step and not self.naive:
            # An optimal plan from s_k starts with a_k: its tail bounds h*(s_k+1).
            return True
        if not self.naive:
            nxt = self.oracle.bounds(model, states[k + 1], hints=[self.plan[k + 1 :]])
            if ga.cost + nxt.low > here.cost + slack:
                return False  # h*(s_k) is known now, and h*(s_k+1) is already too high
            if slack and ga.cost + nxt.high <= here.cost + slack:
                return True  # a known plan from s_k+1 keeps the regret within the robot's
        # h*(s_k) <= c(a_k) + h*(s_k+1): a plan from s_k+1 that meets this
        # bound proves a_k explicable with no planner call. Candidates: the
        # robot's own rest, and the optimal plan just found with a step of
        # the same ground effects as a_k taken out (the planner often returns
        # the same actions in another equally good order).
        hints = [self.plan[k + 1 :]]
        same = [i for i, s in enumerate(here.plan) if self._same_effect(model, s, ga)]
        hints += [here.plan[:i] + here.plan[i + 1 :] for i in same]
        if not self.naive and self.oracle.is_slow(model):
            # Only "is some plan from s_k+1 cheap enough?" matters here, not
            # h*(s_k+1) itself: a "yes" needs any such plan, which a greedy
            # search finds at once where the optimum took long to
            # prove on this model. (Where proofs are cheap, an optimal plan
            # serves the next steps better: it often starts with them.)
            return self.oracle.cheaper(model, states[k + 1], here.cost + slack - ga.cost + 1, hints=hints,
                                       lower=here.cost - ga.cost)
        after = self.oracle.h(model, states[k + 1], hints=hints, lower=here.cost - ga.cost)
        return after.solvable and after.cost is not None and ga.cost + after.cost <= here.cost + slack

    def regret(self, k: int) -> int:
        """Return regret_{M^R}(k), the robot's own waste on step k (0 when the plan is optimal)."""
        return 0 if self.regrets is None or k >= self.n else self.regrets.at(k)

    def _refuted(self, model: Model, states: list[State], k: int, lower: int, slack: int = 0) -> bool:
        """Tell whether known bounds already prove c(a_k) + h*(s_k+1) > h*(s_k).

        A candidate change that does not touch why the human finds a_k
        wasteful leaves the human's cheaper plan valid (an upper bound on
        h*(s_k)) and the relaxed model's h*(s_k+1) a lower bound: such
        candidates are rejected without a planner call.
        """
        low_next = self.oracle.bounds(model, states[k + 1]).low
        if low_next == math.inf:
            return True
        up_here = self.oracle.bounds(model, states[k], hints=[self.plan[k:]], lower=lower).high
        return model.ground(self.plan[k]).cost + low_next > up_here + slack

    @staticmethod
    def _same_effect(model: Model, step: Step, ga: GroundAction) -> bool:
        """Tell whether ``step`` does what ``ga`` does (same ground effects and cost), whatever its other arguments."""
        other = model.ground(step)
        return other.add == ga.add and other.delete == ga.delete and other.cost == ga.cost

    def _lower(self, model: Model, states: list[State], k: int) -> int:
        """Return h*(s_k-1) - c(a_k-1) when a_k-1 is applicable and h*(s_k-1) is known, else 0."""
        if k == 0:
            return 0
        prev = self.oracle.peek(model, states[k - 1])
        ga = model.ground(self.plan[k - 1])
        if prev is None or not ga.applicable(states[k - 1]):
            return 0
        low = after_step(prev.proof, ga.cost).low
        return 0 if low == math.inf else int(low)

    def plan_within_regret(self, model: Model) -> bool:
        """Tell whether the robot plan is valid and optimal in ``model`` (mode-aware).

        For a plan that is not optimal in M^R: whether it is valid in
        ``model`` and wastes no more there than in M^R, i.e.
        cost_M(π) - h*_M(I) <= cost_R(π) - h*_R(I). Without cost differences
        this is docs/semantics.md's "h*_M(I) >= h*_{M^R}(I)"; written as a waste it
        also stays today's test for an optimal plan when costs differ.
        """
        v = validate(model, self.plan)
        if not v.valid:
            return False
        if self.mode is Mode.PLAN:
            ret = self.oracle.returned_plan(model, model.init)
            return ret.solvable and ret.plan == self.plan
        waste = 0 if self.regrets is None else self.regrets.total
        if not self.naive and waste:
            low = self.oracle.bounds(model, model.init, hints=[self.plan]).low
            if v.cost - low <= waste:
                return True  # even the lower bound on h*_M(I) keeps the waste within M^R's
        if self.naive:
            best = self.oracle.h(model, model.init, hints=[self.plan])
            return best.solvable and best.cost is not None and v.cost - best.cost <= waste
        # Optimal enough unless some plan costs less than cost(π) - waste: a
        # greedy search refutes most candidates at once.
        return not self.oracle.cheaper(model, model.init, v.cost - waste, hints=[self.plan])


class Regrets:
    """regret_{M^R}(t) along the robot's own states, computed only when a step asks for it.

    The regrets telescope: they sum to cost(π) - h*_R(I). So when the plan is
    optimal (the usual case) no state but I is ever solved, and once the
    steps seen so far account for the whole gap every later regret is 0.
    """

    def __init__(self, oracle: Oracle, robot: Model, plan: Sequence[Step]) -> None:
        self.oracle, self.robot, self.plan = oracle, robot, tuple(plan)
        self._states: list[State] | None = None
        self._h: dict[int, int] = {}
        self._at: list[int] = []
        self._total: int | None = None

    @property
    def total(self) -> int:
        """cost(π) - h*_R(I), asked of the oracle the first time a step needs it."""
        if self._total is None:
            self._total = plan_quality(self.oracle, self.robot, self.plan).gap
        return self._total

    def _hstar(self, k: int) -> int:
        if k not in self._h:
            if self._states is None:
                self._states = forced_states(self.robot, self.plan)
            res = self.oracle.h(self.robot, self._states[k], hints=[self.plan[k:]])
            if not res.solvable or res.cost is None:
                raise PlanError(f"robot plan is invalid in M^R: no plan to the goal after step {k}")
            self._h[k] = res.cost
        return self._h[k]

    def at(self, k: int) -> int:
        while len(self._at) <= k:
            t = len(self._at)
            if sum(self._at) >= self.total:
                self._at.append(0)
                continue
            cost = self.robot.ground(self.plan[t]).cost
            self._at.append(cost + self._hstar(t + 1) - self._hstar(t))
        return self._at[k]


@dataclass(frozen=True)
class Quality:
    """How a valid robot plan compares with the optimum of M^R."""

    cost: int
    optimal_cost: int

    @property
    def gap(self) -> int:
        return self.cost - self.optimal_cost

    @property
    def optimal(self) -> bool:
        return self.gap == 0

    def to_json(self) -> dict[str, object]:
        return {"plan_cost": self.cost, "optimal_cost": self.optimal_cost, "optimal": self.optimal,
                "cost_gap": self.gap}


def plan_quality(oracle: Oracle, robot: Model, plan: Sequence[Step]) -> Quality:
    """Return the plan's cost and M^R's optimum; raise PlanError unless the plan is valid in M^R."""
    v = validate(robot, plan)
    if v.failed_step is not None:
        missing = " ".join("(" + " ".join(a) + ")" for a in sorted(v.missing))
        raise PlanError(
            f"robot plan is invalid in M^R: step {v.failed_step} {plan[v.failed_step].text()} "
            f"needs {missing}"
        )
    if not v.goal_reached:
        raise PlanError("robot plan is invalid in M^R: it does not reach the goal")
    best = oracle.h(robot, robot.init, hints=[plan])
    if not best.solvable or best.cost is None:
        raise ModelError("the robot model M^R has no plan to its goal (unsolvable)")
    return Quality(v.cost, best.cost)


def check_robot_plan(oracle: Oracle, robot: Model, plan: Sequence[Step], allow_suboptimal: bool = False) -> int:
    """Return the plan's cost; raise PlanError unless it is valid (and, unless allowed, optimal) in M^R."""
    q = plan_quality(oracle, robot, plan)
    if not q.optimal and not allow_suboptimal:
        raise PlanError(
            f"robot plan is not optimal in M^R: it costs {q.cost}, the optimal cost is {q.optimal_cost} "
            "(--allow-suboptimal explains it anyway)"
        )
    return q.cost
