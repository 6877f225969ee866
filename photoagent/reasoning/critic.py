"""The offline composition critic A(image, L): a 1-5 score of a view rendered in the world
model, from the view and the world model's geometry, with an explanation built from the
same terms.

Calibration (the same 1-5 scale an LMM critic is asked for): each term below takes
points off; with P the sum, the score is 5 - P down to 2, then 1 + exp(3 - P): 5 meets
every criterion, each point off costs a point, and past three the score nears 1 without
reaching it, so two bad views still rank (a hard clip at 1 would leave reflection no
direction to climb from a hidden subject).

The named objects (the anchor, the placed ones, those due in or out of frame) are
measured by their silhouettes in the world model's render (world/silhouettes.py), as the
judge measures a photo; an object with no Gaussians, or a scene without the world model,
falls back to its box's projected corners (`measured_by` says which, and reflect.json
records it). Objects nobody named are counted by their boxes. Placement's distance is
`Placement.miss`.

| term | measure (in brackets: the box fallback's) | points off |
| --- | --- | --- |
| placement | a placed object's centre (visible pixels' box [box]) from its region | 4 per unit |
| scale | abs(ln(span / target fill)) of the anchor's silhouette [projected] box | 2 per unit |
| cut | share of the anchor's silhouette [box corners] beyond the frame, if it must be whole | 2 |
| occluded | share of the anchor's silhouette [box's pixels] nearer surfaces hide (*) | 3 |
| placed hidden | the same share for each placed object other than the anchor, summed | 2 |
| distractors | other objects' boxes cut by the frame edge | 0.25 each, at most 1 |
| required | objects due in frame and not wholly in it; due out of frame and in it | 1; 0.5 each |
| render confidence | share of the frame not covered (alpha < 0.5), past 10% | 3 |
| horizon | camera roll | 1 per 10 deg |
| elevation | degrees below the criteria's minimum elevation (views from above) | 1 per 10 deg |
| viewpoint | degrees off the worded azimuth and elevation, past VIEW_TOLERANCE_DEG | 1 per 10 deg |

(*) What rests on the anchor (`resting_on`) counts as part of it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from photoagent.artifacts import Criteria, DetectionsArtifact, IntentArtifact
from photoagent.geometry import Intrinsics, pose_to_spherical, project, roll_of, wrap_angle

if TYPE_CHECKING:  # torch's, loaded only where a world model is
    from photoagent.reasoning.solver import AnchorFrame
    from photoagent.world.gaussians import Gaussians
    from photoagent.world.silhouettes import ObjectSilhouettes, Silhouette

Box = tuple[np.ndarray, np.ndarray]  # (low [3], high [3]) world

WEIGHTS = {"placement": 4.0, "scale": 2.0, "cut": 2.0, "occluded": 3.0, "placed_hidden": 2.0,
           "distractors": 0.25,
           "required": 1.0, "render_confidence": 3.0, "horizon": 0.1, "elevation": 0.1,
           "viewpoint": 0.1}
# How far a view may turn from the worded direction ("from the front", "at eye level")
# and still be it: the planner's own bounds for moving off the worded view (offline.py).
VIEW_TOLERANCE_DEG = {"theta": 15.0, "phi": 10.0}
_OCCLUSION_MARGIN = 0.03  # m in front of the anchor's nearest corner
REST_GAP = 0.03  # m: a box whose bottom is this near another's top rests on it
_COVERAGE_SLACK = 0.1


@dataclass(frozen=True)
class CriticScene:
    anchor: str
    boxes: dict[str, Box]  # every detected object's world box, by id
    criteria: Criteria
    K: Intrinsics  # of the rendered views
    # The named objects' Gaussians in the world model; None (or an object without any):
    # that object is measured by its box's corners.
    silhouettes: ObjectSilhouettes | None = None
    # Where the view's angles are measured from; None: the worded view is not checked.
    frame: AnchorFrame | None = None


@dataclass(frozen=True)
class Judgement:
    score: float
    explanation: str
    terms: dict[str, float]  # the raw measures, before weighting


def object_boxes(detections: DetectionsArtifact, intent: IntentArtifact) -> dict[str, Box]:
    """World boxes by detection id; a group anchor's box spans its members."""
    boxes = {o.id: (np.subtract(o.center_world, np.divide(o.extent, 2)),
                    np.add(o.center_world, np.divide(o.extent, 2))) for o in detections.objects}
    group = [detections.object(i, IntentArtifact.FILE, "group").id for i in intent.group]
    if group:
        boxes[intent.anchor] = union([boxes[i] for i in group])
    return boxes


