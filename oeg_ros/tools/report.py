"""``oeg report``: reproduce the seed paper's rover table and show what it costs.

Runs mce, mme, oeg and oeg-minimal in both explicability modes on the
authors' rover pair (and, as its own table, on the shipped demo scenario),
with one robot plan per problem shared by every run, and writes
``results.md``, ``results.csv``, ``results.png`` and a transcript.
"""

from __future__ import annotations

import argparse
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from oeg_ros.core.errors import OegError
from oeg_ros.core.explicability import Mode
from oeg_ros.core.model import Model, Step
from oeg_ros.core.pool import Pending
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.planners.pools import CLUSTER_HELP
from oeg_ros.resources import ROVERS_ENV, rovers_dir
from oeg_ros.tools.bench import Row, expand_problems, problem_file, robot_call, run_strategy
from oeg_ros.tools.report_tables import (  # noqa: F401 - re-exported for callers of oeg_ros.tools.report
    AUTHORS_PAIR,
    CSV_FIELDS,
    DPI,
    HEIGHT,
    MODES,
    PAPER,
    PAPER_PROBLEMS,
    STRATEGIES,
    WIDTH,
    Section,
    paper_total,
    read_csv,
    write_tables,
)


def write_outputs(out: Path, sections: Sequence[Section], meta: dict[str, object], transcripts: Sequence[str]) -> None:
    """Write every output of a report: the tables, then the figure."""
    from oeg_ros.tools.report_plot import plot

    write_tables(out, sections, meta, transcripts)
    plot(out / "results.png", sections, meta, size=(WIDTH, HEIGHT), dpi=DPI)


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("report", help="reproduce the paper's rover table: results.md, .csv, .png")
    p.add_argument("--data", default=None, help=f"pair folder (default: the shipped data/rovers, or ${ROVERS_ENV})")
    p.add_argument("--robot-domain", default=AUTHORS_PAIR[0])
    p.add_argument("--human-domain", default=AUTHORS_PAIR[1])
    p.add_argument("--problems", default="p01..p10", help="p01..p10, p01,p03 or '' for none")
    p.add_argument("--strategies", default=",".join(STRATEGIES))
    p.add_argument("--modes", default=",".join(MODES), help="explicability modes: tie-robust,plan")
    p.add_argument("--planner", choices=PLANNERS, default=PLANNERS[0])
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per problem and strategy (and mode)")
    p.add_argument("--robot-timeout", type=float, default=1800.0,
                   help="seconds for the robot's own planning call (kept apart: without a robot plan nothing runs)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="planner calls in parallel")
    p.add_argument("--cluster", metavar="ADDRESS", default=None, help=CLUSTER_HELP)
    p.add_argument("--out", default="docs/results", help="output folder")
    p.add_argument("--demo", action=argparse.BooleanOptionalAction, default=None,
                   help="add the shipped demo scenario as its own table (default: when its files exist)")
    p.add_argument("--transcript", default="p01:oeg",
                   help="PROBLEM:STRATEGY whose readable transcript is written ('' for none)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--replot", action="store_true", help="only redraw results.png from the results.csv in --out")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from oeg_ros.core.errors import Exit

    say = _progress(not args.quiet)
    if args.replot:
        return replot(args)
    strategies = _names(args.strategies, STRATEGIES, "strategy")
    modes = [Mode(m) for m in _names(args.modes, MODES, "mode")]
    sections: list[Section] = []
    names = expand_problems(args.problems)
    if names:
        data = Path(args.data) if args.data else rovers_dir()
        if not data.is_dir():
            print(f"oeg report: pair folder not found at {data} (set --data or {ROVERS_ENV})", file=sys.stderr)
            return Exit.BAD_MODEL
        title = "Authors' rover pair" if (args.robot_domain, args.human_domain) == AUTHORS_PAIR else "Pair"
        sections.append(Section("rovers", f"{title}: {args.robot_domain} vs {args.human_domain}",
                                data / args.robot_domain, data / args.human_domain,
                                [(n, problem_file(data, n)) for n in names]))
    demo = _demo_section()
    if args.demo or (args.demo is None and demo is not None):
        if demo is None:
            print("oeg report: the shipped demo scenario was not found", file=sys.stderr)
            return Exit.BAD_MODEL
        sections.append(demo)
    if not sections:
        print("oeg report: nothing to run (no problems and no demo)", file=sys.stderr)
        return Exit.USAGE
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tr_problem, _, tr_strategy = args.transcript.partition(":")
    meta = _machine(args, _command(args))
    t0 = time.monotonic()
    transcripts: list[str] = []
    pool = None
    if args.cluster:  # see oeg_ros/tools/report_cluster.py
        from oeg_ros.planners.pools import DaskPool

        pool = DaskPool(args.cluster)
        meta["jobs"] = pool.workers  # one run per worker, one planner call each at a time
        say(f"cluster {args.cluster}: {pool.workers} worker(s); every problem x strategy x mode run is sent there")
    def wanted(sec: Section, name: str) -> str:
        want = (name == tr_problem or (sec.name == "demo" and bool(tr_problem))) and tr_strategy in strategies
        return tr_strategy if want else ""

    try:
        sent: dict[tuple[str, str, str], Pending[Any]] = {}
        if pool is None:
            ready = [(sec, name, _prepare(sec, name, pfile, strategies, modes, args, say))
                     for sec in sections for name, pfile in sec.problems]
        else:
            from oeg_ros.tools.report_cluster import send_all

            ready, sent = send_all(pool, sections, strategies, modes, args, say, wanted, _prepare, transcript_text)
        for mode in modes:  # every problem in one mode first: a cut-short run still has whole tables
            for sec, name, pair in ready:
                if pair is None:
                    continue
                transcripts += _run_mode(sec, name, pair, strategies, mode, args, say, wanted(sec, name), sent)
                sec.rows.sort(key=lambda r: (sec.index(r.problem), _order(modes, r.mode),
                                             _order(strategies, r.strategy)))
                meta["elapsed_s"] = time.monotonic() - t0
                write_outputs(out, sections, meta, transcripts)
    finally:
        if pool is not None:
            pool.close()
    say(f"done in {time.monotonic() - t0:.0f} s; wrote {out}/results.md, results.csv, results.png")
    return Exit.OK


def replot(args: argparse.Namespace) -> int:
    """Redraw results.png from results.csv (same figures, current drawing code)."""
    from oeg_ros.core.errors import Exit
    from oeg_ros.tools.report_plot import plot

    out = Path(args.out)
    if not (out / "results.csv").is_file():
        print(f"oeg report: {out / 'results.csv'} not found", file=sys.stderr)
        return Exit.USAGE
    sections: dict[str, Section] = {}
    for r in read_csv(out / "results.csv"):
        pair = AUTHORS_PAIR if r["section"] == "rovers" and r["paper_total"] else ("", "")
        sec = sections.setdefault(r["section"], Section(r["section"], r["section"], Path(pair[0]), Path(pair[1]), []))
        if r["problem"] not in [n for n, _ in sec.problems]:
            sec.problems.append((r["problem"], Path(r["problem"])))
        parts, total, largest = (int(r[k] or 0) for k in ("parts", "total", "largest"))
        sec.rows.append(Row(r["problem"], r["strategy"], r["mode"], r["status"], int(r["plan_length"] or 0),
                            parts, total, largest, float(r["mean"] or 0),
                            int(r["planner_calls"]), int(r["cache_hits"]), float(r["wall_s"]),
                            predicted_share=float(r["predicted_share"]) if r.get("predicted_share") else None))
    meta = _machine(args, _command(args))
    plot(out / "results.png", list(sections.values()), meta, size=(WIDTH, HEIGHT), dpi=DPI)
    return Exit.OK


def _names(spec: str, allowed: Sequence[str], what: str) -> list[str]:
    names = [s.strip() for s in spec.split(",") if s.strip()]
    bad = [n for n in names if n not in allowed]
    if bad:
        raise OegError(f"unknown {what} {', '.join(bad)}; choose from {', '.join(allowed)}")
    return names


def _progress(enabled: bool) -> Callable[[str], None]:
    start = time.monotonic()

    def emit(msg: str) -> None:
        if enabled:
            print(f"[report {time.monotonic() - start:7.1f}s] {msg}", file=sys.stderr, flush=True)

    return emit


def _demo_section() -> Section | None:
    from oeg_ros.resources import demo_dir

    d = demo_dir()
    files = [d / f for f in ("demo_robot_domain.pddl", "demo_human_domain.pddl", "demo_problem.pddl")]
    if not all(f.is_file() for f in files):
        return None
    phrases = d / "demo_phrases.yaml"
    return Section("demo", "Shipped demo scenario (config/demo_*.pddl)", files[0], files[1], [("demo", files[2])],
                   phrases if phrases.is_file() else None)


def _command(args: argparse.Namespace) -> str:
    parts = ["oeg", "report", "--out", args.out, "--problems", args.problems, "--timeout", f"{args.timeout:g}",
             "--planner", args.planner]
    if not getattr(args, "cluster", None):  # on a cluster every run has one worker, whatever --jobs says
        parts += ["--jobs", str(args.jobs)]
    for flag, value, default in (("--data", args.data, None), ("--robot-domain", args.robot_domain, AUTHORS_PAIR[0]),
                                 ("--human-domain", args.human_domain, AUTHORS_PAIR[1]),
                                 ("--strategies", args.strategies, ",".join(STRATEGIES)),
                                 ("--modes", args.modes, ",".join(MODES))):
        if value != default:
            parts += [flag, value]
    if args.demo is not None:
        parts.append("--demo" if args.demo else "--no-demo")
    if getattr(args, "cluster", None):
        parts += ["--cluster", args.cluster]
    return shlex.join(parts)


def _machine(args: argparse.Namespace, command: str) -> dict[str, object]:
    from oeg_ros.planners.pddl_io import UPBackend

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "command": command,
        "cores": os.cpu_count() or 1,
        "cpu": cpu,
        "os": platform.platform(terse=True),
        "python": platform.python_version(),
        "planner": UPBackend(args.planner).version(),
        "plan_planner": _plan_planner(args.planner),
        "timeout": args.timeout,
        "jobs": args.jobs,
        "date": time.strftime("%Y-%m-%d"),
        "elapsed_s": 0.0,
    }


