"""CI's check of a PhotoBench-Sim smoke run (make bench-smoke): every planned mission was
run and judged, its methods' checks and the oracle's included. A mission the agent fails
is a figure, not an error; a mission the judge could not judge is an error.

    python -m photoagent.bench.smoke OUT
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def unjudged(out: Path) -> list[str]:
    """The missions of out/missions without a judgement of every method: why, each."""
    problems = []
    for mission in sorted((out / "missions").glob("*.json")):
        key = mission.stem
        try:
            record = json.loads((out / "evals" / f"{key}.json").read_text())
        except FileNotFoundError:
            problems.append(f"{key}: no evaluation")
            continue
        if str(record.get("error", "")).startswith("judge:"):
            problems.append(f"{key}: the judge failed: {record['error'][-300:]}")
        elif "oracle" not in record.get("methods", {}):
            problems.append(f"{key}: not judged ({record.get('reason', 'no reason')})")
    return problems


def main(out: Path) -> int:
    results = json.loads((out / "results.json").read_text())["suites"]["photobench"]
    problems = unjudged(out)
    for p in problems:
        print(p)
    rates = ", ".join(f"{m} {r['successes']}/{r['n']}" for m, r in results["methods"].items())
    print(f"photobench smoke: {results['missions_run']} missions judged ({rates}); "
          f"{len(problems)} problems")
    return 1 if problems or not results["missions_run"] else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
