"""The `oeg` command line: every exit code reached with a real bad file, and the --json contract."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from conftest import (
    CORRIDOR,
    check_json_result,
    corridor_problem,
    shown,
    write,
)

from oeg_ros.core.errors import Exit
from oeg_ros.core.features import Change
from oeg_ros.tools.cli import main


def oeg(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    """Run the real CLI in this process; return (exit code, stdout, stderr)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def model_args(pair: Any, human: bool = True) -> list[str | Path]:
    f = pair.files
    args: list[str | Path] = ["--robot-domain", f["robot_domain"], "--robot-problem", f["robot_problem"]]
    if human:
        args += ["--human-domain", f["human_domain"], "--human-problem", f["human_problem"]]
    return args


def changes_of(data: dict[str, Any]) -> list[tuple[int, list[str]]]:
    return shown([(e["step"], [Change.from_json(f) for f in e["features"]]) for e in data["explanations"]])


# -- 0: ok ------------------------------------------------------------------------


def test_explain_json_prints_exactly_one_object_with_the_documented_keys(scenario: Any, tmp_path: Path) -> None:
    pair = scenario("shortcut")
    proc = subprocess.run(
        [sys.executable, "-m", "oeg_ros", "explain", *map(str, model_args(pair)), "--strategy", "oeg", "--json"],
        capture_output=True, text=True, cwd=tmp_path, timeout=300,
    )
    assert proc.returncode == Exit.OK, proc.stderr
    assert proc.stdout.count("\n") == 1 and proc.stdout.endswith("}\n")
    data = json.loads(proc.stdout)
    assert isinstance(data, dict)
    assert {"strategy", "plan", "plan_cost", "explanations", "total_features", "stats"} <= set(data)
    assert data["strategy"] == "oeg"
    assert data["plan"] == [{"index": 0, "action": "long1", "args": [], "text": "long1"},
                            {"index": 1, "action": "long2", "args": [], "text": "long2"}]
    assert data["plan_cost"] == 2
    for e in data["explanations"]:
        assert set(e) == {"step", "features", "text"}
        assert isinstance(e["text"], str) and e["text"]
    assert changes_of(data) == [(0, ["add precondition short (r)"])]
    assert data["explanations"][0]["features"] == [
        {"kind": "precondition", "action": "short", "atom": "(r)", "change": "add"}
    ]
    assert data["total_features"] == 1
    stats = data["stats"]
    assert {"planner_calls", "cache_hits", "wall_s"} <= set(stats)
    assert isinstance(stats["planner_calls"], int) and stats["planner_calls"] >= 1
    assert isinstance(stats["cache_hits"], int) and isinstance(stats["wall_s"], (int, float))
    check_json_result(pair.robot, pair.human, data)


def test_explain_json_puts_the_end_of_plan_at_step_n(capsys: pytest.CaptureFixture[str], scenario: Any) -> None:
    pair = scenario("end-goal")
    code, out, err = oeg(capsys, "explain", *model_args(pair), "--strategy", "oeg-minimal", "--json", "--quiet")
    assert code == Exit.OK, err
    assert err == ""
    data = json.loads(out)
    n = len(data["plan"])
    assert changes_of(data) == [(n, ["remove goal - (flag)"])]
    assert data["explanations"][0]["text"].startswith("Before I report that I am done")
    check_json_result(pair.robot, pair.human, data)


def test_explain_uses_the_given_plan_and_phrase_file(capsys: pytest.CaptureFixture[str], scenario: Any,
                                                     tmp_path: Path) -> None:
    pair = scenario("keys")
    phrases = write(tmp_path, "phrases.yaml", 'actions:\n  pick: "pick up {?k}"\n  charge: "charge my battery"\n')
    code, out, err = oeg(capsys, "explain", *model_args(pair), "--plan", pair.files["plan"], "--strategy", "oeg",
                         "--phrases", phrases, "--json", "--quiet")
    assert code == Exit.OK, err
    data = json.loads(out)
    assert [(s["action"], s["args"]) for s in data["plan"]] == [
        ("pick", ["k1"]), ("unlock", ["k1", "d1"]), ("charge", []), ("enter", ["d1"])
    ]
    assert [e["text"].split(":")[0] for e in data["explanations"]] == [
        "Before I pick up k1", "Before I charge my battery"
    ]
    check_json_result(pair.robot, pair.human, data)


