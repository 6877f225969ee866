"""Joint-space motion for the simulated mobile Panda (photoagent/robots/sim.py; the
benchmark's reach oracle plans with it too): a path from the arm's configuration to an
IK solution by RRT-Connect in the planning client, the base driven with the arm tucked
when it moves, a path planned before reused when its ends match, then timed within the
Panda's limits (photoagent/robots/trajectory.py)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.robots.trajectory import NoPath, Trajectory, plan_path, time_parametrise

if TYPE_CHECKING:
    from photoagent.sim.robot import IKResult, MobilePanda

BASE_NAMES = ("base_x", "base_y", "base_yaw")
JOINT_NAMES = tuple(f"panda_joint{j + 1}" for j in range(7))
# A path planned before is reused from a start and to a goal this near its ends (m, rad).
REUSE_TOLERANCE = 0.01


def split_configuration(q: np.ndarray, moves_base: bool, still_base: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """A trajectory's configuration as base [3] and joints [7]; without base coordinates
    the base stands at `still_base`."""
    return (q[:3], q[3:]) if moves_base else (still_base, q)


def plan_motion(arm: MobilePanda, ik: IKResult, allowed: Callable[[np.ndarray], bool],
                mc: dict[str, Any], seed: int, known: np.ndarray | None = None) -> Trajectory:
    """A timed joint-space trajectory (base x, y, yaw too when `ik` moves the base) from
    the arm's configuration to the solution `ik`, through configurations clear of the
    arm's world (MobilePanda.collision) whose camera pose `allowed` accepts; `mc` is the
    `robot.motion` config section. NoPath when the planner finds none in its timeout.
    The arm's world is its planning world on a robot and the true scene for the judge's
    reach (photoagent/bench/reach.py): one planner for both. A motion that moves the
    base is planned in three parts where the arm's home pose is clear at both ends
    (`_drive_tucked`); where that finds none, or home is not clear, as one, all ten
    coordinates at once. `known` [K, D]: a path an
    earlier stage planned from here to this pose, taken when each of its states, and
    the edges between them at the planner's resolution, still pass; else a new plan."""
    start_base, start_joints = arm.base.copy(), arm.joints.copy()
    goal_base = ik.base.copy()
    goal_base[2] = start_base[2] + math.remainder(goal_base[2] - start_base[2], math.tau)
    moves_base = bool(np.linalg.norm(goal_base - start_base) > 1e-9)

    def valid(q: np.ndarray) -> bool:
        base, joints = split_configuration(q, moves_base, start_base)
        arm.set_configuration(base, joints)
        if moves_base and arm.platform_collides(base):
            return False
        return arm.collision(joints) is None and allowed(arm.camera_pose())

    if moves_base:
        reach = float(mc["base_margin_m"])
        lo_xy = np.minimum(start_base[:2], goal_base[:2]) - reach
        hi_xy = np.maximum(start_base[:2], goal_base[:2]) + reach
        lower = np.concatenate([lo_xy, [min(start_base[2], goal_base[2]) - math.pi],
                                arm.lower])
        upper = np.concatenate([hi_xy, [max(start_base[2], goal_base[2]) + math.pi],
                                arm.upper])
        start, goal = (np.concatenate([start_base, start_joints]),
                       np.concatenate([goal_base, ik.joints]))
        names = BASE_NAMES + JOINT_NAMES
        v_max = np.concatenate([mc["base_velocity"], mc["joint_velocity"]])
        a_max = np.concatenate([mc["base_acceleration"], mc["joint_acceleration"]])
    else:
        lower, upper, start, goal = arm.lower, arm.upper, start_joints, ik.joints.copy()
        names = JOINT_NAMES
        v_max, a_max = np.array(mc["joint_velocity"]), np.array(mc["joint_acceleration"])
    try:
        step = mc["resolution"] * float(np.linalg.norm(upper - lower))
        reused = None if known is None else _reuse(known, start, goal, valid, step)
        if reused is not None:
            path = reused
            detail = {"planner": "the path planned before, checked again",
                      "states": len(path)}
        else:
            path = None
            if moves_base and valid(np.concatenate([start_base, arm.home])) and valid(
                    np.concatenate([goal_base, arm.home])):
                try:
                    path, detail = _drive_tucked(start, goal, lower, upper, arm.home, valid,
                                                 mc, seed)
                except NoPath:
                    pass  # the motion may need the arm off its home pose on the way
            if path is None:
                path, detail = plan_path(start, goal, lower, upper, valid, mc["timeout_s"],
                                         mc["resolution"], seed)
    finally:
        arm.set_configuration(start_base, start_joints)
    scale = float(mc["speed_scale"])
    trajectory = time_parametrise(names, path, scale * v_max, scale * a_max, mc["dt_s"],
                                  {**detail, "base_moves": moves_base})
    poses = []
    for q in trajectory.positions:
        base, joints = split_configuration(q, moves_base, start_base)
        arm.set_configuration(base, joints)
        poses.append(arm.camera_pose())
    arm.set_configuration(start_base, start_joints)
    return replace(trajectory, camera_poses=np.array(poses))


