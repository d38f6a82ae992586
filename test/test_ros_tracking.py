"""Whom the explainer and the mock human follow, what they act on, and the bounds they keep (no ROS needed).

Each test reproduces one way a forged, repeated or unbounded message used
to break a run (issue 9), on the ROS-free state the nodes hold.
"""

from __future__ import annotations

import json
from typing import Any

import pytest
from test_ros_session import BASE, PLAN, record, run_plan, session
from test_ros_support import ucs_backend, write_tiny

from oeg_ros import api
from oeg_ros.core.features import Change
from oeg_ros.core.oracle import Oracle
from oeg_ros.human.observer import HELD_LIMIT, OFFER_LIMIT, OFFER_STEPS, Observer
from oeg_ros.protocol import messages
from oeg_ros.protocol.messages import (
    MAX_BYTES,
    DuplicateMessage,
    ForeignMessage,
    MessageError,
    OutOfTurnMessage,
    StaleMessage,
    changes_json,
    encode,
)
from oeg_ros.protocol.receipts import RECORD_BYTES, Receipts
from oeg_ros.protocol.tracking import PlanTracker

STEP0 = {"index": 0, "action": "calibrate", "args": ["rover0", "cam0", "w0"]}


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    files = write_tiny(tmp_path_factory.mktemp("tiny"))
    return api.load_pair(files["robot_domain"], files["robot_problem"], files["human_domain"])


def test_pending_for_a_later_step_than_the_next_is_refused_and_changes_nothing(pair: Any) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    for k in (0, 1):
        s.sync("run-1", k, ())
        s.clear("run-1", k)
    with pytest.raises(OutOfTurnMessage, match="step 5 of plan run-1, but step 2 comes next"):
        s.sync("run-1", 5, ())
    assert s.cleared == {0, 1}
    # The executor's real PENDINGs are still answered, and the explanation before step 3 is given.
    given = {}
    for k in range(2, s.n + 1):
        s.sync("run-1", k, ())
        c = s.clear("run-1", k)
        if c.explanation is not None:
            given[k] = c.explanation
    assert sorted(given) == [3]


def test_restarted_explainer_still_joins_the_plan_where_the_executor_is(pair: Any) -> None:
    first = session(pair)
    first.start_plan("run-1", (), PLAN)
    given = {k: first.clear("run-1", k).explanation for k in (0, 1)}
    restarted = session(pair)
    restarted.start_plan("run-1", (), PLAN)
    restarted.sync("run-1", 2, record("run-1", {k: e for k, e in given.items() if e is not None}))
    assert restarted.cleared == {0, 1} and sorted(run_plan(restarted, "run-1", 2)) == [3]


def test_step_run_without_clearance_makes_the_following_pending_in_turn(pair: Any) -> None:
    s = session(pair)
    s.start_plan("run-1", (), PLAN)
    s.clear("run-1", 0)
    s.passed("run-1", 1)  # the executor stopped waiting and ran step 1
    with pytest.raises(OutOfTurnMessage):
        s.passed("run-1", 3)
    s.passed("run-1", 1)  # reported again: nothing to do
    assert s.cleared == {0, 1}
    assert sorted(run_plan(s, "run-1", 2)) == [3]


def test_plan_of_another_run_does_not_take_over(pair: Any) -> None:
    s = session(pair)
    s.start_plan("abc-1", (), PLAN)
    with pytest.raises(ForeignMessage, match="following run 'abc'"):
        s.start_plan("zzzzzzzz-1", (), PLAN)
    assert s.plan_id == "abc-1"
    s.start_plan("abc-2", (), PLAN)  # a replan of the run followed is adopted
    assert s.plan_id == "abc-2"


def test_follow_run_parameter_chooses_the_run_or_lets_any_take_over(pair: Any) -> None:
    chosen = PlanTracker("abc")
    with pytest.raises(ForeignMessage):
        chosen.adopt("other-1")
    chosen.adopt("abc-1")
    anyone = PlanTracker("*")
    anyone.adopt("abc-2")
    anyone.adopt("other-1")
    assert anyone.current == "other-1" and anyone.is_stale("abc-2") and not anyone.is_stale("abc-3")


def test_retired_plans_are_remembered_within_a_bound_and_evictions_are_counted() -> None:
    t = PlanTracker(retired_limit=3)
    for k in range(5):
        t.adopt(f"plan{k}")  # ids outside the <run>-<seq> scheme: only the retired set knows them
    assert t.evicted == 1 and t.is_stale("plan3") and not t.is_stale("plan0")


def watcher(pair: Any, follow: str = "") -> Observer:
    return Observer(pair[1], Oracle(ucs_backend, timeout=5.0), follow=follow)


def watching(pair: Any) -> Observer:
    """An observer that received plan run-1 and saw it begin."""
    obs = watcher(pair)
    obs.offer("run-1", (), PLAN)
    obs.switch("run-1")
    return obs


