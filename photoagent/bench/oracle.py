"""The oracle searches, PhotoBench-Sim's upper bounds: a dense search over camera poses,
judged by the ground truth with the mission's own checks.

They know the true scene (that is what makes them oracles) and nothing of the agent. The
candidates are positions on spheres around the aim point (the placed object, or the
middle of the named ones; a figure's body, or its head in a close-up) at 24 azimuths,
11 elevations from -15 to 89 deg and 12 distances (the named objects' boxes filling 12
times the frame down to 14% of it), each turned so the aim point lands where the checks
want it. Positions outside the room, under the floor, inside an object or the table top
are skipped; the checks the camera's position decides (angles, sides) and those the
projected centres decide are applied before anything is rendered. The survivors, in a
fixed shuffled order (a close-up's nearest first), are rendered until one passes every
check (each placement corrected twice from what the render measured), at most
MAX_RENDERED renders.

- `oracle-free` (`reach=None`): a flying camera, anywhere in the room; the bound of the
  photo, not of this robot.
- `oracle-reach` (`reach`, photoagent/bench/reach.py): only poses execute itself would
  accept in the true world: the workspace box and the camera's clearance before
  rendering, whole-body IK from where the robot stands before rendering, and the
  joint-space path for a pose that passes. A mission it finds no pose for within its
  budget (and the agent did not meet either) is infeasible for this robot: it is listed
  apart and kept out of the agent's rate.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.geometry import Intrinsics, camera_center, look_at, project, yaw_pitch_of
from photoagent.sim.evaluate import REGIONS, bearing, check, evaluate_pose, judge_checks
from photoagent.sim.scene import SceneSpec, unique_labels
from photoagent.sim.world import SimObject, SimWorld

if TYPE_CHECKING:
    from photoagent.bench.reach import TrueReach

AZIMUTHS_DEG = tuple(range(0, 360, 15))
ELEVATIONS_DEG = (-15, -5, 3, 12, 22, 32, 45, 58, 70, 82, 89)
# the share of the frame the named objects' boxes take (above 1: a part of them, for
# close-ups)
FILLS = (0.14, 0.2, 0.3, 0.42, 0.6, 0.85, 1.3, 2.0, 3.0, 4.5, 7.0, 12.0)
# Renders before the search gives up. Oracle-reach needs more than a flying camera: the
# poses the arm takes cluster near the robot, and a whole standing person from there was
# found at render 238 of pb-002 (seed 0).
MAX_RENDERED = 300
MAX_IK = 600  # oracle-reach: IK solves tried before it gives up
_POSITIONAL = {"top-down", "high-angle", "eye-level", "low-angle", "front", "side", "behind"}


def oracle_search(scene: SceneSpec, checks: list[list[str]], K: Intrinsics,
                  reference_T: np.ndarray, reach: TrueReach | None = None) -> dict[str, Any]:
    """The first pose found that passes every check (and, with `reach`, that execute
    would take in the true world), or none: {"found", "T_world_cam", "rendered",
    "candidates", "checks", "refused"}; `refused` counts the poses that passed every
    check and that `reach` refused (with the last reason)."""
    with SimWorld(scene) as world:
        keys = unique_labels([o.label for o in world.objects])
        by_label = dict(zip(keys, world.objects, strict=True))
        named = list(dict.fromkeys(
            [c[1] for c in checks] + [c[2] for c in checks if c[0] == "left-of"]))
        by_head = {c[1] for c in checks if c[0] == "close-up"}
        points = {label: _point(world, by_label[label], label in by_head) for label in named}
        placed = {c[1]: _region_middle(c) for c in checks if c[0] in ("center", "region")}
        if placed:  # the first placed object where its check wants it, the rest follow
            aim_label = next(iter(placed))
            target, aim = placed[aim_label], points[aim_label]
        else:  # the middle of the named objects, in the middle
            aim_label, target = None, (0.5, 0.5)
            aim = np.mean(list(points.values()), axis=0)
        # the frame's side that holds every named object's box around the aim point
        size = 2 * max(float(np.max(np.linalg.norm(_corners(by_label[label]) - aim, axis=1)))
                       for label in named)
        candidates = [T for T in _candidates(world, aim, target, size, K, bool(by_head))
                      if _plausible(world, checks, points, by_label, T, K, reference_T)]
        rendered, last = 0, {}
        refused: dict[str, Any] = {"count": 0, "last": None}

        def result(T: np.ndarray | None) -> dict[str, Any]:
            # without a pose, the last render's checks (which a refused pose may have
            # passed) say why, and one more says that no pose was found
            judged = last if T is not None else {**last, "a pose found": False}
            return {"found": T is not None, "T_world_cam": None if T is None else T.tolist(),
                    "rendered": rendered, "candidates": len(candidates), "checks": judged,
                    "refused": refused}

        for T in candidates:
            if rendered + 3 > MAX_RENDERED or (reach is not None and reach.tried >= MAX_IK):
                break
            if reach is not None and reach.ik_refusal(T) is not None:
                continue  # refused before rendering: the camera checks or IK
            aimed_at = target  # where the aim point is put, corrected from the renders
            for _ in range(3):
                rendered += 1
                objects = evaluate_pose(scene, T, K, reference_T, world=world,
                                        only=set(named))["objects"]
                last = judge_checks(checks, objects)
                if all(last.values()):
                    why = None if reach is None else reach.refusal(T)
                    if why is None:
                        return result(T)
                    refused.update(count=refused["count"] + 1, last=why)
                    break
                uv = None if aim_label is None else objects[aim_label][
                    "head_uv" if aim_label in by_head and objects[aim_label]["figure"]
                    else "center_uv"]
                if uv is None:
                    break
                aimed_at = (aimed_at[0] - (uv[0] - target[0]), aimed_at[1] - (uv[1] - target[1]))
                T = _aimed(camera_center(T), aim, aimed_at, K)
        return result(None)


def _point(world: SimWorld, obj: SimObject, by_head: bool) -> np.ndarray:
    """Where a check measures an object from: its box's centre, or a figure's head when
    it is placed by its head (a close-up)."""
    head = world.head_center(obj) if by_head else None
    return obj.center if head is None else head


def _corners(obj: SimObject) -> np.ndarray:
    """[8, 3] world: the corners of an object's box."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    return obj.center + 0.5 * signs * obj.extent


