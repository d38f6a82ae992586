"""``oeg report``: reproduce the seed paper's rover table and show what it costs.

Runs mce, mme, oeg and oeg-minimal in both explicability modes on the
authors' rover pair (and, as its own table, on the shipped demo scenario),
with one robot plan per problem shared by every run, and writes
``results.md``, ``results.csv``, ``results.png`` and a transcript.
"""

from __future__ import annotations

import argparse
import csv
import os
import platform
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .bench import Row, expand_problems, problem_file, robot_call, run_strategy, shared_rovers
from .errors import OegError
from .explicability import Mode

STRATEGIES = ("mce", "mme", "oeg", "oeg-minimal")
MODES = ("tie-robust", "plan")
AUTHORS_PAIR = ("oeg-robot-domain.pddl", "human-domain-H.pddl")
# Zhang, Sreedharan, Kambhampati et al., "Online Explanation Generation for
# Human-Robot Teaming": total explanation size on IPC rovers p01..p10.
PAPER = {
    "mce": (3, 2, 5, 5, 6, 5, 6, 5, 4, 4),
    "oeg": (4, 3, 6, 7, 8, 8, 7, 6, 6, 7),
}
PAPER_PROBLEMS = tuple(f"p{i:02d}" for i in range(1, 11))
CSV_FIELDS = ("section", "problem", "strategy", "mode", "status", "plan_length", "parts", "total", "largest",
              "mean", "planner_calls", "cache_hits", "wall_s", "steps", "paper_total")
WIDTH, HEIGHT, DPI = 13.0, 9.0, 100  # results.png is WIDTH*DPI x HEIGHT*DPI pixels


@dataclass
class Section:
    """One table group: the rover pair, or the demo scenario."""

    name: str
    title: str
    robot_domain: Path
    human_domain: Path
    problems: list[tuple[str, Path]]
    phrases: Path | None = None
    rows: list[Row] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    vacuous: list[str] = field(default_factory=list)

    def index(self, problem: str) -> int:
        return next((i for i, (n, _) in enumerate(self.problems) if n == problem), len(self.problems))

    @property
    def authors_pair(self) -> bool:
        return (self.robot_domain.name, self.human_domain.name) == AUTHORS_PAIR


def paper_total(section: Section, problem: str, strategy: str) -> int | None:
    """The paper's figure to set beside ours: its MCE for mce, its OEG for oeg and oeg-minimal."""
    key = {"mce": "mce", "oeg": "oeg", "oeg-minimal": "oeg"}.get(strategy)
    if not section.authors_pair or key is None or problem not in PAPER_PROBLEMS:
        return None
    return PAPER[key][PAPER_PROBLEMS.index(problem)]


# -- the CLI ------------------------------------------------------------------
def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("report", help="reproduce the paper's rover table: results.md, .csv, .png")
    p.add_argument("--data", default=None, help="pair folder (default ../shared/data/rovers or $OEG_ROVERS_DIR)")
    p.add_argument("--robot-domain", default=AUTHORS_PAIR[0])
    p.add_argument("--human-domain", default=AUTHORS_PAIR[1])
    p.add_argument("--problems", default="p01..p10", help="p01..p10, p01,p03 or '' for none")
    p.add_argument("--strategies", default=",".join(STRATEGIES))
    p.add_argument("--modes", default=",".join(MODES), help="explicability modes: tie-robust,plan")
    p.add_argument("--planner", choices=["symk", "fd"], default="symk")
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per problem and strategy (and mode)")
    p.add_argument("--robot-timeout", type=float, default=1800.0,
                   help="seconds for the robot's own planning call (kept apart: without a robot plan nothing runs)")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="planner calls in parallel")
    p.add_argument("--out", default="docs/results", help="output folder")
    p.add_argument("--demo", action=argparse.BooleanOptionalAction, default=None,
                   help="add the shipped demo scenario as its own table (default: when its files exist)")
    p.add_argument("--transcript", default="p01:oeg",
                   help="PROBLEM:STRATEGY whose readable transcript is written ('' for none)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--replot", action="store_true", help="only redraw results.png from the results.csv in --out")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .cli import Exit

    say = _progress(not args.quiet)
    if args.replot:
        return replot(args)
    strategies = _names(args.strategies, STRATEGIES, "strategy")
    modes = [Mode(m) for m in _names(args.modes, MODES, "mode")]
    sections: list[Section] = []
    names = expand_problems(args.problems)
    if names:
        data = Path(args.data) if args.data else shared_rovers()
        if not data.is_dir():
            print(f"oeg report: pair folder not found at {data} (set --data or OEG_ROVERS_DIR)", file=sys.stderr)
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
    ready = [(sec, name, _prepare(sec, name, pfile, strategies, modes, args, say))
             for sec in sections for name, pfile in sec.problems]
    for mode in modes:  # every problem in one mode first: a cut-short run still has whole tables
        for sec, name, pair in ready:
            if pair is None:
                continue
            want = (name == tr_problem or (sec.name == "demo" and bool(tr_problem))) and tr_strategy in strategies
            transcripts += _run_mode(sec, name, pair, strategies, mode, args, say, tr_strategy if want else "")
            sec.rows.sort(key=lambda r: (sec.index(r.problem), _order(modes, r.mode), _order(strategies, r.strategy)))
            meta["elapsed_s"] = time.monotonic() - t0
            write_outputs(out, sections, meta, transcripts)
    say(f"done in {time.monotonic() - t0:.0f} s; wrote {out}/results.md, results.csv, results.png")
    return Exit.OK


