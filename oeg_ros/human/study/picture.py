"""A picture of the problem for the study's introduction: places and their links, objects, goals (graphviz).

Drawn from the PDDL problem, server-side, once per study: ``dot`` turns a
graph into an SVG that the page shows as it is (no script, no fonts from
the internet). What a "place" is comes from the study file (``picture:
{places: TYPE, links: [PRED], attach: [PRED]}``); without it, the type
with the most static facts between two of its objects is taken as the
places, those facts as the links, and every other fact between an object
and a place attaches that object to the place.
"""

from __future__ import annotations

import shutil
import subprocess
from collections import Counter
from collections.abc import Mapping
from typing import Any

from oeg_ros.core.errors import UsageError
from oeg_ros.core.model import Atom, Model, atom_text

BR = "\\l"  # graphviz: end a left-aligned line
ATTACHED_MAX = 3  # an object linked to more places than this is listed ("visible from ...") instead of drawn


def _quote(text: str) -> str:
    # Backslashes are left alone: the labels' line breaks (\n, \l) are graphviz escapes; PDDL names have none.
    return '"' + text.replace('"', '\\"') + '"'


def _static(model: Model) -> set[str]:
    changed = {at[0] for a in model.actions for at in a.add | a.delete}
    return {p for p, _ in model.predicates} - changed


def _places(model: Model, types: Mapping[str, str]) -> str | None:
    static = _static(model)
    counts: Counter[str] = Counter()
    for at in model.init:
        if at[0] in static:
            tys = [types.get(x) for x in at[1:]]
            for t in set(tys):
                if t is not None and tys.count(t) >= 2:
                    counts[t] += 1
    return counts.most_common(1)[0][0] if counts else None


def to_dot(model: Model, options: Mapping[str, Any] | None = None) -> str:
    """Return the graphviz source of ``model``'s problem."""
    opts = dict(options or {})
    types = dict(model.objects)
    place_type = opts.get("places") or _places(model, types)
    places = sorted(o for o, t in model.objects if t == place_type)
    links = set(opts.get("links") or ())
    attach = set(opts.get("attach") or ())
    goal_args = {x for at in model.goal for x in at[1:]}
    labels: dict[str, list[str]] = {p: [] for p in places}
    edges: dict[tuple[str, str], set[str]] = {}
    attached: dict[str, list[tuple[str, str]]] = {}
    others: list[Atom] = []
    for at in sorted(model.init):
        args = at[1:]
        at_places = [x for x in args if x in labels]
        rest = [x for x in args if x not in labels]
        if len(at_places) >= 2 and (at[0] in links or not links):
            a, b = sorted(at_places[:2])
            edges.setdefault((a, b), set()).add(at[0] + (f" {' '.join(rest)}" if rest else ""))
        elif len(at_places) == 1 and not rest:
            labels[at_places[0]].append(at[0])
        elif len(at_places) == 1 and len(rest) == 1 and (at[0] in attach or not attach):
            attached.setdefault(rest[0], []).append((at[0], at_places[0]))
        elif not at_places:
            others.append(at)
    lines = ["graph problem {", '  graph [rankdir=LR, fontname="DejaVu Sans", fontsize=11];',
             '  node [fontname="DejaVu Sans", fontsize=10]; edge [fontname="DejaVu Sans", fontsize=8];']
    for p in places:
        label = "\\n".join([p, *labels[p]])
        bold = ", penwidth=2.5" if p in goal_args else ""
        style = 'shape=ellipse, style=filled, fillcolor="#e3f2fd"'
        lines.append(f"  {_quote(p)} [{style}, label={_quote(label)}{bold}];")
    for (a, b), preds in sorted(edges.items()):
        lines.append(f"  {_quote(a)} -- {_quote(b)} [label={_quote(', '.join(sorted(preds)))}];")
    listed: list[str] = []
    for obj, where in sorted(attached.items()):
        if len(where) > ATTACHED_MAX:
            by: dict[str, list[str]] = {}
            for pred, p in where:
                by.setdefault(pred, []).append(p)
            listed.extend(f"{obj}: {pred} {', '.join(ps)}" for pred, ps in sorted(by.items()))
            continue
        label = f"{obj} ({types.get(obj, '')})"
        lines.append(f"  {_quote(obj)} [shape=box, style=rounded, label={_quote(label)}];")
        for pred, p in where:
            lines.append(f"  {_quote(obj)} -- {_quote(p)} [style=dashed, label={_quote(pred)}];")
    listed.extend(atom_text(at) for at in others)
    if listed:
        text = BR.join(listed) + BR
        lines.append(f"  facts [shape=note, label={_quote('Also true at the start:' + BR + text)}];")
    goals = BR.join(atom_text(at) for at in sorted(model.goal)) + BR
    lines.append(f"  goals [shape=note, style=filled, fillcolor=\"#fff8e1\", label={_quote('Goals:' + BR + goals)}];")
    lines.append("}")
    return "\n".join(lines)


def to_svg(model: Model, options: Mapping[str, Any] | None = None, timeout: float = 60.0) -> str:
    """Return the picture as SVG text; UsageError when graphviz's ``dot`` is missing or fails."""
    dot = shutil.which("dot")
    if dot is None:
        raise UsageError("the study's picture needs graphviz (apt-get install graphviz): no `dot` on the PATH")
    try:
        out = subprocess.run([dot, "-Tsvg"], input=to_dot(model, options), capture_output=True, text=True,
                             timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise UsageError(f"graphviz took more than {timeout:g} s to draw the problem") from None
    if out.returncode != 0:
        raise UsageError(f"graphviz could not draw the problem: {out.stderr.strip()[:300]}")
    svg = out.stdout
    return svg[svg.find("<svg"):] if "<svg" in svg else svg
