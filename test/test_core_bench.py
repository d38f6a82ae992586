"""``oeg bench`` runs from a fresh clone: the shipped rover pair by default, named exit codes, $OEG_ROVERS_DIR."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from oeg_ros.core.errors import Exit
from oeg_ros.resources import ROVERS_ENV
from oeg_ros.tools.cli import main


def test_bench_runs_the_shipped_rover_pair_by_default(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv(ROVERS_ENV, raising=False)
    rows = tmp_path / "rows.json"
    code = main(["bench", "--problems", "p01", "--strategies", "oeg", "--jobs", "1", "--timeout", "300",
                 "--json", str(rows)])
    assert code == Exit.OK, capsys.readouterr().err
    (row,) = json.loads(rows.read_text())
    # docs/semantics.md: on the authors' pair one change (take_image needs calibration) explains p01.
    assert (row["problem"], row["strategy"], row["status"], row["total"]) == ("p01", "oeg", "ok", 1)
    assert row["plan_length"] > 0 and row["planner_calls"] > 0
    assert "p01" in capsys.readouterr().out


def test_bench_without_its_data_is_bad_model_input_naming_the_folder(monkeypatch: pytest.MonkeyPatch,
                                                                     tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    gone = tmp_path / "no-such-folder"
    monkeypatch.setenv(ROVERS_ENV, str(gone))
    assert main(["bench", "--problems", "p01"]) == Exit.BAD_MODEL
    assert str(gone) in capsys.readouterr().err
    monkeypatch.delenv(ROVERS_ENV)
    assert main(["bench", "--data", str(gone), "--problems", "p01"]) == Exit.BAD_MODEL
    assert str(gone) in capsys.readouterr().err


def test_bench_trace_lists_every_planner_call_and_the_compound_query_explains_alike(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rows = tmp_path / "rows.json"
    for extra in ([], ["--compound"]):
        code = main(["bench", "--problems", "p01", "--strategies", "oeg", "--jobs", "1", "--timeout", "300",
                     "--trace", "--json", str(rows), *extra])
        out = capsys.readouterr().out
        assert code == Exit.OK
        (row,) = json.loads(rows.read_text())
        calls = [line for line in out.splitlines() if line.startswith("    ") and " s  " in line]
        assert len(calls) == row["planner_calls"] > 0, out
        assert all(line.split()[0] in ("M^R", "marked") or line.split()[0].startswith("M^H+") for line in calls)
        assert (row["status"], row["total"]) == ("ok", 1)