def replot(args: argparse.Namespace) -> int:
    """Redraw results.png from results.csv (same figures, current drawing code)."""
    from .cli import Exit
    from .report_plot import plot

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
                            int(r["planner_calls"]), int(r["cache_hits"]), float(r["wall_s"])))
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
    from .cli import demo_dir

    d = demo_dir()
    files = [d / f for f in ("demo_robot_domain.pddl", "demo_human_domain.pddl", "demo_problem.pddl")]
    if not all(f.is_file() for f in files):
        return None
    phrases = d / "demo_phrases.yaml"
    return Section("demo", "Shipped demo scenario (config/demo_*.pddl)", files[0], files[1], [("demo", files[2])],
                   phrases if phrases.is_file() else None)


def _command(args: argparse.Namespace) -> str:
    parts = ["oeg", "report", "--out", args.out, "--problems", args.problems, "--timeout", f"{args.timeout:g}",
             "--planner", args.planner, "--jobs", str(args.jobs)]
    for flag, value, default in (("--data", args.data, None), ("--robot-domain", args.robot_domain, AUTHORS_PAIR[0]),
                                 ("--human-domain", args.human_domain, AUTHORS_PAIR[1]),
                                 ("--strategies", args.strategies, ",".join(STRATEGIES)),
                                 ("--modes", args.modes, ",".join(MODES))):
        if value != default:
            parts += [flag, value]
    if args.demo is not None:
        parts.append("--demo" if args.demo else "--no-demo")
    return shlex.join(parts)


def _machine(args: argparse.Namespace, command: str) -> dict[str, object]:
    from .pddl_io import UPBackend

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
    from .pddl_io import UPBackend

    try:
        return UPBackend(planner, 1, deterministic=True).version()  # type: ignore[call-arg]
    except TypeError:  # a core without a separate deterministic configuration
        return UPBackend(planner).version()


# -- running ------------------------------------------------------------------
def _order(seq: Sequence[object], item: object) -> int:
    return list(seq).index(item) if item in seq else len(seq)


