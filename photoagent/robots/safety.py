"""Safety in one place, for every driver. Every camera pose a motion passes through is
checked before anything moves: the camera centre inside the workspace box, the camera
body clear of the scene's points (the world model's point cloud) by the minimum
clearance, and the driver's own validation (reachability, joint limits, collisions).

- A driver that plans its own joint-space motion (`Robot.plans_motion`: the sim arm)
  validates the target, plans with these checks as a constraint, and every sample of
  the timed trajectory is checked again here before it is followed.
- Other drivers (their controllers interpolate in Cartesian space) get the motion split
  into waypoints no longer than the maximum step (on a straight path, or up and over
  when that one fails), each checked and validated.

A refused motion says which check failed, where, and on which paths. Ctrl-C during a
motion calls the driver's stop before it propagates.

No check is ever vacuous: a collision model without points, or with non-finite ones,
and a target or start pose that is not a finite rigid transform are refused before any
path is planned."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.errors import PhotoAgentError
from photoagent.geometry import camera_center, rotation_deg
from photoagent.robots.base import PathBlocked, Robot, Validation
from photoagent.robots.trajectory import NoPath, Trajectory

# The checks, cheap before expensive: a finite rigid pose, the workspace box, the camera
# body's clearance to the scene's points (a k-d tree query), the arm's own validation
# (IK, joint limits, collisions), and the path from where the arm is.
CHECKS = ("pose", "workspace", "clearance", "reach", "path")


class Refused(PhotoAgentError):
    """A motion the safety checks refused; nothing moved. `check` names the check that
    refused it (one of CHECKS)."""

    exit_code = 7

    def __init__(self, message: str, check: str = "pose") -> None:
        super().__init__(message)
        self.check = check


@dataclass(frozen=True)
class Limits:
    workspace_min: np.ndarray  # [3] world, m: the camera centre stays inside the box
    workspace_max: np.ndarray  # [3]
    clearance_m: float  # camera body (centre to flange) to the nearest scene point
    max_step_m: float  # camera travel per waypoint
    max_step_deg: float  # camera rotation per waypoint
    lifts_m: tuple[float, ...] = ()  # up-and-over paths to try when the straight one fails
    # A camera with no scene point this near is in space the world model knows nothing
    # of (its clearance would be vacuous): refused. None: not checked (a user's override).
    known_within_m: float | None = None

    @classmethod
    def from_config(cls, conf: dict[str, Any]) -> Limits:
        return cls(np.array(conf["workspace_min"], float), np.array(conf["workspace_max"], float),
                   float(conf["clearance_m"]), float(conf["max_step_m"]),
                   float(conf["max_step_deg"]), tuple(float(v) for v in conf["lifts_m"]),
                   None if conf["known_within_m"] is None else float(conf["known_within_m"]))


@dataclass
class Motion:
    """A checked motion: the waypoints (T_world_cam [4, 4], the last is the target) and
    what each check found; for a planning driver, the trajectory (its waypoints are the
    camera poses of the planned path's states)."""

    start: np.ndarray
    waypoints: list[np.ndarray]
    checks: list[dict[str, Any]]
    validations: list[Validation]
    trajectory: Trajectory | None = None


def waypoints(T_from: np.ndarray, T_to: np.ndarray, max_step_m: float,
              max_step_deg: float) -> list[np.ndarray]:
    """Poses from T_from (excluded) to T_to (included): the position on a straight line,
    the rotation by slerp, each step within both limits."""
    from scipy.spatial.transform import Rotation, Slerp

    travel = float(np.linalg.norm(T_to[:3, 3] - T_from[:3, 3]))
    turn = rotation_deg(T_from[:3, :3], T_to[:3, :3])
    n = max(1, math.ceil(max(travel / max_step_m, turn / max_step_deg) - 1e-9))
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([T_from[:3, :3], T_to[:3, :3]]))
    out = []
    for k in range(1, n + 1):
        t = k / n
        T = np.eye(4)
        T[:3, :3] = slerp([t]).as_matrix()[0]
        T[:3, 3] = (1 - t) * T_from[:3, 3] + t * T_to[:3, 3]
        out.append(T_to.copy() if k == n else T)
    return out


MAX_COORDINATE_M = 1000.0  # no arm or handheld camera reaches farther from the origin


