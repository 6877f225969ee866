"""Where the camera is, found from what it sees: one depth view registered to the world
model (the capture's depth, or the model's rendered depth, lifted with the poses the
model was built with; point-to-plane ICP, open3d), from where the arm believes the
camera is.

A mobile arm's belief drifts (odometry, hand-eye, encoders); the world model, and every
pose the planner solved in it, lives in the frame of the capture's views. Registering a
new view to that model measures the camera pose in that same frame, which is the one a
framing was solved in, whatever the truth is (`execute.registration`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from photoagent.geometry import Intrinsics, backproject, rotation_deg, se3


@dataclass(frozen=True)
class Registration:
    T_world_cam: np.ndarray  # [4, 4] the camera as the world model places it
    fitness: float  # share of the view's points with a model point within reach
    rmse_m: float  # of those pairs
    accepted: bool  # enough overlap, repeatable, no further from the belief than allowed
    reason: str


def lifted_depth(depths: list[tuple[np.ndarray, np.ndarray]], intrinsics: Intrinsics,
                 stride: int = 2) -> np.ndarray:
    """[N, 3] world: every `stride`-th pixel of each (depth [H, W] m, T_world_cam [4, 4])
    lifted with its pose: the model the views are registered to."""
    points = []
    for depth, T_world_cam in depths:
        sub = depth[::stride, ::stride]
        v, u = np.nonzero(sub > 0)
        points.append(backproject(np.stack([u, v], axis=1) * stride, sub[v, u], T_world_cam,
                                  intrinsics))
    return np.concatenate(points) if points else np.zeros((0, 3))


def model_cloud(points: np.ndarray, voxel_m: float) -> Any:
    """The model `points` [N, 3] world as the open3d cloud views are registered to:
    `voxel_m` apart, with normals (built once for all of a run's registrations)."""
    import open3d as o3d

    model = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(
        np.asarray(points, float).reshape(-1, 3)))
    model = model.voxel_down_sample(voxel_m)
    if model.has_points():
        model.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=4 * voxel_m,
                                                                    max_nn=30))
    return model


def near_view(points: np.ndarray, T_world_cam: np.ndarray, intrinsics: Intrinsics,
              conf: dict[str, Any]) -> np.ndarray:
    """[N] bool: the model `points` [N, 3] world that a view registered from near
    `T_world_cam` can pair with (`register_view`, `conf` its section): within its
    frustum, out to `max_depth_m`, widened by how far the camera and its belief may be
    off (`max_shift_m`, `max_turn_deg`, the repeatability probe) plus the pairing reach
    and the normals' neighbourhood. The points left out could never be paired, so the
    model of only these registers as the whole one does, and is built in a fraction of
    the time."""
    margin_m = (conf["max_shift_m"] + conf["probe_m"] + conf["max_pair_m"]
                + 4 * conf["voxel_m"])
    half_diagonal = math.hypot(intrinsics.width / intrinsics.fx,
                               intrinsics.height / intrinsics.fy) / 2
    half_angle = math.atan(half_diagonal) + math.radians(conf["max_turn_deg"]
                                                         + 100 * conf["probe_m"])
    centre, axis = T_world_cam[:3, 3], T_world_cam[:3, 2]
    # The cone moved back along its axis so that its side is margin_m outside the frustum's.
    offset = points - (centre - axis * margin_m / math.sin(half_angle))
    along = offset @ axis
    within_angle = along >= np.linalg.norm(offset, axis=1) * math.cos(half_angle)
    near = np.linalg.norm(points - centre, axis=1) <= conf["max_depth_m"] + margin_m
    return within_angle & near


def register_view(depth: np.ndarray, intrinsics: Intrinsics, T_believed: np.ndarray,
                  model: Any, conf: dict[str, Any]) -> Registration:
    """Register `depth` [H, W] (m, 0 = no depth) seen with `intrinsics` to `model` (from
    `model_cloud`), starting at `T_believed` [4, 4] (T_world_cam). Only depth within
    `max_depth_m` counts: a stereo camera's noise grows with the square of the depth.

    Believed only when it is repeatable: from a start `probe_m` off the belief (along
    the camera's x and y, and turned by as many degrees as centimetres) it must end within
    `repeat_m` and `repeat_deg` of the first. A view of one plane, or of a shape that
    lets the camera slide, ends elsewhere each time."""
    import open3d as o3d

    if not model.has_points():  # nothing the capture saw lies where this view looks
        return Registration(T_believed, 0.0, 0.0, False, "the world model has no points "
                            "where the view looks")
    v, u = np.nonzero((depth > 0) & (depth <= conf["max_depth_m"]))
    if len(u) < conf["min_points"]:
        return Registration(T_believed, 0.0, 0.0, False, f"the view has {len(u)} depth "
                            "pixels within max_depth_m (< min_points)")
    in_camera = backproject(np.stack([u, v], axis=1).astype(float), depth[v, u], np.eye(4),
                            intrinsics)
    view = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(in_camera))
    view = view.voxel_down_sample(conf["voxel_m"])

    def icp(start: np.ndarray) -> Any:
        return o3d.pipelines.registration.registration_icp(
            view, model, conf["max_pair_m"], start,
            o3d.pipelines.registration.TransformationEstimationPointToPlane(),
            o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=conf["iterations"]))

    T_believed = np.asarray(T_believed, float)
    result = icp(T_believed)
    T = np.array(result.transformation)
    probe = float(conf["probe_m"])
    nudge = se3(Rotation.from_rotvec([0.0, 0.0, math.radians(100 * probe)]).as_matrix(),
                [probe, probe, 0.0])
    again = np.array(icp(T_believed @ nudge).transformation)
    fitness, rmse = float(result.fitness), float(result.inlier_rmse)
    if fitness < conf["min_fitness"]:
        reason = f"overlap {fitness:.2f} < min_fitness {conf['min_fitness']}"
    elif (_distance_m(T, again) > conf["repeat_m"]
          or _angle_deg(T, again) > conf["repeat_deg"]):
        reason = (f"not repeatable: from {100 * probe:.0f} cm off it ends "
                  f"{1000 * _distance_m(T, again):.1f} mm, {_angle_deg(T, again):.2f} deg away")
    elif (_distance_m(T, T_believed) > conf["max_shift_m"]
          or _angle_deg(T, T_believed) > conf["max_turn_deg"]):
        reason = (f"{1000 * _distance_m(T, T_believed):.1f} mm, "
                  f"{_angle_deg(T, T_believed):.2f} deg from the belief (more than "
                  "max_shift_m / max_turn_deg)")
    else:
        reason = ""
    return Registration(T, fitness, rmse, not reason, reason or "registered")


def _distance_m(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.linalg.norm(A[:3, 3] - B[:3, 3]))


def _angle_deg(A: np.ndarray, B: np.ndarray) -> float:
    return rotation_deg(A[:3, :3], B[:3, :3])
