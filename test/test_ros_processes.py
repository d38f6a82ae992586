"""Cross-process tier: the real console scripts as separate processes, as a user starts them.

Each test has its own ROS_DOMAIN_ID, localhost-only discovery and a ROS_LOG_DIR
in its temp dir. Waits are bounded and on conditions (a recorder node in the
test process watches the topics), never fixed sleeps.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_ros_support import Recorder, domain_id, ros_env, write_tiny

from oeg_ros.resources import demo_dir
from oeg_ros.tools.demo import node_command, ros_args

pytestmark = pytest.mark.ros
RUN_TIMEOUT_S = 240.0
TINY_PLAN = """(calibrate rover0 cam0 w0)
(move rover0 w0 w1)
(take_image rover0 cam0 w1)
(move rover0 w1 w0)
(communicate rover0 w1 w0)
"""
BASE_CHANGE = {"kind": "precondition", "action": "communicate", "atom": "(base ?b)", "change": "add"}


class Nodes:
    """Node processes of one test; all are stopped at the end, whatever happened."""

    def __init__(self, tmp: Path, domain: int) -> None:
        self.tmp, self.env = tmp, ros_env(tmp / "ros_log", domain)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.logs: dict[str, list[Path]] = {}

    def start(self, name: str, **params: Any) -> subprocess.Popen[bytes]:
        n = len(self.logs.setdefault(name, []))
        log = self.tmp / f"{name}.{n}.log"
        self.logs[name].append(log)
        with log.open("wb") as fh:
            proc = subprocess.Popen(node_command(name) + ros_args(params), env=self.env, stdout=fh,
                                    stderr=subprocess.STDOUT, start_new_session=True)
        self.procs[name] = proc
        return proc

    def log(self, name: str) -> str:
        return "\n".join(p.read_text(errors="replace") for p in self.logs.get(name, []))

    def alive(self, name: str) -> bool:
        return self.procs[name].poll() is None

    def stop(self) -> None:
        for proc in self.procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in self.procs.values():
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


@pytest.fixture
def world(tmp_path: Path) -> Iterator[tuple[Nodes, Recorder, dict[str, str]]]:
    """Return (nodes, recorder, tiny scenario parameters) on a fresh domain."""
    domain = domain_id()
    os.environ.setdefault("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    nodes, rec = Nodes(tmp_path, domain), Recorder(domain)
    files = write_tiny(tmp_path)
    (tmp_path / "tiny.plan").write_text(TINY_PLAN)
    files["plan_file"] = str(tmp_path / "tiny.plan")
    try:
        yield nodes, rec, files
    finally:
        nodes.stop()
        rec.close()


def start_all(nodes: Nodes, files: dict[str, str], **executor: Any) -> None:
    models = {k: files[k] for k in ("robot_domain", "robot_problem")}
    human = {**models, "human_domain": files["human_domain"]}
    nodes.start("explainer", **human)
    nodes.start("mock_human", **human)
    # Explainer, mock human and the recorder: the executor starts when all three listen.
    params = {**models, "plan_file": files["plan_file"], "step_duration_s": 0.0, "min_subscribers": 3,
              "clearance_timeout_s": RUN_TIMEOUT_S, **executor}
    nodes.start("rover_executor", **params)


def explained(rec: Recorder) -> list[tuple[str, int]]:
    return [(e["plan_id"], e["step"]["index"]) for e in rec.of("/explanation") if e.get("kind") != "event"]


def oeg_command() -> list[str]:
    oeg = Path(sys.executable).parent / "oeg"
    return [str(oeg)] if oeg.is_file() else [sys.executable, "-m", "oeg_ros"]


def test_demo_tells_the_story_end_to_end_and_shows_where_the_robot_waited(tmp_path: Path) -> None:
    env = ros_env(tmp_path / "ros_log", domain_id())
    png = tmp_path / "timeline.png"
    demo = subprocess.Popen([*oeg_command(), "demo", "--step-duration", "0", "--domain-id", env["ROS_DOMAIN_ID"],
                             "--timeline", str(png)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        stdout, stderr = demo.communicate(timeout=600)
    finally:
        if demo.poll() is None:
            os.killpg(demo.pid, signal.SIGKILL)  # the demo and its nodes share its process group
    res = subprocess.CompletedProcess(demo.args, demo.returncode, stdout, stderr)
    out = res.stdout.splitlines()
    assert res.returncode == 0, res.stdout + res.stderr
    m = re.fullmatch(r"summary: steps=(\d+) explanations=(\d+) features=(\d+) surprises=(\d+)", out[-2])
    assert m, out[-5:]
    steps, explanations, features, surprises = map(int, m.groups())
    assert surprises == 0 and explanations >= 1 and features >= explanations
    said = [i for i, line in enumerate(out) if line.startswith("  >> Before I")]
    ran = [i for i, line in enumerate(out) if re.match(r"\s+\d+\. ", line)]
    assert len(said) == explanations and len(ran) == steps + 1
    assert all("human: as expected" in out[i] for i in ran)
    assert all(any(j == i + 1 or (j > i and all(k in said for k in range(i + 1, j))) for j in ran) for i in said)
    t = re.fullmatch(r"timing: first_clearance_s=([\d.]+) waited_s=([\d.]+) run_s=([\d.]+)", out[-1])
    assert t, out[-1]
    first, waited, run = map(float, t.groups())
    assert 0 < first <= run and 0 < waited <= run  # step 0 waited for its clearance, within the run
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    events = [json.loads(line) for line in png.with_suffix(".jsonl").read_text().splitlines()]
    started = sorted(e["index"] for e in events if e["node"] == "executor" and e["event"] == "started")
    assert started == list(range(steps + 1))
    assert any(e["node"] == "explainer" and e["event"] == "work" and e["planner_calls"] for e in events)


def test_demo_on_a_foreign_domain_narrates_it_in_words_end_to_end(tmp_path: Path) -> None:
    # IPC driverlog, and a person who thinks a truck drives without a driver (no phrase file).
    ipc = Path(__file__).resolve().parent / "data" / "ipc" / "driverlog"
    text = (ipc / "domain.pddl").read_text()
    needs_driver = "(at ?truck ?loc-from)\n   (driving ?driver ?truck) (link"
    assert needs_driver in text
    human = tmp_path / "driverlog-human.pddl"
    human.write_text(text.replace(needs_driver, "(at ?truck ?loc-from)\n   (link"))
    env = ros_env(tmp_path / "ros_log", domain_id())
    res = subprocess.run([*oeg_command(), "demo", "--robot-domain", str(ipc / "domain.pddl"), "--robot-problem",
                          str(ipc / "pfile1.pddl"), "--human-domain", str(human), "--step-duration", "0",
                          "--domain-id", env["ROS_DOMAIN_ID"]], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    out = res.stdout.splitlines()
    assert "  >> Before I walk driver1 from s1 to p1-0: I can only drive truck1 with driver1 when driver1 is " \
           "driving truck1." in out, res.stdout
    # Each step in words, then its PDDL.
    assert any(re.match(r"\s+5\. drive truck1 from s0 to s1 with driver1  \(drive-truck truck1 s0 s1 driver1\) "
                        r"+human: as expected$", line) for line in out), res.stdout


@pytest.mark.parametrize("case", ["demo-oeg", "tiny-oeg-minimal"])
def test_the_nodes_explain_exactly_what_oeg_explain_json_says(world: Any, case: str) -> None:
    nodes, rec, files = world
    scenario, strategy = case.split("-", 1)
    if scenario == "demo":  # the nodes' defaults; the executor plans for itself
        d = demo_dir()
        models = {"robot_domain": str(d / "demo_robot_domain.pddl"), "robot_problem": str(d / "demo_problem.pddl"),
                  "human_domain": str(d / "demo_human_domain.pddl")}
        plan_file, phrases = "", ["--phrases", str(d / "demo_phrases.yaml")]
    else:
        models = {k: files[k] for k in ("robot_domain", "robot_problem", "human_domain")}
        plan_file, phrases = files["plan_file"], []
    nodes.start("explainer", **models, strategy=strategy)
    nodes.start("mock_human", **models)
    nodes.start("rover_executor", robot_domain=models["robot_domain"], robot_problem=models["robot_problem"],
                plan_file=plan_file, step_duration_s=0.0, min_subscribers=3, clearance_timeout_s=RUN_TIMEOUT_S)
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the summary")
    (plan,) = rec.of("/plan")
    text = "".join("(" + " ".join([s["action"], *s["args"]]) + ")\n" for s in plan["steps"])
    (nodes.tmp / "robot.plan").write_text(text)
    cli = subprocess.run([*oeg_command(), "explain", "--json", "--quiet", "--strategy", strategy,
                          "--robot-domain", models["robot_domain"], "--robot-problem", models["robot_problem"],
                          "--human-domain", models["human_domain"], "--plan", str(nodes.tmp / "robot.plan"),
                          *phrases], env=nodes.env, capture_output=True, text=True, timeout=600)
    assert cli.returncode == 0, cli.stderr
    batch = json.loads(cli.stdout)
    wire = rec.of("/explanation")
    assert [(e["step"], e["features"], e["text"]) for e in batch["explanations"]] == [
        (m["step"]["index"], m["changes"], m["sentence"]) for m in wire]
    assert wire and all(m["strategy"] == strategy and m["minimal"] for m in wire)
    assert rec.summaries()[-1]["surprises"] == 0 and rec.order_problems() == []


def test_demo_reports_a_node_that_cannot_start_with_its_exit_code(tmp_path: Path) -> None:
    files = write_tiny(tmp_path)
    when = tmp_path / "when.pddl"
    when.write_text(Path(files["robot_domain"]).read_text().replace(
        ":effect (calibrated ?c))", ":effect (when (at ?r ?w) (calibrated ?c)))"))
    env = ros_env(tmp_path / "ros_log", domain_id())
    oeg = Path(sys.executable).parent / "oeg"
    cmd = [str(oeg) if oeg.is_file() else sys.executable, *([] if oeg.is_file() else ["-m", "oeg_ros"])]
    res = subprocess.run([*cmd, "demo", "--robot-domain", str(when), "--robot-problem", files["robot_problem"],
                          "--human-domain", files["human_domain"], "--domain-id", env["ROS_DOMAIN_ID"]],
                         env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 3, res.stdout + res.stderr
    assert "exited with code 3" in res.stderr and "not supported" in res.stderr
    assert "without a summary" not in res.stderr


def test_injected_failure_replans_and_explains_only_what_is_left(world: Any) -> None:
    nodes, rec, files = world
    start_all(nodes, files, fail_at_step=1)
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the summary after the replan")
    plans = rec.of("/plan")
    assert len(plans) == 2 and plans[0]["plan_id"] != plans[1]["plan_id"]
    first, second = plans
    assert second["replaces"] == first["plan_id"]
    assert second["prefix"] == [{"action": "calibrate", "args": ["rover0", "cam0", "w0"]}]
    assert [s["step"]["index"] for s in rec.of("/plan_step", status="FAILED", plan_id=first["plan_id"])] == [1]
    # e1 stays explained; the new plan gets only the explanation still needed (before driving back).
    assert explained(rec) == [(first["plan_id"], 0), (second["plan_id"], 2)]
    assert [e for e in rec.of("/explanation") if "changes" in e][1]["changes"] == [BASE_CHANGE]
    assert rec.order_problems() == []
    summary = rec.summaries()[-1]
    assert (summary["surprises"], summary["explanations"], summary["plans"]) == (0, 2, 2)
    # The explainer told the failure and the replan, in words, once each.
    told = rec.of("/explanation", kind="event")
    assert [(e["event"], e["plan_id"], e["source"]) for e in told] == [
        ("failure", first["plan_id"], "oeg"), ("replan", second["plan_id"], "oeg")]
    assert told[0]["sentence"] == "I could not move rover0 from w0 to w1: injected failure."
    assert told[1]["sentence"].startswith("I have a new plan because I could not move rover0 from w0 to w1")


def test_explainer_killed_and_restarted_mid_plan_loses_and_repeats_nothing(world: Any) -> None:
    nodes, rec, files = world
    start_all(nodes, files, step_duration_s=2.5)  # e2 comes ~7 s after step 0 starts: time to kill
    # Kill it once the human has judged step 0, so everyone holds e1. (A writer killed while
    # its last sample is in flight may reach some readers only; the session tests cover the
    # explainer dying between explaining a step and clearing it.)
    rec.spin_until(lambda: bool(rec.of("/human/feedback", kind="verdict")), RUN_TIMEOUT_S, "step 0 judged")
    assert len(rec.of("/explanation")) == 1
    nodes.procs["explainer"].send_signal(signal.SIGKILL)
    nodes.procs["explainer"].wait(timeout=30)
    assert not rec.of("/plan_step", status="EXECUTING", step={"index": 3, "action": "move",
                                                               "args": ["rover0", "w1", "w0"]}), "killed too late"
    nodes.start("explainer", **{k: files[k] for k in ("robot_domain", "robot_problem", "human_domain")})
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the summary after the restart")
    plan_id = rec.of("/plan")[0]["plan_id"]
    assert explained(rec) == [(plan_id, 0), (plan_id, 3)]
    assert rec.order_problems() == []
    assert rec.summaries()[-1]["surprises"] == 0
    assert "no clearance" not in nodes.log("rover_executor")
    assert "resuming from step" in nodes.log("explainer")


def test_malformed_and_stale_messages_are_counted_and_dropped_without_a_crash(world: Any) -> None:
    nodes, rec, files = world
    start_all(nodes, files, step_duration_s=0.3)
    rec.spin_until(lambda: bool(rec.of("/explanation")), RUN_TIMEOUT_S, "the first explanation")
    plan_id = rec.of("/plan")[0]["plan_id"]
    old = plan_id.rsplit("-", 1)[0] + "-0"
    step0 = {"index": 0, "action": "calibrate", "args": ["rover0", "cam0", "w0"]}
    inject = {
        "/plan_step": ["not json", json.dumps({"plan_id": plan_id}), "x" * (300 * 1024),
                       json.dumps({"plan_id": old, "step": step0, "status": "PENDING", "attempt": 0}),
                       json.dumps({"plan_id": old, "step": step0, "status": "EXECUTING"})],
        "/explainer/status": ["{", json.dumps({"plan_id": old, "index": 0, "status": "CLEARED", "changes": []})],
        "/explanation": ["[]", json.dumps(rec.of("/explanation")[0])],  # garbage, and a duplicate
        "/human_model/update": [json.dumps({"plan_id": plan_id, "changes": [
            {"kind": "precondition", "action": "fly", "atom": "(wings ?r)", "change": "add"}]})],
    }
    readers = {"/plan_step": 3, "/explainer/status": 2, "/explanation": 2, "/human_model/update": 3}
    for topic, n in readers.items():
        pub = rec.publisher(topic)
        rec.spin_until(lambda pub=pub, n=n: pub.get_subscription_count() >= n, 60, f"readers of {topic}")
    for topic, texts in inject.items():
        for text in texts:
            rec.publish(topic, text)
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the summary despite the garbage")
    expected = {
        "rover_executor": {"invalid": 1, "stale": 1},
        "explainer": {"invalid": 3, "oversized": 1, "stale": 1},
        "mock_human": {"invalid": 3, "oversized": 1, "stale": 1, "duplicate": 1},
    }

    def counted() -> bool:
        return all(int(rec.diag.get(node, {}).get(k, 0)) >= v for node, want in expected.items()
                   for k, v in want.items())

    rec.spin_until(counted, 60, f"diagnostics counters {expected}; have {rec.diag}")
    # The recorder also heard the duplicate it injected; the explainer itself gave two.
    assert sorted(set(explained(rec))) == [(plan_id, 0), (plan_id, 3)]
    assert rec.diag["explainer"]["explanations"] == "2" and rec.summaries()[-1]["surprises"] == 0
    assert all(nodes.alive(n) for n in ("rover_executor", "explainer", "mock_human"))


def test_bad_parameters_make_each_node_exit_non_zero_with_one_clear_error(tmp_path: Path) -> None:
    files = write_tiny(tmp_path)
    garbage = tmp_path / "garbage.pddl"
    garbage.write_text("(define (domain broken) (:action")
    mismatched = tmp_path / "mismatched.pddl"
    mismatched.write_text(Path(files["human_domain"]).read_text().replace("?y", "?to"))  # move's parameter names
    tiny = {k: files[k] for k in ("robot_domain", "robot_problem")}
    latin1 = tmp_path / "latin1.plan"
    latin1.write_bytes("(calibrate rover0 cam0 w0) ; caméra\n".encode("latin-1"))
    cases = {
        "missing file": ("explainer", {**tiny, "human_domain": str(tmp_path / "nope.pddl")}, 3, "not found"),
        "unparsable PDDL": ("rover_executor", {**tiny, "robot_domain": str(garbage)}, 3, "cannot parse"),
        "mismatched models": ("mock_human", {**tiny, "human_domain": str(mismatched)}, 3, "different parameters"),
        "unknown strategy": ("explainer", {**tiny, "human_domain": files["human_domain"], "strategy": "magic"}, 2,
                             "unknown strategy"),
        "missing plan file": ("rover_executor", {**tiny, "plan_file": str(tmp_path / "nope.plan")}, 4,
                              "cannot read plan file"),
        "wrong parameter type": ("rover_executor", {**tiny, "step_duration_s": "slow"}, 2, "step_duration_s"),
        "unknown planner": ("mock_human", {**tiny, "human_domain": files["human_domain"], "planner": "bogus"}, 2,
                            "unknown planner 'bogus'"),
        "plan file not UTF-8": ("rover_executor", {**tiny, "plan_file": str(latin1)}, 4, f"{latin1}: plan file is "
                                "not UTF-8"),
        "negative mission count": ("rover_executor", {**tiny, "missions": 0}, 2, "missions >= 1"),
    }
    env = ros_env(tmp_path / "ros_log", domain_id())
    procs = {case: subprocess.Popen(node_command(node) + ros_args(params), env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
             for case, (node, params, _, _) in cases.items()}
    for case, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        _, _, code, needle = cases[case]
        errors = [line for line in (out + err).splitlines() if "ERROR" in line]
        assert proc.returncode == code, (case, out, err)
        assert len(errors) == 1 and needle in errors[0], (case, errors)
        assert "Traceback" not in err, (case, err)


def test_human_model_update_spares_an_explanation_the_human_no_longer_needs(world: Any) -> None:
    nodes, rec, files = world
    human = {**{k: files[k] for k in ("robot_domain", "robot_problem")}, "human_domain": files["human_domain"]}
    nodes.start("explainer", **human)
    nodes.start("mock_human", **human)
    pub = rec.publisher("/human_model/update")  # latched: whoever starts later hears it too
    rec.spin_until(lambda: pub.get_subscription_count() >= 3, 60, "the explainer and the human listening")
    rec.publish("/human_model/update", json.dumps({"plan_id": "briefing-0", "changes": [BASE_CHANGE],
                                                   "source": "a briefing before the mission"}))
    nodes.start("rover_executor", robot_domain=files["robot_domain"], robot_problem=files["robot_problem"],
                plan_file=files["plan_file"], step_duration_s=0.0, min_subscribers=3, clearance_timeout_s=RUN_TIMEOUT_S)
    rec.spin_until(lambda: bool(rec.summaries()), RUN_TIMEOUT_S, "the summary")
    assert [i for _, i in explained(rec)] == [0]  # driving back needs no explanation now
    summary = rec.summaries()[-1]
    assert (summary["surprises"], summary["explanations"]) == (0, 1)


def test_executor_with_autostart_off_waits_for_a_lifecycle_manager(world: Any) -> None:
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    nodes, rec, files = world
    nodes.start("rover_executor", robot_domain=files["robot_domain"], robot_problem=files["robot_problem"],
                plan_file=files["plan_file"], step_duration_s=0.0, wait_for_explainer=False, autostart=False)
    get_state = rec.node.create_client(GetState, "/rover_executor/get_state")
    change = rec.node.create_client(ChangeState, "/rover_executor/change_state")
    rec.spin_until(lambda: change.service_is_ready() and get_state.service_is_ready(), 60, "lifecycle services")

    def call(client: Any, request: Any) -> Any:
        # A request sent just as the service is discovered can go unanswered (its reply path is
        # not matched yet): ask again, a bounded number of times. GetState is idempotent, and a
        # ChangeState sent twice fails the second time without changing anything.
        for _ in range(4):
            future = client.call_async(request)
            try:
                rec.spin_until(future.done, 15, f"the answer of {client.srv_name}")
            except AssertionError:
                continue
            return future.result()
        raise AssertionError(f"no answer from {client.srv_name}")

    assert call(get_state, GetState.Request()).current_state.label == "unconfigured"
    assert rec.of("/plan") == []  # nothing planned or published before it is configured and activated
    for transition, state in ((Transition.TRANSITION_CONFIGURE, "inactive"),
                              (Transition.TRANSITION_ACTIVATE, "active")):
        call(change, ChangeState.Request(transition=Transition(id=transition)))
        assert call(get_state, GetState.Request()).current_state.label == state
    rec.spin_until(lambda: bool(rec.of("/plan_step", status="SUCCEEDED", step={"index": 5, "action": None,
                                                                              "args": []})),
                   RUN_TIMEOUT_S, "the mission, run once activated")
    assert len(rec.of("/plan")) == 1