def scene_of(detections: DetectionsArtifact, intent: IntentArtifact, K: Intrinsics,
             gaussians: Gaussians | None = None, frame: AnchorFrame | None = None
             ) -> CriticScene:
    """The critic's scene of a run; with the world model's `gaussians`, the named objects
    are measured by their silhouettes (world/silhouettes.py); with the anchor's `frame`,
    views are held to the worded direction."""
    boxes = object_boxes(detections, intent)
    silhouettes = None
    if gaussians is not None:
        from photoagent.world.silhouettes import ObjectSilhouettes

        group = [detections.object(i, IntentArtifact.FILE, "group").id for i in intent.group]
        silhouettes = ObjectSilhouettes.from_boxes(
            gaussians, object_boxes(detections, intent.model_copy(update={"group": []})),
            groups={intent.anchor: group} if group else None,
            support_heights=[p.height for p in detections.planes
                             if p.horizontal and p.height is not None])
    return CriticScene(intent.anchor, boxes, intent.criteria, K, silhouettes, frame)


def corners(box: Box) -> np.ndarray:
    low, high = box
    return np.array([np.where(np.array(s) > 0, high, low)
                     for s in itertools.product((0, 1), repeat=3)])


def resting_on(anchor: str, boxes: dict[str, Box]) -> list[str]:
    """The anchor and every object resting on it, and on those in turn (its box's bottom
    within REST_GAP of the top below, its centre over that top's footprint): the cabin on
    a robot, the book on a table are in the picture of the thing they lie on, not in its
    way."""
    stack = [anchor]
    rest = [oid for oid in boxes if oid != anchor]
    while True:
        on = [oid for oid in rest if any(_rests_on(boxes[oid], boxes[top]) for top in stack)]
        if not on:
            return stack
        stack += on
        rest = [oid for oid in rest if oid not in on]


def _rests_on(box: Box, top: Box) -> bool:
    middle = (box[0][:2] + box[1][:2]) / 2
    return bool(abs(box[0][2] - top[1][2]) < REST_GAP
                and np.all(middle >= top[0][:2]) and np.all(middle <= top[1][:2]))


def union(boxes: list[Box]) -> Box:
    return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)


def measured_by(scene: CriticScene) -> dict[str, str]:
    """How the critic measures each object it reads: from its silhouette in the world
    model's render, or from its box's corners (a detection without Gaussians, or a
    critic without the world model)."""
    c = scene.criteria
    named = [scene.anchor, *(p.object for p in c.placements), *c.in_frame, *c.out_of_frame]
    return {oid: "silhouette" if scene.silhouettes is not None and scene.silhouettes.has(oid)
            else "box" for oid in dict.fromkeys(named) if oid in scene.boxes}


