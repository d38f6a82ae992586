"""`oeg bench` sets our wall time beside the authors' figure and says which of issue 8's targets a run meets."""

from __future__ import annotations

import pytest

from oeg_ros.tools.bench import PEER_S, Row, _print_targets


def test_targets_name_every_unfinished_run_and_every_problem_where_oeg_is_not_faster_than_the_peer(
    capsys: pytest.CaptureFixture[str],
) -> None:
    rows = [
        Row("p01", "oeg", "tie-robust", "ok", wall_s=PEER_S["p01"] / 2),
        Row("p09", "oeg", "tie-robust", "ok", wall_s=PEER_S["p09"] + 1),
        Row("p10", "mce", "tie-robust", "timeout", wall_s=600.0),
        Row("p08", "naive-min", "tie-robust", "timeout"),  # the naive run may time out: not a target
    ]
    _print_targets(rows, ["p11 (no robot plan: timed out)"])
    out = capsys.readouterr().out
    assert "every run finished: no: p10 mce (timeout), p11 (no robot plan: timed out)" in out
    assert "p08" not in out.split("every run finished")[1].splitlines()[0]
    assert "faster than the peer on every problem: no: p09 118.0/117 s" in out
    assert "p01" not in out


def test_targets_say_yes_when_every_run_finished_faster_than_the_peer(capsys: pytest.CaptureFixture[str]) -> None:
    _print_targets([Row(p, "oeg", "tie-robust", "ok", wall_s=PEER_S[p] * 0.9) for p in PEER_S])
    out = capsys.readouterr().out
    assert "every run finished: yes" in out and "faster than the peer on every problem: yes" in out
