"""The `sim` driver: the pybullet mobile Panda, where the capture left it (the last view's
base and joints).

It knows what a real robot knows. Validation is whole-body IK with joint limits and
self-collision, and collision checks against its planning scene (built from the world
model: photoagent/robots/planning_scene.py), in a pybullet client holding only the
robot, the floor and that scene (`PlanningWorld`). Motions are planned in joint space
(base x, y, yaw and the 7 joints; photoagent/robots/joint_motion.py) by RRT-Connect in
the same client and timed within the Panda's limits (photoagent/robots/trajectory.py).
Every pose it reports is its belief:
forward kinematics of its encoder readings, with its calibrated mount, from the base its
odometry reports; while the base drives, it localises against the capture's lidar scans
(photoagent/robots/localisation.py) and steers out the drift.

The true world (the scene's meshes, the pose errors of photoagent/sim/pose_errors.py,
the true lens and sensor of photoagent/sim/sensor.py) is loaded only to move and to take
the photo: the trajectory is followed there, a contact stops it (`Collided`), and the
photo is rendered from where the camera really is.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.geometry import Intrinsics
from photoagent.robots import register
from photoagent.robots.base import PathBlocked, Robot, RobotError, Validation
from photoagent.robots.joint_motion import BASE_NAMES, plan_motion, split_configuration
from photoagent.robots.localisation import ScanMap, localise, to_base_frame, to_world
from photoagent.robots.occlusion import DepthView, LidarScan
from photoagent.robots.planning_scene import PlanningScene, PlanningWorld
from photoagent.robots.trajectory import Trajectory

if TYPE_CHECKING:
    from photoagent.sim.sensor import SensedFrame

_EXECUTE_SALT = 1  # execute's encoder draws, apart from the capture's
_AHEAD_STRIDE = 5  # base poses ahead checked after a scan: every 5th sample (~1 cm apart)


class Collided(RobotError):
    """The arm touched the true scene while following its trajectory and stopped."""

    exit_code = 7


@dataclass(frozen=True)
class SimStart:
    """Where the simulated arm starts: in its scene, where the capture left it."""

    scene: str  # a scene name or YAML path (photoagent/sim/scene.py)
    seed: int  # the scene variant, which also seeds the pose and sensor errors
    bases: list[np.ndarray]  # [3] each: the believed base x, y (m), yaw (rad) of every
    #                          captured view in order; the last is where the arm is
    joints: list[np.ndarray]  # [7] each: the encoders' reading at every view (rad)
    scans: list[LidarScan]  # the base lidar's at every view
    views: list[DepthView]  # the captured depth, with the poses it believes


@register
class SimRobot(Robot):
    name = "sim"
    hardware = False
    plans_motion = True

    def __init__(self, config: dict[str, Any], T_flange_cam: np.ndarray,
                 T_world_base: np.ndarray, start: SimStart,
                 planning_scene: PlanningScene) -> None:
        super().__init__(config["robot"], T_flange_cam, T_world_base)
        self.config = config  # camera and capture (the lens, the sensor) for the photo
        self.motion_conf = config["robot"]["motion"]
        self.start = start
        self.planning_scene = planning_scene
        self._stack = contextlib.ExitStack()
        self._solutions: dict[bytes, Any] = {}  # IK of validated poses, by pose bytes
        self._seeds: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}  # from seed_ik
        self._paths: dict[bytes, np.ndarray] = {}  # planned paths from seed_ik, by _key
        self.arm = None  # the robot's model of itself, in its planning world
        self._body = None  # the arm in the true world, loaded to move or photograph
        self._moves = 0
        self._sensed: tuple[tuple[bytes, int], SensedFrame] | None = None  # _sense's last
        self._scans = 0

    def connect(self) -> None:
        from photoagent.sim.capture import start_base
        from photoagent.sim.pose_errors import PoseErrors
        from photoagent.sim.robot import MobilePanda
        from photoagent.sim.scene import load_scene

        start = self.start
        self.scene = load_scene(start.scene, start.seed)
        world = self._stack.enter_context(PlanningWorld())
        self.arm = MobilePanda(world, start.bases[-1].copy(), self.conf)
        body = [self.arm.body_points(base, joints)
                for base, joints in zip(start.bases, start.joints, strict=True)]
        self.planning_scene = self.planning_scene.clear_of(np.concatenate(body))
        world.load(self.planning_scene)
        self.arm.joints = start.joints[-1].copy()
        self.arm.set_configuration(self.arm.base, self.arm.joints)
        self.errors = PoseErrors.from_config(self.conf["pose_errors"], start.seed)
        self._driven: list[np.ndarray] = []  # where it stood: odometry replays these
        self._correction = np.zeros(3)  # how far localising has steered it off its odometry
        hits = [scan.hits for scan in start.scans if len(scan.hits)]
        localising = self.conf["localisation"]
        self._map = (ScanMap.from_hits(np.concatenate(hits), localising["line_m"])
                     if localising["enabled"] and hits else None)
        for base in [start_base(self.scene), *start.bases]:
            self._stood_at(base)
        self._true_joints = self.errors.true_joints(start.joints[-1], len(start.bases) - 1)

    def disconnect(self) -> None:
        self._stack.close()
        self.arm = self._body = None

    def _connected(self):
        if self.arm is None:
            raise RobotError("sim: not connected")
        return self.arm

    def joints(self) -> np.ndarray:
        return self._connected().joints.copy()

    def base(self) -> np.ndarray:
        """[3] the mobile base as the robot believes it: x, y (m), yaw (rad)."""
        return self._connected().base.copy()

    def camera_pose(self) -> np.ndarray:
        return self._connected().camera_pose(self._connected().joints)

    @property
    def driven_m(self) -> float:
        """How far the base has driven since the capture began."""
        bases = np.array(self._driven)[:, :2]
        return float(np.linalg.norm(np.diff(bases, axis=0), axis=1).sum())

    def true_camera_pose(self) -> np.ndarray:
        """T_world_cam [4, 4] where the camera really is (for the judge only)."""
        from photoagent.sim.pose_errors import true_camera_pose

        return true_camera_pose(self._connected(), self.errors, self._offset(),
                                self._true_joints)

    def seed_ik(self, T_world_cam: np.ndarray, solution: dict[str, Any]) -> None:
        """`solution`: a Validation.detail of this driver (base x, y m, yaw deg; joints)
        and, where an earlier stage planned to the pose, its `path` ([K, D] states from
        where the arm stands): plan tries that path first, checked again state by
        state, so the stages that agree on a pose agree on its path."""
        if solution.get("reachable"):
            key = _key(T_world_cam)
            base = np.array([*solution["base"][:2], math.radians(solution["base"][2])])
            self._seeds[key] = (base, np.array(solution["joints"], float))
            if solution.get("path"):
                self._paths[key] = np.array(solution["path"], float)

    def validate(self, T_world_cam: np.ndarray) -> Validation:
        key = _key(T_world_cam)
        ik = self._connected().solve(T_world_cam, self._seeds.get(key))
        if ik.reachable:
            self._solutions[key] = ik
        return Validation(ik.reachable, ik.reason or "whole-body IK, joint limits, "
                          "collisions with the planning scene", ik.joints, ik.to_json())

    # ------------------------------------------------------------------ motion

    def plan(self, T_world_cam: np.ndarray, allowed: Callable[[np.ndarray], bool]
             ) -> Trajectory:
        """Through configurations clear of the planning scene (NoPath when the planner
        finds none in `robot.motion.timeout_s`)."""
        arm = self._connected()
        key = _key(T_world_cam)
        ik = self._solutions.get(key)
        if ik is None:
            ik = arm.solve(T_world_cam)
            if not ik.reachable:
                raise RobotError(f"sim: the target is not reachable: {ik.reason}")
        return plan_motion(arm, ik, allowed, self.motion_conf, 1 + self.start.seed + self._moves,
                           self._paths.get(key))

    def follow(self, trajectory: Trajectory) -> None:
        """Follow the trajectory in the true world. While the base moves, its lidar scans
        every `robot.motion.scan_every_m` (and once where it stops): each scan localises
        it against the capture's (`robot.localisation`) and adds what it met to the
        planning scene (`_scan`); when that shows the rest of the path blocked, for the
        base or the arm (`_blocked_ahead`), the arm stops there, clear (PathBlocked: plan
        again). A contact stops it where it touched (Collided)."""
        from photoagent.sim.robot import MobilePanda
        from photoagent.sim.world import SimWorld

        arm = self._connected()
        if self._body is None:
            world = self._stack.enter_context(SimWorld(self.scene))
            self._world = world
            self._body = MobilePanda(world, arm.base.copy(), self.conf)
        moves_base = trajectory.names[0] == BASE_NAMES[0]
        start_base = arm.base.copy()
        end = trajectory.positions[-1]
        end_base = end[:3] if moves_base else start_base
        # The odometry's drift over the drive, spread along it by the distance driven.
        drift_start = self.errors.base_offsets(self._driven)[-1]
        drift_end = (self.errors.base_offsets([*self._driven, end_base])[-1] if moves_base
                     else drift_start)
        travel = float(np.linalg.norm(end_base[:2] - start_base[:2]))
        scanned_at = None
        for i, (t, q) in enumerate(zip(trajectory.times, trajectory.positions, strict=True)):
            base, joints = split_configuration(q, moves_base, start_base)
            share = (float(np.linalg.norm(base[:2] - start_base[:2])) / travel
                     if travel > 1e-9 else 1.0)
            offset = drift_start + share * (drift_end - drift_start) - self._correction
            self._body.set_configuration(base + offset, joints)
            contact = self._body.contact(joints)
            if contact is not None:
                self._stop_at(base, joints, moves_base)
                raise Collided(f"sim: stopped at t = {t:.2f} s of {trajectory.duration_s:.2f} s "
                               f"on contact with the true scene ({contact})")
            if moves_base and (scanned_at is None or np.linalg.norm(base[:2] - scanned_at)
                               >= self.motion_conf["scan_every_m"]):
                scanned_at = base[:2].copy()
                added = self._scan(base, offset, joints)
                blocked = self._blocked_ahead(trajectory.positions[i + 1:], added)
                if blocked is not None:
                    self._stop_at(base, joints, moves_base)
                    raise PathBlocked(f"sim: stopped at t = {t:.2f} s of "
                                      f"{trajectory.duration_s:.2f} s: {blocked}")
        if moves_base:  # where it stopped, it localises once more
            self._scan(end_base, drift_end - self._correction, end[3:])
        self._moves += 1
        arm.base, arm.joints = end_base.copy(), (end[3:] if moves_base else end).copy()
        arm.set_configuration(arm.base, arm.joints)
        if moves_base:
            self._stood_at(end_base)
        self._true_joints = self.errors.true_joints(arm.joints, self._moves, _EXECUTE_SALT)
        self._body.set_configuration(arm.base + self._offset(), self._true_joints)

    def _stop_at(self, base: np.ndarray, joints: np.ndarray, moved_base: bool) -> None:
        """The arm stands here now (its belief: the commanded configuration)."""
        arm = self._connected()
        self._moves += 1
        arm.base, arm.joints = base.copy(), joints.copy()
        arm.set_configuration(arm.base, arm.joints)
        if moved_base:
            self._stood_at(base)
        self._true_joints = self.errors.true_joints(arm.joints, self._moves, _EXECUTE_SALT)

    def _stood_at(self, base: np.ndarray) -> None:
        """The base stood at `base` [3]: its odometry counts it, and the floor under it
        (with the map's inflation) is floor it knows is free."""
        self._driven.append(base.copy())
        world = self._connected().world
        world.stood |= self.planning_scene.cells_under(self.arm.footprint(base),
                                                       self.planning_scene.inflation)

    def _scan(self, base: np.ndarray, offset: np.ndarray, joints: np.ndarray) -> list[int]:
        """Scan with the base lidar, standing at `base` [3] as it believes and `offset`
        [3] off it in truth, the arm at `joints` [7]; localise against the capture's
        scans, steering the base back onto its believed pose (a base controller tracking
        its localised pose), and add the scan, placed from where it found itself, to the
        planning scene (PlanningScene.with_scan). Returns the arm-only bodies it added
        to the planning world (the columns above what it met that were not known)."""
        rng = np.random.default_rng([self.start.seed, 0x11DA, self._moves, self._scans])
        self._scans += 1
        hits = self._body.base_scan(base + offset, base, rng)
        origin = base
        if self._map is not None:
            local = to_base_frame(hits, base)
            found = localise(local, base, self._map, self.conf["localisation"])
            if found is not None:
                self._correction = self._correction + (found - base)
                hits, origin = to_world(local, found), found
        arm = self._connected()
        body = arm.body_points(origin, joints)
        self.planning_scene = self.planning_scene.with_scan(LidarScan(origin[:2], hits), body)
        return arm.world.add_unseen(self.planning_scene)

    def _blocked_ahead(self, ahead: np.ndarray, added: list[int]) -> str | None:
        """What blocks the rest of the trajectory, `ahead` [K, 10] (base, joints), in
        the map after a scan, or None. The base: a pose the map now blocks by half its
        inflation (the plan kept the whole: the lidar's noise alone should not stop a
        drive the plan gave room for). The arm: a configuration that comes within half
        the clearance of the columns the scan `added` (bodies of the planning world)."""
        arm = self._connected()
        scene = self.planning_scene
        margin = float(self.conf["clearance_m"]) / 2
        try:
            for q in ahead[::_AHEAD_STRIDE]:
                base, joints = q[:3], q[3:]
                if not scene.base_cells_free(arm.footprint(base), arm.world.stood,
                                             scene.inflation / 2):
                    where = np.round(base[:2], 2).tolist()
                    return f"the base lidar saw the path blocked at {where}"
                if added:
                    arm.set_configuration(base, joints)
                    if arm.comes_near(added, margin):
                        where = np.round(base[:2], 2).tolist()
                        return f"the base lidar met something under the arm's path, near {where}"
        finally:
            arm.set_configuration(arm.base, arm.joints)
        return None

    def move_to(self, T_world_cam: np.ndarray) -> None:
        """Plan and follow a trajectory to a validated pose (safety.execute sends the
        trajectory it checked instead)."""
        self.follow(self.plan(T_world_cam, lambda T: True))

    def _offset(self) -> np.ndarray:
        """[3] the true base minus the believed one now."""
        return self.errors.base_offsets(self._driven)[-1] - self._correction

    def capture(self) -> np.ndarray:
        return self._sense().rgb

    def capture_depth(self) -> tuple[np.ndarray, Intrinsics]:
        """The depth as capture keeps it (its edge filter applied), with the calibrated
        intrinsics (the true lens is off them by the calibration error)."""
        from photoagent.depth_filter import drop_mixed_pixels
        from photoagent.sim.capture import camera_intrinsics

        K = camera_intrinsics(self.config["camera"])
        depth = self._sense().depth
        return drop_mixed_pixels(depth, K.fx, self.config["capture"]["depth_filter"]), K

    def _sense(self) -> SensedFrame:
        """What the wrist camera senses from where it truly is."""
        from photoagent.sim.capture import camera_intrinsics
        from photoagent.sim.sensor import sense, sensor_rng, true_intrinsics

        if self._body is None:
            raise RobotError("sim: the camera is read after a motion (follow first)")
        T_true = self.true_camera_pose()
        # One frame per pose: its noise is drawn by the count of moves, so the photo
        # after a registration that did not move is that registration's frame, and the
        # renderer (a quarter of a second) runs once for both.
        key = (T_true.tobytes(), self._moves)
        if self._sensed is None or self._sensed[0] != key:
            sensing = self.config["capture"]
            K = camera_intrinsics(self.config["camera"])
            lens = true_intrinsics(K, sensing, sensor_rng(self.start.seed))
            render = self._world.render(T_true, lens)
            rng = np.random.default_rng([self.start.seed, 0xD435, 1 + self._moves])
            self._sensed = (key, sense(render.rgb, render.depth, lens.fx, sensing, rng))
        return self._sensed[1]

    def stop(self) -> None:
        """Each trajectory sample is applied in one step: nothing is left in motion."""


def _key(T_world_cam: np.ndarray) -> bytes:
    """A pose's key for what is kept of it: rounded to a micrometre, so the pose another
    stage rebuilt from the same spherical view (equal but for the last bits) finds it."""
    return np.round(np.asarray(T_world_cam, float), 6).tobytes()
