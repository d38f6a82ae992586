"""One search for a step's two questions (core/compound.py): same verdicts as the definition, fewer searches.

Both ways are checked against the definition on every model between M^H and M^R: the marked task, and the
refutation by one bounded search below a greedy shortcut.
"""

from __future__ import annotations

from itertools import combinations
from typing import Any

import pytest
from conftest import explicable_by_definition, reference_backend

from oeg_ros.core import compound
from oeg_ros.core.explicability import Judge
from oeg_ros.core.features import apply_changes, delta
from oeg_ros.core.model import Step, forced_states
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.proofs import PlanResult, Status, lower

SCENARIOS = ["keys", "shortcut", "tie-ab", "tie-ba", "travel", "unsolvable", "end-goal", "detour"]


class Counting:
    """The reference search, counting the calls on marked tasks and on plain ones; ``below`` as DirectBackend's."""

    def __init__(self) -> None:
        self.marked = self.plain = self.below_calls = 0

    def below(self, model: Any, state: Any, timeout: float, bound: int) -> Any:
        """SOLVED with a plan cheaper than ``bound``, else a proved lower bound (the contract of Backend.below)."""
        self.below_calls += 1
        res = reference_backend(model, state, timeout)
        return res if res.cost is not None and res.cost < bound else PlanResult(Status.BOUNDED,
                                                                               bounds=lower(bound, "reference"))

    def __call__(self, model: Any, state: Any, timeout: float = 0.0) -> Any:
        if compound.COPY in model.action_map:
            self.marked += 1
        else:
            self.plain += 1
        return reference_backend(model, state, timeout)


def plan_of(pair: Any) -> tuple[Step, ...]:
    if pair.plan is not None:
        return tuple(pair.plan)
    res = reference_backend(pair.robot, pair.robot.init)
    assert res.plan is not None
    return tuple(res.plan)


@pytest.mark.parametrize("greedy", [False, True])
@pytest.mark.parametrize("name", SCENARIOS)
def test_the_marked_search_gives_the_definition_s_verdict_on_every_model_between(scenario: Any, name: str,
                                                                                 greedy: bool) -> None:
    pair = scenario(name)
    plan = plan_of(pair)
    optimal = pair.name != "detour"  # the detour plan is not optimal in M^R: the judge then needs M^R's regrets
    d = delta(pair.robot, pair.human)
    backend = Counting()
    oracle = Oracle(backend, timeout=5.0, compound=not greedy, greedy_refute=greedy)
    judge = Judge(oracle, plan, robot=None if optimal else pair.robot)
    for size in range(len(d) + 1):
        for cs in combinations(d, size):
            model = apply_changes(pair.human, cs)
            for k in range(len(plan) + 1):
                want = explicable_by_definition(model, plan, k, None if optimal else pair.robot)
                assert judge.explicable(model, k) == want, (name, [c.key for c in cs], k)
    if name == "keys":
        # The one-search path was taken (elsewhere the bounds often settle first).
        assert (backend.below_calls if greedy else backend.marked) > 0


def test_a_step_that_starts_an_optimal_plan_gives_an_odd_optimum_and_one_that_does_not_an_even_one(
    scenario: Any
) -> None:
    pair = scenario("keys")
    plan = plan_of(pair)
    states = forced_states(pair.human, plan)
    for k, step in enumerate(plan):
        ga = pair.human.ground(step)
        if not ga.applicable(states[k]):
            continue
        m2 = compound.marked(pair.human, ga)
        got = reference_backend(m2, states[k] | {compound.FIRST})
        assert got.cost is not None
        h_here = reference_backend(pair.human, states[k]).cost
        assert (got.cost + 1) // 2 == h_here  # h*(s_k), either way
        assert bool(got.cost % 2) == explicable_by_definition(pair.human, plan, k)


def test_what_one_marked_search_proves_answers_the_next_step_without_a_search(scenario: Any) -> None:
    pair = scenario("keys")
    plan = plan_of(pair)
    backend = Counting()
    oracle = Oracle(backend, timeout=5.0, compound=True)
    judge = Judge(oracle, plan)
    assert judge.explicable(pair.robot, 0)
    before = backend.marked + backend.plain
    # h*(s_1) came with the marked plan's rest: the robot's rest meets it, so step 1 needs no search.
    assert judge.explicable(pair.robot, 1) and backend.marked + backend.plain == before