def measure(scene: CriticScene, T: np.ndarray, depth: np.ndarray, alpha: np.ndarray
            ) -> dict[str, float]:
    """The critic's terms for a view `T_world_cam` with rendered depth and alpha [H, W]:
    from the named objects' silhouettes where the scene has them, else from their boxes."""
    K, c = scene.K, scene.criteria
    silhouettes: dict[str, Silhouette | None] = {}

    def seen(oid: str) -> Silhouette | None:
        if oid not in silhouettes:
            silhouettes[oid] = (scene.silhouettes.measure([oid], T, K, depth, alpha)
                                if scene.silhouettes is not None and scene.silhouettes.has(oid)
                                else None)
        return silhouettes[oid]

    anchor_box = scene.boxes[scene.anchor]
    anchor = seen(scene.anchor)
    placement = placed_hidden = 0.0
    for p in c.placements:
        box = scene.boxes.get(p.object)
        if box is None:
            continue
        shape = seen(p.object)
        center = None if shape is None else shape.center_uv
        if center is None:  # the box's centre: a direction back into the frame
            center_uv, center_z = project((box[0] + box[1]) / 2, T, K)
            if center_z[0] <= 0:
                placement += 1.0
                continue
            center = K.to_normalized(center_uv[0])
        placement += p.miss(center)
        if p.object != scene.anchor:
            placed_hidden += (shape.hidden if shape is not None else
                              _occluded_share(*project(corners(box), T, K), depth, alpha, K))
    if anchor is not None:
        span, cut = anchor.span, anchor.cut
    else:
        uv, z = project(corners(anchor_box), T, K)
        norm = K.to_normalized(uv)
        inside = np.all((norm >= 0) & (norm <= 1), axis=1) & (z > 0)
        visible = np.clip(norm[z > 0], 0, 1)
        span = float((visible.max(0) - visible.min(0)).max()) if len(visible) else 0.0
        cut = float(1 - inside.mean())
    scale = abs(math.log(max(span, 1e-3) / c.target_fill))
    whole = resting_on(scene.anchor, scene.boxes)
    if anchor is not None:
        occluded = (anchor if len(whole) == 1 else
                    scene.silhouettes.measure(whole, T, K, depth, alpha)).hidden
    else:
        occluded = _occluded_share(*project(corners(union([scene.boxes[o] for o in whole])),
                                            T, K), depth, alpha, K)
    distractors = 0
    required = 0.0
    for oid, box in scene.boxes.items():
        ouv, oz = project(corners(box), T, K)
        onorm = K.to_normalized(ouv)
        oin = np.all((onorm >= 0) & (onorm <= 1), axis=1) & (oz > 0)
        shape = seen(oid) if oid in c.in_frame or oid in c.out_of_frame else None
        if shape is not None:
            whole_in, any_in = shape.in_frame > 0 and shape.cut == 0, shape.in_frame > 0
        else:
            whole_in, any_in = bool(oin.all()), bool(oin.any())
        if oid in c.in_frame and not whole_in:
            required += 1
        elif oid in c.out_of_frame and any_in:
            required += 0.5
        elif oid != scene.anchor and oin.any() and not oin.all():
            distractors += 1
    coverage = float((alpha > 0.5).mean())
    offset = T[:3, 3] - (anchor_box[0] + anchor_box[1]) / 2
    elevation = math.degrees(math.asin(float(offset[2] / np.linalg.norm(offset))))
    return {"placement": placement, "scale": scale,
            "cut": cut if c.anchor_whole else 0.0, "occluded": occluded,
            "placed_hidden": placed_hidden, "distractors": float(distractors),
            "required": float(required),
            "render_confidence": max(0.0, 1 - coverage - _COVERAGE_SLACK),
            "horizon": abs(math.degrees(roll_of(T[:3, :3]))),
            "elevation": max(0.0, (c.min_elevation_deg or -90.0) - elevation),
            "viewpoint": _off_the_worded_view(scene, T)}


def _off_the_worded_view(scene: CriticScene, T: np.ndarray) -> float:
    """Degrees past VIEW_TOLERANCE_DEG between the camera's direction from the anchor
    and the worded one, azimuth and elevation summed (0 where nothing is worded). A view
    from above is held to its elevation by the `elevation` term alone, not twice."""
    c, frame = scene.criteria, scene.frame
    if frame is None or (c.worded_theta_deg is None and c.worded_phi_deg is None):
        return 0.0
    x = pose_to_spherical(T, frame.point, frame.psi)
    off = 0.0
    if c.worded_theta_deg is not None:
        turn = math.degrees(wrap_angle(x.theta - math.radians(c.worded_theta_deg)))
        off += max(0.0, abs(turn) - VIEW_TOLERANCE_DEG["theta"])
    if c.worded_phi_deg is not None and c.min_elevation_deg is None:  # else `elevation`'s
        off += max(0.0, abs(math.degrees(x.phi) - c.worded_phi_deg) - VIEW_TOLERANCE_DEG["phi"])
    return off


