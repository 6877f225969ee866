"""From pixels to world points and boxes: masks lifted with depth, merged across views,
summarised by outlier-robust boxes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from photoagent.geometry import Intrinsics, backproject, project, trimmed_bounds


@dataclass(frozen=True)
class Box3D:
    center: np.ndarray  # [3] world, the centre of the axis-aligned box
    extent: np.ndarray  # [3] metres, the axis-aligned box's sides
    yaw: float  # radians, the heading of the oriented box's longer horizontal side
    obb_extent: np.ndarray  # [3] metres, the oriented box's sides (long, short, height)

    def corners(self) -> np.ndarray:
        """The axis-aligned box's 8 corners [8, 3] world."""
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        return self.center + 0.5 * signs * self.extent


def box_overlap(a: Box3D, b: Box3D) -> float:
    """The share of the smaller axis-aligned box's volume that lies in both."""
    low = np.maximum(a.center - a.extent / 2, b.center - b.extent / 2)
    high = np.minimum(a.center + a.extent / 2, b.center + b.extent / 2)
    both = float(np.prod(np.maximum(high - low, 0)))
    return both / max(min(float(np.prod(a.extent)), float(np.prod(b.extent))), 1e-12)


def mask_points(mask: np.ndarray, depth: np.ndarray, T_world_cam: np.ndarray, K: Intrinsics,
                erode_px: int = 1) -> np.ndarray:
    """World points [N, 3] of the pixels in `mask` [H, W] bool with a depth [H, W] in
    metres (0 or non-finite: unknown). The mask is eroded first so that silhouette pixels,
    whose depth may belong to what is behind, are left out."""
    import cv2

    if erode_px > 0:
        kernel = np.ones((2 * erode_px + 1, 2 * erode_px + 1), np.uint8)
        eroded = cv2.erode(mask.astype(np.uint8), kernel).astype(bool)
        mask = eroded if eroded.sum() >= 20 else mask  # thin objects keep their pixels
    valid = mask & np.isfinite(depth) & (depth > 0)
    v, u = np.nonzero(valid)
    if len(u) == 0:
        return np.zeros((0, 3))
    return backproject(np.stack([u + 0.5, v + 0.5], axis=1), depth[v, u], T_world_cam, K)


def robust_box(points: np.ndarray, floor_z: float | None = None, trim: float = 0.005) -> Box3D:
    """The box of `points` [N, 3] world with the `trim` share of outliers cut at each end
    of each axis. `floor_z`, the top of the surface the object rests on, bounds the box
    from below: the views never see an object's underside, so its points stop short of
    the support."""
    lo, hi = trimmed_bounds(points, floor_z, trim)
    xy = points[:, :2] - np.median(points[:, :2], axis=0)
    cov = np.cov(xy.T) if len(points) > 2 else np.eye(2)
    _, vectors = np.linalg.eigh(cov)
    major = vectors[:, -1]
    yaw = float(np.arctan2(major[1], major[0]))
    rot = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
    local = xy @ rot.T
    long_short = np.quantile(local, 1 - trim, axis=0) - np.quantile(local, trim, axis=0)
    return Box3D(center=(lo + hi) / 2, extent=hi - lo, yaw=yaw,
                 obb_extent=np.array([long_short[0], long_short[1], hi[2] - lo[2]]))


def box_in_view(box: Box3D, T_world_cam: np.ndarray, K: Intrinsics
                ) -> tuple[np.ndarray, np.ndarray] | None:
    """The normalised 2D box [4] (x0, y0, x1, y1, clipped to the image) of the 3D box's
    corners and its centre's normalised position [2] in the view; None when the box is
    behind the camera."""
    uv, z = project(box.corners(), T_world_cam, K)
    center_uv, center_z = project(box.center, T_world_cam, K)
    if np.any(z <= 0) or center_z[0] <= 0:
        return None
    lo = np.clip(uv.min(axis=0), 0, [K.width, K.height])
    hi = np.clip(uv.max(axis=0), 0, [K.width, K.height])
    xyxy = np.concatenate([K.to_normalized(lo), K.to_normalized(hi)])
    return xyxy, K.to_normalized(center_uv[0])

