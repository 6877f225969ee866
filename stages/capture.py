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
    from photoagent.sim.capture import capture_sim
    from photoagent.sim.scene import load_scene

    scene = load_scene(scene_name, seed)
    with progress_bar(f"capture {scene.name}", conf["capture"]["views"]) as advance:
        sim = capture_sim(scene, conf, progress=advance)
    if not sim.frames:
        reasons = "; ".join(s["reason"] for s in sim.skipped)
        raise InputError(f"scene {scene.name}: no view of the capture arc is reachable ({reasons})")
    truth_dir = output_dir / "truth"
    for i, frame in enumerate(sim.frames):
        _write_truth_frame(truth_dir, i, frame.render)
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


def _write_truth_frame(truth_dir: Path, i: int, render: Any) -> None:
    """The judge's truth of frame `i`: its instance mask and exact depth."""
    import cv2

    (truth_dir / "instance").mkdir(parents=True, exist_ok=True)
    (truth_dir / "depth").mkdir(exist_ok=True)
    mask = (render.instance + 1).astype(np.uint16)  # 0: support, floor, robot
    cv2.imwrite(str(truth_dir / "instance" / f"{i:04d}.png"), mask)
    write_depth(truth_dir / "depth" / f"{i:04d}.png",
                np.where(np.isfinite(render.depth), render.depth, 0.0))


def _write_frames(frames: list[CapturedFrame], fx: float, depth_filter: dict[str, Any],
                  output_dir: Path, first: int = 0) -> list[dict[str, Any]]:
    """The frames' images, numbered from `first`; depth through the camera pipeline's
    edge filter (photoagent/depth_filter.py)."""
    (output_dir / "rgb").mkdir(exist_ok=True)
    records = []
    for i, frame in enumerate(frames, start=first):
        rgb = f"rgb/{i:04d}.png"
        write_rgb(output_dir / rgb, frame.rgb)
        record: dict[str, Any] = {"rgb": f"{FOLDER}/{rgb}", "depth": None, "name": frame.name,
                                  "T_world_cam": None if frame.T_world_cam is None
                                  else frame.T_world_cam.tolist()}
        if frame.position is not None:
            record["position_world"] = [float(v) for v in frame.position]
        if frame.intrinsics is not None:
            record["intrinsics"] = frame.intrinsics.to_json()
        if frame.camera is not None:
            record["camera"] = frame.camera
        if frame.depth_m is not None:
            (output_dir / "depth").mkdir(exist_ok=True)
            depth = f"depth/{i:04d}.png"
            write_depth(output_dir / depth, drop_mixed_pixels(
                frame.depth_m, frame.intrinsics.fx if frame.intrinsics else fx, depth_filter))
            record["depth"] = f"{FOLDER}/{depth}"
        records.append(record)
    return records


