"""``oeg report --cluster``: send every run to the Dask cluster as soon as it can start.

Pairs are read here, where the files are (the models travel with the work);
every problem's robot plan is sent first, and each problem's strategy runs
(and its transcript run) follow the moment its plan is back, so workers
never wait for the slowest robot plan. :func:`oeg_ros.tools.report.run`
reads the results back in its own order.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from typing import Any

from oeg_ros.core.errors import OegError
from oeg_ros.core.explicability import Mode
from oeg_ros.core.model import Model
from oeg_ros.core.pool import Pending, Pool
from oeg_ros.tools.bench import robot_call, run_strategy
from oeg_ros.tools.report_tables import Section

Sent = dict[tuple[str, str, str], Pending[Any]]


def send_all(pool: Pool, sections: Sequence[Section], strategies: Sequence[str], modes: Sequence[Mode],
             args: argparse.Namespace, say: Callable[[str], None], wanted: Callable[[Section, str], str],
             prepare: Callable[..., Any], transcript: Callable[..., str]) -> tuple[list[Any], Sent]:
    """Return (the prepared problems, the runs sent), keyed (problem, strategy, mode) as the report reads them."""
    from oeg_ros.api import load_pair

    loaded: dict[tuple[str, str], tuple[Model, Model] | OegError] = {}
    planned: dict[tuple[str, str], Pending[Any]] = {}
    for sec in sections:
        for name, pfile in sec.problems:
            try:
                pair = loaded[(sec.name, name)] = load_pair(sec.robot_domain, pfile, sec.human_domain, pfile)
            except OegError as err:
                loaded[(sec.name, name)] = err  # prepare() reports it
                continue
            planned[(sec.name, name)] = pool.submit(robot_call, pair[0], args.planner, args.robot_timeout)
    ready: list[Any] = []
    sent: Sent = {}
    for sec in sections:
        for name, pfile in sec.problems:
            key = (sec.name, name)
            prepared = prepare(sec, name, pfile, strategies, modes, args, say, planned.get(key), loaded.get(key))
            ready.append((sec, name, prepared))
            if prepared is not None:
                sent.update(_send_runs(pool, sec, name, prepared, strategies, modes, args, wanted(sec, name),
                                       transcript))
    return ready, sent


def _send_runs(pool: Pool, sec: Section, name: str, prepared: tuple[Any, ...], strategies: Sequence[str],
               modes: Sequence[Mode], args: argparse.Namespace, told: str, transcript: Callable[..., str]) -> Sent:
    from oeg_ros.api import load_phrases

    robot, human, plan, cost = prepared
    sent: Sent = {}
    for mode in modes:
        for strategy in strategies:
            sent[(name, strategy, mode.value)] = pool.submit(
                run_strategy, name, robot, human, plan, cost, strategy, planner=args.planner,
                timeout=args.timeout, mode=mode, jobs=1, predict=True)
        if told:
            sent[(name, "transcript:" + told, mode.value)] = pool.submit(
                transcript, name, robot, human, plan, told, mode, args.planner, args.timeout, 1,
                load_phrases(sec.phrases))
    return sent
