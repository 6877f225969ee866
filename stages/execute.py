"""execute: send reflect's T* to the arm and take the photo. The driver is
`execute.driver` (auto: the simulated arm for sim captures, handheld for the others:
no arm, execute.json's `guidance` says where a person should stand and aim, with
preview.png, the world model's view there, and map.png, a top view); the safety checks of
photoagent/robots/safety.py pass every waypoint before anything moves. A real arm moves
only with `--yes` (`execute.confirmed`); without it the run is a dry run that connects,
validates and stops. Before the photo, a driver with a depth camera registers its view
to the world model and corrects the camera onto T* (`execute.registration`); T_reached
is then where the registration places the camera (`reached_by`). Writes execute.json,
photo.png (what the wrist camera took at the reached pose) and baseline.png (the first
captured view, the baseline of Sec. IV-B)."""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import (
    CaptureArtifact,
    DetectionsArtifact,
    ExecuteArtifact,
    IntentArtifact,
    ReconstructArtifact,
    ReflectArtifact,
)
from photoagent.errors import InputError
from photoagent.rundir import StageInputs
from stages.registry import Stage, register

FOLDER = "execute"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> ExecuteArtifact:
    from photoagent.geometry import camera_center
    from photoagent.geometry import rotation_deg as turned
    from photoagent.images import write_rgb
    from photoagent.robots import HANDHELD, driver_name, open_robot
    from photoagent.robots.safety import Limits, SceneClearance, check_motion, execute
    from photoagent.robots.trajectory_figure import trajectory_figure
    from photoagent.sources import grab_photo
    from photoagent.views import sim_arm_start
    from photoagent.world.gaussians import read_points

    ec = conf["execute"]
    capture = inputs.artifact(CaptureArtifact)
    world = inputs.artifact(ReconstructArtifact)
    reflected = inputs.artifact(ReflectArtifact)
    sim_start = sim_arm_start(capture, inputs.run_dir)
    name = driver_name(ec["driver"], sim_start is not None, "execute.driver", handheld=True)
    if name is None:
        raise InputError("config execute.driver is none: nothing takes the photo; name "
                         "handheld (where to stand) or the arm (ur, xarm or rosbridge, set "
                         "up in config section arm)")
    if name == HANDHELD:
        return _handheld(capture, world, reflected, inputs, output_dir)
    T_target = np.array(reflected.T_star)
    points_file = inputs.file(world.points)
    points = read_points(points_file)
    shutil.copyfile(inputs.file(capture.frames[0].rgb), output_dir / "baseline.png")

    robot = open_robot(name, conf, sim_start, points_file, inputs.cache)
    clearance = SceneClearance(points, robot.T_flange_cam, str(points_file))
    if robot.hardware and ec["camera"]:
        robot.grab = lambda: grab_photo(ec["camera"], conf)
    dry_run = robot.hardware and not ec["confirmed"]
    timing: dict[str, float] = {}
    t = time.perf_counter()
    with robot:
        timing["connect_s"] = time.perf_counter() - t
        t = time.perf_counter()
        limits = Limits.from_config(ec["safety"])
        if reflected.model_extra.get("validation"):  # how reflect's arm took T*
            robot.seed_ik(T_target, reflected.model_extra["validation"])
        motion = check_motion(robot, T_target, limits, clearance)
        timing["check_s"] = time.perf_counter() - t
        record: dict[str, Any] = {
            "start": motion.start.tolist(), "waypoints": motion.checks,
            "safety": ec["safety"], "hand_eye_T_flange_cam": robot.T_flange_cam.tolist(),
            "baseline": f"{FOLDER}/baseline.png", "timing": timing,
        }
        if dry_run:
            return ExecuteArtifact(driver=name, dry_run=True, T_target=T_target.tolist(),
                                   **record, note="dry run: validated, nothing moved; "
                                   "add --yes to move the arm")
        if motion.trajectory is not None:
            record["trajectory"] = _trajectory_record(motion.trajectory)
            write_rgb(output_dir / "path.png", trajectory_figure(
                motion.trajectory, robot.planning_scene.centres()))
            record["path_figure"] = f"{FOLDER}/path.png"
        t = time.perf_counter()
        made = execute(robot, motion, lambda: check_motion(robot, T_target, limits, clearance))
        timing["move_s"] = time.perf_counter() - t
        if len(made) > 1:  # the base lidar stopped a motion short: record what was followed
            record["replanned"] = len(made) - 1
            record["waypoints"] = [c for m in made for c in m.checks]
            if made[-1].trajectory is not None:
                record["trajectory"] = _trajectory_record(made[-1].trajectory)
        if ec["registration"]["enabled"]:
            record["registration"] = _register_and_correct(
                robot, T_target, _registration_model(capture, world, inputs,
                                                     ec["registration"], T_target),
                ec["registration"], lambda T: check_motion(robot, T, limits, clearance))
        # Every physical step of the run: this stage's motions and corrections, and the
        # views capture --more took before it (to search, to look first).
        record["moves_by"] = {
            "execute": len(made) + sum(r.get("correction") == "moved"
                                       for r in record.get("registration", [])),
            "capture_more": sum(len(m["taken"]) for m in capture.model_extra.get("more") or [])}
        moves = sum(record["moves_by"].values())
        T_reached = robot.camera_pose()
        registered = [r for r in record.get("registration", []) if r["registered"]]
        if registered:  # where the world model places the camera: its frame is T*'s
            T_reached = np.array(registered[-1]["T_registered"])
        record["reached_by"] = "registration" if registered else "kinematics"
        joints = robot.joints()
        t = time.perf_counter()
        photo = robot.capture()
        timing["photo_s"] = time.perf_counter() - t
        if name == "sim":
            record["base"] = robot.base().tolist()
            (output_dir / "truth").mkdir()
            (output_dir / "truth" / "pose.json").write_text(json.dumps(
                {"T_world_cam": robot.true_camera_pose().tolist()}, indent=1) + "\n")
    if photo is not None:
        write_rgb(output_dir / "photo.png", photo)
    return ExecuteArtifact(
        driver=name, dry_run=False, T_target=T_target.tolist(), T_reached=T_reached.tolist(),
        joints=None if joints is None else joints.tolist(),
        pos_err_m=float(np.linalg.norm(camera_center(T_reached) - camera_center(T_target))),
        rot_err_deg=turned(T_reached[:3, :3], T_target[:3, :3]),
        photo=None if photo is None else f"{FOLDER}/photo.png", moves=moves, **record)


