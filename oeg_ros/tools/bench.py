"""``oeg bench``: planner calls, cache hits and wall time per problem and strategy.

Figures, not a timed test: each strategy gets a fresh oracle, so its planner
calls are its own; the robot's single optimal planning call is timed apart,
as the yardstick the stretch target compares against.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from oeg_ros.core.errors import Exit, OegError, PlannerError
from oeg_ros.core.explicability import MODES, Mode
from oeg_ros.core.model import Model, Step
from oeg_ros.core.pool import Pending, Pool
from oeg_ros.core.proofs import PlanResult, Status
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.planners.pools import CLUSTER_HELP
from oeg_ros.resources import ROVERS_ENV, rovers_dir
from oeg_ros.tools.args import positive_float, positive_int

# The authors' Java implementation (satisficing planner), best OEG variant,
# seconds per problem on a 2-core machine like ours (issue 8): the yardstick
# `oeg bench` prints beside every row.
PEER_S = {"p01": 10.0, "p02": 6.0, "p03": 4.0, "p04": 4.0, "p05": 51.0, "p06": 26.0, "p07": 40.0, "p08": 20.0,
          "p09": 117.0, "p10": 132.0}


def problem_file(data: Path, name: str) -> Path:
    """Map p01 to the authors' oeg-p01.pddl where present, else pNN.pddl."""
    for cand in (data / f"oeg-{name}.pddl", data / f"{name}.pddl", data / name):
        if cand.is_file():
            return cand
    return data / f"{name}.pddl"


def expand_problems(spec: str) -> list[str]:
    """Expand ``p01..p10`` or ``p01,p03`` into problem names."""
    out: list[str] = []
    for part in spec.split(","):
        part = part.strip()
        if ".." in part:
            a, b = part.split("..")
            lo, hi = int(a.lstrip("p")), int(b.lstrip("p"))
            out.extend(f"p{i:02d}" for i in range(lo, hi + 1))
        elif part:
            out.append(part)
    return out


@dataclass
class Row:
    problem: str
    strategy: str
    mode: str
    status: str  # "ok", "timeout" or "error: ..."
    plan_length: int = 0
    parts: int = 0
    total: int = 0
    largest: int = 0
    mean: float = 0.0
    planner_calls: int = 0
    cache_hits: int = 0
    wall_s: float = 0.0
    steps: tuple[int, ...] = ()
    minimal: bool = True  # False: some part is the complete fallback (mode plan only)
    predicted_share: float | None = None  # the human-study measure (docs/benchmarks.md), when asked for and in time
    cpu_s: float = 0.0  # CPU of this process and its reaped planner processes: the load-independent figure