def capture_more(run_dir: Path, config: dict[str, Any]) -> CaptureArtifact:
    """`photoagent capture RUN --more`: take the next-best views detect or solve proposes
    (`_proposed_views`: to search for a named thing, or to look before trading) with the
    arm that takes the photo (`execute.driver`: the simulated arm for a sim capture; a
    real arm moves only when `execute.confirmed`), each motion through the checks of
    photoagent/robots/safety.py, and append them to the capture. The capture folder is
    rebuilt with the new frames (and, in the sim, the arm's views and the judge's truth),
    so capture.json changes and reconstruct and every stage after it rerun; `more` in
    capture.json records what was proposed, taken and skipped (a view the arm cannot
    take safely), why, and from which file. `config`: the run's whole configuration.
    Recapturing (`capture --force`, or a changed capture config) starts from the arc
    again, without these views."""
    import shutil

    from photoagent.artifacts import ReconstructArtifact
    from photoagent.robots import HANDHELD, driver_name, open_robot
    from photoagent.robots.base import PathBlocked
    from photoagent.robots.safety import Limits, Refused, SceneClearance, check_motion, execute
    from photoagent.rundir import (
        CACHE,
        atomic_write_text,
        load_artifact,
        output_digests,
        sha256_file,
        stage_lock,
        staged_folder,
    )
    from photoagent.sources import grab_photo
    from photoagent.views import sim_arm_start
    from photoagent.world.gaussians import read_points
    from stages.registry import effective_config

    with stage_lock(run_dir, FOLDER):
        capture = load_artifact(run_dir, CaptureArtifact)
        world = load_artifact(run_dir, ReconstructArtifact)
        if capture.config != effective_config(STAGE, config):
            raise InputError(f"{run_dir / CaptureArtifact.FILE}: made with another capture "
                             "config than this one; capture again (`photoagent capture "
                             f"{run_dir}`) before adding views to it")
        proposed, source, reason = _proposed_views(run_dir)
        sim_start = sim_arm_start(capture, run_dir)
        ec = config["execute"]
        name = driver_name(ec["driver"], sim_start is not None, "execute.driver",
                           handheld=True)
        if name in (None, HANDHELD):
            where = "; ".join("(" + ", ".join(f"{c:.2f}" for c in v["camera_world"]) + ")"
                              for v in proposed)
            raise InputError(
                f"capture --more: no arm takes the views (config execute.driver is "
                f"{ec['driver']!r} for a {capture.source} capture); photograph the subject "
                f"from these camera positions (world, m; {source}, {reason}), add the "
                f"photos to the source and capture "
                f"again: {where}")
        points_file = run_dir / world.points
        robot = open_robot(name, config, sim_start, points_file, run_dir / CACHE)
        if robot.hardware and not ec["confirmed"]:
            raise InputError(f"capture --more: the {name} arm moves only when confirmed: "
                             "add -o execute.confirmed=true")
        if robot.hardware and ec["camera"]:
            robot.grab = lambda: grab_photo(ec["camera"], config)
        limits = Limits.from_config(ec["safety"])
        clearance = SceneClearance(read_points(points_file), robot.T_flange_cam,
                                   str(points_file))
        taken: list[tuple[int, CapturedFrame, dict[str, Any], np.ndarray | None]] = []
        skipped = []
        with robot:
            for k, view in enumerate(proposed):
                T = np.array(view["T_world_cam"], dtype=float)
                check = robot.validate(T)
                try:
                    if not check.ok:
                        raise Refused(check.reason)
                    execute(robot, check_motion(robot, T, limits, clearance),
                            lambda T=T: check_motion(robot, T, limits, clearance))
                except (Refused, PathBlocked) as e:
                    skipped.append({"view": k, "reason": str(e)})
                    continue
                rgb = robot.capture()
                if rgb is None:
                    raise InputError(f"capture --more: the {name} arm has no camera to take "
                                     "the views with: set config execute.camera")
                sensed = robot.capture_depth()  # edge-filtered already
                frame = CapturedFrame(rgb, None if sensed is None else sensed[0],
                                      robot.camera_pose(), f"next-best view {k}")
                arm_view = {}
                if name == "sim":
                    base = robot.base()
                    arm_view = {"base": [float(base[0]), float(base[1]),
                                         float(np.degrees(base[2]))],
                                "joints": robot.joints().tolist(),
                                "pos_err_m": check.detail["pos_err_m"],
                                "rot_err_deg": check.detail["rot_err_deg"]}
                taken.append((k, frame, arm_view,
                              robot.true_camera_pose() if name == "sim" else None))
        if not taken:
            raise InputError("capture --more: the arm took none of the "
                             f"{len(proposed)} views: "
                             + "; ".join(f"view {s['view']}: {s['reason']}" for s in skipped))
        with staged_folder(run_dir, FOLDER) as output_dir:
            shutil.copytree(run_dir / FOLDER, output_dir, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns(Path(CaptureArtifact.FILE).name))
            first = len(capture.frames)
            unfiltered = {**config["capture"]["depth_filter"], "enabled": False}
            records = _write_frames([f for _, f, _, _ in taken], capture.intrinsics.fx,
                                    unfiltered, output_dir, first)
            data = capture.model_dump(mode="json")
            data["frames"] = [*data["frames"], *records]
            if name == "sim":
                data["views"] = [*data["views"], *(v for _, _, v, _ in taken)]
                _append_truth(output_dir, capture, [T for *_, T in taken], config, first)
            data["more"] = [*data.get("more", []), {
                "from": source, "sha256": sha256_file(run_dir / source), "reason": reason,
                "driver": name, "proposed": len(proposed),
                "taken": [{"view": k, "frame": first + j, "why": proposed[k]["why"]}
                          for j, (k, *_) in enumerate(taken)],
                "skipped": skipped}]
            data["outputs"] = output_digests(output_dir, CaptureArtifact.FILE,
                                             STAGE.judge_only)
            artifact = CaptureArtifact.model_validate(data)
            atomic_write_text(output_dir / Path(CaptureArtifact.FILE).name, artifact.to_json())
    return artifact


def _proposed_views(run_dir: Path) -> tuple[list[dict[str, Any]], str, str]:
    """The views `capture --more` takes, the file that proposed them, and why: detect's
    search views when detections.json asks to look again for a named thing (`search`),
    else solve's next-best views (solve.json `coverage`, to look before trading)."""
    from photoagent.artifacts import DetectionsArtifact, SolveArtifact
    from photoagent.rundir import load_artifact

    search = load_artifact(run_dir, DetectionsArtifact).model_extra.get("search") or {}
    if search.get("needed"):
        if not search.get("next_best_views"):
            raise InputError(f"{run_dir / DetectionsArtifact.FILE}: field "
                             f"'search.next_best_views' is empty ({search['statement']}): "
                             "no view left to search with")
        return search["next_best_views"], DetectionsArtifact.FILE, "search"
    solved = load_artifact(run_dir, SolveArtifact)  # fresh: made from this capture
    proposed = (solved.model_extra.get("coverage") or {}).get("next_best_views") or []
    if not proposed:
        raise InputError(f"{run_dir / SolveArtifact.FILE}: field "
                         "'coverage.next_best_views' is empty: T* lies in covered space "
                         "(or solve.coverage.enabled is false); nothing more to capture")
    return proposed, SolveArtifact.FILE, "look first"


def _append_truth(output_dir: Path, capture: CaptureArtifact, poses_true: list[np.ndarray],
                  config: dict[str, Any], first: int) -> None:
    """The judge's truth of the views `capture --more` took in the sim: instance masks,
    exact depth and the true camera poses T_world_cam [4, 4], numbered from `first`."""
    from photoagent.sim.capture import true_renders

    truth_dir = output_dir / "truth"
    for i, render in enumerate(true_renders(capture.scene, capture.seed, poses_true, config),
                               start=first):
        _write_truth_frame(truth_dir, i, render)
    scene_file = truth_dir / "scene.json"
    truth = json.loads(scene_file.read_text())
    truth["cameras"] = [*truth["cameras"], *({"T_world_cam": T.tolist(), "after_capture": True}
                                             for T in poses_true)]
    scene_file.write_text(json.dumps(truth, indent=2) + "\n")


STAGE = register(Stage(
    name="capture",
    summary="Take the initial views (sim scene, folder, RealSense, webcam): capture.json. "
            "--more takes the next-best views solve proposes and adds them.",
    artifact=CaptureArtifact,
    inputs=(),
    main=main,
    run_fields=("scene", "source", "seed"),
    config_sections=("camera", "robot"),
    judge_only=("truth",),
))
