"""One PhotoBench-Sim mission's agent stages on one core: wall time and seconds per stage,
mean over the smoke missions (the first 12 of seed 0), at the shipped configuration.

Each mission is a `photoagent run` in a fresh process with OMP_NUM_THREADS=1 (one core),
as a bench worker runs it; the judge is not timed. `--baseline REPO` runs the same
missions from another checkout first (e.g. a worktree of an older commit, its kernel
built), so the ratio is measured in the same sitting. `--profile` also writes a cProfile
of the first mission's run and prints the functions that took longest (cumulative time,
the stages' own code), the table the README's benchmark section keeps.

    python tests/benchmarks/bench_mission.py [--missions 12] [--config configs/quick.yaml]
        [--baseline /path/to/old/checkout] [--profile]
Targets (issue 40): <= 20 s a mission, execute <= 3 s.
"""

from __future__ import annotations

import argparse
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from photoagent.bench.missions import draw_missions, load_suite, write_mission  # noqa: E402

STAGES = ("capture", "reconstruct", "detect", "parse-intent", "solve", "reflect", "execute")
FILES = {"capture": "capture/capture.json", "reconstruct": "reconstruct/reconstruct.json",
         "detect": "detect/detections.json", "parse-intent": "parse-intent/intent.json",
         "solve": "solve/solve.json", "reflect": "reflect/reflect.json",
         "execute": "execute/execute.json"}


def run_missions(repo: Path, missions: list, folder: Path, config: Path | None,
                 profile: bool) -> list[dict[str, float]]:
    """Each mission run from `repo`'s code: {stage: seconds, "wall": s, "exit": code}."""
    timings = []
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(repo)}
    for i, mission in enumerate(missions):
        scene = write_mission(mission, folder / "missions")
        run = folder / "runs" / mission.id
        python = [sys.executable]
        if profile and i == 0:
            python += ["-m", "cProfile", "-o", str(folder / "mission.prof")]
        command = [*python, "-m", "stages.cli", "run", str(run), "--scene", str(scene),
                   "--instruction", mission.instruction,
                   *(["--config", str(config)] if config else [])]
        started = time.perf_counter()
        done = subprocess.run(command, cwd=repo, env=env, capture_output=True, text=True,
                              check=False)
        row: dict[str, float] = {"wall": time.perf_counter() - started,
                                 "exit": done.returncode}
        for stage, file in FILES.items():
            try:
                row[stage] = json.loads((run / file).read_text())["seconds"]
            except (FileNotFoundError, KeyError):
                pass
        timings.append(row)
        print(f"  {mission.id}: {row['wall']:.1f} s (exit {done.returncode})", flush=True)
    return timings


def mean_row(timings: list[dict[str, float]]) -> dict[str, float]:
    keys = ["wall", *STAGES]
    return {k: sum(t[k] for t in timings if k in t) / max(1, sum(k in t for t in timings))
            for k in keys}


def print_profile(path: Path, top: int = 15) -> None:
    stats = pstats.Stats(str(path))
    rows = [(ct, f"{Path(file).parent.name}/{Path(file).stem}.{name}")
            for (file, line, name), (_, _, _, ct, _) in stats.stats.items()
            if ("/photoagent/" in file or "/stages/" in file) and "cli.py" not in file
            and "registry.py" not in file and "guard.py" not in file and name != "<lambda>"]
    print(f"\nprofile of the first mission ({path}): cumulative seconds, cProfile's")
    print("| function | s |\n| --- | --- |")
    for seconds, name in sorted(rows, reverse=True)[:top]:
        print(f"| {name} | {seconds:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--missions", type=int, default=None, help="default: the smoke 12")
    parser.add_argument("--config", type=Path, default=None)
    parser.add_argument("--baseline", type=Path, default=None)
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    suite = load_suite()
    missions = draw_missions(suite, args.missions or int(suite["smoke"]))
    config = args.config.resolve() if args.config else None
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, repo in (("baseline", args.baseline), ("this checkout", ROOT)):
            if repo is None:
                continue
            print(f"{name} ({repo}): {len(missions)} missions", flush=True)
            folder = Path(tmp) / name.replace(" ", "_")
            results[name] = mean_row(run_missions(repo.resolve(), missions, folder, config,
                                                  args.profile and name != "baseline"))
            if args.profile and name != "baseline":
                print_profile(folder / "mission.prof")
    print(f"\nmean seconds over {len(missions)} missions, one core"
          f"{f', {config.name}' if config else ', shipped configuration'}")
    print("| stage | " + " | ".join(results) + " |")
    print("| --- |" + " --- |" * len(results))
    for key in ("wall", *STAGES):
        print(f"| {key} | " + " | ".join(f"{r[key]:.2f}" for r in results.values()) + " |")
    if len(results) == 2:
        base, now = results.values()
        print(f"\nwall: {base['wall'] / now['wall']:.2f}x the baseline's speed; execute "
              f"{base['execute'] / max(now['execute'], 1e-9):.2f}x")


if __name__ == "__main__":
    main()