def require_pose(T: np.ndarray, what: str) -> np.ndarray:
    """`T` as a float [4, 4] array when it is a finite rigid transform within
    MAX_COORDINATE_M of the origin; Refused otherwise."""
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise Refused(f"{what}: expected a finite 4x4 pose, got "
                      f"{'shape ' + str(T.shape) if T.shape != (4, 4) else 'non-finite values'}"
                      "; nothing moved")
    if np.abs(T[:3, 3]).max() > MAX_COORDINATE_M:
        raise Refused(f"{what}: expected a pose within {MAX_COORDINATE_M:.0f} m of the world "
                      f"origin, got a translation of {np.abs(T[:3, 3]).max():.3g} m; nothing "
                      "moved")
    R = T[:3, :3]
    if (not np.allclose(T[3], [0, 0, 0, 1], atol=1e-6)
            or not np.allclose(R.T @ R, np.eye(3), atol=1e-4) or np.linalg.det(R) < 0):
        raise Refused(f"{what}: expected a rigid transform (a rotation and a translation, "
                      "last row 0 0 0 1); nothing moved")
    return T


class SceneClearance:
    """Distances from the camera body to the scene's points [N, 3] (world), the collision
    model of the clearance check. `source` names where the points came from, for errors."""

    def __init__(self, points: np.ndarray, T_flange_cam: np.ndarray, source: str) -> None:
        from scipy.spatial import cKDTree

        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise Refused(f"{source}: the clearance check has no points to keep the camera "
                          f"from (got an array of shape {points.shape}); nothing moved. "
                          "Rebuild the world model: `photoagent reconstruct RUN --force`")
        bad = int(np.count_nonzero(~np.isfinite(points).all(axis=1)))
        if bad:
            raise Refused(f"{source}: {bad} of {len(points)} points are not finite (NaN or "
                          "inf), so clearances cannot be trusted; nothing moved. Rebuild the "
                          "world model: `photoagent reconstruct RUN --force`")
        self.tree = cKDTree(points)
        self.flange_in_cam = np.linalg.inv(T_flange_cam)[:3, 3]  # the flange, camera frame

    def nearest(self, T_world_cam: np.ndarray) -> tuple[float, np.ndarray]:
        """The smallest distance (m) from the segment camera centre - flange origin to a
        scene point, and that point."""
        flange = T_world_cam[:3, :3] @ self.flange_in_cam + T_world_cam[:3, 3]
        body = np.linspace(camera_center(T_world_cam), flange, 8)
        distances, index = self.tree.query(body)
        k = int(np.argmin(distances))
        return float(distances[k]), self.tree.data[index[k]]


def check_target(robot: Robot, T_target: np.ndarray, limits: Limits,
                 clearance: SceneClearance) -> Validation:
    """The target alone, cheap checks first: a finite rigid pose, the workspace box, the
    camera body's clearance, then the arm's validation (IK, joint limits, collisions).
    Returns that validation; Refused (its `check` says which) when one fails."""
    T_target = require_pose(T_target, "the target camera pose")
    try:
        _check_camera(T_target, "the target", limits, clearance)
    except _Blocked as e:
        raise Refused(f"motion refused before moving: {e}", e.check) from None
    target = robot.validate(T_target)
    if not target.ok:
        raise Refused(f"motion refused before moving: the target: the {robot.name} arm "
                      f"cannot take it: {target.reason}", "reach")
    return target


def check_motion(robot: Robot, T_target: np.ndarray, limits: Limits,
                 clearance: SceneClearance) -> Motion:
    """Every camera pose from where the camera is now to T_target, checked: the target
    (check_target), then the path; Refused (and nothing moved) when no motion passes.
    Planning checks this before a pose is chosen (photoagent/robots/feasibility.py), and
    execute checks it again before anything moves."""
    target = check_target(robot, T_target, limits, clearance)
    T_target = np.asarray(T_target, dtype=float)
    start = require_pose(robot.camera_pose(), f"the {robot.name} arm's current camera pose")
    if robot.plans_motion:
        return _check_trajectory(robot, start, T_target, target, limits, clearance)
    tried = []
    for lift in (0.0, *limits.lifts_m):
        path = _path(start, T_target, lift, limits)
        try:
            checks, validations = _check_path(robot, path, limits, clearance)
        except _Blocked as e:
            tried.append(f"{'straight' if lift == 0 else f'lifted {lift:.2f} m'}: {e}")
            continue
        return Motion(start, path, checks, validations)
    raise Refused("motion refused before moving: " + "; ".join(tried), "path")


def _check_trajectory(robot: Robot, start: np.ndarray, T_target: np.ndarray,
                      target: Validation, limits: Limits, clearance: SceneClearance
                      ) -> Motion:
    """Plan to a checked target within the camera checks, check every sample."""
    def allowed(T: np.ndarray) -> bool:
        try:
            _check_camera(T, "", limits, clearance)
        except _Blocked:
            return False
        return True

    try:
        trajectory = robot.plan(T_target, allowed)
    except NoPath as e:
        raise Refused(f"motion refused before moving: no joint-space path: {e}",
                      "path") from None
    assert trajectory.camera_poses is not None
    poses = trajectory.camera_poses
    checks = []
    for i, T in enumerate(poses):
        where = (f"trajectory sample {i + 1}/{len(poses)} (t = {trajectory.times[i]:.2f} s, "
                 f"camera at {np.round(T[:3, 3], 3).tolist()} m)")
        try:
            checks.append(_check_camera(T, where, limits, clearance))
        except _Blocked as e:
            raise Refused(f"motion refused before moving: {e}", "path") from None
    states = trajectory.path_samples.tolist()
    records = [{"waypoint": k + 1, "t_s": round(float(trajectory.times[i]), 3), **checks[i],
                "valid": True, "validation": f"planned state {k + 1}/{len(states)}; "
                f"{len(poses)} samples checked, clearance >= "
                f"{min(c['clearance_m'] for c in checks):.3f} m"}
               for k, i in enumerate(states)]
    return Motion(start, [poses[i] for i in states], records, [target], trajectory)