def _occluded_share(uv: np.ndarray, z: np.ndarray, depth: np.ndarray, alpha: np.ndarray,
                    K: Intrinsics) -> float:
    """Share of the pixels inside the anchor's projected box whose rendered surface is
    in front of the anchor's nearest corner (something else is in the way)."""
    if np.any(z <= 0):
        return 0.0
    u0, v0 = np.clip(np.floor(uv.min(0)), 0, [K.width - 1, K.height - 1]).astype(int)
    u1, v1 = np.clip(np.ceil(uv.max(0)), 0, [K.width - 1, K.height - 1]).astype(int)
    if u1 <= u0 or v1 <= v0:
        return 0.0
    d = depth[v0:v1 + 1, u0:u1 + 1]
    a = alpha[v0:v1 + 1, u0:u1 + 1]
    return float(np.mean((a > 0.5) & (d < float(z.min()) - _OCCLUSION_MARGIN)))


def judge(terms: dict[str, float], previous: dict[str, float] | None = None,
          change: str = "") -> Judgement:
    """The 1-5 score of the terms, and an explanation: the largest faults, and what the
    change did to the terms it moved most (the causal part the next iteration reads)."""
    penalties = {k: WEIGHTS[k] * v for k, v in terms.items()}
    penalties["distractors"] = min(penalties["distractors"], 1.0)
    points = sum(penalties.values())
    score = 5.0 - points if points <= 3.0 else 1.0 + math.exp(3.0 - points)
    faults = sorted(((p, k) for k, p in penalties.items() if p > 0.05), reverse=True)[:3]
    text = "; ".join(f"{_WORDS[k]} (-{p:.1f})" for p, k in faults) or "meets every criterion"
    if previous is not None and change and change != "x*":
        moved = sorted(((WEIGHTS[k] * (terms[k] - previous[k]), k) for k in terms),
                       key=lambda m: -abs(m[0]))[:2]
        effects = [f"{_WORDS[k]} {'worse' if d > 0 else 'better'} by {abs(d):.1f}"
                   for d, k in moved if abs(d) > 0.05]
        text = f"{change}: " + (", ".join(effects) if effects else "no clear effect") \
            + f". {text}"
    return Judgement(round(score, 3), text, {k: round(v, 4) for k, v in terms.items()})


def describe_change(before: dict[str, float], after: dict[str, float]) -> list[str]:
    """The terms that cost more points `after` than `before` (a tenth of a point or
    more), in words with both measures, the largest loss first."""
    losses = sorted(((WEIGHTS[k] * (after[k] - before[k]), k) for k in after if k in before),
                    reverse=True)
    return [f"{_WORDS[k]}: {_measure(k, before[k])} -> {_measure(k, after[k])}"
            for loss, k in losses if loss >= 0.1]


def _measure(term: str, value: float) -> str:
    return f"{value:.0%}" if term in _SHARES else f"{value:.2f}"


_SHARES = {"cut", "occluded", "placed_hidden", "render_confidence"}
_WORDS = {"placement": "placement off target", "scale": "size off the target fill",
          "cut": "subject cut by the frame", "occluded": "subject hidden",
          "placed_hidden": "placed objects hidden",
          "distractors": "objects cut by the edge", "required": "required objects out of frame",
          "render_confidence": "view the capture never saw", "horizon": "tilted horizon",
          "elevation": "not steep enough", "viewpoint": "off the worded viewpoint"}
