"""capture: take the initial views. Sources: the simulated world (a scene, the default),
`folder:DIR`, `realsense`, `opencv:N`.

Writes capture.json, rgb/*.png and depth/*.png (uint16 millimetres, 0 where unknown),
every source's depth through the camera pipeline's edge filter (`capture.depth_filter`,
photoagent/depth_filter.py: mixed pixels at depth jumps out). In sim runs the frames are
what the sensor model reports and the poses what the robot believes
(photoagent/sim/sensor.py, pose_errors.py); the instance masks, the exact depth, the true
camera poses and lens and the scene's ground truth go to truth/, which only evaluation
and the explicit `sim` detector backend read.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import CaptureArtifact
from photoagent.depth_filter import drop_mixed_pixels
from photoagent.errors import InputError
from photoagent.images import write_depth, write_rgb
from photoagent.progress import progress_bar
from photoagent.rundir import StageInputs
from photoagent.sources import CapturedFrame, CapturedFrames, parse_source
from stages.registry import Stage, register

FOLDER = "capture"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> CaptureArtifact:
    scene_name = inputs.run_field("scene")
    source_text = inputs.run_field("source") or "sim"
    seed = inputs.run_field("seed")
    kind, arg = parse_source(source_text)
    extra: dict[str, Any] = {}
    if kind == "sim":
        if scene_name is None:
            raise InputError(f"{inputs.run_dir / 'run.yaml'}: field 'scene' is needed for a "
                             "sim capture (or set 'source')")
        from photoagent.sim.scene import scene_path

        inputs.file(str(scene_path(scene_name).resolve()))  # an edited scene file: stale
        captured, extra = _capture_sim(scene_name, seed, conf, output_dir)
    elif kind == "folder":
        if not arg:
            raise InputError("source 'folder' needs a directory: --source folder:DIR")
        from photoagent.sources.folder import read_folder

        captured = read_folder(Path(arg).expanduser(), conf["capture"])
    elif kind == "realsense":
        from photoagent.sources.realsense import capture_realsense

        captured = capture_realsense(conf)
    elif kind == "opencv":
        from photoagent.sources.webcam import capture_webcam

        captured = capture_webcam(int(arg or 0), conf)
    else:
        raise InputError(f"run.yaml: field 'source' is {source_text!r}; expected sim, "
                         "folder:DIR, realsense or opencv:N")
    frames = _write_frames(captured.frames, captured.intrinsics.fx,
                           conf["capture"]["depth_filter"], output_dir)
    return CaptureArtifact(
        intrinsics=captured.intrinsics.to_json(),
        frames=frames,
        source=kind if arg is None else f"{kind}:{arg}",
        scene=scene_name if kind == "sim" else None,
        metric=captured.metric,
        calibrated=captured.calibrated,
        skipped=captured.skipped,
        **extra,
    )


def _capture_sim(scene_name: str, seed: int, conf: dict[str, Any], output_dir: Path):
    import cv2

    from photoagent.sim.capture import capture_sim
    from photoagent.sim.scene import load_scene

    scene = load_scene(scene_name, seed)
    with progress_bar(f"capture {scene.name}", conf["capture"]["views"]) as advance:
        sim = capture_sim(scene, conf, progress=advance)
    if not sim.frames:
        reasons = "; ".join(s["reason"] for s in sim.skipped)
        raise InputError(f"scene {scene.name}: no view of the capture arc is reachable ({reasons})")
    truth_dir = output_dir / "truth"
    (truth_dir / "instance").mkdir(parents=True)
    (truth_dir / "depth").mkdir()
    for i, frame in enumerate(sim.frames):
        mask = (frame.render.instance + 1).astype(np.uint16)  # 0: support, floor, robot
        cv2.imwrite(str(truth_dir / "instance" / f"{i:04d}.png"), mask)
        write_depth(truth_dir / "depth" / f"{i:04d}.png",
                    np.where(np.isfinite(frame.render.depth), frame.render.depth, 0.0))
    (truth_dir / "scene.json").write_text(json.dumps(sim.truth, indent=2) + "\n")
    frames = [CapturedFrame(f.sensed.rgb, f.sensed.depth, f.T_world_cam, f"view {i}")
              for i, f in enumerate(sim.frames)]
    captured = CapturedFrames(sim.intrinsics, frames, metric=True, skipped=sim.skipped)
    extra = {
        "seed": seed,
        "reference_view": 0,  # the first view of the trajectory (arc_views)
        "views": [f.report for f in sim.frames],
        "truth": f"{FOLDER}/truth/scene.json",
    }
    return captured, extra


def _write_frames(frames: list[CapturedFrame], fx: float, depth_filter: dict[str, Any],
                  output_dir: Path) -> list[dict[str, Any]]:
    """The frames' images; depth through the camera pipeline's edge filter
    (photoagent/depth_filter.py)."""
    (output_dir / "rgb").mkdir()
    records = []
    for i, frame in enumerate(frames):
        rgb = f"rgb/{i:04d}.png"
        write_rgb(output_dir / rgb, frame.rgb)
        record: dict[str, Any] = {"rgb": f"{FOLDER}/{rgb}", "depth": None, "name": frame.name,
                                  "T_world_cam": None if frame.T_world_cam is None
                                  else frame.T_world_cam.tolist()}
        if frame.position is not None:
            record["position_world"] = [float(v) for v in frame.position]
        if frame.depth_m is not None:
            (output_dir / "depth").mkdir(exist_ok=True)
            depth = f"depth/{i:04d}.png"
            write_depth(output_dir / depth, drop_mixed_pixels(frame.depth_m, fx, depth_filter))
            record["depth"] = f"{FOLDER}/{depth}"
        records.append(record)
    return records


STAGE = register(Stage(
    name="capture",
    summary="Take the initial views (sim scene, folder, RealSense, webcam): capture.json.",
    artifact=CaptureArtifact,
    inputs=(),
    main=main,
    run_fields=("scene", "source", "seed"),
    config_sections=("camera", "robot"),
    judge_only=("truth",),
))
