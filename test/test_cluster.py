"""--cluster: the same answers from a Dask cluster of worker processes as from a local run.

One LocalCluster of two single-threaded worker processes serves the module.
The task stream proves the work went there: planner calls (``solve``) for
``oeg explain``, whole runs (``run_strategy``) for ``oeg bench`` and
``oeg report``, spread over both workers.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_ros_support import write_tiny

from oeg_ros.core.errors import Exit
from oeg_ros.planners.pools import DaskPool, ProcessPool
from oeg_ros.tools import cli

# Everything a run decides (not what it cost: calls, hits and seconds vary with the machine's load).
DECIDED = ("problem", "strategy", "mode", "status", "plan_length", "parts", "total", "largest", "steps")


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


@pytest.fixture(scope="module")
def data(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder laid out like the rover data: two domains and problems p01, p02."""
    d = tmp_path_factory.mktemp("pairs")
    files = write_tiny(d)
    Path(files["robot_domain"]).rename(d / "robot.pddl")
    Path(files["human_domain"]).rename(d / "human.pddl")
    problem = Path(files["robot_problem"]).read_text()
    (d / "p01.pddl").write_text(problem)
    (d / "p02.pddl").write_text(problem.replace("(at rover0 w0)", "(at rover0 w1)"))  # starts at the target
    return d


def run_oeg(argv: list[str], cluster: Any | None = None) -> tuple[int, str, list[dict[str, Any]]]:
    """Run the oeg command in this process; return (exit code, stdout, the tasks the cluster ran meanwhile)."""
    from distributed import Client, get_task_stream

    out = io.StringIO()
    if cluster is None:
        with contextlib.redirect_stdout(out):
            return cli.main(argv), out.getvalue(), []
    with Client(cluster.scheduler_address, set_as_default=False) as client, get_task_stream(client) as ts, \
            contextlib.redirect_stdout(out):
        code = cli.main([*argv, "--cluster", cluster.scheduler_address])
    return code, out.getvalue(), ts.data


def task_names(tasks: list[dict[str, Any]]) -> set[str]:
    return {t["key"].split("-", 1)[0] for t in tasks}  # keys are name-uuid


def test_explain_on_a_cluster_sends_planner_calls_there_and_gives_the_local_answer(cluster: Any, data: Path) -> None:
    argv = ["explain", "--robot-domain", str(data / "robot.pddl"), "--robot-problem", str(data / "p01.pddl"),
            "--human-domain", str(data / "human.pddl"), "--json", "--quiet"]
    code, local, _ = run_oeg([*argv, "--jobs", "1"])
    assert code == Exit.OK
    code, remote, tasks = run_oeg(argv, cluster)
    assert code == Exit.OK
    here, there = json.loads(local), json.loads(remote)
    for key in ("plan", "plan_cost", "explanations", "total_features"):
        assert there[key] == here[key], key
    assert len(here["explanations"]) == 2  # calibrating and driving back: a run worth comparing
    assert task_names(tasks) == {"solve"} and len(tasks) >= 2
    assert len({t["worker"] for t in tasks}) == 2


def test_bench_on_a_cluster_runs_each_problem_and_strategy_there_with_the_local_rows(
    cluster: Any, data: Path, tmp_path: Path
) -> None:
    argv = ["bench", "--data", str(data), "--robot-domain", "robot.pddl", "--human-domain", "human.pddl",
            "--problems", "p01,p02", "--strategies", "oeg", "--timeout", "120"]
    rows = {}
    for where in ("local", "cluster"):
        out = tmp_path / f"{where}.json"
        code, _, tasks = run_oeg([*argv, "--jobs", "1", "--json", str(out)], cluster if where == "cluster" else None)
        assert code == Exit.OK
        rows[where] = [{k: r[k] for k in DECIDED} for r in json.loads(out.read_text())]
    assert rows["cluster"] == rows["local"] and len(rows["local"]) == 2
    assert all(r["status"] == "ok" for r in rows["local"])
    # Two robot plans and two whole runs, on both workers.
    assert task_names(tasks) == {"robot_call", "run_strategy"} and len(tasks) == 4
    assert len({t["worker"] for t in tasks}) == 2


def read_rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open() as fh:
        return [{k: r[k] for k in DECIDED} for r in csv.DictReader(fh)]


def explanation_lines(out: Path) -> list[str]:
    return [line for line in (out / "transcripts.md").read_text().splitlines() if line.lstrip().startswith(">>")]


def test_report_on_a_cluster_writes_the_tables_a_local_run_writes(cluster: Any, data: Path, tmp_path: Path) -> None:
    argv = ["report", "--data", str(data), "--robot-domain", "robot.pddl", "--human-domain", "human.pddl",
            "--problems", "p01", "--strategies", "oeg,mce", "--modes", "tie-robust", "--no-demo",
            "--timeout", "120", "--transcript", "p01:oeg", "--quiet"]
    code, _, _ = run_oeg([*argv, "--jobs", "1", "--out", str(tmp_path / "local")])
    assert code == Exit.OK
    code, _, tasks = run_oeg([*argv, "--out", str(tmp_path / "cluster")], cluster)
    assert code == Exit.OK
    assert read_rows(tmp_path / "cluster") == read_rows(tmp_path / "local")
    assert explanation_lines(tmp_path / "cluster") == explanation_lines(tmp_path / "local") != []
    assert task_names(tasks) == {"robot_call", "run_strategy", "transcript_text"}
    assert "--cluster" in (tmp_path / "cluster" / "results.md").read_text()


def test_pools_keep_order_and_report_the_workers_they_have(cluster: Any) -> None:
    for pool in (ProcessPool(2), DaskPool(cluster.scheduler_address)):
        try:
            assert pool.workers == 2
            assert pool.map(abs, [-3, 2, -1]) == [3, 2, 1]
            assert pool.submit(divmod, 7, 2).result() == (3, 1)
            with pytest.raises(ZeroDivisionError):
                pool.submit(divmod, 1, 0).result()
        finally:
            pool.close()


def test_an_unreachable_scheduler_is_a_usage_error_naming_the_address(data: Path, capsys: Any) -> None:
    code = cli.main(["explain", "--robot-domain", str(data / "robot.pddl"), "--robot-problem",
                     str(data / "p01.pddl"), "--quiet", "--cluster", "tcp://127.0.0.1:9"])
    assert code == Exit.USAGE
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in capsys.readouterr().err
