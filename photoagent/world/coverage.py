"""Where the world model can be trusted (issue 20): the coverage of a view, and the views
to capture next when a wanted view's coverage falls short.

A pixel of a view is covered when the world model renders a surface there (alpha at least
`min_alpha`) and that surface point was seen by at least `min_views` capture views: it
projects inside the view's frustum, in front of the camera, at the depth the view holds
there within `depth_tolerance` (a fraction of the depth; the view's depth over the 3x3
pixels around the projection, so a blended silhouette pixel still agrees). A point the
view saw something in front of is occluded there; a point in front of what the view saw
lies in space the view saw empty (a floater). A view on the other side of the surface
(from the normal of the rendered depth) saw its back, not it: seen from behind a subject,
the world model shows the front's Gaussians from the wrong side. Pixels without a surface
are space nobody saw: uncovered. The coverage of a view is the covered share of its frame.

A world model without depth has a sky shell (world/init.py `sky_shell`): Gaussians far
beyond the cameras standing for what is too far for parallax, the sky and the distant
background. Its depth is no measurement, so a view saw a point of the shell when it
looked in the same direction (from its own centre) and saw the shell there too, not
something nearer: from any pose near the cameras the far background renders the same.

Every array here is at a small resolution (`width` pixels across, the camera's aspect):
coverage is a planning figure, scored for many poses. Frames: world z up, OpenCV camera,
poses `T_world_cam` camera-to-world [4, 4] (DESIGN.md §3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.geometry import (
    Intrinsics,
    Spherical,
    backproject,
    camera_center,
    pose_to_spherical,
    project,
    spherical_to_look_at,
    spherical_to_position,
)

if TYPE_CHECKING:
    from photoagent.world.model import WorldModel


# A view more than 120 deg from a surface point's normal saw the other side of it.
BEHIND_COSINE = -0.5
# A rendered point this share of the sky shell's radius from its centre or farther is
# on the shell (its Gaussians have a size, and training moves them a little).
ON_SHELL = 0.8


@dataclass(frozen=True)
class SkyShell:
    """The sky shell of a world model (reconstruct.json `sky`)."""

    center: np.ndarray  # [3] world
    radius: float

    def holds(self, points: np.ndarray) -> np.ndarray:
        """[N] bool: the world points `points` [N, 3] lie on the shell."""
        return np.linalg.norm(points - self.center, axis=1) >= ON_SHELL * self.radius


@dataclass(frozen=True)
class DepthView:
    """A view as coverage sees it: where it was and the depth it holds."""

    T_world_cam: np.ndarray  # [4, 4] camera-to-world
    K: Intrinsics  # of `depth`
    depth: np.ndarray  # [h, w] float32 metres along the optical axis; 0: nothing known
    # A view not taken yet (a next-best-view candidate): where its depth knows nothing,
    # it would see whatever is there (the world model shows that space empty or unknown).
    planned: bool = False

    def window(self) -> tuple[np.ndarray, np.ndarray]:
        """([h, w], [h, w]) the smallest and largest known depth over each pixel's 3x3
        neighbourhood; inf and 0 where none is known."""
        import cv2

        known = self.depth > 0
        kernel = np.ones((3, 3), np.uint8)
        low = cv2.erode(np.where(known, self.depth, np.inf).astype(np.float32), kernel,
                        borderType=cv2.BORDER_REPLICATE)
        high = cv2.dilate(np.where(known, self.depth, 0).astype(np.float32), kernel,
                          borderType=cv2.BORDER_REPLICATE)
        return low, high


@dataclass(frozen=True)
class Coverage:
    """The coverage of one view, with the per-pixel figures (all [h, w] at `K`)."""

    T_world_cam: np.ndarray  # [4, 4] the view scored
    K: Intrinsics  # the small camera the arrays below are at
    share: float  # covered pixels / all pixels of the frame
    mask: np.ndarray  # [h, w] bool: covered
    counts: np.ndarray  # [h, w] int: capture views that saw the pixel's surface
    surface: np.ndarray  # [h, w] bool: the world model renders a surface there
    depth: np.ndarray  # [h, w] float32 metres: the rendered depth (0 without surface)
    rgb: np.ndarray  # [h, w, 3] uint8: the render

    def to_json(self, min_coverage: float) -> dict[str, Any]:
        return {"share": round(self.share, 4), "min": min_coverage,
                "met": bool(self.share >= min_coverage),
                "surface_share": round(float(self.surface.mean()), 4),
                "seen_once_share": round(float((self.counts == 1).mean()), 4)}


class CoverageMap:
    """The capture views' depth, precomputed once, to score the coverage of many poses.

    `views` are the capture views (their depth at a small resolution: photoagent/views.py
    `coverage_depth_views`); a pose is scored by rendering `model` there at `width`
    pixels across."""

    def __init__(self, model: WorldModel, views: list[DepthView], width: int = 96,
                 min_views: int = 2, depth_tolerance: float = 0.05, min_alpha: float = 0.5,
                 sky: SkyShell | None = None):
        if not views:
            raise ValueError("coverage: no capture view to measure coverage against")
        self.model = model
        self.views = views
        self.width = width
        self.min_views = min_views
        self.depth_tolerance = depth_tolerance
        self.min_alpha = min_alpha
        self.sky = sky
        self._windows = [v.window() for v in views]
        # [h, w] bool per view: it saw the sky shell there (over the 3x3 pixels around)
        self._sky_seen = [] if sky is None else [_sees_shell(v, sky) for v in views]

    @classmethod
    def from_config(cls, model: WorldModel, views: list[DepthView], conf: dict[str, Any],
                    sky: SkyShell | None = None) -> CoverageMap:
        """From config `solve.coverage`; `sky`: the world model's sky shell, if any."""
        return cls(model, views, conf["width"], conf["min_views"], conf["depth_tolerance"],
                   conf["min_alpha"], sky)

    def small(self, K: Intrinsics) -> Intrinsics:
        """The camera `K` at the scoring resolution (`width` across, `K`'s aspect)."""
        return small_camera(K, self.width)

    def render(self, T_world_cam: np.ndarray, K: Intrinsics
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The world model at the pose, at `K`: rgb [h, w, 3] uint8, depth [h, w] float32
        (0 without surface) and the surface mask [h, w] bool."""
        view = self.model.render(T_world_cam, K)
        surface = view.alpha >= self.min_alpha
        return view.rgb, np.where(surface, view.depth, 0.0).astype(np.float32), surface

    def score(self, T_world_cam: np.ndarray, K: Intrinsics) -> Coverage:
        """The coverage of the view `T_world_cam` [4, 4] with the camera `K` (any size:
        it is scored at `small(K)`)."""
        small = self.small(K)
        rgb, depth, surface = self.render(T_world_cam, small)
        points = pixel_points(depth, T_world_cam, small)  # [h*w, 3] world
        normals = surface_normals(points.reshape(*depth.shape, 3), surface,
                                  camera_center(T_world_cam)).reshape(-1, 3)
        counts = self.count(points, normals, camera_center(T_world_cam))
        counts = counts.reshape(depth.shape) * surface
        mask = counts >= self.min_views
        return Coverage(T_world_cam, small, float(mask.mean()), mask, counts, surface, depth,
                        rgb)

    def count(self, points: np.ndarray, normals: np.ndarray, eye: np.ndarray) -> np.ndarray:
        """[N] int: how many of the views saw each world point of `points` [N, 3] from
        the side its normal (`normals` [N, 3], zero: unknown) points to; a point on the
        sky shell, in its direction from `eye` [3] (the camera that sees the points)."""
        far = self.sky.holds(points) if self.sky is not None else np.zeros(len(points), bool)
        near_points, near_normals, directions = points[~far], normals[~far], points[far] - eye
        counts = np.zeros(len(points), dtype=int)
        for i, (view, window) in enumerate(zip(self.views, self._windows, strict=True)):
            counts[~far] += sees(view, window, near_points, self.depth_tolerance, near_normals)
            if len(directions):
                counts[far] += looked_at_shell(view, self._sky_seen[i], directions)
        return counts


def sees(view: DepthView, window: tuple[np.ndarray, np.ndarray], points: np.ndarray,
         tolerance: float, normals: np.ndarray | None = None) -> np.ndarray:
    """[N] bool: `view` saw each world point of `points` [N, 3]: inside its frustum, on
    the side of the surface its normal points to (`normals` [N, 3] world, zero or None:
    unknown, not tested), and at the depth it holds there (`window`: DepthView.window())
    within `tolerance` of the depth; a planned view also sees points where it knows no
    depth, and points in front of what it knows (the world model shows them in free
    space)."""
    K = view.K
    uv, z = project(points, view.T_world_cam, K)
    iu, iv = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
    inside = (z > 0) & (iu >= 0) & (iv >= 0) & (iu < K.width) & (iv < K.height)
    if normals is not None:  # clearly behind the surface (noisy depth tilts normals)
        ray = camera_center(view.T_world_cam) - points
        cosine = (ray * normals).sum(axis=1) / np.maximum(np.linalg.norm(ray, axis=1), 1e-9)
        inside &= cosine >= BEHIND_COSINE
    low, high = np.full(len(points), np.inf), np.zeros(len(points))
    low[inside], high[inside] = window[0][iv[inside], iu[inside]], window[1][iv[inside],
                                                                            iu[inside]]
    near = z <= high * (1 + tolerance)
    if view.planned:
        return inside & (np.isinf(low) | near)
    return inside & near & (z >= low * (1 - tolerance))


def _sees_shell(view: DepthView, sky: SkyShell) -> np.ndarray:
    """[h, w] bool: `view` saw the sky shell at a pixel or one of its 8 neighbours."""
    import cv2

    points = pixel_points(view.depth, view.T_world_cam, view.K)
    on = (sky.holds(points) & (view.depth.ravel() > 0)).reshape(view.depth.shape)
    return cv2.dilate(on.astype(np.uint8), np.ones((3, 3), np.uint8),
                      borderType=cv2.BORDER_REPLICATE).astype(bool)


def looked_at_shell(view: DepthView, sky_seen: np.ndarray, directions: np.ndarray
                    ) -> np.ndarray:
    """[N] bool: `view` looked along each of `directions` [N, 3] world (inside its
    frustum) and saw the sky shell there (`sky_seen` [h, w], _sees_shell)."""
    K = view.K
    uv, z = project(camera_center(view.T_world_cam) + directions, view.T_world_cam, K)
    iu, iv = np.floor(uv[:, 0]).astype(int), np.floor(uv[:, 1]).astype(int)
    inside = (z > 0) & (iu >= 0) & (iv >= 0) & (iu < K.width) & (iv < K.height)
    seen = np.zeros(len(directions), bool)
    seen[inside] = sky_seen[iv[inside], iu[inside]]
    return seen


def pixel_points(depth: np.ndarray, T_world_cam: np.ndarray, K: Intrinsics) -> np.ndarray:
    """[h*w, 3] world points of every pixel centre of `depth` [h, w] (metres at `K`),
    row-major; pixels of depth 0 come back at the camera centre and count for nothing
    (callers mask them)."""
    v, u = np.mgrid[0:K.height, 0:K.width]
    uv = np.stack([u.ravel() + 0.5, v.ravel() + 0.5], axis=1)
    return backproject(uv, depth.ravel(), T_world_cam, K)


def surface_normals(points: np.ndarray, surface: np.ndarray, camera: np.ndarray
                    ) -> np.ndarray:
    """[h, w, 3] unit normals of the surface whose points [h, w, 3] (world) a view at
    `camera` [3] sees, turned toward it; zero where `surface` [h, w] is False or a
    neighbour is missing. Along each image axis the shorter of the two differences to
    the neighbours is taken, so a depth jump at a silhouette does not tilt the normal."""
    import cv2

    P = np.where(surface[..., None], points, np.nan)
    Pp = np.pad(P, ((1, 1), (1, 1), (0, 0)), constant_values=np.nan)

    def tangent(forward: np.ndarray, backward: np.ndarray) -> np.ndarray:
        f = np.nan_to_num(np.linalg.norm(forward, axis=-1), nan=np.inf)
        b = np.nan_to_num(np.linalg.norm(backward, axis=-1), nan=np.inf)
        return np.where((f <= b)[..., None], forward, backward)

    centre = Pp[1:-1, 1:-1]
    du = tangent(Pp[1:-1, 2:] - centre, centre - Pp[1:-1, :-2])
    dv = tangent(Pp[2:, 1:-1] - centre, centre - Pp[:-2, 1:-1])
    n = np.nan_to_num(np.cross(du, dv))
    toward = ((camera - np.nan_to_num(points)) * n).sum(axis=-1, keepdims=True)
    n = np.where(toward < 0, -n, n) / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True),
                                                  1e-12)
    # Averaged over 3x3 pixels: a rendered depth's noise tilts single pixels' normals.
    n = cv2.blur(n.astype(np.float32), (3, 3), borderType=cv2.BORDER_REPLICATE)
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    ok = np.isfinite(length) & (length > 0)
    return np.where(ok & surface[..., None], n / np.where(ok, length, 1.0), 0.0)


def small_camera(K: Intrinsics, width: int) -> Intrinsics:
    """`K` resized to `width` pixels across, its aspect kept."""
    return K.scaled(width, max(1, round(width * K.height / K.width)))


def coverage_figure(c: Coverage, scale: int = 4) -> np.ndarray:
    """[h*scale, w*scale, 3] uint8: the render, covered pixels as they are, pixels one
    view saw tinted amber, pixels no view saw (or without surface) tinted red."""
    import cv2

    tint = np.zeros_like(c.rgb, dtype=np.float32)
    tint[...] = np.array([230, 40, 40], np.float32)
    tint[c.counts == 1] = np.array([240, 170, 30], np.float32)
    out = c.rgb.astype(np.float32)
    out[~c.mask] = 0.45 * out[~c.mask] + 0.55 * tint[~c.mask]
    big = cv2.resize(out.round().astype(np.uint8), (c.K.width * scale, c.K.height * scale),
                     interpolation=cv2.INTER_NEAREST)
    label = f"coverage {100 * c.share:.0f}%"
    cv2.rectangle(big, (0, 0), (12 + 9 * len(label), 22), (255, 255, 255), -1)
    cv2.putText(big, label, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    return big


# ---------------------------------------------------------------- next best views


@dataclass(frozen=True)
class NextView:
    T_world_cam: np.ndarray  # [4, 4] look-at the anchor point
    x: Spherical  # around the anchor point, theta from the anchor frame's psi
    why: str
    gain: float  # the target view's coverage share this view adds (after those before it)
    coverage_after: float  # the target's coverage with this view and those before it

    def to_json(self) -> dict[str, Any]:
        return {"T_world_cam": np.round(self.T_world_cam, 6).tolist(), "x": self.x.to_json(),
                "camera_world": [round(float(v), 4) for v in camera_center(self.T_world_cam)],
                "why": self.why, "gain": round(self.gain, 4),
                "coverage_after": round(self.coverage_after, 4)}


def candidate_views(target: Spherical, capture_poses: list[np.ndarray], point: np.ndarray,
                    psi: float, nearest: int = 2, fractions: tuple[float, ...] = (
                        0.33, 0.67, 1.0), around_deg: tuple[float, ...] = (15.0, 30.0)
                    ) -> list[tuple[Spherical, str]]:
    """Poses to capture from (spherical around the anchor `point` [3], theta from `psi`):
    on the way from the `nearest` capture views (by angle around the point) toward the
    target view, and around the target in azimuth and elevation."""
    xs = [pose_to_spherical(T, point, psi) for T in capture_poses]
    order = sorted(range(len(xs)), key=lambda i: view_angle(xs[i], target))[:nearest]
    out = []
    for i in order:
        dtheta = math.remainder(target.theta - xs[i].theta, math.tau)
        for f in fractions:
            x = Spherical(xs[i].rho + f * (target.rho - xs[i].rho), xs[i].theta + f * dtheta,
                          xs[i].phi + f * (target.phi - xs[i].phi))
            out.append((x, "the target view" if f == 1.0 else
                        f"{f:.0%} of the way from capture view {i} toward the target view"))
    for d in around_deg:
        for sign in (1, -1):
            out.append((Spherical(target.rho, target.theta + math.radians(sign * d), target.phi),
                        f"the target view turned {sign * d:+g} deg in azimuth around the "
                        "subject"))
            phi = float(np.clip(target.phi + math.radians(sign * d), -1.45, 1.45))
            out.append((Spherical(target.rho, target.theta, phi),
                        f"the target view {sign * d:+g} deg in elevation"))
    return _distinct(out)


def toward_captures(x: Spherical, capture_poses: list[np.ndarray], point: np.ndarray,
                    psi: float, nearest: int = 6, max_turn_deg: float = 30.0,
                    fractions: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0)
                    ) -> list[tuple[str, Spherical]]:
    """Views nearer where the capture looked (where the arm stood, and the world model
    was seen), for a wanted view x (spherical around the anchor `point` [3], theta from
    `psi`) the robot cannot take, that keep its line of sight within `max_turn_deg`:
    along it, `fractions` of the way (in log distance) to the capture views' median
    distance, and `fractions` of the way to each of the `nearest` capture views
    (T_world_cam [4, 4] each) while that turns no more. A view from where
    the instruction asked to look stays one: "from behind" never becomes the front the
    capture saw. Ordered by departure from x (angle in radians plus |log distance ratio|),
    the least first."""
    xs = [pose_to_spherical(T, point, psi) for T in capture_poses]

    def apart(y: Spherical) -> float:
        return view_angle(x, y) + abs(math.log(y.rho / x.rho))

    rho_seen = float(np.median([c.rho for c in xs]))
    options = [(f"{f:.0%} of the way to the capture's distance along the line of sight",
                Spherical(x.rho * (rho_seen / x.rho) ** f, x.theta, x.phi)) for f in fractions]
    for i in sorted(range(len(xs)), key=lambda i: apart(xs[i]))[:nearest]:
        c = xs[i]
        dtheta = math.remainder(c.theta - x.theta, math.tau)
        for f in fractions:
            y = Spherical(x.rho * (c.rho / x.rho) ** f, x.theta + f * dtheta,
                          x.phi + f * (c.phi - x.phi))
            if math.degrees(view_angle(x, y)) <= max_turn_deg:
                options.append((f"{f:.0%} of the way to capture view {i}", y))
    kept = _distinct([(y, why) for why, y in options])
    return [(why, y) for y, why in sorted(kept, key=lambda o: apart(o[0]))]


def next_best_views(cmap: CoverageMap, target: Coverage, point: np.ndarray, psi: float,
                    min_coverage: float, max_views: int,
                    allowed: Callable[[np.ndarray], bool] | None = None) -> list[NextView]:
    """Greedy next-best views for the target view `target` (its coverage): candidate
    poses (`candidate_views` around the anchor `point` [3], theta from `psi`) each
    rendered in the world model as a planned view; each step takes the one that brings
    the target's pixels nearest `min_views` sightings (so two views may make a pixel
    covered together), until the target's coverage reaches `min_coverage`, no candidate
    helps, or `max_views` are chosen; a view `allowed(T_world_cam)` refuses (one the
    robot cannot take) is passed over. The target's pixels without surface (space nobody
    saw) are assumed to lie at the anchor's depth: what a new view must see of them."""
    K = target.K
    anchor_z = float(project(point, target.T_world_cam, K)[1][0])
    depth = np.where(target.surface, target.depth, max(anchor_z, 1e-3))
    points = pixel_points(depth, target.T_world_cam, K)
    normals = surface_normals(points.reshape(*depth.shape, 3), target.surface,
                              camera_center(target.T_world_cam)).reshape(-1, 3)
    captured = [v.T_world_cam for v in cmap.views]
    x_target = pose_to_spherical(target.T_world_cam, point, psi)
    options = []
    for x, why in candidate_views(x_target, captured, point, psi):
        T = spherical_to_look_at(point, x, psi)
        planned = DepthView(T, K, cmap.render(T, K)[1], planned=True)
        options.append((x, why, T, sees(planned, planned.window(), points,
                                        cmap.depth_tolerance, normals)))
    return greedy_views(options, target.counts.ravel(), cmap.min_views, min_coverage,
                        max_views, allowed)