def _path(start: np.ndarray, target: np.ndarray, lift: float, limits: Limits
          ) -> list[np.ndarray]:
    if lift == 0:
        return waypoints(start, target, limits.max_step_m, limits.max_step_deg)
    up = np.array([0.0, 0.0, lift])
    start_up, target_up = start.copy(), target.copy()
    start_up[:3, 3] += up
    target_up[:3, 3] += up
    path = waypoints(start, start_up, limits.max_step_m, limits.max_step_deg)
    path += waypoints(start_up, target_up, limits.max_step_m, limits.max_step_deg)
    return path + waypoints(target_up, target, limits.max_step_m, limits.max_step_deg)


class _Blocked(Exception):
    """One pose failed a check (`check`, one of CHECKS)."""

    def __init__(self, message: str, check: str) -> None:
        super().__init__(message)
        self.check = check


def _check_camera(T: np.ndarray, where: str, limits: Limits, clearance: SceneClearance
                  ) -> dict[str, Any]:
    """The workspace box and the camera body's clearance for one camera pose."""
    c = camera_center(T)
    inside = bool(np.all(c >= limits.workspace_min) and np.all(c <= limits.workspace_max))
    if not inside:
        raise _Blocked(f"{where} is outside the workspace box "
                       f"{limits.workspace_min.tolist()} - {limits.workspace_max.tolist()} "
                       "(execute.safety.workspace_min/max)", "workspace")
    distance, point = clearance.nearest(T)
    if limits.known_within_m is not None and distance > limits.known_within_m:
        raise _Blocked(f"{where} has no scene point within {limits.known_within_m:.2f} m "
                       f"(the nearest is {distance:.3g} m away): the world model knows "
                       "nothing of the space there (execute.safety.known_within_m; null "
                       "turns the check off)", "clearance")
    if distance < limits.clearance_m:
        raise _Blocked(f"{where} comes {100 * distance:.1f} cm from the scene's points (at "
                       f"{np.round(point, 3).tolist()}); the clearance is "
                       f"{100 * limits.clearance_m:.1f} cm (execute.safety.clearance_m)",
                       "clearance")
    return {"camera_m": np.round(c, 4).tolist(), "in_workspace": inside,
            "clearance_m": round(distance, 4)}


def _check_path(robot: Robot, path: list[np.ndarray], limits: Limits,
                clearance: SceneClearance) -> tuple[list[dict[str, Any]], list[Validation]]:
    checks, validations = [], []
    for i, T in enumerate(path):
        where = f"waypoint {i + 1}/{len(path)} (camera at {np.round(T[:3, 3], 3).tolist()} m)"
        check = {"waypoint": i + 1, **_check_camera(T, where, limits, clearance)}
        checks.append(check)
        validation = robot.validate(T)
        check.update({"valid": validation.ok, "validation": validation.reason})
        validations.append(validation)
        if not validation.ok:
            raise _Blocked(f"{where}: the {robot.name} arm cannot take it: {validation.reason}",
                           "reach")
    return checks, validations


def execute(robot: Robot, motion: Motion, replan: Callable[[], Motion] | None = None,
            attempts: int = 3) -> list[Motion]:
    """Follow the checked trajectory, or send the checked waypoints in order. When the
    driver stops short because its sensors saw the path blocked (PathBlocked), `replan`
    checks a new motion from there, up to `attempts` motions in all. Returns the motions
    made. Ctrl-C stops the arm, then propagates."""
    made = []
    try:
        while True:
            made.append(motion)
            try:
                if motion.trajectory is not None:
                    robot.follow(motion.trajectory)
                else:
                    for T in motion.waypoints:
                        robot.move_to(T)
                return made
            except PathBlocked as blocked:
                if replan is None or len(made) >= attempts:
                    raise
                try:
                    motion = replan()
                except Refused as e:  # what the robot learned on the way refused it
                    raise Refused(f"{blocked}; from there, with what its sensors added, "
                                  f"the new plan was refused: {e}", e.check) from None
    except KeyboardInterrupt:
        robot.stop()
        raise
