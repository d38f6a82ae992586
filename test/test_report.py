"""``oeg report``: what it writes, and that its files agree with each other.

Planner calls cost 0.3-1.5 s each, so the report runs twice per session: on a
tiny hand-built tie pair (both modes) and on the shipped demo (tie-robust).
"""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from oeg_ros.api import load_pair, make_oracle
from oeg_ros.core.errors import Exit
from oeg_ros.resources import ROVERS_ENV
from oeg_ros.tools.cli import main
from oeg_ros.tools.report import HEIGHT, WIDTH, read_csv

PROBLEM = """(define (problem tie) (:domain tie)
  (:init (ready))
  (:goal (and (done_a) (done_b))))
"""


def tie_domain(needs_other: str | None) -> str:
    """Two independent jobs; in the robot's model ``needs_other`` can only run after the other job."""
    acts = []
    for me, other in (("a", "b"), ("b", "a")):
        pre = f" (done_{other})" if f"job_{me}" == needs_other else ""
        acts.append(f"  (:action job_{me} :parameters () :precondition (and (ready){pre}) :effect (done_{me}))")
    return "(define (domain tie) (:requirements :strips)\n  (:predicates (ready) (done_a) (done_b))\n" + (
        "\n".join(acts) + ")\n")


@pytest.fixture(scope="module")
def tie_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Report on a pair where both orders are optimal for the human and the robot runs the one not returned."""
    d = tmp_path_factory.mktemp("tie")
    (d / "human.pddl").write_text(tie_domain(None))
    (d / "tie.pddl").write_text(PROBLEM)
    human, _ = load_pair(d / "human.pddl", d / "tie.pddl")
    first = make_oracle("symk", 60).returned_plan(human, human.init).plan[0].action  # type: ignore[index]
    (d / "robot.pddl").write_text(tie_domain(first))  # the robot must run the other job first
    out = d / "out"
    code = main(["report", "--data", str(d), "--robot-domain", "robot.pddl", "--human-domain", "human.pddl",
                 "--problems", "tie", "--strategies", "mce,oeg", "--no-demo", "--jobs", "1", "--timeout", "120",
                 "--transcript", "tie:oeg", "--out", str(out), "--quiet"])
    assert code == Exit.OK
    return out


@pytest.fixture(scope="module")
def demo_report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo") / "out"
    code = main(["report", "--problems", "", "--demo", "--strategies", "mce,oeg", "--modes", "tie-robust",
                 "--jobs", "1", "--timeout", "300", "--out", str(out), "--quiet"])
    assert code == Exit.OK
    return out


def md_rows(md: str) -> list[dict[str, str]]:
    """Parse the markdown tables with ``strategy`` and ``mode`` columns (one problem) into dicts."""
    rows, header = [], None
    for line in md.splitlines():
        if not line.startswith("|"):
            header = None
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        if header is None:
            header = cells if {"strategy", "mode"} <= set(cells) else []
        elif header and not set(line) <= set("|-"):
            rows.append(dict(zip(header, cells, strict=True)))
    return rows


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def assert_files_agree(out: Path) -> list[dict[str, str]]:
    for name in ("results.md", "results.csv", "results.png", "transcripts.md"):
        assert (out / name).is_file(), name
    assert png_size(out / "results.png") == (int(WIDTH * 100), int(HEIGHT * 100))
    csv_rows = read_csv(out / "results.csv")
    table = md_rows((out / "results.md").read_text())
    assert len(table) == len(csv_rows) > 0
    for r in csv_rows:
        mine = [t for t in table if (t["strategy"], t["mode"]) == (r["strategy"], r["mode"])]
        assert len(mine) == 1, r
        t = mine[0]
        assert (t["parts"], t["total"], t["largest"], t["mean"]) == (r["parts"], r["total"], r["largest"], r["mean"])
        assert (int(t["calls"]), float(t["wall s"])) == (int(r["planner_calls"]), round(float(r["wall_s"]), 1))
        assert int(t["length"]) == int(r["plan_length"])
        assert t["predicted"] == (f"{float(r['predicted_share']):.3f}" if r["predicted_share"] else "–")
    return csv_rows


def test_plan_mode_explains_a_tie_that_tie_robust_does_not(tie_report: Path) -> None:
    totals = {(r["strategy"], r["mode"]): r["total"] for r in read_csv(tie_report / "results.csv")}
    assert totals == {("mce", "tie-robust"): "0", ("oeg", "tie-robust"): "0", ("mce", "plan"): "1",
                      ("oeg", "plan"): "1"}


def test_report_files_agree_and_figure_has_its_size(tie_report: Path) -> None:
    rows = assert_files_agree(tie_report)
    assert {r["status"] for r in rows} == {"ok"}
    md = (tie_report / "results.md").read_text()
    assert "symk-opt (up-symk" in md  # plan-mode figures name the planner and its version
    assert "-core" in md  # and the machine it ran on
    assert "(job_" in (tie_report / "transcripts.md").read_text()


def test_demo_scenario_is_its_own_table_with_several_sub_explanations(demo_report: Path) -> None:
    rows = assert_files_agree(demo_report)
    md = (demo_report / "results.md").read_text()
    assert "## Shipped demo scenario" in md
    oeg = next(r for r in rows if r["strategy"] == "oeg")
    assert oeg["section"] == "demo" and int(oeg["parts"]) > 1
    mce = next(r for r in rows if r["strategy"] == "mce")
    assert int(mce["parts"]) == 1
    # The human-study measure, per strategy, beside the paper's figures.
    assert 0 < float(oeg["predicted_share"]) <= 1 and 0 < float(mce["predicted_share"]) <= 1
    assert "| oeg, tie-robust | " in md and "| 0.783 |" in md and "| 0.753 |" in md


def test_report_runs_the_shipped_rover_pair_by_default(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv(ROVERS_ENV, raising=False)
    out = tmp_path / "out"
    code = main(["report", "--problems", "p01", "--strategies", "oeg", "--modes", "tie-robust", "--no-demo",
                 "--jobs", "1", "--timeout", "300", "--out", str(out), "--quiet"])
    assert code == Exit.OK
    (row,) = assert_files_agree(out)
    assert (row["problem"], row["strategy"], row["status"], row["total"]) == ("p01", "oeg", "ok", "1")
    assert "oeg-robot-domain.pddl vs human-domain-H.pddl" in (out / "results.md").read_text()
    assert "(take_image" in (out / "transcripts.md").read_text()