def greedy_views(options: list[tuple[Spherical, str, np.ndarray, np.ndarray]],
                 have: np.ndarray, need: int | np.ndarray, min_share: float, max_views: int,
                 allowed: Callable[[np.ndarray], bool] | None = None) -> list[NextView]:
    """The greedy choice of next-best views over target points: `options` are
    (x, why, T_world_cam, seen [N] bool) candidates; `have` [N] how often each target
    point was seen already, `need` (one for all, or [N]) how often it should be. Each
    step takes the option that brings the points nearest `need` sightings, until the
    share of points seen `need` times reaches `min_share`, no option helps, or
    `max_views` are chosen; an option `allowed(T_world_cam)` refuses (one the robot
    cannot take) is passed over."""
    options = list(options)
    chosen: list[NextView] = []
    share = float((have >= need).mean()) if len(have) else 1.0
    while options and len(chosen) < max_views and share < min_share:
        progress = [np.minimum(have + seen, need).sum() - np.minimum(have, need).sum()
                    for *_, seen in options]
        best = int(np.argmax(progress))
        if progress[best] <= 0:
            break
        x, why, T, seen = options.pop(best)
        if allowed is not None and not allowed(T):
            continue  # a view the robot cannot take: the next best instead
        have = have + seen
        after = float((have >= need).mean())
        chosen.append(NextView(T, x, why, after - share, after))
        share = after
    return chosen


def view_angle(a: Spherical, b: Spherical) -> float:
    """The angle (rad) between two view directions around the same point."""
    da, db = (spherical_to_position(np.zeros(3), Spherical(1.0, x.theta, x.phi), 0.0)
              for x in (a, b))
    return float(math.acos(np.clip(da @ db, -1.0, 1.0)))


def _distinct(options: list[tuple[Spherical, str]]) -> list[tuple[Spherical, str]]:
    """The options without repeats (two capture views' ways may end at the same pose)."""
    seen, out = set(), []
    for x, why in options:
        key = (round(x.rho, 4), round(math.remainder(x.theta, math.tau), 4), round(x.phi, 4))
        if key not in seen:
            seen.add(key)
            out.append((x, why))
    return out