def test_paper_faithful_mode_names_the_planner_and_its_version(capsys: pytest.CaptureFixture[str],
                                                               scenario: Any) -> None:
    # Every optimal plan in every model between M^H and M^R is unique here, so
    # "the plan the planner returns" does not depend on tie-breaking.
    pair = scenario("shortcut")
    code, out, err = oeg(capsys, "explain", *model_args(pair), "--strategy", "oeg-minimal", "--explicability", "plan",
                         "--json", "--quiet")
    assert code == Exit.OK, err
    data = json.loads(out)
    assert data["explicability"] == "plan"
    assert "symk" in data["planner"] and any(ch.isdigit() for ch in data["planner"])
    assert changes_of(data) == [(0, ["add precondition short (q)"])]
    check_json_result(pair.robot, pair.human, data)


def test_nothing_to_explain_is_an_empty_list_for_up_front_strategies_too(capsys: pytest.CaptureFixture[str],
                                                                          scenario: Any) -> None:
    pair = scenario("tie-ba")
    for strategy in ("mme", "oeg"):
        code, out, err = oeg(capsys, "explain", *model_args(pair), "--plan", pair.files["plan"], "--strategy", strategy,
                             "--json", "--quiet")
        assert code == Exit.OK, err
        data = json.loads(out)
        assert data["explanations"] == [] and data["total_features"] == 0
        assert [s["args"] for s in data["plan"]] == [["b"], ["a"]]
        check_json_result(pair.robot, pair.human, data)


def test_explain_prints_a_transcript_without_json(capsys: pytest.CaptureFixture[str], scenario: Any) -> None:
    pair = scenario("keys")
    code, out, err = oeg(capsys, "explain", *model_args(pair), "--plan", pair.files["plan"], "--strategy", "mce",
                         "--quiet")
    assert code == Exit.OK, err
    lines = out.splitlines()
    assert lines[0].startswith("strategy: mce")
    assert sum(line.strip().startswith(">>") for line in lines) == 1
    assert "(pick k1)" in out and "(enter d1)" in out
    assert "features: 2" in out


def test_features_lists_delta_and_marks_vacuous_differences(capsys: pytest.CaptureFixture[str], scenario: Any) -> None:
    pair = scenario("vacuous")
    code, out, err = oeg(capsys, "features", *model_args(pair), "--json")
    assert code == Exit.OK, err
    data = json.loads(out)
    assert [(d["kind"], d["action"], d["atom"], d["change"], d["vacuous"]) for d in data] == [
        ("delete_effect", "beam", "(free ?c)", "add", True),
        ("precondition", "collect", "(at_site)", "add", False),
    ]
    code, out, err = oeg(capsys, "features", *model_args(pair))
    assert code == Exit.OK, err
    lines = out.strip().splitlines()
    assert lines[-1] == "2 differences"
    assert "vacuous" in lines[0] and "beam" in lines[0] and "vacuous" not in lines[1]


def test_plan_prints_an_optimal_plan_and_its_cost(capsys: pytest.CaptureFixture[str], scenario: Any) -> None:
    f = scenario("end-goal").files
    code, out, err = oeg(capsys, "plan", "--domain", f["robot_domain"], "--problem", f["robot_problem"], "--json")
    assert code == Exit.OK, err
    assert json.loads(out) == {
        "plan": [
            {"index": 0, "action": "move", "args": ["a", "b"]},
            {"index": 1, "action": "move", "args": ["b", "c"]},
        ],
        "plan_cost": 2,
    }
    code, out, err = oeg(capsys, "plan", "--domain", f["robot_domain"], "--problem", f["robot_problem"])
    assert code == Exit.OK, err
    assert out.splitlines()[:2] == ["(move a b)", "(move b c)"]
    assert "cost = 2" in out


# -- 2: usage ---------------------------------------------------------------------------


@pytest.mark.parametrize("extra, says", [
    (["--no-such-flag"], "unrecognized arguments: --no-such-flag"),
    (["--strategy", "best"], "invalid choice: 'best'"),
    (["--planner", "lama"], "invalid choice: 'lama'"),
    (["--timeout", "soon"], "invalid float value"),
])
def test_bad_flag_is_a_usage_error(capsys: pytest.CaptureFixture[str], scenario: Any, extra: list[str],
                                   says: str) -> None:
    code, out, err = oeg(capsys, "explain", *model_args(scenario("keys")), *extra)
    assert code == Exit.USAGE == 2
    assert says in err and out == ""


