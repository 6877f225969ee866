"""The closed-form solver of Sec. III-C: constraints g = (u*, v*, s, theta, phi) around an
anchor point to a camera pose, and the quantities the planner and the reflect loop share
with it. Frames and the spherical parameterisation follow DESIGN.md §3.

- `rho0` is the anchor's depth in the reference view, and rho = rho0 / s;
- `psi` is the subject's facing yaw, or, for a subject without a front, the azimuth of
  the reference view around the anchor (theta = 0 is "as first seen");
- the pose is look-at from the spherical position, then the visual servo that turns the
  camera in place until the anchor projects to (u*, v*).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.geometry import (
    Intrinsics,
    ServoResult,
    Spherical,
    camera_center,
    invert,
    rho_from_scale,
    servo_to_target,
    spherical_to_look_at,
    transform_points,
)


@dataclass(frozen=True)
class AnchorFrame:
    """Where the spherical coordinates are measured from."""

    point: np.ndarray  # [3] world: the anchor point a
    psi: float  # rad: theta = 0 direction (facing, or the reference view's azimuth)
    rho0: float  # m: the anchor's depth in the reference view

    def to_json(self) -> dict[str, Any]:
        return {"point_world": [round(float(v), 5) for v in self.point],
                "psi_deg": round(math.degrees(self.psi), 4), "rho0": round(self.rho0, 5)}


def anchor_frame(point: np.ndarray, facing_yaw: float | None, T_reference: np.ndarray
                 ) -> AnchorFrame:
    """The anchor frame for a point, the subject's facing (rad, None when it has no
    front) and the reference view `T_world_cam` [4, 4]. rho0 is the point's depth in
    the reference view (its distance, when it lies behind that view)."""
    point = np.asarray(point, dtype=float)
    if facing_yaw is None:
        offset = camera_center(T_reference) - point
        facing_yaw = math.atan2(offset[1], offset[0])
    depth = float(transform_points(invert(T_reference), point[None])[0, 2])
    if depth <= 0:  # seen by other views only: its distance is the only size reference
        depth = float(np.linalg.norm(camera_center(T_reference) - point))
    return AnchorFrame(point, facing_yaw, depth)


def intent_frame(intent: Any, detections: Any, T_reference: np.ndarray, where: Any
                 ) -> AnchorFrame:
    """The anchor frame of an intent.json: its anchor point and facing, or (an intent
    without them) the anchor detection's centre and facing. `where` names the file; an
    anchor that names no detection is an InputError."""
    anchor = detections.object(intent.anchor, str(where), "anchor")
    point, facing = intent.anchor_point_world, intent.anchor_facing_yaw_deg
    if point is None:
        point, facing = anchor.center_world, anchor.facing_yaw_deg
    return anchor_frame(np.array(point), None if facing is None else math.radians(facing),
                        T_reference)


def target_px(u: float, v: float, K: Intrinsics) -> np.ndarray:
    return K.to_pixels(np.array([u, v]))


def pose_at(frame: AnchorFrame, x: Spherical, uv: tuple[float, float], K: Intrinsics,
            servo: dict[str, Any]) -> tuple[np.ndarray, ServoResult]:
    """SphericalToPose of Algorithm 1: look-at from x, then the servo to (u*, v*).
    Returns the look-at pose and the servo result (whose pose is the solution)."""
    T_look = spherical_to_look_at(frame.point, x, frame.psi)
    result = servo_to_target(T_look, frame.point, target_px(*uv, K), K,
                             max_shift_fraction=servo["max_shift_fraction"],
                             tolerance_px=servo["tolerance_px"], max_updates=servo["max_updates"])
    return T_look, result


def spherical_from_g(frame: AnchorFrame, s: float, theta_deg: float, phi_deg: float
                     ) -> Spherical:
    return Spherical(rho_from_scale(frame.rho0, s), math.radians(theta_deg),
                     math.radians(phi_deg))


def reachable_alternatives(x: Spherical, rho_steps: list[float], phi_steps_deg: list[float],
                           theta_steps_deg: list[float]) -> list[tuple[str, Spherical]]:
    """Views near `x` to try when it is out of reach, one axis at a time: along rho first
    (farther before nearer at equal steps), then phi (up before down), then theta."""
    options: list[tuple[str, Spherical]] = []
    for step in rho_steps:
        for sign in (1, -1):
            options.append((f"rho {sign * step:+.0%}",
                            Spherical(x.rho * (1 + sign * step), x.theta, x.phi)))
    for step in phi_steps_deg:
        for sign in (1, -1):
            phi = float(np.clip(x.phi + math.radians(sign * step), -math.pi / 2, math.pi / 2))
            if phi != x.phi:
                options.append((f"phi {sign * step:+g} deg", Spherical(x.rho, x.theta, phi)))
    for step in theta_steps_deg:
        for sign in (1, -1):
            options.append((f"theta {sign * step:+g} deg",
                            Spherical(x.rho, x.theta + math.radians(sign * step), x.phi)))
    return options


@dataclass(frozen=True)
class Tried:
    """One pose solve considered: the option, its servoed pose, what the arm said and
    its coverage (the share of its frame at least two capture views saw)."""

    change: str  # what the option changes from x* ("as solved", "rho +10%", ...)
    x: Spherical
    result: ServoResult  # the servoed pose (result.T_world_cam)
    reachable: bool | None  # True without an arm; None: not checked (could not be chosen)
    reason: str  # the arm's reason ("" without an arm)
    detail: dict[str, Any]  # the arm's figures (IK)
    coverage: float | None  # None: coverage not measured

    def to_json(self) -> dict[str, Any]:
        return {"change": self.change, "x": self.x.to_json(), "reachable": self.reachable,
                "reason": self.reason,
                "coverage": None if self.coverage is None else round(self.coverage, 4)}


def choose_pose(options: list[tuple[str, Spherical]], pose: Callable[[Spherical], ServoResult],
                validate: Callable[[np.ndarray], Any] | None,
                coverage: Callable[[np.ndarray], float] | None, min_coverage: float
                ) -> tuple[Tried | None, list[Tried]]:
    """The first of `options` (x* first, then its alternatives, nearest first) the arm can
    take (`validate(T)` -> a robots.base.Validation; None: no arm) whose coverage
    (`coverage(T)` of T_world_cam [4, 4]; None: not measured, every pose counts as
    covered) is at least `min_coverage`; when none meets it, the first the arm can take
    (the instruction's nearest reachable view). Returns it (None: none reachable) and
    every option tried, in order (the search stops at the first that meets both)."""
    tried: list[Tried] = []
    fallback = None
    for change, x in options:
        result = pose(x)
        share = coverage(result.T_world_cam) if coverage is not None else None
        covered = share is None or share >= min_coverage
        if not covered and fallback is not None:  # it could not be chosen: the arm is spared
            tried.append(Tried(change, x, result, None, "not checked: below the coverage, "
                               "and a nearer reachable option is known", {}, share))
            continue
        check = validate(result.T_world_cam) if validate is not None else None
        if check is not None and not check.ok:
            tried.append(Tried(change, x, result, False, check.reason, check.detail, share))
            continue
        t = Tried(change, x, result, True, "" if check is None else check.reason,
                  {} if check is None else check.detail, share)
        tried.append(t)
        if share is None or share >= min_coverage:
            return t, tried
        fallback = fallback or t
    return fallback, tried
