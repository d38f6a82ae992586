"""Following PlanSys2 without ROS: plan items to steps, progress reports to events, the wire types' identity."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from oeg_ros.core.model import Step
from oeg_ros.protocol import messages
from oeg_ros.protocol.plansys2 import Follower, Item, Status, parse_action, plan_steps
from oeg_ros.protocol.tracking import is_older

ROOT = Path(__file__).resolve().parent.parent
# Type hashes (RIHS01) that rosidl computes from PlanSys2's own plansys2_msgs/msg/*.msg of branch jazzy-devel
# (commit 8af05df2): a build of those files and of interfaces/plansys2_msgs must agree on them to talk.
PLANSYS2_HASHES = {
    "Plan": "RIHS01_877226887cd1e652e985b923d58c4ff09b90e04896a57efde2d926fb5ce0ded0",
    "PlanItem": "RIHS01_7cf319a20112c49deaa3f95cb9705de01c1918fc7fa2f96705339c3f07e347a3",
    "ActionExecutionInfo": "RIHS01_89775bdc2fb184fca13bf62a4c4749fa8f2eadd46cef7b9b3f861f48065feedb",
}

UPSTREAM_MSG = ROOT / "test" / "data" / "plansys2" / "upstream_msg"  # PlanSys2's own files (SOURCE.md)


def rihs01_of_upstream(name: str, tmp: Path) -> str:
    """The RIHS01 hash rosidl computes for PlanSys2's own ``<name>.msg`` (rosidl_adapter, then the type hash)."""
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import generate_type_hash

    pkg = tmp / "plansys2_msgs"
    (pkg / "msg").mkdir(parents=True)
    (pkg / "msg" / f"{name}.msg").write_text((UPSTREAM_MSG / f"{name}.msg").read_text())
    out = tmp / "out"
    convert_msg_to_idl(pkg, "plansys2_msgs", Path("msg") / f"{name}.msg", out / "msg")
    args = tmp / "args.json"
    share = Path(sys.prefix) / "share"
    args.write_text(json.dumps({"package_name": "plansys2_msgs", "output_dir": str(tmp / "hash"),
                                "idl_tuples": [f"{out}:msg/{name}.idl"],
                                "include_paths": [f"builtin_interfaces:{share / 'builtin_interfaces'}"]}))
    (written,) = generate_type_hash(str(args))
    return str(json.loads(Path(written).read_text())["type_hashes"][0]["hash_string"])


MOVE = Item(0.0, "(move r2d2 kitchen bedroom)", 5.0)
PATROL = Item(5.001, "(patrol r2d2 bedroom)", 5.0)


def test_plan_items_become_steps_in_start_time_order_with_plansys2_ids() -> None:
    items = [PATROL, MOVE, Item(5.001, "(charge r2d2 bedroom)", 2.0)]
    steps, ids = plan_steps(items)
    assert steps == (Step("move", ("r2d2", "kitchen", "bedroom")), Step("patrol", ("r2d2", "bedroom")),
                     Step("charge", ("r2d2", "bedroom")))  # ties keep the message's order
    # BTBuilder::to_action_id(item, 3): the action text, ":", the start time in ms in float32 arithmetic.
    assert ids == ("(move r2d2 kitchen bedroom):0", "(patrol r2d2 bedroom):5001", "(charge r2d2 bedroom):5001")
    assert parse_action("(MOVE R2D2 a b)") == Step("move", ("r2d2", "a", "b"))
    with pytest.raises(messages.MessageError, match="not an action"):
        parse_action("move r2d2")


def test_progress_reports_make_one_event_per_change_and_the_end() -> None:
    f = Follower()
    new = f.plan([MOVE, PATROL])
    assert new is not None and new.plan_id == "plansys2-1" and new.prefix == ()
    assert f.frontier(new.plan_id) == 0 and not f.started(new.plan_id, 0)
    ids = plan_steps([MOVE, PATROL])[1]
    assert f.report(":0", "INIT", [], Status.SUCCEEDED) == []  # PlanSys2's own INIT entry
    assert f.report(ids[1], "patrol", ["r2d2", "bedroom"], Status.NOT_EXECUTED) == []
    ev = f.report(ids[0], "move", ["r2d2", "kitchen", "bedroom"], Status.EXECUTING)
    assert [(e.kind, e.index) for e in ev] == [("started", 0)]
    assert f.report(ids[0], "move", ["r2d2", "kitchen", "bedroom"], Status.EXECUTING) == []  # the 1 Hz repeat
    assert f.frontier(new.plan_id) == 1 and f.started(new.plan_id, 0)
    # A report that skips EXECUTING (PlanSys2 reports once a second) still starts the step.
    ev = f.report(ids[1], "patrol", ["r2d2", "bedroom"], Status.SUCCEEDED)
    assert [(e.kind, e.index) for e in ev] == [("started", 1), ("succeeded", 1)]
    ev = f.report(ids[0], "move", ["r2d2", "kitchen", "bedroom"], Status.SUCCEEDED)
    assert [(e.kind, e.index) for e in ev] == [("succeeded", 0), ("done", 2)]
    assert f.frontier(new.plan_id) == 2 and f.started(new.plan_id, 2)
    assert f.report("(fly r2d2):0", "fly", ["r2d2"], Status.EXECUTING) == [] and f.unknown_reports == 1
    with pytest.raises(messages.MessageError, match="status 9"):
        f.report(ids[0], "move", [], 9)
    with pytest.raises(messages.MessageError, match="names"):
        f.report(ids[0], "patrol", ["r2d2"], Status.FAILED)


