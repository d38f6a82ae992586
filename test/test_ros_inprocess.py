"""In-process tier: the three nodes in one executor on an isolated domain, on the shipped demo scenario."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_ros_support import Recorder, domain_id, timeout_backend, ucs_backend, write_tiny

from oeg_ros import api
from oeg_ros.core.oracle import Oracle

pytestmark = pytest.mark.ros
RUN_TIMEOUT_S = 300.0  # generous: planner calls on a loaded 2-core machine; we wait on a condition


@pytest.fixture(scope="module")
def oracle() -> Any:
    """One planner cache for the module: same models each time, and the nodes only ever add to it."""
    return api.make_oracle("symk", 120.0)


@pytest.fixture(autouse=True)
def _ros_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("ROS_STATIC_PEERS", raising=False)


@pytest.fixture
def run(oracle: Any) -> Iterator[Any]:
    """Return run(strategy): the nodes' traffic, recorded until the mock human's summary."""
    from rclpy.parameter import Parameter

    from oeg_ros.ros.executor import RoverExecutor
    from oeg_ros.ros.explainer import Explainer
    from oeg_ros.ros.mock_human import MockHuman

    opened: list[tuple[Recorder, list[Any]]] = []

    def go(strategy: str, models: dict[str, str] | None = None, explainer_oracle: Any = None,
           other_oracle: Any = None, explainer: dict[str, Any] | None = None) -> Recorder:
        rec = Recorder(domain_id())
        nodes: list[Any] = []
        opened.append((rec, nodes))
        models = models or {}
        robot = {k: v for k, v in models.items() if k.startswith("robot_")}

        def params(**kw: Any) -> list[Parameter]:
            return [Parameter(k, value=v) for k, v in kw.items()]

        nodes.append(Explainer(explainer_oracle or oracle, context=rec.ctx,
                               parameter_overrides=params(strategy=strategy, **models, **(explainer or {}))))
        nodes.append(MockHuman(other_oracle or oracle, context=rec.ctx, parameter_overrides=params(**models)))
        nodes.append(RoverExecutor(other_oracle or oracle, context=rec.ctx,
                                   parameter_overrides=params(step_duration_s=0.0, min_subscribers=3,
                                                              clearance_timeout_s=RUN_TIMEOUT_S, **robot)))
        for n in nodes:
            rec.executor.add_node(n)
        for n in nodes:  # as main_for does: the executor, brought up last, starts the mission
            n.bring_up()
        rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the mock human's summary")
        assert rec.invalid == []
        return rec

    yield go
    for rec, nodes in opened:
        for n in nodes:
            n.close()
            n.destroy_node()
        rec.close()


def test_with_oeg_every_explanation_arrives_before_its_step_and_nothing_surprises(run: Any) -> None:
    rec = run("oeg")
    explanations = rec.of("/explanation")
    assert explanations, "the demo scenario needs explanations"
    assert rec.order_problems() == []
    executing = rec.of("/plan_step", status="EXECUTING")
    assert {e["step"]["index"] for e in explanations} == {s["step"]["index"] for s in executing if s["explained"]}
    assert all(s["cleared"] for s in executing)
    assert all(e["strategy"] == "oeg" and e["minimal"] for e in explanations)
    summary = rec.summaries()[-1]
    assert summary["surprises"] == 0
    assert summary["explanations"] == len(explanations)
    assert summary["features"] == sum(len(e["changes"]) for e in explanations)
    assert summary["steps"] == len(rec.of("/plan")[0]["steps"])
    verdicts = rec.of("/human/feedback", kind="verdict")
    assert len(verdicts) == summary["steps"] + 1 and all(v["explicable"] for v in verdicts)
    # Where the robot waited, on /diagnostics from the executor.
    rec.spin_until(lambda: "run_s" in rec.diag.get("rover_executor", {}), 30, "the executor's timing figures")
    timing = {k: float(rec.diag["rover_executor"][k]) for k in ("first_clearance_s", "waited_s", "run_s")}
    assert 0 < timing["first_clearance_s"] <= timing["run_s"] and 0 < timing["waited_s"] <= timing["run_s"]


def test_without_explanations_the_human_is_surprised(run: Any) -> None:
    rec = run("none")
    assert rec.of("/explanation") == []
    summary = rec.summaries()[-1]
    assert summary["surprises"] >= 1 and summary["explanations"] == 0
    surprising = {v["step"]["index"] for v in rec.of("/human/feedback", kind="verdict") if v["explicable"] is False}
    assert surprising == {s["index"] for s in summary["surprised_at"]}


def test_with_mce_the_whole_explanation_arrives_before_step_0(run: Any) -> None:
    rec = run("mce")
    explanations = rec.of("/explanation")
    assert [e["step"]["index"] for e in explanations] == [0]
    assert rec.order_problems() == []
    first = next(i for i, (t, p) in enumerate(rec.events) if t == "/plan_step" and p["status"] == "EXECUTING")
    assert any(t == "/explanation" for t, _ in rec.events[:first])
    assert rec.summaries()[-1]["surprises"] == 0


def test_planner_timeout_still_clears_each_step_with_a_fallback_flagged_on_diagnostics(
    run: Any, tmp_path: Path
) -> None:
    files = write_tiny(tmp_path)  # the explainer's planner always times out; the others search
    rec = run("oeg", files, Oracle(timeout_backend, timeout=1.0), Oracle(ucs_backend, timeout=5.0))
    explanations = rec.of("/explanation")
    assert [(e["step"]["index"], e["minimal"]) for e in explanations] == [(0, False)]
    assert len(explanations[0]["changes"]) == 2  # nothing touches calibrate: all that remain
    assert all(s["cleared"] for s in rec.of("/plan_step", status="EXECUTING"))
    assert rec.summaries()[-1]["surprises"] == 0
    rec.spin_until(lambda: rec.diag.get("explainer", {}).get("fallbacks") == "1", 30, "the fallback on /diagnostics")
    diag = rec.diag["explainer"]
    assert int(diag["timeouts"]) >= 1 and diag["_level"] == "1" and "fallback" in diag["_message"]


def node_params(**kw: Any) -> list[Any]:
    from rclpy.parameter import Parameter

    return [Parameter(k, value=v) for k, v in kw.items()]


def tiny_run(oracle: Any, rec: Recorder, files: dict[str, str], strategy: str) -> list[Any]:
    """Explainer (with ``strategy``), mock human and executor on the tiny scenario, brought up (3 s steps)."""
    from oeg_ros.ros.executor import RoverExecutor
    from oeg_ros.ros.explainer import Explainer
    from oeg_ros.ros.mock_human import MockHuman

    robot = {k: v for k, v in files.items() if k.startswith("robot_")}
    nodes = [Explainer(oracle, context=rec.ctx, parameter_overrides=node_params(strategy=strategy, **files)),
             MockHuman(oracle, context=rec.ctx, parameter_overrides=node_params(**files)),
             RoverExecutor(oracle, context=rec.ctx, parameter_overrides=node_params(
                 step_duration_s=3.0, min_subscribers=3, clearance_timeout_s=RUN_TIMEOUT_S, **robot))]
    for n in nodes:
        rec.executor.add_node(n)
    for n in nodes:
        n.bring_up()
    return nodes


def ask_why_not_send_from_w1(rec: Recorder) -> tuple[dict[str, Any], dict[str, Any]]:
    """Once step 0 runs, ask why not send the image from w1 before step 3; return the plan and the answer."""
    from oeg_ros.protocol import messages

    rec.spin_until(lambda: bool(rec.of("/plan_step", status="EXECUTING")), RUN_TIMEOUT_S, "step 0 running")
    plan = rec.of("/plan")[0]
    question = {"plan_id": plan["plan_id"], "step": 3, "kind": "why_not",
                "foil": {"action": "communicate", "args": ["rover0", "w1", "w1"]}}
    rec.publish("/human/question", messages.encode("human_question", question))
    rec.spin_until(lambda: bool(rec.of("/explanation", kind="answer")), RUN_TIMEOUT_S, "the answer")
    (answer,) = rec.of("/explanation", kind="answer")
    return plan, answer


def test_a_why_not_answer_that_tells_a_difference_is_learned_and_the_step_it_explains_no_longer_surprises(
    oracle: Any, tmp_path: Path
) -> None:
    """No strategy explains (strategy none), so the person is surprised by calibrating and by step 3, unless they ask.

    Asked during step 0 "why not send the image from w1?", the explainer
    says it cannot: w1 is not a base, which the person did not know. The
    answer tells that difference; the mock human learns it, and driving
    back to the base at step 3 surprises no more.
    """


    files = write_tiny(tmp_path)
    rec = Recorder(domain_id())
    nodes = tiny_run(oracle, rec, files, "none")
    try:
        plan, answer = ask_why_not_send_from_w1(rec)
        assert [s["action"] for s in plan["steps"]][3:] == ["move", "communicate"]
        assert answer["answer"] == "impossible" and answer["result"]["unmet"] == ["(base w1)"]
        assert answer["told"] == [{"kind": "precondition", "action": "communicate", "atom": "(base ?b)",
                                   "change": "add"}]
        rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the mock human's summary")
        surprised = {s["index"] for s in rec.summaries()[-1]["surprised_at"]}
        calibrate = [s["action"] for s in plan["steps"]].index("calibrate")
        assert surprised == {calibrate}, "driving back to the base needed only what the answer told"
        assert rec.invalid == []
    finally:
        for n in nodes:
            n.close()
            n.destroy_node()
        rec.close()


def test_an_explainer_restarted_after_a_why_not_does_not_tell_its_difference_again(
    oracle: Any, tmp_path: Path
) -> None:
    """What a why-not told survives the explainer: the executor's record carries it to the restarted one.

    With oeg the difference "sending needs a base" is explained just before
    driving back at step 3. Asked during step 0 "why not send the image from
    w1?", the explainer tells it in its answer instead. The explainer is then
    killed and restarted: it must learn from the executor's record that the
    person was told, so step 3 comes with no explanation, and the mock human
    (who learned it from the answer) is still never surprised.
    """

    from oeg_ros.protocol import messages
    from oeg_ros.ros.explainer import Explainer

    files = write_tiny(tmp_path)
    rec = Recorder(domain_id())
    base = {"kind": "precondition", "action": "communicate", "atom": "(base ?b)", "change": "add"}
    nodes = tiny_run(oracle, rec, files, "oeg")
    first = nodes[0]
    try:
        plan, answer = ask_why_not_send_from_w1(rec)
        assert answer["told"] == [base]
        asked = len(rec.events)
        # The next announcement comes a step later: by then the executor has long taken the answer in.
        rec.spin_until(lambda: any(t == "/plan_step" and p["status"] == "PENDING" for t, p in rec.events[asked:]),
                       RUN_TIMEOUT_S, "the next PENDING")
        rec.executor.remove_node(first)
        first.close()
        first.destroy_node()
        nodes.remove(first)
        restarted_at = len(rec.events)
        started = {p["step"]["index"] for p in rec.of("/plan_step", status="EXECUTING")}
        assert 3 not in started, "the restart must come before the step the answer explained"
        again = Explainer(oracle, context=rec.ctx, parameter_overrides=node_params(strategy="oeg", **files))
        nodes.append(again)
        rec.executor.add_node(again)
        again.bring_up()
        rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the mock human's summary")
        later = [p for t, p in rec.events[restarted_at:] if t == "/explanation" and not messages.is_answer(p)]
        assert [p for p in later if base in p["changes"]] == [], "the restarted explainer said it again"
        assert messages.changes_from_json([base])[0] in again.session.known
        summary = rec.summaries()[-1]
        assert summary["surprises"] == 0
        assert rec.invalid == []
    finally:
        for n in nodes:
            n.close()
            n.destroy_node()
        rec.close()


def test_a_proof_that_never_ends_is_cut_at_max_wait_with_a_safe_explanation_counted_on_diagnostics(
    run: Any, tmp_path: Path
) -> None:
    import threading

    release = threading.Event()

    def stuck(model: Any, state: Any, timeout: float) -> Any:  # the explainer's every proof runs for ever
        release.wait(RUN_TIMEOUT_S)
        return ucs_backend(model, state, timeout)

    files = write_tiny(tmp_path)
    try:
        rec = run("oeg", files, Oracle(stuck, timeout=RUN_TIMEOUT_S), Oracle(ucs_backend, timeout=5.0),
                  explainer={"max_wait_s": 0.5})
        explanations = rec.of("/explanation")
        assert [(e["step"]["index"], e["minimal"], e.get("reason")) for e in explanations] == [(0, False, "deadline")]
        assert len(explanations[0]["changes"]) == 2  # nothing was proved: every untold difference
        assert rec.summaries()[-1]["surprises"] == 0
        rec.spin_until(lambda: rec.diag.get("explainer", {}).get("deadlines") == "1", 30,
                       "the deadline on /diagnostics")
        assert rec.diag["explainer"]["deadline_features"] == "2"
    finally:
        release.set()
