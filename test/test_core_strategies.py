"""mce, mme, oeg and oeg-minimal on tiny scenarios whose answers are worked out by hand.

Every result goes through ``solve`` (conftest.py), which runs the property
checks of docs/semantics.md on it (necessary, sufficient, ⊆ Δ, direction, no
repeats, oeg monotonic, minimality by brute force) and asserts that no
(model, state) reached the planner twice.
"""

from __future__ import annotations

from typing import Any

import pytest
from conftest import (
    STRATEGIES,
    assert_no_repeated_queries,
    check_online,
    check_result,
    check_run,
    check_up_front,
    checking_oracle,
    close_oracle,
    explicable_by_definition,
    parts_of,
    recorded_oracle,
    reference_backend,
    show,
    shown,
)

from oeg_ros import api
from oeg_ros.core.explicability import Judge
from oeg_ros.core.features import Change, apply_changes, delta
from oeg_ros.core.model import Model, State, forced_states
from oeg_ros.core.oracle import Oracle, PlanResult
from oeg_ros.core.strategies import Cancelled, Passed, Reconciler, SubExplanation

PRE_UNLOCK = "add precondition unlock (has ?k)"
PRE_ENTER = "add precondition enter (charged)"


def test_each_difference_is_explained_just_before_the_step_that_needs_it(solve: Any) -> None:
    # Plan: pick k1, unlock k1 d1, charge, enter d1. The human thinks unlock
    # needs no key and enter needs no charge, so picking the key (step 0) is
    # the first surprise, and charging (step 2) the second.
    for strategy in ("oeg", "oeg-minimal"):
        assert shown(parts_of(solve("keys", strategy))) == [(0, [PRE_UNLOCK]), (2, [PRE_ENTER])], strategy


def test_up_front_strategies_explain_everything_before_the_first_step(solve: Any) -> None:
    for strategy in ("mce", "mme"):
        res = solve("keys", strategy)
        assert shown(parts_of(res)) == [(0, [PRE_ENTER, PRE_UNLOCK])], strategy
        assert res.total_features == 2


def test_oeg_keeps_the_explained_prefix_explicable_under_later_changes_and_oeg_minimal_does_not(
    scenario: Any, solve: Any
) -> None:
    # M^R: short needs (q) and (r); (q) is true at the start, (r) never is.
    # M^H: short needs nothing and (q) is false. Plan: long1, long2.
    pair = scenario("shortcut")
    assert [show(c) for c in delta(pair.robot, pair.human)] == [
        "add precondition short (q)", "add precondition short (r)", "add init - (q)",
    ]
    minimal = solve("shortcut", "oeg-minimal")
    online = solve("shortcut", "oeg")
    # (q) alone already blocks short for the human (the first in tie order) ...
    assert shown(parts_of(minimal)) == [(0, ["add precondition short (q)"])]
    # ... but once the human learns (q) holds initially, short is back: oeg says (r).
    assert shown(parts_of(online)) == [(0, ["add precondition short (r)"])]
    judge = Judge(checking_oracle(), online.plan)
    later = apply_changes(pair.human, [*minimal.changes, Change.from_json(
        {"kind": "init", "action": None, "atom": "(q)", "change": "add"})])
    assert not judge.explicable(later, 0)


def test_mce_is_the_smallest_complete_set_and_mme_the_smallest_that_no_later_change_breaks(solve: Any) -> None:
    assert shown(parts_of(solve("shortcut", "mce"))) == [(0, ["add precondition short (q)"])]
    assert shown(parts_of(solve("shortcut", "mme"))) == [(0, ["add precondition short (r)"])]


def test_online_tie_break_prefers_changes_to_the_step_s_own_action(scenario: Any, solve: Any) -> None:
    # M^R: walk costs 1; fly needs (wings), never true. M^H: walk costs 2, fly
    # needs nothing and costs 1. Plan: walk. Either "fly needs wings" or
    # "walk costs 1" makes walking explicable; the step is walk.
    pair = scenario("travel")
    assert [show(c) for c in delta(pair.robot, pair.human)] == [
        "add precondition fly (wings)", "add cost walk 1",
    ]
    for strategy in ("oeg", "oeg-minimal"):
        res = solve("travel", strategy)
        assert [s.text() for s in res.plan] == ["(walk)"] and res.plan_cost == 1
        assert shown(parts_of(res)) == [(0, ["add cost walk 1"])], strategy
    for strategy in ("mce", "mme"):
        assert solve("travel", strategy).total_features == 1, strategy


