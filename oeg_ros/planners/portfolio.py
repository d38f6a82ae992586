"""A portfolio of search processes on one task: who runs when, who wins, nothing left behind.

Why a module of its own: :class:`oeg_ros.planners.engines.DirectBackend`
decides *what* to ask (an optimal plan, or only whether something is
cheaper than a known cost); this module runs the search binary that up-symk
ships as processes and turns their exit codes and plan files into a
proof (:func:`oeg_ros.core.proofs.from_search` decides what each search's
end proves). Every search of :data:`PORTFOLIO` is complete; the *scout* is
not: a greedy search whose plans only tighten the bound that the symbolic
searches get, and which never proves anything.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
import re
import resource
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from oeg_ros.core.errors import PlanError
from oeg_ros.core.model import parse_plan
from oeg_ros.core.proofs import NOTHING, Proof, Status, from_search


@dataclass(frozen=True)
class Search:
    """One search configuration.

    ``complete``: the search is optimal and explores every state below the
    bound it takes, so its plan is optimal and its ending without one proves
    that nothing is cheaper than that bound (no plan at all, without one).
    Only a complete search proves; an incomplete one's plans are upper
    bounds and its failures prove nothing.
    ``translated``: run on the translator's task, not the direct one.
    ``bounded_config``: the configuration with ``{}`` for an exclusive bound on the
    plan's cost. Symbolic searches stop once their lower bound reaches it;
    Fast Downward's A* bounds g only, so a bound there would make it exhaust
    every state below it, and it gets none.
    """

    name: str
    config: str
    complete: bool
    translated: bool = False
    bounded_config: str = ""

    def took(self, bound: int | None) -> int | None:
        """Return the bound this search works under when the caller has ``bound``: None if it takes none."""
        return bound if self.bounded_config else None

    def command(self, bound: int | None) -> str:
        """Return the --search argument, with ``bound`` (exclusive) when the search uses one."""
        took = self.took(bound)
        return self.bounded_config.format(took) if took is not None else self.config


PORTFOLIO: tuple[Search, ...] = (
    Search("astar-lmcut-ss", "astar(lmcut(), pruning=atom_centric_stubborn_sets())", complete=True),
    Search("sym-bd", "sym_bd()", complete=True, translated=True, bounded_config="sym_bd(bound={})"),
    Search("sym-fw", "sym_fw()", complete=True, translated=True, bounded_config="sym_fw(bound={})"),
)
# Greedy best-first search with FF finds a plan at once, often an optimal
# one, where proving it optimal takes long: it runs while the translator
# does, and restarts below each plan it finds for SCOUT_S, so that the
# symbolic searches start with the tightest bound known. Longer tightens the
# bound further but keeps a core from the proving searches (docs/bench/tuning.md).
SCOUT = Search("scout-gbfs-ff", "let(h, ff(), lazy_greedy([h], preferred=[h]))", complete=False,
               bounded_config="let(h, ff(), lazy_greedy([h], preferred=[h], bound={}))")
SCOUT_S = 1.0
# Fast Downward's exit code (driver/returncodes.py, SEARCH_UNSOLVED_INCOMPLETE)
# when a search ends without a plan: what that proves depends on the search
# (Search.complete), not on the code.
SEARCH_ENDED_WITHOUT_PLAN = 12
_COST = re.compile(r"^; cost = (\d+)", re.MULTILINE)


def search_bin_dir() -> Path | None:
    """Return the folder of the search, preprocess and translate programs up-symk ships, or None."""
    spec = importlib.util.find_spec("up_symk")
    if spec is None or not spec.submodule_search_locations:
        return None
    path = Path(next(iter(spec.submodule_search_locations))) / "symk" / "builds" / "release" / "bin"
    ok = all(os.access(path / x, os.X_OK) for x in ("downward", "preprocess")) and (path / "translate").is_dir()
    return path if ok else None


def _kill(proc: subprocess.Popen[bytes]) -> None:
    """Kill the process's whole group and reap it: no orphan keeps a core busy."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    proc.wait()


_PR_SET_PDEATHSIG = 1


@functools.cache
def _prctl() -> Callable[..., int] | None:
    # Loaded in the parent: a forked child of a threaded process must not load libraries.
    try:
        return ctypes.CDLL(None, use_errno=True).prctl  # type: ignore[no-any-return]
    except (OSError, AttributeError):
        return None


def _child_limits(cpu_s: int) -> Callable[[], None]:
    """Bound a search process even if this process dies without killing it.

    The searches run in their own process groups (so that a kill reaches
    their children, and a Ctrl-C meant for the caller does not), which also
    means nobody else stops them: the kernel kills each with SIGKILL when
    this process dies (Linux), and a CPU limit a little above the call's
    timeout ends it in any case.
    """
    prctl = _prctl()

    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 1))
        if prctl is not None:
            prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)

    return apply


