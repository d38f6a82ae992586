"""Optimal planner calls without unified-planning: a SAS+ task on stdin, a portfolio of searches.

Why: a call through UP pays 0.3-1 s before any search (PDDL writing, the
driver's start, the Python translator), and most of the oracle's calls are
on states along one plan in one model. Here the model is ground in Python
(:mod:`oeg_ros.planners.sas`) and handed to the search binary that up-symk
ships; SymK's binary also contains Fast Downward's A* and heuristics.

Which search proves h* fastest depends on the model (issue 8, rovers p09):
on M^R bidirectional symbolic search takes 1.7 s while forward symbolic
search and A* are slower; on M^H + "take_image needs (calibrated ?i ?r)"
bidirectional search gives no answer in 150 s while forward symbolic search
and A*/LM-cut with stubborn-set pruning take ~65 s; on small tasks A*/LM-cut
answers in milliseconds while a symbolic search spends ~0.2 s allocating its
BDD tables. So every call runs :data:`PORTFOLIO`, two searches at a time on
a 2-core machine (A* hands its core to forward search after
:data:`HANDOVER_S`), each search in its own process group; the first proof
wins and the others are killed. Every configuration is optimal, so whichever
wins, the cost is h*. A plan the caller already knows becomes the symbolic
searches' bound: they then only have to prove that nothing is cheaper.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.util
import os
import resource
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from oeg_ros.core.answers import Backend, Known, PlanResult, Status
from oeg_ros.core.model import Model, State, parse_plan, validate
from oeg_ros.planners.sas import TooLarge, ground, to_pddl, to_sas


@dataclass(frozen=True)
class Search:
    """One search configuration.

    ``translated``: run on the translator's task, not the direct one.
    ``bounded``: the search stops once its lower bound reaches a known
    plan's cost (symbolic searches do; Fast Downward's A* bounds g only, so
    a bound there would make it exhaust every state below it).
    """

    name: str
    config: str
    translated: bool = False
    bounded: bool = False

    def command(self, bound: int | None) -> str:
        """Return the --search argument, with ``bound`` (exclusive) when the search uses one."""
        if bound is None or not self.bounded:
            return self.config
        head, _, _ = self.config.rpartition(")")
        return f"{head}{', ' if not head.endswith('(') else ''}bound={bound})"


PORTFOLIO: tuple[Search, ...] = (
    Search("astar-lmcut-ss", "astar(lmcut(), pruning=atom_centric_stubborn_sets())"),
    Search("sym-bd", "sym_bd()", translated=True, bounded=True),
    Search("sym-fw", "sym_fw()", translated=True, bounded=True),
)
SEARCHES = {s.name: s for s in PORTFOLIO}
# A*/LM-cut wins the small calls, in milliseconds; forward symbolic search
# wins only where bidirectional search stalls (the hard human models: rovers
# p09 M^H + calibrated, 64 s, where A* takes about as long). A third search
# would take a third of each core of a 2-core machine from the other two
# (p08 M^H: bidirectional 24 s alone, 36 s beside two others), so after
# this many seconds A* hands its core over to forward search.
HANDOVER_S = 2.0
DEFAULT_DELAYS = {"sym-fw": HANDOVER_S}
DEFAULT_STOPS = {"astar-lmcut-ss": HANDOVER_S}
# After a call on a model took longer than this, the search that won it
# starts alone on that model's next calls (see DirectBackend._schedule).
LEARN_AFTER_S = 5.0
MAX_LEARNED = 4096
# Fast Downward's exit codes (driver/returncodes.py).
SEARCH_UNSOLVABLE = 12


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


def run_portfolio(
    sas_text: str,
    pddl: tuple[str, str] | None,
    searches: Sequence[Search],
    timeout: float,
    bin_dir: Path,
    delays: Mapping[str, float] | None = None,
    bound: int | None = None,
    stops: Mapping[str, float] | None = None,
) -> tuple[Status, str, str, float]:
    """Run ``searches`` in parallel on one task; return (status, plan text, which search decided, its start).

    With ``bound`` (the cost of a plan the caller knows) the bounded
    searches look only for cheaper plans, and UNSOLVABLE from one of them
    means "nothing cheaper than ``bound``".

    Direct searches read ``sas_text``. Translated ones wait for the
    translator and the h^2 preprocessor to turn ``pddl`` into a multi-valued
    task (symbolic search needs those variables and mutexes: on rovers p09
    bidirectional search takes 1.3 s on it and over 60 s on binary
    variables). A search named in ``delays`` starts that many seconds late,
    and only if no answer came before; one named in ``stops`` is stopped
    after that many seconds once another search runs (never while it is the
    only one: a slow translation keeps it going). The first search that finds a plan or
    proves there is none wins and the rest are killed; the temporary
    directory goes with them.
    """
    t0 = time.monotonic()
    deadline = t0 + max(0.0, timeout)
    cpu_limit = int(min(max(timeout, 0.0), 10**7)) + 10
    delays = delays or {}
    stops = stops or {}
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
        procs: dict[str, subprocess.Popen[bytes]] = {}
        started: dict[str, float] = {}
        step: subprocess.Popen[bytes] | None = None
        failures: list[str] = []
        try:
            pause = 0.001
            while procs or pending:
                now = time.monotonic()
                # The deadline is checked before any result is read: a search that
                # finished while this process was descheduled past the budget still
                # counts as a timeout, so a budget means the same under any load.
                if now >= deadline:
                    return Status.TIMEOUT, "", f"timed out after {timeout:g} s", 0.0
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
                for s in list(pending):
                    # A delayed search starts at once when nothing else is running.
                    due = now >= t0 + delays.get(s.name, 0.0) or not procs
                    if due and (translated or not s.translated):
                        pending.remove(s)
                        started[s.name] = now - t0
                        procs[s.name] = _start(
                            [str(bin_dir / "downward"), "--internal-plan-file", str(work / f"plan.{s.name}"),
                             "--search", s.command(bound)],
                            work / ("output.sas" if s.translated else "direct.sas"), tmp, cpu_limit)
                for name, proc in list(procs.items()):
                    code = proc.poll()
                    if code is None and name in stops and now >= t0 + stops[name] and len(procs) > 1:
                        _kill(proc)  # its core goes to the searches still running
                        del procs[name]
                        failures.append(f"{name} stopped after {stops[name]:g} s")
                        continue
                    if code is None:
                        continue
                    del procs[name]
                    plan = work / f"plan.{name}"
                    if code == 0 and plan.is_file():
                        return Status.SOLVED, plan.read_text(), name, started[name]
                    if code == SEARCH_UNSOLVABLE:
                        return Status.UNSOLVABLE, "", name, started[name]
                    failures.append(f"{name} exit {code}")
                if not (procs or pending):
                    break
                time.sleep(pause)
                pause = min(pause * 2, 0.02)
            return Status.ERROR, "", "; ".join(failures), 0.0
        finally:
            for proc in [*procs.values(), *([step] if step is not None else [])]:
                _kill(proc)


class DirectBackend:
    """The oracle's backend: ground in Python, run the portfolio, check the plan.

    Anything the direct path does not handle (no search binary, a task over
    the grounding limit, a failed or implausible answer) goes to
    ``fallback``, the unified-planning engine, so the answer never depends on
    this path being complete.
    """

    def __init__(self, fallback: Backend, searches: Sequence[Search] = PORTFOLIO, limit: int = 200_000) -> None:
        self.fallback = fallback
        self.searches = tuple(searches)
        self.limit = limit
        self.bin_dir = search_bin_dir()
        self.fallbacks = 0
        self.wins: dict[str, int] = {}
        self._lock = threading.Lock()
        self._learned: dict[tuple[object, ...], tuple[str, float]] = {}

    def _schedule(self, key: tuple[object, ...]) -> tuple[dict[str, float], dict[str, float]]:
        """Return when each search starts and stops, chosen per model from what was measured on it.

        Calls on one model are alike (states along one plan), so after a
        hard call the search that proved it starts alone, and the others
        join only once this call has run as long as that one did (and none
        is stopped): a 2-core machine then gives the winner a whole core.
        """
        with self._lock:
            won = self._learned.get(key)
        if won is None:
            return dict(DEFAULT_DELAYS), dict(DEFAULT_STOPS)
        name, secs = won
        return {s.name: 0.0 if s.name == name else secs for s in self.searches}, {}

    def _learn(self, key: tuple[object, ...], name: str, secs: float) -> None:
        with self._lock:
            self.wins[name] = self.wins.get(name, 0) + 1
            if secs >= LEARN_AFTER_S:
                if len(self._learned) >= MAX_LEARNED:
                    self._learned.clear()
                self._learned[key] = (name, secs)

    def version(self) -> str:
        def when(s: Search) -> str:
            if s.name in DEFAULT_DELAYS:
                return f" (after {DEFAULT_DELAYS[s.name]:g} s)"
            return f" (for {DEFAULT_STOPS[s.name]:g} s)" if s.name in DEFAULT_STOPS else ""

        names = ", ".join(s.config + when(s) for s in self.searches)
        return f"portfolio {names} (up-symk search binary)"

    bounded = True  # takes a known plan (see oeg_ros.core.answers.Backend)

    def __call__(self, model: Model, state: State, timeout: float, known: Known | None = None) -> PlanResult:
        start = time.monotonic()
        if model.goal <= state:
            return PlanResult(Status.SOLVED, 0, ())
        if self.bin_dir is None:
            return self._fall_back(model, state, timeout, start)
        try:
            task = ground(model, state, self.limit)
        except TooLarge:
            return self._fall_back(model, state, timeout, start)
        if task.unsolvable:
            return PlanResult(Status.UNSOLVABLE)
        pddl = to_pddl(model, state) if any(s.translated for s in self.searches) else None
        key = (model.actions, model.goal)
        t0 = time.monotonic()
        delays, stops = self._schedule(key)
        status, text, why, began = run_portfolio(to_sas(task), pddl, self.searches, timeout, self.bin_dir,
                                                 delays, None if known is None else known[0], stops)
        if status in (Status.SOLVED, Status.UNSOLVABLE):
            self._learn(key, why, time.monotonic() - t0 - began)
        if status is Status.SOLVED:
            plan = parse_plan(text, "search plan")
            check = validate(model, plan, state)
            if not check.valid:
                # The encoding and the model disagree: never answer from it.
                return self._fall_back(model, state, timeout, start)
            return PlanResult(Status.SOLVED, check.cost, plan, message=why)
        if status is Status.UNSOLVABLE and known is not None:
            # Nothing cheaper than the known plan (validated by the caller), so it is optimal.
            check = validate(model, known[1], state)
            if check.valid and check.cost == known[0]:
                return PlanResult(Status.SOLVED, known[0], known[1], message=f"{why} (bound {known[0]})")
            return self._fall_back(model, state, timeout, start)
        if status is Status.UNSOLVABLE:
            return PlanResult(Status.UNSOLVABLE, message=why)
        if status is Status.TIMEOUT:
            return PlanResult(Status.TIMEOUT, message=f"planner portfolio {why}")
        return self._fall_back(model, state, timeout, start)

    def _fall_back(self, model: Model, state: State, timeout: float, start: float) -> PlanResult:
        self.fallbacks += 1
        left = timeout - (time.monotonic() - start)
        if left <= 0:
            return PlanResult(Status.TIMEOUT, message=f"planner timed out after {timeout:g} s")
        return self.fallback(model, state, left)
