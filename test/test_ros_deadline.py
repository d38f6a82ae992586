"""The wait bound: a PENDING step whose check runs past ``max_wait_s`` is cleared with a safe explanation.

No ROS and no sleeps: a fake clock says when the bound has passed, and a
gated planner stands for a proof that runs long (it blocks until released).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import pytest
from test_ros_session import BASE, PLAN, run_plan, watch
from test_ros_support import ucs_backend, write_tiny

from oeg_ros import api
from oeg_ros.core.deadline import safe_changes
from oeg_ros.core.features import Change, delta
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.strategies import Reconciler
from oeg_ros.human.observer import Observer
from oeg_ros.protocol.session import Session
from oeg_ros.recording.transcript import note_line

CALIBRATED = Change.from_json({"kind": "precondition", "action": "take_image", "atom": "(calibrated ?c)",
                               "change": "add"})


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any]:
    files = write_tiny(tmp_path_factory.mktemp("tiny"))
    return api.load_pair(files["robot_domain"], files["robot_problem"], files["human_domain"])


class Gate:
    """A planner that answers until ``hold()`` says so, then blocks until released (a proof in flight)."""

    def __init__(self, hold: Callable[[], bool] = lambda: True) -> None:
        self.hold = hold
        self.blocked, self.release = threading.Event(), threading.Event()

    def __call__(self, model: Any, state: Any, timeout: float) -> Any:
        if not self.release.is_set() and self.hold():
            self.blocked.set()
            assert self.release.wait(60), "the test never released the planner"
        return ucs_backend(model, state, timeout)


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def gated_session(pair: tuple[Any, Any], gate: Gate, clock: Clock, strategy: str = "oeg") -> Session:
    return Session(pair[0], pair[1], Oracle(gate, timeout=5.0), strategy, max_wait_s=2.0, clock=clock)


def scan_in_background(s: Session) -> tuple[threading.Thread, list[str]]:
    """Run one work() call on its own thread, as the explainer's scan thread does; return it and its result."""
    out: list[str] = []
    t = threading.Thread(target=lambda: out.append(s.work().what), daemon=True)
    t.start()
    return t, out


def test_a_step_waiting_past_the_bound_gets_every_untold_difference_flagged_deadline(pair: Any) -> None:
    gate, clock = Gate(), Clock()
    s = gated_session(pair, gate, clock)
    s.start_plan("run-1", (), PLAN)
    assert s.pending("run-1", 0) is None
    worker, what = scan_in_background(s)
    assert gate.blocked.wait(30)  # the first proof is in flight and will not finish
    clock.now += 1.9
    assert s.overdue() == ()  # within the bound: the step keeps waiting
    clock.now += 0.2
    (clearance,) = s.overdue()
    expl = clearance.explanation
    assert expl is not None and clearance.index == 0
    assert set(expl.changes) == set(delta(*pair)) and not expl.minimal and expl.reason == "deadline"
    assert expl.payload()["reason"] == "deadline" and expl.payload()["minimal"] is False
    assert clearance.status_payload()["reason"] == "deadline"
    assert (s.deadlines, s.deadline_features) == (1, 2)
    assert s.overdue() == ()  # cleared once
    gate.release.set()
    worker.join(30)
    assert what == ["superseded"]  # the cut-short scan's result is dropped, not published
    # The human model is M^R now: the rest of the plan needs nothing and no scan.
    assert run_plan(s, "run-1", 1) == {} and not s.has_work()
    obs = Observer(pair[1], Oracle(ucs_backend, timeout=5.0))
    assert watch(obs, "run-1", PLAN, {0: expl}) == []  # the mock human accepts it: no surprise
    assert "safe" in note_line(expl.payload())


def test_a_smaller_set_is_given_when_a_completed_check_already_proved_it(pair: Any) -> None:
    s: Session | None = None

    def proved() -> bool:  # block the first call made once step 0 is proved explicable with "calibrated"
        assert s is not None and s._rec is not None
        return s._rec.judge.proved(s._rec.model({CALIBRATED}), 0) is True

    gate, clock = Gate(proved), Clock()
    # Without the oracle's cache every check is a planner call (the judge's own memo stays): the check
    # of M^R that follows the proof would otherwise be answered from the robot's cached optimum.
    s = Session(pair[0], pair[1], Oracle(gate, timeout=5.0, use_cache=False), "oeg", max_wait_s=2.0, clock=clock)
    s.start_plan("run-1", (), PLAN)
    assert s.pending("run-1", 0) is None
    worker, what = scan_in_background(s)
    assert gate.blocked.wait(30)  # oeg still checks that later changes cannot undo it
    clock.now += 2.5
    (clearance,) = s.overdue()
    expl = clearance.explanation
    assert expl is not None and expl.changes == (CALIBRATED,) and expl.reason == "deadline"
    gate.release.set()
    worker.join(30)
    assert what == ["superseded"]
    # The scan went on from M^H + calibrated: step 3 still gets its own, minimal, explanation.
    later = run_plan(s, "run-1", 1)
    assert sorted(later) == [3] and later[3].changes == (BASE,) and later[3].minimal
    obs = Observer(pair[1], Oracle(ucs_backend, timeout=5.0))
    assert watch(obs, "run-1", PLAN, {0: expl, **later}) == []


