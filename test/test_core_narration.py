"""Sentences for sub-explanations: lifted atoms bound to the step's objects, generic or YAML-worded."""

from __future__ import annotations

from pathlib import Path

import pytest

from oeg_ros.core.errors import ModelError
from oeg_ros.core.features import Change, Feature, Kind
from oeg_ros.core.model import ActionSchema, Model, Step
from oeg_ros.core.narration import Narrator, Phrases

TAKE_IMAGE = ActionSchema(
    "take_image",
    (("?r", "rover"), ("?p", "waypoint"), ("?o", "objective"), ("?i", "camera"), ("?m", "mode")),
    pre=frozenset({("calibrated", "?i", "?r"), ("at", "?r", "?p")}),
    add=frozenset({("have_image", "?r", "?o", "?m")}),
    delete=frozenset({("calibrated", "?i", "?r")}),
)
NAVIGATE = ActionSchema(
    "navigate", (("?x", "rover"), ("?y", "waypoint"), ("?z", "waypoint")),
    pre=frozenset({("at", "?x", "?y")}), add=frozenset({("at", "?x", "?z")}), delete=frozenset({("at", "?x", "?y")}),
)
MODEL = Model(
    domain="rover", problem="p", types=(("rover", None), ("waypoint", None), ("objective", None), ("camera", None),
                                        ("mode", None)),
    predicates=(("at", ("rover", "waypoint")), ("calibrated", ("camera", "rover")),
                ("have_image", ("rover", "objective", "mode"))),
    objects=(("rover0", "rover"), ("waypoint0", "waypoint"), ("waypoint1", "waypoint"), ("objective1", "objective"),
             ("camera0", "camera"), ("high_res", "mode")),
    actions=(TAKE_IMAGE, NAVIGATE), init=frozenset({("at", "rover0", "waypoint0")}),
    goal=frozenset({("have_image", "rover0", "objective1", "high_res")}),
)
SHOT = Step("take_image", ("rover0", "waypoint0", "objective1", "camera0", "high_res"))
DRIVE = Step("navigate", ("rover0", "waypoint1", "waypoint0"))
CALIBRATED = Change(Feature(Kind.PRECONDITION, "take_image", ("calibrated", "?i", "?r")), "add")

PHRASES = """
actions:
  take_image: "take the image of {?o} with {?i}"
predicates:
  calibrated: "{0} is calibrated for {1}"
"""


def test_generic_sentence_binds_the_lifted_atom_to_the_step_s_arguments() -> None:
    text = Narrator(MODEL).sentence([CALIBRATED], SHOT)
    assert text.startswith("Before I take image rover0, waypoint0, objective1, camera0 and high_res")
    assert "calibrated(camera0, rover0)" in text
    assert "?" not in text


def test_yaml_phrase_file_words_the_action_and_the_predicate(tmp_path: Path) -> None:
    path = tmp_path / "phrases.yaml"
    path.write_text(PHRASES)
    text = Narrator(MODEL, Phrases.load(path)).sentence([CALIBRATED], SHOT)
    assert text.startswith("Before I take the image of objective1 with camera0:")
    assert "camera0 is calibrated for rover0" in text
    assert "?" not in text and "{" not in text


def test_change_to_another_action_never_shows_a_variable() -> None:
    # Explained before driving: the camera is not among navigate's objects.
    text = Narrator(MODEL).sentence([CALIBRATED], DRIVE)
    assert text.startswith("Before I navigate rover0, waypoint1 and waypoint0")
    assert "take image" in text
    assert "a camera" in text and "camera0" not in text
    assert "?" not in text


def test_end_of_plan_sentence_is_said_before_reporting_done() -> None:
    goal = Change(Feature(Kind.GOAL, None, ("have_image", "rover0", "objective1", "high_res")), "remove")
    text = Narrator(MODEL).sentence([goal], None)
    assert text.startswith("Before I report that I am done")
    assert "have image(rover0, objective1, high_res)" in text


def test_one_sentence_carries_every_change_of_a_sub_explanation() -> None:
    at = Change(Feature(Kind.PRECONDITION, "take_image", ("at", "?r", "?p")), "remove")
    text = Narrator(MODEL).sentence([CALIBRATED, at], SHOT)
    assert text.count("Before I") == 1
    assert "calibrated(camera0, rover0)" in text and "at(rover0, waypoint0)" in text


