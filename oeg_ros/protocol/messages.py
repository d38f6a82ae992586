"""JSON payloads of the oeg_ros topics: encode, decode, validate against msg_schemas/.

Every topic carries a ``std_msgs/String`` whose ``data`` is one JSON object
described by a JSON Schema in ``msg_schemas/``. Payloads are validated both
when sent and when received, so a node never acts on (or emits) a message the
other nodes could not read. This module imports no ROS code: the nodes call it
from their callbacks, and the tests call it directly.
"""

from __future__ import annotations

import json
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import Any

from oeg_ros.core.errors import MessageError
from oeg_ros.core.features import Change
from oeg_ros.core.model import Step
from oeg_ros.resources import find_share, share_candidates

MAX_BYTES = 256 * 1024
"""Largest payload accepted or sent, in UTF-8 bytes: bounds the work a bad publisher can cause."""

SCHEMAS = ("plan", "plan_step", "explanation", "explainer_status", "human_feedback", "human_model_update",
           "human_question")

TOPICS: dict[str, str] = {
    "/plan": "plan",
    "/plan_step": "plan_step",
    "/explanation": "explanation",
    "/explainer/status": "explainer_status",
    "/human/feedback": "human_feedback",
    "/human_model/update": "human_model_update",
    "/human/question": "human_question",
}
"""Topic name -> schema name (msg_schemas/<schema>.json)."""


# Every dropped message is counted on /diagnostics under its class's ``counter``
# (a plain MessageError is "invalid"), so each kind of trouble has its own count.


class OversizedMessage(MessageError):
    """A payload larger than :data:`MAX_BYTES`; counted apart from malformed ones."""

    counter = "oversized"


class StaleMessage(MessageError):
    """A well-formed message about a plan that is no longer current (an old plan_id)."""

    counter = "stale"


class DuplicateMessage(MessageError):
    """A well-formed message that repeats one already handled."""

    counter = "duplicate"


class ForeignMessage(MessageError):
    """A well-formed message from an executor run the node does not follow."""

    counter = "foreign"


class OutOfTurnMessage(MessageError):
    """A well-formed message for the current plan that is not consistent with where the plan is.

    For example a PENDING for step 10 while step 2 comes next: acting on it
    would mark steps 3-9 done that the executor has not run.
    """

    counter = "out_of_turn"


def counter_of(err: MessageError) -> str:
    """Return the /diagnostics counter a dropped message is counted under."""
    return str(getattr(err, "counter", "invalid"))


def is_answer(payload: Mapping[str, Any]) -> bool:
    """Tell an answer to a "Why?" question from a sub-explanation (both travel on /explanation)."""
    return payload.get("kind") == "answer"


def is_event(payload: Mapping[str, Any]) -> bool:
    """Tell an executor's event told in words (a failure, a replan...) from a sub-explanation (kind event)."""
    return payload.get("kind") == "event"


def schema_dir() -> Path:
    """Return msg_schemas/: the source tree when editable, else share/oeg_ros/msg_schemas."""
    found = find_share("msg_schemas", "plan.json")
    if found is None:
        where = ", ".join(map(str, share_candidates("msg_schemas")))
        raise MessageError(f"message schemas not found in any of {where}")
    return found


@cache
def schema_documents() -> dict[str, dict[str, Any]]:
    """Return every schema of msg_schemas/ by its ``$id``."""
    docs = {}
    for path in sorted(schema_dir().glob("*.json")):
        doc = json.loads(path.read_text(encoding="utf-8"))
        docs[doc["$id"]] = doc
    return docs


def schema_uri(schema: str) -> str:
    return f"https://oeg-ros.example.org/msg_schemas/{schema}.json"


@cache
def _validator(schema: str) -> Callable[[Any], Any]:
    """Return the compiled check of one schema.

    fastjsonschema turns a schema into Python code that stops at the first
    violation: checking a message costs about as much as parsing it, and a
    bad message costs less than a good one. (jsonschema's validator took
    1.7 s for a valid 3000-step plan and collected every error of a bad
    one, 7.7 s and 851 MB for 80000 empty steps.) The schemas use only
    keywords that mean the same in drafts 7 and 2020-12; the tests check
    them against the 2020-12 metaschema with jsonschema.
    """
    import fastjsonschema

    if schema not in SCHEMAS:
        raise MessageError(f"unknown message schema {schema!r}")
    docs = schema_documents()

    def resolve(uri: str) -> dict[str, Any]:
        try:
            return docs[uri]
        except KeyError:
            raise MessageError(f"message schema refers to unknown {uri}") from None

    check: Callable[[Any], Any] = fastjsonschema.compile(docs[schema_uri(schema)], handlers={"https": resolve},
                                                         use_default=False)
    return check