def _handheld(capture: CaptureArtifact, world: ReconstructArtifact, reflected: ReflectArtifact,
              inputs: StageInputs, output_dir: Path) -> ExecuteArtifact:
    """No arm: where a person should stand for T*, relative to the first photo's camera
    (photoagent/robots/handheld.py), with the world model's render at T* (preview.png,
    reflect's) and a top-down map (map.png). Nothing moves, so no safety check applies."""
    from photoagent.robots import HANDHELD
    from photoagent.robots.handheld import guidance, top_down_map
    from photoagent.views import capture_views
    from photoagent.vocabulary import with_article
    from photoagent.world.gaussians import read_vertices

    T_target = np.array(reflected.T_star)
    views = capture_views(capture, world)
    T_ref = views.poses[views.reference]
    detections = inputs.artifact(DetectionsArtifact)
    intent = inputs.artifact(IntentArtifact)
    anchor = detections.object(intent.anchor, str(inputs.run_dir / IntentArtifact.FILE),
                               "anchor")
    subject = np.array(anchor.center_world)
    subject_name = with_article(anchor.label)
    reference_name = ("the first photo" if views.reference == 0
                      else f"photo {views.reference + 1} (the reference view)")
    guide = guidance(T_ref, T_target, world.metric, subject, subject_name, reference_name)

    shutil.copyfile(inputs.file(reflected.chosen.image), output_dir / "preview.png")
    vertices = read_vertices(inputs.file(world.points))
    points = np.stack([vertices[a] for a in "xyz"], axis=1).astype(float)
    colours = (np.stack([vertices[c] for c in ("red", "green", "blue")], axis=1) / 255.0
               if "red" in (vertices.dtype.names or ()) else None)
    top_down_map(output_dir / "map.png", points, colours,
                 [views.poses[i] for i in views.registered], T_ref, T_target, subject,
                 subject_name, 1.0 if world.metric else guide.subject_distance,
                 "m" if world.metric else "d")
    shutil.copyfile(inputs.file(capture.frames[views.reference].rgb),
                    output_dir / "baseline.png")
    return ExecuteArtifact(
        driver=HANDHELD, dry_run=False, T_target=T_target.tolist(), guidance=guide.to_json(),
        preview=f"{FOLDER}/preview.png", map=f"{FOLDER}/map.png",
        baseline=f"{FOLDER}/baseline.png", reference_view=views.reference,
        subject=anchor.id, note="handheld: nothing moved; stand and aim as guidance says "
        "and take the photo")