def _start(cmd: list[str], stdin: Path | None, cwd: str, cpu_s: int,
           env: dict[str, str] | None = None) -> subprocess.Popen[bytes]:
    with open(stdin if stdin else os.devnull, "rb") as fh:
        return subprocess.Popen(cmd, stdin=fh, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=cwd, env=env,
                                # Its own process group, killed as one, but the caller's session:
                                # under the kernel's autogroup scheduling every new session gets a
                                # CPU share of its own, more than the caller's other work.
                                process_group=0,
                                preexec_fn=_child_limits(cpu_s))


def plan_cost(text: str) -> int | None:
    """Return the cost a plan file states (``; cost = N``), or None."""
    m = _COST.search(text)
    return int(m.group(1)) if m else None


@dataclass(frozen=True)
class Outcome:
    """What a portfolio run proved, which search proved it and when that search started.

    ``proof``'s plan is as the search wrote it, with the cost its plan file
    states: the caller validates both against the model. ``failure`` is
    TIMEOUT or ERROR when the run proved nothing.
    """

    proof: Proof = NOTHING
    winner: str = ""
    began: float = 0.0
    detail: str = ""  # e.g. "(bound 21)", or why nothing was decided
    failure: Status | None = None

    @property
    def why(self) -> str:
        return " ".join(x for x in (self.winner, self.detail) if x)


def _read(search: Search, took: int | None, code: int, text: str | None) -> Proof | None:
    """Return what a search that exited with ``code`` proves (via from_search), or None: it failed."""
    if code == 0 and text is not None:
        cost = plan_cost(text)
        try:
            plan = parse_plan(text, f"plan of {search.name}")
        except PlanError:
            return None
        return None if cost is None else from_search(search.name, search.complete, took, plan, cost)
    if code == SEARCH_ENDED_WITHOUT_PLAN:
        return from_search(search.name, search.complete, took)
    return None


class _Run:
    """The processes of one portfolio run and the bound each search started with."""

    def __init__(self, work: Path, bin_dir: Path, cpu_limit: int) -> None:
        self.work, self.bin_dir, self.cpu_limit = work, bin_dir, cpu_limit
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.started: dict[str, float] = {}
        self.took: dict[str, int | None] = {}  # the bound each search works under (None: it takes none)

    def start(self, s: Search, bound: int | None, at: float) -> None:
        self.started[s.name], self.took[s.name] = at, s.took(bound)
        self.procs[s.name] = _start(
            [str(self.bin_dir / "downward"), "--internal-plan-file", str(self.work / f"plan.{s.name}"),
             "--search", s.command(bound)],
            self.work / ("output.sas" if s.translated else "direct.sas"), str(self.work), self.cpu_limit)

    def plan(self, name: str) -> str | None:
        path = self.work / f"plan.{name}"
        return path.read_text() if path.is_file() else None

    def kill_all(self) -> None:
        for proc in self.procs.values():
            _kill(proc)