def _plan_planner(planner: str) -> str:
    """Name the configuration that answers 'which plan does the planner return' (mode plan)."""
    from oeg_ros.planners.pddl_io import UPBackend

    try:
        return UPBackend(planner, 1, deterministic=True).version()  # type: ignore[call-arg]
    except TypeError:  # a core without a separate deterministic configuration
        return UPBackend(planner).version()


# -- running ------------------------------------------------------------------
def _order(seq: Sequence[object], item: object) -> int:
    return list(seq).index(item) if item in seq else len(seq)


def _prepare(sec: Section, name: str, pfile: Path, strategies: Sequence[str], modes: Sequence[Mode],
             args: argparse.Namespace, say: Callable[[str], None],
             sent: Pending[tuple[tuple[Step, ...], int, float]] | None = None,
             loaded: tuple[Model, Model] | OegError | None = None) -> tuple | None:  # type: ignore[type-arg]
    """Load one problem and compute the robot plan every strategy and mode explains.

    On a cluster the pair comes ``loaded`` and the plan is ``sent`` already.
    """
    from oeg_ros.api import load_pair
    from oeg_ros.core.features import delta, is_vacuous

    say(f"{name}: robot plan ...")
    try:
        if isinstance(loaded, OegError):
            raise loaded
        robot, human = loaded or load_pair(sec.robot_domain, pfile, sec.human_domain, pfile)
        plan, cost, robot_s = sent.result() if sent is not None else robot_call(robot, args.planner, args.robot_timeout)
    except OegError as err:
        status = "timeout" if getattr(err, "timeout", False) else f"error: {err}"
        say(f"{name}: {status}")
        sec.notes.append(f"{name}: no robot plan ({status}); no strategy ran")
        sec.rows += [Row(name, s, m.value, status) for m in modes for s in strategies]
        return None
    if not sec.vacuous:
        sec.vacuous = [_change_text(c.to_json()) for c in delta(robot, human) if is_vacuous(c, robot, human)]
    say(f"{name}: robot plan of {len(plan)} steps, cost {cost}, in {robot_s:.1f} s")
    return robot, human, plan, cost


