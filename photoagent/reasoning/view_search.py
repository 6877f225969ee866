"""The offline planner's geometry (photoagent/reasoning/offline.py): the distance at
which the framed part spans the shot's fill, and the small search near the worded view
that moves theta, phi and rho as little as it can so that placed objects land in their
regions and stay in sight, the whole anchor stays in frame and nothing is in the way
(sight lines checked against the other objects' boxes and the captured free space)."""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

import numpy as np

from photoagent.artifacts import DetectedObject, Placement
from photoagent.geometry import Intrinsics, Spherical, camera_center, project, spherical_to_look_at
from photoagent.perception.freespace import HIDDEN, FreeSpace
from photoagent.reasoning.critic import corners
from photoagent.reasoning.solver import AnchorFrame, pose_at
from photoagent.reasoning.subjects import box_of

if TYPE_CHECKING:
    from photoagent.reasoning.offline import PlannerScene

MIN_CAMERA_HEIGHT = 0.05  # above the anchor's bottom (its support), m
# How much a view change costs against what it fixes: 30 deg of theta (or 1/e of rho)
# weighs as much as a quarter of the sight lines blocked.
_CHANGE_WEIGHT = 0.5
_PLACEMENT_TOLERANCE = 0.05  # a remaining placement miss worth turning far for


def rho_for_fill(corners: np.ndarray, fill: float, frame: AnchorFrame, theta_deg: float,
                 phi_deg: float, K: Intrinsics) -> float:
    """The distance at which the points `corners` [N, 3] world (a box's) seen from (theta,
    phi) span `fill` of the frame's limiting side, perspective included (bisection on the
    projected points)."""
    size = float(np.linalg.norm(corners.max(axis=0) - corners.min(axis=0)))

    def span(rho: float) -> float:
        x = Spherical(rho, math.radians(theta_deg), math.radians(phi_deg))
        uv, z = project(corners, spherical_to_look_at(frame.point, x, frame.psi), K)
        if np.any(z <= 0):
            return math.inf
        extent = uv.max(axis=0) - uv.min(axis=0)
        return max(extent[0] / K.width, extent[1] / K.height)

    near, far = 0.5 * size + 0.01, 50.0 * size + 1.0
    for _ in range(40):
        middle = math.sqrt(near * far)
        near, far = (middle, far) if span(middle) > fill else (near, middle)
    return far


def keep_above_support(frame: AnchorFrame, rho: float, phi_deg: float, bottom: float,
                        notes: list[str]) -> float:
    lowest = (bottom + MIN_CAMERA_HEIGHT - frame.point[2]) / rho
    if math.sin(math.radians(phi_deg)) >= lowest:
        return phi_deg
    raised = math.degrees(math.asin(float(np.clip(lowest, -1.0, 1.0))))
    notes.append(f"elevation raised from {phi_deg:.0f} to {raised:.0f} deg to keep the "
                 "camera above the subject's support")
    return raised


def adjust_view(x: Spherical, frame: AnchorFrame, uv: tuple[float, float],
                 scene: PlannerScene, members: list[DetectedObject],
                 secondaries: list[Placement], max_theta_deg: float, max_phi_deg: float,
                 bottom: float, whole: bool, free_theta: bool
                 ) -> tuple[Spherical, float, list[str]]:
    """The view nearest `x` where the placed objects land in their regions, nothing hides
    the anchor and (when `whole`) all of it stays in frame; `x` itself when it does. With
    `free_theta` (no direction worded) a placement the near views miss is looked for all
    the way round the anchor."""
    by_id = {o.id: o for o in scene.objects}
    member_ids = {o.id for o in members}
    low, high = box_of(members)
    blockers = [box_of([o]) for o in scene.objects if o.id not in member_ids
                and not _boxes_touch(box_of([o]), (low, high))]
    anchor_corners = corners((low, high))
    # A placed object should be seen too: what may stand in front of each.
    placed_blockers = {p.object: [box_of([o]) for o in scene.objects if o.id != p.object
                                  and not _boxes_touch(box_of([o]), box_of([by_id[p.object]]))]
                       for p in secondaries}

    costs: dict[tuple[float, float, float], tuple[float, float]] = {}

    def cost(candidate: Spherical) -> tuple[float, float]:
        # The all-round pass goes over the near views again: each is costed once.
        key = (candidate.rho, candidate.theta, candidate.phi)
        if key not in costs:
            costs[key] = view_cost(candidate)
        return costs[key]

    def view_cost(candidate: Spherical) -> tuple[float, float]:
        T = pose_at(frame, candidate, uv, scene.K, scene.servo)[1].T_world_cam
        eye = camera_center(T)
        blocked = _blocked_share(eye, low, high, blockers, scene.free_space)
        # Seeing the anchor matters more than seeing all of it: a capped overflow term.
        miss = 0.5 * min(_overflow(anchor_corners, T, scene.K), 1.0) if whole else 0.0
        for p in secondaries:
            miss += _placement_miss(by_id[p.object], p, T, scene.K)
            miss += _blocked_share(eye, *box_of([by_id[p.object]]), placed_blockers[p.object],
                                   None)
        return miss + 2.0 * blocked, blocked

    base_cost, blocked = cost(x)
    if base_cost < 1e-6:
        return x, blocked, []
    phis = [s * d for d in (0.0, 10.0, 20.0) if d <= max_phi_deg for s in (1, -1)]
    scales = [1.0, 0.8, 0.6, 0.45, 0.3] + ([1.2, 1.45, 1.75] if secondaries else [])

    def search(thetas: list[float], theta_scale: float, best: tuple[Spherical, float, float]
               ) -> tuple[Spherical, float, float]:
        for dt, dp, k in itertools.product(thetas, phis, scales):
            phi = x.phi + math.radians(dp)
            if abs(phi) > math.pi / 2:
                continue
            candidate = Spherical(x.rho * k, x.theta + math.radians(dt), phi)
            if frame.point[2] + candidate.rho * math.sin(phi) < bottom + MIN_CAMERA_HEIGHT:
                continue
            c, _ = cost(candidate)
            # Lowering the camera costs more than raising it: higher views see over
            # things, and an arm reaches them more easily.
            change = ((dt / theta_scale) ** 2 + (dp / (30 if dp > 0 else 15)) ** 2
                      + math.log(k) ** 2)
            total = c + _CHANGE_WEIGHT * change
            if total < best[1] - 1e-9:
                best = (candidate, total, c)
        return best

    near = [0.0] + [s * d for d in range(5, int(max_theta_deg) + 1, 5) for s in (1, -1)]
    best, _, best_cost = search(near, 30.0, (x, base_cost, base_cost))
    if free_theta and secondaries and best_cost > _PLACEMENT_TOLERANCE:
        # An unworded direction is a weak wish next to a worded placement: look all the
        # way round, where half a turn weighs as much as 30 deg does near the worded view.
        # Only a clear fix is worth the turn.
        far = [s * d for d in range(int(max_theta_deg) + 10, 181, 10) for s in (1, -1)]
        turned, _, turned_cost = search(near + far, 180.0, (x, base_cost, base_cost))
        if turned_cost < best_cost - _PLACEMENT_TOLERANCE:
            best, best_cost = turned, turned_cost
    notes = []
    if blocked > 0:
        notes.append(f"another object hides {blocked:.0%} of the anchor from the worded view")
    if best is not x:
        notes.append(
            f"moved the view by theta {math.degrees(best.theta - x.theta):+.0f} deg, phi "
            f"{math.degrees(best.phi - x.phi):+.0f} deg, rho x{best.rho / x.rho:.2f} so that "
            + ("the placed objects land where asked" if secondaries else "the anchor is clear")
            + (f" (remaining miss {best_cost:.2f})" if best_cost > 1e-3 else ""))
    return best, blocked, notes


