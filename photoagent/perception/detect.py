"""One detector interface over the backends (Sec. III-B, the perceptual inputs Z): 2D
observations from a labelling backend (`sim` masks, an open-vocabulary model's boxes) or
none, lifted to 3D with depth, merged across views and with the geometric clusters.

Frames: points and boxes in the world frame (z up); 2D boxes and centres normalised in
the reference view, (0, 0) top-left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from photoagent.geometry import Intrinsics, backproject
from photoagent.perception.faces import Face, facing_yaw_world, mean_yaw
from photoagent.perception.geometric import (
    Cluster,
    Discovery,
    discover,
    focus_cluster,
    support_below,
)
from photoagent.perception.lift import Box3D, box_in_view, box_overlap, mask_points, robust_box
from photoagent.vocabulary import label_id


@dataclass(frozen=True)
class View:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] metres at the view's intrinsics, 0 where unknown
    T_world_cam: np.ndarray  # [4, 4]
    # This view's camera where a photo set mixes cameras; None: the detection intrinsics
    # the functions here are given
    K: Intrinsics | None = None


@dataclass(frozen=True)
class Observation:
    """One object in one view, as a labelling backend reports it."""

    view: int  # the capture frame
    label: str
    score: float
    mask: np.ndarray | None = None  # [H, W] bool, when the backend segments
    box_px: tuple[float, float, float, float] | None = None  # x0, y0, x1, y1
    track: int | None = None  # the same object across views, when the backend knows it
    facing_yaw: float | None = None  # radians, when the backend knows it (sim annotator)


@dataclass
class Object3D:
    label: str
    score: float
    # the backend that labelled it: sim, owlvit, ..., geometric; `assumed` (the geometric
    # subject, named after the instruction) or `instruction` (named in the user's words,
    # which no detector's label matched; its label then is `detector_label`)
    source: str
    points: np.ndarray  # [N, 3] world, the surface seen
    box: Box3D
    views: list[int]  # the capture frames that saw it
    truncated: bool = False  # cut by the image border in every view that saw it
    facing_yaw: float | None = None  # radians
    faces: list[tuple[int, Face]] = field(default_factory=list)  # (frame, face)
    likely_subject: bool = False
    # [3] world: the face's surface at its centre, lifted with depth (attach_faces); where
    # a portrait of this object aims. None: no face, or no depth on it.
    head_world: np.ndarray | None = None
    detector_label: str | None = None
    # the likeliest labels and their scores, the label's first (a backend that scores
    # several kinds, the learned one); [] otherwise
    candidates: list[tuple[str, float]] = field(default_factory=list)
    # how many of the views that saw it name it so on their own (None: every one of them)
    support: int | None = None


def discover_clusters(views: dict[int, View], K: Intrinsics, focus: np.ndarray, radius: float,
                      conf: dict[str, Any]) -> Discovery:
    """Geometric discovery over the points of every view's depth (every other pixel)."""
    clouds = []
    for view in views.values():
        mask = np.zeros(view.depth.shape, bool)
        mask[::2, ::2] = True
        clouds.append(mask_points(mask, view.depth, view.T_world_cam, view.K or K, erode_px=0))
    return discover(np.concatenate(clouds), focus, radius, conf)


def from_masks(observations: list[Observation], views: dict[int, View], K: Intrinsics,
               discovery: Discovery, min_pixels: int) -> list[Object3D]:
    """Objects from per-view masks tracked across views (the sim backend)."""
    objects = []
    for track in sorted({o.track for o in observations}):
        mine = [o for o in observations if o.track == track and o.mask.sum() >= min_pixels]
        if not mine:
            continue
        points = np.concatenate([mask_points(o.mask, views[o.view].depth,
                                             views[o.view].T_world_cam, views[o.view].K or K)
                                 for o in mine])
        if len(points) < min_pixels:
            continue
        support = support_below(points, discovery.planes)
        objects.append(Object3D(
            label=mine[0].label, score=max(o.score for o in mine), source="sim",
            points=points, box=robust_box(points, support), views=[o.view for o in mine],
            truncated=all(touches_border(o.mask) for o in mine),
            facing_yaw=mine[0].facing_yaw))
    return objects


