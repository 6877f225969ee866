"""Initial points for the Gaussians from RGB-D captures: a TSDF fusion near the subject
(open3d `UniformTSDFVolume`; `ScalableTSDFVolume` returns empty clouds with open3d 0.20)
and thinned back-projected depth for the background."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, backproject, optical_axes_convergence


@dataclass
class RGBDView:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] float32 metres, 0 where unknown
    T_world_cam: np.ndarray  # [4, 4]


def fused_points(views: list[RGBDView], K: Intrinsics, conf: dict[str, Any]
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Points [N, 3] and colours [N, 3] in [0, 1] to start the Gaussians from.

    Near the capture focus (where the views' optical axes converge, in a cube of half side
    `focus_cube_fraction` times the mean camera distance) the views are fused in a TSDF
    volume of `voxel` metres and its surface extracted; beyond it (the floor, the walls)
    back-projected depth is thinned to one point per `far_voxel` cell, at most
    `max_far_points`, so the background has Gaussians too.
    """
    focus = optical_axes_convergence([v.T_world_cam for v in views])
    distance = float(np.mean([np.linalg.norm(v.T_world_cam[:3, 3] - focus) for v in views]))
    half = conf["focus_cube_fraction"] * distance
    near_p, near_c = _tsdf_surface(views, K, focus - half, 2 * half, conf)
    if len(near_p) < 100:
        raise InputError(f"RGB-D fusion found only {len(near_p)} surface points near the "
                         "capture focus: the views do not overlap, or their depth is empty")
    far_p, far_c = _far_points(views, K, focus, half, conf)
    points, colors = np.concatenate([near_p, far_p]), np.concatenate([near_c, far_c])
    return points.astype(np.float32), colors.astype(np.float32)


def _tsdf_surface(views: list[RGBDView], K: Intrinsics, origin: np.ndarray, length: float,
                  conf: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    import open3d as o3d

    resolution = int(min(conf["max_resolution"], np.ceil(length / conf["voxel"])))
    volume = o3d.pipelines.integration.UniformTSDFVolume(
        length=length, resolution=resolution, sdf_trunc=4 * length / resolution,
        color_type=o3d.pipelines.integration.TSDFVolumeColorType.RGB8,
        origin=origin.astype(np.float64).reshape(3, 1),
    )
    camera = o3d.camera.PinholeCameraIntrinsic(K.width, K.height, K.fx, K.fy, K.cx, K.cy)
    for view in views:
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(view.rgb)),
            o3d.geometry.Image(np.ascontiguousarray(view.depth.astype(np.float32))),
            depth_scale=1.0, depth_trunc=conf["depth_trunc"], convert_rgb_to_intensity=False)
        volume.integrate(rgbd, camera, np.linalg.inv(view.T_world_cam))
    cloud = volume.extract_point_cloud()
    return np.asarray(cloud.points), np.asarray(cloud.colors)


def _far_points(views: list[RGBDView], K: Intrinsics, focus: np.ndarray, half: float,
                conf: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    points, colors = [], []
    for view in views:
        v, u = np.nonzero((view.depth > 0) & (view.depth < conf["depth_trunc"]))
        p = backproject(np.stack([u, v], axis=1).astype(float), view.depth[v, u],
                        view.T_world_cam, K)
        outside = np.any(np.abs(p - focus) > half, axis=1)
        points.append(p[outside])
        colors.append(view.rgb[v[outside], u[outside]] / 255.0)
    p, c = np.concatenate(points), np.concatenate(colors)
    if len(p) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3))
    _, first = np.unique(np.floor(p / conf["far_voxel"]).astype(np.int64), axis=0,
                         return_index=True)
    if len(first) > conf["max_far_points"]:
        first = np.random.default_rng(0).choice(first, conf["max_far_points"], replace=False)
    return p[first], c[first]


def nearest_neighbour_distance(points: np.ndarray, k: int = 3) -> np.ndarray:
    """Mean distance [N] to the k nearest other points (the initial Gaussian scale)."""
    from scipy.spatial import cKDTree

    distances, _ = cKDTree(points).query(points, k=k + 1)
    return distances[:, 1:].mean(axis=1)
