"""``oeg study``: serve a human study, analyse its database, fill one with simulated participants (docs/study.md)."""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from oeg_ros.core.errors import Exit, UsageError
from oeg_ros.planners.pddl_io import PLANNERS
from oeg_ros.tools.args import positive_float, positive_int

DEFAULT_STUDY = "study_rovers.yaml"


def default_study() -> str:
    from oeg_ros.resources import demo_dir

    return str(demo_dir() / DEFAULT_STUDY)


def _say(msg: str) -> None:
    print(f"oeg study: {msg}", file=sys.stderr, flush=True)


def _oracle(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from oeg_ros import api

    return lambda: api.make_oracle(args.planner, args.timeout)


def _sizes(text: str) -> list[int]:
    try:
        values = sorted({int(x) for x in text.split(",") if x.strip()})
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas, not {text!r}") from None
    if not values or values[0] < 0:
        raise argparse.ArgumentTypeError("memory sizes are numbers of at least 0")
    return values


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("study", help="run the paper's human study: serve it, analyse it, simulate it")
    cmds = p.add_subparsers(dest="study_command", required=True)

    def planner(q: argparse.ArgumentParser) -> None:
        q.add_argument("--planner", choices=PLANNERS, default="symk")
        q.add_argument("--timeout", type=positive_float, default=600.0, help="seconds per planner call")

    s = cmds.add_parser("serve", help="serve the participants' web app")
    s.add_argument("study", metavar="STUDY.yaml")
    s.add_argument("--db", required=True, help="the study's SQLite file (made if missing; resumed if not)")
    s.add_argument("--host", default="127.0.0.1", help="address to listen on (default: this machine only)")
    s.add_argument("--port", type=int, default=8050, help="TCP port (0: any free one, printed)")
    s.add_argument("--allow-host", default="", metavar="NAMES",
                   help="more host names the page may be opened by, comma-separated (e.g. the machine's name)")
    s.add_argument("--token", default=None, help="the URL's token off loopback (default: a random one, printed)")
    planner(s)
    s.set_defaults(func=serve)

    a = cmds.add_parser("analyze", help="analyse a study's database: report.md, answers.csv, plots")
    a.add_argument("db", metavar="DB")
    a.add_argument("--out", required=True, metavar="DIR")
    a.add_argument("--min-steps", type=int, default=4,
                   help="exclude participants whose predicted plan is shorter (the paper: 4)")
    a.set_defaults(func=analyze)

    m = cmds.add_parser("simulate", help="fill a database with simulated participants, through the web app's API")
    m.add_argument("study", metavar="STUDY.yaml", nargs="?", default=None,
                   help=f"default: the paper's rover scenario (config/{DEFAULT_STUDY})")
    m.add_argument("--participants", type=positive_int, required=True)
    m.add_argument("--db", required=True)
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--keep", type=int, default=None, help="bounded memory: the last K changes told (default: all)")
    m.add_argument("--per-message", type=int, default=None,
                   help="bounded memory: at most M changes of one explanation (default: all)")
    planner(m)
    m.set_defaults(func=simulate)

    w = cmds.add_parser("memory", help="plot the prediction share of each condition as the memory M shrinks")
    w.add_argument("studies", metavar="STUDY.yaml", nargs="*", help=f"default: config/{DEFAULT_STUDY}")
    w.add_argument("--sizes", type=_sizes, default=[0, 1, 2, 3, 4, 6], help="values of M (comma-separated)")
    w.add_argument("--keep", type=int, default=None, help="also keep only the last K changes")
    w.add_argument("--out", required=True, metavar="FILE.png")
    w.add_argument("--work", default=None, help="folder of the simulated databases (default: a temporary one)")
    planner(w)
    w.set_defaults(func=memory)


def serve(args: argparse.Namespace) -> int:
    from oeg_ros.human.guard import Guard
    from oeg_ros.human.study.config import load_study
    from oeg_ros.human.study.scenario import load_or_build
    from oeg_ros.human.study.server import StudyApp, StudyServer
    from oeg_ros.human.study.store import Store

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port must be within 0..65535, not {args.port}")
    study = load_study(args.study)
    store = Store(args.db)
    try:
        scenario = load_or_build(study, store, _oracle(args), _say)
        guard = Guard(args.host, args.port, args.allow_host, args.token)
        server = StudyServer(StudyApp(study, scenario, store, guard), args.host, args.port)
        url = server.start()
        joined = len(store.participants())
        print(f"oeg study: {study.name}: serving at {url}", flush=True)
        _say(f"{guard.describe()}; {joined} of {study.slots} participants joined so far; answers in {args.db}")
        if guard.token:
            _say("reachable from other machines: give participants the whole URL, token included")
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            _say("stopping; every acknowledged answer is in the database")
        finally:
            server.stop()
    finally:
        store.close()
    return Exit.OK


def analyze(args: argparse.Namespace) -> int:
    from oeg_ros.human.study.analysis import load, report

    path = report(load(args.db), Path(args.out), args.min_steps)
    print(f"oeg study: report in {path}")
    return Exit.OK


def simulate(args: argparse.Namespace) -> int:
    from oeg_ros.human.study.config import load_study
    from oeg_ros.human.study.simulate import Mind
    from oeg_ros.human.study.simulate import simulate as run

    study = load_study(args.study or default_study())
    codes = run(study, args.db, args.participants, _oracle(args), args.seed, Mind(args.keep, args.per_message), _say)
    print(f"oeg study: {len(codes)} simulated participants in {args.db} (analyse: oeg study analyze {args.db} "
          "--out DIR)")
    return Exit.OK


def memory(args: argparse.Namespace) -> int:
    from oeg_ros.human.study.config import load_study
    from oeg_ros.human.study.plots import plot_memory
    from oeg_ros.human.study.simulate import memory_sweep

    curves = {}
    work = Path(args.work or tempfile.mkdtemp(prefix="oeg-study-memory-"))
    for i, path in enumerate(args.studies or [default_study()]):
        study = load_study(path)
        folder = work / f"{i}-{study.name}"
        folder.mkdir(parents=True, exist_ok=True)
        curves[study.name] = memory_sweep(study, args.sizes, str(folder), _oracle(args), args.keep, progress=_say)
        for cond, points in curves[study.name].items():
            print(f"{study.name} {cond}: " + " ".join(f"M={m}:{v:.3f}" for m, v in sorted(points.items())))
    plot_memory(curves, Path(args.out), args.keep)
    print(f"oeg study: plot in {args.out} (databases in {work})")
    return Exit.OK
