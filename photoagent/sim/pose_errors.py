"""What the simulated robot gets wrong about its own pose (`robot.pose_errors`).

The robot believes what its calibration and sensors say: the camera mount of
`robot.camera_mount`, the joint angles its encoders read, the base pose its odometry
integrates. The simulated world, the real world of a sim run, differs:
- the camera sits off the calibrated mount by a hand-eye error of `hand_eye_m` (a
  length drawn between the two values, in a random direction) and `hand_eye_deg`,
  fixed for the run;
- each joint stands off the reading by encoder noise of `encoder_sigma_deg`, drawn at
  every reached configuration;
- every base move adds odometry drift of `odometry_m_per_m` and `odometry_deg_per_m`
  (standard deviations, per metre driven) to the offset of the true base from the
  believed one.

The believed camera pose goes to capture.json (and every later stage); the true one,
that the simulator rendered, to capture/truth/ for the judge. The draws depend only on
the run's seed and the order of the moves, so execute's physics replays the capture's
drift from the believed base poses the capture recorded, without reading the truth.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from photoagent.geometry import se3

if TYPE_CHECKING:
    from photoagent.sim.robot import MobilePanda

_HAND_EYE, _ENCODER, _ODOMETRY = 1, 2, 3  # the draws' streams


@dataclass(frozen=True)
class PoseErrors:
    seed: int
    T_mount_error: np.ndarray  # [4, 4] true mount = calibrated mount @ this
    encoder_sigma_rad: float
    odometry_m_per_m: float
    odometry_rad_per_m: float

    @classmethod
    def from_config(cls, conf: dict[str, Any], seed: int) -> PoseErrors:
        """The run's errors; all zero when `conf["enabled"]` is false."""
        if not conf["enabled"]:
            return cls(seed, np.eye(4), 0.0, 0.0, 0.0)
        from scipy.spatial.transform import Rotation

        rng = np.random.default_rng([seed, _HAND_EYE])
        shift = _unit(rng) * rng.uniform(*conf["hand_eye_m"])
        turn = Rotation.from_rotvec(_unit(rng) * math.radians(rng.uniform(*conf["hand_eye_deg"])))
        return cls(seed, se3(turn.as_matrix(), shift),
                   math.radians(conf["encoder_sigma_deg"]), conf["odometry_m_per_m"],
                   math.radians(conf["odometry_deg_per_m"]))

    def to_json(self) -> dict[str, Any]:
        from scipy.spatial.transform import Rotation

        return {"hand_eye_mm": round(1000 * float(np.linalg.norm(self.T_mount_error[:3, 3])), 3),
                "hand_eye_deg": round(float(np.degrees(np.linalg.norm(
                    Rotation.from_matrix(self.T_mount_error[:3, :3]).as_rotvec()))), 4),
                "T_mount_error": self.T_mount_error.tolist(),
                "encoder_sigma_deg": math.degrees(self.encoder_sigma_rad),
                "odometry_m_per_m": self.odometry_m_per_m,
                "odometry_deg_per_m": math.degrees(self.odometry_rad_per_m)}

    def true_joints(self, commanded: np.ndarray, reach: int, salt: int = 0) -> np.ndarray:
        """[7] where the joints stand when the encoders read `commanded`, at the
        `reach`-th configuration reached (`salt` separates stages)."""
        rng = np.random.default_rng([self.seed, _ENCODER, salt, reach])
        return commanded + self.encoder_sigma_rad * rng.standard_normal(len(commanded))

    def base_offsets(self, believed: Sequence[np.ndarray]) -> list[np.ndarray]:
        """The true base minus the believed one, [3] (x, y m; yaw rad), after each of the
        believed base poses [3] the robot drove through in order (the first is where it
        was localised: offset zero)."""
        offset, out = np.zeros(3), []
        for k, base in enumerate(believed):
            if k:
                driven = float(np.linalg.norm(np.asarray(base[:2]) - believed[k - 1][:2]))
                if driven > 1e-9:
                    rng = np.random.default_rng([self.seed, _ODOMETRY, k])
                    sigma = np.array([self.odometry_m_per_m, self.odometry_m_per_m,
                                      self.odometry_rad_per_m])
                    offset = offset + sigma * driven * rng.standard_normal(3)
            out.append(offset.copy())
        return out


def base_transform(base: np.ndarray) -> np.ndarray:
    """T_world_base [4, 4] of a planar base pose [3]: x, y (m), yaw (rad)."""
    c, s = math.cos(base[2]), math.sin(base[2])
    return se3(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), [base[0], base[1], 0.0])


def true_from_believed(base: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """[4, 4] the map from where the robot believes a body-fixed point is to where it is,
    for a believed base pose `base` [3] and the true base's `offset` [3]."""
    return base_transform(base + offset) @ np.linalg.inv(base_transform(base))


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def true_camera_pose(arm: MobilePanda, errors: PoseErrors, offset: np.ndarray,
                     true_joints: np.ndarray) -> np.ndarray:
    """T_world_cam [4, 4] where the camera really is: `arm` (a MobilePanda) set at its
    believed base and commanded joints, the true base `offset` [3] from it, the joints
    at `true_joints` [7] and the camera off the calibrated mount by the hand-eye error."""
    T_world_flange = arm.flange_pose(true_joints)
    arm.flange_pose(arm.joints)  # back to the commanded configuration
    return (true_from_believed(arm.base, offset) @ T_world_flange @ arm.T_flange_cam
            @ errors.T_mount_error)
