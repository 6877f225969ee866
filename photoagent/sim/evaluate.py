"""Ground-truth evaluation of a camera pose in a simulated run: where each object lands
in the frame, how much of it is seen, and the camera's position relative to it.

The judge measures the photo, not a box: an object's centre and span are those of the
bounding box of its rendered silhouette (its pixels with nothing in front of it), and for
a figure (a person or a doll) the centre is its head's, which is what a portrait frames,
and so are the point its angles are measured from (eye level is the eyes' height);
occlusion and objects cut by the frame are counted in pixels. It keeps its own
definitions and imports nothing from the agent (photoagent/reasoning,
photoagent/perception; tests/test_sim.py checks this), so a wrong definition of the
agent's cannot pass unseen.

The result's names are relied on by benchmarks and other tools:
`{"anchor", "camera": {...}, "objects": {LABEL: {"center_uv", "reference", "area_frac",
"occluded_frac", "azimuth_deg", "elevation_deg", "distance_m", "span",
"whole_in_frame"}}}`; labels are made unique with `#2` suffixes in scene order. `check`
judges one of them against a named criterion (tests and `photoagent bench` share it).
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics, camera_center, project, roll_of, yaw_pitch_of
from photoagent.sim.scene import SceneSpec, unique_labels
from photoagent.sim.world import SimObject, SimWorld

_AWAY = [0.0, 0.0, -100.0]  # where other objects go while one is rendered alone

# Where a named region of the frame lies, as u0, v0, u1, v1 (normalised, (0, 0) top-left),
# for `check("region", ...)`. The judge keeps its own table, apart from the planner's
# lexicon (photoagent/reasoning/lexicon.py, PLACES) on purpose: a judge that read the
# agent's definitions would grade the agent by its own rules, and a mistake in them would
# pass unseen. tests/test_sim.py checks that the planner aims inside these regions.
REGIONS: dict[str, tuple[float, float, float, float]] = {
    "center": (0.45, 0.45, 0.55, 0.55),
    "upper-left quadrant": (0.0, 0.0, 0.5, 0.5),
    "upper-right quadrant": (0.5, 0.0, 1.0, 0.5),
    "lower-left quadrant": (0.0, 0.5, 0.5, 1.0),
    "lower-right quadrant": (0.5, 0.5, 1.0, 1.0),
    "left third": (0.0, 0.0, 1 / 3, 1.0),
    "right third": (2 / 3, 0.0, 1.0, 1.0),
    "top third": (0.0, 0.0, 1.0, 1 / 3),
    "bottom third": (0.0, 2 / 3, 1.0, 1.0),
    "left": (0.0, 0.0, 0.5, 1.0),
    "right": (0.5, 0.0, 1.0, 1.0),
    "top": (0.0, 0.0, 1.0, 0.5),
    "bottom": (0.0, 0.5, 1.0, 1.0),
}


def evaluate_pose(
    scene: SceneSpec,
    T_world_cam: np.ndarray,
    intrinsics: Intrinsics,
    reference_T: np.ndarray,
    anchor: str | None = None,
    world: SimWorld | None = None,
    only: set[str] | None = None,
) -> dict[str, Any]:
    """Evaluate `T_world_cam` against the true scene. `reference_T` (the reference capture
    view) gives the azimuth origin of objects without a facing (DESIGN.md §3). `world`:
    the scene already loaded (a search evaluating many poses loads it once); `only`: the
    labels to measure (all by default)."""
    if world is None:
        with SimWorld(scene) as loaded:
            return evaluate_pose(scene, T_world_cam, intrinsics, reference_T, anchor, loaded,
                                 only)
    full = world.render(T_world_cam, intrinsics)
    pixels = intrinsics.width * intrinsics.height
    position = camera_center(T_world_cam)
    objects: dict[str, Any] = {}
    for index, (obj, key) in enumerate(zip(world.objects, unique_labels(
            [o.label for o in world.objects]), strict=True)):
        if only is not None and key not in only:
            continue
        visible = int(np.count_nonzero(full.instance == index))
        corners = np.array([obj.center + 0.5 * obj.extent * np.array(s)
                            for s in itertools.product((-1, 1), repeat=3)])
        uv, z = project(corners, T_world_cam, intrinsics)
        seen = _may_be_in_view(uv, z, intrinsics)
        silhouette = (_silhouette_alone(world, index, obj.bodies, T_world_cam, intrinsics)
                      if seen else np.zeros((intrinsics.height, intrinsics.width), bool))
        alone = int(np.count_nonzero(silhouette))
        edge = bool(silhouette[0].any() or silhouette[-1].any()
                    or silhouette[:, 0].any() or silhouette[:, -1].any())
        reference = silhouette
        if obj.head_bodies and alone:
            reference = _silhouette_alone(world, index, obj.head_bodies, T_world_cam,
                                          intrinsics)
        objects[key] = {
            "center_uv": _center_uv(world, obj, reference, T_world_cam, intrinsics),
            "reference": "head" if obj.head_bodies else "silhouette",
            "area_frac": visible / pixels,
            # its silhouette (with nothing in front) is in the frame, off the edges
            "whole_in_frame": bool(alone > 0 and not edge and np.all(z > 0)),
            "occluded_frac": 1.0 - visible / alone if alone else 0.0,
            **bearing(world, obj, position, reference_T),
            "facing_known": obj.facing_yaw_deg is not None,
            # the larger side of its silhouette's box in the frame (normalised)
            "span": _span(silhouette),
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


def bearing(world: SimWorld, obj: SimObject, position: np.ndarray, reference_T: np.ndarray
            ) -> dict[str, float]:
    """Where a camera at `position` [3] world is, seen from the object: `azimuth_deg` from
    its facing (or, with none, from the reference view), `elevation_deg`, `distance_m`.
    A figure is seen from its head, so "eye level" means the eyes' height."""
    head = world.head_center(obj)
    point = obj.center if head is None else head
    offset = position - point
    distance = float(np.linalg.norm(offset))
    psi = obj.facing_yaw_deg
    if psi is None:
        ref = camera_center(reference_T) - obj.center
        psi = math.degrees(math.atan2(ref[1], ref[0]))
    azimuth = math.degrees(math.atan2(offset[1], offset[0])) - psi
    return {"azimuth_deg": (azimuth + 180.0) % 360.0 - 180.0,
            "elevation_deg": math.degrees(math.asin(offset[2] / distance)),
            "distance_m": distance}


