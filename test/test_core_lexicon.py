"""The lexicon inferred from IPC domains nobody wrote phrases for, and every sentence it makes.

Eleven domains of test/data/ipc (SOURCE.md there says where each comes
from): four typed (driverlog, satellite, rovers and the temporal
rovers-time), seven untyped (blocks, gripper, zenotravel, depot, logistics,
miconic, ferry), two with 0-ary predicates (blocks' handempty, ferry's
empty-ferry). For each, every
action is said as a ground step, every predicate in every form, and every
feature of the model as a change both ways, alone and with the other
changes of its action; each sentence is checked against the rules of
docs/lexicon.md, and a few per domain word for word.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

from oeg_ros import api
from oeg_ros.core.features import Change, Feature, Kind, gamma
from oeg_ros.core.grammar import Form, split_compound, transform
from oeg_ros.core.lexicon import infer, predicate_comments
from oeg_ros.core.model import Model, Step, is_subtype
from oeg_ros.core.narration import Narrator, Phrases

DATA = Path(__file__).resolve().parent / "data" / "ipc"
DOMAINS = {
    "blocks": "probBLOCKS-4-0.pddl", "gripper": "prob01.pddl", "satellite": "p01-pfile1.pddl",
    "driverlog": "pfile1.pddl", "rovers": "p01.pddl", "zenotravel": "pfile1.pddl", "depot": "pfile1.pddl",
    "logistics98": "prob01.pddl", "miconic": "s1-0.pddl", "ferry": "p-10locs-5cars.pddl",
    "rovers-time": "instance-1.pddl",
}


@cache
def model(name: str) -> Model:
    return api.load_pair(DATA / name / "domain.pddl", DATA / name / DOMAINS[name])[0]


def _objects_for(m: Model, types: list[str], typing: list[list[str]]) -> list[str]:
    """Distinct objects (where there are enough) of the given types and typing predicates."""
    out: list[str] = []
    for want, preds in zip(types, typing):
        fits = [o for o, t in m.objects if is_subtype(m, t, want) and all((p, o) in m.init for p in preds)]
        fits = fits or [o for o, t in m.objects if is_subtype(m, t, want)]
        fresh = [o for o in fits if o not in out]
        out.append((fresh or fits)[0])
    return out


def steps(m: Model) -> list[Step]:
    """One ground step per action, with objects of the right kinds."""
    unary = {p for p, sig in m.predicates if len(sig) == 1}
    out = []
    for a in m.actions:
        typing = [[at[0] for at in a.pre if len(at) == 2 and at[1] == p and at[0] in unary and
                   all(at[0] != x[0] for x in a.add | a.delete)] for p, _ in a.params]
        out.append(Step(a.name, tuple(_objects_for(m, [t for _, t in a.params], typing))))
    return out


def atoms(m: Model) -> list[tuple[str, ...]]:
    """One ground atom per predicate: one of the initial state if there is one."""
    out = []
    for p, sig in m.predicates:
        found = sorted(at for at in m.init if at[0] == p)
        out.append(found[0] if found else (p, *_objects_for(m, list(sig), [[] for _ in sig])))
    return out


def sentences(m: Model, narrator: Narrator) -> list[str]:
    plan = steps(m)
    out = [narrator.action_phrase(s) for s in plan]
    out += [narrator.statement(at, form=f) for at in atoms(m) for f in (None, *Form)]
    features = sorted(gamma(m), key=lambda f: Change(f, "add").key)
    for i, f in enumerate(features):
        step = plan[i % len(plan)]
        for change in ("add", "remove"):
            out.append(narrator.sentence([Change(f, change)], step, plan))
    for a in m.actions:  # all the changes about one action in one sentence, as an explanation may give them
        of_a = [Change(f, "add") for f in features if f.action == a.name]
        out.append(narrator.sentence(of_a, plan[0], plan))
    return out


def pddl_names(m: Model) -> set[str]:
    return {a.name for a in m.actions} | {p for p, _ in m.predicates} | {t for t, _ in m.types}


def check_words(text: str, m: Model) -> None:
    """The rules of docs/lexicon.md every sentence keeps."""
    assert not re.search(r"[\w-]\(", text), f"an atom as pred(args): {text}"
    assert not re.search(r"\bholds\b(?!\s+\w)", text), f"a bare 'holds': {text}"
    assert "?" not in text and "{" not in text and "}" not in text, f"a variable or a slot: {text}"
    assert not re.search(r"\b(an object|a thing|thing)\b", text), f"a placeholder noun: {text}"
    assert "true that" not in text, f"a statement without a verb of its own: {text}"
    assert not re.search(r"\b(\w+) \1\b", text), f"a doubled word: {text}"
    objects = m.object_names
    for token in re.findall(r"[\w-]+", text):
        if ("-" in token or "_" in token) and token not in objects:
            assert token.lower() not in pddl_names(m), f"the PDDL name {token} where words exist: {text}"


@pytest.mark.parametrize("name", sorted(DOMAINS))
def test_every_sentence_on_an_ipc_domain_keeps_the_rules(name: str) -> None:
    m = model(name)
    said = sentences(m, Narrator(m))
    assert len(said) > 100
    for text in said:
        check_words(text, m)


@pytest.mark.parametrize("name", sorted(DOMAINS))
def test_the_printed_lexicon_loaded_back_says_the_same_sentences(name: str, tmp_path: Path) -> None:
    m = model(name)
    path = tmp_path / "phrases.yaml"
    path.write_text(infer(m).to_yaml(name))
    assert sentences(m, Narrator(m, Phrases.load(path))) == sentences(m, Narrator(m))


def test_oeg_phrases_prints_the_lexicon_as_a_phrase_file_that_reads_back_the_same(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from oeg_ros.tools.cli import main

    assert main(["phrases", "--domain", str(DATA / "driverlog" / "domain.pddl")]) == 0
    out = capsys.readouterr().out
    assert '  drive-truck: drive {?truck} from {?loc-from} to {?loc-to} with {?driver}' in out
    assert "  driving: '{0} is driving {1}'" in out
    path = tmp_path / "driverlog.yaml"
    path.write_text(out.replace("'{0} is driving {1}'", "'{0} is at the wheel of {1}'"))
    m = model("driverlog")
    corrected = Narrator(m, Phrases.load(path))
    assert corrected.statement(("driving", "driver1", "truck1"), form=Form.NO_LONGER) == (
        "driver1 is no longer at the wheel of truck1")
    path.write_text(out)
    assert sentences(m, Narrator(m, Phrases.load(path))) == sentences(m, Narrator(m))


def test_oeg_phrases_on_a_missing_domain_is_bad_input(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    from oeg_ros.core.errors import Exit
    from oeg_ros.tools.cli import main

    assert main(["phrases", "--domain", str(tmp_path / "absent.pddl")]) == Exit.BAD_MODEL
    assert "absent.pddl" in capsys.readouterr().err


WORD_FOR_WORD = {
    "driverlog": [
        (("at", "truck1", "s0"), None, "truck1 is at s0"),
        (("at", "truck1", "s1"), Form.WAS_NOT, "truck1 was not at s1"),
        (("driving", "driver1", "truck1"), None, "driver1 is driving truck1"),
        (("link", "s0", "s1"), Form.NOT, "there is no link from s0 to s1"),
    ],
    "zenotravel": [(("fuel-level", "plane1", "fl1"), None, "the fuel level of plane1 is fl1")],
    "blocks": [(("handempty",), None, "my hand is empty"),
               (("handempty",), Form.NO_LONGER, "my hand is no longer empty"),
               (("ontable", "a"), None, "a is on the table"), (("holding", "a"), Form.NOT, "I am not holding a")],
    "rovers": [(("equipped_for_soil_analysis", "rover1"), None, "rover1 is equipped for soil analysis"),
               (("calibrated", "camera0", "rover0"), None, "camera0 on rover0 is calibrated"),
               (("can_traverse", "rover0", "waypoint1", "waypoint2"), None,
                "rover0 can traverse from waypoint1 to waypoint2"),
               (("have_soil_analysis", "rover0", "waypoint2"), Form.NOT_NECESSARILY,
                "rover0 does not necessarily have the soil analysis of waypoint2")],
    "ferry": [(("empty-ferry",), None, "the ferry is empty"), (("at-ferry", "l1"), None, "the ferry is at l1"),
              (("not-eq", "l1", "l2"), None, "l1 is not equal to l2")],
    "gripper": [(("at-robby", "rooma"), None, "robby is at rooma"),
                (("free", "left"), Form.STILL, "left is still free"),
                (("carry", "ball1", "left"), None, "ball1 is carried by left")],
    "logistics98": [(("in-city", "pos1", "cit1"), None, "pos1 is in cit1")],
    # miconic writes what its predicates mean beside them: ";; ?floor2 is located above of ?floor1".
    "miconic": [(("above", "f0", "f1"), None, "f1 is located above of f0"),
                (("boarded", "p0"), Form.WAS_NOT, "p0 had not boarded the lift"),
                (("origin", "p0", "f1"), None, "the entry of p0 is f1")],
    "satellite": [(("power_on", "instrument0"), Form.NO_LONGER, "the power of instrument0 is no longer on")],
    "depot": [(("lifting", "hoist0", "crate1"), None, "hoist0 is lifting crate1")],
}
ACTIONS = {
    "driverlog": [(("drive-truck", "truck1", "s0", "s1", "driver1"), "drive truck1 from s0 to s1 with driver1"),
                  (("load-truck", "package1", "truck1", "s0"), "load package1 into truck1 at s0"),
                  (("walk", "driver1", "s1", "p1-0"), "walk driver1 from s1 to p1-0")],
    "zenotravel": [(("fly", "plane1", "city0", "city1", "fl1", "fl0"), "fly plane1 from city0 to city1"),
                   (("refuel", "plane1", "city0", "fl0", "fl1"), "refuel plane1 at city0"),
                   (("board", "person1", "plane1", "city0"), "board person1 into plane1 at city0")],
    "rovers": [(("calibrate", "rover0", "camera0", "objective1", "waypoint3"),
                "calibrate camera0 on objective1 at waypoint3"),
               (("navigate", "rover0", "waypoint3", "waypoint4"), "navigate rover0 from waypoint3 to waypoint4")],
    "blocks": [(("stack", "b", "a"), "stack b onto a"), (("unstack", "b", "a"), "unstack b from a"),
               (("pick-up", "b"), "pick up b")],
    "satellite": [(("switch_on", "instrument0", "satellite0"), "switch on instrument0"),
                  (("turn_to", "satellite0", "star1", "star0"), "turn satellite0 from star0 to star1")],
    "miconic": [(("up", "f0", "f1"), "go up from f0 to f1"), (("board", "f0", "p0"), "board p0 at f0")],
    "depot": [(("lift", "hoist0", "crate1", "pallet0", "depot0"), "lift crate1 from pallet0 with hoist0 at depot0")],
    "ferry": [(("sail", "l0", "l1"), "sail from l0 to l1"), (("board", "c1", "l0"), "board c1 at l0")],
    "gripper": [(("pick", "ball1", "rooma", "left"), "pick ball1 with left at rooma")],
}


@pytest.mark.parametrize("name", sorted(WORD_FOR_WORD))
def test_predicates_read_as_a_person_would_say_them(name: str) -> None:
    n = Narrator(model(name))
    for atom, form, said in WORD_FOR_WORD[name]:
        assert n.statement(atom, form=form) == said


@pytest.mark.parametrize("name", sorted(ACTIONS))
def test_actions_read_as_a_verb_with_its_arguments_in_their_roles(name: str) -> None:
    n = Narrator(model(name))
    for (action, *args), said in ACTIONS[name]:
        assert n.action_phrase(Step(action, tuple(args))) == said


def test_sentences_lead_with_the_step_then_the_fact_bound_to_its_objects() -> None:
    m = model("rovers")
    n = Narrator(m)
    calibrate = Step("calibrate", ("rover0", "camera0", "objective1", "waypoint3"))
    shot = Step("take_image", ("rover0", "waypoint3", "objective1", "camera0", "high_res"))
    uncalibrates = Change(Feature(Kind.DELETE_EFFECT, "take_image", ("calibrated", "?i", "?r")), "add")
    assert n.sentence([uncalibrates], calibrate, [calibrate, shot]) == (
        "Before I calibrate camera0 on objective1 at waypoint3: after I take image with rover0 and camera0, "
        "camera0 on rover0 is no longer calibrated.")


def test_a_durative_condition_keeps_its_time() -> None:
    from oeg_ros.core.model import OVER_ALL

    m = model("rovers-time")
    n = Narrator(m)
    step = Step("navigate", ("rover0", "waypoint0", "waypoint1"))
    over_all = Change(Feature(Kind.PRECONDITION, "navigate", ("available", "?x"), time=OVER_ALL), "add")
    assert n.sentence([over_all], step) == (
        "Before I navigate rover0 from waypoint0 to waypoint1: while I do this, rover0 must be available.")
    other = Step("sample_soil", ("rover0", "rover0store", "waypoint0"))
    assert n.sentence([over_all], other).endswith(": while I navigate rover0, rover0 must be available.")


def test_a_predicate_comment_that_names_every_parameter_is_its_template() -> None:
    text = """(define (domain d) (:predicates
        (near ?a ?b) ; ?a is within reach of ?b
        (lit ?x)
        ;; true if ?x gives light
        (odd ?y) ; inertia
    ))"""
    assert predicate_comments(text) == {"near": "{0} is within reach of {1}", "lit": "{0} gives light"}


@pytest.mark.parametrize("statement, form, said", [
    ("{0} is at {1}", Form.NO_LONGER, "{0} is no longer at {1}"),
    ("{0} supports {1}", Form.WAS_NOT, "{0} did not support {1}"),
    ("{0} has the image of {1}", Form.NOT, "{0} does not have the image of {1}"),
    ("{0} can traverse to {1}", Form.MUST, "{0} must be able to traverse to {1}"),
    ("there is a link from {0} to {1}", Form.WAS_NOT, "there was no link from {0} to {1}"),
    ("I am holding {0}", Form.WAS, "I was holding {0}"),
    ("{0} is not boarded", Form.NOT, "{0} is boarded"),
])
def test_a_statement_takes_the_form_a_change_needs(statement: str, form: Form, said: str) -> None:
    assert transform(statement, form) == said


def test_run_together_words_are_split_only_into_real_words() -> None:
    assert split_compound("handempty") == ("hand", "empty")
    assert split_compound("ontable") == ("on", "table")
    assert split_compound("locatable") == ("locatable",)
    assert split_compound("robby") == ("robby",)
