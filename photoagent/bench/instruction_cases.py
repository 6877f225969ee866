"""The instruction sets' case files (data/benchmarks/instructions*.yaml, issue 21), read
and checked. Apart from the reader's benchmark (instructions.py) so that PhotoBench-Sim's
missions take their phrasings without importing the agent's reasoning."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

KEYS = {"subject", "shot", "phi", "theta", "theta_deg", "place", "placements", "not",
        "distance_m", "fill", "conflicts", "relation", "no_meaning"}


def load_cases(path: Path) -> list[dict[str, Any]]:
    """The cases of `path`, checked: each has a text, a category and known expect keys."""
    data = yaml.safe_load(path.read_text())
    cases = data.get("cases") if isinstance(data, dict) else None
    if not isinstance(cases, list) or not cases:
        raise ValueError(f"{path}: expected a mapping with a non-empty list `cases`")
    for i, case in enumerate(cases):
        if not isinstance(case, dict) or not isinstance(case.get("text"), str) \
                or not isinstance(case.get("category"), str) \
                or not isinstance(case.get("expect"), dict):
            raise ValueError(f"{path}: cases[{i}]: expected text, category and expect")
        unknown = set(case["expect"]) - KEYS
        if unknown:
            raise ValueError(f"{path}: cases[{i}].expect: unknown keys {sorted(unknown)} "
                             f"(known: {', '.join(sorted(KEYS))})")
    return cases
