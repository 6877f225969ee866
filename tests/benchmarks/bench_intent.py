"""parse-intent + solve on the sim scenes: how many of the instructions' ground-truth
checks the solved pose meets (tests/instruction_cases.py), against the baseline of the
robot's first view (the photo taken without reasoning, Sec. IV-B) judged by the same
checks in the same run; the stage times; how often the arm needed an alternative.

    python tests/benchmarks/bench_intent.py [--sheet PNG]

--sheet writes a contact sheet of the true scene at every solved pose.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: tests.*

from photoagent.rundir import RunSpec  # noqa: E402
from photoagent.sim.evaluate import check  # noqa: E402
from tests.conftest import detected_run, worker_pool  # noqa: E402
from tests.instruction_cases import CASES, solve_case  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sheet", type=Path, help="contact sheet of the solved views")
    args = parser.parse_args()
    scenes = sorted({scene for scene, _, _ in CASES})
    with tempfile.TemporaryDirectory() as tmp, worker_pool() as pool:
        root = Path(tmp)
        list(pool.map(detected_run, [root / s for s in scenes],
                      [RunSpec(scene=s) for s in scenes]))
        runs = [root / f"case{i:02d}" for i in range(len(CASES))]
        results = list(pool.map(solve_case, [root / s for s, _, _ in CASES], runs,
                                [text for _, text, _ in CASES]))
        if args.sheet:
            write_sheet(args.sheet, runs, results)
    met = {"asked": np.zeros(3, int), "visible": np.zeros(3, int)}  # ours, baseline, total
    print(f"{'scene':20s} {'instruction':62s} ours base")
    for (scene, text, checks), result in zip(CASES, results, strict=True):
        for kind, label, *region in [("visible", checks[0][1]), *checks]:
            mine = check(kind, result["solved"]["objects"][label], *region)
            first = check(kind, result["reference"]["objects"][label], *region)
            met["visible" if kind == "visible" else "asked"] += [mine, first, 1]
            print(f"{scene:20s} {text[:62]:62s} {'yes' if mine else 'NO':4s} "
                  f"{'yes' if first else 'no'}   {kind} {label}")
    seconds = {k: np.array([r["seconds"][k] for r in results]) for k in ("parse-intent", "solve")}
    moved = sum(r["reachability"]["change"] != "as solved" for r in results)
    for name, (ours, base, total) in met.items():
        print(f"\n{name} checks met: ours {ours}/{total}, first view (baseline) {base}/{total}"
              f" ({ours / max(base, 1):.1f}x)", end="")
    print()
    for stage, s in seconds.items():
        print(f"{stage}: mean {s.mean():.2f} s, max {s.max():.2f} s per instruction")
    print(f"out of reach as solved (an alternative was used): {moved}/{len(results)}")


def write_sheet(path: Path, runs: list[Path], results: list[dict]) -> None:
    from photoagent.artifacts import CaptureArtifact
    from photoagent.geometry import Intrinsics
    from photoagent.images import write_rgb
    from photoagent.report import contact_sheet
    from photoagent.rundir import load_artifact
    from photoagent.sim.scene import load_scene
    from photoagent.sim.world import SimWorld

    tiles = []
    for (scene, text, _), run, result in zip(CASES, runs, results, strict=True):
        capture = load_artifact(run, CaptureArtifact)
        with SimWorld(load_scene(scene)) as world:
            image = world.render(np.array(result["T_star"]),
                                 Intrinsics.from_json(capture.intrinsics.model_dump()))
        tiles.append((text if len(text) <= 42 else text[:40] + "..", image.rgb))
    write_rgb(path, contact_sheet(tiles, columns=4, tile_width=320))
    print(f"sheet: {path}")


if __name__ == "__main__":
    main()