def test_a_later_step_past_the_bound_gets_what_is_left_and_the_earlier_explanation_stays(pair: Any) -> None:
    calls = {"n": 0}
    gate, clock = Gate(lambda: calls["n"] > 0), Clock()
    s = Session(pair[0], pair[1], Oracle(gate, timeout=5.0, use_cache=False), "oeg", max_wait_s=2.0, clock=clock)
    s.start_plan("run-1", (), PLAN)
    first = s.clear("run-1", 0).explanation
    assert first is not None and first.minimal and first.changes == (CALIBRATED,)
    calls["n"] = 1  # from now on every proof runs long
    assert s.pending("run-1", 1) is None  # every check is a planner call here
    worker, _ = scan_in_background(s)
    assert gate.blocked.wait(30)
    clock.now += 3.0
    (clearance,) = s.overdue()
    # No completed check covers step 1 yet, so what is left is given; step 0's explanation stays as it was.
    assert clearance.index == 1 and clearance.explanation is not None
    assert clearance.explanation.changes == (BASE,) and clearance.explanation.reason == "deadline"
    gate.release.set()
    worker.join(30)
    assert s.known == set(delta(*pair)) and s.deadlines == 1 and s.given[0] == first
    assert run_plan(s, "run-1", 2) == {}


def test_without_a_bound_a_waiting_step_never_times_out(pair: Any) -> None:
    clock = Clock()
    s = Session(pair[0], pair[1], Oracle(ucs_backend, timeout=5.0), "oeg", clock=clock)
    s.start_plan("run-1", (), PLAN)
    assert s.pending("run-1", 0) is None
    clock.now += 10_000
    assert s.overdue() == () and s.deadlines == 0


def test_mce_past_the_bound_before_step_0_gets_everything_once(pair: Any) -> None:
    gate, clock = Gate(), Clock()
    s = gated_session(pair, gate, clock, "mce")
    s.start_plan("run-1", (), PLAN)
    assert s.pending("run-1", 0) is None
    worker, _ = scan_in_background(s)
    assert gate.blocked.wait(30)
    clock.now += 2.0
    (clearance,) = s.overdue()
    assert clearance.explanation is not None and set(clearance.explanation.changes) == set(delta(*pair))
    gate.release.set()
    worker.join(30)
    assert run_plan(s, "run-1", 1) == {}


# -- the safe set itself (core) --------------------------------------------------------------


def test_safe_changes_rest_only_on_completed_checks(pair: Any) -> None:
    rec = Reconciler(pair[0], pair[1], PLAN, Oracle(ucs_backend, timeout=5.0))
    nothing = safe_changes(rec, (), 0)
    assert not nothing.proved and set(nothing.changes) == set(rec.relevant)
    assert not rec.judge.explicable(rec.model({BASE}), 0)  # a completed check that refutes: never used
    assert not safe_changes(rec, (), 0).proved
    assert rec.judge.explicable(rec.model({CALIBRATED}), 0)
    smaller = safe_changes(rec, (), 0)
    assert smaller.proved and smaller.changes == (CALIBRATED,)
    # What the human knows already is never given again, and a proof for another step does not count.
    assert safe_changes(rec, {CALIBRATED}, 3).changes == (BASE,)
    assert safe_changes(rec, set(rec.relevant), 3).changes == ()


# -- the flag on the command line -----------------------------------------------------------


def test_demo_and_online_bench_hand_the_wait_bound_to_the_explainer_and_refuse_a_negative_one(tmp_path: Any) -> None:
    import argparse

    from oeg_ros.core.errors import Exit
    from oeg_ros.tools.bench_online import demo_args
    from oeg_ros.tools.cli import build_parser, main
    from oeg_ros.tools.demo import commands

    assert "max_wait_s:=2.0" in commands(build_parser().parse_args(["demo", "--max-wait", "2"]))["explainer"]
    assert "max_wait_s:=0.0" in commands(build_parser().parse_args(["demo"]))["explainer"]  # off by default
    bench = argparse.Namespace(planner="symk", timeout=60.0, step_duration=1.0, max_wait=2.0, run_timeout=99.0,
                               domain_id=None)
    online = demo_args(tmp_path / "d.pddl", tmp_path / "p.pddl", tmp_path / "h.pddl", bench)
    assert (online.max_wait, online.step_duration, online.strategy) == (2.0, 1.0, "oeg")
    assert main(["demo", "--max-wait", "-1"]) == Exit.USAGE