@pytest.mark.parametrize("kind, atom, value, reads", [
    (Kind.PRECONDITION, ("calibrated", "?i", "?r"), None, "calibrated(camera0, rover0)"),
    (Kind.NEGATIVE_PRECONDITION, ("calibrated", "?i", "?r"), None, "calibrated(camera0, rover0)"),
    (Kind.ADD_EFFECT, ("have_image", "?r", "?o", "?m"), None, "have image(rover0, objective1, high_res)"),
    (Kind.DELETE_EFFECT, ("calibrated", "?i", "?r"), None, "calibrated(camera0, rover0)"),
    (Kind.INIT, ("at", "rover0", "waypoint1"), None, "at(rover0, waypoint1)"),
    (Kind.GOAL, ("at", "rover0", "waypoint1"), None, "at(rover0, waypoint1)"),
    (Kind.COST, None, 3, "3"),
])
@pytest.mark.parametrize("change", ["add", "remove"])
def test_every_kind_of_change_reads_with_the_step_s_objects(kind: Kind, atom: tuple[str, ...] | None,
                                                            value: int | None, reads: str, change: str) -> None:
    action = None if kind in (Kind.INIT, Kind.GOAL) else "take_image"
    c = Change(Feature(kind, action, atom, value), change)
    text = Narrator(MODEL).sentence([c], SHOT)
    lead, clause = text.split(": ", 1)
    assert lead == "Before I take image rover0, waypoint0, objective1, camera0 and high_res"
    assert reads in clause
    assert "?" not in clause
    other = Change(Feature(kind, action, atom, value), "remove" if change == "add" else "add")
    assert Narrator(MODEL).sentence([other], SHOT) != text, "adding and removing must read differently"


@pytest.mark.parametrize("content, reason", [
    ("actions: [unclosed", "not valid YAML"),
    ("- a\n- b\n", "must map"),
    ("actions: [a, b]\n", "must be mappings"),
])
def test_bad_phrase_file_is_bad_input_naming_the_file(tmp_path: Path, content: str, reason: str) -> None:
    path = tmp_path / "bad-phrases.yaml"
    path.write_text(content)
    with pytest.raises(ModelError, match=reason) as info:
        Phrases.load(path)
    assert str(path) in str(info.value)


def test_missing_phrase_file_is_bad_input_naming_the_file(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="cannot read") as info:
        Phrases.load(tmp_path / "absent.yaml")
    assert "absent.yaml" in str(info.value)


GO = ActionSchema("go", (("?from", "object"), ("?to", "object")),
                  pre=frozenset({("place", "?from"), ("place", "?to"), ("road", "?from", "?to"), ("here", "?from")}),
                  add=frozenset({("here", "?to")}), delete=frozenset({("here", "?from")}))
UNTYPED = Model(
    domain="roads", problem="p", types=(("object", None),),
    predicates=(("place", ("object",)), ("road", ("object", "object")), ("here", ("object",))),
    objects=(("a", "object"), ("b", "object")), actions=(GO,), init=frozenset({("here", "a")}),
    goal=frozenset({("here", "b")}),
)


def test_untyped_parameters_read_as_their_typing_predicate_and_are_told_apart() -> None:
    n = Narrator(UNTYPED)
    assert (n.noun("go", "?from"), n.noun("go", "?to")) == ("place", "other place")
    road = Change(Feature(Kind.PRECONDITION, "go", ("road", "?from", "?to")), "add")
    text = n.sentence([road], None)
    assert "I can only go from a place to another place when road(the place, the other place)" in text


def test_step_is_named_with_the_prepositions_of_its_parameter_names() -> None:
    here = Change(Feature(Kind.PRECONDITION, "go", ("here", "?from")), "add")
    assert Narrator(UNTYPED).sentence([here], Step("go", ("a", "b"))).startswith(
        "Before I go from a to b: I can only do this when a is here")


def test_phrase_file_still_overrides_another_action_bound_by_the_plan(tmp_path: Path) -> None:
    path = tmp_path / "phrases.yaml"
    path.write_text(PHRASES)
    plan = [DRIVE, SHOT]
    text = Narrator(MODEL, Phrases.load(path)).sentence([CALIBRATED], DRIVE, plan)
    # Every take_image of the plan uses camera0, so the phrase names it.
    assert "I can only take the image of a" in text and "with camera0 when camera0 is calibrated for rover0" in text
