"""The benchmark's figures (tables.py writes them beside results.md): grouped bars of
success rates with their Wilson intervals, and PhotoBench-Sim's contact sheet of the worst
missions, each its first view beside the photo taken."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

WORST_SHOWN = 12


def bars(path: Path, title: str, groups: dict[str, dict[str, float]], top: float,
          intervals: dict[str, dict[str, tuple[float, float]]] | None = None) -> Path:
    """Grouped bars: one group a key of `groups`, one bar a method; Wilson intervals as
    error bars where given."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(groups)
    methods = list(dict.fromkeys(m for g in groups.values() for m in g))
    width = 0.8 / max(len(methods), 1)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.2 * len(names) * max(len(methods), 1) / 2), 3.6))
    for i, method in enumerate(methods):
        x = np.arange(len(names)) + (i - (len(methods) - 1) / 2) * width
        values = [groups[n].get(method, 0.0) for n in names]
        errors = None
        if intervals:
            lo = [v - intervals[n][method][0] if method in intervals[n] else 0
                  for n, v in zip(names, values, strict=True)]
            hi = [intervals[n][method][1] - v if method in intervals[n] else 0
                  for n, v in zip(names, values, strict=True)]
            errors = [lo, hi]
        ax.bar(x, values, width, label=method, yerr=errors, capsize=2)
    ax.set_xticks(np.arange(len(names)), names, rotation=20)
    ax.set_ylim(0, top * 1.05)
    ax.set_title(title)
    ax.legend(fontsize=7, ncols=min(len(methods), 3))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def worst_missions(pb: dict[str, Any], evals_dir: Path, count: int = WORST_SHOWN
                   ) -> list[str]:
    """The missions solve+reflect did worst on: failed ones first, fewest checks passed,
    then farthest from the placement."""
    scored = []
    for key in pb["missions"]:
        e = json.loads((evals_dir / f"{key}.json").read_text())
        result = e.get("methods", {}).get("solve+reflect")
        if not result or not result["frame"]:
            scored.append((-1.0, 0.0, key))
            continue
        checks = result["checks"]
        passed = sum(checks.values()) / len(checks)
        placement = result["frame"]["placement_error"] or 0.0
        scored.append((passed, -placement, key))
    scored.sort()
    return [k for _, _, k in scored[:count]]


def contact_sheet(out: Path, pb: dict[str, Any], path: Path) -> Path | None:
    """The worst missions: each the first view and the photo taken, with its id,
    instruction and why it failed."""
    import matplotlib

    matplotlib.use("Agg")
    import textwrap

    import matplotlib.pyplot as plt

    from photoagent.images import read_rgb

    keys = worst_missions(pb, out / "evals")
    if not keys:
        return None
    cols = 3
    rows = math.ceil(len(keys) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(cols * 4.2, rows * 2.3), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, key in zip(axes.flat, keys, strict=False):
        run = out / "runs" / key
        try:
            first = run / json.loads((run / "capture" / "capture.json").read_text()
                                     )["frames"][0]["rgb"]
        except (FileNotFoundError, KeyError, IndexError):
            first = run / "missing"
        views = [p for p in (first, run / "execute" / "photo.png") if p.exists()]
        if views:
            images = [read_rgb(p) for p in views]
            h = min(i.shape[0] for i in images)
            ax.imshow(np.concatenate([i[:h] for i in images], axis=1))
        m = pb["missions"][key]
        why = m["reason"].get("solve+reflect") or ""
        ax.set_title("\n".join(textwrap.wrap(f"{key} ({m['category']}): {m['instruction']}",
                                             60)[:2] + textwrap.wrap(why, 60)[:2]), fontsize=6)
    fig.suptitle("PhotoBench-Sim: the worst missions (first view | photo)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