def test_a_new_plan_after_a_failure_carries_what_succeeded_as_its_prefix() -> None:
    f = Follower()
    first = f.plan([MOVE, PATROL])
    assert first is not None
    ids = plan_steps([MOVE, PATROL])[1]
    f.report(ids[0], "move", ["r2d2", "kitchen", "bedroom"], Status.SUCCEEDED)
    ev = f.report(ids[1], "patrol", ["r2d2", "bedroom"], Status.FAILED, "bumped")
    assert [(e.kind, e.index, e.message) for e in ev] == [("started", 1, ""), ("failed", 1, "bumped")]
    second = f.plan([Item(0.0, "(patrol r2d2 bedroom)", 5.0)])
    assert second is not None and second.plan_id == "plansys2-2"
    assert second.prefix == (Step("move", ("r2d2", "kitchen", "bedroom")),)
    assert is_older(first.plan_id, second.plan_id)
    # Reports about the old plan change nothing now; an empty plan means the executor stopped.
    assert f.report(ids[0], "move", ["r2d2", "kitchen", "bedroom"], Status.SUCCEEDED) == []
    assert f.started(first.plan_id, 0)
    assert f.plan([]) is None and f.plan_id is None


def test_steps_planned_to_start_together_are_explained_together() -> None:
    f = Follower()
    together = [Item(0.0, "(a)", 1.0), Item(1.0, "(b)", 1.0), Item(1.0, "(c)", 1.0), Item(2.0, "(d)", 1.0)]
    new = f.plan(together)
    assert new is not None
    assert f.frontier(new.plan_id) == 0
    f.report("(a):0", "a", [], Status.EXECUTING)
    assert f.frontier(new.plan_id) == 2  # b and c start together: both are due while a runs


def test_late_flags_fit_the_schemas() -> None:
    change = {"kind": "precondition", "action": "move", "atom": "(battery_full ?r)", "change": "add",
              "time": "over all"}
    expl = {"plan_id": "plansys2-1", "step": {"index": 1, "action": "move", "args": ["r2d2", "a", "b"]},
            "changes": [change], "sentence": "Before I move: I can only move while the battery is charged.",
            "strategy": "oeg", "minimal": True, "late": True}
    messages.validate("explanation", expl)
    messages.validate("explainer_status", {"plan_id": "plansys2-1", "index": 1, "status": "CLEARED",
                                           "changes": [change], "late": True})
    with pytest.raises(messages.MessageError):
        messages.validate("explanation", {**expl, "late": "yes"})


def test_the_built_plansys2_msgs_have_plansys2_s_own_type_hashes() -> None:
    share = Path(sys.prefix) / "share" / "plansys2_msgs" / "msg"
    if not share.is_dir():
        pytest.fail(f"plansys2_msgs is not built into {sys.prefix}: run ./dev")
    for name, want in PLANSYS2_HASHES.items():
        data = json.loads((share / f"{name}.json").read_text())
        assert data["type_hashes"][0] == {"type_name": f"plansys2_msgs/msg/{name}", "hash_string": want}
    from plansys2_msgs.msg import ActionExecutionInfo, Plan, PlanItem

    assert [int(s) for s in Status] == [ActionExecutionInfo.NOT_EXECUTED, ActionExecutionInfo.EXECUTING,
                                          ActionExecutionInfo.FAILED, ActionExecutionInfo.SUCCEEDED,
                                          ActionExecutionInfo.CANCELLED]
    assert Plan(items=[PlanItem(time=0.0, action="(a)", duration=1.0)]).items[0].action == "(a)"
    # The interface package stays out of a colcon build of the repository.
    assert (ROOT / "interfaces" / "plansys2_msgs" / "COLCON_IGNORE").is_file()


def test_the_built_execution_event_has_the_type_hash_of_plansys2_s_own_file(tmp_path: Path) -> None:
    share = Path(sys.prefix) / "share" / "plansys2_msgs" / "msg"
    if not (share / "ExecutionEvent.json").is_file():
        pytest.fail(f"plansys2_msgs is not built into {sys.prefix} with ExecutionEvent: run ./dev")
    built = json.loads((share / "ExecutionEvent.json").read_text())["type_hashes"][0]
    want = rihs01_of_upstream("ExecutionEvent", tmp_path)
    assert built == {"type_name": "plansys2_msgs/msg/ExecutionEvent", "hash_string": want}
    assert want.startswith("RIHS01_") and len(want) == 7 + 64
    from plansys2_msgs.msg import ExecutionEvent

    from oeg_ros.protocol.events import EventType

    assert [(t.name, int(t)) for t in EventType] == [(t.name, getattr(ExecutionEvent, t.name)) for t in EventType]


def test_the_end_of_a_plan_stays_due_when_the_next_plan_starts_before_it_is_dealt_with() -> None:
    f = Follower()
    first = f.plan([MOVE])
    assert first is not None
    (move_id,) = plan_steps([MOVE])[1]
    ev = f.report(move_id, "move", ["r2d2", "kitchen", "bedroom"], Status.SUCCEEDED)
    assert [(e.kind, e.index, e.frontier) for e in ev] == [("started", 0, 1), ("succeeded", 0, 1), ("done", 1, 1)]
    # PlanSys2 starts the next plan at once; the follower moves on before a worker reads the events,
    # and only the frontier the events carry still says that the end of the first plan is due.
    assert f.plan([PATROL]) is not None
    assert f.frontier(first.plan_id) == -1
