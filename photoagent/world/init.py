"""Initial points for the Gaussians: RGB-D captures are fused into a TSDF volume (open3d
`UniformTSDFVolume`; `ScalableTSDFVolume` returns empty clouds with open3d 0.20) and its
surface is extracted as a coloured point cloud."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, backproject


@dataclass
class RGBDView:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] float32 metres, 0 where unknown
    T_world_cam: np.ndarray  # [4, 4]


def fused_points(
    views: list[RGBDView], K: Intrinsics, voxel: float, depth_trunc: float,
    max_resolution: int = 320,
) -> tuple[np.ndarray, np.ndarray]:
    """Surface points [N, 3] and colours [N, 3] in [0, 1] of the TSDF fusion of the views.

    The volume is the bounding cube of the back-projected depth (up to `depth_trunc`),
    with voxels of `voxel` metres, coarsened when the cube would need more than
    `max_resolution` voxels a side.
    """
    import open3d as o3d

    lo, hi = _depth_bounds(views, K, depth_trunc)
    length = float(np.max(hi - lo)) + 4 * voxel
    resolution = int(min(max_resolution, np.ceil(length / voxel)))
    volume = o3d.pipelines.integration.UniformTSDFVolume(
        length=length, resolution=resolution, sdf_trunc=4 * length / resolution,
        color_type=o3d.pipelines.integration.TSDFVolumeColorType.RGB8,
        origin=(lo - 2 * voxel).astype(np.float64).reshape(3, 1),
    )
    camera = o3d.camera.PinholeCameraIntrinsic(K.width, K.height, K.fx, K.fy, K.cx, K.cy)
    for view in views:
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(np.ascontiguousarray(view.rgb)),
            o3d.geometry.Image(np.ascontiguousarray(view.depth.astype(np.float32))),
            depth_scale=1.0, depth_trunc=depth_trunc, convert_rgb_to_intensity=False)
        volume.integrate(rgbd, camera, np.linalg.inv(view.T_world_cam))
    cloud = volume.extract_point_cloud()
    points, colors = np.asarray(cloud.points), np.asarray(cloud.colors)
    if len(points) < 100:
        raise InputError(f"RGB-D fusion found only {len(points)} surface points: the views "
                         "do not overlap, or their depth is empty")
    return points.astype(np.float32), colors.astype(np.float32)


def _depth_bounds(views: list[RGBDView], K: Intrinsics, depth_trunc: float):
    chunks = []
    for view in views:
        v, u = np.nonzero((view.depth > 0) & (view.depth < depth_trunc))
        step = max(1, len(u) // 5000)
        uv = np.stack([u[::step], v[::step]], axis=1).astype(float)
        chunks.append(backproject(uv, view.depth[v[::step], u[::step]], view.T_world_cam, K))
    points = np.concatenate(chunks) if chunks else np.zeros((0, 3))
    if len(points) == 0:
        raise InputError(f"no depth within {depth_trunc} m in any view")
    return np.percentile(points, 0.5, axis=0), np.percentile(points, 99.5, axis=0)


def nearest_neighbour_distance(points: np.ndarray, k: int = 3) -> np.ndarray:
    """Mean distance [N] to the k nearest other points (the initial Gaussian scale)."""
    from scipy.spatial import cKDTree

    distances, _ = cKDTree(points).query(points, k=k + 1)
    return distances[:, 1:].mean(axis=1)
