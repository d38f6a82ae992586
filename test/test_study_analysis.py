"""The study's analysis on a fixed synthetic data set, against figures worked out by hand.

Robot plan (a) (b) (c) (d) (e). Condition oeg: three kept participants and
one whose plan is too short; condition mce: three kept and one unfinished.
TLX rows are (mental, temporal, performance, effort, frustration).
"""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import pytest

from oeg_ros.human.study.analysis import cronbach_alpha, load, per_participant, report, summarize, welch
from oeg_ros.human.study.config import TLX_ITEMS
from oeg_ros.human.study.store import Store

PLAN = ["(a)", "(b)", "(c)", "(d)", "(e)"]
OEG_TLX = [(10, 20, 30, 40, 50), (20, 20, 40, 40, 60), (30, 30, 50, 50, 70)]
MCE_TLX = [(40, 30, 50, 60, 70), (60, 50, 50, 40, 90), (50, 40, 80, 50, 80)]
OEG_CHOICES = [PLAN, ["(a)", None, "(c)", "(c)", "(e)"], ["(b)", "(a)", "(c)", "(d)", "(e)"]]


@pytest.fixture
def db(tmp_path: Path) -> Path:
    path = tmp_path / "synthetic.sqlite"
    ticks = itertools.count(1000.0, 1.0)  # every stored answer one second after the one before
    store = Store(path, clock=lambda: next(ticks))
    store.set_meta({"scenario": {"plan": PLAN}, "study": {"name": "synthetic", "conditions": ["oeg", "mce"]}})
    order = ["oeg", "oeg", "oeg", "mce", "mce", "mce", "oeg", "mce"]

    def participant(choices: list[str | None], tlx: tuple[int, ...] | None) -> None:
        p = store.join(order)
        store.answer(p.code, "consent", "", True)
        store.answer(p.code, "intro", "", True)
        for k, choice in enumerate(choices):
            store.answer(p.code, "shown", str(k), None, once=False)
            store.answer(p.code, "predict", str(k), choice)
        if tlx is not None:
            for item, value in zip(TLX_ITEMS, tlx):
                store.answer(p.code, "tlx", item, value)
            store.finish(p.code, "a comment, with a comma")

    for choices, tlx in zip(OEG_CHOICES, OEG_TLX):
        participant(choices, tlx)
    for tlx in MCE_TLX:
        participant(PLAN, tlx)
    participant(["(a)", None, None, None, None], (50,) * 5)  # oeg: a plan of one step
    participant(["(a)", "(b)"], None)  # mce: left after two steps
    store.close()
    return path


def test_counts_exclusions_shares_and_weighted_ratings_per_condition(db: Path) -> None:
    s = summarize(load(db))
    assert (s["oeg"]["joined"], s["oeg"]["kept"], s["oeg"]["excluded"]) == (4, 3, {"plan shorter than 4 steps": 1})
    assert (s["mce"]["joined"], s["mce"]["kept"], s["mce"]["excluded"]) == (4, 3, {"unfinished": 1})
    # Weighted = (5 m + 4 t + 3 p + 2 e + f) / 15: oeg 350/15, 440/15, 590/15 (mean 1380/45); mce 660, 820, 830 /15.
    assert s["oeg"]["weighted"]["mean"] == pytest.approx(1380 / 45)
    assert s["mce"]["weighted"]["mean"] == pytest.approx(2310 / 45)
    # oeg deviations from 30.667: -7.333, -1.333, 8.667 -> variance 130.667 / 2.
    assert s["oeg"]["weighted"]["sd"] ** 2 == pytest.approx(65.3333, abs=1e-3)
    assert s["oeg"]["mental"]["mean"] == 20 and s["oeg"]["mental"]["sd"] == pytest.approx(10)
    # Shares: P1 all five; P2 predicted (a)(c)(c)(e): a, c, e of the robot's five = 0.6; P3 all five, in another order.
    assert s["oeg"]["share"]["mean"] == pytest.approx((1 + 0.6 + 1) / 3)
    # Right: P1 5/5, P2 (a)(c)(e) 3/5, P3 (c)(d)(e) 3/5.
    assert s["oeg"]["right"]["mean"] == pytest.approx((1 + 0.6 + 0.6) / 3)
    assert s["mce"]["share"]["mean"] == 1.0 and s["mce"]["share"]["sd"] == 0
    assert s["oeg"]["time_per_step"]["mean"] == 1.0, "each answer came one tick after its step was shown"


