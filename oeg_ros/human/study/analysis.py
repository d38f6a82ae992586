"""The study's analysis (``oeg study analyze``): per condition, between conditions, a report, a CSV of every answer.

Per participant: the predicted plan is the sequence of actions chosen
("I do not know" leaves a step out of it); its *share* is the share of the
robot's actions that appear in it, as multisets (:func:`oeg_ros.core.prediction.share`,
the paper's measure); *right* is the share of steps whose choice was the
robot's action; *time per step* runs from the step being shown to its
answer. The paper removes plans shorter than 4 steps (``min_steps``), and
an unfinished participant has no workload ratings: both are excluded.

TLX: each item 0..100; the weighted rating is Σ w_i x_i / Σ w_i with the
paper's weights (config.TLX). Between two conditions, Welch's unpaired
t-test (scipy) per item and on the weighted rating, with Cohen's d on the
mean of the two variances, d = (m_a - m_b) / sqrt((s_a² + s_b²) / 2).
Cronbach's α of the items per condition, α = k/(k-1) (1 - Σ s_i² / s_T²)
(sample variances; undefined below two participants or with s_T² = 0).
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from statistics import mean, stdev
from typing import Any

from oeg_ros.core.errors import UsageError
from oeg_ros.core.model import parse_plan
from oeg_ros.core.prediction import share
from oeg_ros.human.study.config import TLX, TLX_ITEMS, TLX_WEIGHTS
from oeg_ros.human.study.store import Answer, Participant, Store

MEASURES = (*TLX_ITEMS, "weighted")


@dataclass(frozen=True)
class Data:
    """A study database, read once."""

    name: str
    plan: tuple[str, ...]
    conditions: tuple[str, ...]
    participants: tuple[Participant, ...]
    answers: tuple[Answer, ...]


def load(db: str | Path) -> Data:
    if not Path(db).is_file():
        raise UsageError(f"no study database {db}")
    store = Store(db)
    try:
        scenario, study = store.get_meta("scenario"), store.get_meta("study")
        if scenario is None or study is None:
            raise UsageError(f"{db} holds no study yet (serve or simulate one first)")
        return Data(str(study["name"]), tuple(scenario["plan"]), tuple(study["conditions"]),
                    tuple(store.participants()), tuple(store.answers()))
    finally:
        store.close()


def weighted(tlx: dict[str, float]) -> float:
    return sum(TLX_WEIGHTS[i] * tlx[i] for i in TLX_ITEMS) / sum(TLX_WEIGHTS.values())


def per_participant(data: Data, min_steps: int = 4) -> list[dict[str, Any]]:
    """One row per participant: condition, kept or why not, measures."""
    robot = parse_plan("\n".join(data.plan), "the study's robot plan")
    rows = []
    for p in data.participants:
        mine = [a for a in data.answers if a.code == p.code]
        chosen = {int(a.item): a.value for a in mine if a.kind == "predict"}
        shown = {int(a.item): a.t for a in mine if a.kind == "shown"}
        asked = {int(a.item): a.t for a in mine if a.kind == "predict"}
        tlx = {a.item: float(a.value) for a in mine if a.kind == "tlx"}
        predicted = [chosen[k] for k in sorted(chosen) if chosen[k] is not None]
        times = [asked[k] - shown[k] for k in asked if k in shown]
        reason = ""
        if p.finished is None or len(tlx) < len(TLX_ITEMS):
            reason = "unfinished"
        elif len(predicted) < min_steps:
            reason = f"plan shorter than {min_steps} steps"
        guess = parse_plan("\n".join(predicted), "a participant's plan") if predicted else ()
        rows.append({
            "code": p.code, "condition": p.condition, "kept": not reason, "excluded": reason,
            "steps_answered": len(chosen), "plan_length": len(predicted),
            "share": share(robot, guess) if chosen else None,
            "right": sum(chosen[k] == data.plan[k] for k in chosen) / len(chosen) if chosen else None,
            "time_per_step": mean(times) if times else None,
            **{i: tlx.get(i) for i in TLX_ITEMS},
            "weighted": weighted(tlx) if len(tlx) == len(TLX_ITEMS) else None,
        })
    return rows


def _spread(values: Sequence[float]) -> dict[str, Any]:
    return {"n": len(values), "mean": mean(values) if values else None,
            "sd": stdev(values) if len(values) > 1 else None}


def cronbach_alpha(matrix: Sequence[Sequence[float]]) -> float | None:
    """α of a participants × items matrix (None when undefined)."""
    if len(matrix) < 2 or len(matrix[0]) < 2:
        return None
    k = len(matrix[0])
    items = [stdev([row[j] for row in matrix]) ** 2 for j in range(k)]
    total = stdev([sum(row) for row in matrix]) ** 2
    if total == 0:
        return None
    return k / (k - 1) * (1 - sum(items) / total)


def summarize(data: Data, min_steps: int = 4) -> dict[str, dict[str, Any]]:
    """Per condition: counts, each measure's mean and spread, α."""
    rows = per_participant(data, min_steps)
    out = {}
    for cond in data.conditions:
        mine = [r for r in rows if r["condition"] == cond]
        kept = [r for r in mine if r["kept"]]
        summary: dict[str, Any] = {
            "joined": len(mine), "kept": len(kept),
            "excluded": {reason: sum(r["excluded"] == reason for r in mine) for reason in
                         sorted({r["excluded"] for r in mine if r["excluded"]})},
            "alpha": cronbach_alpha([[r[i] for i in TLX_ITEMS] for r in kept]),
        }
        for m in (*MEASURES, "share", "right", "time_per_step"):
            summary[m] = _spread([r[m] for r in kept if r[m] is not None])
        out[cond] = summary
    return out