def _prepare(sec: Section, name: str, pfile: Path, strategies: Sequence[str], modes: Sequence[Mode],
             args: argparse.Namespace, say: Callable[[str], None]) -> tuple | None:  # type: ignore[type-arg]
    """Load one problem and compute the robot plan every strategy and mode will explain."""
    from .api import load_pair
    from .features import delta, is_vacuous

    say(f"{name}: robot plan ...")
    try:
        robot, human = load_pair(sec.robot_domain, pfile, sec.human_domain, pfile)
        plan, cost, robot_s = robot_call(robot, args.planner, args.robot_timeout)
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
              args: argparse.Namespace, say: Callable[[str], None], transcript_for: str) -> list[str]:
    """Run every strategy on one problem in one mode; return the transcripts asked for."""
    robot, human, plan, cost = pair
    texts: list[str] = []
    for strategy in strategies:
        label = f"{name} {strategy} ({mode.value})"
        say(f"{label} ...")

        def relay(msg: str, label: str = label) -> None:
            say(f"  {label}: {msg}")

        start = time.monotonic()
        try:
            row = run_strategy(name, robot, human, plan, cost, strategy, planner=args.planner,
                               timeout=args.timeout, mode=mode, jobs=args.jobs, progress=relay)
        except Exception as err:  # noqa: BLE001 - one failing run must not stop the report
            msg = " ".join(str(err).split()) or type(err).__name__
            row = Row(name, strategy, mode.value, f"error: {type(err).__name__}: {msg}", len(plan),
                      wall_s=time.monotonic() - start)
        row.wall_s = round(row.wall_s, 2)
        sec.rows.append(row)
        say(f"{label}: {row.status}, {row.total} features in {row.parts} parts, "
            f"{row.planner_calls} planner calls, {row.wall_s:.1f} s")
        if transcript_for == strategy and row.status == "ok":
            texts.append(_transcript(sec, name, robot, human, plan, strategy, mode, args))
    return texts


def _transcript(sec: Section, tag: str, robot, human, plan, strategy: str, mode: Mode,  # type: ignore[no-untyped-def]
                args: argparse.Namespace) -> str:
    """Rerun one strategy through the API (same plan) and render it as ``oeg explain`` does."""
    from . import api
    from .narration import Narrator

    oracle = api.make_oracle(args.planner, args.timeout, args.jobs)
    oracle.deadline = time.monotonic() + args.timeout
    try:
        run = api.explain(robot, human, strategy, oracle, plan, mode)
    except Exception as err:  # noqa: BLE001
        return f"## {tag}, {strategy} ({mode.value})\n\nnot available: {err}\n"
    data = run.to_json(Narrator(robot, api.load_phrases(sec.phrases)))
    head = f"## {tag}, {strategy} ({mode.value})"
    if mode is Mode.PLAN:
        head += f", planner {_plan_planner(args.planner)}"
    return f"{head}\n\n```\n{api.transcript(data)}\n```\n"


def _change_text(j: dict[str, object]) -> str:
    where = f"{j['action']} " if j.get("action") else ""
    return f"{j['change']} {j['kind']} {where}{j.get('atom') or j.get('value')}"


# -- outputs --------------------------------------------------------------------
def write_outputs(out: Path, sections: Sequence[Section], meta: dict[str, object], transcripts: Sequence[str]) -> None:
    from .report_plot import plot

    write_csv(out / "results.csv", sections)
    (out / "results.md").write_text(markdown(sections, meta))
    plot(out / "results.png", sections, meta, size=(WIDTH, HEIGHT), dpi=DPI)
    if transcripts:
        name = "transcripts.md"
        head = "# Transcripts (`oeg explain` output, same robot plan as the report)\n\n"
        (out / name).write_text(head + "\n".join(transcripts))


def csv_rows(sections: Sequence[Section]) -> list[dict[str, object]]:
    rows = []
    for sec in sections:
        for r in sec.rows:
            ok = r.status == "ok"
            rows.append({
                "section": sec.name, "problem": r.problem, "strategy": r.strategy, "mode": r.mode,
                "status": r.status, "plan_length": r.plan_length,
                "parts": r.parts if ok else "", "total": r.total if ok else "",
                "largest": r.largest if ok else "", "mean": f"{r.mean:.2f}" if ok else "",
                "planner_calls": r.planner_calls, "cache_hits": r.cache_hits, "wall_s": f"{r.wall_s:.2f}",
                "steps": " ".join(map(str, r.steps)), "paper_total": _blank(paper_total(sec, r.problem, r.strategy)),
            })
    return rows


