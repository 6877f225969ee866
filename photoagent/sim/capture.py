"""Capture in the simulated world: the initialisation arc of wrist-camera views around
the scene's capture focus, each checked for reachability and collision and replaced by
the nearest reachable alternative when needed. Each frame is rendered where the camera
really is (the true base, joints and mount: photoagent/sim/pose_errors.py) through the
true lens and passed through the sensor model (photoagent/sim/sensor.py); the frame
carries the pose the robot believes (forward kinematics of its encoder readings with its
calibration, from the base its odometry reports), the truth goes to `SimCapture.truth`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics, Spherical, spherical_to_look_at
from photoagent.sim.pose_errors import PoseErrors, true_camera_pose
from photoagent.sim.robot import MobilePanda
from photoagent.sim.scene import SceneSpec, unique_labels
from photoagent.sim.sensor import SensedFrame, sense, sensor_rng, true_intrinsics
from photoagent.sim.world import Render, SimWorld


@dataclass
class SimFrame:
    render: Render  # exact, from the true pose through the true lens
    sensed: SensedFrame  # what the camera reports
    T_world_cam: np.ndarray  # [4, 4] believed: forward kinematics, calibrated mount
    T_world_cam_true: np.ndarray  # [4, 4] where the camera was
    report: dict[str, Any]  # requested and used view, IK figures, replacement reason


@dataclass
class SimCapture:
    intrinsics: Intrinsics  # the calibration the robot holds
    true_intrinsics: Intrinsics  # the lens the frames were rendered with
    frames: list[SimFrame] = field(default_factory=list)
    skipped: list[dict[str, Any]] = field(default_factory=list)  # no reachable alternative
    truth: dict[str, Any] = field(default_factory=dict)


def camera_intrinsics(conf: dict[str, Any]) -> Intrinsics:
    """The wrist camera from the `camera` config section."""
    return Intrinsics.from_fov(conf["width"], conf["height"], conf["vertical_fov_deg"])


def arc_views(scene: SceneSpec, conf: dict[str, Any]) -> list[Spherical]:
    """Views on an arc around the capture focus: azimuths across `arc_deg`, elevation
    alternating by `elevation_spread_deg`; azimuth 0 looks from +x (world frame).

    The trajectory starts at the middle of the arc (where the operator pointed the robot),
    sweeps to one end, then covers the other half, so the first view, the reference and
    baseline view of Sec. IV-B, faces the scene.
    """
    n = conf["views"]
    spec = scene.capture
    azimuths = spec.azimuth_deg + np.linspace(-conf["arc_deg"] / 2, conf["arc_deg"] / 2, n)
    spread = conf["elevation_spread_deg"] / 2
    middle = (n - 1) // 2
    order = [*range(middle, -1, -1), *range(middle + 1, n)]
    return [
        Spherical(spec.radius, math.radians(azimuths[i]),
                  math.radians(spec.elevation_deg + (spread if i % 2 else -spread)))
        for i in order
    ]


def alternatives(x: Spherical, conf: dict[str, Any]) -> list[Spherical]:
    """Nearby views to try when `x` cannot be reached, nearest first."""
    options = []
    for da in [0.0, *conf["replace_azimuth_deg"]]:
        for de in [0.0, *conf["replace_elevation_deg"]]:
            for dr in [0.0, *conf["replace_radius_fraction"]]:
                for sa in (1, -1) if da else (1,):
                    for se in (1, -1) if de else (1,):
                        for sr in (-1, 1) if dr else (1,):
                            cost = (da / 8) ** 2 + (de / 8) ** 2 + (dr / 0.15) ** 2
                            options.append((cost, Spherical(
                                x.rho * (1 + sr * dr), x.theta + math.radians(sa * da),
                                x.phi + math.radians(se * de))))
    options.sort(key=lambda o: o[0])
    return [o[1] for o in options[1:]]


def _describe(x: Spherical) -> dict[str, float]:
    return {"azimuth_deg": round(math.degrees(x.theta), 3),
            "elevation_deg": round(math.degrees(x.phi), 3), "radius": round(x.rho, 4)}


def capture_sim(scene: SceneSpec, config: dict[str, Any], progress=None) -> SimCapture:
    """Move the arm through the arc and take a photo at each reached pose."""
    conf = config["capture"]
    intrinsics = camera_intrinsics(config["camera"])
    rng = sensor_rng(scene.seed)
    lens = true_intrinsics(intrinsics, conf, rng)
    errors = PoseErrors.from_config(config["robot"]["pose_errors"], scene.seed)
    focus = np.array(scene.capture.focus)
    with SimWorld(scene) as world:
        robot = MobilePanda(world, start_base(scene), config["robot"])
        result = SimCapture(intrinsics, lens, truth=scene_truth(world, scene))
        bases = [robot.base.copy()]  # believed, in the order driven (odometry replays it)
        for i, requested in enumerate(arc_views(scene, conf)):
            used, ik, tried = None, None, 0
            for candidate in [requested, *alternatives(requested, conf)]:
                tried += 1
                ik = robot.solve(spherical_to_look_at(focus, candidate, 0.0))
                if ik.reachable:
                    used = candidate
                    break
            assert ik is not None
            report: dict[str, Any] = {"requested": _describe(requested), "tried": tried}
            if used is None:
                result.skipped.append({**report, "view": i, "reason": ik.reason})
                if progress:
                    progress()
                continue
            if used is not requested:
                report["replaced_by"] = _describe(used)
            T_believed = robot.move_to(ik)
            bases.append(robot.base.copy())
            offset = errors.base_offsets(bases)[-1]
            T_true = true_camera_pose(robot, errors, offset,
                                      errors.true_joints(ik.joints, len(result.frames)))
            report.update({"pos_err_m": ik.pos_err_m, "rot_err_deg": ik.rot_err_deg,
                           "base": ik.to_json()["base"], "base_moved": ik.base_moved,
                           "joints": ik.joints.tolist()})
            report["base_scan"] = np.round(robot.base_scan(
                robot.base + offset, robot.base, rng), 4).tolist()
            render = world.render(T_true, lens)
            sensed = sense(render.rgb, render.depth, lens.fx, conf, rng)
            result.frames.append(SimFrame(render, sensed, T_believed, T_true, report))
            if progress:
                progress()
    result.truth.update({
        "sensor": conf["sensor"], "intrinsics": lens.to_json(),
        "pose_errors": errors.to_json(),
        "cameras": [{"T_world_cam": f.T_world_cam_true.tolist(),
                     "base_offset": [float(v) for v in offset]}
                    for f, offset in zip(result.frames, errors.base_offsets(bases)[1:],
                                         strict=True)],
    })
    return result


def start_base(scene: SceneSpec) -> np.ndarray:
    """[3] where the robot was localised when the capture began: x, y (m), yaw (rad)."""
    x, y, yaw = scene.robot.base
    return np.array([x, y, math.radians(yaw)])


def scene_truth(world: SimWorld, scene: SceneSpec) -> dict[str, Any]:
    """Ground truth for evaluation: objects with unique labels, boxes and facings."""
    labels = unique_labels([o.label for o in world.objects])
    return {
        "scene": scene.name,
        "seed": scene.seed,
        "subject": scene.subject,
        "support_top": world.support_top,
        "robot_base": [float(v) for v in scene.robot.base],
        "objects": [
            {"index": i, "label": o.label, "key": key, "center": o.center.tolist(),
             "extent": o.extent.tolist(), "facing_yaw_deg": o.facing_yaw_deg}
            for i, (o, key) in enumerate(zip(world.objects, labels, strict=True))
        ],
    }


def true_renders(scene_name: str, seed: int, poses_true: list[np.ndarray],
                 config: dict[str, Any]) -> list[Render]:
    """The exact renders (instance masks, depth) of the scene from where the camera truly
    was, T_world_cam [4, 4] each, through the true lens: the judge's truth of views taken
    after the capture's arc (`photoagent capture RUN --more`). Config: `camera`, `capture`."""
    from photoagent.sim.scene import load_scene

    scene = load_scene(scene_name, seed)
    lens = true_intrinsics(camera_intrinsics(config["camera"]), config["capture"],
                           sensor_rng(scene.seed))
    with SimWorld(scene) as world:
        return [world.render(T, lens) for T in poses_true]
