"""The study's figures (matplotlib): TLX items and prediction share by condition, as in the paper; memory sweep."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from oeg_ros.human.study.config import TLX

PAPER_SHARE = {"oeg": 0.783, "mce": 0.753}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def plot_tlx(summary: dict[str, dict[str, Any]], path: Path) -> None:
    """Grouped bars: each TLX item and the weighted rating, one bar per condition, ± one sd."""
    plt = _pyplot()
    measures = [(t[0], t[1]) for t in TLX] + [("weighted", "Weighted")]
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.8 / max(1, len(summary))
    for i, (cond, s) in enumerate(summary.items()):
        xs = [j + i * width for j in range(len(measures))]
        ys = [s[m]["mean"] or 0.0 for m, _ in measures]
        err = [s[m]["sd"] or 0.0 for m, _ in measures]
        ax.bar(xs, ys, width, yerr=err, capsize=3, label=f"{cond} (n={s['kept']})")
    ax.set_xticks([j + width * (len(summary) - 1) / 2 for j in range(len(measures))], [n for _, n in measures])
    ax.set_ylim(0, 100)
    ax.set_ylabel("rating (0-100)")
    ax.set_title("NASA-TLX by condition")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_share(rows: Sequence[dict[str, Any]], conditions: Sequence[str], path: Path) -> None:
    """Each kept participant's prediction share by condition (points), the condition's mean, the paper's figure."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5, 4))
    for i, cond in enumerate(conditions):
        ys = [r["share"] for r in rows if r["condition"] == cond and r["kept"] and r["share"] is not None]
        if ys:
            ax.scatter([i + (j % 7 - 3) * 0.03 for j in range(len(ys))], ys, s=14, alpha=0.6)
            ax.hlines(sum(ys) / len(ys), i - 0.3, i + 0.3, colors="black")
        if cond in PAPER_SHARE:
            ax.hlines(PAPER_SHARE[cond], i - 0.3, i + 0.3, colors="red", linestyles="dashed")
    ax.set_xticks(range(len(conditions)), list(conditions))
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("share of the robot's actions predicted")
    ax.set_title("Prediction share (black: mean; red: the paper)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_memory(curves: dict[str, dict[str, dict[int, float]]], path: Path, keep: int | None) -> None:
    """One panel per scenario: each condition's mean prediction share against the message memory M."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(curves), figsize=(5 * len(curves), 4), squeeze=False)
    for ax, (scenario, by_cond) in zip(axes[0], curves.items()):
        for cond, points in by_cond.items():
            ms = sorted(points)
            ax.plot(ms, [points[m] for m in ms], marker="o", label=cond)
        ax.set_xlabel("changes remembered per message (M)")
        ax.set_ylabel("prediction share")
        ax.set_ylim(0, 1.05)
        ax.set_title(scenario)
        ax.legend()
    kept = "all changes" if keep is None else f"the last {keep} changes"
    fig.suptitle(f"Simulated participants with bounded memory (keeping {kept})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