def _registration_model(capture: CaptureArtifact, world: ReconstructArtifact,
                        inputs: StageInputs, conf: dict[str, Any], T_target: np.ndarray
                        ) -> Any:
    """The views the world model was built from, lifted, where a view from near
    `T_target` can meet them (world/registration.py)."""
    from photoagent.views import capture_views, load_depth_views
    from photoagent.world.registration import lifted_depth, model_cloud, near_view

    views, K, _ = load_depth_views(capture, world, capture_views(capture, world), inputs)
    points = np.concatenate([lifted_depth([(v.depth, v.T_world_cam)], v.K or K)
                             for v in views.values()])
    return model_cloud(points[near_view(points, T_target, K, conf)], conf["voxel_m"])


def _register_and_correct(robot: Any, T_target: np.ndarray, model: Any,
                          conf: dict[str, Any], checked: Any) -> list[dict[str, Any]]:
    """Register the wrist camera's depth to the world model; while the camera is off the
    target by more than the tolerance, move by the difference (`checked(T)` checks the
    motion like the first one), at most `attempts` times. One record per registration."""
    from photoagent.geometry import invert
    from photoagent.geometry import rotation_deg as turned
    from photoagent.robots.safety import Refused, execute
    from photoagent.world.registration import register_view

    records: list[dict[str, Any]] = []
    while True:
        view = robot.capture_depth()
        if view is None:
            return [{"registered": False, "reason": f"{robot.name}: no depth camera"}]
        T_believed = robot.camera_pose()
        found = register_view(view[0], view[1], T_believed, model, conf)
        off_m = float(np.linalg.norm(found.T_world_cam[:3, 3] - T_target[:3, 3]))
        off_deg = turned(found.T_world_cam[:3, :3], T_target[:3, :3])
        records.append({"registered": found.accepted, "reason": found.reason,
                        "fitness": round(found.fitness, 3),
                        "rmse_mm": round(1000 * found.rmse_m, 2),
                        "T_registered": found.T_world_cam.tolist(),
                        "off_target_mm": round(1000 * off_m, 2),
                        "off_target_deg": round(off_deg, 3)})
        if (not found.accepted or len(records) > conf["attempts"]
                or (off_m <= conf["tolerance_m"] and off_deg <= conf["tolerance_deg"])):
            return records
        # The camera is where the model says; the arm's belief is off it by `error`.
        error = found.T_world_cam @ invert(T_believed)
        T_command = invert(error) @ T_target
        try:
            execute(robot, checked(T_command), lambda T=T_command: checked(T))
        except Refused as e:
            records[-1]["correction"] = f"refused: {e}"
            return records
        records[-1]["correction"] = "moved"


def _trajectory_record(trajectory: Any) -> dict[str, Any]:
    """The planned path (its states and when each is passed) and how it was planned."""
    return {"names": list(trajectory.names), "duration_s": round(trajectory.duration_s, 4),
            "samples": len(trajectory.times), **trajectory.detail,
            "path": np.round(trajectory.path, 5).tolist(),
            "path_times_s": np.round(trajectory.times[trajectory.path_samples], 4).tolist()}


STAGE = register(Stage(
    name="execute",
    summary="Check and send T* to the arm, take the photo: execute.json, photo.png.",
    artifact=ExecuteArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact, ReflectArtifact),
    main=main,
    config_sections=("robot", "camera", "capture", "arm"),
    switches=(("--yes", "execute.confirmed"),),
    judge_only=("truth",),
))
