"""The generic narrator on foreign IPC domains, over real explanations (SymK, strategy oeg).

Each human model is the IPC domain with one belief edited (stated below), so
the explanations are the ones the explainer would really give. Every
sentence must keep the rules of docs/lexicon.md (test_core_lexicon.check_words)
and name the step it precedes with its objects.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from conftest import PLANNER, close_oracle
from test_core_lexicon import check_words

from oeg_ros import api
from oeg_ros.core.model import Step
from oeg_ros.core.narration import Narrator

DATA = Path(__file__).resolve().parent / "data" / "ipc"


@dataclass(frozen=True)
class Case:
    domain: str
    problem: str
    belief: str  # what the human wrongly believes
    edits: tuple[tuple[str, str], ...]  # (robot text, human text) in the domain file


CASES = {
    "gripper": Case("gripper", "prob01.pddl", "a gripper holds any number of balls", (
        ("(at ?obj ?room) (at-robby ?room) (free ?gripper))", "(at ?obj ?room) (at-robby ?room))"),
        ("(not (free ?gripper))))", "))"),
    )),
    "blocks": Case("blocks", "probBLOCKS-4-0.pddl", "a block can be stacked straight from the table", (
        (":precondition (and (holding ?x) (clear ?y))", ":precondition (and (clear ?y))"),
    )),
    "satellite": Case("satellite", "p01-pfile1.pddl", "an instrument takes images without calibration", (
        ("(mode ?m)  (calibrated ?i) (on_board ?i ?s)", "(mode ?m) (on_board ?i ?s)"),
    )),
    "driverlog": Case("driverlog", "pfile1.pddl", "a truck drives without a driver on board", (
        ("(at ?truck ?loc-from)\n   (driving ?driver ?truck) (link", "(at ?truck ?loc-from)\n   (link"),
    )),
    "ferry": Case("ferry", "p-10locs-5cars.pddl", "the ferry takes any number of cars", (
        ("(at ?car ?loc) (at-ferry ?loc) (empty-ferry))", "(at ?car ?loc) (at-ferry ?loc))"),
    )),
}


def human_domain(case: Case, out: Path) -> Path:
    text = (DATA / case.domain / "domain.pddl").read_text()
    for old, new in case.edits:
        assert old in text, f"{case.domain}: the edit for '{case.belief}' no longer applies"
        text = text.replace(old, new)
    path = out / f"{case.domain}-human.pddl"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def explained(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Any, dict[str, Any]]]:
    """Explain each case once (oeg, tie-robust) and keep the models and the JSON result."""
    out = tmp_path_factory.mktemp("ipc")
    results = {}
    for name, case in CASES.items():
        rd, rp = DATA / case.domain / "domain.pddl", DATA / case.domain / case.problem
        robot, human = api.load_pair(rd, rp, human_domain(case, out), rp)
        oracle = api.make_oracle(PLANNER, 120.0)
        try:
            run = api.explain(robot, human, "oeg", oracle)
            results[name] = (robot, run.to_json(Narrator(robot)))
        finally:
            close_oracle(oracle)
    return results


@pytest.mark.parametrize("name", sorted(CASES))
def test_generic_sentences_on_ipc_domains_read_as_words(name: str, explained: dict[str, Any]) -> None:
    robot, data = explained[name]
    assert data["explanations"], f"{name}: the edited belief must need explaining"
    n = Narrator(robot)
    for e in data["explanations"]:
        text = e["text"]
        check_words(text, robot)
        step = data["plan"][e["step"]] if e["step"] < len(data["plan"]) else None
        lead = text.split(": ", 1)[0]
        if step:
            assert lead == f"Before I {n.action_phrase(Step(step['action'], tuple(step['args'])))}", text
            assert re.search(r"\b(" + "|".join(map(re.escape, step["args"])) + r")\b", lead), text
        else:
            assert lead == "Before I report that I am done"


def test_gripper_says_which_step_it_precedes_and_names_the_gripper(explained: dict[str, Any]) -> None:
    robot, data = explained["gripper"]
    first = data["explanations"][0]
    assert data["plan"][first["step"]]["action"] == "move"
    text = first["text"]
    moved = data["plan"][first["step"]]["args"]
    assert text.startswith(f"Before I move from {moved[0]} to {moved[1]}:"), text
    # Both grippers are used by the plan's picks, so the parameter stays a noun of its own.
    assert "with a gripper" in text and "the gripper is free" in text, text
    assert "the gripper is no longer free" in text, text


def test_untyped_parameters_read_as_their_typing_predicate(explained: dict[str, Any]) -> None:
    robot, _ = explained["gripper"]
    n = Narrator(robot)
    assert (n.noun("pick", "?obj"), n.noun("pick", "?room"), n.noun("pick", "?gripper")) == ("ball", "room", "gripper")
    robot, _ = explained["driverlog"]
    assert Narrator(robot).noun("drive-truck", "?loc-from") == "location"


def test_a_parameter_every_step_agrees_on_is_bound_to_its_object(explained: dict[str, Any]) -> None:
    robot, data = explained["gripper"]
    from oeg_ros.core.features import Change, Feature, Kind

    plan = [Step(s["action"], tuple(s["args"])) for s in data["plan"]]
    picks = {s.args[1] for s in plan if s.action == "pick"}
    assert len(picks) == 1, "prob01: every ball is picked in the same room"
    at_robby = Change(Feature(Kind.PRECONDITION, "pick", ("at-robby", "?room")), "remove")
    move = next(s for s in plan if s.action == "move")
    text = Narrator(robot).sentence([at_robby], move, plan)
    assert f"robby is not at {next(iter(picks))}" in text, text


def test_the_ends_of_a_move_and_what_the_robot_holds_read_as_english(explained: dict[str, Any]) -> None:
    _, sat = explained["satellite"]
    first = sat["explanations"][0]
    step = sat["plan"][first["step"]]
    assert step["action"] == "turn_to"  # turn_to(?s ?d_new ?d_prev): the new direction, then the old one
    s, new, prev = step["args"]
    assert first["text"].startswith(f"Before I turn {s} from {prev} to {new}:"), first["text"]
    _, blocks = explained["blocks"]
    assert "when I am holding" in blocks["explanations"][0]["text"]


def test_driverlog_says_what_the_truck_needs_in_words(explained: dict[str, Any]) -> None:
    """Before the lexicon: "I can only drive truck with truck1 and driver1 when driving(driver1, truck1)"."""
    _, drive = explained["driverlog"]
    texts = [e["text"] for e in drive["explanations"]]
    assert texts == ["Before I walk driver1 from s1 to p1-0: I can only drive truck1 with driver1 when driver1 is "
                     "driving truck1."], texts


def test_ferry_says_the_ferry_must_be_empty(explained: dict[str, Any]) -> None:
    _, ferry = explained["ferry"]
    text = ferry["explanations"][0]["text"]
    # The 0-ary empty-ferry: no car of the plan is the one to board, so the car stays a noun.
    assert text.endswith(": I can only board a car when the ferry is empty."), text
