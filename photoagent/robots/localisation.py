"""The mobile base localises itself against its map: each new lidar scan is matched to
the scans it took during the capture (the map it built), so its odometry drift stops
growing while it drives (`robot.localisation`).

The match is a planar ICP from the odometry's pose: each hit is paired with its nearest
map hit, within `match_m`; where the map hits around that one lie on a line (a wall, a
shelf's side), only the distance across the line counts (point to line), elsewhere (a
table leg, a corner) the distance itself (point to point). Huber weights keep outliers
(something that moved, a person) from pulling, and the odometry pose is a prior of
`prior_m` and `prior_deg`, so a scan that pins down only some directions (one long wall)
moves the pose only along those.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

_LINE_NEIGHBOURS = 5  # map hits whose spread decides whether a hit lies on a line
_LINE_RATIO = 0.1  # ... the smaller spread under this share of the larger: a line


@dataclass(frozen=True)
class ScanMap:
    """The hits the base's lidar took during the capture, with the line each lies on."""

    hits: np.ndarray  # [M, 2] world
    normals: np.ndarray  # [M, 2] unit, across the line; zero where no line fits
    tree: cKDTree

    @classmethod
    def from_hits(cls, hits: np.ndarray, line_m: float) -> ScanMap:
        """`hits` [M, 2] world; a hit's line is fitted to its neighbours within `line_m`."""
        hits = np.asarray(hits, float).reshape(-1, 2)
        tree = cKDTree(hits)
        normals = np.zeros_like(hits)
        k = min(_LINE_NEIGHBOURS, len(hits))
        distances, neighbours = tree.query(hits, k=k)
        for i, (d, idx) in enumerate(zip(np.atleast_2d(distances), np.atleast_2d(neighbours),
                                         strict=True)):
            near = hits[idx[d <= line_m]]
            if len(near) < 3:
                continue
            spread, axes = np.linalg.eigh(np.cov((near - near.mean(0)).T))
            if spread[0] <= _LINE_RATIO * spread[1]:
                normals[i] = axes[:, 0]
        return cls(hits, normals, tree)


def to_base_frame(hits: np.ndarray, base: np.ndarray) -> np.ndarray:
    """[S, 2] in the base's frame of `hits` [S, 2] world placed from base pose `base` [3]."""
    c, s = math.cos(base[2]), math.sin(base[2])
    return (np.asarray(hits) - base[:2]) @ np.array([[c, -s], [s, c]])


def to_world(local: np.ndarray, base: np.ndarray) -> np.ndarray:
    """[S, 2] world of `local` [S, 2] in the frame of base pose `base` [3]."""
    c, s = math.cos(base[2]), math.sin(base[2])
    return base[:2] + local @ np.array([[c, s], [-s, c]])


def localise(local: np.ndarray, odometry: np.ndarray, scan_map: ScanMap,
             conf: dict[str, Any]) -> np.ndarray | None:
    """The base pose [3] (x, y m; yaw rad) that lays the scan `local` [S, 2] (base frame)
    on the map, starting from the odometry's pose `odometry` [3]; None when fewer than
    `min_matches` hits find a map hit or the match is further from the odometry than
    `max_correction_m` / `max_correction_deg` (then the odometry is all it has)."""
    local = np.asarray(local, float).reshape(-1, 2)
    pose = np.asarray(odometry, float).copy()
    prior = np.diag([conf["prior_m"] ** -2, conf["prior_m"] ** -2,
                     math.radians(conf["prior_deg"]) ** -2])
    noise = float(conf["noise_m"])
    for _ in range(int(conf["iterations"])):
        world = to_world(local, pose)
        distance, index = scan_map.tree.query(world, distance_upper_bound=conf["match_m"])
        found = np.isfinite(distance)
        if found.sum() < conf["min_matches"]:
            return None
        rows, residuals = _residuals(local[found], world[found], index[found], pose, scan_map)
        weights = np.minimum(1.0, noise / np.maximum(np.abs(residuals), 1e-12))  # Huber
        H = (rows * weights[:, None]).T @ rows / noise ** 2 + prior
        g = (rows * weights[:, None]).T @ residuals / noise ** 2 + prior @ (pose - odometry)
        step = -np.linalg.solve(H, g)
        pose += step
        if np.linalg.norm(step[:2]) < 1e-5 and abs(step[2]) < 1e-5:
            break
    shift = float(np.linalg.norm(pose[:2] - odometry[:2]))
    turn = math.degrees(abs(pose[2] - odometry[2]))
    if shift > conf["max_correction_m"] or turn > conf["max_correction_deg"]:
        return None
    return pose


def _residuals(local: np.ndarray, world: np.ndarray, index: np.ndarray, pose: np.ndarray,
               scan_map: ScanMap) -> tuple[np.ndarray, np.ndarray]:
    """The residual rows' Jacobians [R, 3] (d/dx, d/dy, d/dyaw) and residuals [R]: one
    row across the line for a hit whose map hit lies on one, two (x and y) otherwise."""
    target = scan_map.hits[index]
    normal = scan_map.normals[index]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d_yaw = local @ np.array([[-s, c], [-c, -s]])  # d(world)/d(yaw), [S, 2]
    on_line = np.any(normal != 0, axis=1)
    delta = world - target
    n = normal[on_line]
    line_rows = np.column_stack([n, np.sum(n * d_yaw[on_line], axis=1)])
    line_res = np.sum(n * delta[on_line], axis=1)
    off = ~on_line
    x_rows = np.column_stack([np.ones(off.sum()), np.zeros(off.sum()), d_yaw[off, 0]])
    y_rows = np.column_stack([np.zeros(off.sum()), np.ones(off.sum()), d_yaw[off, 1]])
    return (np.concatenate([line_rows, x_rows, y_rows]),
            np.concatenate([line_res, delta[off, 0], delta[off, 1]]))
