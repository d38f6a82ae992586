"""The live display in a real browser: Debian's headless Chromium, driven by Selenium.

The real console scripts run as processes (display, explainer, mock human,
executor) on their own ROS domain; the page must show each explanation
before its step is marked running, and answer "Why?".
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import chromium, wait_for
from test_ros_processes import RUN_TIMEOUT_S, Nodes, world  # noqa: F401 - world is a fixture
from test_ros_support import Recorder

pytestmark = pytest.mark.ros


@pytest.fixture
def browser() -> Iterator[Any]:
    yield from chromium()


def start_display(nodes: Nodes, **params: Any) -> str:
    nodes.start("display", port=0, **params)
    found = wait_for(lambda: re.search(r"display at (http://127\.0\.0\.1:\d+/)", nodes.log("display")), 60,
                     "the display's URL in its log")
    return found.group(1)


def run_with_display(nodes: Nodes, files: dict[str, str], browser: Any, step_duration_s: float) -> None:
    """Open the display in the browser, then start explainer, mock human and executor on the tiny scenario."""
    from selenium.webdriver.common.by import By

    browser.get(start_display(nodes))
    wait_for(lambda: browser.find_element(By.ID, "connection").text == "live", 30, "the WebSocket")
    models = {k: files[k] for k in ("robot_domain", "robot_problem")}
    human = {**models, "human_domain": files["human_domain"]}
    nodes.start("explainer", **human)
    nodes.start("mock_human", **human)
    # Explainer, mock human, display and the recorder listen on /plan_step before the executor starts.
    nodes.start("rover_executor", **models, plan_file=files["plan_file"], step_duration_s=step_duration_s,
                min_subscribers=4, clearance_timeout_s=RUN_TIMEOUT_S)


def test_browser_shows_each_explanation_before_its_step_runs_and_answers_why(
    world: tuple[Nodes, Recorder, dict[str, str]], browser: Any, tmp_path: Path,  # noqa: F811
) -> None:
    from selenium.webdriver.common.by import By

    nodes, rec, files = world
    run_with_display(nodes, files, browser, step_duration_s=0.3)
    wait_for(lambda: "Finished" in browser.find_element(By.ID, "summary").text, RUN_TIMEOUT_S,
             "the summary on the page")
    log = browser.execute_script("return window.oegLog")
    explained = [e["index"] for e in log if e["type"] == "explanation"]
    assert explained == [0, 3], f"the tiny scenario is explained before steps 0 and 3; page log: {log}"
    for index in explained:
        shown = next(i for i, e in enumerate(log) if e["type"] == "explanation" and e["index"] == index)
        running = next(i for i, e in enumerate(log) if e["type"] == "step" and e["index"] == index
                       and e["status"] == "EXECUTING")
        assert shown < running, f"step {index} was marked running before its explanation was shown"
    # Every step in words, its PDDL on the detail line and as the tooltip.
    shown = [(browser.find_element(By.CSS_SELECTOR, f"#step-{i} .words").text,
              browser.find_element(By.CSS_SELECTOR, f"#step-{i} .pddl").text) for i in range(6)]
    assert shown == [("calibrate cam0 at w0", "(calibrate rover0 cam0 w0)"),
                     ("move rover0 from w0 to w1", "(move rover0 w0 w1)"),
                     ("take image with rover0 and cam0 at w1", "(take_image rover0 cam0 w1)"),
                     ("move rover0 from w1 to w0", "(move rover0 w1 w0)"),
                     ("communicate w1 with rover0 at w0", "(communicate rover0 w1 w0)"),
                     ("report that I am done", "")], shown
    assert browser.find_element(By.CSS_SELECTOR, "#step-3 .text").get_attribute("title") == "(move rover0 w1 w0)"
    history = browser.find_element(By.ID, "history").text
    assert "step 3:" in history and "surprised" not in history
    assert "explained" in browser.find_element(By.ID, "step-3").text

    browser.find_element(By.CSS_SELECTOR, "#step-3 button.why").click()
    try:
        answer = wait_for(lambda: browser.find_element(By.ID, "answer").text, 60, "the answer to Why?")
    except AssertionError as err:
        rec.executor.spin_once(timeout_sec=0.5)
        page = browser.execute_script("return window.oegLog")[-8:]
        raise AssertionError(f"{err}\npage: {page}\n{rec.dump(10)}\n{nodes.log('explainer')[-3000:]}\n"
                             f"{nodes.log('display')}") from None
    assert answer.startswith("Why move") and "I told you before it" in answer and "base" in answer
    browser.find_element(By.CSS_SELECTOR, "#step-1 button.why").click()
    wait_for(lambda: "what you would have done too" in browser.find_element(By.ID, "answer").text, 60,
             "the answer about a step that needed nothing")
    rec.spin_until(lambda: len(rec.of("/explanation", kind="answer")) == 2 and len(rec.of("/human/question")) == 2,
                   30, "both questions and both answers")
    answers = rec.of("/explanation", kind="answer")
    assert [a["step"]["index"] for a in answers] == [3, 1] and [a["answer"] for a in answers] == ["explained",
                                                                                               "expected"]
    assert rec.of("/human/question") == [{"plan_id": answers[0]["plan_id"], "step": 3},
                                         {"plan_id": answers[0]["plan_id"], "step": 1}]
    rec.spin_until(lambda: bool(rec.summaries()), 30, "the mock human's summary")
    summary = rec.summaries()[-1]
    assert summary["surprises"] == 0, "answers are not taken for explanations by the mock human"
    assert len(summary["predicted_shares"]) == 5 and 0 < summary["predicted_share"] <= 1
    assert "predicted share" in browser.find_element(By.ID, "summary").text
    browser.save_screenshot(str(tmp_path / "display.png"))
    assert (tmp_path / "display.png").stat().st_size > 10_000


def test_browser_asks_why_not_about_an_upcoming_step_from_the_foils_offered_and_what_next(
    world: tuple[Nodes, Recorder, dict[str, str]], browser: Any,  # noqa: F811
) -> None:
    from selenium.webdriver.common.by import By

    nodes, rec, files = world
    run_with_display(nodes, files, browser, step_duration_s=120.0)  # long steps: 1.. stay upcoming while asked
    wait_for(lambda: any("running" in (e.get_attribute("class") or "") for e in
                         browser.find_elements(By.ID, "step-0")), RUN_TIMEOUT_S, "step 0 running")
    assert not browser.find_element(By.CSS_SELECTOR, "#step-0 button.why-not").is_displayed(), "it has started"
    browser.find_element(By.CSS_SELECTOR, "#step-3 button.why-not").click()

    def offered() -> Any:
        # Each foil reads in words; its PDDL is the button's title.
        return {b.get_attribute("title"): b for b in browser.find_elements(By.CSS_SELECTOR, "#foils-3 button.foil")}

    try:
        foils = wait_for(offered, 60, "the foils offered for step 3")
    except AssertionError as err:
        raise AssertionError(f"{err}\n{nodes.log('explainer')[-3000:]}\n{nodes.log('display')}") from None
    assert "(calibrate rover0 cam0 w1)" in foils and "(move rover0 w1 w0)" not in foils, "not the step itself"
    assert foils["(calibrate rover0 cam0 w1)"].text == "calibrate cam0 at w1", "the foil in words"
    foils["(calibrate rover0 cam0 w1)"].click()
    answer = wait_for(lambda: (t := browser.find_element(By.ID, "answer").text).startswith("Why not") and t, 120,
                      "the answer to Why not…?")
    assert answer.startswith("Why not calibrate cam0 at w1? Starting with it, the best I could do takes "
                             "3 steps, 1 more than my plan from here (2 steps).")
    assert not browser.find_elements(By.ID, "foils-3"), "the menu closes once a foil is chosen"
    assert "Why not? step 3:" in browser.find_element(By.ID, "history").text
    browser.find_element(By.ID, "what-next").click()
    wait_for(lambda: browser.find_element(By.ID, "answer").text.startswith("What next? I will "), 60,
             "the answer to What next?")
    rec.spin_until(lambda: len(rec.of("/explanation", kind="answer")) == 3, 30, "three answers")
    options, why_not, what_next = rec.of("/explanation", kind="answer")
    assert (options["answer"], why_not["answer"], what_next["answer"]) == ("options", "costlier", "next")
    assert why_not["result"]["foil_cost"] == 3 and why_not["result"]["robot_cost"] == 2
    plan_id = why_not["plan_id"]
    assert rec.of("/human/question") == [
        {"plan_id": plan_id, "step": 3, "kind": "why_not"},
        {"plan_id": plan_id, "step": 3, "kind": "why_not", "foil": {"action": "calibrate",
                                                                    "args": ["rover0", "cam0", "w1"]}},
        {"plan_id": plan_id, "step": 1, "kind": "what_next"}]


def test_display_on_a_busy_port_exits_with_a_usage_error_naming_it(world: tuple[Nodes, Recorder, dict[str, str]],  # noqa: F811
                                                                   ) -> None:
    import socket

    nodes, _, _ = world
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = nodes.start("display", port=port)
        assert proc.wait(timeout=60) == 2
    assert f"cannot start: display cannot listen on 127.0.0.1:{port}" in nodes.log("display")


def test_demo_with_display_or_speak_starts_the_display_before_the_executor_waits_for_it() -> None:
    from oeg_ros.tools.cli import build_parser
    from oeg_ros.tools.demo import commands

    plain = commands(build_parser().parse_args(["demo"]))
    assert "display" not in plain and "min_subscribers:=2" in plain["rover_executor"]
    shown = commands(build_parser().parse_args(["demo", "--display", "--display-port", "8055"]))
    assert list(shown)[0] == "display" and "port:=8055" in shown["display"] and "speak:=false" in shown["display"]
    assert "min_subscribers:=3" in shown["rover_executor"]
    spoken = commands(build_parser().parse_args(["demo", "--speak", "--speech-dir", "/tmp/x"]))
    assert "speak:=true" in spoken["display"] and "speech_dir:=/tmp/x" in spoken["display"]


def test_display_node_in_process_shows_the_topics_and_publishes_questions(tmp_path: Path,
                                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    import asyncio
    import json
    import threading
    import urllib.request

    import aiohttp
    from rclpy.parameter import Parameter
    from test_ros_support import domain_id

    from oeg_ros.protocol import messages
    from oeg_ros.ros.display import Display

    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rec = Recorder(domain_id())
    node = Display(context=rec.ctx, parameter_overrides=[Parameter("port", value=0)])
    rec.executor.add_node(node)
    try:
        step = {"index": 0, "action": "go", "args": ["a", "b"]}
        plan = {"plan_id": "r-1", "steps": [step], "cost": 1, "prefix": []}
        rec.spin_until(lambda: rec.node.count_subscribers("/explanation") >= 2, 30, "the display's subscriptions")
        rec.publish("/plan", messages.encode("plan", plan))
        rec.publish("/plan_step", messages.encode("plan_step", {"plan_id": "r-1", "step": step,
                                                                "status": "EXECUTING", "explained": True}))
        rec.publish("/explanation", "not json")  # dropped and counted; the display keeps serving

        def state() -> dict[str, Any]:
            with urllib.request.urlopen(f"{node.url}state", timeout=5) as resp:
                return json.loads(resp.read())

        rec.spin_until(lambda: state()["plan_id"] == "r-1", 30, "the plan on the page")
        assert [s["text"] for s in state()["steps"]] == ["go a b", "report that I am done"]
        assert state()["status"] == {}, "a step that says it was explained waits for its explanation"
        rec.publish("/explanation", messages.encode("explanation", {
            "plan_id": "r-1", "step": step, "changes": [{"kind": "init", "action": None, "atom": "(at a)",
                                                         "change": "add"}],
            "sentence": "Before I go from a to b: at the start, a is at.", "strategy": "oeg", "minimal": True}))
        rec.spin_until(lambda: state()["status"] == {"0": "EXECUTING"}, 30, "the step shown after its explanation")
        assert [h["type"] for h in state()["history"]] == ["explanation"]

        replies: list[dict[str, Any]] = []

        async def ask() -> None:
            async with aiohttp.ClientSession() as s, s.ws_connect(f"{node.url}ws") as ws:
                await ws.receive_json()  # the snapshot
                await ws.send_str(json.dumps({"type": "question", "plan_id": "r-1", "step": 0}))
                replies.append(await ws.receive_json(timeout=10))
                await ws.send_str(json.dumps({"type": "question", "plan_id": "r-1", "step": -3}))
                replies.append(await ws.receive_json(timeout=10))

        asker = threading.Thread(target=lambda: asyncio.run(ask()))
        asker.start()
        rec.spin_until(lambda: bool(rec.of("/human/question")) and not asker.is_alive(), 30, "the question")
        assert rec.of("/human/question") == [{"plan_id": "r-1", "step": 0}]
        assert [r["type"] for r in replies] == ["asked", "error"]
        assert node.server.rejected == 1
        rec.spin_until(lambda: rec.diag.get("display", {}).get("invalid") == "1", 30, "the bad message counted")
    finally:
        node.close()
        node.destroy_node()
        rec.close()
