"""How true the world model is to a noisy capture: held-out PSNR as rendered and after
the view's colour transform, training time, and (judge-side, from the simulator's true
camera poses) how far the views' poses are from the truth, before and after refinement.

Each scene and seed is captured once with the default sensor model and pose errors, then
reconstructed three ways: without colour transforms (the default before issue 43), the
default (`appearance: auto`), and the default with pose refinement. Pose errors are of
each training view relative to the anchor view (the frame the world model keeps), so a
common offset of every view, which no photo can see, is left out.

    python tests/benchmarks/bench_world_fidelity.py [--scenes teddy_lab ...] [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from photoagent.artifacts import CaptureArtifact, ReconstructArtifact
from photoagent.config import load_config
from photoagent.geometry import rotation_deg
from photoagent.rundir import RunSpec, load_artifact, save_run_spec
from stages.registry import get_stage, run_stage

VARIANTS = {
    "no colour transforms": ["reconstruct.appearance.enabled=false"],
    "default": [],
    "default + pose refinement": ["reconstruct.pose_refinement.enabled=true"],
}


def pose_error(believed: np.ndarray, true: np.ndarray) -> tuple[float, float]:
    """(degrees, millimetres) between two poses [4, 4]."""
    return (rotation_deg(believed[:3, :3], true[:3, :3]),
            1000 * float(np.linalg.norm(believed[:3, 3] - true[:3, 3])))


def relative_errors(run: Path, refined: dict[int, np.ndarray] | None
                    ) -> list[tuple[float, float]]:
    """Each corrected training view's pose relative to the anchor's, against the truth's
    relative pose; `refined`: poses by frame index (None: the believed ones)."""
    capture = load_artifact(run, CaptureArtifact)
    truth = json.loads((run / "capture/truth/scene.json").read_text())["cameras"]
    world = load_artifact(run, ReconstructArtifact).model_extra["train"]
    corrections = world["pose_corrections"]
    anchor = next(c["view"] for c in corrections
                  if c["rotation_deg"] == 0 and c["translation_mm"] == 0)
    believed = {i: np.array(f.T_world_cam) for i, f in enumerate(capture.frames)}
    poses = refined if refined is not None else believed
    true = {i: np.array(c["T_world_cam"]) for i, c in enumerate(truth)}
    out = []
    for c in corrections:
        i = c["view"]
        if i == anchor:
            continue
        out.append(pose_error(np.linalg.inv(believed[anchor]) @ poses[i],
                              np.linalg.inv(true[anchor]) @ true[i]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", nargs="+", default=["teddy_lab", "cup_can",
                                                        "robodog_factory"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench-fidelity-"))
    print("held-out PSNR (dB) as rendered / after the view's colour transform; training "
          "seconds; pose error of the views relative to the anchor, median (deg, mm)")
    for scene in args.scenes:
        for seed in args.seeds:
            captured = root / f"{scene}-{seed}" / "capture-only"
            captured.mkdir(parents=True)
            save_run_spec(captured, RunSpec(scene=scene, seed=seed))
            run_stage(get_stage("capture"), captured, load_config())
            for name, overrides in VARIANTS.items():
                run = captured.parent / name.replace(" ", "-")
                run.mkdir()
                shutil.copy(captured / "run.yaml", run / "run.yaml")
                shutil.copytree(captured / "capture", run / "capture")
                started = time.perf_counter()
                run_stage(get_stage("reconstruct"), run, load_config(cli_overrides=overrides))
                seconds = time.perf_counter() - started
                art = load_artifact(run, ReconstructArtifact)
                corrections = art.model_extra["train"]["pose_corrections"]
                poses = ""
                if corrections:
                    before = np.median(relative_errors(run, None), axis=0)
                    after = np.median(relative_errors(run, {
                        c["view"]: np.array(c["T_world_cam"]) for c in corrections}), axis=0)
                    poses = (f"; poses {before[0]:.3f} deg {before[1]:.2f} mm -> "
                             f"{after[0]:.3f} deg {after[1]:.2f} mm")
                print(f"  {scene:<16} seed {seed} {name:<26} {art.heldout.psnr:5.2f} / "
                      f"{art.model_dump()['heldout']['psnr_appearance']:5.2f} dB, "
                      f"{seconds:5.1f} s{poses}", flush=True)


if __name__ == "__main__":
    main()