def test_duplicate_executing_is_judged_once(pair: Any) -> None:
    obs = watching(pair)
    obs.judge("run-1", 0)
    with pytest.raises(DuplicateMessage):
        obs.judge("run-1", 0)
    assert obs.tally.steps == 1


def test_observer_judges_steps_in_order_and_summarises_once_after_the_end(pair: Any) -> None:
    obs = watching(pair)
    obs.judge("run-1", 0)
    with pytest.raises(OutOfTurnMessage):
        obs.judge("run-1", 3)
    with pytest.raises(OutOfTurnMessage):
        obs.check_end("run-1")
    for k in range(1, len(PLAN) + 1):
        obs.judge("run-1", k)
    obs.check_end("run-1")
    obs.summary()
    with pytest.raises(DuplicateMessage):
        obs.check_end("run-1")


def test_observer_refuses_a_change_naming_an_undeclared_predicate_and_still_judges(pair: Any) -> None:
    obs = watcher(pair)
    foo = Change.from_json({"kind": "precondition", "action": "move", "atom": "(foo ?r)", "change": "add"})
    with pytest.raises(MessageError, match="undeclared predicate 'foo'"):
        obs.learn([foo])
    wrong = Change.from_json({"kind": "init", "action": None, "atom": "(at rover0)", "change": "add"})
    with pytest.raises(MessageError, match="takes 2"):
        obs.learn([wrong])
    obs.offer("run-1", (), PLAN)
    obs.switch("run-1")
    assert obs.judge("run-1", 0) is False  # judged with the human model: calibrating surprises