def test_missing_required_model_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = oeg(capsys, "explain", "--robot-problem", "p.pddl")
    assert code == Exit.USAGE
    assert "--robot-domain" in err


# -- 3: bad model input -----------------------------------------------------------------

CONDITIONAL = CORRIDOR.replace(
    ":effect (and (not (at ?from)) (at ?to)))",
    ":effect (and (not (at ?from)) (at ?to) (when (flag) (link ?to ?from))))",
).replace("(:requirements :strips :typing)", "(:requirements :strips :typing :conditional-effects)")
OTHER_PARAMS = CORRIDOR.replace(
    ":parameters (?from - loc ?to - loc)\n  :precondition (and (at ?from) (link ?from ?to))",
    ":parameters (?to - loc ?from - loc)\n  :precondition (and (at ?from) (link ?from ?to))",
)


def test_missing_file_is_bad_model_input_naming_it(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    prob = write(tmp_path, "p.pddl", corridor_problem())
    absent = tmp_path / "no-such-domain.pddl"
    code, _, err = oeg(capsys, "explain", "--robot-domain", absent, "--robot-problem", prob)
    assert code == Exit.BAD_MODEL == 3
    assert str(absent) in err and "not found" in err and "bad model input" in err


@pytest.mark.parametrize("which, text, reason", [
    ("domain", CORRIDOR.replace("(:action raise_flag", "(:action raise_flag (:parameters"), "cannot parse PDDL domain"),
    ("problem", corridor_problem().replace("(:goal", "(:goal (and"), "cannot parse PDDL problem"),
    ("domain", CONDITIONAL, "conditional effects (when) are not supported"),
])
def test_malformed_or_unsupported_pddl_is_bad_model_input_naming_the_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, which: str, text: str, reason: str
) -> None:
    dom = write(tmp_path, "domain.pddl", text if which == "domain" else CORRIDOR)
    prob = write(tmp_path, "problem.pddl", text if which == "problem" else corridor_problem())
    code, _, err = oeg(capsys, "explain", "--robot-domain", dom, "--robot-problem", prob, "--quiet")
    assert code == Exit.BAD_MODEL, err
    assert "bad model input" in err and reason in err
    assert str(dom if which == "domain" else prob) in err