def cpu_seconds() -> float:
    """CPU time of this process plus every child it has waited for (planner searches, killed ones too)."""
    import resource

    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_strategy(
    problem: str,
    robot: Model,
    human: Model,
    plan: tuple[Step, ...],
    cost: int,
    strategy: str,
    *,
    planner: str = "symk",
    timeout: float = 600.0,
    mode: Mode = Mode.TIE_ROBUST,
    jobs: int = 1,
    naive: bool = False,
    progress: Any = None,
    predict: bool = False,
    compound: bool = False,
    trace: bool = False,
    greedy_refute: bool = True,
) -> Row:
    """Run one strategy with a fresh oracle under a per-run time budget."""
    from oeg_ros.api import make_oracle
    from oeg_ros.core.strategies import Reconciler

    oracle = make_oracle(planner, timeout, jobs, naive=naive)
    oracle.compound = compound  # a step's two questions as one search (oeg_ros.core.compound)
    oracle.greedy_refute = greedy_refute
    if trace:
        from oeg_ros.tools.bench_calls import Trace

        oracle.backend = tracer = Trace(oracle.backend, robot, human)
    # The robot's planner proved this plan optimal (robot_call, timed apart
    # as robot_s): a strategy starts from that, as the explainer node starts
    # from the plan its executor sends, and does not prove it again.
    oracle.record_optimal(robot, robot.init, PlanResult(Status.SOLVED, cost, plan))
    start = time.monotonic()
    oracle.deadline = start + timeout
    cpu0 = cpu_seconds()
    rec = Reconciler(robot, human, plan, oracle, mode, progress=progress, naive=naive)
    try:
        res = rec.run(strategy, cost)
    except PlannerError as err:
        if trace:
            print("\n".join([f"  {problem} {strategy} planner calls:", *tracer.lines]), flush=True)
        status = "timeout" if err.timeout else f"error: {err}"
        return Row(problem, strategy, mode.value, status, len(plan), planner_calls=oracle.stats.planner_calls,
                   cache_hits=oracle.stats.cache_hits + oracle.stats.bound_hits, wall_s=time.monotonic() - start,
                   cpu_s=round(cpu_seconds() - cpu0, 1))
    sizes = [len(p.changes) for p in res.parts]
    row = Row(
        problem, strategy, mode.value, "ok", len(plan), len(sizes), sum(sizes), max(sizes, default=0),
        round(sum(sizes) / len(sizes), 2) if sizes else 0.0, oracle.stats.planner_calls,
        oracle.stats.cache_hits + oracle.stats.bound_hits, round(time.monotonic() - start, 2),
        tuple(p.step for p in res.parts),
        all(p.minimal for p in res.parts),
        cpu_s=round(cpu_seconds() - cpu0, 1),
    )
    if trace:
        print("\n".join([f"  {problem} {strategy} planner calls:", *tracer.lines]), flush=True)
    if predict:
        # After the strategy's own figures are taken, within the same budget and oracle
        # (most of its h* queries are cache hits by now).
        from oeg_ros.core.prediction import overall, shares_for

        try:
            row.predicted_share = overall(shares_for(oracle, human, plan, [(p.step, p.changes) for p in res.parts],
                                                     mode is Mode.PLAN))
        except PlannerError:
            row.predicted_share = None
    return row


def robot_call(robot: Model, planner: str, timeout: float) -> tuple[tuple[Step, ...], int, float]:
    """Return the robot's plan (as the product computes it), its cost, and the yardstick time.

    The yardstick is one plain optimal planning call for M^R with the
    planner's default (fastest) configuration, timed on its own: the plan
    itself comes from the deterministic configuration so that every
    strategy and mode explains the same, reproducible plan.
    """
    from oeg_ros.api import make_oracle, robot_plan

    start = time.monotonic()
    make_oracle(planner, timeout).h(robot, robot.init)
    yardstick = time.monotonic() - start
    plan, cost = robot_plan(make_oracle(planner, timeout), robot, None)
    return plan, cost, yardstick


