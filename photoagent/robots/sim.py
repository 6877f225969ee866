"""The `sim` driver: the pybullet mobile Panda of the simulated world, where the capture
left it (the last view's base and joints). Validation is whole-body IK with joint limits
and self- and scene-collision checks; the photo is rendered from the reached camera pose
by the true scene renderer."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.robots import register
from photoagent.robots.base import Robot, RobotError, Validation


@dataclass(frozen=True)
class SimStart:
    """Where the simulated arm starts: in its scene, where the capture left it."""

    scene: str  # a scene name or YAML path (photoagent/sim/scene.py)
    seed: int  # the scene variant
    base: np.ndarray  # [3] the mobile base: x, y (m), yaw (rad), in the world frame
    joints: np.ndarray  # [7] the arm joints (rad)


@register
class SimRobot(Robot):
    name = "sim"
    hardware = False

    def __init__(self, config: dict[str, Any], T_flange_cam: np.ndarray,
                 T_world_base: np.ndarray, start: SimStart) -> None:
        super().__init__(config["robot"], T_flange_cam, T_world_base)
        self.camera_conf = config["camera"]
        self.start = start
        self._stack = contextlib.ExitStack()
        self._solutions: dict[bytes, Any] = {}  # IK of validated poses, by pose bytes
        self.arm = None

    def connect(self) -> None:
        from photoagent.sim.robot import MobilePanda
        from photoagent.sim.scene import load_scene
        from photoagent.sim.world import SimWorld

        start = self.start
        self.world = self._stack.enter_context(SimWorld(load_scene(start.scene, start.seed)))
        self.arm = MobilePanda(self.world, start.base.copy(), self.conf)
        self.arm.set_configuration(self.arm.base, start.joints.copy())
        self.arm.joints = start.joints.copy()

    def disconnect(self) -> None:
        self._stack.close()
        self.arm = None

    def _connected(self):
        if self.arm is None:
            raise RobotError("sim: not connected")
        return self.arm

    def joints(self) -> np.ndarray:
        return self._connected().joints.copy()

    def base(self) -> np.ndarray:
        """[3] the mobile base: x, y (m), yaw (rad)."""
        return self._connected().base.copy()

    def camera_pose(self) -> np.ndarray:
        return self._connected().camera_pose(self._connected().joints)

    def validate(self, T_world_cam: np.ndarray) -> Validation:
        ik = self._connected().solve(T_world_cam)
        if ik.reachable:
            self._solutions[np.asarray(T_world_cam, float).tobytes()] = ik
        return Validation(ik.reachable, ik.reason or "whole-body IK, joint limits, collisions",
                          ik.joints, ik.to_json())

    def move_to(self, T_world_cam: np.ndarray) -> None:
        key = np.asarray(T_world_cam, float).tobytes()
        ik = self._solutions.get(key) or self._connected().solve(T_world_cam)
        self._connected().move_to(ik)  # refuses an unreachable solution itself

    def capture(self) -> np.ndarray:
        from photoagent.sim.capture import camera_intrinsics

        K = camera_intrinsics(self.camera_conf)
        return self.world.render(self.camera_pose(), K).rgb

    def stop(self) -> None:
        """The simulated arm moves in one step: nothing is left in motion."""
