"""What the captured views say about empty space: a point that some view's ray passed
before reaching a surface is known free; a point that every view seeing it finds behind
a surface is hidden (inside or behind something); a point no view sees is unobserved.
The planner uses it to keep the camera and its line of sight to the anchor out of things
the detector could not box (shelves cut by the frame, walls, backdrops)."""

from __future__ import annotations

import numpy as np

from photoagent.geometry import Intrinsics, project

FREE, HIDDEN, UNOBSERVED = 0, 1, 2


class FreeSpace:
    def __init__(self, depths: list[tuple[np.ndarray, np.ndarray, Intrinsics]],
                 margin: float = 0.03) -> None:
        """`depths`: (T_world_cam [4, 4], depth [H, W] metres along z, 0 = none, its camera
        K at [H, W]) per view; a point counts as passed when it is `margin` (m) in front of
        the surface."""
        self.depths = depths
        self.margin = margin

    def classify(self, points: np.ndarray) -> np.ndarray:
        """FREE, HIDDEN or UNOBSERVED per world point [N, 3] -> [N] int."""
        points = np.atleast_2d(points)
        seen = np.zeros(len(points), dtype=bool)
        free = np.zeros(len(points), dtype=bool)
        for T, depth, K in self.depths:
            uv, z = project(points, T, K)
            u = np.floor(uv[:, 0]).astype(int)
            v = np.floor(uv[:, 1]).astype(int)
            inside = (z > 0) & (u >= 0) & (v >= 0) & (u < K.width) & (v < K.height)
            surface = np.zeros(len(points))
            surface[inside] = depth[v[inside], u[inside]]
            measured = inside & (surface > 0)
            seen |= measured
            free |= measured & (z < surface - self.margin)
        return np.where(free, FREE, np.where(seen, HIDDEN, UNOBSERVED))
