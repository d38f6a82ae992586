"""The explainer's and the mock human's bookkeeping, without ROS (a search planner stands in for symk)."""

from __future__ import annotations

from typing import Any

import pytest
from test_ros_support import timeout_backend, ucs_backend, write_tiny

from oeg_ros import api
from oeg_ros.core.features import Change, delta
from oeg_ros.core.model import Step, parse_plan
from oeg_ros.core.oracle import Oracle
from oeg_ros.human.observer import Observer
from oeg_ros.protocol.messages import DuplicateMessage, ForeignMessage, StaleMessage, changes_json
from oeg_ros.protocol.session import Session

PLAN = parse_plan("""
(calibrate rover0 cam0 w0)
(move rover0 w0 w1)
(take_image rover0 cam0 w1)
(move rover0 w1 w0)
(communicate rover0 w1 w0)
""")
BASE = Change.from_json({"kind": "precondition", "action": "communicate", "atom": "(base ?b)", "change": "add"})


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    files = write_tiny(tmp_path_factory.mktemp("tiny"))
    return api.load_pair(files["robot_domain"], files["robot_problem"], files["human_domain"])


def session(pair: tuple[Any, Any], strategy: str = "oeg", backend: Any = ucs_backend) -> Session:
    return Session(pair[0], pair[1], Oracle(backend, timeout=5.0), strategy)


def run_plan(s: Session, plan_id: str, start: int = 0) -> dict[int, Any]:
    """Clear every step from ``start``; return the explanations by step."""
    out = {}
    for k in range(start, s.n + 1):
        c = s.clear(plan_id, k)
        if c.explanation is not None:
            out[k] = c.explanation
    return out


def record(plan_id: str, given: dict[int, Any]) -> list[dict[str, Any]]:
    return [{"plan_id": plan_id, "index": k, "changes": changes_json(e.changes)} for k, e in given.items()]


