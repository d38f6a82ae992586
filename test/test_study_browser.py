"""The study's page in a real browser: Debian's headless Chromium, driven by Selenium.

Ten participants, two per condition, go through consent, the introduction,
the task, the TLX items and the comment, one after the other in one
browser (as on a lab computer); then the database must hold exactly their
answers.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from browser_support import chromium, wait_for
from study_support import serving, write_study

from oeg_ros.human.study.config import TLX_ITEMS
from oeg_ros.human.study.store import Store

CONDITIONS = ["oeg", "oeg-minimal", "mce", "mme", "none"]


@pytest.fixture
def browser() -> Iterator[Any]:
    yield from chromium()


def take_part(driver: Any, url: str, i: int) -> dict[str, Any]:
    """One participant through the page; return what they answered (and what they saw)."""
    from selenium.webdriver.common.by import By

    def find(id_: str) -> Any:
        return driver.find_element(By.ID, id_)

    def phase() -> str:
        return str(find("screen-consent").find_element(By.XPATH, "/html/body").get_attribute("data-phase"))

    driver.get(url)
    wait_for(lambda: phase() == "consent", 30, "the consent screen")
    assert find("start").get_attribute("disabled") is not None, "no start without consent"
    find("consent-box").click()
    find("start").click()
    wait_for(lambda: phase() == "intro", 30, "the introduction")
    code = find("code").text
    assert driver.execute_script("return document.querySelector('#screen-intro img.picture').naturalWidth") > 0
    find("intro-done").click()
    choices, said = [], []
    for k in range(5):
        title = f"Step {k + 1} of 5"
        wait_for(lambda t=title: phase() == "task" and find("step-title").text == t, 30, title)
        said.append(k if find("said").is_displayed() else None)
        options = driver.find_elements(By.CSS_SELECTOR, "#options input[name=choice]")
        pick = options[(i + k) % len(options)]  # the last one is "I do not know"
        value = pick.get_attribute("value")
        choices.append(value or None)
        pick.click()
        find("submit").click()
        wait_for(lambda: find("outcome").is_displayed(), 30, f"what the robot did at step {k}")
        find("next").click()
    tlx = {}
    for j, item in enumerate(TLX_ITEMS):
        wait_for(lambda it=item: phase() == "tlx" and find("tlx-slider").get_attribute("data-item") == it, 30, item)
        value = 5 * ((i * 7 + j * 3) % 21)
        driver.execute_script("const s = document.getElementById('tlx-slider'); s.value = arguments[0];"
                              "s.dispatchEvent(new Event('input'));", str(value))
        assert find("tlx-value").text == str(value)
        tlx[item] = value
        find("tlx-next").click()
    wait_for(lambda: phase() == "comment", 30, "the comment")
    comment = f"participant {i}: the robot was clear"
    find("comment").send_keys(comment)
    find("finish").click()
    wait_for(lambda: phase() == "done", 30, "the end")
    return {"code": code, "choices": choices, "tlx": tlx, "comment": comment,
            "said": [k for k in said if k is not None]}


def test_participants_in_every_condition_answer_in_the_browser_and_the_database_holds_exactly_that(
        tmp_path: Path, browser: Any) -> None:
    db = tmp_path / "db.sqlite"
    with serving(write_study(tmp_path, conditions=CONDITIONS, participants_per_condition=2), db) as server:
        sc = server.handlers.scenario
        explained_at = {c: sc.explanation_steps(c) for c in CONDITIONS}
        done = [take_part(browser, server.url, i) for i in range(10)]
        browser.save_screenshot(str(tmp_path / "study.png"))
    store = Store(db)
    participants = {p.code: p for p in store.participants()}
    answers = store.answers()
    store.close()
    assert sorted(participants) == sorted(d["code"] for d in done), "one participant per run through the page"
    assert sorted(p.condition for p in participants.values()) == sorted(CONDITIONS * 2)
    for d in done:
        p = participants[d["code"]]
        mine = [a for a in answers if a.code == d["code"]]
        assert p.finished is not None
        assert [a.value for a in mine if a.kind == "predict"] == d["choices"]
        assert [a.item for a in mine if a.kind == "predict"] == ["0", "1", "2", "3", "4"]
        assert {a.item: a.value for a in mine if a.kind == "tlx"} == d["tlx"]
        assert [a.value for a in mine if a.kind == "comment"] == [d["comment"]]
        assert sorted({a.kind for a in mine}) == ["comment", "consent", "intro", "predict", "shown", "tlx"]
        assert len(mine) == 1 + 1 + 5 + 5 + 5 + 1, "nothing stored twice, nothing more"
        # The robot spoke at its strategy's steps (and never in condition none).
        assert d["said"] == [k for k in explained_at[p.condition] if k < 5], p.condition
    assert len(answers) == 10 * 18


def test_with_a_token_the_printed_url_works_in_the_browser_and_the_bare_address_does_not(
        tmp_path: Path, browser: Any) -> None:
    from selenium.webdriver.common.by import By

    token = "browser-token-0123456789"
    with serving(write_study(tmp_path), tmp_path / "db.sqlite", token=token) as server:
        browser.get(server.url.split("?")[0])
        assert "needs its token" in browser.find_element(By.TAG_NAME, "body").text
        done = take_part(browser, server.url, 0)  # the cookie carries the token to the assets and the API
        codes = [p.code for p in server.handlers.store.participants()]
    assert codes == [done["code"]]
