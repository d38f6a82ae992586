"""``oeg study``: the study file, the assignment, the participants' API over real HTTP, the store, simulated runs.

The tiny rover scenario (test_ros_support) is the study; its plan and
explanations come from the suite's reference planner, so nothing here
starts a planner process.
"""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Any

import aiohttp
import pytest
from conftest import checking_oracle
from study_support import serving, write_study

from oeg_ros import api
from oeg_ros.core.errors import UsageError
from oeg_ros.core.model import Step
from oeg_ros.human.study.config import TLX_ITEMS, load_study
from oeg_ros.human.study.scenario import load_or_build
from oeg_ros.human.study.simulate import Mind, simulate
from oeg_ros.human.study.store import Store

ALL = ["oeg", "oeg-minimal", "mce", "mme", "none"]


async def post(base: str, name: str, body: dict[str, Any], headers: dict[str, str] | None = None
               ) -> tuple[int, dict[str, Any]]:
    async with aiohttp.ClientSession() as s, s.post(f"{base}api/{name}", json=body, headers=headers or {}) as r:
        try:
            return r.status, await r.json(content_type=None)
        except json.JSONDecodeError:
            return r.status, {"text": await r.text()}


def call(base: str, name: str, body: dict[str, Any], headers: dict[str, str] | None = None
         ) -> tuple[int, dict[str, Any]]:
    return asyncio.run(post(base, name, body, headers))


def ok(base: str, name: str, body: dict[str, Any]) -> dict[str, Any]:
    status, data = call(base, name, body)
    assert status == 200, data
    return data


def test_assignment_is_balanced_in_every_block_and_the_same_for_a_seed(tmp_path: Path) -> None:
    study = load_study(write_study(tmp_path, conditions=["oeg", "mce", "none"], participants_per_condition=4))
    order = study.assignment()
    assert len(order) == study.slots == 12
    for j in range(1, 5):
        assert sorted(order[: 3 * j]) == sorted(["oeg", "mce", "none"] * j), "every block holds each condition once"
    assert order == study.assignment()
    other = load_study(write_study(tmp_path, conditions=["oeg", "mce", "none"], participants_per_condition=4, seed=8))
    assert other.assignment() != order


@pytest.mark.parametrize("field, value, message", [
    ("conditions", ["oeg", "magic"], "unknown condition 'magic'"),
    ("human_domain", "nowhere.pddl", "human_domain: no file"),
    ("participants_per_condition", 0, "participants_per_condition must be an integer of at least 1"),
    ("explicability", "maybe", "explicability must be one of"),
    ("colour", "blue", "unknown field(s) colour"),
])
def test_a_bad_study_file_is_refused_naming_the_field(tmp_path: Path, field: str, value: Any, message: str) -> None:
    with pytest.raises(UsageError, match="study .*study.yaml: " + message.replace("(", r"\(").replace(")", r"\)")):
        load_study(write_study(tmp_path, **{field: value}))


def test_the_scenario_has_each_conditions_explanations_and_the_robots_action_among_the_choices(tmp_path: Path
                                                                                              ) -> None:
    with serving(write_study(tmp_path, conditions=ALL), tmp_path / "db.sqlite") as server:
        sc = server.handlers.scenario
    assert sc.steps == 5
    assert sc.explanation_steps("oeg") == [0, 3] and sc.explanation_steps("mce") == [0]
    assert sc.explanation_steps("none") == []
    assert [len(e["features"]) for e in sc.explanations("mce", 0)] == [2]
    for k, action in enumerate(sc.plan):
        assert action in sc.options(k), f"the robot's step {k} is one of the choices"
    said = [e["sentence"] for c in ALL for e in sc.explanations(c, 5)]
    assert said and not any(s.startswith("Before I") for s in said), "the next action is not given away"
    assert "<svg" in sc.picture and "w0" in sc.picture and "Goals" in sc.picture


def test_applicable_steps_are_the_ground_actions_whose_preconditions_hold(tmp_path: Path) -> None:
    study = load_study(write_study(tmp_path))
    robot, human = api.load_pair(study.robot_domain, study.robot_problem, study.human_domain)
    assert api.applicable_steps(robot, robot.init) == (Step("calibrate", ("rover0", "cam0", "w0")),
                                                       Step("move", ("rover0", "w0", "w1")))
    # The human believes an image needs no calibration.
    assert Step("take_image", ("rover0", "cam0", "w0")) in api.applicable_steps(human, human.init)