def prepare(schema: str) -> None:
    """Build the schema's validator now (at node start-up), not when the first message must wait for it."""
    _validator(schema)


def validate(schema: str, payload: Any) -> None:
    """Raise MessageError naming the first violation unless ``payload`` matches ``schema``."""
    import fastjsonschema

    try:
        _validator(schema)(payload)
    except fastjsonschema.JsonSchemaValueException as err:
        where = "/".join(str(p) for p in (err.path or [])[1:]) or "(root)"
        raise MessageError(f"{schema} message invalid at {where}: {err.message[:300]}") from None


def encode(schema: str, payload: Mapping[str, Any]) -> str:
    """Return the JSON text of a valid payload; raise MessageError if invalid or oversized."""
    validate(schema, payload)
    text = json.dumps(payload, separators=(",", ":"), sort_keys=True)
    if len(text.encode("utf-8")) > MAX_BYTES:
        raise OversizedMessage(f"{schema} message is larger than {MAX_BYTES} bytes")
    return text


def decode(schema: str, text: str) -> dict[str, Any]:
    """Parse and validate a received payload; raise MessageError (or OversizedMessage)."""
    if len(text) > MAX_BYTES or len(text.encode("utf-8")) > MAX_BYTES:
        raise OversizedMessage(f"{schema} message is larger than {MAX_BYTES} bytes")
    try:
        payload = json.loads(text)
    except (ValueError, RecursionError) as err:
        raise MessageError(f"{schema} message is not JSON: {str(err)[:200]}") from None
    validate(schema, payload)
    return payload  # type: ignore[no-any-return]


# -- conversions between payload parts and core values --------------------------


def new_run_id() -> str:
    return uuid.uuid4().hex[:8]


def plan_id_for(run: str, seq: int) -> str:
    """Return a plan_id unique to this executor run: a new one after every replan."""
    return f"{run}-{seq}"


def step_json(index: int, step: Step | None) -> dict[str, Any]:
    """Return the JSON of step ``index``; ``None`` is the end of the plan (action null)."""
    if step is None:
        return {"index": index, "action": None, "args": []}
    return {"index": index, "action": step.action, "args": list(step.args)}


def step_from_json(data: Mapping[str, Any]) -> Step | None:
    if data.get("action") is None:
        return None
    return Step(str(data["action"]), tuple(str(a) for a in data.get("args", ())))


def steps_from_json(items: Iterable[Mapping[str, Any]]) -> tuple[Step, ...]:
    out = []
    for item in items:
        step = step_from_json(item)
        if step is None:
            raise MessageError("a plan step has no action")
        out.append(step)
    return tuple(out)


def changes_json(changes: Iterable[Change]) -> list[dict[str, Any]]:
    return [c.to_json() for c in changes]


def changes_from_json(items: Sequence[Mapping[str, Any]]) -> tuple[Change, ...]:
    """Return the changes of a payload; MessageError if one is malformed (e.g. unparsable atom)."""
    return tuple(Change.from_json(item) for item in items)


def plan_payload(
    plan_id: str,
    steps: Sequence[Step],
    cost: int,
    prefix: Sequence[Step] = (),
    replaces: str | None = None,
    reason: str = "",
    words: Callable[[Step], str] | None = None,
    optimal: bool = False,
) -> dict[str, Any]:
    """The /plan message; with ``words`` (a narrator's action_phrase) each step says itself in words too."""
    payload: dict[str, Any] = {
        "plan_id": plan_id,
        "steps": [dict(step_json(i, s), **({"text": words(s)[:1000]} if words else {})) for i, s in enumerate(steps)],
        "cost": cost,
        "prefix": [{"action": s.action, "args": list(s.args)} for s in prefix],
        "replaces": replaces,
    }
    if reason:
        payload["reason"] = reason
    if optimal:  # proved optimal in M^R from where the prefix left the world (see msg_schemas/plan.json)
        payload["optimal"] = True
    return payload


def plan_from_payload(payload: Mapping[str, Any]) -> tuple[str, tuple[Step, ...], tuple[Step, ...]]:
    """Return (plan_id, prefix, steps); MessageError if step indices are not 0..n-1."""
    steps = payload["steps"]
    if [s["index"] for s in steps] != list(range(len(steps))):
        raise MessageError("plan steps must be indexed 0..n-1 in order")
    prefix = tuple(Step(p["action"], tuple(p["args"])) for p in payload["prefix"])
    return payload["plan_id"], prefix, steps_from_json(steps)