def test_pair_with_different_objects_is_bad_model_input(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    dom = write(tmp_path, "domain.pddl", CORRIDOR)
    rp = write(tmp_path, "robot-problem.pddl", corridor_problem())
    hp = write(tmp_path, "human-problem.pddl", corridor_problem(objects="a b c d e f - loc"))
    code, _, err = oeg(capsys, "explain", "--robot-domain", dom, "--robot-problem", rp, "--human-problem", hp)
    assert code == Exit.BAD_MODEL, err
    assert "different objects" in err and "only the human model has objects f" in err
    assert str(hp) in err or str(rp) in err, f"the message names neither problem file: {err}"


def test_pair_with_different_action_parameters_is_bad_model_input(capsys: pytest.CaptureFixture[str],
                                                                   tmp_path: Path) -> None:
    rd = write(tmp_path, "robot-domain.pddl", CORRIDOR)
    hd = write(tmp_path, "human-domain.pddl", OTHER_PARAMS)
    prob = write(tmp_path, "problem.pddl", corridor_problem())
    code, _, err = oeg(capsys, "explain", "--robot-domain", rd, "--robot-problem", prob, "--human-domain", hd)
    assert code == Exit.BAD_MODEL, err
    assert "action move has different parameters" in err
    assert str(hd) in err or str(rd) in err, f"the message names neither domain file: {err}"


def test_bad_phrase_file_is_bad_model_input(capsys: pytest.CaptureFixture[str], scenario: Any,
                                            tmp_path: Path) -> None:
    bad = write(tmp_path, "phrases.yaml", "actions: [unclosed\n")
    code, _, err = oeg(capsys, "explain", *model_args(scenario("keys")), "--phrases", bad, "--quiet")
    assert code == Exit.BAD_MODEL
    assert str(bad) in err and "YAML" in err


# -- 4: robot plan invalid or not optimal -------------------------------------------------


@pytest.mark.parametrize("plan, says", [
    ("(move a b)\n(move b e)\n", "step 1 (move b e) needs (link b e)"),
    ("(move a d)\n(move d e)\n(move e c)\n", "optimal cost is 2"),
    ("(move a b)\n", "does not reach the goal"),
    ("(move a b)\n(fly b c)\n", "fly"),
    ("(move a b)\nmove b c\n", "line 2"),
])
def test_bad_robot_plan_is_rejected_naming_the_step_or_the_optimal_cost(
    capsys: pytest.CaptureFixture[str], scenario: Any, tmp_path: Path, plan: str, says: str
) -> None:
    pair = scenario("end-goal")
    path = write(tmp_path, "robot.plan", plan)
    code, _, err = oeg(capsys, "explain", *model_args(pair, human=False), "--plan", path, "--quiet")
    assert code == Exit.BAD_PLAN == 4, err
    assert says in err
    if says == "optimal cost is 2":
        assert "costs 3" in err
    if says == "line 2":
        assert str(path) in err


# -- 5: planner failure or timeout ------------------------------------------------------------


def test_planner_timeout_is_a_planner_failure(capsys: pytest.CaptureFixture[str], scenario: Any) -> None:
    # The robot's plan must be searched for, and no planner starts within 1 ms.
    code, out, err = oeg(capsys, "explain", *model_args(scenario("keys")), "--timeout", "0.001", "--quiet")
    assert code == Exit.PLANNER == 5
    assert "planner failure" in err and "timed out" in err
    assert out == ""


# -- bad input named, in every form (issue 9) ------------------------------------------------


def test_plan_or_phrase_file_that_is_not_utf8_is_named_with_its_exit_code(capsys: pytest.CaptureFixture[str],
                                                                         scenario: Any, tmp_path: Path) -> None:
    latin1 = tmp_path / "latin1.txt"
    latin1.write_bytes("(move a b) ; d\xe9j\xe0\n".encode("latin-1"))
    code, _, err = oeg(capsys, "explain", *model_args(scenario("end-goal")), "--plan", latin1, "--quiet")
    assert code == Exit.BAD_PLAN and str(latin1) in err and "not UTF-8" in err
    code, _, err = oeg(capsys, "explain", *model_args(scenario("keys")), "--phrases", latin1, "--quiet")
    assert code == Exit.BAD_MODEL and str(latin1) in err and "not UTF-8" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("command", ["explain", "plan"])
@pytest.mark.parametrize("value", ["0", "-5", "nan"])
def test_timeout_must_be_above_zero(capsys: pytest.CaptureFixture[str], scenario: Any, command: str,
                                    value: str) -> None:
    f = scenario("keys").files
    models = (model_args(scenario("keys")) if command == "explain"
              else ["--domain", f["robot_domain"], "--problem", f["robot_problem"]])
    code, out, err = oeg(capsys, command, *models, "--timeout", value)
    assert code == Exit.USAGE and "--timeout" in err and "above 0" in err and out == ""


def test_unsolvable_model_is_bad_model_input(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    dom = write(tmp_path, "domain.pddl", CORRIDOR)
    prob = write(tmp_path, "problem.pddl", corridor_problem(links="", goal="(at c)"))
    code, out, err = oeg(capsys, "plan", "--domain", dom, "--problem", prob)
    assert code == Exit.BAD_MODEL and "no plan to its goal (unsolvable)" in err and out == ""


def test_sigterm_during_a_planner_call_ends_the_planner_and_removes_its_folder(tmp_path: Path) -> None:
    import os
    import signal
    import time

    config = Path(__file__).resolve().parent.parent / "config"
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    cmd = [sys.executable, "-m", "oeg_ros", "explain", "--robot-domain", config / "demo_robot_domain.pddl",
           "--robot-problem", config / "demo_problem.pddl", "--human-domain", config / "demo_human_domain.pddl",
           "--quiet"]
    proc = subprocess.Popen([str(c) for c in cmd], env={**os.environ, "TMPDIR": str(scratch)}, cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not any(scratch.iterdir()) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert proc.poll() is None, "explain ended before a planner call was seen"
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == Exit.TERMINATED == 128 + signal.SIGTERM, err
    assert list(scratch.iterdir()) == []
    mine = []
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if str(scratch).encode() in cmdline.read_bytes():
                mine.append(cmdline.parent.name)
        except OSError:
            pass
    assert mine == [], "a planner outlived the command"
