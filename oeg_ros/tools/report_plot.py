"""The figure of ``oeg report``: totals and largest sub-explanation per problem.

Matplotlib with the Agg backend (no display needed). One group of bars per
problem: a colour per strategy, solid for mode ``tie-robust`` and hatched for
mode ``plan``; the paper's MCE and OEG totals are black markers; a run that
did not finish is an ``x`` at the foot of its bar's place.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from oeg_ros.tools.report_tables import Section

COLOURS = {"mce": "#4c72b0", "mme": "#55a868", "oeg": "#dd8452", "oeg-minimal": "#c44e52"}
HATCH = {"tie-robust": "", "plan": "///"}


def plot(path: Path, sections: Sequence[Section], meta: dict[str, object], size: tuple[float, float],
         dpi: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from oeg_ros.tools.report_tables import paper_total

    groups = [(sec, name) for sec in sections for name, _ in sec.problems]
    strategies = list(dict.fromkeys(r.strategy for sec in sections for r in sec.rows)) or list(COLOURS)
    modes = list(dict.fromkeys(r.mode for sec in sections for r in sec.rows)) or list(HATCH)
    slots = [(s, m) for s in strategies for m in modes]
    width = 0.84 / max(1, len(slots))
    by = {(sec.name, r.problem, r.strategy, r.mode): r for sec in sections for r in sec.rows}

    fig, axes = plt.subplots(2, 1, figsize=size, dpi=dpi, sharex=True, layout="constrained")
    panels = (("total", "total features explained"), ("largest", "largest sub-explanation"))
    for ax, (what, ylabel) in zip(axes, panels, strict=True):
        top = 1.0
        for gi, (sec, name) in enumerate(groups):
            for si, (strategy, mode) in enumerate(slots):
                x = gi - 0.42 + width * (si + 0.5)
                r = by.get((sec.name, name, strategy, mode))
                if r is None:
                    continue
                if r.status != "ok":
                    ax.plot(x, 0.15, marker="x", color=COLOURS.get(strategy, "grey"), markersize=6, mew=1.5)
                    continue
                v = getattr(r, what)
                top = max(top, v)
                if v == 0:  # a real zero, not a missing bar
                    ax.plot(x, 0.12, marker="o", mfc="white", color=COLOURS.get(strategy, "grey"), markersize=4)
                    continue
                ax.bar(x, v, width * 0.95, color=COLOURS.get(strategy, "grey"), hatch=HATCH.get(mode, ".."),
                       edgecolor="white" if not HATCH.get(mode) else "black", linewidth=0.4)
            if what == "total":
                for key, marker in (("mce", "D"), ("oeg", "*")):
                    p = paper_total(sec, name, key)
                    xs = [gi - 0.42 + width * (si + 0.5) for si, (s, _) in enumerate(slots) if s == key]
                    if p is not None and xs:
                        top = max(top, p)
                        ax.hlines(p, min(xs) - width / 2, max(xs) + width / 2, colors="black", linewidth=1.5)
                        ax.plot(sum(xs) / len(xs), p, marker=marker, color="black",
                                markersize=8 if marker == "*" else 5)
        if what == "largest" and any(sec.authors_pair for sec in sections):
            ax.axhline(1, color="black", linestyle="--", linewidth=1)
        ax.set_ylabel(ylabel, fontsize=11)
        ax.set_ylim(0, top * 1.15 + 0.5)
        ax.yaxis.get_major_locator().set_params(integer=True)
        ax.grid(axis="y", alpha=0.3)
        ax.set_axisbelow(True)
        for gi in range(1, len(groups)):
            if groups[gi][0] is not groups[gi - 1][0]:
                ax.axvline(gi - 0.5, color="grey", linestyle=":", linewidth=1)
    axes[0].set_title("Total explanation size per problem", fontsize=12, loc="left")
    axes[1].set_title("Largest sub-explanation per problem (the paper: 1 for every OEG part)", fontsize=12,
                      loc="left")
    axes[1].set_xticks(range(len(groups)), [name for _, name in groups], fontsize=11)
    axes[1].set_xlim(-0.6, len(groups) - 0.4)

    handles: list[object] = [Patch(color=COLOURS.get(s, "grey"), label=s) for s in strategies]
    handles += [Patch(facecolor="white", edgecolor="black", hatch=HATCH.get(m, ".."), label=f"mode {m}")
                for m in modes]
    if any(sec.authors_pair for sec in sections):
        handles += [Line2D([], [], color="black", marker="D", markersize=5, label="paper MCE"),
                    Line2D([], [], color="black", marker="*", markersize=8, label="paper OEG"),
                    Line2D([], [], color="black", linestyle="--", label="paper OEG largest part")]
    handles.append(Line2D([], [], color="grey", marker="o", mfc="white", linestyle="", label="zero"))
    handles.append(Line2D([], [], color="grey", marker="x", linestyle="", mew=1.5, label="timeout / error"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 7), fontsize=10, frameon=False)
    fig.suptitle(f"Explanation sizes, ours vs the seed paper — planner {meta['planner']}, "
                 f"timeout {float(meta['timeout']):g} s per run", fontsize=13)  # type: ignore[arg-type]
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