def write_csv(path: Path, sections: Sequence[Section]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        w.writeheader()
        w.writerows(csv_rows(sections))


def _blank(v: object) -> object:
    return "" if v is None else v


def cell(r: Row, what: str) -> str:
    """One markdown cell: the figure, or the run's status when it did not finish."""
    if r.status != "ok":
        return "–" if what != "total" else ("timeout" if r.status == "timeout" else "error")
    v = getattr(r, what)
    return f"{v:.2f}" if isinstance(v, float) else str(v)


def markdown(sections: Sequence[Section], meta: dict[str, object]) -> str:
    lines = [
        "# Explanation sizes: the seed paper's rover table, reproduced",
        "",
        f"Generated by `{meta['command']}` on {meta['date']} in {float(meta['elapsed_s']) / 60:.1f} min "  # type: ignore[arg-type]
        f"on a {meta['cores']}-core {meta['cpu']} ({meta['os']}, Python {meta['python']}), "
        f"planner {meta['planner']}, timeout {float(meta['timeout']):g} s per problem, strategy and mode, "  # type: ignore[arg-type]
        f"{meta['jobs']} planner call(s) in parallel.",
        "",
        "Every strategy and mode of a problem explains the same robot plan (one optimal plan of M^R, computed once). "
        "*parts*: sub-explanations; *total*: features in all of them; *largest* / *mean*: sub-explanation size; "
        "*calls*: real planner calls; *wall*: seconds. Mode `tie-robust` is SEMANTICS.md's default; mode `plan` "
        f"compares with the one plan the planner returns ({meta.get('plan_planner', meta['planner'])}; "
        "another planner may break ties differently). Figure: [results.png](results.png); "
        "figures as CSV: [results.csv](results.csv); "
        "a full transcript: [transcripts.md](transcripts.md).",
        "",
    ]
    for sec in sections:
        lines += [f"## {sec.title}", ""]
        if sec.authors_pair:
            lines += summary_table(sec) + [""]
        if len(sec.problems) == 1:
            lines += _single_problem_table(sec) + [""]
        else:
            for strategy in _strategies(sec):
                lines += [f"### {strategy}", ""] + _strategy_table(sec, strategy) + [""]
        lines += discussion(sec, meta) + [""]
    lines += ["![results](results.png)", ""]
    return "\n".join(lines)


def _strategies(sec: Section) -> list[str]:
    return list(dict.fromkeys(r.strategy for r in sec.rows))


def _modes(sec: Section) -> list[str]:
    return list(dict.fromkeys(r.mode for r in sec.rows))


def _strategy_table(sec: Section, strategy: str) -> list[str]:
    paper = any(paper_total(sec, n, strategy) is not None for n, _ in sec.problems)
    head = "| problem | length | mode | parts | total | largest | mean | calls | wall s |"
    head += " paper |" if paper else ""
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in sec.rows:
        if r.strategy != strategy:
            continue
        line = (f"| {r.problem} | {r.plan_length or '–'} | {r.mode} | {cell(r, 'parts')} | {cell(r, 'total')} | "
                f"{cell(r, 'largest')} | {cell(r, 'mean')} | {r.planner_calls} | {r.wall_s:.1f} |")
        if paper:
            p = paper_total(sec, r.problem, strategy)
            line += f" {'' if p is None else p} |"
        lines.append(line)
    return lines


def _single_problem_table(sec: Section) -> list[str]:
    lines = ["| strategy | mode | length | parts | total | largest | mean | steps | calls | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sec.rows:
        steps = ", ".join(map(str, r.steps)) if r.status == "ok" and r.steps else "–"
        lines.append(f"| {r.strategy} | {r.mode} | {r.plan_length or '–'} | {cell(r, 'parts')} | {cell(r, 'total')} | "
                     f"{cell(r, 'largest')} | {cell(r, 'mean')} | {steps} | {r.planner_calls} | {r.wall_s:.1f} |")
    lines += ["", "*steps*: the 0-based plan steps the sub-explanations precede (the plan length means "
              "\"before reporting done\")."]
    return lines


def read_csv(path: Path) -> list[dict[str, str]]:
    """Read results.csv back (tests and other tools)."""
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))



