"""``oeg demo --timeline FILE.png``: where the robot stood still, drawn from the nodes' event logs.

One row per step (a replan's steps get rows of their own, labelled with the
plan's number), time on the x axis from the first plan's publication: a red
bar while the step was announced and waited for its clearance, a green bar
while it ran, a dot at its clearance (a star when an explanation came with
it). The top row shows when the explainer's
scan worked, dark where planner calls ran, so a wait lines up with the work
it waited for. Matplotlib with the Agg backend (no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from oeg_ros.protocol.timing import StepClock, Timing

WAIT, RUN, CLEAR, WORK, CALLS, EXPLAINED = "#d62728", "#2ca02c", "#1f77b4", "#c7c7c7", "#7f7f7f", "#ff7f0e"


def rows(events: Sequence[dict[str, Any]]) -> list[tuple[str, dict[str, float]]]:
    """Return (label, {event: time}) per step in execution order, from the executor's events.

    ``explained`` is set (to the time of the explanation) on steps the explainer explained.
    """
    plans: list[str] = []
    steps: dict[tuple[str, int], dict[str, float]] = {}
    for e in events:
        if e.get("node") != "executor":
            continue
        if e["event"] == "plan":
            plans.append(e["plan_id"])
        elif "index" in e:
            steps.setdefault((e["plan_id"], e["index"]), {}).setdefault(e["event"], e["t"])
    for e in events:
        if e.get("node") == "explainer" and e["event"] == "cleared" and e.get("explained"):
            key = (e.get("plan_id", ""), e.get("index", -1))
            if key in steps:
                steps[key]["explained"] = e["t"]
    out = []
    for (plan_id, index), times in steps.items():
        n = plans.index(plan_id) + 1 if plan_id in plans else 0
        label = f"step {index}" if len(plans) <= 1 else f"plan {n} step {index}"
        out.append((label, times))
    return out


def breakdown(events: Sequence[dict[str, Any]]) -> str:
    """Return where the first clearance's time went and how long the robot waited after step 0.

    The explainer's work before step 0's clearance is what the first
    clearance cannot avoid (the work due before step 0); the rest is start-up
    and messaging. A wait after step 0 is the robot standing still mid-plan.
    """
    plans = [e for e in events if e.get("node") == "executor" and e["event"] == "plan"]
    if not plans:
        return "breakdown: no plan was published"
    first = plans[0]["plan_id"]
    waits = {}  # (plan, step) -> seconds from its first announcement to its start
    for label, times in rows(events):
        if {"announced", "started"} <= times.keys():
            waits[label] = times["started"] - times["announced"]
    step0 = [e["t"] for e in events if e.get("node") == "executor" and e.get("plan_id") == first
             and e.get("index") == 0 and e["event"] == "started"]
    cleared = [e["t"] for e in events if e.get("node") == "explainer" and e["event"] == "cleared"
               and e.get("plan_id") == first and e.get("index") == 0]
    until = cleared[0] if cleared else (step0[0] if step0 else float("inf"))
    work = [e for e in events if e.get("node") == "explainer" and e["event"] == "work" and e["t"] < until]
    busy = sum(min(e["t1"], until) - e["t"] for e in work)
    calls = sum(e.get("planner_calls", 0) for e in work)
    first_label = next(iter(waits), None)
    later = [w for label, w in waits.items() if label != first_label]
    return (f"breakdown: explainer work before step 0's clearance {busy:.2f} s ({calls} planner calls); "
            f"waited after step 0 {sum(later):.2f} s (longest {max(later, default=0.0):.2f} s)")


def draw(path: Path, events: Sequence[dict[str, Any]], title: str = "") -> Timing:
    """Draw the timeline of one run into ``path`` (PNG); return the run's figures."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    timing = StepClock.from_events(events).figures()
    starts = [e["t"] for e in events if e.get("node") == "executor" and e["event"] == "plan"]
    t0 = starts[0] if starts else min((e["t"] for e in events), default=0.0)
    steps = rows(events)
    work = [e for e in events if e.get("node") == "explainer" and e["event"] == "work" and "t1" in e]
    height = 1.2 + 0.22 * (len(steps) + 1)
    fig, ax = plt.subplots(figsize=(12, height), dpi=110, layout="constrained")
    labels = ["explainer"] + [label for label, _ in steps]
    for w in work:
        colour = CALLS if w.get("planner_calls") else WORK
        ax.barh(0, w["t1"] - w["t"], left=w["t"] - t0, height=0.6, color=colour, linewidth=0)
    for y, (_, times) in enumerate(steps, start=1):
        announced = times.get("announced")
        started = times.get("started")
        end = times.get("finished", times.get("failed"))
        if announced is not None and started is not None:
            ax.barh(y, started - announced, left=announced - t0, height=0.6, color=WAIT, linewidth=0)
        if started is not None and end is not None:
            ax.barh(y, max(end - started, 0.02), left=started - t0, height=0.6, color=RUN, linewidth=0)
        if "cleared" in times:
            ax.plot(times["cleared"] - t0, y, "o", color=CLEAR, markersize=3)
        if "explained" in times:
            ax.plot(times["explained"] - t0, y, "*", color=EXPLAINED, markersize=9)
    for s in starts[1:]:
        ax.axvline(s - t0, color="black", linewidth=0.8, linestyle="--")
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(left=0)
    ax.set_xlabel("seconds since the plan was published")
    ax.grid(axis="x", alpha=0.3)
    ax.set_title(title + ("\n" if title else "") + timing.line(), fontsize=9)
    ax.legend(handles=[Patch(color=WAIT, label="announced, waiting for clearance"),
                       Patch(color=RUN, label="running"),
                       Patch(color=CALLS, label="explainer: scan with planner calls"),
                       Patch(color=WORK, label="explainer: scan, no planner call"),
                       plt.Line2D([], [], marker="o", linestyle="", color=CLEAR, label="cleared"),
                       plt.Line2D([], [], marker="*", linestyle="", color=EXPLAINED, markersize=9,
                                  label="explained, then cleared")],
              fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path)
    plt.close(fig)
    return timing