def test_observer_follows_one_run_and_bounds_what_it_keeps(pair: Any) -> None:
    obs = watcher(pair)
    obs.offer("run-1", (), PLAN)
    obs.switch("run-1")
    with pytest.raises(ForeignMessage):
        obs.offer("zzz-1", (), PLAN)
    with pytest.raises(ForeignMessage):
        obs.receive("zzz-1", 0, (BASE,))
    for k in range(2, OFFER_LIMIT + 12):  # 10 more than the bound
        obs.offer(f"run-{k}", (), PLAN)
    assert len(obs.offered) == OFFER_LIMIT and obs.evicted == 10
    assert "run-11" not in obs.offered and obs.is_stale("run-11") and "run-12" in obs.offered
    long_plan = PLAN * (OFFER_STEPS // len(PLAN) // 2)
    obs.offer("run-5000", (), long_plan)
    obs.offer("run-5001", (), long_plan)  # the step budget: everything older goes
    assert list(obs.offered) == ["run-5000", "run-5001"]
    assert obs.evicted == 10 + OFFER_LIMIT + obs.tracker.evicted  # retired ids forgotten are counted too
    with pytest.raises(MessageError, match="beyond the end"):
        obs.receive("run-1", len(PLAN) + 1, (BASE,))
    late = watcher(pair, follow="*")  # history of plans it never received: held, within the bound
    for k in range(HELD_LIMIT + 5):
        late.receive(f"old{k}", 0, (BASE,))
    assert len(late.held) == HELD_LIMIT and late.evicted == 5


BIG = [{"kind": "init", "action": None, "atom": f"(at rover{i} waypoint{i})", "change": "add"} for i in range(900)]


def test_receipts_take_explanations_only_for_steps_the_executor_reached() -> None:
    r = Receipts()
    r.new_plan("run-1", 5)
    r.reach(0)
    assert r.add("run-1", 0, changes_json([BASE]))
    assert not r.add("run-1", 0, changes_json([BASE]))  # heard on /explanation, then with the clearance
    with pytest.raises(OutOfTurnMessage):
        r.add("run-1", 3, changes_json([BASE]))
    with pytest.raises(StaleMessage):
        r.add("run-0", 0, changes_json([BASE]))
    with pytest.raises(DuplicateMessage):
        r.add("run-1", 0, BIG[:1])
    assert r.record() == [{"plan_id": "run-1", "index": 0, "changes": changes_json([BASE])}]


def test_receipts_of_a_long_mission_keep_each_change_once_and_stay_bounded() -> None:
    r = Receipts()
    for seq in range(1, 400):  # a replan every few steps, the same explanation told again and again
        r.new_plan(f"run-{seq}", 20)
        for k in range(20):
            r.reach(k)
            r.add(f"run-{seq}", k, [BIG[(seq * 20 + k) % 50]])
    rec = r.record()
    told = [json.dumps(c, sort_keys=True) for e in rec for c in e["changes"]]
    assert len(set(told)) == 50 and len(rec) <= 21 and r.evicted == 0


def test_forged_explanations_cannot_grow_the_pending_record_past_its_budget() -> None:
    r = Receipts()
    r.new_plan("run-1", 3000)
    r.reach(2999)
    for k in range(3000):
        r.add("run-1", k, BIG[k % 900:k % 900 + 1] * 1 + BIG[:3])
    pending = {"plan_id": "run-1", "step": STEP0, "status": "PENDING", "attempt": 0, "record": r.record()}
    size = len(encode("plan_step", pending).encode("utf-8"))
    assert size <= RECORD_BYTES + 200 < MAX_BYTES
    assert r.evicted > 0 and len(r.record()) + r.evicted == 3000


def test_receipts_keep_what_an_answer_told_once_for_any_step_of_the_current_plan() -> None:
    r = Receipts()
    r.new_plan("run-1", 5)
    r.reach(0)
    assert r.add("run-1", 0, BIG[:1])
    told = changes_json([BASE])
    assert r.tell("run-1", 3, told)  # a why-not about a step ahead: questions may look ahead
    assert not r.tell("run-1", 1, told)  # told already, by an earlier answer: kept once, no error
    assert not r.tell("run-1", 2, [])
    with pytest.raises(StaleMessage):
        r.tell("other-1", 0, BIG[1:2])  # another run's plan
    with pytest.raises(MessageError, match="beyond the end"):
        r.tell("run-1", 6, BIG[1:2])
    assert r.record() == [{"plan_id": "run-1", "index": 0, "changes": BIG[:1]},
                          {"kind": "answer", "plan_id": "run-1", "index": 3, "changes": told}]
    messages.validate("plan_step", {"plan_id": "run-1", "step": STEP0, "status": "PENDING", "record": r.record()})
    r.new_plan("run-2", 5)  # a replan: what the answer told joins what earlier plans told
    assert r.record() == [{"plan_id": "run-1", "index": 0, "changes": BIG[:1] + told}]


def test_an_answer_about_the_plan_before_a_replan_joins_what_earlier_plans_told() -> None:
    # A why-not takes its time on its own thread; the executor may replan before the answer comes.
    r = Receipts()
    r.new_plan("run-1", 5)
    r.reach(0)
    r.new_plan("run-2", 5)
    told = changes_json([BASE])
    assert r.tell("run-1", 3, told)
    assert not r.tell("run-1", 2, told)  # kept once
    assert r.record() == [{"plan_id": "run-1", "index": 0, "changes": told}]
    messages.validate("plan_step", {"plan_id": "run-2", "step": STEP0, "status": "PENDING", "record": r.record()})


def test_forged_answers_cannot_grow_the_pending_record_past_its_budget_nor_evict_this_plans_explanations(
) -> None:
    r = Receipts()
    r.new_plan("run-1", 10)
    r.reach(0)
    r.add("run-1", 0, BIG[:1])
    for k in range(3000):
        r.tell("run-1", k % 11, [{"kind": "init", "action": None, "atom": f"(at rover{k} w{k})", "change": "add"}])
    pending = {"plan_id": "run-1", "step": STEP0, "status": "PENDING", "attempt": 0, "record": r.record()}
    size = len(encode("plan_step", pending).encode("utf-8"))
    assert size <= RECORD_BYTES + 200 < MAX_BYTES
    rec = r.record()
    assert rec[0] == {"plan_id": "run-1", "index": 0, "changes": BIG[:1]}, "the oldest answers go first"
    told = sum(len(e["changes"]) for e in rec if e.get("kind") == "answer")
    assert r.evicted > 0 and told + r.evicted == 3000


def test_observer_lagging_behind_keeps_the_next_plan_and_its_explanation_for_later(pair: Any) -> None:
    obs = watcher(pair)
    obs.offer("run-1", (), PLAN)
    obs.offer("run-2", (), PLAN)  # received before run-1 began: the person lags behind the executor
    obs.receive("run-2", 3, (BASE,))
    assert obs.switch("run-1") == [] and BASE not in obs.changes
    for k in range(len(PLAN) + 1):
        obs.judge("run-1", k)
    obs.switch("run-2")
    assert obs.plan_id == "run-2" and obs.due("run-2", 3) == [None] and BASE in obs.changes


def test_a_forged_explanation_for_a_step_does_not_shut_the_real_one_out(pair: Any) -> None:
    obs = watching(pair)
    noop = Change.from_json({"kind": "init", "action": None, "atom": "(link w0 w1)", "change": "add"})
    obs.receive("run-1", 3, (noop,))  # another node's, first
    obs.receive("run-1", 3, (BASE,))  # the explainer's
    with pytest.raises(DuplicateMessage):
        obs.receive("run-1", 3, (BASE,))  # the same one again
    for k in range(4):
        obs.due("run-1", k)
        obs.judge("run-1", k)
    assert BASE in obs.changes and obs.tally.surprises == 1  # only calibrating (step 0) surprised