def from_boxes(observations: list[Observation], views: dict[int, View], K: Intrinsics,
               clusters: list[Cluster], source: str, merge_distance: float = 0.05
               ) -> list[Object3D]:
    """Objects from per-view boxes (an open-vocabulary detector): each box takes the
    cluster most of its central pixels land on, or the points themselves; the same label
    near the same place in several views is one object."""
    from scipy.spatial import cKDTree

    trees = [cKDTree(c.points) for c in clusters]
    objects: list[Object3D] = []
    for o in sorted(observations, key=lambda o: -o.score):
        x0, y0, x1, y1 = o.box_px
        cx, cy, hw, hh = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 4, (y1 - y0) / 4
        mask = np.zeros(views[o.view].depth.shape, bool)
        # clipped at 0: a negative start would wrap around and empty the slice
        mask[max(int(cy - hh), 0):max(int(cy + hh) + 1, 0),
             max(int(cx - hw), 0):max(int(cx + hw) + 1, 0)] = True
        points = mask_points(mask, views[o.view].depth, views[o.view].T_world_cam,
                             views[o.view].K or K, 0)
        if len(points) < 10:
            continue
        hits = [int(np.sum(t.query(points, distance_upper_bound=0.02)[0] < 0.02))
                for t in trees]
        if hits and max(hits) > 0.3 * len(points):
            best = clusters[int(np.argmax(hits))]
            points, box = best.points, best.box
        else:
            box = robust_box(points, trim=0.1)
        same = next((b for b in objects if b.label == o.label
                     and np.linalg.norm(b.box.center - box.center) < merge_distance), None)
        if same is not None:
            same.views.append(o.view)
            continue
        objects.append(Object3D(o.label, o.score, source, points, box, [o.view]))
    return objects


def from_clusters(clusters: list[Cluster], taken: list[Object3D]) -> list[Object3D]:
    """Clusters no labelled object explains, as unlabelled objects."""
    out = []
    for c in clusters:
        if any(np.linalg.norm(o.box.center - c.box.center) < 0.5 * np.max(c.box.extent)
               for o in taken):
            continue
        out.append(Object3D("object", 0.0, "geometric", c.points, c.box, []))
    return out


INSIDE_SHARE = 0.8  # a detection with this share of its box inside a larger one's is a part


def without_phantoms(objects: list[Object3D], holders: frozenset[str] | None,
                     confident_score: float) -> list[dict[str, Any]]:
    """Remove from `objects` what is no object of its own, and return what was removed
    and why (detections.json `dropped`): a detection that only one of the several views
    that saw it names so (`support`: a flicker of one view's labels), and an unsure one
    (score below `confident_score`) whose box lies `INSIDE_SHARE` inside a larger
    detection's box, a part of it (a can on a teddy bear's chest), which is merged into
    it. A thing only one view saw stays (nothing contradicts it; when it is named, the
    search looks again), and so does a confident one inside another (the book a reader
    holds), or one inside a thing that holds things (`holders`, the model card's kinds
    things rest on or in: the debris in a box is the box's contents); `holders` None: the
    backend does not know them, and nothing is merged."""
    def contradicted(o: Object3D) -> bool:
        return o.support is not None and o.support < 2 <= len(set(o.views))

    dropped = [_dropped(o, f"named so by {o.support} of the {len(set(o.views))} views that "
                           "saw it") for o in objects if contradicted(o)]
    kept = [o for o in objects if not contradicted(o)]
    if holders is not None:
        for inner in sorted(kept, key=lambda o: float(np.prod(o.box.extent))):
            volume = float(np.prod(inner.box.extent))
            outer = next((o for o in kept if o is not inner and o.label not in holders
                          and inner.score < confident_score
                          and float(np.prod(o.box.extent)) > volume
                          and box_overlap(inner.box, o.box) >= INSIDE_SHARE), None)
            if outer is not None:
                outer.points = np.concatenate([outer.points, inner.points])
                outer.views = sorted(set(outer.views) | set(inner.views))
                kept = [o for o in kept if o is not inner]
                dropped.append(_dropped(inner, f"inside the {outer.label}'s box: a part of it"))
    objects[:] = kept
    return dropped


def _dropped(o: Object3D, why: str) -> dict[str, Any]:
    return {"label": o.label, "score": round(float(o.score), 4),
            "center_world": [round(float(v), 4) for v in o.box.center],
            "views": sorted(set(o.views)), "why": why}


def mark_subject(objects: list[Object3D], focus: np.ndarray) -> None:
    """The object the capture was aimed at is the likely subject; it moves to the front,
    the others follow by score."""
    index = focus_cluster([o.box for o in objects], focus)
    if index is not None:
        objects[index].likely_subject = True
    objects.sort(key=lambda o: (not o.likely_subject, -o.score))


def attach_faces(objects: list[Object3D], faces: list[tuple[int, Face]],
                 views: dict[int, View], K: Intrinsics) -> None:
    """Give each face to the object whose projected box holds its centre in that view,
    set the object's facing from its faces (when no backend gave one) and its
    `head_world` from the depth on them."""
    for view, face in faces:
        camera = views[view].K or K
        cx = camera.to_normalized(np.array(face.center))
        owners = []
        for o in objects:
            placed = box_in_view(o.box, views[view].T_world_cam, camera)
            if placed is not None:
                x0, y0, x1, y1 = placed[0]
                if x0 <= cx[0] <= x1 and y0 <= cx[1] <= y1:
                    owners.append(o)
        if owners:
            min(owners, key=lambda o: float(np.prod(o.box.extent))).faces.append((view, face))
    for o in objects:
        if not o.faces:
            continue
        if o.facing_yaw is None:
            # A head yaw is relative to the ray to the face (faces.py): its pixel's ray.
            o.facing_yaw = mean_yaw([facing_yaw_world(
                f.yaw_deg, views[v].T_world_cam, _ray(f.center, views[v].K or K))
                for v, f in o.faces])
        o.head_world = _head_world(o, views, K)


