"""Object discovery from geometry alone, needing no learned weights: the support planes
are removed by RANSAC, what stands on them is clustered by DBSCAN, and each cluster gets
a robust 3D box. The cluster where the capture cameras were aimed is the likely subject."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.perception.lift import Box3D, robust_box


@dataclass(frozen=True)
class Cluster:
    points: np.ndarray  # [N, 3] world
    box: Box3D


_MIN_SUPPORT_FILL = 0.5  # share of a support plane's footprint its inliers cover


@dataclass(frozen=True)
class Discovery:
    clusters: list[Cluster]
    planes: list[dict[str, Any]]  # each removed plane: normal, offset, inliers, horizontal


def discover(points: np.ndarray, focus: np.ndarray, radius: float, conf: dict[str, Any]
             ) -> Discovery:
    """Clusters of the world `points` [N, 3] within `radius` of `focus` [3] once the large
    planes (the table, the floor, walls, a backdrop) are taken out."""
    import open3d as o3d

    if hasattr(o3d.utility, "random"):
        o3d.utility.random.seed(0)  # RANSAC: the same planes on every run
    near = points[np.linalg.norm(points - focus, axis=1) < radius]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(near.astype(np.float64)))
    cloud = cloud.voxel_down_sample(conf["voxel"])
    total = len(cloud.points)
    planes: list[dict[str, Any]] = []
    for _ in range(conf["max_planes"]):
        if len(cloud.points) < 100:
            break
        (a, b, c, d), inliers = cloud.segment_plane(conf["plane_distance"], 3, 500)
        share = len(inliers) / len(cloud.points)
        horizontal = abs(c) > np.cos(np.radians(conf["horizontal_tolerance_deg"]))
        # Of what is left, and of everything: once the table is out, the top of a flat
        # object can be a large share of the rest, but it is no support.
        if share < conf["min_plane_share"] or len(inliers) < conf["min_plane_total_share"] * total:
            break
        height = float(-d / c) if horizontal else None
        xy = np.asarray(cloud.points)[inliers][:, :2]
        low, high = np.quantile(xy, 0.01, axis=0), np.quantile(xy, 0.99, axis=0)
        area = float(np.prod(np.maximum(high - low, conf["voxel"])))
        planes.append({"normal": [float(a), float(b), float(c)], "offset": float(d),
                       "inliers": len(inliers), "horizontal": bool(horizontal),
                       "height": height,
                       # where the plane is: a book's top holds up nothing beside the book
                       "footprint": [*low.round(4).tolist(), *high.round(4).tolist()],
                       # how much of it is surface: a table top is mostly filled, a plane
                       # through slices of several objects at one height is not
                       "fill": round(min(1.0, len(inliers) * conf["voxel"] ** 2 / area), 3)})
        cloud = cloud.select_by_index(inliers, invert=True)
    remaining = np.asarray(cloud.points)
    if len(remaining) == 0:
        return Discovery([], planes)
    labels = np.asarray(cloud.cluster_dbscan(conf["cluster_eps"], conf["cluster_min_points"]))
    clusters = []
    for label in range(labels.max() + 1):
        members = remaining[labels == label]
        if len(members) < conf["min_cluster_points"]:
            continue
        clusters.append(Cluster(members, robust_box(members, support_below(members, planes))))
    clusters.sort(key=lambda c: float(np.linalg.norm(c.box.center - focus)))
    return Discovery(clusters, planes)


def support_below(points: np.ndarray, planes: list[dict[str, Any]]) -> float | None:
    """The height of the highest horizontal plane at or below the points' lowest ones
    that is mostly surface and whose footprint (with 2 cm to spare) holds the points'
    middle."""
    bottom = float(np.quantile(points[:, 2], 0.02))
    middle = np.median(points[:, :2], axis=0)
    below = [p["height"] for p in planes if p["horizontal"] and p["height"] <= bottom + 0.02
             and p["fill"] >= _MIN_SUPPORT_FILL
             and np.all(middle >= np.subtract(p["footprint"][:2], 0.02))
             and np.all(middle <= np.add(p["footprint"][2:], 0.02))]
    return max(below) if below else None


def focus_cluster(boxes: list[Box3D], focus: np.ndarray) -> int | None:
    """Index of the box where the capture was aimed: the one nearest the point the
    optical axes converge on (0 inside the box)."""
    if not boxes:
        return None
    gaps = [float(np.linalg.norm(np.maximum(np.abs(focus - b.center) - b.extent / 2, 0)))
            for b in boxes]
    return int(np.argmin(gaps))