def _center_uv(world: SimWorld, obj: SimObject, mask: np.ndarray, T: np.ndarray,
               K: Intrinsics) -> list[float] | None:
    """The centre (normalised) of the box of `mask`'s pixels; where none is in the frame,
    the projection of the object's centre (its head's for a figure), or None behind the
    camera."""
    if mask.any():
        v, u = np.nonzero(mask)
        return [float(u.min() + u.max() + 1) / 2 / K.width,
                float(v.min() + v.max() + 1) / 2 / K.height]
    head = world.head_center(obj)
    uv, z = project(obj.center if head is None else head, T, K)
    return K.to_normalized(uv[0]).tolist() if z[0] > 0 else None


def _span(mask: np.ndarray) -> float:
    """The larger side, as a share of the frame's, of the box of `mask`'s pixels."""
    if not mask.any():
        return 0.0
    v, u = np.nonzero(mask)
    return float(max((u.max() - u.min() + 1) / mask.shape[1],
                     (v.max() - v.min() + 1) / mask.shape[0]))


def judge_checks(checks: list[list[str]], objects: dict[str, Any], reference: dict[str, Any]
                 ) -> dict[str, bool]:
    """Each check [kind, label(, region or a second label)] of `objects` (evaluate_pose's,
    `reference` those of the reference view) by name: "kind label ..." -> passed."""
    results = {}
    for kind, label, *rest in checks:
        if kind == "left-of":
            a, b = objects[label]["center_uv"], objects[rest[0]]["center_uv"]
            passed = a is not None and b is not None and a[0] < b[0]
        else:
            passed = check(kind, objects[label], reference[label], *rest)
        results[" ".join([kind, label, *rest])] = passed
    return results