def add_parser(sub: Any) -> None:
    p = sub.add_parser("bench", help="benchmark the strategies on the authors' rover pair")
    p.add_argument("--data", default=None, help=f"rover data folder (default: shipped data/rovers, or ${ROVERS_ENV})")
    p.add_argument("--robot-domain", default="oeg-robot-domain.pddl")
    p.add_argument("--human-domain", default="human-domain-H.pddl")
    p.add_argument("--problems", default="p01..p10")
    p.add_argument("--strategies", default="oeg,oeg-minimal,mce")
    p.add_argument("--explicability", choices=MODES, default=MODES[0])
    p.add_argument("--planner", choices=PLANNERS, default=PLANNERS[0])
    p.add_argument("--timeout", type=positive_float, default=600.0, help="seconds per problem and strategy")
    p.add_argument("--jobs", type=positive_int, default=os.cpu_count() or 1)
    p.add_argument("--cluster", metavar="ADDRESS", default=None, help=CLUSTER_HELP)
    p.add_argument("--naive", action="store_true", help="also run the naive Algorithm 1 and print ratios")
    p.add_argument("--naive-problems", default=None, help="problems for the naive run (default: --problems)")
    p.add_argument("--naive-timeout", type=float, default=None,
                   help="seconds per problem for the naive run (default: --timeout)")
    p.add_argument("--json", help="also write the rows to this JSON file")
    p.add_argument("--compound", action="store_true",
                   help="ask each step's two questions (h* here, does a_k start an optimal plan) as one search")
    p.add_argument("--no-greedy-refute", action="store_true",
                   help="refute steps the usual way (h* here exactly, then the next state), to compare")
    p.add_argument("--trace", action="store_true",
                   help="print every planner call of each run: the model, the question, seconds and answer")
    p.add_argument("--per-call", action="store_true",
                   help="time h* from every state of the robot's plan, via unified-planning and direct (no strategies)")
    from oeg_ros.tools.bench_online import add_arguments

    add_arguments(p)
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from oeg_ros.api import load_pair

    data = Path(args.data) if args.data else rovers_dir()
    if not data.is_dir():
        print(f"oeg bench: rover data not found at {data} (set --data or {ROVERS_ENV})", file=sys.stderr)
        return Exit.BAD_MODEL
    mode = Mode(args.explicability)
    strategies = [s.strip() for s in args.strategies.split(",") if s.strip()]
    rows: list[Row] = []
    failed: list[str] = []  # problems where no strategy could run
    header = (f"{'problem':<8}{'strategy':<14}{'status':<9}{'len':>4}{'parts':>6}{'total':>6}{'max':>5}"
              f"{'calls':>7}{'hits':>7}{'wall_s':>9}{'cpu_s':>8}{'robot_s':>9}{'x_robot':>8}{'peer_s':>8}{'x_peer':>8}")
    if args.per_call:
        return _per_call(data, args)
    if args.online:
        from oeg_ros.tools import bench_online

        return bench_online.main(args, data, [(n, problem_file(data, n)) for n in expand_problems(args.problems)])
    print(header, flush=True)
    t0 = time.monotonic()
    pool = None
    if args.cluster:
        from oeg_ros.planners.pools import DaskPool

        pool = DaskPool(args.cluster)
        print(f"[bench] cluster {args.cluster}: {pool.workers} worker(s)", file=sys.stderr, flush=True)
    try:
        loaded = []
        for name in expand_problems(args.problems):
            pfile = problem_file(data, name)
            try:
                robot, human = load_pair(data / args.robot_domain, pfile, data / args.human_domain, pfile)
            except OegError as err:
                print(f"{name:<8}error: {err}", flush=True)
                continue
            planned = pool.submit(robot_call, robot, args.planner, args.timeout) if pool is not None else None
            loaded.append((name, robot, human, planned))
        todo = [(s, False) for s in strategies] + ([("oeg-minimal", True)] if args.naive else [])
        for name, label, robot_s, row in _runs(loaded, todo, args, mode, pool, t0, failed):
            if label.endswith(" naive"):
                row.strategy = "naive-min"
            rows.append(row)
            ratio = row.wall_s / robot_s if robot_s else 0.0
            peer = PEER_S.get(name)
            vs_peer = f"{peer:>8.0f}{row.wall_s / peer:>8.2f}" if peer else f"{'-':>8}{'-':>8}"
            print(f"{name:<8}{row.strategy:<14}{row.status[:8]:<9}{row.plan_length:>4}{row.parts:>6}{row.total:>6}"
                  f"{row.largest:>5}{row.planner_calls:>7}{row.cache_hits:>7}{row.wall_s:>9.1f}{row.cpu_s:>8.1f}"
                  f"{robot_s:>9.2f}{ratio:>8.1f}{vs_peer}", flush=True)
    finally:
        if pool is not None:
            pool.close()
    if args.naive:
        _print_ratios(rows)
    _print_targets(rows, failed)
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in rows], indent=1))
    return Exit.OK


def _per_call(data: Path, args: argparse.Namespace) -> int:
    """``--per-call``: the same h* calls through unified-planning and direct, per problem (no strategies)."""
    from oeg_ros.api import load_pair
    from oeg_ros.tools.bench_calls import per_call

    print(f"{'problem':<8}{'path':<8}{'calls':>6}{'median_s':>10}{'total_s':>10}", flush=True)
    for name in expand_problems(args.problems):
        pfile = problem_file(data, name)
        try:
            robot, human = load_pair(data / args.robot_domain, pfile, data / args.human_domain, pfile)
            plan, _, _ = robot_call(robot, args.planner, args.timeout)
        except OegError as err:
            print(f"{name:<8}error: {err}", flush=True)
            continue
        print("\n".join(per_call(name, robot, human, plan, args.timeout)), flush=True)
    return Exit.OK


