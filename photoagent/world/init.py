"""Initial Gaussians for RGB-D captures: the views' depth fused into cells the size of a
few training pixels.

Every pixel with a depth is back-projected; points are grouped into cubic cells whose side
is `cell_pixels` times the footprint of a training pixel at the point's depth (rounded to
a power of two, so a surface seen from near and far keeps cells of one size per octave),
and each cell becomes one Gaussian at the mean position and colour of its points, with a
scale of `scale_fraction` of the cell. Near surfaces get small Gaussians and the far walls
large ones, as the images resolve them, and colours stay those of the pixels. (A TSDF
surface, which this replaced, averages colours across views over its voxels, and its
nearest-neighbour scales left gaps: about 1 dB lower held-out PSNR after training.)
With `edge_ratio` set, pixels on depth discontinuities are left out: a depth sensor's
flying pixels lie there (simulated depth has none, and its edge pixels are true).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import cv2
import numpy as np
import torch

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics, backproject, project
from photoagent.world.gaussians import Gaussians

_BASE_CELL_M = 1e-3  # cell sides are this times a power of two
_CELL_GROWTH = 1.25  # coarsening step while the cells do not fit the budget


@dataclass
class RGBDView:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray | None  # [H, W] float32 metres, 0 where unknown; None: RGB only
    T_world_cam: np.ndarray  # [4, 4]


@dataclass
class FusedPoints:
    points: np.ndarray  # [N, 3] world
    colors: np.ndarray  # [N, 3] in [0, 1]
    scales: np.ndarray  # [N] metres: the initial Gaussian scale
    cell_pixels: float  # the cell side used, in training pixels


def resized(view: RGBDView, K: Intrinsics) -> RGBDView:
    """The view at the resolution of `K`: colour area-averaged, depth by nearest pixel
    (an average across a depth edge would be a surface that is not there)."""
    size = (K.width, K.height)
    return RGBDView(cv2.resize(view.rgb, size, interpolation=cv2.INTER_AREA),
                    None if view.depth is None
                    else cv2.resize(view.depth, size, interpolation=cv2.INTER_NEAREST),
                    view.T_world_cam)


def fused_points(views: list[RGBDView], K: Intrinsics, budget: int, conf: dict[str, Any]
                 ) -> FusedPoints:
    """At most `budget` Gaussians' worth of fused points from RGB-D `views` at the
    intrinsics `K` (the training resolution, whose pixels size the cells); cells start
    at `cell_pixels` and grow by steps of 1.25 until they fit the budget."""
    points, colors, footprint = [], [], []
    for view in views:
        depth = view.depth
        valid = (depth > 0) & (depth < conf["depth_trunc"])
        if conf["edge_ratio"] is not None:
            valid &= ~depth_edges(depth, conf["edge_ratio"])
        v, u = np.nonzero(valid)
        z = depth[v, u].astype(float)
        points.append(backproject(np.stack([u, v], axis=1).astype(float), z,
                                  view.T_world_cam, K))
        colors.append(view.rgb[v, u] / 255.0)
        footprint.append(z / K.fx)
    p, c, f = np.concatenate(points), np.concatenate(colors), np.concatenate(footprint)
    if len(p) < 100:
        raise InputError(f"RGB-D fusion found only {len(p)} points with depth: the views' "
                         "depth is empty or beyond reconstruct.init.depth_trunc")
    cell_pixels = float(conf["cell_pixels"])
    while True:
        size = _BASE_CELL_M * 2.0 ** np.round(np.log2(cell_pixels * f / _BASE_CELL_M))
        key = np.concatenate([np.log2(size / _BASE_CELL_M).round()[:, None],
                              np.floor(p / size[:, None])], axis=1).astype(np.int64)
        _, cell, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        if len(counts) <= budget:
            break
        cell_pixels *= _CELL_GROWTH

    def mean(values: np.ndarray) -> np.ndarray:
        return np.stack([np.bincount(cell, values[:, i], len(counts)) for i in
                         range(values.shape[1])], axis=1) / counts[:, None]

    cell_size = np.bincount(cell, size, len(counts)) / counts
    return FusedPoints(mean(p).astype(np.float32), mean(c).astype(np.float32),
                       (conf["scale_fraction"] * cell_size).astype(np.float32), cell_pixels)


def depth_edges(depth: np.ndarray, ratio: float) -> np.ndarray:
    """[H, W] True where the depth jumps by more than `ratio` of itself within 3x3 pixels
    (the border of a hole counts)."""
    kernel = np.ones((3, 3), np.uint8)
    d = depth.astype(np.float32)
    return (cv2.dilate(d, kernel) - cv2.erode(d, kernel)) > ratio * d


def nearest_neighbour_distance(points: np.ndarray, k: int = 3) -> np.ndarray:
    """Mean distance [N] to the k nearest other points (the initial Gaussian scale)."""
    from scipy.spatial import cKDTree

    distances, _ = cKDTree(points).query(points, k=k + 1)
    return distances[:, 1:].mean(axis=1)


@dataclass
class SkyShell:
    points: np.ndarray  # [N, 3] world, on the sphere
    colors: np.ndarray  # [N, 3] in [0, 1]
    scales: np.ndarray  # [N] metres
    center: np.ndarray  # [3] world: the cameras' centroid
    radius: float  # metres


def sky_shell(views: list[RGBDView], cameras: list[Intrinsics], points: np.ndarray,
              conf: dict[str, Any]) -> SkyShell:
    """Gaussians on a sphere around the cameras' centroid, `radius_factor` times as far as
    the farthest camera or scene point (the 95th percentile of `points` [M, 3] world), for
    the sky and far background, which have no SfM points: with nothing there, the
    background colour shows. Directions are a Fibonacci lattice `pixels` training pixels
    apart (at the median focal length) that some view sees, or nearly (each at its
    intrinsics in `cameras`); each takes the mean colour of the views' pixels along it,
    and a scale of `scale_fraction` of the spacing."""
    centers = np.stack([v.T_world_cam[:3, 3] for v in views])
    center = centers.mean(axis=0)
    reach = np.linalg.norm(centers - center, axis=1).max()
    if len(points):
        reach = max(reach, float(np.percentile(np.linalg.norm(points - center, axis=1), 95)))
    radius = conf["radius_factor"] * max(reach, 1e-3)
    # radians between neighbouring directions
    spacing = conf["pixels"] / float(np.median([K.fx for K in cameras]))
    count = int(4 * np.pi / spacing**2)
    i = np.arange(count) + 0.5
    z = 1 - 2 * i / count
    azimuth = np.pi * (1 + 5**0.5) * i
    directions = np.stack([np.sqrt(1 - z**2) * np.cos(azimuth),
                           np.sqrt(1 - z**2) * np.sin(azimuth), z], axis=1)
    shell = center + radius * directions
    total, seen = np.zeros((count, 3)), np.zeros(count)
    margin = int(np.ceil(2 * conf["pixels"]))  # so the frame's border is covered too
    for view, K in zip(views, cameras, strict=True):
        uv, depth = project(shell, view.T_world_cam, K)
        iu, iv = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
        inside = ((depth > 0) & (iu >= -margin) & (iv >= -margin) & (iu < K.width + margin)
                  & (iv < K.height + margin))
        u, v = np.clip(iu[inside], 0, K.width - 1), np.clip(iv[inside], 0, K.height - 1)
        total[inside] += view.rgb[v, u] / 255.0
        seen[inside] += 1
    kept = seen > 0
    return SkyShell(shell[kept].astype(np.float32),
                    (total[kept] / seen[kept, None]).astype(np.float32),
                    np.full(int(kept.sum()), conf["scale_fraction"] * spacing * radius,
                            np.float32), center, float(radius))


def with_sky_shell(g: Gaussians, views: list[RGBDView], cameras: list[Intrinsics],
                   points: np.ndarray, conf: dict[str, Any]) -> tuple[Gaussians, dict[str, Any]]:
    """`g` and, after it, the Gaussians of `sky_shell` (conf: reconstruct.sky) at `g`'s SH
    degree, and what reconstruct.json records of the shell."""
    shell = sky_shell(views, cameras, points, conf)
    sky = Gaussians.from_points(shell.points, shell.colors, shell.scales, g.sh_degree,
                                conf["opacity"])
    joined = Gaussians(*(torch.cat([getattr(g, f.name), getattr(sky, f.name)])
                         for f in fields(Gaussians)))
    return joined, {"gaussians": len(sky), "radius": round(shell.radius, 4),
                    "center": np.round(shell.center, 4).tolist()}
