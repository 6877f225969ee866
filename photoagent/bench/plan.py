"""What `photoagent bench` runs: the jobs of a suite, one `photoagent run` each.

- `table1` (the default): Table I's tasks over seeds and the eight aesthetic scenarios,
  from data/benchmarks/agent.yaml.
- `photobench`: PhotoBench-Sim's missions (photoagent/bench/missions.py), each written to
  OUT/missions/ as a scene file and its definition, which its job runs and judges.

`--shard K/M` takes every M-th job from the K-th, for spreading a sweep over machines.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from photoagent.errors import InputError

ROOT = Path(__file__).resolve().parents[2]  # the repository: the workers run from it
DEFINITIONS = ROOT / "data" / "benchmarks" / "agent.yaml"
METHODS = ("baseline", "solve", "solve+reflect")
DIRECT_METHODS = ("direct-6dof", "direct-6dof+reflection")  # with an LMM configured
SUITES = ("table1", "photobench")


@dataclass(frozen=True)
class Job:
    kind: str  # "task", "scenario" or "mission"
    name: str  # easy, medium, hard, a scenario's scene, or a mission's id
    scene: str  # a scene name or a scene file
    seed: int
    category: str = ""  # a mission's

    @property
    def key(self) -> str:
        return self.name if self.kind == "mission" else f"{self.name}-s{self.seed:02d}"


def load_definitions(path: Path = DEFINITIONS) -> dict[str, Any]:
    import yaml

    try:
        defs = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: benchmark definitions not found") from None
    for name, task in defs.get("tasks", {}).items():
        for field in ("scene", "checks"):
            if field not in task:
                raise InputError(f"{path}: tasks.{name}: missing field '{field}'")
    return defs


def plan_jobs(defs: dict[str, Any], tasks: list[str], seeds: int, scenarios: bool,
              shard: tuple[int, int] = (0, 1)) -> list[Job]:
    """Table I's jobs: each task over `seeds` seeds, then (with `scenarios`) the scenarios."""
    unknown = [t for t in tasks if t not in defs["tasks"]]
    if unknown:
        raise InputError(f"--tasks: unknown {', '.join(unknown)}; expected some of "
                         f"{', '.join(defs['tasks'])}")
    jobs = [Job("task", t, defs["tasks"][t]["scene"], s) for t in tasks for s in range(seeds)]
    if scenarios:
        jobs += [Job("scenario", s, s, int(defs.get("scenario_seed", 0)))
                 for s in defs["scenarios"]]
    k, m = shard
    return jobs[k::m]


def plan_missions(out: Path, defs: dict[str, Any], count: int | None,
                  shard: tuple[int, int] = (0, 1)) -> list[Job]:
    """PhotoBench-Sim's first `count` missions (all by default) of the definitions `defs`
    at their seed, written to out/missions. A results folder holds one seed's missions:
    out/suite.json records it, and another seed there is an error."""
    import json

    from photoagent.bench.missions import draw_missions, write_mission
    from photoagent.rundir import atomic_write_text

    seed = int(defs["seed"])
    recorded = out / "suite.json"
    if recorded.exists():
        before = json.loads(recorded.read_text()).get("seed")
        if before != seed:
            raise InputError(f"{recorded}: this results folder holds the missions of seed "
                             f"{before}, not {seed}; use another folder for seed {seed}")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(recorded, json.dumps({"suite": "photobench", "seed": seed}) + "\n")
    k, m = shard
    jobs = []
    for mission in draw_missions(defs, count)[k::m]:
        scene_file = write_mission(mission, out / "missions")
        jobs.append(Job("mission", mission.id, str(scene_file.resolve()), 0, mission.category))
    return jobs
