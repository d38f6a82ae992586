"""The generic narrator on foreign IPC domains, over real explanations (SymK, strategy oeg).

Each human model is the IPC domain with one belief edited (stated below), so
the explanations are the ones the explainer would really give. Every
sentence must read as English about the domain: no ``(an object)``, no raw
``?x``, the step it precedes named in words, and each change's action and
predicate named in words.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from conftest import PLANNER, close_oracle

from oeg_ros import api
from oeg_ros.core.features import Change
from oeg_ros.core.narration import Narrator, words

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
    for e in data["explanations"]:
        text = e["text"]
        assert "(an object)" not in text and "an object" not in text
        assert not re.search(r"\?\w", text), text
        assert "{" not in text and "}" not in text
        step = data["plan"][e["step"]] if e["step"] < len(data["plan"]) else None
        lead = text.split(":")[0]
        named = re.findall(r"[\w-]+", lead)
        assert lead.startswith("Before I "), text
        if step:
            assert all(w in named for w in words(step["action"]).split()), f"the step's action: {text}"
            assert all(arg in named for arg in step["args"]), f"the step's objects: {text}"
        else:
            assert lead == "Before I report that I am done"
        for j in e["features"]:
            change = Change.from_json(j)
            f = change.feature
            if f.atom is not None:
                assert words(f.atom[0]) in text, f"predicate {f.atom[0]} not named in words: {text}"
            if f.action is not None and (step is None or f.action != step["action"]):
                assert words(f.action) in text, f"action {f.action} not named in words: {text}"


def test_gripper_says_which_step_it_precedes_and_names_the_gripper(explained: dict[str, Any]) -> None:
    robot, data = explained["gripper"]
    first = data["explanations"][0]
    assert data["plan"][first["step"]]["action"] == "move"
    text = first["text"]
    moved = data["plan"][first["step"]]["args"]
    assert text.startswith(f"Before I move from {moved[0]} to {moved[1]}:"), text
    # Both grippers are used by the plan's picks, so the parameter stays a noun of its own.
    assert "with a gripper" in text and "the gripper is free" in text, text


def test_untyped_parameters_read_as_their_typing_predicate(explained: dict[str, Any]) -> None:
    robot, _ = explained["gripper"]
    n = Narrator(robot)
    assert (n.noun("pick", "?obj"), n.noun("pick", "?room"), n.noun("pick", "?gripper")) == ("ball", "room", "gripper")
    robot, _ = explained["driverlog"]
    assert Narrator(robot).noun("drive-truck", "?loc-from") == "location"


def test_a_parameter_every_step_agrees_on_is_bound_to_its_object(explained: dict[str, Any]) -> None:
    robot, data = explained["gripper"]
    from oeg_ros.core.features import Feature, Kind
    from oeg_ros.core.model import Step

    plan = [Step(s["action"], tuple(s["args"])) for s in data["plan"]]
    picks = {s.args[1] for s in plan if s.action == "pick"}
    assert len(picks) == 1, "prob01: every ball is picked in the same room"
    at_robby = Change(Feature(Kind.PRECONDITION, "pick", ("at-robby", "?room")), "remove")
    move = next(s for s in plan if s.action == "move")
    text = Narrator(robot).sentence([at_robby], move, plan)
    assert f"{next(iter(picks))} is at robby" in text, text


def test_the_ends_of_a_move_and_what_the_robot_holds_read_as_english(explained: dict[str, Any]) -> None:
    _, sat = explained["satellite"]
    first = sat["explanations"][0]
    step = sat["plan"][first["step"]]
    assert step["action"] == "turn_to"  # turn_to(?s ?d_new ?d_prev): the new direction, then the old one
    s, new, prev = step["args"]
    assert first["text"].startswith(f"Before I turn {s} to {new} from {prev}:"), first["text"]
    _, blocks = explained["blocks"]
    assert "when I am holding the thing x" in blocks["explanations"][0]["text"]