def _run_mode(sec: Section, name: str, pair: tuple, strategies: Sequence[str], mode: Mode,  # type: ignore[type-arg]
              args: argparse.Namespace, say: Callable[[str], None], transcript_for: str,
              sent: dict[tuple[str, str, str], Pending[Any]] | None = None) -> list[str]:
    """Run every strategy on one problem in one mode (or collect the runs sent to the cluster).

    Return the transcripts asked for.
    """
    robot, human, plan, cost = pair
    texts: list[str] = []
    for strategy in strategies:
        label = f"{name} {strategy} ({mode.value})"
        say(f"{label} ...")

        def relay(msg: str, label: str = label) -> None:
            say(f"  {label}: {msg}")

        start = time.monotonic()
        remote = (sent or {}).get((name, strategy, mode.value))
        try:
            row = remote.result() if remote is not None else run_strategy(
                name, robot, human, plan, cost, strategy, planner=args.planner, timeout=args.timeout, mode=mode,
                jobs=args.jobs, progress=relay, predict=True)
        except Exception as err:  # noqa: BLE001 - one failing run must not stop the report
            msg = " ".join(str(err).split()) or type(err).__name__
            row = Row(name, strategy, mode.value, f"error: {type(err).__name__}: {msg}", len(plan),
                      wall_s=time.monotonic() - start)
        row.wall_s = round(row.wall_s, 2)
        sec.rows.append(row)
        say(f"{label}: {row.status}, {row.total} features in {row.parts} parts, "
            f"{row.planner_calls} planner calls, {row.wall_s:.1f} s")
        if transcript_for == strategy and row.status == "ok":
            told = (sent or {}).get((name, "transcript:" + strategy, mode.value))
            try:
                texts.append(told.result() if told is not None else _transcript(sec, name, robot, human, plan,
                                                                                  strategy, mode, args))
            except Exception as err:  # noqa: BLE001 - a lost worker costs the transcript, not the report
                texts.append(f"## {name}, {strategy} ({mode.value})\n\nnot available: {err}\n")
    return texts