def _ray(pixel: tuple[float, float], K: Intrinsics) -> np.ndarray:
    """[3] the camera-frame ray (z = 1) through `pixel` (u, v)."""
    return np.array([(pixel[0] - K.cx) / K.fx, (pixel[1] - K.cy) / K.fy, 1.0])


HEAD_MARGIN = 0.1  # m: how far outside its object's box a face's lifted centre may lie


def _head_world(o: Object3D, views: dict[int, View], K: Intrinsics) -> np.ndarray | None:
    """The median over `o`'s faces of each face's centre lifted with its depth: the
    median of the known depths (> 0) in the face box's middle half, which the background
    at the box's edges does not reach. A point farther than HEAD_MARGIN outside the
    object's box took the depth of something else (what is behind) and is left out."""
    points = []
    for v, f in o.faces:
        depth = views[v].depth
        x0, y0, x1, y1 = f.box_px
        qx, qy = (x1 - x0) / 4, (y1 - y0) / 4
        patch = depth[max(0, int(y0 + qy)):max(0, math.ceil(y1 - qy)),
                      max(0, int(x0 + qx)):max(0, math.ceil(x1 - qx))]
        valid = patch[np.isfinite(patch) & (patch > 0)]
        if valid.size == 0:
            continue
        p = backproject(np.array(f.center), np.median(valid), views[v].T_world_cam,
                        views[v].K or K)[0]
        if np.all(np.abs(p - o.box.center) <= o.box.extent / 2 + HEAD_MARGIN):
            points.append(p)
    return np.median(points, axis=0) if points else None


def to_records(objects: list[Object3D], T_reference: np.ndarray, K: Intrinsics,
               confident_score: float) -> list[dict[str, Any]]:
    """detections.json's `objects` (DESIGN.md §2), in the order of `objects`; a label
    scored below `confident_score` is reported as unsure (`confident`: false), beside
    its `label_candidates`."""
    counts: dict[str, int] = {}
    records = []
    for o in objects:
        base = label_id(o.label)
        counts[base] = counts.get(base, 0) + 1
        placed = box_in_view(o.box, T_reference, K)
        records.append({
            "id": f"{base}_{counts[base]}",
            "label": o.label,
            "score": round(float(o.score), 4),
            "label_source": o.source,
            "bbox_xyxy": [round(float(v), 5) for v in placed[0]] if placed else [0, 0, 0, 0],
            "center_uv": [round(float(v), 5) for v in placed[1]] if placed else [-1, -1],
            "in_reference_view": placed is not None,
            "center_world": [round(float(v), 5) for v in o.box.center],
            "extent": [round(float(v), 5) for v in o.box.extent],
            "obb": {"yaw_deg": round(math.degrees(o.box.yaw), 2),
                    "extent": [round(float(v), 5) for v in o.box.obb_extent]},
            "facing_yaw_deg": None if o.facing_yaw is None else round(math.degrees(
                o.facing_yaw), 2),
            "head_world": None if o.head_world is None else [
                round(float(v), 5) for v in o.head_world],
            "faces": [_face_record(v, f) for v, f in o.faces],
            "views": sorted(o.views),
            "points": len(o.points),
            "truncated": o.truncated,
            "likely_subject": o.likely_subject,
            "confident": bool(o.score >= confident_score),
            "label_candidates": [{"label": label, "score": round(float(p), 4)}
                                 for label, p in o.candidates],
            **({"detector_label": o.detector_label} if o.detector_label else {}),
        })
    return records


def _face_record(view: int, f: Face) -> dict[str, Any]:
    """One face in detections.json: pixels of its capture frame, degrees (faces.py)."""
    return {"view": view, "box_px": [int(c) for c in f.box_px], "kind": f.kind,
            "head_yaw_deg": round(f.yaw_deg, 1),
            "head_pitch_deg": None if f.pitch_deg is None else round(f.pitch_deg, 1),
            "center_px": [round(float(c), 1) for c in f.center], "detector": f.source}


def touches_border(mask: np.ndarray, margin: int = 1) -> bool:
    """Whether the mask [H, W] has a pixel within `margin` pixels of the image border."""
    return bool(mask[:margin].any() or mask[-margin:].any() or mask[:, :margin].any()
                or mask[:, -margin:].any())
