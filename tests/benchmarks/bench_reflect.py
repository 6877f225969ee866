"""reflect with the offline critic on sim scenes: the time a run takes (target <= 5 s on
this CPU) and the share spent rendering, and the ground truth of the anchor (robodog: the
box's contents) at solve's pose (the baseline, measured in the same run) and at
reflect's: how much of it is hidden, how far its centre is from the target, how far the
placed objects are from their regions, how much of the frame it fills.

    python tests/benchmarks/bench_reflect.py
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repo root: tests.*

from photoagent.artifacts import DetectionsArtifact, IntentArtifact  # noqa: E402
from photoagent.rundir import RunSpec, load_artifact  # noqa: E402
from tests.conftest import detected_run, worker_pool  # noqa: E402
from tests.test_reflect import occluded_teddy, solve_then_reflect  # noqa: E402

# (scene, instruction, g edits: None keeps the planner's answer). robodog's anchor is the
# box; what the instruction wants seen is its contents, which the truth knows by label.
TRUTH_LABEL = {"robodog_factory": "contents"}
CASES = [
    ("occluded", "A three-quarter view of the teddy.", {"theta_deg": -30.0, "phi_deg": 8.0}),
    ("teddy_lab", "Give the teddy bear a close-up shot.", None),
    ("cup_can", "Center the cup and put the can in the upper-right quadrant.", None),
    ("robodog_factory", "Carefully photograph the contents of the box on the robotic dog.",
     None),
    ("dolls_confrontation", "Take a photo of the toys with visual tension.", None),
    ("banana", "Center the banana in the frame.", None),
    # Analytical poses that are off, as an LMM might answer g (tests/test_reflect.py).
    ("dolls_confrontation", "Take a photo of the toys with visual tension.",
     {"theta_deg": 0.0}),
    ("robodog_factory", "Carefully photograph the contents of the box on the robotic dog.",
     {"phi_deg": 30.0}),
    ("cup_can", "Center the cup and put the can in the upper-right quadrant.",
     {"theta_deg": 56.0}),
]


def run_case(source: Path, run: Path, text: str, edit: dict | None) -> dict:
    from photoagent.artifacts import CaptureArtifact
    from photoagent.geometry import Intrinsics
    from photoagent.sim.evaluate import evaluate_pose
    from photoagent.sim.scene import load_scene

    shutil.copytree(source, run, ignore=shutil.ignore_patterns("parse-intent", "solve",
                                                               "reflect"))
    solved, reflected = solve_then_reflect(run, text, edit)
    capture = load_artifact(run, CaptureArtifact)
    intent = load_artifact(run, IntentArtifact)
    labels = {o.id: o.label for o in load_artifact(run, DetectionsArtifact).objects}
    label = TRUTH_LABEL.get(capture.scene, labels[intent.anchor])
    placed = [p for p in intent.criteria.placements
              if p.object != intent.anchor]
    K = Intrinsics.from_json(capture.intrinsics.model_dump())
    reference = np.array(capture.frames[capture.reference_view].T_world_cam)
    scene = load_scene(capture.scene, capture.seed)

    def truth(T) -> dict:
        objects = evaluate_pose(scene, np.array(T), K, reference)["objects"]
        o = objects[label]
        uv = o["center_uv"] or [2.0, 2.0]
        return {"hidden": o["occluded_frac"], "area": o["area_frac"],
                "offset": float(np.hypot(uv[0] - intent.g.u, uv[1] - intent.g.v)),
                "placed": sum(p.miss(objects[labels[p.object]]["center_uv"] or [2.0, 2.0])
                              for p in placed)}

    return {"solve": truth(solved.T_star), "reflect": truth(reflected.T_star),
            "seconds": reflected.model_extra["reflect_seconds"],
            "render_share": reflected.model_extra["render_share"],
            "iterations": len(reflected.iterations),
            "score": (reflected.model_extra["initial_score"],
                      reflected.chosen.score)}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        scenes = {s for s, _, _ in CASES}
        specs = {s: RunSpec(scene=occluded_teddy(root) if s == "occluded" else s)
                 for s in scenes}
        with worker_pool() as pool:
            list(pool.map(detected_run, [root / s for s in specs], list(specs.values())))
        results = [run_case(root / s, root / f"case{i}", t, e)  # one at a time: timings
                   for i, (s, t, e) in enumerate(CASES)]
    print(f"{'scene (g edited)':28s} {'hidden solve->reflect':>22s} {'offset':>14s} "
          f"{'placed miss':>14s} {'area':>14s} {'score':>12s} {'seconds':>8s} render")
    for (scene, _, edit), r in zip(CASES, results, strict=True):
        a, b = r["solve"], r["reflect"]
        name = scene + (" " + ",".join(f"{k[:-4]} {v:g}" for k, v in edit.items())
                        if edit and scene != "occluded" else "")
        print(f"{name:28s} {a['hidden']:>10.2f} -> {b['hidden']:<9.2f} "
              f"{a['offset']:>5.2f} -> {b['offset']:<5.2f} "
              f"{a['placed']:>5.2f} -> {b['placed']:<5.2f} {a['area']:>5.3f} -> {b['area']:<5.3f} "
              f"{r['score'][0]:>4.2f} -> {r['score'][1]:<4.2f} {r['seconds']:>7.2f} "
              f"{100 * r['render_share']:.0f}%")
    seconds = np.array([r["seconds"] for r in results])
    print(json.dumps({"reflect_seconds_mean": round(float(seconds.mean()), 2),
                      "reflect_seconds_max": round(float(seconds.max()), 2)}))


if __name__ == "__main__":
    main()
