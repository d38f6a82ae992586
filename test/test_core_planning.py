"""The planning layer: cache and call counting, bounds, timeouts, and the two planners."""

from __future__ import annotations

from typing import Any

import pytest
from conftest import (
    STRATEGIES,
    RecordingBackend,
    check_run,
    checking_oracle,
    explicable_by_definition,
    recorded_oracle,
    reference_backend,
    subsets,
    write,
)

from oeg_ros import api
from oeg_ros.core.errors import Exit, PlannerError, UsageError, exit_code
from oeg_ros.core.explicability import Judge
from oeg_ros.core.features import apply_changes, delta
from oeg_ros.core.model import Model, State, forced_states, validate
from oeg_ros.core.narration import Narrator
from oeg_ros.core.oracle import Oracle, PlanResult, Status
from oeg_ros.core.strategies import Reconciler
from oeg_ros.planners.pddl_io import UPBackend

# Walking a-b-c-d costs 1 per leg; the jump a-d costs 4: the optimum (3) takes more steps.
ROADS_DOMAIN = """
(define (domain roads)
 (:requirements :strips :typing :action-costs)
 (:types loc)
 (:predicates (at ?l - loc) (road ?a - loc ?b - loc) (ramp ?a - loc ?b - loc))
 (:functions (total-cost) - number)
 (:action walk :parameters (?a - loc ?b - loc) :precondition (and (at ?a) (road ?a ?b))
  :effect (and (not (at ?a)) (at ?b) (increase (total-cost) 1)))
 (:action jump :parameters (?a - loc ?b - loc) :precondition (and (at ?a) (ramp ?a ?b))
  :effect (and (not (at ?a)) (at ?b) (increase (total-cost) 4))))
"""
ROADS_PROBLEM = """
(define (problem roads1) (:domain roads)
 (:objects a b c d - loc)
 (:init (at a) (road a b) (road b c) (road c d) (ramp a d) (= (total-cost) 0))
 (:goal (at d))
 (:metric minimize (total-cost)))
"""


@pytest.fixture(scope="module")
def roads(tmp_path_factory: pytest.TempPathFactory) -> Model:
    d = tmp_path_factory.mktemp("roads")
    return api.load_pair(write(d, "d.pddl", ROADS_DOMAIN), write(d, "p.pddl", ROADS_PROBLEM))[0]


def test_same_model_and_state_is_never_sent_to_the_planner_twice(scenario: Any) -> None:
    pair = scenario("keys")
    rec = RecordingBackend(reference_backend)
    oracle = Oracle(rec)
    first = oracle.h(pair.robot, pair.robot.init)
    again = oracle.h(pair.robot, pair.robot.init)
    assert first.cost == again.cost == 4
    assert (oracle.stats.planner_calls, oracle.stats.cache_hits, len(rec.queries)) == (1, 1, 1)
    # Every suffix of an optimal plan is optimal from where it starts: no call.
    assert first.plan is not None
    for k, s in enumerate(forced_states(pair.robot, first.plan)):
        assert oracle.h(pair.robot, s).cost == 4 - k
    assert oracle.stats.planner_calls == 1
    # A whole set of strategy runs sharing the oracle: still no query twice.
    plan = pair.plan
    for strategy in STRATEGIES:
        check_run(pair.robot, pair.human, Reconciler(pair.robot, pair.human, plan, oracle).run(strategy, 4))
    assert rec.repeats() == []
    assert oracle.stats.planner_calls == len(rec.queries) > 1


def test_without_the_cache_every_query_is_a_planner_call(scenario: Any) -> None:
    pair = scenario("keys")
    rec = RecordingBackend(reference_backend)
    oracle = Oracle(rec, use_cache=False, use_bounds=False)
    oracle.h(pair.robot, pair.robot.init)
    oracle.h(pair.robot, pair.robot.init)
    assert oracle.stats.planner_calls == len(rec.queries) == 2
    assert oracle.stats.cache_hits == 0


def test_real_strategy_runs_send_each_query_once_and_count_every_call(scenario: Any) -> None:
    pair = scenario("shortcut")
    oracle = recorded_oracle()
    run = api.explain(pair.robot, pair.human, "oeg", oracle)
    check_run(pair.robot, pair.human, run.result)
    assert oracle.backend.repeats() == []
    assert oracle.stats.planner_calls == len(oracle.backend.queries) >= 1
    data = run.to_json(Narrator(pair.robot))
    assert data["stats"]["planner_calls"] == oracle.stats.planner_calls


def _fixed(status: Status, message: str = "") -> Any:
    def backend(model: Model, state: State, timeout: float) -> PlanResult:
        return PlanResult(status, message=message)

    return backend


def test_backend_timeout_becomes_planner_error_with_timeout_flag(scenario: Any) -> None:
    pair = scenario("keys")
    oracle = Oracle(_fixed(Status.TIMEOUT, "fake planner timed out after 1 s"))
    with pytest.raises(PlannerError, match="timed out") as info:
        oracle.h(pair.robot, pair.robot.init)
    assert info.value.timeout is True
    assert oracle.stats.planner_calls == 1
    with pytest.raises(PlannerError) as crash:
        Oracle(_fixed(Status.ERROR, "fake planner crashed")).h(pair.robot, pair.robot.init)
    assert crash.value.timeout is False and "crashed" in str(crash.value)


