"""The surface of a set of voxels as few triangles: each face between a solid voxel and an
empty one, faces in one plane merged into rectangles (runs along one axis, then equal
runs across the next). A planning scene of half a million voxels becomes tens of
thousands of triangles, which pybullet builds into a collision mesh in a fraction of a
second (one triangle box per voxel took seconds and hundreds of MB per client)."""

from __future__ import annotations

import numpy as np


def surface_mesh(cells: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """cells: [C, 3] int voxel indices (world corner = index * size). Returns vertices
    [4Q, 3] world and triangles [2Q, 3] (indices), Q rectangles."""
    if len(cells) == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    lower = cells.min(axis=0) - 1
    grid = np.zeros(cells.max(axis=0) - lower + 2, bool)
    grid[tuple((cells - lower).T)] = True
    quads = []
    for axis in range(3):
        u, v = [a for a in range(3) if a != axis]
        for side in (-1, 1):
            faces = grid & ~np.roll(grid, -side, axis=axis)  # the neighbour there is empty
            rects = _rectangles(np.argwhere(faces), axis, u, v)
            plane = rects[:, 0] + (side > 0)
            corners = np.zeros((len(rects), 4, 3))
            corners[:, :, axis] = plane[:, None]
            corners[:, :, u] = rects[:, [1, 2, 2, 1]]
            corners[:, :, v] = rects[:, [3, 3, 4, 4]]
            quads.append(corners)
    quads = np.concatenate(quads)
    vertices = ((quads.reshape(-1, 3) + lower) * size)
    first = np.arange(len(quads))[:, None] * 4
    triangles = np.concatenate([first + [0, 1, 2], first + [0, 2, 3]], axis=1).reshape(-1, 3)
    return vertices, triangles


def _rectangles(faces: np.ndarray, axis: int, u: int, v: int) -> np.ndarray:
    """Unit faces [F, 3] (grid indices) in planes across `axis` merged into rectangles
    [R, 5] int: plane, u from, u to (exclusive), v from, v to."""
    if len(faces) == 0:
        return np.zeros((0, 5), np.int64)
    a, fu, fv = faces[:, axis], faces[:, u], faces[:, v]
    order = np.lexsort((fu, fv, a))
    a, fu, fv = a[order], fu[order], fv[order]
    start = np.ones(len(a), bool)
    start[1:] = (a[1:] != a[:-1]) | (fv[1:] != fv[:-1]) | (fu[1:] != fu[:-1] + 1)
    first = np.flatnonzero(start)
    last = np.append(first[1:], len(a)) - 1
    runs = np.stack([a[first], fu[first], fu[last] + 1, fv[first]], axis=1)  # along u
    order = np.lexsort((runs[:, 3], runs[:, 2], runs[:, 1], runs[:, 0]))
    runs = runs[order]
    start = np.ones(len(runs), bool)
    start[1:] = ((runs[1:, :3] != runs[:-1, :3]).any(axis=1)
                 | (runs[1:, 3] != runs[:-1, 3] + 1))
    first = np.flatnonzero(start)
    last = np.append(first[1:], len(runs)) - 1
    return np.column_stack([runs[first, :3], runs[first, 3], runs[last, 3] + 1])
