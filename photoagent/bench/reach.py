"""Oracle-reach's robot: what execute itself would accept, checked in the true world.

A camera pose is within this robot's reach when everything execute checks before it
moves (photoagent/robots/safety.py) passes with the simulator's truth in place of the
robot's belief:
- the camera centre inside the workspace box (`execute.safety.workspace_min/max`);
- the camera body (centre to flange) `execute.safety.clearance_m` clear of the true
  scene's bodies, the floor and the table included;
- whole-body IK from where the robot stands after its capture, the base driving where
  the true floor lets it (photoagent/sim/robot.py, on the true scene's meshes);
- a joint-space path there (the sim driver's planner, photoagent/robots/sim.py
  plan_motion) whose every configuration is collision-free and whose every camera pose
  passes the first two checks.

The arm lives in a world of its own, so it never shows in the judge's renders. It knows
the truth (that is what makes oracle-reach an oracle) and nothing of the agent.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.geometry import camera_center

_PROBE_RADIUS = 1e-3  # m: the point the clearance is measured from
_BODY_SAMPLES = 8  # points on the camera body's segment, as execute's clearance check


@dataclass(frozen=True)
class RobotStart:
    """Where the robot stands when execute begins: its true base x, y (m), yaw (rad) [3]
    and its arm's joints [7] (rad) as the encoders read them (their error, a fraction of
    a degree, is left out: the arm only starts there)."""

    base: np.ndarray
    joints: np.ndarray

    @classmethod
    def of_run(cls, run: Path, capture: Any) -> RobotStart:
        """After a sim run's capture: its last view's base (as believed, plus the
        odometry's true offset from the capture's truth) and joints."""
        truth = json.loads((run / capture.truth).read_text())
        view = capture.views[-1]
        offset = np.array(truth["cameras"][-1].get("base_offset", [0.0, 0.0, 0.0]))
        base = np.array([view.base[0], view.base[1], np.radians(view.base[2])]) + offset
        return cls(base, np.array(view.joints, dtype=float))


class TrueReach:
    """Whether execute would take a camera pose in the true scene; `config` holds the
    `robot` and `execute` sections (the run's effective ones). Use as a context manager."""

    def __init__(self, scene: Any, config: dict[str, Any], start: RobotStart) -> None:
        from photoagent.robots.safety import Limits
        from photoagent.sim.robot import MobilePanda
        from photoagent.sim.world import SimWorld

        self.world = SimWorld(scene)
        self.limits = Limits.from_config(config["execute"]["safety"])
        self.motion = config["robot"]["motion"]
        self.arm = MobilePanda(self.world, start.base, config["robot"])
        self.arm.joints = np.clip(start.joints, self.arm.lower, self.arm.upper)
        self.arm.set_configuration(self.arm.base, self.arm.joints)
        pb, c = self.world.pb, self.world.client
        probe = pb.createCollisionShape(pb.GEOM_SPHERE, radius=_PROBE_RADIUS,
                                        physicsClientId=c)
        self._probe = pb.createMultiBody(0, probe, -1, [0, 0, -10], physicsClientId=c)
        self._obstacles = [b for o in self.world.objects for b in o.bodies]
        self._obstacles += self.world.support_bodies
        self._flange_in_cam = np.linalg.inv(self.arm.T_flange_cam)[:3, 3]
        self.tried = 0  # poses IK and the planner were asked about

    def __enter__(self) -> TrueReach:
        return self

    def __exit__(self, *exc: object) -> None:
        self.world.close()

    def camera_refusal(self, T_world_cam: np.ndarray) -> str | None:
        """Why execute's camera checks refuse this pose (the workspace box, the camera
        body's clearance), or None when they pass."""
        centre = camera_center(T_world_cam)
        if np.any(centre < self.limits.workspace_min) or np.any(centre > self.limits.workspace_max):
            return "outside the workspace box"
        pb, c = self.world.pb, self.world.client
        flange = T_world_cam[:3, :3] @ self._flange_in_cam + T_world_cam[:3, 3]
        for point in np.linspace(centre, flange, _BODY_SAMPLES):
            pb.resetBasePositionAndOrientation(self._probe, point.tolist(), [0, 0, 0, 1],
                                               physicsClientId=c)
            for body in self._obstacles:
                if pb.getClosestPoints(self._probe, body,
                                       self.limits.clearance_m - _PROBE_RADIUS,
                                       physicsClientId=c):
                    return "the camera body comes nearer the scene than the clearance"
        return None

    def ik_refusal(self, T_world_cam: np.ndarray) -> str | None:
        """The camera checks, then whole-body IK from where the robot stands: why they
        refuse the pose, or None."""
        return self._solve(T_world_cam)[0]

    def refusal(self, T_world_cam: np.ndarray) -> str | None:
        """Why execute would not take this pose in the true world, or None when it
        would: the camera checks, IK, then a joint-space path checked as execute does."""
        from photoagent.robots.joint_motion import plan_motion
        from photoagent.robots.trajectory import NoPath

        why, ik = self._solve(T_world_cam)
        if ik is None:
            return why
        try:
            trajectory = plan_motion(self.arm, ik,
                                     lambda T: self.camera_refusal(T) is None, self.motion,
                                     self.tried)
        except NoPath as e:
            return f"no joint-space path: {e}"
        assert trajectory.camera_poses is not None
        for T in trajectory.camera_poses:
            why = self.camera_refusal(T)
            if why:
                return f"a trajectory sample: {why}"
        return None

    def _solve(self, T_world_cam: np.ndarray) -> tuple[str | None, Any]:
        """(why not, None) or (None, the IK solution)."""
        why = self.camera_refusal(T_world_cam)
        if why:
            return why, None
        if camera_center(T_world_cam)[2] > self.arm.max_camera_height:
            return "IK: above the arm's reach at any base pose", None
        self.tried += 1
        ik = self.arm.solve(T_world_cam)
        return (None, ik) if ik.reachable else (f"IK: {ik.reason}", None)