def test_a_participant_goes_through_the_study_and_every_answer_is_stored_when_given(tmp_path: Path) -> None:
    db = tmp_path / "db.sqlite"
    with serving(write_study(tmp_path), db) as server:
        base = server.url
        state = ok(base, "join", {"consent": True})
        code = state["code"]
        assert state["phase"] == "intro" and len(code) == 11
        state = ok(base, "intro", {"code": code})
        robot = []
        while state["phase"] == "task":
            reply = ok(base, "predict", {"code": code, "step": state["step"], "choice": state["options"][0]})
            robot.append(reply["robot"])
            assert [a.kind for a in Store(db).answers(code)][-1] == "predict", "the next step is not shown yet"
            state = ok(base, "state", {"code": code})  # the page's "Next": the step is shown now
            assert state == reply["state"]
        assert robot == server.handlers.scenario.plan
        for i, item in enumerate(TLX_ITEMS):
            assert state == {"code": code, "steps": 5, "phase": "tlx", "item": item, "answered": i}
            state = ok(base, "tlx", {"code": code, "item": item, "value": 5 * i})
        assert state["phase"] == "comment"
        assert ok(base, "comment", {"code": code, "text": "fine"})["phase"] == "done"
        stored = Store(db).answers(code)
    kinds = [(a.kind, a.item) for a in stored]
    assert kinds == [("consent", ""), ("intro", ""), ("shown", "0"),
                     *[x for k in range(5) for x in (("predict", str(k)), ("shown", str(k + 1)))][:-1],
                     *[("tlx", i) for i in TLX_ITEMS], ("comment", "")]
    assert [a.value for a in stored if a.kind == "tlx"] == [0, 5, 10, 15, 20]
    assert all(b.t >= a.t for a, b in zip(stored, stored[1:]))


def test_an_answer_cannot_be_given_twice_out_of_turn_or_out_of_range(tmp_path: Path) -> None:
    with serving(write_study(tmp_path), tmp_path / "db.sqlite") as server:
        base = server.url
        assert call(base, "join", {"consent": False})[0] == 400
        code = ok(base, "join", {"consent": True})["code"]
        assert call(base, "tlx", {"code": code, "item": "mental", "value": 50})[0] == 409, "not before the task"
        state = ok(base, "intro", {"code": code})
        assert call(base, "intro", {"code": code})[0] == 409
        status, data = call(base, "predict", {"code": code, "step": 0, "choice": "(fly rover0 to mars)"})
        assert status == 400 and "not one of the choices" in data["error"]
        ok(base, "predict", {"code": code, "step": 0, "choice": None})
        status, data = call(base, "predict", {"code": code, "step": 0, "choice": state["options"][0]})
        assert status == 409 and "not the current step 1" in data["error"]
        for k in range(1, 5):
            ok(base, "predict", {"code": code, "step": k, "choice": None})
        assert call(base, "tlx", {"code": code, "item": "mental", "value": 33})[0] == 400, "steps of 5"
        assert call(base, "tlx", {"code": code, "item": "effort", "value": 30})[0] == 409, "items in order"
        for item in TLX_ITEMS:
            ok(base, "tlx", {"code": code, "item": item, "value": 100})
        ok(base, "comment", {"code": code, "text": ""})
        status, data = call(base, "comment", {"code": code, "text": "again"})
        assert status == 409 and "finished" in data["error"]
        assert call(base, "state", {"code": "NOONE-NOONE"})[0] == 404
        assert ok(base, "state", {"code": code}) == {"code": code, "steps": 5, "phase": "done"}


def test_the_study_is_full_after_its_slots_and_a_participant_sees_only_their_own_state(tmp_path: Path) -> None:
    with serving(write_study(tmp_path, participants_per_condition=1), tmp_path / "db.sqlite") as server:
        a = ok(server.url, "join", {"consent": True})
        b = ok(server.url, "join", {"consent": True})
        status, data = call(server.url, "join", {"consent": True})
        assert status == 409 and "full" in data["error"]
        ok(server.url, "intro", {"code": a["code"]})
        assert ok(server.url, "state", {"code": b["code"]})["phase"] == "intro"
        assert b["code"] not in json.dumps(ok(server.url, "state", {"code": a["code"]}))
        conditions = {p.condition for p in server.handlers.store.participants()}
    assert conditions == {"oeg", "mce"}


