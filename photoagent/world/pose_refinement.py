"""Capture poses refined with the Gaussians: a small SE(3) correction per training view,
learned from the photometric loss and pulled back toward the believed pose (the camera
optimiser of nerfstudio, in its SO(3) x R^3 form).

View i is rendered from `T_i E_i`, where `T_i` is its believed `T_world_cam` (the arm's
odometry and hand-eye calibration) and `E_i` = (R(omega_i), tau_i) a correction in the
camera's own frame: omega a rotation vector (rad), tau a translation (m). One view, the
anchor, keeps `E = I`: it holds the world frame where the robot believes it is, so the
world model stays in the frame the robot plans in, and T* needs no correction.

The compiled rasterizer differentiates the Gaussians, not the camera, so a view's
correction moves the Gaussians instead: rendering `g` from `T E` is rendering
`M g` from `T`, with `M = T E^-1 T^-1` a rigid motion of the world (means and
rotations moved; the SH colours keep their world-frame directions, a difference of the
correction's angle, a fraction of a degree).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor

from photoagent.geometry import matrix_to_quat_wxyz
from photoagent.world.gaussians import Gaussians
from photoagent.world.rasterize import quat_to_rotmat


def rotation_quaternion(omega: Tensor) -> Tensor:
    """The unit quaternion [4] (w, x, y, z) of a rotation vector `omega` [3], smooth at
    zero: the half-angle series to theta^4 (exact to 1e-5 for a radian, and corrections
    are a few degrees at most)."""
    t2 = (omega * omega).sum()
    w = 1 - t2 / 8 + t2 * t2 / 384
    k = 0.5 - t2 / 48 + t2 * t2 / 3840
    q = torch.cat([w[None], k * omega])
    return q / q.norm()


def quaternion_product(a: Tensor, b: Tensor) -> Tensor:
    """a * b for quaternions [..., 4] (w, x, y, z), broadcast."""
    aw, ax, ay, az = a.unbind(-1)
    bw, bx, by, bz = b.unbind(-1)
    return torch.stack([aw * bw - ax * bx - ay * by - az * bz,
                        aw * bx + ax * bw + ay * bz - az * by,
                        aw * by - ax * bz + ay * bw + az * bx,
                        aw * bz + ax * by - ay * bx + az * bw], dim=-1)


class PoseCorrections:
    """SE(3) corrections of `count` training views; `anchor`'s stays the identity."""

    def __init__(self, count: int, anchor: int):
        if not 0 <= anchor < count:
            raise ValueError(f"anchor view {anchor} is not one of {count} views")
        self.anchor = anchor
        # [6] per view: omega (rad), then tau (m); one tensor each, so Adam moves only
        # the view rendered
        self.deltas = [torch.zeros(6, requires_grad=i != anchor) for i in range(count)]

    def parameters(self) -> list[Tensor]:
        return [d for i, d in enumerate(self.deltas) if i != self.anchor]

    def moved(self, g: Gaussians, view: int, T_world_cam: np.ndarray) -> Gaussians:
        """`g` moved by `M = T E^-1 T^-1`: rendered from `T_world_cam` (the view's
        believed pose), it is `g` as seen from the corrected pose `T E`."""
        if view == self.anchor:
            return g
        d = self.deltas[view]
        q_e = rotation_quaternion(d[:3])
        R_e = quat_to_rotmat(q_e[None])[0]
        T = torch.as_tensor(np.asarray(T_world_cam), dtype=torch.float32)
        R_t, t_t = T[:3, :3], T[:3, 3]
        R_m = R_t @ R_e.T @ R_t.T
        t_m = t_t - R_t @ (R_e.T @ d[3:]) - R_m @ t_t
        q_t = torch.as_tensor(matrix_to_quat_wxyz(np.asarray(T_world_cam)[:3, :3]),
                              dtype=torch.float32)
        conj = torch.tensor([1.0, -1.0, -1.0, -1.0])
        q_m = quaternion_product(quaternion_product(q_t, q_e * conj), q_t * conj)
        return Gaussians(g.means @ R_m.T + t_m, quaternion_product(q_m, g.quats),
                         g.log_scales, g.opacity_logits, g.sh)

    def penalty(self, view: int, extent: float) -> Tensor:
        """Squared size of the correction: the rotation in radians, the translation in
        units of the scene's `extent` (m), so a turn and a shift that move the image
        alike cost alike."""
        d = self.deltas[view]
        return (d[:3] ** 2).sum() + ((d[3:] / extent) ** 2).sum()

    def corrected(self, view: int, T_world_cam: np.ndarray) -> np.ndarray:
        """The refined pose `T E` [4, 4] of a view."""
        with torch.no_grad():
            d = self.deltas[view].double()
            E = np.eye(4)
            E[:3, :3] = quat_to_rotmat(rotation_quaternion(d[:3])[None])[0].numpy()
            E[:3, 3] = d[3:].numpy()
        return np.asarray(T_world_cam) @ E

    def records(self, poses: list[np.ndarray]) -> list[dict[str, Any]]:
        """Per view: the correction's angle (deg) and shift (mm), and the refined pose."""
        out = []
        for i, (d, T) in enumerate(zip(self.deltas, poses, strict=True)):
            d = d.detach().double().numpy()
            out.append({"rotation_deg": round(float(np.degrees(np.linalg.norm(d[:3]))), 4),
                        "translation_mm": round(float(1000 * np.linalg.norm(d[3:])), 3),
                        "T_world_cam": np.round(self.corrected(i, T), 6).tolist()})
        return out
