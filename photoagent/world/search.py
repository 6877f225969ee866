"""Where to look for what the capture did not show (issue 42): the views that search for
an object the instruction names and detect did not find, found only unsure, or saw
mostly from one side.

The search is the coverage planner's greedy choice (coverage.greedy_views) over other
target points:
- a named thing not found: points on and just above the support around the capture's
  focus that no capture view observed, in front of or at the depth it measured there
  (space behind an occluder, past the table's far edge, outside every frustum). A point
  a view saw empty or on a surface is known; one behind what it saw is not.
- a named thing found unsure or mostly unseen: points on its box's top and sides, each
  wanted from two views.
Candidate views stand on a ring around the focus at the capture's distance, every
`RING_STEP_DEG` of azimuth, at the capture's elevation and higher, looking at the focus;
each is rendered in the world model as a planned view (coverage.sees): a point behind the
surface the model shows there stays hidden, so the views go around occluders, not through
them.

Frames: world z up, OpenCV cameras, poses `T_world_cam` [4, 4] (DESIGN.md §3); a view's
spherical x is around the focus with theta from the world x axis (psi = 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from photoagent.geometry import (
    Intrinsics,
    Spherical,
    pose_to_spherical,
    project,
    spherical_to_look_at,
)
from photoagent.world.coverage import DepthView, NextView, greedy_views, sees

if TYPE_CHECKING:
    from photoagent.world.model import WorldModel

RING_STEP_DEG = 30.0
RAISE_DEG = (0.0, 25.0, 50.0)  # elevations above the capture's median
MAX_ELEVATION_DEG = 80.0
HEIGHTS = (0.02, 0.08, 0.16)  # target points above the support, in units of `scale`
DEPTH_TOLERANCE = 0.05  # a share of the depth, as coverage's
MIN_GAIN = 0.02  # a search view must show at least this share of the targets


def observed(views: list[DepthView], points: np.ndarray, tolerance: float = DEPTH_TOLERANCE
             ) -> np.ndarray:
    """[N] int: how many of the capture `views` observed each world point of `points`
    [N, 3]: inside the frustum, and no farther than the depth the view measured there
    (a point in front of it lies in space the view saw empty; a point on it, the
    surface). A point behind the measured surface, or where the view knows no depth, is
    unobserved by that view."""
    counts = np.zeros(len(points), int)
    for view in views:
        K = view.K
        uv, z = project(points, view.T_world_cam, K)
        iu, iv = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
        inside = (z > 0) & (iu >= 0) & (iv >= 0) & (iu < K.width) & (iv < K.height)
        far = np.zeros(len(points))
        far[inside] = view.window()[1][iv[inside], iu[inside]]  # the largest depth near
        counts += inside & (far > 0) & (z <= far * (1 + tolerance))
    return counts


def unseen_support(views: list[DepthView], focus: np.ndarray, radius: float,
                   support_z: float, scale: float, spacing: float) -> np.ndarray:
    """[M, 3] world points on and above the support (at `HEIGHTS` x `scale` over
    `support_z`) within `radius` of the focus [3] in the plane, on a grid of `spacing`,
    that no capture view observed (`observed`)."""
    steps = np.arange(-radius, radius + 1e-9, spacing)
    gx, gy = np.meshgrid(steps, steps)
    disk = gx**2 + gy**2 <= radius**2
    xy = np.stack([gx[disk], gy[disk]], 1) + focus[:2]
    points = np.concatenate([np.column_stack([xy, np.full(len(xy), support_z + h * scale)])
                             for h in HEIGHTS])
    return points[observed(views, points) == 0]


def box_surface(center: np.ndarray, extent: np.ndarray, per_side: int = 6) -> np.ndarray:
    """[M, 3] points on the top and the four sides of the axis-aligned box (centre and
    extent [3], world), `per_side` x `per_side` on each; the bottom stands on the support."""
    t = (np.arange(per_side) + 0.5) / per_side - 0.5  # [-0.5, 0.5)
    a, b = (g.ravel() for g in np.meshgrid(t, t))
    half = np.full_like(a, 0.5)
    faces = [np.stack([a, b, half], 1)]
    for axis in (0, 1):
        for sign in (-1.0, 1.0):
            face = np.stack([a, b, np.zeros_like(a)], 1)
            other = 1 - axis
            face[:, axis], face[:, other], face[:, 2] = sign * 0.5, a, b
            faces.append(face)
    return center + np.concatenate(faces) * extent


def seen_share(views: list[DepthView], center: np.ndarray, extent: np.ndarray) -> float:
    """The share of an object's box surface (`box_surface`) that some capture view
    observed."""
    return float((observed(views, box_surface(center, extent)) > 0).mean())


def ring_views(focus: np.ndarray, capture_poses: list[np.ndarray]) -> list[tuple[Spherical, str]]:
    """Candidate views around the focus [3] (theta from the world x axis): on a ring at
    the capture views' median distance, every `RING_STEP_DEG` of azimuth, at their
    median elevation and `RAISE_DEG` above it."""
    xs = [pose_to_spherical(T, focus, 0.0) for T in capture_poses]
    rho = float(np.median([x.rho for x in xs]))
    phi0 = float(np.median([x.phi for x in xs]))
    out = []
    for raise_deg in RAISE_DEG:
        phi = min(phi0 + math.radians(raise_deg), math.radians(MAX_ELEVATION_DEG))
        for theta_deg in np.arange(0.0, 360.0, RING_STEP_DEG):
            out.append((Spherical(rho, math.radians(theta_deg), phi),
                        f"around the focus at azimuth {theta_deg:.0f} deg, elevation "
                        f"{math.degrees(phi):.0f} deg"))
    return out


def search_views(model: WorldModel, K: Intrinsics, focus: np.ndarray, points: np.ndarray,
                 have: np.ndarray, need: int, capture_poses: list[np.ndarray],
                 max_views: int, allowed: Callable[[np.ndarray], bool] | None = None
                 ) -> list[NextView]:
    """At most `max_views` views (`ring_views` around `focus` [3], rendered at `K`, a
    small camera) chosen greedily to see the target `points` [N, 3] `need` times each
    (`have` [N]: how often the capture saw them); each must show at least `MIN_GAIN` of
    the targets, and `allowed(T_world_cam)` must accept it (the robot can take it)."""
    if not len(points):
        return []
    options = []
    for x, why in ring_views(focus, capture_poses):
        T = spherical_to_look_at(focus, x, 0.0)
        rendered = model.render(T, K)
        depth = np.where(rendered.alpha >= 0.5, rendered.depth, 0.0).astype(np.float32)
        planned = DepthView(T, K, depth, planned=True)
        options.append((x, why, T, sees(planned, planned.window(), points, DEPTH_TOLERANCE)))
    chosen = greedy_views(options, have, need, 1.0, max_views, allowed)
    return [v for v in chosen if v.gain >= MIN_GAIN]
