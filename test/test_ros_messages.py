"""The JSON payloads of every topic: schemas, validation both ways, limits, plan ids (no ROS needed)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from oeg_ros.core.features import Change
from oeg_ros.core.model import Step
from oeg_ros.protocol import messages
from oeg_ros.protocol.session import Clearance, Explanation
from oeg_ros.protocol.tracking import is_older

ROOT = Path(__file__).resolve().parent.parent
CHANGE = {"kind": "precondition", "action": "take_image", "atom": "(calibrated ?c)", "change": "add"}
STEP = Step("calibrate", ("rover0", "cam0", "w0"))


def samples() -> dict[str, list[dict]]:
    """Return payloads of every schema as the nodes build them."""
    change = Change.from_json(CHANGE)
    expl = Explanation("a1b2c3d4-1", 0, STEP, (change,), "Before I calibrate: ...", "oeg", True)
    safe = Explanation("a1b2c3d4-1", 1, STEP, (change,), "Before I calibrate: ...", "oeg", False, "deadline")
    return {
        "plan": [messages.plan_payload("a1b2c3d4-1", [STEP], 1),
                 messages.plan_payload("a1b2c3d4-2", [STEP], 1, [STEP], "a1b2c3d4-1", "step 1 failed")],
        "plan_step": [
            {"plan_id": "a1b2c3d4-1", "step": messages.step_json(0, STEP), "status": "PENDING", "attempt": 0,
             "record": [{"plan_id": "a1b2c3d4-1", "index": 0, "changes": [CHANGE]},
                        {"kind": "answer", "plan_id": "a1b2c3d4-1", "index": 3, "changes": [CHANGE]}]},
            {"plan_id": "a1b2c3d4-1", "step": messages.step_json(1, None), "status": "EXECUTING",
             "cleared": True, "explained": False},
        ],
        "explanation": [expl.payload(), safe.payload()],
        "explainer_status": [Clearance("a1b2c3d4-1", 0, expl).status_payload(),
                             Clearance("a1b2c3d4-1", 1, safe).status_payload(),
                             Clearance("a1b2c3d4-1", 1, None).status_payload()],
        "human_feedback": [
            {"kind": "verdict", "plan_id": "a1b2c3d4-1", "step": messages.step_json(0, STEP), "explicable": None},
            {"kind": "summary", "plan_id": "a1b2c3d4-1", "steps": 5, "explanations": 2, "features": 2,
             "surprises": 0, "surprised_at": [], "plans": 1},
        ],
        "human_model_update": [{"plan_id": "a1b2c3d4-1", "changes": [CHANGE], "source": "briefing"}],
        "human_question": [{"plan_id": "a1b2c3d4-1", "step": 3},
                           {"plan_id": "a1b2c3d4-1", "step": 3, "kind": "why_not",
                            "foil": {"action": "calibrate", "args": ["rover0", "cam0", "w1"]}},
                           {"plan_id": "a1b2c3d4-1", "step": 1, "kind": "what_next"}],
    }


def test_every_topic_has_a_schema_file() -> None:
    # test_install.py checks that a pip install carries these files along.
    assert set(messages.TOPICS.values()) == set(messages.SCHEMAS)
    for name in (*messages.SCHEMAS, "common"):
        assert (ROOT / "msg_schemas" / f"{name}.json").is_file()


@pytest.mark.parametrize("schema", messages.SCHEMAS)
def test_what_the_nodes_send_round_trips_through_its_schema(schema: str) -> None:
    for payload in samples()[schema]:
        assert messages.decode(schema, messages.encode(schema, payload)) == payload


def test_a_plan_can_carry_each_step_in_words() -> None:
    steps = (Step("navigate", ("rover0", "waypoint3", "waypoint4")),)
    payload = messages.plan_payload("a1b2c3d4-1", steps, 1, words=lambda s: f"drive from {s.args[1]} to {s.args[2]}")
    back = messages.decode("plan", messages.encode("plan", payload))
    assert back["steps"] == [{"index": 0, "action": "navigate", "args": ["rover0", "waypoint3", "waypoint4"],
                              "text": "drive from waypoint3 to waypoint4"}]
    assert messages.plan_from_payload(back)[2] == steps


def test_changes_on_the_wire_are_the_semantics_json_form() -> None:
    payload = samples()["explanation"][0]
    assert payload["changes"] == [CHANGE]
    assert messages.changes_from_json(payload["changes"]) == (Change.from_json(CHANGE),)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("not json", "not JSON"),
        ("[1, 2]", "invalid"),
        ('{"plan_id": "x-1"}', "must contain .*'steps'"),
        (json.dumps({"plan_id": "x-1", "steps": [], "cost": -1, "prefix": []}), "at cost"),
        (json.dumps({"plan_id": "bad id!", "steps": [], "cost": 0, "prefix": []}), "at plan_id"),
    ],
)
def test_malformed_payload_is_a_message_error_naming_the_problem(text: str, needle: str) -> None:
    with pytest.raises(messages.MessageError, match=needle):
        messages.decode("plan", text)


def test_explanation_without_changes_or_with_an_unknown_kind_is_rejected() -> None:
    good = samples()["explanation"][0]
    for bad in ({**good, "changes": []}, {**good, "changes": [{**CHANGE, "kind": "belief"}]},
                {**good, "minimal": "yes"}, {k: v for k, v in good.items() if k != "plan_id"}):
        with pytest.raises(messages.MessageError):
            messages.encode("explanation", bad)


def test_change_the_core_cannot_parse_is_a_message_error() -> None:
    with pytest.raises(messages.MessageError):
        messages.changes_from_json([{**CHANGE, "kind": "cost", "atom": None}])  # cost without a value


def test_oversized_payloads_are_refused_when_sent_and_when_received() -> None:
    huge = messages.plan_payload("a-1", [Step("move", ("rover0", "w" * 40, "w" * 40))] * 5000, 5000)
    with pytest.raises(messages.OversizedMessage):
        messages.encode("plan", huge)
    with pytest.raises(messages.OversizedMessage):
        messages.decode("plan", " " * (messages.MAX_BYTES + 1))


def test_plan_steps_must_be_indexed_from_zero_in_order() -> None:
    payload = messages.plan_payload("a-1", [STEP, STEP], 2)
    payload["steps"][1]["index"] = 5
    with pytest.raises(messages.MessageError, match="indexed"):
        messages.plan_from_payload(messages.decode("plan", messages.encode("plan", payload)))


def test_plan_ids_are_ordered_within_one_executor_run() -> None:
    run = messages.new_run_id()
    first, second = messages.plan_id_for(run, 1), messages.plan_id_for(run, 2)
    assert is_older(first, second) and not is_older(second, first)
    assert not is_older(first, messages.plan_id_for("otherrun", 2))
    assert not is_older(first, None)


def test_a_bad_message_is_refused_at_its_first_violation() -> None:
    # 9000 empty steps: the first one is named, and nothing else is examined or collected.
    with pytest.raises(messages.MessageError, match="at steps/0: .*must contain"):
        messages.validate("plan", {"plan_id": "a-1", "steps": [{}] * 9000, "cost": 0, "prefix": []})
    with pytest.raises(messages.MessageError, match="at steps: .*10000 items"):
        messages.validate("plan", {"plan_id": "a-1", "steps": [{}] * 80000, "cost": 0, "prefix": []})


def test_schemas_are_2020_12_schemas_and_the_fast_check_agrees_with_jsonschema() -> None:
    import jsonschema
    from referencing import Registry, Resource

    docs = messages.schema_documents()
    registry: Registry[Any] = Registry().with_resources((uri, Resource.from_contents(d)) for uri, d in docs.items())
    bad_step = {"index": -1, "action": "Move", "args": [7]}
    for schema, payloads in samples().items():
        doc = docs[messages.schema_uri(schema)]
        reference = jsonschema.Draft202012Validator(doc, registry=registry)
        jsonschema.Draft202012Validator.check_schema(doc)
        variants = [*payloads, *({**p, key: None} for p in payloads for key in p),
                    *({**p, "step": bad_step} for p in payloads if "step" in p),
                    *({**p, "extra": 1} for p in payloads), [], "x", {}]
        for payload in variants:
            try:
                messages.validate(schema, payload)
                fast = True
            except messages.MessageError:
                fast = False
            assert fast == reference.is_valid(payload), (schema, payload)