def welch(a: Sequence[float], b: Sequence[float]) -> dict[str, float | None]:
    """Welch's t-test of a against b, its degrees of freedom, p, and Cohen's d (None where undefined)."""
    from scipy import stats

    if len(a) < 2 or len(b) < 2:
        return {"t": None, "df": None, "p": None, "d": None}
    va, vb = stdev(a) ** 2, stdev(b) ** 2
    if va + vb == 0:
        return {"t": None, "df": None, "p": None, "d": None}
    with warnings.catch_warnings():  # nearly equal samples: scipy warns, the figures stand as computed
        warnings.simplefilter("ignore", RuntimeWarning)
        res = stats.ttest_ind(a, b, equal_var=False)
    se = (va / len(a), vb / len(b))
    df = (se[0] + se[1]) ** 2 / (se[0] ** 2 / (len(a) - 1) + se[1] ** 2 / (len(b) - 1))
    return {"t": float(res.statistic), "df": df, "p": float(res.pvalue),
            "d": (mean(a) - mean(b)) / math.sqrt((va + vb) / 2)}


def compare(data: Data, min_steps: int = 4) -> list[dict[str, Any]]:
    """Every pair of conditions, every TLX item, the weighted rating and the prediction share."""
    rows = [r for r in per_participant(data, min_steps) if r["kept"]]
    out = []
    for a, b in combinations(data.conditions, 2):
        for m in (*MEASURES, "share"):
            xa = [r[m] for r in rows if r["condition"] == a and r[m] is not None]
            xb = [r[m] for r in rows if r["condition"] == b and r[m] is not None]
            out.append({"a": a, "b": b, "measure": m, **welch(xa, xb)})
    return out


def answers_csv(data: Data, path: Path) -> int:
    """Write every answer, one row each, in the order given; return how many."""
    conditions = {p.code: p.condition for p in data.participants}
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["code", "condition", "kind", "item", "value", "t"])
        for a in data.answers:
            value = a.value if isinstance(a.value, str) else json.dumps(a.value)
            w.writerow([a.code, conditions.get(a.code, ""), a.kind, a.item, value, f"{a.t:.3f}"])
    return len(data.answers)