def _boxes_touch(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> bool:
    return bool(np.all(a[0] <= b[1] + 0.005) and np.all(b[0] <= a[1] + 0.005))


def _blocked_share(eye: np.ndarray, low: np.ndarray, high: np.ndarray,
                   blockers: list[tuple[np.ndarray, np.ndarray]],
                   free_space: FreeSpace | None) -> float:
    """How much is in the way from `eye` to the anchor's box [0, 1]: the share of sight
    lines to points of the box that cross another object's box, or, where the captured
    depth tells, the share of the central sight line (and the eye) inside or behind
    something (space no view saw counts a tenth)."""
    if any(np.all(eye >= b[0] - 0.05) and np.all(eye <= b[1] + 0.05) for b in blockers):
        return 1.0
    center = (low + high) / 2
    half = 0.35 * (high - low)
    targets = [center] + [center + half * np.array(s)
                          for s in itertools.product((-1, 1), repeat=3)]
    boxed = sum(any(_segment_hits_box(eye, t, *b) for b in blockers) for t in targets)
    share = boxed / len(targets)
    if free_space is not None:
        reach = _entry(eye, center, low - 0.03, high + 0.03)
        samples = eye + np.linspace(0.0, reach, 16)[:, None] * (center - eye)
        state = free_space.classify(samples)
        # Space no capture view saw (outside every frustum) is only a mild doubt.
        evidence = (np.count_nonzero(state == HIDDEN)
                    + 0.1 * np.count_nonzero(state > HIDDEN)) / len(state)
        share = max(share, 1.0 if state[0] == HIDDEN else float(evidence))
    return share


def _entry(a: np.ndarray, b: np.ndarray, low: np.ndarray, high: np.ndarray) -> float:
    """The fraction of the way from a to b (b inside the box) where the segment enters it."""
    d = b - a
    t_in = 0.0
    for k in range(3):
        if abs(d[k]) > 1e-12:
            ta, tb = (low[k] - a[k]) / d[k], (high[k] - a[k]) / d[k]
            t_in = max(t_in, min(ta, tb))
    return float(np.clip(t_in, 0.0, 1.0))


def _segment_hits_box(a: np.ndarray, b: np.ndarray, low: np.ndarray, high: np.ndarray
                      ) -> bool:
    """Slab test of the segment a->b against an axis-aligned box."""
    d = b - a
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if a[k] < low[k] or a[k] > high[k]:
                return False
            continue
        ta, tb = (low[k] - a[k]) / d[k], (high[k] - a[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:
            return False
    return True


def _overflow(points: np.ndarray, T: np.ndarray, K: Intrinsics) -> float:
    """How far points [N, 3] project outside the frame (normalised units, summed)."""
    uv, z = project(points, T, K)
    if np.any(z <= 0):
        return 10.0
    norm = K.to_normalized(uv)
    return float(np.clip(-norm, 0, None).sum() + np.clip(norm - 1, 0, None).sum())


def _placement_miss(obj: DetectedObject, p: Placement, T: np.ndarray, K: Intrinsics) -> float:
    """0 when the object's centre is inside its region with a margin and its box is in
    frame; grows with the distance otherwise."""
    box = corners(box_of([obj]))
    uv, z = project(np.vstack([np.array(obj.center_world)[None], box]), T, K)
    if np.any(z <= 0):
        return 10.0
    return p.miss(K.to_normalized(uv)[0]) + _overflow(box, T, K)