def _transcript(sec: Section, tag: str, robot, human, plan, strategy: str, mode: Mode,  # type: ignore[no-untyped-def]
                args: argparse.Namespace) -> str:
    from oeg_ros import api

    return transcript_text(tag, robot, human, plan, strategy, mode, args.planner, args.timeout, args.jobs,
                           api.load_phrases(sec.phrases))


def transcript_text(tag: str, robot, human, plan, strategy: str, mode: Mode,  # type: ignore[no-untyped-def]
                    planner: str, timeout: float, jobs: int, phrases) -> str:
    """Rerun one strategy through the API (same plan) and render it as ``oeg explain`` does.

    Module-level with plain arguments, so a cluster worker can run it too.
    """
    from oeg_ros import api
    from oeg_ros.core.narration import Narrator

    oracle = api.make_oracle(planner, timeout, jobs)
    oracle.deadline = time.monotonic() + timeout
    try:
        run = api.explain(robot, human, strategy, oracle, plan, mode)
    except Exception as err:  # noqa: BLE001
        return f"## {tag}, {strategy} ({mode.value})\n\nnot available: {err}\n"
    data = run.to_json(Narrator(robot, phrases))
    head = f"## {tag}, {strategy} ({mode.value})"
    if mode is Mode.PLAN:
        head += f", planner {_plan_planner(planner)}"
    return f"{head}\n\n```\n{api.transcript(data)}\n```\n"


def _change_text(j: dict[str, object]) -> str:
    where = f"{j['action']} " if j.get("action") else ""
    return f"{j['change']} {j['kind']} {where}{j.get('atom') or j.get('value')}"
