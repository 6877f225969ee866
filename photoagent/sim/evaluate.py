"""Ground-truth evaluation of a camera pose in a simulated run, and the judge's checks:
where each object lands in the frame, how much of it is seen, and the camera's position
relative to it.

The judge measures the photo, not a box: an object's centre (`center_uv`) and `box_uv`
are those of the box of its visible pixels (its pixels in the photo, nothing in front of
them), its `span` that of its silhouette (with nothing in front); occlusion and cuts by
the frame are counted in pixels. A figure (a person or a doll) also has its head's centre
(`head_uv`) and height in the frame, and whether its feet are in the frame; its angles
are measured from its head (eye level is the eyes' height). It keeps its own definitions
and imports nothing from the agent (photoagent/reasoning, photoagent/perception;
tests/test_sim.py checks this), so a wrong definition of the agent's cannot pass unseen.

The result's names are relied on by benchmarks and other tools:
`{"anchor", "camera": {...}, "objects": {LABEL: {"center_uv", "box_uv", "figure",
"head_uv", "head_height", "head_hidden", "feet_in_frame", "area_frac", "occluded_frac",
"whole_in_frame", "azimuth_deg", "elevation_deg", "distance_m", "camera_pitch_deg",
"facing_known", "span"}}}` (`center_uv`, `box_uv`, `head_uv`: None where the photo shows
none of it); labels are made unique with `#2` suffixes in scene order. `check` judges one
object against a named criterion, `judge_checks` a mission's list of them (the tests and
`photoagent bench` share both): every check the judge knows is defined here, once.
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
JUDGE = "v2"  # the checks' version, recorded with every judgement (issue 39)

# Where a named region of the frame lies, as u0, v0, u1, v1 (normalised, (0, 0) top-left),
# for `check("region", ...)`. The judge keeps its own table, apart from the planner's
# lexicon (photoagent/reasoning/lexicon.py, PLACES) on purpose: a judge that read the
# agent's definitions would grade the agent by its own rules, and a mistake in them would
# pass unseen. tests/test_sim.py checks that the planner aims inside these regions.
CENTRE_TOLERANCE = 0.06  # `center`: the box's centre this near the frame's, each axis
REGIONS: dict[str, tuple[float, float, float, float]] = {
    "center": (0.5 - CENTRE_TOLERANCE, 0.5 - CENTRE_TOLERANCE,
               0.5 + CENTRE_TOLERANCE, 0.5 + CENTRE_TOLERANCE),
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
    yaw, pitch = yaw_pitch_of(T_world_cam[:3, :3])
    loads = _loads(world)
    for index, (obj, key) in enumerate(zip(world.objects, unique_labels(
            [o.label for o in world.objects]), strict=True)):
        if only is not None and key not in only:
            continue
        in_photo = full.instance == index
        visible = int(np.count_nonzero(in_photo))
        corners = np.array([obj.center + 0.5 * obj.extent * np.array(s)
                            for s in itertools.product((-1, 1), repeat=3)])
        uv, z = project(corners, T_world_cam, intrinsics)
        seen = _may_be_in_view(uv, z, intrinsics)
        silhouette = (_silhouette_alone(world, index, obj.bodies, T_world_cam, intrinsics)
                      if seen else np.zeros((intrinsics.height, intrinsics.width), bool))
        alone = int(np.count_nonzero(silhouette))
        shown = int(np.count_nonzero(silhouette & np.isin(full.instance,
                                                          [index, *loads[index]])))
        edge = bool(silhouette[0].any() or silhouette[-1].any()
                    or silhouette[:, 0].any() or silhouette[:, -1].any())
        figure: dict[str, Any] = {"head_uv": None, "head_height": 0.0, "head_hidden": 1.0,
                                  "feet_in_frame": False}
        if obj.head_bodies:
            head = (_silhouette_alone(world, index, obj.head_bodies, T_world_cam, intrinsics)
                    if alone else silhouette)
            head_seen = head & in_photo
            figure = {"head_uv": _center_uv(head_seen), "head_height": _box_height(head),
                      "head_hidden": (1.0 - float(np.count_nonzero(head_seen))
                                      / np.count_nonzero(head) if head.any() else 1.0),
                      "feet_in_frame": _feet_in_frame(obj, T_world_cam, intrinsics)}
        objects[key] = {
            "center_uv": _center_uv(in_photo),
            "box_uv": _box_uv(in_photo),
            "figure": bool(obj.head_bodies),
            **figure,
            "area_frac": visible / pixels,
            # its silhouette (with nothing in front) is in the frame, off the edges
            "whole_in_frame": bool(alone > 0 and not edge and np.all(z > 0)),
            # hidden by other things; what rests on it (a bin on a robot, a box's
            # contents) is part of its photo, not in its way
            "occluded_frac": 1.0 - shown / alone if alone else 0.0,
            **bearing(world, obj, position, reference_T),
            "camera_pitch_deg": math.degrees(pitch),
            "facing_known": obj.facing_yaw_deg is not None,
            # the larger side of its silhouette's box in the frame (normalised)
            "span": _span(silhouette),
        }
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


def _loads(world: SimWorld) -> list[set[int]]:
    """Per object (by index), the objects that rest on it, directly or on one that does
    (the scene's `rests_on`)."""
    specs = world.scene.objects
    index_of = {}
    for i, spec in enumerate(specs):
        index_of.setdefault(spec.label, i)
    loads: list[set[int]] = [set() for _ in specs]
    for i, spec in enumerate(specs):
        host = spec.rests_on
        while host is not None:
            loads[index_of[host]].add(i)
            host = specs[index_of[host]].rests_on
    return loads


def bearing(world: SimWorld, obj: SimObject, position: np.ndarray, reference_T: np.ndarray
            ) -> dict[str, float]:
    """Where a camera at `position` [3] world is, seen from the object: `azimuth_deg` from
    its facing (or, with none, from the reference view), `elevation_deg`, `distance_m`.
    A figure is seen from its head, so "eye level" means the eyes' height."""
    head = world.head_center(obj)
    point = obj.center if head is None else head
    offset = position - point
    distance = max(float(np.linalg.norm(offset)), 1e-9)  # a camera at the point: level
    psi = obj.facing_yaw_deg
    if psi is None:
        ref = camera_center(reference_T) - obj.center
        psi = math.degrees(math.atan2(ref[1], ref[0]))
    azimuth = math.degrees(math.atan2(offset[1], offset[0])) - psi
    return {"azimuth_deg": (azimuth + 180.0) % 360.0 - 180.0,
            "elevation_deg": math.degrees(math.asin(float(np.clip(offset[2] / distance, -1, 1)))),
            "distance_m": distance}


def _center_uv(mask: np.ndarray) -> list[float] | None:
    """The centre (normalised) of the box of `mask`'s pixels; None without any (an
    object nothing of which the photo shows is nowhere in it)."""
    box = _box_uv(mask)
    return None if box is None else [(box[0] + box[2]) / 2, (box[1] + box[3]) / 2]


def _box_uv(mask: np.ndarray) -> list[float] | None:
    """[u0, v0, u1, v1] normalised: the box of `mask`'s pixels (their outer edges), or
    None without any."""
    if not mask.any():
        return None
    v, u = np.nonzero(mask)
    h, w = mask.shape
    return [float(u.min()) / w, float(v.min()) / h, float(u.max() + 1) / w,
            float(v.max() + 1) / h]


def _span(mask: np.ndarray) -> float:
    """The larger side, as a share of the frame's, of the box of `mask`'s pixels."""
    box = _box_uv(mask)
    return 0.0 if box is None else max(box[2] - box[0], box[3] - box[1])


def _box_height(mask: np.ndarray) -> float:
    """The height, as a share of the frame's, of the box of `mask`'s pixels."""
    box = _box_uv(mask)
    return 0.0 if box is None else box[3] - box[1]


def _feet_in_frame(obj: SimObject, T: np.ndarray, K: Intrinsics) -> bool:
    """Whether a figure's lowest point (under its box's centre: where it stands or sits)
    projects into the frame."""
    feet = np.array([obj.center[0], obj.center[1], obj.center[2] - obj.extent[2] / 2])
    uv, z = project(feet, T, K)
    u, v = K.to_normalized(uv[0])
    return bool(z[0] > 0 and 0 <= u <= 1 and 0 <= v <= 1)


# The judge's bounds (issue 39), each a photographer's reading of the words: a subject is
# seen when at most a quarter of it is hidden and it is not a speck; a close-up fills most
# of the frame with the object (a figure: a head a fifth of the frame high, no feet); the
# directions are bands of the same half-width (25 deg) around the front, the back and
# each side; eye level is a band around level, and low-angle anything at or below it.
VISIBLE_MAX_HIDDEN = 0.25  # share of the silhouette other things hide
VISIBLE_MIN_AREA = 0.005  # share of the frame its visible pixels cover
CLOSE_UP_SPAN = 0.6  # an object's silhouette box, of the frame's width or height
CLOSE_UP_HEAD = 0.2  # a figure's head box, of the frame's height
TOP_DOWN_DEG = 75.0  # elevation at least
HIGH_ANGLE_DEG = (25.0, 75.0)
EYE_LEVEL_DEG = 12.0  # |elevation| at most (a figure's from its eyes)
FRONT_DEG = 25.0  # |azimuth| from the facing at most
BEHIND_DEG = 155.0  # |azimuth| at least
SIDE_DEG = (65.0, 115.0)  # |azimuth|; positive azimuths are the subject's left
ROOMY_SPAN = (0.15, 0.6)
SIDES = ("left", "right")  # `side A left`: from the subject's own left


def judge_checks(checks: list[list[str]], objects: dict[str, Any]) -> dict[str, bool]:
    """Each check [kind, label(, region, side or a second label)] of `objects`
    (evaluate_pose's), by name: "kind label ..." -> passed. Every object a check names
    must also be visible (`visible label` is added where the checks do not say it), and
    a figure that a close-up is asked of is centred and placed by its head."""
    named = [c[1] for c in checks] + [c[2] for c in checks if c[0] == "left-of"]
    said = {(c[0], c[1]) for c in checks}
    head = {c[1] for c in checks if c[0] == "close-up"}
    results = {}
    for kind, label, *rest in [*checks, *(["visible", n] for n in dict.fromkeys(named)
                                         if ("visible", n) not in said)]:
        if kind == "left-of":
            passed = left_of(objects[label], objects[rest[0]])
        else:
            passed = check(kind, objects[label], *rest, head=label in head)
        results[" ".join([kind, label, *rest])] = bool(passed)
    return results


def left_of(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """A's visible box ends left of the middle of B's, and both are visible."""
    if not (check("visible", a) and check("visible", b)):
        return False
    return a["box_uv"][2] < (b["box_uv"][0] + b["box_uv"][2]) / 2


def check(kind: str, metrics: dict[str, Any], arg: str = "", head: bool = False) -> bool:
    """Whether one object's metrics (evaluate_pose's) meet a criterion; `arg` is the
    region of `region` or the side of `side`; `head`: a figure is centred and placed by
    its head (a close-up, a portrait), else by its whole visible box.

    - `visible`: at most VISIBLE_MAX_HIDDEN of its silhouette hidden by other things, and
      its visible pixels at least VISIBLE_MIN_AREA of the frame;
    - `full`: its silhouette not cut by the frame's edges, and visible;
    - `center`: its box's centre within CENTRE_TOLERANCE of the frame's, on each axis;
    - `region`: its box's centre in the named region of REGIONS;
    - `close-up`: an object's silhouette box spans CLOSE_UP_SPAN of the frame's width or
      height; a figure's head box CLOSE_UP_HEAD of its height, the head seen (hidden no
      more than `visible` allows) and the feet out of frame;
    - `top-down`, `high-angle`, `eye-level`: the elevation in TOP_DOWN_DEG,
      HIGH_ANGLE_DEG, EYE_LEVEL_DEG; `low-angle`: at or below 0, the camera looking up;
    - `front`, `behind`, `side`: the azimuth from its facing in FRONT_DEG, BEHIND_DEG,
      SIDE_DEG, on the named side of SIDES when one is;
    - `roomy`: whole in the frame, its span in ROOMY_SPAN.
    Two objects' `left-of` is `left_of`."""
    uv = metrics["head_uv"] if head and metrics.get("figure") else metrics["center_uv"]
    elevation, azimuth = metrics.get("elevation_deg"), metrics.get("azimuth_deg")
    if kind == "visible":
        return (metrics["area_frac"] >= VISIBLE_MIN_AREA
                and metrics["occluded_frac"] <= VISIBLE_MAX_HIDDEN)
    if kind == "full":
        return bool(metrics["whole_in_frame"]) and check("visible", metrics)
    if kind in ("center", "region"):
        u0, v0, u1, v1 = REGIONS[arg if kind == "region" else "center"]
        return uv is not None and u0 <= uv[0] <= u1 and v0 <= uv[1] <= v1
    if kind == "close-up":
        if metrics["figure"]:
            return (metrics["head_height"] >= CLOSE_UP_HEAD and not metrics["feet_in_frame"]
                    and metrics["head_hidden"] <= VISIBLE_MAX_HIDDEN)
        return metrics["span"] >= CLOSE_UP_SPAN
    if kind == "top-down":
        return elevation >= TOP_DOWN_DEG
    if kind == "high-angle":
        return HIGH_ANGLE_DEG[0] <= elevation <= HIGH_ANGLE_DEG[1]
    if kind == "eye-level":
        return abs(elevation) <= EYE_LEVEL_DEG
    if kind == "low-angle":
        return elevation <= 0 and metrics["camera_pitch_deg"] >= 0
    if kind == "front":
        return abs(azimuth) <= FRONT_DEG
    if kind == "behind":
        return abs(azimuth) >= BEHIND_DEG
    if kind == "side":
        if arg and arg not in SIDES:
            raise ValueError(f"side {arg!r}: expected one of {', '.join(SIDES)}")
        named = not arg or (azimuth > 0) == (arg == "left")
        return SIDE_DEG[0] <= abs(azimuth) <= SIDE_DEG[1] and named
    if kind == "roomy":
        return (bool(metrics["whole_in_frame"])
                and ROOMY_SPAN[0] <= metrics["span"] <= ROOMY_SPAN[1])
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