def test_real_planner_past_its_timeout_reports_status_timeout(scenario: Any) -> None:
    pair = scenario("keys")
    # No planner process starts, translates and searches within a millisecond.
    res = UPBackend("symk")(pair.robot, pair.robot.init, 0.001)
    assert res.status is Status.TIMEOUT
    with pytest.raises(PlannerError) as info:
        api.make_oracle("symk", 0.001).h(pair.robot, pair.robot.init)
    assert info.value.timeout is True


def test_explain_keeps_the_timeout_flag_and_names_the_strategy(scenario: Any) -> None:
    pair = scenario("keys")
    calls = []

    def first_then_timeout(model: Model, state: State, timeout: float) -> PlanResult:
        calls.append(state)
        if len(calls) == 1:
            return reference_backend(model, state, timeout)
        return PlanResult(Status.TIMEOUT, message="fake planner timed out after 1 s")

    with pytest.raises(PlannerError) as info:
        api.explain(pair.robot, pair.human, "oeg", Oracle(first_then_timeout), pair.plan)
    assert info.value.timeout is True
    assert "strategy oeg" in str(info.value) and "timed out" in str(info.value)


def test_no_planner_call_starts_after_the_deadline(scenario: Any) -> None:
    pair = scenario("keys")
    rec = RecordingBackend(reference_backend)
    oracle = Oracle(rec, deadline=0.0)
    with pytest.raises(PlannerError) as info:
        oracle.h(pair.robot, pair.robot.init)
    assert info.value.timeout is True and rec.queries == []


@pytest.mark.parametrize("planner", ["symk", "fd"])
def test_both_planners_find_the_same_optimal_cost(roads: Model, planner: str) -> None:
    res = api.make_oracle(planner, 120).h(roads, roads.init)
    assert res.status is Status.SOLVED
    assert res.cost == 3
    assert res.plan is not None and [s.text() for s in res.plan] == ["(walk a b)", "(walk b c)", "(walk c d)"]
    v = validate(roads, res.plan)
    assert v.valid and v.cost == 3


@pytest.mark.parametrize("name", ["keys", "shortcut", "vacuous", "travel", "end-goal", "unsolvable"])
def test_bounds_and_shortcuts_never_change_an_answer(scenario: Any, name: str) -> None:
    # Drive a bounded oracle the way the strategies do (Judge, hints, lower
    # bounds) over every model between M^H and M^R, then compare every
    # answer it holds with an unbounded search.
    pair = scenario(name)
    plan = pair.plan or reference_backend(pair.robot, pair.robot.init).plan
    assert plan is not None
    bounded = Oracle(RecordingBackend(reference_backend))
    plain = checking_oracle()
    jb, jp = Judge(bounded, plan), Judge(plain, plan)
    d = delta(pair.robot, pair.human)
    for sub in subsets(d):
        m = apply_changes(pair.human, sub)
        for k in range(len(plan) + 1):
            want = explicable_by_definition(m, plan, k)
            assert jb.explicable(m, k) == jp.explicable(m, k) == want, (name, sorted(c.key for c in sub), k)
        assert jb.plan_within_regret(m) == jp.plan_within_regret(m)
        for s in forced_states(m, plan):
            got, want = bounded.h(m, s), reference_backend(m, s)
            assert got.status == want.status and got.cost == want.cost
            if got.plan is not None:
                v = validate(m, got.plan, s)
                assert v.valid and v.cost == got.cost
    assert bounded.stats.bound_hits + bounded.stats.cache_hits > 0


def test_unknown_planner_is_a_usage_error_with_exit_code_2() -> None:
    with pytest.raises(UsageError, match="unknown planner 'lama'") as err:
        UPBackend("lama")
    assert exit_code(err.value) is Exit.USAGE


def test_repair_regrounds_a_step_whose_effects_do_not_depend_on_the_failing_argument() -> None:
    from oeg_ros.core.model import ActionSchema, Step, repair

    # drop(?r, ?s) empties store ?s; only the robot model requires ?s to be ?r's store.
    drop = ActionSchema("drop", (("?r", "rover"), ("?s", "store")), pre=frozenset({("store_of", "?s", "?r")}),
                        add=frozenset({("empty", "?s")}))
    preds = (("store_of", ("store", "rover")), ("empty", ("store",)))
    model = Model("d", "p", (("rover", None), ("store", None)), preds,
                  (("r0", "rover"), ("r1", "rover"), ("s0", "store")), (drop,),
                  frozenset({("store_of", "s0", "r0")}), frozenset({("empty", "s0")}))
    loose = (Step("drop", ("r1", "s0")),)  # what a human model without the precondition may return
    fixed = repair(model, loose, model.init)
    assert fixed == (Step("drop", ("r0", "s0")),)
    # No regrounding can help when the failing argument is one the effects use.
    strict = Model(model.domain, model.problem, model.types, model.predicates, model.objects, (drop,),
                   frozenset(), model.goal)
    assert repair(strict, loose, strict.init) is None