def _drive_tucked(start: np.ndarray, goal: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  home: np.ndarray, valid: Callable[[np.ndarray], bool], mc: dict[str, Any],
                  seed: int) -> tuple[np.ndarray, dict[str, Any]]:
    """A base motion as a driver makes it: the arm to its home pose `home` [7] where the
    base stands, the base driven with the arm there, then the arm to its goal. Three
    small plans (7, 3 and 7 coordinates; `start`/`goal` [10] are base x, y, yaw and the
    joints, `lower`/`upper` [10] the bounds) where one plan in ten coordinates must find
    the drive and the arm's motion at once; each part has a third of the planning
    timeout, so a motion that cannot be planned costs no more than one plan. Returns
    their states in order [K, 10]; NoPath when a part finds none."""
    def arm_at(base: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        return lambda joints: np.concatenate([base, joints])

    def base_with(joints: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
        return lambda base: np.concatenate([base, joints])

    parts = [(arm_at(start[:3]), start[3:], home, slice(3, None)),
             (base_with(home), start[:3], goal[:3], slice(0, 3)),
             (arm_at(goal[:3]), home, goal[3:], slice(3, None))]
    path, details = [start], []
    for full, a, b, coordinates in parts:
        if np.allclose(a, b, atol=1e-9):
            continue
        states, detail = plan_path(a, b, lower[coordinates], upper[coordinates],
                                   lambda q, full=full: valid(full(q)),
                                   mc["timeout_s"] / 3, mc["resolution"], seed)
        path += [full(q) for q in states[1:]]
        details.append(detail)
    return np.array(path), {"planner": "ompl RRTConnect: arm home, drive, arm to goal",
                            "parts": details, "states": len(path)}


def _reuse(path: np.ndarray, start: np.ndarray, goal: np.ndarray,
           valid: Callable[[np.ndarray], bool], step: float) -> np.ndarray | None:
    """`path` [K, D] with its ends moved onto `start` and `goal` (the IK of the same pose
    again, seeded with the path's end, may differ in the last digits), when it went from
    near them (REUSE_TOLERANCE) and every state on it, `step` apart along each edge,
    passes `valid`; else None."""
    if path.ndim != 2 or path.shape[1] != len(start) or len(path) < 2:
        return None
    if (np.max(np.abs(path[0] - start)) > REUSE_TOLERANCE
            or np.max(np.abs(path[-1] - goal)) > REUSE_TOLERANCE):
        return None
    path = path.copy()
    path[0], path[-1] = start, goal
    for a, b in zip(path[:-1], path[1:], strict=True):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        if not all(valid(a + (k / n) * (b - a)) for k in range(n + 1)):
            return None
    return path
