"""Whether the robot can take a camera pose, asked the way execute will ask it: one check
for solve's alternatives, reflect's candidates and execute's target.

`Feasibility` wraps photoagent/robots/safety.py's own checks (`check_target`,
`check_motion`) with the limits of config `execute.safety`, so planning and execute
cannot disagree on a rule. Cheap before expensive: `target` is the workspace box, the
camera body's clearance and the arm's validation (IK, joint limits, collisions with its
planning scene); `motion` adds the path from where the arm stands now (for the sim arm,
base and joints by RRT-Connect; for the others, the checked Cartesian waypoints). Each
answer is kept per pose, so a pose asked twice costs nothing, and a base the planner
found no drive to is not driven to again from nearby (NO_DRIVE_RADIUS_M).

Safety stays at execute: it runs check_motion again on what the robot knows then (a
lidar scan, a registration). Planning's verdict only spares the arm plans it would
refuse."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photoagent.robots.base import Robot, Validation
from photoagent.robots.safety import (
    Limits,
    Motion,
    Refused,
    SceneClearance,
    check_motion,
    check_target,
)


@dataclass(frozen=True)
class Verdict:
    """The answer for one camera pose."""

    ok: bool
    check: str  # the check that refused it (safety.CHECKS), or what was passed: target, path
    reason: str  # why not; what was checked when ok
    validation: Validation | None = None  # the arm's IK answer, when it got that far
    cost: dict[str, float] = field(default_factory=dict)  # the path's, when one was planned
    path: np.ndarray | None = None  # [K, D] the planned states (a planning driver's)

    def to_json(self) -> dict[str, Any]:
        return {"ok": self.ok, "check": self.check, "reason": self.reason,
                **({"cost": self.cost} if self.cost else {})}

    def solution(self) -> dict[str, Any]:
        """What a later stage hands the driver for this pose (Robot.seed_ik): the arm's
        IK figures and, where one was planned, the path."""
        detail = {} if self.validation is None else dict(self.validation.detail)
        if self.path is not None:
            detail["path"] = np.round(self.path, 9).tolist()
        return detail


# A drive the planner found no path to is not planned again to a base this near it: the
# floor between is as blocked (planning only; execute plans whatever it is sent).
NO_DRIVE_RADIUS_M = 0.3


class Feasibility:
    """The checks of `execute.safety` for a connected robot and its collision model
    (`clearance`: the world model's points)."""

    def __init__(self, robot: Robot, limits: Limits, clearance: SceneClearance) -> None:
        self.robot, self.limits, self.clearance = robot, limits, clearance
        self._targets: dict[bytes, Verdict] = {}
        self._motions: dict[bytes, Verdict] = {}
        self._no_drive: list[np.ndarray] = []  # [2] world: bases no path was found to

    @classmethod
    def from_config(cls, robot: Robot, conf: dict[str, Any], points: np.ndarray,
                    source: str) -> Feasibility:
        """`conf`: the whole configuration (its `execute.safety`); `points` [N, 3] world:
        the world model's points, read from `source` (named in errors)."""
        return cls(robot, Limits.from_config(conf["execute"]["safety"]),
                   SceneClearance(points, robot.T_flange_cam, source))

    def target(self, T_world_cam: np.ndarray) -> Verdict:
        """The pose alone: box, clearance, then the arm's validation."""
        key = np.asarray(T_world_cam, dtype=float).tobytes()
        if key not in self._targets:
            try:
                validation = check_target(self.robot, T_world_cam, self.limits, self.clearance)
            except Refused as e:
                self._targets[key] = Verdict(False, e.check, str(e))
            else:
                self._targets[key] = Verdict(True, "target", validation.reason, validation)
        return self._targets[key]

    def motion(self, T_world_cam: np.ndarray) -> Verdict:
        """The pose and the path to it from where the arm is now."""
        key = np.asarray(T_world_cam, dtype=float).tobytes()
        if key not in self._motions:
            target = self.target(T_world_cam)
            if not target.ok:
                return target
            base = _driven_to(target)
            near = [b for b in self._no_drive if base is not None
                    and np.linalg.norm(base - b) < NO_DRIVE_RADIUS_M]
            if near:  # planning only: execute plans every motion it is sent
                self._motions[key] = Verdict(
                    False, "path", "not planned: its base would stand within "
                    f"{NO_DRIVE_RADIUS_M:.1f} m of {np.round(near[0], 2).tolist()}, where no "
                    "path was found before", target.validation)
                return self._motions[key]
            try:
                motion = check_motion(self.robot, T_world_cam, self.limits, self.clearance)
            except Refused as e:
                self._motions[key] = Verdict(False, e.check, str(e), target.validation)
                if e.check == "path" and base is not None:
                    self._no_drive.append(base)
            else:
                self._motions[key] = Verdict(
                    True, "path", _describe(motion), target.validation, _cost(motion),
                    None if motion.trajectory is None else motion.trajectory.path)
        return self._motions[key]


def _driven_to(target: Verdict) -> np.ndarray | None:
    """[2] world: where a mobile base drives for this target (its IK answer), None when
    the base stays."""
    detail = target.validation.detail if target.validation is not None else {}
    return np.array(detail["base"][:2], float) if detail.get("base_moved") else None


def _cost(motion: Motion) -> dict[str, float]:
    """What the motion costs: its duration, the joint travel (rad) and, where the base
    drives, its travel (m); for waypoint drivers the camera's travel (m)."""
    trajectory = motion.trajectory
    if trajectory is None:
        centres = np.array([motion.start[:3, 3], *(T[:3, 3] for T in motion.waypoints)])
        return {"camera_m": round(float(np.linalg.norm(np.diff(centres, axis=0), axis=1).sum()),
                                  4)}
    steps = np.abs(np.diff(trajectory.path, axis=0))
    cost = {"duration_s": round(trajectory.duration_s, 3)}
    if trajectory.names[0] == "base_x":
        cost["base_m"] = round(float(np.linalg.norm(np.diff(trajectory.path[:, :2], axis=0),
                                                    axis=1).sum()), 4)
        steps = steps[:, 3:]
    cost["joints_rad"] = round(float(steps.sum()), 4)
    return cost


def _describe(motion: Motion) -> str:
    if motion.trajectory is None:
        return f"{len(motion.waypoints)} checked waypoints"
    return (f"a planned path of {len(motion.trajectory.path)} states, "
            f"{len(motion.trajectory.times)} samples checked")
