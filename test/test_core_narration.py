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
    assert text == ("Before I take image of objective1 in high_res with rover0 and camera0 at waypoint0: "
                    "I can only do this when camera0 is calibrated to rover0.")


def test_yaml_phrase_file_words_the_action_and_the_predicate(tmp_path: Path) -> None:
    path = tmp_path / "phrases.yaml"
    path.write_text(PHRASES)
    text = Narrator(MODEL, Phrases.load(path)).sentence([CALIBRATED], SHOT)
    assert text == ("Before I take the image of objective1 with camera0: "
                    "I can only do this when camera0 is calibrated for rover0.")


def test_change_to_another_action_names_only_the_roles_its_atom_is_about() -> None:
    # Explained before driving: the camera is not among navigate's objects.
    text = Narrator(MODEL).sentence([CALIBRATED], DRIVE)
    assert text == ("Before I navigate rover0 from waypoint1 to waypoint0: I can only take image with rover0 and a "
                    "camera when the camera is calibrated to rover0.")


def test_end_of_plan_sentence_is_said_before_reporting_done() -> None:
    goal = Change(Feature(Kind.GOAL, None, ("have_image", "rover0", "objective1", "high_res")), "remove")
    text = Narrator(MODEL).sentence([goal], None)
    assert text == ("Before I report that I am done: the mission does not require that rover0 has the image of "
                    "objective1 in high_res.")


def test_changes_about_one_action_share_a_sentence_and_others_get_their_own() -> None:
    at = Change(Feature(Kind.PRECONDITION, "take_image", ("at", "?r", "?p")), "remove")
    moved = Change(Feature(Kind.ADD_EFFECT, "navigate", ("at", "?x", "?z")), "add")
    text = Narrator(MODEL).sentence([CALIBRATED, at, moved], SHOT)
    assert text == ("Before I take image of objective1 in high_res with rover0 and camera0 at waypoint0: "
                    "I can only do this when camera0 is calibrated to rover0; "
                    "I can do this even when rover0 is not at waypoint0. "
                    "After I navigate rover0 to waypoint0, rover0 is at waypoint0.")


def test_conditions_of_one_kind_share_a_clause() -> None:
    at = Change(Feature(Kind.PRECONDITION, "take_image", ("at", "?r", "?p")), "add")
    text = Narrator(MODEL).sentence([CALIBRATED, at], DRIVE)
    assert text.endswith(": I can only take image with rover0 and a camera at a waypoint when rover0 is at the "
                         "waypoint and the camera is calibrated to rover0."), text


@pytest.mark.parametrize("kind, atom, value, added, removed", [
    (Kind.PRECONDITION, ("calibrated", "?i", "?r"), None, "I can only do this when camera0 is calibrated to rover0",
     "I can do this even when camera0 is not calibrated to rover0"),
    (Kind.NEGATIVE_PRECONDITION, ("calibrated", "?i", "?r"), None,
     "I can only do this when camera0 is not calibrated to rover0",
     "I can do this even when camera0 is calibrated to rover0"),
    (Kind.ADD_EFFECT, ("have_image", "?r", "?o", "?m"), None,
     "after this, rover0 has the image of objective1 in high_res",
     "after this, rover0 does not necessarily have the image of objective1 in high_res"),
    (Kind.DELETE_EFFECT, ("calibrated", "?i", "?r"), None, "after this, camera0 is no longer calibrated to rover0",
     "after this, camera0 is still calibrated to rover0"),
    (Kind.INIT, ("at", "rover0", "waypoint1"), None, "at the start, rover0 was at waypoint1",
     "at the start, rover0 was not at waypoint1"),
    (Kind.GOAL, ("at", "rover0", "waypoint1"), None, "the mission also requires that rover0 is at waypoint1",
     "the mission does not require that rover0 is at waypoint1"),
    (Kind.COST, None, 3, "to do this costs 3", "to do this does not cost 3"),
])
def test_every_kind_of_change_reads_naturally_both_ways(kind: Kind, atom: tuple[str, ...] | None, value: int | None,
                                                        added: str, removed: str) -> None:
    action = None if kind in (Kind.INIT, Kind.GOAL) else "take_image"
    lead = "Before I take image of objective1 in high_res with rover0 and camera0 at waypoint0: "
    for change, clause in (("add", added), ("remove", removed)):
        text = Narrator(MODEL).sentence([Change(Feature(kind, action, atom, value), change)], SHOT)
        assert text == lead + clause + "."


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
    assert n.sentence([road], None) == ("Before I report that I am done: I can only go from a place to another place "
                                        "when there is a road from the place to the other place.")


def test_step_is_named_with_the_prepositions_of_its_parameter_names() -> None:
    here = Change(Feature(Kind.PRECONDITION, "go", ("here", "?from")), "add")
    assert Narrator(UNTYPED).sentence([here], Step("go", ("a", "b"))) == (
        "Before I go from a to b: I can only do this when a is here.")


def test_phrase_file_still_overrides_another_action_bound_by_the_plan(tmp_path: Path) -> None:
    path = tmp_path / "phrases.yaml"
    path.write_text(PHRASES)
    plan = [DRIVE, SHOT]
    text = Narrator(MODEL, Phrases.load(path)).sentence([CALIBRATED], DRIVE, plan)
    # Every take_image of the plan uses camera0, so the phrase names it; the objective is not what it is about.
    assert text.endswith(": I can only take the image with camera0 when camera0 is calibrated for rover0."), text


def test_a_phrase_file_statement_gets_every_form_a_change_needs(tmp_path: Path) -> None:
    path = tmp_path / "phrases.yaml"
    path.write_text('predicates:\n  have_image: "{0} holds an image of {1}"\n')
    n = Narrator(MODEL, Phrases.load(path))
    gone = Change(Feature(Kind.DELETE_EFFECT, "take_image", ("have_image", "?r", "?o", "?m")), "add")
    was = Change(Feature(Kind.INIT, None, ("have_image", "rover0", "objective1", "high_res")), "remove")
    assert "after this, rover0 no longer holds an image of objective1." in n.sentence([gone], SHOT)
    assert "at the start, rover0 did not hold an image of objective1." in n.sentence([was], SHOT)


def test_a_slot_inside_a_word_of_a_phrase_is_filled_too() -> None:
    n = Narrator(MODEL, Phrases(actions={"take_image": "shoot {?o}'s picture with {?i}"}))
    assert n.sentence([CALIBRATED], DRIVE).endswith(": I can only shoot an objective's picture with a camera when "
                                                    "the camera is calibrated to rover0.")


def test_a_step_the_model_does_not_know_reads_as_its_name_and_objects() -> None:
    assert Narrator(MODEL).action_phrase(Step("look_around", ("rover0",))) == "look around rover0"