def _runs(loaded: list[Any], todo: list[tuple[str, bool]], args: argparse.Namespace, mode: Mode,
          pool: Pool | None, t0: float, failed: list[str]) -> Iterator[tuple[str, str, float, Row]]:
    """Yield (problem, label, robot seconds, row) in problem and strategy order.

    Locally each run goes in turn, its planner calls ``--jobs`` at a time; on
    a cluster every run is sent at once (one problem's after its robot plan)
    and read back in the same order.
    """
    sent: list[tuple[str, str, float, Pending[Row]]] = []
    for name, robot, human, planned in loaded:
        try:
            plan, cost, robot_s = planned.result() if planned is not None else robot_call(
                robot, args.planner, args.timeout)
        except OegError as err:
            print(f"{name:<8}error: {err}", flush=True)
            failed.append(f"{name} (no robot plan: {err})")
            continue
        for strategy, naive in todo:
            if naive and args.naive_problems is not None and name not in expand_problems(args.naive_problems):
                continue
            label = strategy + (" naive" if naive else "")
            job = (name, robot, human, plan, cost, strategy)
            budget = args.naive_timeout if naive and args.naive_timeout is not None else args.timeout
            opts = {"planner": args.planner, "timeout": budget, "mode": mode, "naive": naive,
                    "compound": bool(getattr(args, "compound", False)) and not naive,
                    "trace": bool(getattr(args, "trace", False)),
                    "greedy_refute": not getattr(args, "no_greedy_refute", False)}
            if pool is None:
                print(f"[bench {time.monotonic() - t0:7.1f}s] {name} {label} ...", file=sys.stderr, flush=True)
                yield name, label, robot_s, run_strategy(*job, jobs=args.jobs, **opts)  # type: ignore[arg-type]
            else:
                sent.append((name, label, robot_s, pool.submit(run_strategy, *job, jobs=1, **opts)))
    for name, label, robot_s, future in sent:
        yield name, label, robot_s, future.result()


def _print_ratios(rows: list[Row]) -> None:
    print("\nnaive / ours (planner calls, wall time):")
    by = {(r.problem, r.strategy): r for r in rows}
    for (prob, strat), naive in sorted(by.items()):
        if strat != "naive-min":
            continue
        for ours in ("oeg-minimal", "oeg"):
            r = by.get((prob, ours))
            if r and r.planner_calls and r.wall_s:
                print(f"  {prob} vs {ours:<12} calls {naive.planner_calls}/{r.planner_calls} = "
                      f"{naive.planner_calls / r.planner_calls:5.1f}x   wall {naive.wall_s:.1f}/{r.wall_s:.1f} = "
                      f"{naive.wall_s / r.wall_s:5.1f}x")


def _print_targets(rows: list[Row], failed: Sequence[str] = ()) -> None:
    """Say, per target of issue 8, whether this run meets it (x_peer is our wall time over the peer's)."""
    unfinished = [f"{r.problem} {r.strategy} ({r.status})" for r in rows
                  if r.status != "ok" and r.strategy != "naive-min"] + list(failed)
    slower = [f"{r.problem} {r.wall_s:.1f}/{PEER_S[r.problem]:g} s" for r in rows
              if r.strategy == "oeg" and r.problem in PEER_S and (r.status != "ok" or r.wall_s >= PEER_S[r.problem])]
    oeg = [r for r in rows if r.strategy == "oeg" and r.status == "ok"]
    print("\ntargets:")
    print(f"  every run finished: {'yes' if not unfinished else 'no: ' + ', '.join(unfinished)}")
    if oeg:
        print(f"  oeg faster than the peer on every problem: {'yes' if not slower else 'no: ' + ', '.join(slower)}")
