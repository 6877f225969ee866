"""Ground-truth evaluation of a camera pose in a simulated run: where each object lands
in the frame, how much of it is seen, and the camera's position relative to it.

The result's names are relied on by benchmarks and other tools:
`{"anchor", "camera": {...}, "objects": {LABEL: {"center_uv", "area_frac", "in_frame",
"occluded_frac", "azimuth_deg", "elevation_deg", "distance_m"}}}`; labels are made
unique with `#2` suffixes in scene order.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics, camera_center, project, roll_of, yaw_pitch_of
from photoagent.sim.scene import SceneSpec, unique_labels
from photoagent.sim.world import SimWorld

_AWAY = [0.0, 0.0, -100.0]  # where other objects go while one is rendered alone


def evaluate_pose(
    scene: SceneSpec,
    T_world_cam: np.ndarray,
    intrinsics: Intrinsics,
    reference_T: np.ndarray,
    anchor: str | None = None,
) -> dict[str, Any]:
    """Evaluate `T_world_cam` against the true scene. `reference_T` (the reference capture
    view) gives the azimuth origin of objects without a facing (DESIGN.md §3)."""
    with SimWorld(scene) as world:
        full = world.render(T_world_cam, intrinsics)
        pixels = intrinsics.width * intrinsics.height
        position = camera_center(T_world_cam)
        objects: dict[str, Any] = {}
        for index, (obj, key) in enumerate(zip(world.objects, unique_labels(
                [o.label for o in world.objects]), strict=True)):
            visible = int(np.count_nonzero(full.instance == index))
            corners = np.array([obj.center + 0.5 * obj.extent * np.array(s)
                                for s in itertools.product((-1, 1), repeat=3)])
            uv, z = project(corners, T_world_cam, intrinsics)
            in_frame = bool(np.all(z > 0) and np.all(uv >= 0)
                            and np.all(uv[:, 0] <= intrinsics.width)
                            and np.all(uv[:, 1] <= intrinsics.height))
            center_uv, center_z = project(obj.center, T_world_cam, intrinsics)
            alone = (_pixels_alone(world, index, T_world_cam, intrinsics)
                     if _may_be_in_view(uv, z, intrinsics) else 0)
            offset = position - obj.center
            distance = float(np.linalg.norm(offset))
            psi = obj.facing_yaw_deg
            if psi is None:
                ref = camera_center(reference_T) - obj.center
                psi = math.degrees(math.atan2(ref[1], ref[0]))
            azimuth = math.degrees(math.atan2(offset[1], offset[0])) - psi
            objects[key] = {
                "center_uv": (intrinsics.to_normalized(center_uv[0]).tolist()
                              if center_z[0] > 0 else None),
                "area_frac": visible / pixels,
                "in_frame": in_frame,
                "occluded_frac": 1.0 - visible / alone if alone else 0.0,
                "azimuth_deg": (azimuth + 180.0) % 360.0 - 180.0,
                "elevation_deg": math.degrees(math.asin(offset[2] / distance)),
                "distance_m": distance,
                "facing_known": obj.facing_yaw_deg is not None,
            }
    yaw, pitch = yaw_pitch_of(T_world_cam[:3, :3])
    return {
        "anchor": anchor,
        "camera": {
            "position": position.tolist(),
            "yaw_deg": math.degrees(yaw),
            "pitch_deg": math.degrees(pitch),
            "roll_deg": math.degrees(roll_of(T_world_cam[:3, :3])),
            "T_world_cam": np.asarray(T_world_cam).tolist(),
        },
        "objects": objects,
    }


def _may_be_in_view(uv: np.ndarray, z: np.ndarray, K: Intrinsics) -> bool:
    """Whether the projected box corners [8, 2] can overlap the image."""
    if np.any(z <= 0):
        return bool(np.any(z > 0))  # straddles the camera plane: render to find out
    return bool(uv[:, 0].max() >= 0 and uv[:, 0].min() <= K.width
                and uv[:, 1].max() >= 0 and uv[:, 1].min() <= K.height)


def _pixels_alone(world: SimWorld, index: int, T: np.ndarray, K: Intrinsics) -> int:
    """Pixels the object would cover with nothing in front of it."""
    pb, c = world.pb, world.client
    others = [b for i, o in enumerate(world.objects) if i != index for b in o.bodies]
    others += world.support_bodies
    saved = [pb.getBasePositionAndOrientation(b, physicsClientId=c) for b in others]
    try:
        for b in others:
            pb.resetBasePositionAndOrientation(b, _AWAY, [0, 0, 0, 1], physicsClientId=c)
        return int(np.count_nonzero(world.render(T, K).instance == index))
    finally:
        for b, (pos, orn) in zip(others, saved, strict=True):
            pb.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=c)