def check(kind: str, metrics: dict[str, Any], reference: dict[str, Any], region: str = ""
          ) -> bool:
    """Whether one object's metrics meet a criterion: `visible` (seen, less than half
    hidden), `center` (centre within 0.05 of the image centre), `region` (centre in the
    named region of REGIONS), `top-down` (elevation >= 60 deg), `high-angle` (25 to 75
    deg), `eye-level` (within 15 deg of level), `low-angle` (at most 5 deg: at or below
    it, looking up), `front`, `side`, `behind` (azimuth), `close-up` (1.5x the reference
    view's area), `full` (its silhouette whole in the frame), `roomy` (whole, with space
    around: its span at most 0.6 of the frame). Two objects' `left-of` is judge_checks'."""
    uv = metrics["center_uv"]
    if kind == "visible":
        return metrics["area_frac"] > 0 and metrics["occluded_frac"] < 0.5
    if kind == "center":
        return uv is not None and max(abs(uv[0] - 0.5), abs(uv[1] - 0.5)) <= 0.05
    if kind == "region":
        u0, v0, u1, v1 = REGIONS[region]
        return uv is not None and u0 <= uv[0] <= u1 and v0 <= uv[1] <= v1
    if kind == "top-down":
        return metrics["elevation_deg"] >= 60
    if kind == "high-angle":
        return 25 <= metrics["elevation_deg"] <= 75
    if kind == "eye-level":
        return abs(metrics["elevation_deg"]) <= 15
    if kind == "low-angle":
        return metrics["elevation_deg"] <= 5
    if kind == "roomy":
        return metrics["whole_in_frame"] and metrics["span"] <= 0.6
    if kind == "front":
        return abs(metrics["azimuth_deg"]) <= 15
    if kind == "side":
        return 60 <= abs(metrics["azimuth_deg"]) <= 120
    if kind == "behind":
        return abs(metrics["azimuth_deg"]) >= 150
    if kind == "close-up":
        return metrics["area_frac"] >= 1.5 * reference["area_frac"]
    if kind == "full":
        return metrics["whole_in_frame"]
    raise ValueError(f"unknown check {kind!r}")


def _may_be_in_view(uv: np.ndarray, z: np.ndarray, K: Intrinsics) -> bool:
    """Whether the projected box corners [8, 2] can overlap the image."""
    if np.any(z <= 0):
        return bool(np.any(z > 0))  # straddles the camera plane: render to find out
    return bool(uv[:, 0].max() >= 0 and uv[:, 0].min() <= K.width
                and uv[:, 1].max() >= 0 and uv[:, 1].min() <= K.height)


def _silhouette_alone(world: SimWorld, index: int, bodies: list[int], T: np.ndarray,
                      K: Intrinsics) -> np.ndarray:
    """[H, W] bool: the pixels that `bodies` of object `index` (all of its bodies, or its
    head) would cover with nothing in front of them."""
    pb, c = world.pb, world.client
    others = [b for o in world.objects for b in o.bodies if b not in bodies]
    others += world.support_bodies
    saved = [pb.getBasePositionAndOrientation(b, physicsClientId=c) for b in others]
    try:
        for b in others:
            pb.resetBasePositionAndOrientation(b, _AWAY, [0, 0, 0, 1], physicsClientId=c)
        return world.render(T, K).instance == index
    finally:
        for b, (pos, orn) in zip(others, saved, strict=True):
            pb.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=c)


@dataclass(frozen=True)
class TrueCameras:
    """Where a sim run's camera really was, for the judge (the agent's poses are its
    belief: photoagent/sim/pose_errors.py): the lens, each captured view, and the
    executed photo (None before execute or on a dry run)."""

    lens: Intrinsics
    views: list[np.ndarray]  # T_world_cam [4, 4] per captured frame
    executed: np.ndarray | None


def true_cameras(run: Path, truth: dict[str, Any]) -> TrueCameras:
    """From the capture's `truth` (its truth/scene.json) and execute's truth/, when it ran,
    of the run in `run`."""
    poses = [np.array(c["T_world_cam"]) for c in truth["cameras"]]
    executed_file = run / "execute" / "truth" / "pose.json"
    executed = (np.array(json.loads(executed_file.read_text())["T_world_cam"])
                if executed_file.exists() else None)
    return TrueCameras(Intrinsics.from_json(truth["intrinsics"]), poses, executed)