def _f(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def report(data: Data, out: Path, min_steps: int = 4) -> Path:
    """Write report.md, answers.csv and the plots into ``out``; return the report's path."""
    from oeg_ros.human.study.plots import plot_share, plot_tlx

    out.mkdir(parents=True, exist_ok=True)
    summary, tests = summarize(data, min_steps), compare(data, min_steps)
    n = answers_csv(data, out / "answers.csv")
    plot_tlx(summary, out / "tlx.png")
    plot_share(per_participant(data, min_steps), data.conditions, out / "share.png")
    names = {t[0]: t[1] for t in TLX}
    lines = [f"# Study {data.name}: results", "",
             f"{len(data.participants)} participants joined; {n} answers ([answers.csv](answers.csv)). "
             f"Kept: finished, with a predicted plan of at least {min_steps} steps. Robot plan: "
             f"{len(data.plan)} steps.", "",
             "| condition | joined | kept | excluded | share | right | time/step s | weighted TLX | α |",
             "|---|---|---|---|---|---|---|---|---|"]
    for cond, s in summary.items():
        excl = ", ".join(f"{k}: {v}" for k, v in s["excluded"].items()) or "-"
        lines.append(f"| {cond} | {s['joined']} | {s['kept']} | {excl} | {_f(s['share']['mean'], 3)} ± "
                     f"{_f(s['share']['sd'], 3)} | {_f(s['right']['mean'], 3)} | {_f(s['time_per_step']['mean'], 1)} "
                     f"| {_f(s['weighted']['mean'])} ± {_f(s['weighted']['sd'])} | {_f(s['alpha'])} |")
    lines += ["", "*share*: of the robot's actions, the share that appear in the participant's predicted plan "
              "(the paper: OEG 0.783, MCE 0.753); *right*: steps predicted right; ± one standard deviation.", "",
              "## NASA-TLX by condition (mean ± sd, 0-100)", "", "![TLX items](tlx.png) ![prediction share](share.png)",
              "", "| item | weight | " + " | ".join(summary) + " |", "|---|---|" + "---|" * len(summary)]
    for m in MEASURES:
        cells = [f"{_f(s[m]['mean'], 1)} ± {_f(s[m]['sd'], 1)}" for s in summary.values()]
        lines.append(f"| {names.get(m, 'weighted rating')} | {TLX_WEIGHTS.get(m, '-')} | " + " | ".join(cells) + " |")
    measures = (*MEASURES, "share")
    lines += ["", "## Between conditions (Welch's t-test: t, p; Cohen's d)", "",
              "| conditions | " + " | ".join(names.get(m, m) for m in measures) + " |",
              "|---|" + "---|" * len(measures)]
    for a, b in combinations(data.conditions, 2):
        pair = {t["measure"]: t for t in tests if (t["a"], t["b"]) == (a, b)}
        lines.append(f"| {a} vs {b} | " + " | ".join(
            "-" if pair[m]["t"] is None else f"t={_f(pair[m]['t'])}, p={_f(pair[m]['p'], 3)}, d={_f(pair[m]['d'])}"
            for m in measures) + " |")
    lines += ["", "A dash: undefined (fewer than two kept participants on a side, or no variance at all).", "",
              "## Comments", ""]
    conditions = {p.code: p.condition for p in data.participants}
    said: dict[tuple[str, str], int] = {}
    for ans in data.answers:
        if ans.kind == "comment" and str(ans.value).strip():
            key = (conditions[ans.code], " ".join(str(ans.value).split()))
            said[key] = said.get(key, 0) + 1
    lines += [f"- {cond}: {text}" + (f" (×{n})" if n > 1 else "") for (cond, text), n in sorted(said.items())]
    lines += [] if said else ["(none)"]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