# -- the paper's table and the honest paragraph ---------------------------------
def summary_table(sec: Section) -> list[str]:
    """Totals in the paper's layout: one column per problem, the paper's two rows first."""
    names = [n for n, _ in sec.problems]
    lines = ["Total explanation size per problem (the paper's rows first; every OEG sub-explanation in the paper "
             "has size 1):", "",
             "| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    for key, label in (("mce", "paper MCE"), ("oeg", "paper OEG")):
        vals = [paper_total(sec, n, key) for n in names]
        lines.append(f"| **{label}** | " + " | ".join("" if v is None else str(v) for v in vals) + " |")
    by = {(r.problem, r.strategy, r.mode): r for r in sec.rows}
    for mode in _modes(sec):
        for strategy in _strategies(sec):
            cells = [cell(by[(n, strategy, mode)], "total") if (n, strategy, mode) in by else "" for n in names]
            largest = [by[(n, strategy, mode)].largest for n in names
                       if (n, strategy, mode) in by and by[(n, strategy, mode)].status == "ok"]
            tail = f" (largest part ≤ {max(largest)})" if largest and strategy.startswith("oeg") else ""
            lines.append(f"| {strategy}, {mode}{tail} | " + " | ".join(cells) + " |")
    return lines


def _matches(sec: Section, strategy: str, mode: str) -> tuple[int, int, list[str]]:
    """Return (problems equal to the paper, problems compared, 'pNN ours/paper' for the rest)."""
    same, seen, diff = 0, 0, []
    for r in sec.rows:
        p = paper_total(sec, r.problem, strategy)
        if r.strategy != strategy or r.mode != mode or r.status != "ok" or p is None:
            continue
        seen += 1
        same += r.total == p
        if r.total != p:
            diff.append(f"{r.problem} {r.total}/{p}")
    return same, seen, diff


def discussion(sec: Section, meta: dict[str, object]) -> list[str]:
    """Say plainly where and why our figures differ from the paper's, from the rows themselves."""
    out: list[str] = ["**Where and why the numbers differ.**"]
    if sec.authors_pair:
        for mode in _modes(sec):
            parts = []
            for strategy in ("mce", "oeg", "oeg-minimal"):
                same, seen, diff = _matches(sec, strategy, mode)
                if seen:
                    tail = f" (ours/paper: {', '.join(diff)})" if diff else ""
                    parts.append(f"{strategy} equals the paper on {same} of {seen} finished problems{tail}")
            if parts:
                out.append(f"- Mode `{mode}`: " + "; ".join(parts) + ".")
        out.append(
            "- *Tie-robust versus plan equality.* The paper counts a step as unexpected when it differs from the one "
            "plan a planner returns for the human model. In mode `tie-robust` a step is explained only if it starts "
            "no optimal continuation at all, so equally good orders never cost a feature: on this pair every "
            "difference but one makes M^H more permissive, and only \"take_image needs (calibrated ?i ?r)\" gives "
            "the human a cheaper plan, hence totals near 1. Mode `plan` measures what the paper measured, and its "
            f"figures depend on the planner's tie-breaking ({meta.get('plan_planner', meta['planner'])}); the authors "
            "used another planner, so "
            "equal totals are not to be expected everywhere.")
    if sec.vacuous:
        out.append(
            f"- *Vacuous differences are never stated.* {len(sec.vacuous)} difference(s) change no transition under "
            "PDDL's delete-then-add semantics: " + "; ".join(f"`{v}`" for v in sec.vacuous) + ". No strategy here "
            "mentions them; a search that does (or counts them) reports larger totals.")
    out.append(
        "- *The monotonic condition.* `oeg` picks each e_k so that the prefix it explains stays explicable in every "
        "model between M^H + E + e_k and M^R (later sub-explanations cannot undo it); that is why its total can "
        "exceed MCE's, as in the paper. `oeg-minimal` only makes the current step explicable (the authors' public "
        "code), so it needs fewer features but has no such guarantee. `mme` is the up-front analogue of the "
        "monotonic condition.")
    bad = [r for r in sec.rows if r.status != "ok"]
    timeouts = [f"{r.problem} {r.strategy} ({r.mode})" for r in bad if r.status == "timeout"]
    if timeouts:
        out.append(f"- *Timeouts* (budget {float(meta['timeout']):g} s per problem, strategy and mode; "  # type: ignore[arg-type]
                   f"recorded, not run to the end): {', '.join(timeouts)}.")
    errors = [f"{r.problem} {r.strategy} ({r.mode}): {r.status[7:]}" for r in bad if r.status.startswith("error")]
    if errors:
        out.append("- *Errors* (the run failed; reported as a defect, not as a result): " + "; ".join(errors) + ".")
    out.extend(f"- {n}" for n in sec.notes)
    if not timeouts and not errors:
        out.append("- Every run finished within its budget.")
    return out
