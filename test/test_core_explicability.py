"""Explicability of one step, tie-robust with the prefix forced (docs/semantics.md), judged with the real planner."""

from __future__ import annotations

from typing import Any

import pytest
from conftest import STRATEGIES, assert_no_repeated_queries, check_run, recorded_oracle, show, shown

from oeg_ros.core.explicability import Judge
from oeg_ros.core.features import apply_changes, delta, is_vacuous
from oeg_ros.core.model import Step, forced_states, validate
from oeg_ros.core.strategies import Reconciler


@pytest.mark.parametrize("name", ["tie-ab", "tie-ba"])
def test_tie_of_two_equally_cheap_orders_needs_no_explanation(scenario: Any, solve: Any, name: str) -> None:
    pair = scenario(name)
    # The human's model differs from the robot's (get also clears (idle)), so
    # the strategies do search; but both orders are optimal in M^H.
    assert [show(c) for c in delta(pair.robot, pair.human)] == ["add delete_effect get (idle)"]
    oracle = recorded_oracle()
    judge = Judge(oracle, pair.plan)
    assert [judge.explicable(pair.human, k) for k in range(len(pair.plan) + 1)] == [True, True, True]
    assert_no_repeated_queries(oracle)
    for strategy in STRATEGIES:
        res = solve(name, strategy)
        assert res.parts == (), f"{strategy} explained a tie: {shown([(p.step, p.changes) for p in res.parts])}"
        assert res.total_features == 0


def test_delete_effect_re_added_by_the_same_action_is_never_explained(scenario: Any, solve: Any) -> None:
    pair = scenario("vacuous")
    d = delta(pair.robot, pair.human)
    assert [show(c) for c in d] == ["add delete_effect beam (free ?c)", "add precondition collect (at_site)"]
    vac = d[0]
    assert is_vacuous(vac, pair.robot, pair.human) and not is_vacuous(d[1], pair.robot, pair.human)
    # Deletes first, then adds: hearing the vacuous change alters no verdict.
    oracle = recorded_oracle()
    res = solve("vacuous", "mce")
    judge = Judge(oracle, res.plan)
    n = len(res.plan)
    with_vac = apply_changes(pair.human, [vac])
    assert [judge.explicable(with_vac, k) for k in range(n + 1)] == [
        judge.explicable(pair.human, k) for k in range(n + 1)
    ] == [False, True, True, True]
    assert forced_states(with_vac, res.plan) == forced_states(pair.human, res.plan)
    for strategy in STRATEGIES:
        assert shown([(p.step, p.changes) for p in solve("vacuous", strategy).parts]) == [
            (0, ["add precondition collect (at_site)"])
        ], strategy
    # Not even when the search is allowed to consider it.
    for strategy in ("mce", "oeg-minimal"):
        rec = Reconciler(pair.robot, pair.human, res.plan, oracle, naive=True)
        got = rec.run(strategy, res.plan_cost)
        check_run(pair.robot, pair.human, got)
        assert vac not in got.changes
        assert got.total_features == 1
    assert_no_repeated_queries(oracle)


def test_unsolvable_human_model_makes_the_first_step_inexplicable(scenario: Any, solve: Any) -> None:
    pair = scenario("unsolvable")
    oracle = recorded_oracle()
    res = solve("unsolvable", "oeg")
    plan = res.plan
    assert [s.text() for s in plan] == ["(move a b)", "(move b c)"]
    judge = Judge(oracle, plan)
    # a_1's preconditions hold for the human, but the human sees no way to the goal.
    assert pair.human.ground(plan[0]).applicable(pair.human.init)
    assert not oracle.h(pair.human, pair.human.init).solvable
    assert not judge.explicable(pair.human, 0)
    # a_2 needs (link b c), unknown to the human; the prefix is forced, so the
    # end is judged by the goal alone, which (at c) satisfies.
    assert not judge.explicable(pair.human, 1)
    assert judge.explicable(pair.human, 2)
    assert_no_repeated_queries(oracle)
    for strategy in STRATEGIES:
        assert shown([(p.step, p.changes) for p in solve("unsolvable", strategy).parts]) == [
            (0, ["add init - (link b c)"])
        ], strategy


def test_end_of_plan_is_judged_by_the_goal(scenario: Any, solve: Any) -> None:
    pair = scenario("end-goal")
    oracle = recorded_oracle()
    res = solve("end-goal", "oeg")
    plan = res.plan
    n = len(plan)
    assert [s.text() for s in plan] == ["(move a b)", "(move b c)"]
    judge = Judge(oracle, plan)
    # Every action starts an optimal continuation for the human (raise_flag can
    # come at any time), but after the last one (flag) is still missing.
    assert [judge.explicable(pair.human, k) for k in range(n + 1)] == [True, True, False]
    assert not validate(pair.human, plan).goal_reached
    assert judge.explicable(pair.robot, n)
    assert_no_repeated_queries(oracle)
    for strategy in ("oeg", "oeg-minimal"):
        assert shown([(p.step, p.changes) for p in solve("end-goal", strategy).parts]) == [
            (n, ["remove goal - (flag)"])
        ], strategy
    for strategy in ("mce", "mme"):
        assert shown([(p.step, p.changes) for p in solve("end-goal", strategy).parts]) == [
            (0, ["remove goal - (flag)"])
        ], strategy


def test_prefix_is_forced_without_checking_preconditions(scenario: Any) -> None:
    pair = scenario("unsolvable")
    plan = (Step("move", ("a", "b")), Step("move", ("b", "c")))
    states = forced_states(pair.human, plan)
    assert ("at", "c") in states[2] and ("at", "b") not in states[2]
    v = validate(pair.human, plan)
    assert v.failed_step == 1 and v.missing == {("link", "b", "c")}