def _region_middle(c: list[str]) -> tuple[float, float]:
    if c[0] == "center":
        return 0.5, 0.5
    u0, v0, u1, v1 = REGIONS[c[2]]
    return (u0 + u1) / 2, (v0 + v1) / 2


def _uv(T: np.ndarray, point: np.ndarray, K: Intrinsics) -> tuple[float, float]:
    uv, _ = project(point[None], T, K)
    return float(uv[0, 0]) / K.width, float(uv[0, 1]) / K.height


def _aimed(eye: np.ndarray, aim: np.ndarray, target: tuple[float, float], K: Intrinsics
           ) -> np.ndarray:
    """T_world_cam at `eye` turned so that `aim` [3] projects to `target` (normalised u,
    v): the look-at pose, then the turn that brings the target pixel's ray onto the
    optical axis."""
    T = look_at(eye, aim)
    ray = np.array([(target[0] * K.width - K.cx) / K.fx, (target[1] * K.height - K.cy) / K.fy,
                    1.0])
    ray /= np.linalg.norm(ray)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(ray, z)
    s, c = float(np.linalg.norm(axis)), float(ray @ z)
    if s < 1e-9:
        return T
    k = axis / s
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R_ray_to_axis = np.eye(3) + s * Kx + (1 - c) * Kx @ Kx  # Rodrigues
    T = T.copy()
    T[:3, :3] = T[:3, :3] @ R_ray_to_axis
    return T


def _candidates(world: SimWorld, aim: np.ndarray, target: tuple[float, float], size: float,
                K: Intrinsics, close: bool) -> list[np.ndarray]:
    """Aimed poses in free space in a fixed shuffled order, so that the rendering budget
    spreads over every distance, elevation and azimuth; for a close-up, nearest first."""
    half_fov = math.atan(min(K.width / (2 * K.fx), K.height / (2 * K.fy)))
    grid = [(fill, el, az) for fill in FILLS for el in ELEVATIONS_DEG for az in AZIMUTHS_DEG]
    order = np.random.default_rng(0).permutation(len(grid))
    if close:
        order = sorted(order, key=lambda i: -grid[i][0])  # stable: shuffled within a fill
    out = []
    for fill, el, az in (grid[i] for i in order):
        distance = size / (2 * fill * math.tan(half_fov))
        e, a = math.radians(el), math.radians(az)
        eye = aim + distance * np.array([math.cos(e) * math.cos(a),
                                         math.cos(e) * math.sin(a), math.sin(e)])
        if _free(world, eye):
            out.append(_aimed(eye, aim, target, K))
    return out


def in_free_space(scene: SceneSpec, T_world_cam: np.ndarray) -> bool:
    """Whether a camera pose is one oracle-free's candidates may take (`_free`)."""
    with SimWorld(scene) as world:
        return _free(world, camera_center(T_world_cam))


def _free(world: SimWorld, eye: np.ndarray) -> bool:
    """In the room, above the floor, and in no object or table top."""
    support = world.scene.support
    if eye[2] < 0.03:
        return False
    if support.room is not None:
        sx, sy, h = support.room
        if abs(eye[0]) > sx / 2 - 0.05 or abs(eye[1]) > sy / 2 - 0.05 or eye[2] > h - 0.05:
            return False
    if support.kind == "table":
        w, d = support.size
        if abs(eye[0]) < w / 2 and abs(eye[1]) < d / 2 and eye[2] < support.height + 0.01:
            return False
    return not any(np.all(np.abs(eye - o.center) < o.extent / 2 + 0.02) for o in world.objects)


def _plausible(world: SimWorld, checks: list[list[str]], points: dict[str, np.ndarray],
               by_label: dict[str, SimObject], T: np.ndarray, K: Intrinsics,
               reference_T: np.ndarray) -> bool:
    """The checks that the camera's position and the projected centres decide."""
    eye = camera_center(T)
    pitch = math.degrees(yaw_pitch_of(T[:3, :3])[1])
    for kind, label, *rest in checks:
        if kind in _POSITIONAL:
            seen_from = {**bearing(world, by_label[label], eye, reference_T),
                         "center_uv": None, "camera_pitch_deg": pitch}
            if not check(kind, seen_from, *rest):
                return False
        elif kind in ("center", "region"):
            if not check(kind, {"center_uv": _uv(T, points[label], K)}, *rest):
                return False
        elif kind == "left-of":
            if _uv(T, points[label], K)[0] >= _uv(T, points[rest[0]], K)[0]:
                return False
    return True
