"""The closed-form solver of Sec. III-C: constraints g = (u*, v*, s, theta, phi) around an
anchor point to a camera pose, and the quantities the planner and the reflect loop share
with it. Frames and the spherical parameterisation follow DESIGN.md §3.

- `rho0` is the anchor's depth in the reference view, and rho = rho0 / s;
- `psi` is the subject's facing yaw, or, for a subject without a front, the azimuth of
  the reference view around the anchor (theta = 0 is "as first seen");
- the pose is look-at from the spherical position, then the visual servo that turns the
  camera in place until the anchor projects to (u*, v*);
- where the robot cannot take the worded view, `choose_pose` takes the best photo within
  reach among its alternatives (`reachable_alternatives`, `inside_workspace`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.geometry import (
    Intrinsics,
    Spherical,
    camera_center,
    invert,
    rho_from_scale,
    spherical_to_look_at,
    transform_points,
)
from photoagent.reasoning.servo import ServoResult, servo_to_target
from photoagent.robots.feasibility import Feasibility, Verdict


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


def inside_workspace(options: list[tuple[str, Spherical]], frame: AnchorFrame,
                     lower: np.ndarray, upper: np.ndarray) -> list[tuple[str, Spherical]]:
    """`options` with each view whose camera lies outside the workspace box
    `lower`..`upper` [3] world brought inside it along its line of sight (to the
    farthest distance the box allows, a centimetre off its face); a view the box cuts
    to nothing is dropped. The first option's clipped view comes right after it, then
    nearer views on the same line of sight: where x* is too far for the robot, the
    farthest pose it can take looks the same way."""
    low, high = lower + 0.01, upper - 0.01

    def farthest(x: Spherical) -> float:
        direction = np.array([math.cos(x.phi) * math.cos(frame.psi + x.theta),
                              math.cos(x.phi) * math.sin(frame.psi + x.theta), math.sin(x.phi)])
        reach = math.inf
        for k in range(3):
            if direction[k] > 1e-9:
                reach = min(reach, (high[k] - frame.point[k]) / direction[k])
            elif direction[k] < -1e-9:
                reach = min(reach, (low[k] - frame.point[k]) / direction[k])
        return reach

    out: list[tuple[str, Spherical]] = []

    def add(change: str, x: Spherical) -> None:  # once per view
        if all((x.rho, x.theta, x.phi) != (y.rho, y.theta, y.phi) for _, y in out):
            out.append((change, x))

    for i, (change, x) in enumerate(options):
        rho = farthest(x)
        if rho >= x.rho or i == 0:
            add(change, x)  # x* stays first even outside: its verdict names the box
        if rho >= x.rho or rho <= 0:
            continue
        if i == 0:
            for share in (1.0, 0.9, 0.8, 0.65):
                add(f"on x*'s line of sight inside the workspace: rho {share * rho:.2f} m",
                    Spherical(share * rho, x.theta, x.phi))
        else:
            add(f"{change}, inside the workspace: rho {rho:.2f} m",
                Spherical(rho, x.theta, x.phi))
    return out


# A critic's score (1-5) at most half a point off every criterion: no alternative further
# out is worth the time once one scores this.
GOOD_ENOUGH = 4.5
# Scores this near (a half point) are not told apart: the world model's render and the
# critic's box measures are not that exact, and the nearer view to the worded one wins.
SCORE_NOISE = 0.5


@dataclass
class Tried:
    """One pose solve considered: the option, its servoed pose, the feasibility check's
    verdict and, when it was scored, the critic's judgement of its render."""

    change: str  # what the option changes from x* ("as solved", "rho +10%", ...)
    x: Spherical
    result: ServoResult  # the servoed pose (result.T_world_cam)
    verdict: Verdict | None  # None: no arm (every pose feasible)
    score: float | None = None  # 1-5, the critic's (None: not scored)
    terms: dict[str, float] | None = None  # the critic's measures

    @property
    def feasible(self) -> bool:
        return self.verdict is None or self.verdict.ok

    def to_json(self) -> dict[str, Any]:
        return {"change": self.change, "x": self.x.to_json(), "feasible": self.feasible,
                **({} if self.verdict is None else {"check": self.verdict.check,
                                                     "reason": self.verdict.reason}),
                **({} if self.score is None else {"score": self.score})}


def choose_pose(options: list[tuple[str, Spherical]], pose: Callable[[Spherical], ServoResult],
                feasibility: Feasibility | None, score: Callable[[Tried], None],
                enough: int = 6) -> tuple[Tried | None, list[Tried]]:
    """The worded view x* (`options[0]`) when the robot can take it and reach it
    (`feasibility.motion`; None: no arm, x* is taken). Otherwise the best photo within
    reach: the alternatives (`options[1:]`, the least departure first) whose pose passes
    the target checks are scored by the critic (`score(t)` sets t.score and t.terms; x*
    is scored too, for the record of what was traded), and the best-scoring whose path
    passes is taken; scores within SCORE_NOISE of the best count as equal and keep the
    least departure. Paths are tried once
    `enough` are scored or one scores GOOD_ENOUGH; when none of those has a path, the
    search goes on. Returns the choice (None: nothing feasible) and every option tried,
    in order."""
    (change, x0), *rest = options
    first = Tried(change, x0, pose(x0), None)
    tried = [first]
    if feasibility is None:
        return first, tried
    first.verdict = feasibility.motion(first.result.T_world_cam)
    if first.verdict.ok:
        return first, tried
    score(first)
    pool: list[Tried] = []

    def with_path() -> Tried | None:
        # Best first, where scores within SCORE_NOISE of the best count as equal and keep
        # the least departure (the pool's order).
        top = max((t.score or 0.0) for t in pool) if pool else 0.0
        ranked = sorted(pool, key=lambda t: -(t.score or 0.0))
        for t in [t for t in pool if (t.score or 0.0) >= top - SCORE_NOISE] + ranked:
            t.verdict = feasibility.motion(t.result.T_world_cam)
            if t.verdict.ok:
                return t
        pool.clear()
        return None

    for change, x in rest:
        result = pose(x)
        t = Tried(change, x, result, feasibility.target(result.T_world_cam))
        tried.append(t)
        if not t.verdict.ok:
            continue
        score(t)
        pool.append(t)
        if len(pool) >= enough or (t.score or 0.0) >= GOOD_ENOUGH:
            chosen = with_path()
            if chosen is not None:
                return chosen, tried
    return with_path(), tried