def test_online_explanation_resumes_from_a_given_step_with_what_the_human_already_knows(
    scenario: Any, solve: Any
) -> None:
    pair = scenario("keys")
    full = solve("keys", "oeg")
    oracle = recorded_oracle()
    rec = Reconciler(pair.robot, pair.human, full.plan, oracle)
    first = full.parts[0].changes
    tail = rec.online(given=first, start=1)
    assert [(p.step, [show(c) for c in p.changes]) for p in tail] == [(2, [PRE_ENTER])]
    assert rec.online(given=rec.delta, start=0) == []
    assert_no_repeated_queries(oracle)


@pytest.mark.parametrize("name", ["keys", "shortcut", "end-goal"])
@pytest.mark.parametrize("strategy", ["oeg", "oeg-minimal"])
def test_scan_gives_every_step_one_item_in_order_and_the_same_parts_as_the_batch(
    scenario: Any, solve: Any, name: str, strategy: str
) -> None:
    full = solve(name, strategy)
    pair = scenario(name)
    rec = Reconciler(pair.robot, pair.human, full.plan, checking_oracle())
    items = list(rec.scan(minimal=strategy == "oeg-minimal"))
    assert [i.step for i in items] == list(range(len(full.plan) + 1))
    assert [i for i in items if isinstance(i, SubExplanation)] == list(full.parts)
    known: set[Change] = set()
    for item in items:  # a step passed is explicable, by the definition, to the human of that moment
        if isinstance(item, Passed):
            assert explicable_by_definition(apply_changes(pair.human, known), full.plan, item.step), item
        else:
            known |= set(item.changes)


def test_scan_decides_a_step_without_asking_about_any_later_state(scenario: Any, solve: Any) -> None:
    # keys: e_1 is due at step 0 and e_2 at step 2. Deciding step j needs h* in
    # s_j and s_j+1 only: nothing the robot has not reached yet may be asked.
    pair = scenario("keys")
    plan = solve("keys", "oeg").plan
    asked: list[tuple[Model, State]] = []

    def backend(model: Model, state: State, timeout: float) -> PlanResult:
        asked.append((model, state))
        return reference_backend(model, state, timeout)

    rec = Reconciler(pair.robot, pair.human, plan, Oracle(backend, timeout=60.0))
    asking = []  # the items that needed the planner
    for item in rec.scan():
        if asked:
            asking.append(item.step)
        assert all(state in forced_states(model, plan)[: item.step + 2] for model, state in asked), item
        asked.clear()
    assert len(asking) >= 2 and asking[-1] > 0  # the work is spread over the steps, not done up front


def test_a_search_whose_answer_is_no_longer_wanted_stops_between_candidate_checks(scenario: Any) -> None:
    pair = scenario("keys")  # step 0 needs e_1: a search over candidates
    rec = Reconciler(pair.robot, pair.human, pair.plan, checking_oracle())
    with pytest.raises(Cancelled):
        next(rec.scan(cancelled=lambda: True))
    assert isinstance(next(rec.scan(cancelled=lambda: False)), SubExplanation)


def test_unknown_strategy_is_rejected(scenario: Any) -> None:
    pair = scenario("keys")
    rec = Reconciler(pair.robot, pair.human, pair.plan, checking_oracle())
    with pytest.raises(ValueError, match="unknown strategy"):
        rec.run("best", 4)


# -- the checker itself must be able to fail -----------------------------------


def _change(text: str, pair: Any) -> Change:
    (c,) = [c for c in delta(pair.robot, pair.human) if show(c) == text]
    return c


