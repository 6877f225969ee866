"""One robot interface for every arm (the LeRobot shape): connect, read the joints and the
camera pose, validate a camera pose, move to it, take the photo, stop, disconnect; a
context manager. Drivers speak camera poses T_world_cam (OpenCV camera, world z up) to
the rest of PhotoAgent and convert to their arm's flange pose, units and angle
convention at their own boundary (photoagent/handeye.py).

Drivers never check safety themselves: `photoagent/robots/safety.py` validates every
waypoint of a motion before the first one is sent, and stops the arm on Ctrl-C. A driver
that plans its own joint-space motion (`plans_motion`, the sim arm) gives safety.py the
whole timed trajectory to check before it follows it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from photoagent.errors import PhotoAgentError

if TYPE_CHECKING:
    from photoagent.geometry import Intrinsics
    from photoagent.robots.trajectory import Trajectory


class RobotError(PhotoAgentError):
    """The arm or its connection failed, or its driver package is missing."""

    exit_code = 8


class PathBlocked(RobotError):
    """The driver's own sensors saw the rest of a motion's path blocked and stopped the
    arm short of it, clear of everything: a new plan from there may go around."""

    exit_code = 7


@dataclass(frozen=True)
class Validation:
    """Whether the arm can take a camera pose: reachable, within joint limits, clear of
    itself and (where the driver knows the scene) of the scene."""

    ok: bool
    reason: str  # why not; what was checked when ok
    joints: np.ndarray | None = None  # [n] rad, the solution when the driver solves IK
    detail: dict[str, Any] = field(default_factory=dict)


class Robot(ABC):
    """An arm with the wrist camera. `conf` is the driver's config section; T_flange_cam
    [4, 4] is the hand-eye calibration; T_world_base [4, 4] places the arm's base frame in
    the world of the run (identity when the capture's poses came from this arm)."""

    name: ClassVar[str]
    hardware: ClassVar[bool]  # a real arm: dry run unless the user says --yes
    plans_motion: ClassVar[bool] = False  # plans joint trajectories (plan, follow)

    def __init__(self, conf: dict[str, Any], T_flange_cam: np.ndarray,
                 T_world_base: np.ndarray,
                 grab: Callable[[], np.ndarray] | None = None) -> None:
        self.conf = conf
        self.T_flange_cam = T_flange_cam
        self.T_world_base = T_world_base
        self.grab = grab  # the wrist camera's one-photo call (execute.camera)

    @abstractmethod
    def connect(self) -> None: ...

    @abstractmethod
    def disconnect(self) -> None: ...

    @abstractmethod
    def joints(self) -> np.ndarray | None:
        """The current joint positions [n] (rad), None where the arm does not report them."""

    @abstractmethod
    def camera_pose(self) -> np.ndarray:
        """The current T_world_cam [4, 4], from the arm's own forward kinematics."""

    @abstractmethod
    def validate(self, T_world_cam: np.ndarray) -> Validation: ...

    @abstractmethod
    def move_to(self, T_world_cam: np.ndarray) -> None:
        """Move (blocking) to a pose `validate` accepted. Call through safety.execute."""

    def seed_ik(self, T_world_cam: np.ndarray, solution: dict[str, Any]) -> None:
        """A solution found for this pose before (another stage's `Validation.detail`):
        a driver that solves IK tries it first; validation still decides. Others ignore
        it."""
        return None

    def plan(self, T_world_cam: np.ndarray, allowed: Callable[[np.ndarray], bool]
             ) -> Trajectory:
        """A timed joint-space trajectory from now to a pose `validate` accepted, every
        camera pose on it accepted by `allowed` (drivers with `plans_motion`)."""
        raise RobotError(f"{self.name}: this driver moves along checked Cartesian waypoints; "
                         "it does not plan joint trajectories")

    def follow(self, trajectory: Trajectory) -> None:
        """Follow a trajectory from `plan` (blocking). Call through safety.execute."""
        raise RobotError(f"{self.name}: this driver does not follow joint trajectories")

    def capture(self) -> np.ndarray | None:
        """The photo [H, W, 3] uint8 RGB from where the camera is, None without a camera."""
        return None if self.grab is None else self.grab()

    def capture_depth(self) -> tuple[np.ndarray, Intrinsics] | None:
        """The wrist camera's depth now, [H, W] metres (0: none), with its calibrated
        intrinsics; None where the driver has no depth camera."""
        return None

    @abstractmethod
    def stop(self) -> None:
        """Stop any motion now (the driver's stop call)."""

    def __enter__(self) -> Robot:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.disconnect()


def require(module: str, package: str, driver: str) -> Any:
    """Import a driver's optional package, or say how to install it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise RobotError(f"driver '{driver}' needs the package {package}: "
                         f"pip install {package}") from e