def run_portfolio(
    sas_text: str,
    pddl: tuple[str, str] | None,
    searches: Sequence[Search],
    timeout: float,
    bin_dir: Path,
    delays: Mapping[str, float] | None = None,
    bound: int | None = None,
    stops: Mapping[str, float] | None = None,
    scout: Search | None = None,
    below: bool = False,
) -> Outcome:
    """Run ``searches`` in parallel on one task and return what the first decisive one found.

    Direct searches read ``sas_text``. Translated ones wait for the
    translator and the h^2 preprocessor to turn ``pddl`` into a multi-valued
    task (symbolic search needs those variables and mutexes, and is far
    slower on binary variables; docs/bench/tuning.md). A search named in
    ``delays`` starts that many seconds late,
    and only if no answer came before; one named in ``stops`` is stopped
    after that many seconds once another search runs (never while it is the
    only one: a slow translation keeps it going).

    ``bound`` is the cost of a plan the caller knows: the bounded searches
    look only for cheaper plans, and the ``scout`` may lower the bound for
    the searches that start after it found a plan. The outcome's proof is
    the first that a complete search gives (exact, or a lower bound at the
    bound it took, which meets the scout's plan of that cost when there is
    one); with ``below``, also the first plan cheaper than ``bound`` from
    any search (the scout's too), an upper bound only.

    The first decisive search wins and the rest are killed; the temporary
    directory goes with them.
    """
    t0 = time.monotonic()
    deadline = t0 + max(0.0, timeout)
    cpu_limit = int(min(max(timeout, 0.0), 10**7)) + 10
    delays, stops = delays or {}, stops or {}
    with tempfile.TemporaryDirectory(prefix="oeg-sas-") as tmp:
        work = Path(tmp)
        (work / "direct.sas").write_text(sas_text)
        pending = sorted((s for s in searches if pddl is not None or not s.translated),
                         key=lambda s: delays.get(s.name, 0.0))
        chain: list[tuple[list[str], Path | None, dict[str, str] | None]] = []
        if pddl is not None and any(s.translated for s in pending):
            (work / "domain.pddl").write_text(pddl[0])
            (work / "problem.pddl").write_text(pddl[1])
            env = {**os.environ, "PYTHONPATH": str(bin_dir)}
            chain = [([sys.executable, "-m", "translate", "domain.pddl", "problem.pddl", "--sas-file", "fdr.sas"],
                      None, env),
                     ([str(bin_dir / "preprocess")], work / "fdr.sas", None)]  # writes output.sas
        translated = not chain
        by_name = {s.name: s for s in searches}
        run = _Run(work, bin_dir, cpu_limit)
        scouts = _Run(work, bin_dir, cpu_limit)
        scouted: dict[int, Proof] = {}  # bound -> the upper bound of an incomplete search's plan of that cost
        step: subprocess.Popen[bytes] | None = None
        failures: list[str] = []
        if scout is not None:
            scouts.start(scout, bound, 0.0)
        try:
            pause = 0.001
            while run.procs or pending or scouts.procs:
                now = time.monotonic()
                # The deadline is checked before any result is read: a search that
                # finished while this process was descheduled past the budget still
                # counts as a timeout, so a budget means the same under any load.
                if now >= deadline:
                    return Outcome(detail=f"timed out after {timeout:g} s", failure=Status.TIMEOUT)
                if step is None and chain:
                    cmd, stdin, env_ = chain.pop(0)
                    step = _start(cmd, stdin, tmp, cpu_limit, env_)
                if step is not None and (code := step.poll()) is not None:
                    step = None
                    if code != 0:
                        failures.append(f"translation exit {code}")
                        chain = []
                        pending = [s for s in pending if not s.translated]
                    translated = not chain
                if scout is not None and scout.name in scouts.procs:
                    code = scouts.procs[scout.name].poll()
                    if code is not None:
                        del scouts.procs[scout.name]
                        found = _read(scout, scouts.took[scout.name], code, scouts.plan(scout.name))
                        if found is not None and found.plan is not None and (bound is None or found.high < bound):
                            if below:
                                return Outcome(found, scout.name, 0.0)
                            cost = int(found.high)
                            scouted[cost], bound = found, cost
                            (work / f"plan.{scout.name}").unlink()
                            if now - t0 < SCOUT_S and cost > 0:
                                scouts.start(scout, bound, now - t0)
                    elif now - t0 >= SCOUT_S:
                        _kill(scouts.procs.pop(scout.name))
                for s in list(pending):
                    # A delayed search starts at once when nothing else is running.
                    due = now >= t0 + delays.get(s.name, 0.0) or not run.procs
                    if due and (translated or not s.translated):
                        pending.remove(s)
                        run.start(s, bound, now - t0)
                for name, proc in list(run.procs.items()):
                    code = proc.poll()
                    if code is None and name in stops and now >= t0 + stops[name] and len(run.procs) > 1:
                        _kill(proc)  # its core goes to the searches still running
                        del run.procs[name]
                        failures.append(f"{name} stopped after {stops[name]:g} s")
                        continue
                    if code is None:
                        continue
                    del run.procs[name]
                    took = run.took[name]
                    proof = _read(by_name[name], took, code, run.plan(name) if code == 0 else None)
                    if proof is None:
                        failures.append(f"{name} exit {code}")
                        continue
                    if not by_name[name].complete:  # its plan is an upper bound, nothing more
                        if proof.plan is not None and below and bound is not None and proof.high < bound:
                            return Outcome(proof, name, run.started[name])
                        failures.append(f"{name} proved nothing")
                        continue
                    if took is not None and took in scouted and proof.plan is None and not below:
                        # Nothing cheaper than the scout's plan: it is optimal.
                        return Outcome(proof & scouted[took], name, run.started[name], f"(bound {took})")
                    return Outcome(proof, name, run.started[name])
                if not (run.procs or pending):
                    break
                time.sleep(pause)
                pause = min(pause * 2, 0.02)
            return Outcome(detail="; ".join(failures), failure=Status.ERROR)
        finally:
            run.kill_all()
            scouts.kill_all()
            if step is not None:
                _kill(step)
