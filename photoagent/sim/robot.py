"""The simulated robot: a Franka Panda (pybullet_data) on a planar mobile base (x, y, yaw)
carrying the wrist camera, with whole-body inverse kinematics.

IK for a camera pose `T_world_cam`: pybullet's null-space IK gives a seed, damped least
squares on the camera frame refines it (restarting from random configurations when it
stalls), joint limits clip every step, and a solution must be free of self- and scene
collisions. The base stays where it is unless the arm alone cannot reach; then base poses
around the target are tried nearest first and the move is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from photoagent import handeye
from photoagent.geometry import (
    matrix_to_quat_wxyz,
    quat_wxyz_to_matrix,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    se3,
)
from photoagent.sim.kinematics import Chain, link_samples, pose_error
from photoagent.sim.world import SimWorld

ARM_URDF = "franka_panda/panda.urdf"  # pybullet_data's
ARM_JOINTS = 7
HAND_LINK = 8  # panda_hand: the flange frame the camera is mounted on
FINGER_JOINTS = (9, 10)
_SHOULDER_HEIGHT = 0.333  # panda joint 2 above the arm's base (m)
_REACH = 0.95  # shoulder to camera, arm stretched, with the camera mount (m)
LIDAR_HEIGHT, LIDAR_RANGE = 0.2, 6.0  # the base's planar lidar (m)
FLOOR_SCAN_HEIGHT, FLOOR_SCAN_RANGE, FLOOR_SCAN_MIN = 0.3, 1.5, 0.01  # its floor-facing ring
# Link pairs that touch by construction (neighbours through the wrist's fixed links and
# the gripper); everything else must keep clear.
_ALLOWED_SELF = {(5, 7), (6, 8), (5, 8), (6, 9), (6, 10), (8, 9), (8, 10), (9, 10), (7, 9),
                 (7, 10), (8, 11), (9, 11), (10, 11), (6, 11), (7, 11)}


@dataclass(frozen=True)
class IKResult:
    reachable: bool
    joints: np.ndarray  # [7] arm joints (rad)
    base: np.ndarray  # [3] x, y (m), yaw (rad)
    base_moved: bool
    pos_err_m: float
    rot_err_deg: float
    reason: str  # why not reachable; "" when reachable

    def to_json(self) -> dict[str, Any]:
        return {"reachable": self.reachable, "joints": self.joints.tolist(),
                "base": [self.base[0], self.base[1], math.degrees(self.base[2])],
                "base_moved": self.base_moved, "pos_err_m": self.pos_err_m,
                "rot_err_deg": self.rot_err_deg, "reason": self.reason}


class MobilePanda:
    """The arm in a SimWorld. `conf` is the `robot` config section."""

    def __init__(self, world: SimWorld, base: np.ndarray, conf: dict[str, Any]) -> None:
        pb, c = world.pb, world.client
        self.world, self.pb, self.c = world, pb, c
        self.conf = conf
        self.T_flange_cam = handeye.transform_from_config(conf["camera_mount"])
        self.base_height = float(conf["base_height"])
        half = np.array(conf["base_size"]) / 2
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[*half, self.base_height / 2],
                                   rgbaColor=[0.2, 0.2, 0.22, 1], physicsClientId=c)
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[*half, self.base_height / 2],
                                      physicsClientId=c)
        self.platform = pb.createMultiBody(0, col, vis, [0, 0, self.base_height / 2],
                                           physicsClientId=c)
        self.arm = pb.loadURDF(ARM_URDF, [0, 0, self.base_height], useFixedBase=True,
                               physicsClientId=c)
        info = [pb.getJointInfo(self.arm, j, physicsClientId=c) for j in range(ARM_JOINTS)]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        self.home = np.clip(np.array(conf["home_joints"], dtype=float), self.lower, self.upper)
        for j in FINGER_JOINTS:
            pb.resetJointState(self.arm, j, 0.04, physicsClientId=c)
        self._chain, self._root_offset = self._kinematics()
        self.base = np.array([base[0], base[1], base[2]], dtype=float)
        self.joints = self.home.copy()
        self.set_configuration(self.base, self.joints)
        # no camera pose above this is reachable: the shoulder plus the stretched arm
        self.max_camera_height = self.base_height + _SHOULDER_HEIGHT + _REACH
        self._rng = np.random.default_rng(0)
        self._moved: IKResult | None = None  # the last solution that moved the base
        self._link_samples: dict[int, np.ndarray] | None = None  # body_points' fill

    # -------------------------------------------------------------- kinematics

    def set_configuration(self, base: np.ndarray, joints: np.ndarray) -> None:
        pb, c = self.pb, self.c
        x, y, yaw = base
        quat = [0, 0, math.sin(yaw / 2), math.cos(yaw / 2)]
        pb.resetBasePositionAndOrientation(self.arm, [x, y, self.base_height], quat,
                                           physicsClientId=c)
        pb.resetBasePositionAndOrientation(self.platform, [x, y, self.base_height / 2], quat,
                                           physicsClientId=c)
        for j in range(ARM_JOINTS):
            pb.resetJointState(self.arm, j, float(joints[j]), physicsClientId=c)

    def camera_pose(self, joints: np.ndarray | None = None) -> np.ndarray:
        """T_world_cam by forward kinematics with the calibrated mount (sets the joints
        when given)."""
        return handeye.camera_pose(self.flange_pose(joints), self.T_flange_cam)

    def flange_pose(self, joints: np.ndarray | None = None) -> np.ndarray:
        """T_world_flange [4, 4] by forward kinematics (sets the joints when given)."""
        if joints is not None:
            for j in range(ARM_JOINTS):
                self.pb.resetJointState(self.arm, j, float(joints[j]), physicsClientId=self.c)
        state = self.pb.getLinkState(self.arm, HAND_LINK, computeForwardKinematics=True,
                                     physicsClientId=self.c)
        return se3(quat_wxyz_to_matrix(quat_xyzw_to_wxyz(state[5])), state[4])

    def _kinematics(self) -> tuple[Chain, np.ndarray]:
        """The arm's chain to the flange (its URDF, in numpy), and where its root link
        sits in the frame `set_configuration` places (pybullet places the base link's
        inertial frame): measured once, at the zero configuration."""
        import pybullet_data

        chain = Chain.from_urdf(Path(pybullet_data.getDataPath()) / ARM_URDF, "panda_link0",
                                "panda_hand")
        self.set_configuration(np.zeros(3), np.zeros(ARM_JOINTS))
        placed = se3(np.eye(3), np.array([0.0, 0.0, self.base_height]))
        return chain, (np.linalg.inv(placed) @ self.flange_pose()
                       @ np.linalg.inv(chain.tip_poses(np.eye(4), np.zeros(ARM_JOINTS))[0]))

    def camera_poses(self, base: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """[K, 4, 4] T_world_cam for the arm's configurations `joints` [K, 7] with the
        base at `base` (x, y, yaw), by the chain's forward kinematics: pybullet's to
        float precision, without setting anything."""
        x, y, yaw = base
        c, s = math.cos(yaw), math.sin(yaw)
        placed = se3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                     np.array([x, y, self.base_height]))
        return self._chain.tip_poses(placed @ self._root_offset, joints) @ self.T_flange_cam

    def move_to(self, result: IKResult) -> np.ndarray:
        """Apply a reachable solution; returns the reached T_world_cam."""
        if not result.reachable:
            raise ValueError(f"refusing to move to an unreachable pose: {result.reason}")
        self.base, self.joints = result.base.copy(), result.joints.copy()
        self.set_configuration(self.base, self.joints)
        return self.camera_pose()

    # --------------------------------------------------------------------- IK

    def solve(self, T_world_cam: np.ndarray,
              found: tuple[np.ndarray, np.ndarray] | None = None) -> IKResult:
        """Whole-body IK: the arm from the current base first, then base moves. Poses
        are often asked in clusters (reflect's candidates, a motion's waypoints): the
        base a previous pose moved to is tried first, seeded with its joints. `found`,
        a base [3] and joints [7] found for this pose before (another stage's
        validation), goes before all of these."""
        tried_first = [found] if found is not None else []
        if self._moved is not None:
            tried_first.append((self._moved.base, self._moved.joints))
        for base, joints in tried_first:
            if not self.conf["allow_base_motion"] and np.linalg.norm(base - self.base) > 1e-9:
                continue
            result = self._solve_arm(T_world_cam, base, 2, joints)
            if result.reachable:
                if result.base_moved:
                    self._moved = result
                self.set_configuration(self.base, self.joints)
                return result
        best = self._solve_arm(T_world_cam, self.base)
        if best.reachable or not self.conf["allow_base_motion"]:
            self.set_configuration(self.base, self.joints)
            return best
        for base in self._base_candidates(T_world_cam):
            result = self._solve_arm(T_world_cam, base, restarts=2)
            if result.reachable:
                self._moved = result
                self.set_configuration(self.base, self.joints)
                return result
        self.set_configuration(self.base, self.joints)
        return best

    def _base_candidates(self, T_world_cam: np.ndarray) -> list[np.ndarray]:
        """Base poses facing the camera target, on rings around it, nearest to now first."""
        target = T_world_cam[:3, 3]
        shoulder_height = self.base_height + _SHOULDER_HEIGHT
        candidates = []
        for radius in self.conf["base_search_radii"]:
            for k in range(12):
                a = 2 * math.pi * k / 12
                xy = target[:2] + radius * np.array([math.cos(a), math.sin(a)])
                yaw = math.atan2(target[1] - xy[1], target[0] - xy[0])
                if math.hypot(radius, target[2] - shoulder_height) > _REACH:
                    continue
                candidates.append(np.array([xy[0], xy[1], yaw]))
        now = self.base
        return sorted(candidates, key=lambda b: float(np.linalg.norm(b[:2] - now[:2])))

    def _solve_arm(self, T_world_cam: np.ndarray, base: np.ndarray,
                   restarts: int | None = None, seed_joints: np.ndarray | None = None
                   ) -> IKResult:
        pb, c = self.pb, self.c
        self.set_configuration(base, self.joints)
        if self.platform_collides(base):
            return self._result(False, self.joints, base, math.inf, math.inf,
                                "the base would collide with the scene here")
        T_flange = handeye.flange_target(T_world_cam, self.T_flange_cam)
        seed = pb.calculateInverseKinematics(
            self.arm, HAND_LINK, T_flange[:3, 3].tolist(),
            quat_wxyz_to_xyzw(matrix_to_quat_wxyz(T_flange[:3, :3])).tolist(),
            lowerLimits=self.lower.tolist(), upperLimits=self.upper.tolist(),
            jointRanges=(self.upper - self.lower).tolist(), restPoses=self.home.tolist(),
            maxNumIterations=100, residualThreshold=1e-5, physicsClientId=c,
        )
        seeds = [np.clip(np.array(seed[:ARM_JOINTS]), self.lower, self.upper), self.joints]
        if seed_joints is not None:
            seeds.insert(0, seed_joints)
        tol_pos, tol_rot = self.conf["ik_tolerance_m"], math.radians(self.conf["ik_tolerance_deg"])
        best: IKResult | None = None
        restarts = self.conf["ik_restarts"] if restarts is None else restarts
        for attempt in range(restarts + len(seeds)):
            q0 = seeds[attempt] if attempt < len(seeds) else self._rng.uniform(self.lower,
                                                                                 self.upper)
            q, pos_err, rot_err = self._refine(q0, T_world_cam, base)
            if pos_err <= tol_pos and rot_err <= tol_rot:
                collision = self.collision(q)
                result = self._result(collision is None, q, base, pos_err, rot_err,
                                      collision or "")
                if result.reachable:
                    return result
            else:
                result = self._result(False, q, base, pos_err, rot_err,
                                      f"unreachable: residual {1000 * pos_err:.1f} mm, "
                                      f"{math.degrees(rot_err):.2f} deg")
            if best is None or result.pos_err_m < best.pos_err_m:
                best = result
        assert best is not None
        return best

    def _result(self, ok, q, base, pos_err, rot_err, reason) -> IKResult:
        moved = bool(np.linalg.norm(base[:2] - self.base[:2]) > 1e-9
                     or abs(base[2] - self.base[2]) > 1e-9)
        return IKResult(ok, np.array(q), np.array(base), moved, float(pos_err),
                        float(math.degrees(rot_err)), reason)

    def _refine(self, q: np.ndarray, T_target: np.ndarray, base: np.ndarray
                ) -> tuple[np.ndarray, float, float]:
        """Damped least squares on the camera frame, with a numerical Jacobian (the pose
        and its seven nudged copies in one batch of forward kinematics), the base at
        `base`."""
        damping, eps = 0.05, 1e-6
        q = q.copy()
        nudges = eps * np.eye(ARM_JOINTS)
        history: list[float] = []
        for _ in range(self.conf["ik_iterations"]):
            poses = self.camera_poses(base, np.vstack([q, q + nudges]))
            error = pose_error(poses[0], T_target)
            pos_err, rot_err = float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))
            if pos_err < 1e-5 and rot_err < 1e-5:
                break
            history.append(pos_err + 0.1 * rot_err)
            if len(history) > 10 and history[-1] > 0.9 * history[-11]:
                break  # stalled at a joint limit or a local minimum: let a restart try
            J = np.stack([(error - pose_error(T, T_target)) / eps for T in poses[1:]], axis=1)
            # Damping shrinks with the error: robust far away, quadratic-like close in.
            lam = min(damping, max(1e-3, pos_err + 0.1 * rot_err))
            step = J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(6), error)
            step *= min(1.0, 0.3 / max(np.abs(step).max(), 1e-12))  # at most 0.3 rad a step
            q = np.clip(q + step, self.lower, self.upper)
        error = pose_error(self.camera_poses(base, q)[0], T_target)
        return q, float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))

    # -------------------------------------------------------------- collisions

    def _scene_bodies(self) -> list[int]:
        bodies = [b for o in self.world.objects for b in o.bodies]
        return bodies + self.world.support_bodies

    def base_scan(self, true_base: np.ndarray, believed_base: np.ndarray,
                  rng: np.random.Generator) -> np.ndarray:
        """[S, 2] world: the hits of the base's planar lidar (at `LIDAR_HEIGHT`, 1 deg
        apart, to `LIDAR_RANGE`, 1 cm noise) and of its floor-facing depth ring, from
        where the base truly is, placed as the robot would: from the pose it believes."""
        pb, c = self.pb, self.c
        angles = np.radians(np.arange(360.0))
        directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        clear = 0.5 * float(np.linalg.norm(self.conf["base_size"])) + 0.01  # off its body
        starts = np.column_stack([true_base[:2] + clear * _rotate(directions, true_base[2]),
                                  np.full(len(angles), LIDAR_HEIGHT)])
        ends = np.column_stack([true_base[:2] + LIDAR_RANGE * _rotate(directions,
                                                                       true_base[2]),
                                np.full(len(angles), LIDAR_HEIGHT)])
        hits = pb.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=c)
        ranges = np.array([clear + h[2] * (LIDAR_RANGE - clear) for h in hits])
        seen = np.array([h[0] >= 0 and h[0] not in (self.arm, self.platform) for h in hits])
        ranges = ranges[seen] + 0.01 * rng.standard_normal(int(seen.sum()))
        local = directions[seen] * ranges[:, None]
        return np.concatenate([believed_base[:2] + _rotate(local, believed_base[2]),
                               self._floor_scan(true_base, believed_base, clear, rng)])

    def _floor_scan(self, true_base: np.ndarray, believed_base: np.ndarray, clear: float,
                    rng: np.random.Generator) -> np.ndarray:
        """[S, 2] world: what the base's floor-facing depth ring sees standing on the
        floor (higher than `FLOOR_SCAN_MIN`) from FLOOR_SCAN_HEIGHT, every 5 deg around
        and every 0.1 m from the base's edge to FLOOR_SCAN_RANGE: low things the planar
        lidar passes over, such as a book lying on the floor."""
        angles = np.radians(np.arange(0.0, 360.0, 5.0))
        reach = np.arange(clear + 0.1, FLOOR_SCAN_RANGE + 1e-9, 0.1)
        directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        world_dirs = _rotate(directions, true_base[2])
        start_xy = true_base[:2] + clear * world_dirs
        ends_xy = (true_base[:2] + world_dirs[:, None, :] * reach[None, :, None]).reshape(-1, 2)
        starts = np.column_stack([np.repeat(start_xy, len(reach), axis=0),
                                  np.full(len(ends_xy), FLOOR_SCAN_HEIGHT)])
        ends = np.column_stack([ends_xy, np.full(len(ends_xy), -0.01)])
        hits = self.pb.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=self.c)
        floor = self.world.support_bodies[0]
        found = [h[3][:2] for h in hits if h[0] >= 0 and h[0] not in (
            self.arm, self.platform, floor) and h[3][2] > FLOOR_SCAN_MIN]
        if not found:
            return np.zeros((0, 2))
        local_true = _rotate(np.array(found) - true_base[:2], -true_base[2])
        local = local_true + 0.01 * rng.standard_normal(local_true.shape)
        return believed_base[:2] + _rotate(local, believed_base[2])

    def body_points(self, base: np.ndarray, joints: np.ndarray) -> np.ndarray:
        """[P, 3] world: points filling the arm's links (the convex hulls pybullet
        collides, `BODY_SAMPLES` points each) and the platform, 1.5 cm apart, at this
        configuration (which stays set)."""
        pb, c = self.pb, self.c
        if self._link_samples is None:
            self._link_samples = link_samples(pb, c, self.arm)
        self.set_configuration(base, joints)
        filled = []
        for link, local in self._link_samples.items():  # vertices in the link's COM frame
            if link < 0:
                position, orientation = pb.getBasePositionAndOrientation(self.arm,
                                                                         physicsClientId=c)
            else:
                position, orientation = pb.getLinkState(self.arm, link,
                                                        computeForwardKinematics=True,
                                                        physicsClientId=c)[:2]
            R = quat_wxyz_to_matrix(quat_xyzw_to_wxyz(np.array(orientation)))
            filled.append(local @ R.T + np.array(position))
        hx, hy = np.array(self.conf["base_size"]) / 2
        grid = np.mgrid[-hx:hx + 1e-9:0.015, -hy:hy + 1e-9:0.015,
                        0:self.base_height + 1e-9:0.015].reshape(3, -1).T
        filled.append(np.column_stack([_rotate(grid[:, :2], base[2]) + base[:2], grid[:, 2]]))
        return np.concatenate(filled)

    def footprint(self, base: np.ndarray) -> np.ndarray:
        """[4, 2] world: the corners of the base's footprint at `base` (x, y, yaw)."""
        hx, hy = np.array(self.conf["base_size"]) / 2
        c, s = math.cos(base[2]), math.sin(base[2])
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        return local @ np.array([[c, s], [-s, c]]) + np.asarray(base[:2])

    def platform_collides(self, base: np.ndarray) -> bool:
        """Whether the base at `base` (where the platform is set) hits the scene or
        stands on floor the world's map blocks."""
        margin = self.conf["clearance_m"]
        floor = self.world.support_bodies[0]
        if not self.world.base_allowed(self.footprint(base)):
            return True
        for body in self._scene_bodies():
            if body == floor or body in self.world.arm_only_bodies:
                continue  # it rests on the floor; its lidar, not the unseen voxels, guards it
            if self.pb.getClosestPoints(self.platform, body, margin, physicsClientId=self.c):
                return True
        return False

    def collision(self, joints: np.ndarray) -> str | None:
        """Why this configuration collides (self or scene), or None when it is clear."""
        pb, c = self.pb, self.c
        self.camera_pose(joints)
        margin = self.conf["clearance_m"]
        links = range(-1, pb.getNumJoints(self.arm, physicsClientId=c))
        floor = self.world.support_bodies[0]
        for body in self._scene_bodies():
            # the arm's base and first link sit on the platform above the floor
            link = self._first_link_near(body, margin, 1 if body == floor else -1)
            if link is not None:
                return f"collision: arm link {link} with {self._body_name(body)}"
        for a in links:
            for b in links:
                if b <= a + 1 or (a, b) in _ALLOWED_SELF:
                    continue
                if pb.getClosestPoints(self.arm, self.arm, 0.0, linkIndexA=a, linkIndexB=b,
                                       physicsClientId=c):
                    return f"self-collision: arm links {a} and {b}"
        for link in range(2, ARM_JOINTS + 1):
            if pb.getClosestPoints(self.arm, self.platform, 0.0, linkIndexA=link,
                                   physicsClientId=c):
                return f"collision: arm link {link} with the mobile base"
        states = pb.getLinkStates(self.arm, list(links)[1:], computeForwardKinematics=True,
                                  physicsClientId=c)
        if self.world.buried(np.array([state[0] for state in states])):
            return "collision: an arm link inside the solid space of the planning scene"
        return None

    def comes_near(self, bodies: list[int], margin: float) -> bool:
        """Whether the arm, as set, comes within `margin` (m) of any of `bodies`."""
        return any(self.pb.getClosestPoints(self.arm, body, margin, physicsClientId=self.c)
                   for body in bodies)

    def contact(self, joints: np.ndarray) -> str | None:
        """What the arm or its base touches in the world (distance zero), or None: the
        physical check while moving, where `collision` is the planning check with its
        clearance."""
        pb, c = self.pb, self.c
        self.camera_pose(joints)
        floor = self.world.support_bodies[0]
        for body in self._scene_bodies():
            if body != floor and pb.getClosestPoints(self.platform, body, 0.0,
                                                     physicsClientId=c):
                return f"the mobile base touched {self._body_name(body)}"
            link = self._first_link_near(body, 0.0, 1 if body == floor else -1)
            if link is not None:
                return f"arm link {link} touched {self._body_name(body)}"
        return None

    def _first_link_near(self, body: int, margin: float, from_link: int) -> int | None:
        """The lowest-numbered arm link from `from_link` on within `margin` (m) of
        `body`, or None: one query of all the links (one per link costs twelve)."""
        near = [p[3] for p in self.pb.getClosestPoints(self.arm, body, margin,
                                                       physicsClientId=self.c)
                if p[3] >= from_link]
        return min(near) if near else None

    def _body_name(self, body: int) -> str:
        for o in self.world.objects:
            if body in o.bodies:
                return f"'{o.label}'"
        return "the support"


def _rotate(xy: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return xy @ np.array([[c, s], [-s, c]])