def test_welch_t_and_cohens_d_on_the_weighted_rating_and_an_item(db: Path) -> None:
    rows = [r for r in per_participant(load(db)) if r["kept"]]
    oeg = [r["weighted"] for r in rows if r["condition"] == "oeg"]
    mce = [r["weighted"] for r in rows if r["condition"] == "mce"]
    w = welch(oeg, mce)
    # t = (30.667 - 51.333) / sqrt(65.333/3 + 40.444/3) = -20.667 / 5.938
    assert w["t"] == pytest.approx(-3.4804, abs=1e-4)
    # df = 35.259² / ((21.778² + 13.481²) / 2)
    assert w["df"] == pytest.approx(3.790, abs=1e-3)
    # d = -20.667 / sqrt((65.333 + 40.444) / 2)
    assert w["d"] == pytest.approx(-2.8418, abs=1e-4)
    assert 0.02 < w["p"] < 0.05
    # Mental demand: oeg 10, 20, 30; mce 40, 60, 50; both variances 100: t = -30 / sqrt(200/3), df = 4, d = -3.
    mental = welch([10, 20, 30], [40, 60, 50])
    assert mental["t"] == pytest.approx(-3.674235, abs=1e-6) and mental["df"] == pytest.approx(4.0)
    assert mental["d"] == pytest.approx(-3.0)
    assert welch([1], [2, 3])["t"] is None and welch([5, 5], [5, 5])["t"] is None


def test_cronbach_alpha_of_the_items_per_condition(db: Path) -> None:
    # oeg item variances 100, 33.333, 100, 33.333, 100 (sum 366.667); totals 150, 180, 230: variance 1633.333.
    # alpha = 5/4 (1 - 366.667 / 1633.333) = 0.969388
    assert summarize(load(db))["oeg"]["alpha"] == pytest.approx(0.969388, abs=1e-6)
    assert cronbach_alpha([[1, 2, 3]]) is None and cronbach_alpha([[1, 1], [1, 1]]) is None


def test_the_exclusion_rule_is_an_option(db: Path) -> None:
    s = summarize(load(db), min_steps=1)
    assert s["oeg"]["kept"] == 4 and s["oeg"]["excluded"] == {}
    assert summarize(load(db), min_steps=5)["oeg"]["kept"] == 2  # P2 predicted 4 steps, P1 and P3 five


def test_report_csv_and_plots_hold_every_answer(db: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    path = report(load(db), out)
    text = path.read_text()
    assert "| oeg | 4 | 3 | plan shorter than 4 steps: 1 |" in text and "| mce | 4 | 3 | unfinished: 1 |" in text
    assert "t=-3.48, p=" in text and "d=-2.84" in text
    with (out / "answers.csv").open() as f:
        rows = list(csv.DictReader(f))
    # consent, intro, 5 shown, 5 predict, 5 tlx, comment = 18 each for 7 who answered all steps; the short plan
    # has the same; the one who left: consent, intro, 2 shown, 2 predict.
    assert len(rows) == 7 * 18 + 6
    assert {r["kind"] for r in rows} == {"consent", "intro", "shown", "predict", "tlx", "comment"}
    assert any(r["value"] == "a comment, with a comma" for r in rows)
    for png in ("tlx.png", "share.png"):
        assert (out / png).stat().st_size > 5000
