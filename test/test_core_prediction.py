"""The human-study measure: the share of the robot's actions in the plan the human model predicts."""

from __future__ import annotations

from typing import Any

import pytest
from test_ros_session import PLAN, pair, session  # noqa: F401 - pair is a fixture
from test_ros_support import ucs_backend

from oeg_ros.core.model import Step
from oeg_ros.core.oracle import Oracle
from oeg_ros.core.prediction import overall, predicted_plan, share
from oeg_ros.human.observer import Observer, prediction_line
from oeg_ros.protocol import messages

A, B, C = Step("a", ()), Step("b", ()), Step("c", ())


def test_share_counts_the_robot_s_remaining_actions_as_a_multiset() -> None:
    assert share([A, B, A], [A, B, A]) == 1.0
    assert share([A, B, A], [B, A]) == pytest.approx(2 / 3), "a repeated action must be predicted as often"
    assert share([A, B], [C]) == 0.0 and share([A], None) == 0.0 and share([], None) == 1.0
    assert overall([1.0, 0.5, None]) == 0.75 and overall([None]) is None


def watch(pair: tuple[Any, Any], told: bool) -> dict[str, Any]:  # noqa: F811
    """Let an observer watch the tiny plan, told the oeg explanations (or not); return its summary."""
    expl = session(pair)
    expl.start_plan("run-1", (), PLAN)
    obs = Observer(pair[1], Oracle(ucs_backend, timeout=5.0))
    obs.offer("run-1", (), PLAN)
    obs.switch("run-1")
    for k in range(len(PLAN) + 1):
        given = expl.clear("run-1", k).explanation
        if given is not None and told:
            obs.receive("run-1", k, given.changes)
        obs.due("run-1", k)
        obs.judge("run-1", k)
        if k < len(PLAN):
            obs.predict("run-1", k)
    return obs.summary()


def test_explained_human_predicts_more_of_the_robot_s_plan_than_an_unexplained_one(pair: Any) -> None:  # noqa: F811
    told, untold = watch(pair, True), watch(pair, False)
    assert len(told["predicted_shares"]) == len(PLAN) == len(untold["predicted_shares"])
    # Told everything before step 3, the human predicts the rest exactly from there on.
    assert told["predicted_shares"][3:] == [1.0, 1.0]
    assert untold["predicted_shares"][0] < 1.0, "without calibration the human predicts a shorter plan"
    assert told["predicted_share"] > untold["predicted_share"]
    messages.validate("human_feedback", told)
    assert prediction_line(told).startswith(f"predicted share: {told['predicted_share']:.3f} (per step: ")


def test_prediction_is_an_optimal_plan_of_the_human_model_preferring_the_robot_s(pair: Any) -> None:  # noqa: F811
    robot, human = pair
    oracle = Oracle(ucs_backend, timeout=5.0)
    assert predicted_plan(oracle, robot, robot.init, PLAN) == PLAN
    mine = predicted_plan(oracle, human, human.init, PLAN)
    assert mine is not None and len(mine) < len(PLAN), "the human skips calibrating and driving back"


def test_a_long_mission_keeps_the_last_shares_and_averages_every_one() -> None:
    from oeg_ros.human.observer import SHARES_KEPT, Tally

    tally = Tally()
    values = [(i % 4) / 4 for i in range(SHARES_KEPT + 500)]
    for v in values:
        tally.add_share(v)
    tally.add_share(None)  # a step whose share could not be computed counts in neither
    assert len(tally.shares) == SHARES_KEPT and tally.shares[-1] is None
    assert tally.mean_share == round(sum(values) / len(values), 3)
