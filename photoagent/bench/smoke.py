"""CI's check of a PhotoBench-Sim smoke run (make bench-smoke): every planned mission was
run and judged, oracle-reach's included; oracle-reach meets as many missions as the
committed count says (another count means the benchmark, the judge or the robot's reach
changed, and the count must be updated with the reason); and solve+reflect meets at
least the committed floor, the last measured smoke success minus one mission. A mission
the agent fails is a figure; too few successes is a regression, and fails CI.

    python -m photoagent.bench.smoke OUT [--expect data/benchmarks/smoke.yaml]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import yaml

from photoagent.bench.plan import ROOT
from photoagent.errors import InputError

EXPECTED = ROOT / "data" / "benchmarks" / "smoke.yaml"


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
        if "judge_error" in record:
            problems.append(f"{key}: the judge failed: {record['judge_error'][-300:]}")
        elif "oracle-reach" not in record.get("methods", {}):
            problems.append(f"{key}: not judged ({record.get('reason', 'no reason')})")
    return problems


def load_expected(path: Path = EXPECTED) -> dict[str, Any]:
    try:
        expected = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: the smoke check's committed figures are missing") from None
    for field in ("seed", "missions", "oracle_reach", "solve_reflect_floor"):
        if not isinstance(expected.get(field), int):
            raise InputError(f"{path}: field '{field}' must be an integer")
    return expected


def regressions(results: dict[str, Any], expected: dict[str, Any]) -> list[str]:
    """How a smoke run's results (suites.photobench) differ from the committed figures:
    its seed and mission count, oracle-reach's count, solve+reflect under the floor."""
    problems = []
    if results["seed"] != expected["seed"] or results["missions_run"] != expected["missions"]:
        problems.append(f"the smoke run judged {results['missions_run']} missions of seed "
                        f"{results['seed']}; expected {expected['missions']} of seed "
                        f"{expected['seed']}")
    feasible, reached = (results["feasibility"][k] for k in ("feasible", "oracle_reach"))
    if reached != expected["oracle_reach"]:
        problems.append(f"oracle-reach met {reached} missions; the committed count is "
                        f"{expected['oracle_reach']}: the benchmark, the judge or the robot's "
                        "reach changed; update data/benchmarks/smoke.yaml and say why")
    met = agent_successes(results)
    if met < expected["solve_reflect_floor"]:
        problems.append(f"solve+reflect met {met} of the {feasible} feasible missions, below "
                        f"the floor of {expected['solve_reflect_floor']}: a regression")
    return problems


def agent_successes(results: dict[str, Any]) -> int:
    """The feasible missions (moods included) solve+reflect met."""
    return sum(1 for m in results["missions"].values()
               if m["feasible"] and m["success"].get("solve+reflect"))


def main(out: Path, expected_path: Path = EXPECTED) -> int:
    results = json.loads((out / "results.json").read_text())["suites"]["photobench"]
    problems = unjudged(out) + regressions(results, load_expected(expected_path))
    for p in problems:
        print(p)
    rates = ", ".join(f"{m} {r['successes']}/{r['n']}" for m, r in results["methods"].items())
    print(f"photobench smoke: {results['missions_run']} missions judged, oracle-reach "
          f"{results['feasibility']['oracle_reach']}, solve+reflect {agent_successes(results)} "
          f"on the feasible ones; headline {rates}; {len(problems)} problems")
    return 1 if problems or not results["missions_run"] else 0


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(description="CI's check of a PhotoBench-Sim smoke run")
    parser.add_argument("out", type=Path)
    parser.add_argument("--expect", type=Path, default=EXPECTED)
    args = parser.parse_args()
    sys.exit(main(args.out, args.expect))