def test_a_restarted_server_resumes_from_the_database_without_planning_again(tmp_path: Path) -> None:
    path, db = write_study(tmp_path), tmp_path / "db.sqlite"
    with serving(path, db) as server:
        code = ok(server.url, "join", {"consent": True})["code"]
        state = ok(server.url, "intro", {"code": code})
        ok(server.url, "predict", {"code": code, "step": 0, "choice": state["options"][0]})

    def no_planner() -> Any:
        raise AssertionError("the scenario is read from the database")

    store = Store(db)
    load_or_build(load_study(path), store, no_planner)
    store.close()
    with serving(path, db) as server:
        state = ok(server.url, "state", {"code": code})
    assert state["phase"] == "task" and state["step"] == 1 and len(state["history"]) == 1
    # The same database with a changed study is refused: its answers belong to the first version.
    changed = write_study(tmp_path, intro="Another text.")
    with pytest.raises(UsageError, match="another version of study 'tiny'"):
        with serving(changed, db):
            pass


def test_the_study_server_refuses_other_sites_rebound_names_floods_and_a_missing_token(tmp_path: Path) -> None:
    path = write_study(tmp_path)
    with serving(path, tmp_path / "db.sqlite", answers_per_s=1.0) as server:
        base, port = server.url, server.port
        status, data = call(base, "join", {"consent": True}, {"Origin": "http://evil.example"})
        assert status == 403 and "Origin" in data["text"]
        status, data = call(base, "join", {"consent": True}, {"Host": f"attacker.example:{port}"})
        assert status == 403 and "Host" in data["text"]
        assert server.handlers.store.participants() == [], "nothing was stored for the forged requests"
        code = ok(base, "join", {"consent": True})["code"]
        statuses = [call(base, "state", {"code": code})[0] for _ in range(30)]
        assert statuses[:19].count(200) == 19 and 429 in statuses, "a burst of 20, then one per second"
    token = "a-token-for-this-test-000"
    with serving(path, tmp_path / "db.sqlite", token=token) as server:
        root = server.url.split("?")[0]
        assert server.url.endswith(f"?token={token}")
        assert call(root, "join", {"consent": True})[0] == 403
        assert asyncio.run(post(root, f"join?token={token}", {"consent": True}))[0] == 200


def test_simulated_participants_answer_through_the_api_and_bounded_memory_loses_up_front_changes(
        tmp_path: Path) -> None:
    path = write_study(tmp_path, conditions=["oeg", "mce"], participants_per_condition=1)
    study = load_study(path)
    full = simulate(study, str(tmp_path / "full.sqlite"), 2, checking_oracle)
    one = simulate(study, str(tmp_path / "one.sqlite"), 4, checking_oracle, mind=Mind(per_message=1))
    from oeg_ros.human.study.analysis import load, summarize

    assert len(full) == 2 and len(one) == 4
    s_full, s_one = summarize(load(tmp_path / "full.sqlite")), summarize(load(tmp_path / "one.sqlite"))
    assert s_full["oeg"]["share"]["mean"] == s_full["mce"]["share"]["mean"] == 1.0, "the mock human predicts all"
    # MCE says both changes before step 0; remembering one, the simulated human misses why the rover calibrates.
    assert s_one["oeg"]["share"]["mean"] == 1.0 and s_one["mce"]["share"]["mean"] < 1.0
    assert s_one["mce"]["kept"] == s_one["oeg"]["kept"] == 2
    stored = Store(tmp_path / "one.sqlite")
    comments = [a.value for a in stored.answers() if a.kind == "comment"]
    stored.close()
    assert comments == ["simulated: bounded memory (last all changes, 1 per message)"] * 4


def test_oeg_study_simulate_then_analyze_writes_the_report_and_names_a_missing_database(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from oeg_ros.core.errors import Exit
    from oeg_ros.tools.cli import main

    study, db, out = write_study(tmp_path), tmp_path / "sim.sqlite", tmp_path / "report"
    assert main(["study", "simulate", str(study), "--participants", "3", "--db", str(db)]) == Exit.OK
    assert main(["study", "analyze", str(db), "--out", str(out)]) == Exit.OK
    text = (out / "report.md").read_text()
    first = load_study(study).assignment()[2]  # the first block has one of each; the next begins with this one
    other = "mce" if first == "oeg" else "oeg"
    assert "3 participants joined" in text and f"| {first} | 2 | 2 |" in text and f"| {other} | 1 | 1 |" in text
    assert f"- {first}: simulated: mock human (remembers everything) (×2)" in text
    capsys.readouterr()
    assert main(["study", "analyze", str(tmp_path / "none.sqlite"), "--out", str(out)]) == Exit.USAGE
    assert "no study database" in capsys.readouterr().err