def test_oeg_explains_just_before_the_two_surprising_steps(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    given = run_plan(s, "run-1")
    assert sorted(given) == [0, 3]
    assert [c.feature.atom for c in given[0].changes] == [("calibrated", "?c")]
    assert given[3].changes == (BASE,)
    assert all(e.minimal and e.strategy == "oeg" and e.sentence.startswith("Before I") for e in given.values())
    assert s.known == set(delta(*pair))


def test_restarted_session_resumes_from_the_executor_record_without_repeating(pair: tuple[Any, Any]) -> None:
    first = session(pair)
    first.start_plan("run-1", (), PLAN)
    before = {k: first.clear("run-1", k).explanation for k in range(2)}
    given = {k: e for k, e in before.items() if e is not None}
    assert sorted(given) == [0]
    for pending in (2, 3):  # killed while step 1 or step 2 ran
        again = session(pair)
        again.start_plan("run-1", (), PLAN)
        assert again.sync("run-1", pending, record("run-1", given))
        assert sorted(run_plan(again, "run-1", pending)) == [3]


def test_explainer_killed_between_explaining_and_clearing_does_not_explain_again(pair: tuple[Any, Any]) -> None:
    first = session(pair)
    first.start_plan("run-1", (), PLAN)
    said = {0: first.clear("run-1", 0).explanation}  # published, then killed before the clearance left
    again = session(pair)
    again.start_plan("run-1", (), PLAN)
    assert again.sync("run-1", 0, record("run-1", said))  # the executor heard it on /explanation
    clearance = again.clear("run-1", 0)
    assert clearance.explanation is None
    assert clearance.status_payload()["changes"] == changes_json(said[0].changes)  # the receipt still says so
    assert sorted(run_plan(again, "run-1", 1)) == [3]


def test_sync_with_what_the_session_did_itself_changes_nothing(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    given = {0: s.clear("run-1", 0).explanation}
    assert not s.sync("run-1", 1, record("run-1", given))


def test_replanned_plan_restarts_explanations_from_what_the_human_knows(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    assert sorted(run_plan_until(s, "run-1", 1)) == [0]
    s.start_plan("run-2", PLAN[:1], PLAN[1:])  # step 1 failed; the world is after step 0
    given = run_plan(s, "run-2")
    assert sorted(given) == [2] and given[2].changes == (BASE,)
    with pytest.raises(StaleMessage):
        s.clear("run-1", 2)


def run_plan_until(s: Session, plan_id: str, last: int) -> dict[int, Any]:
    return {k: e for k in range(last + 1) if (e := s.clear(plan_id, k).explanation) is not None}


def test_human_model_update_makes_a_later_explanation_unnecessary(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    assert s.clear("run-1", 0).explanation is not None
    assert s.learn("run-1", [BASE]) == [BASE]
    assert run_plan(s, "run-1", 1) == {}
    with pytest.raises(DuplicateMessage):
        s.learn("run-1", [BASE])


def test_planner_timeout_clears_the_step_with_a_complete_fallback_not_minimal(pair: tuple[Any, Any]) -> None:
    s = session(pair, backend=timeout_backend)
    s.start_plan("run-1", (), PLAN)
    given = run_plan(s, "run-1")
    assert s.timeouts == 1 and "timed out" in s.failure
    # No difference touches calibrate, so all that remain are given at once; nothing is left after.
    assert sorted(given) == [0] and not given[0].minimal
    assert set(given[0].changes) == set(delta(*pair))


def test_stale_and_duplicate_requests_are_refused(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-2", (), PLAN)
    s.clear("run-2", 0)
    with pytest.raises(DuplicateMessage):
        s.clear("run-2", 0)
    with pytest.raises(DuplicateMessage):
        s.start_plan("run-2", (), PLAN)
    with pytest.raises(StaleMessage):
        s.clear("run-1", 1)
    with pytest.raises(ForeignMessage):
        s.clear("other-7", 1)
    with pytest.raises(StaleMessage):
        s.start_plan("run-1", (), PLAN)


@pytest.mark.parametrize(("strategy", "steps"), [("mce", [0]), ("mme", [0]), ("none", []), ("oeg-minimal", [0, 3])])
def test_each_strategy_explains_where_it_should(pair: tuple[Any, Any], strategy: str, steps: list[int]) -> None:
    s = session(pair, strategy)
    s.start_plan("run-1", (), PLAN)
    assert sorted(run_plan(s, "run-1")) == steps


def test_plan_invalid_in_the_explainers_robot_model_is_cleared_without_explanations(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN[1:])
    assert s.broken and run_plan(s, "run-1") == {}


def watch(observer: Observer, plan_id: str, steps: tuple[Step, ...], given: dict[int, Any]) -> list[int]:
    """Let the observer see the plan with the given explanations; return the surprising steps."""
    observer.offer(plan_id, (), steps)
    for k, e in given.items():
        observer.receive(plan_id, k, e.changes, e)
    observer.switch(plan_id)
    surprises = []
    for k in range(len(steps) + 1):
        observer.due(plan_id, k)
        if not observer.judge(plan_id, k):
            surprises.append(k)
    return surprises


def test_observer_is_surprised_without_explanations_and_not_with_oeg(pair: tuple[Any, Any]) -> None:
    oracle = Oracle(ucs_backend, timeout=5.0)
    assert watch(Observer(pair[1], oracle), "run-1", PLAN, {}) == [0, 3]
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    obs = Observer(pair[1], oracle)
    assert watch(obs, "run-1", PLAN, run_plan(s, "run-1")) == []
    assert obs.summary()["surprises"] == 0 and obs.summary()["explanations"] == 2


def test_observer_hears_an_explanation_at_its_step_not_when_it_arrives(pair: tuple[Any, Any]) -> None:
    obs = Observer(pair[1], Oracle(ucs_backend, timeout=5.0))
    obs.offer("run-1", (), PLAN)
    obs.receive("run-1", 3, (BASE,))
    obs.switch("run-1")
    assert obs.due("run-1", 2) == [] and BASE not in obs.changes
    assert obs.due("run-1", 3) == [None] and BASE in obs.changes
    with pytest.raises(DuplicateMessage):
        obs.receive("run-1", 3, (BASE,))


# -- anytime: a step is cleared as soon as the scan has decided it --------------------------


def test_nothing_is_computed_before_work_and_a_waiting_step_is_cleared_by_the_work_that_decides_it(
    pair: tuple[Any, Any]
) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    assert s.oracle.stats.planner_calls == 0 and s.pending("run-1", 0) is None  # PENDING 0 waits
    worked = s.work()
    assert [c.index for c in worked.clearances] == [0] and worked.clearances[0].explanation is not None
    assert s.schedule.scanned == 1  # e_1 is given; nothing about step 1 was decided yet


def test_each_work_call_decides_one_step_and_a_decided_step_is_cleared_without_a_planner_call(
    pair: tuple[Any, Any]
) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    for k in range(s.n + 1):
        s.work()
        assert s.schedule.scanned == k + 1
    assert not s.has_work() and s.schedule.done
    calls = s.oracle.stats.planner_calls
    given = run_plan(s, "run-1")
    assert sorted(given) == [0, 3] and s.oracle.stats.planner_calls == calls


def test_step_0_is_cleared_after_less_planner_work_than_the_whole_schedule_takes(pair: tuple[Any, Any]) -> None:
    batch = session(pair)
    batch.start_plan("run-1", (), PLAN)
    while batch.has_work():
        batch.work()
    total = batch.oracle.stats.planner_calls
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    s.clear("run-1", 0)
    assert 0 < s.oracle.stats.planner_calls < total


def test_the_anytime_schedule_gives_exactly_the_batch_strategy_s_parts(pair: tuple[Any, Any]) -> None:
    for strategy in ("oeg", "oeg-minimal", "mce", "mme"):
        s = session(pair, strategy)
        s.start_plan("run-1", (), PLAN)
        given = run_plan(s, "run-1")
        batch = api.explain(pair[0], pair[1], strategy, Oracle(ucs_backend, timeout=5.0), PLAN).result
        assert [(k, e.changes) for k, e in given.items()] == [(p.step, p.changes) for p in batch.parts], strategy


def test_restarted_session_never_scans_the_steps_cleared_before_it_started(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    s.sync("run-1", 4, [])  # steps 0-3 ran (say, with a human who needed nothing)
    assert s.schedule.scanned == 4 and s.oracle.stats.planner_calls == 0
    assert sorted(run_plan(s, "run-1", 4)) == []


def test_work_superseded_by_a_human_model_update_while_the_planner_ran_is_dropped(pair: tuple[Any, Any]) -> None:
    s: Session | None = None
    update = {"armed": False}

    def backend(model: Any, state: Any, timeout: float) -> Any:
        if update["armed"] and s is not None:  # the update arrives while this planner call runs
            update["armed"] = False
            s.learn("run-1", [BASE])
        return ucs_backend(model, state, timeout)

    s = session(pair, backend=backend)
    s.start_plan("run-1", (), PLAN)
    assert s.clear("run-1", 0).explanation is not None
    update["armed"] = True
    whats = []
    while s.has_work() and "superseded" not in whats:
        whats.append(s.work().what)
    assert whats[-1] == "superseded" and not update["armed"]
    assert BASE in s.known and s.schedule.at(3) is None
    assert run_plan(s, "run-1", 1) == {}


def test_a_step_waiting_when_an_update_leaves_nothing_to_explain_is_ready_at_once(pair: tuple[Any, Any]) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    assert s.clear("run-1", 0).explanation is not None
    assert s.pending("run-1", 1) is None and s.ready() == ()  # waits for the scan
    s.learn("run-1", [BASE])  # the human now knows everything: no scan is needed
    (clearance,) = s.ready()
    assert clearance.index == 1 and clearance.explanation is None and not s.has_work()


def test_a_plan_the_executor_proved_optimal_is_explained_alike_without_proving_the_robot_optimum_again(
    pair: tuple[Any, Any]
) -> None:
    calls: dict[bool, list[bool]] = {False: [], True: []}
    for optimal in (False, True):
        def backend(model: Any, state: Any, timeout: float, seen: list[bool] = calls[optimal]) -> Any:
            seen.append(model == pair[0] and state == pair[0].init)
            return ucs_backend(model, state, timeout)

        s = session(pair, backend=backend)
        s.start_plan("run-1", (), PLAN, optimal=optimal)
        given = run_plan(s, "run-1")
        assert sorted(given) == [0, 3] and given[3].changes == (BASE,)
    # Without the flag the first planner call proves M^R's optimum from I; with it that is never asked.
    assert calls[False][0] and not any(calls[True]) and len(calls[True]) < len(calls[False])
