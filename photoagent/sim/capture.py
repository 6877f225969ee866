"""Capture in the simulated world: the initialisation arc of wrist-camera views around
the scene's capture focus, each checked for reachability and collision and replaced by
the nearest reachable alternative when needed; the frames are rendered from the poses
the arm actually reached (forward kinematics)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics, Spherical, spherical_to_look_at
from photoagent.sim.robot import MobilePanda
from photoagent.sim.scene import SceneSpec, unique_labels
from photoagent.sim.world import Render, SimWorld


@dataclass
class SimFrame:
    render: Render
    T_world_cam: np.ndarray  # [4, 4] reached, from forward kinematics
    report: dict[str, Any]  # requested and used view, IK figures, replacement reason


@dataclass
class SimCapture:
    intrinsics: Intrinsics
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
    focus = np.array(scene.capture.focus)
    with SimWorld(scene) as world:
        x, y, yaw = scene.robot.base
        robot = MobilePanda(world, np.array([x, y, math.radians(yaw)]), config["robot"])
        result = SimCapture(intrinsics, truth=scene_truth(world, scene))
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
            T_reached = robot.move_to(ik)
            report.update({"pos_err_m": ik.pos_err_m, "rot_err_deg": ik.rot_err_deg,
                           "base": ik.to_json()["base"], "base_moved": ik.base_moved,
                           "joints": ik.joints.tolist()})
            result.frames.append(SimFrame(world.render(T_reached, intrinsics), T_reached, report))
            if progress:
                progress()
    return result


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