@pytest.mark.parametrize("parts, strategy, why", [
    ([(0, [PRE_UNLOCK])], "oeg", "not sufficient"),
    ([(0, [PRE_UNLOCK]), (1, [PRE_ENTER])], "oeg", "not necessary"),
    ([(1, [PRE_UNLOCK]), (2, [PRE_ENTER])], "oeg", "not sufficient"),
    ([(0, [PRE_UNLOCK, PRE_ENTER])], "oeg-minimal", "not minimal"),
    ([(0, [PRE_ENTER]), (2, [PRE_UNLOCK])], "oeg-minimal", "does not make step 0 explicable"),
    ([(0, [PRE_UNLOCK]), (2, [PRE_UNLOCK, PRE_ENTER])], "oeg", "given twice"),
])
def test_property_checker_rejects_wrong_online_answers(scenario: Any, parts: Any, strategy: str, why: str) -> None:
    pair = scenario("keys")
    given = [(t, [_change(s, pair) for s in cs]) for t, cs in parts]
    with pytest.raises(AssertionError, match=why):
        check_online(pair.robot, pair.human, pair.plan, given, strategy)


def test_property_checker_rejects_non_monotonic_oeg_and_non_minimal_mce(scenario: Any, solve: Any) -> None:
    pair = scenario("shortcut")
    plan = solve("shortcut", "oeg").plan
    q = [(0, [_change("add precondition short (q)", pair)])]
    with pytest.raises(AssertionError, match="not monotonic"):
        check_online(pair.robot, pair.human, plan, q, "oeg")
    check_online(pair.robot, pair.human, plan, q, "oeg-minimal")
    with pytest.raises(AssertionError, match="mme answer fails its own definition"):
        check_up_front(pair.robot, pair.human, plan, q, "mme")
    both = [(0, [_change("add precondition short (q)", pair), _change("add precondition short (r)", pair)])]
    with pytest.raises(AssertionError, match="mce is not minimal"):
        check_up_front(pair.robot, pair.human, plan, both, "mce")
    flipped = [(0, [Change(_change("add precondition short (r)", pair).feature, "remove")])]
    with pytest.raises(AssertionError, match="not in Δ"):
        check_up_front(pair.robot, pair.human, plan, flipped, "mce")


def test_every_strategy_answers_every_scenario(solve: Any) -> None:
    # The remaining (scenario, strategy) pairs, so that every result is checked.
    for name in ("keys", "shortcut", "travel", "vacuous", "unsolvable", "end-goal"):
        for strategy in STRATEGIES:
            assert solve(name, strategy).strategy == strategy


def test_parallel_candidate_checks_give_the_same_answers(scenario: Any, solve: Any) -> None:
    # --jobs 2: candidates are checked two at a time in worker processes; the
    # first passing candidate in tie order must still win.
    pair = scenario("keys")
    oracle = recorded_oracle(jobs=2)
    try:
        for strategy in ("oeg", "mce"):
            res = api.explain(pair.robot, pair.human, strategy, oracle, pair.plan).result
            check_run(pair.robot, pair.human, res)
            assert parts_of(res) == parts_of(solve("keys", strategy)), strategy
    finally:
        close_oracle(oracle)


@pytest.mark.parametrize("strategy", ["oeg", "oeg-minimal", "mce", "mme"])
def test_answers_from_anything_cheaper_queries_keep_every_property(
    scenario: Any, strategy: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Every model counts as slow: each step's successor check and each
    # whole-plan check asks "anything cheaper?" of the direct path, whose
    # greedy scout answers with plans that need not be optimal.
    from oeg_ros.core import oracle as oracle_module

    monkeypatch.setattr(oracle_module, "SLOW_S", 0.0)
    asked = 0
    for name in ("keys", "travel"):
        pair = scenario(name)
        oracle = recorded_oracle()
        res = api.explain(pair.robot, pair.human, strategy, oracle, plan=pair.plan).result
        check_result(pair.robot, pair.human, strategy, res.plan, parts_of(res))
        reference = api.explain(pair.robot, pair.human, strategy, checking_oracle(), plan=pair.plan).result
        assert res.parts == reference.parts
        asked += sum(q[0].startswith("below") for q in oracle.backend.queries)  # type: ignore[attr-defined]
    assert asked >= 1
