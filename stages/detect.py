"""detect: the objects of the scene in 3D (Sec. III-B's perceptual inputs Z).

Backends (`detect.backend`): `sim` reads the simulator's instance masks and labels
(capture/truth/instance, the equivalent of Isaac Sim's annotators) and the persons'
facings; `owlvit` runs an open-vocabulary detector from local weights; `geometric`
labels nothing and names the capture-focus cluster after the instruction's subject noun
(`label_source: assumed`). `auto` picks sim for sim runs, owlvit when a model is
configured, else geometric. Every backend's objects are lifted with depth (the capture's,
else the world model's rendered depth), merged across views, and checked against the
geometric clusters. Writes detections.json and overlay.png.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import CaptureArtifact, DetectionsArtifact, ReconstructArtifact
from photoagent.errors import InputError
from photoagent.geometry import Intrinsics
from photoagent.rundir import StageInputs
from photoagent.views import capture_views, load_depth_views
from stages.registry import Stage, register

FOLDER = "detect"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> DetectionsArtifact:
    from photoagent.perception import detect as d
    from photoagent.reasoning.vocabulary import object_mentions, same_object

    dc = conf["detect"]
    capture = inputs.artifact(CaptureArtifact)
    world = inputs.artifact(ReconstructArtifact)
    cv = capture_views(capture, world)
    views, K, depth_source = load_depth_views(capture, world, cv, inputs)
    focus = cv.focus()
    distance = cv.distance_to(focus)
    radius = dc["discovery"]["focus_radius_fraction"] * distance
    discovery = d.discover_clusters(views, K, focus, radius,
                                    _in_world_units(dc["discovery"], world, distance))
    instruction = inputs.run_field("instruction") or ""
    nouns = [noun for _, _, noun in object_mentions(instruction)]
    backend = _backend(dc, capture)
    if backend == "sim":
        observations = _sim_observations(capture, inputs, list(views), K)
        objects = d.from_masks(observations, views, K, discovery, dc["min_pixels"])
    elif backend == "owlvit":
        from photoagent.perception.owlvit import OwlViT

        detector = OwlViT(Path(dc["owlvit"]["model"]).expanduser(), dc["owlvit"]["threshold"])
        queries = list(dict.fromkeys(nouns + list(dc["owlvit"]["queries"])))
        if not queries:
            raise InputError("detect: the owlvit backend needs something to look for: an "
                             "instruction naming an object, or detect.owlvit.queries")
        observations = [o for i, v in views.items() for o in detector.observe(v.rgb, queries, i)]
        objects = d.from_boxes(observations, views, K, discovery.clusters, "owlvit")
        objects += d.from_clusters(discovery.clusters, objects)
    else:
        objects = d.from_clusters(discovery.clusters, [])
    if not objects:
        raise InputError(
            f"detect: no objects found ({backend} backend; {len(discovery.planes)} planes "
            f"removed, {len(discovery.clusters)} clusters within {radius:.2f} m of the capture "
            "focus): is the subject in the captured views, and does the depth cover it?")
    d.mark_subject(objects, focus)
    if backend == "geometric":
        subject = next(o for o in objects if o.likely_subject)
        subject.label = nouns[0] if nouns else "subject"
        subject.source = "assumed"
    unseen: list[str] = []
    if backend != "geometric":
        missing = [n for n in nouns if not any(same_object(o.label, n) for o in objects)]
        unseen = [n for n in missing if _inside_found(instruction, n, objects)]
        missing = [n for n in missing if n not in unseen]
        if missing:
            found = ", ".join(sorted({o.label for o in objects}))
            raise InputError(f"run.yaml: the instruction {instruction!r} names "
                             f"{', '.join(repr(m) for m in missing)}, but the {backend} "
                             f"backend found only: {found}")
    if dc["faces"]:
        from photoagent.perception.faces import detect_faces

        faces = [(i, f) for i, v in views.items() for f in detect_faces(v.rgb)]
        d.attach_faces(objects, faces, views, K)
    reference = cv.reference
    records = d.to_records(objects, cv.poses[reference], K)
    _write_overlay(output_dir / "overlay.png", views[reference].rgb, records, objects,
                   reference, cv.poses[reference], K)
    return DetectionsArtifact(
        view=reference, objects=records, backend=backend, depth_source=depth_source,
        focus_world=[round(float(v), 4) for v in focus],
        planes=discovery.planes, clusters=len(discovery.clusters),
        instruction_nouns=nouns, unseen_nouns=unseen, overlay=f"{FOLDER}/overlay.png",
        intrinsics=K.to_json(),
    )


def _in_world_units(conf: dict[str, Any], world: ReconstructArtifact, distance: float
                    ) -> dict[str, Any]:
    """Discovery lengths are in metres; a world without metric scale (SfM, a folder of
    images) gets them scaled as if its cameras stood 1 m from the focus."""
    if world.model_extra.get("metric", True):
        return conf
    lengths = ("voxel", "plane_distance", "cluster_eps")
    return {k: v * distance if k in lengths else v for k, v in conf.items()}


_WITHIN = re.compile(r"\s+(?:of|in|inside|within)\s+(?:the\s+|a\s+|an\s+|its\s+)?")


def _inside_found(instruction: str, noun: str, objects: list) -> bool:
    """Whether the instruction names `noun` as part or content of an object that was
    found ("the contents of the box", "the box's contents"): unseen from the capture,
    but the planner can frame the found one."""
    from photoagent.reasoning.vocabulary import object_mentions, same_object

    mentions = object_mentions(instruction)
    found = [(start, words) for start, words, n in mentions
             if any(same_object(o.label, n) for o in objects)]
    lowered = instruction.lower()
    for start, words, n in mentions:
        if n != noun:
            continue
        end = start + len(words)
        after = _WITHIN.match(lowered, end)
        if after and any(s == after.end() for s, _ in found):
            return True
        if any(lowered[s + len(w):start] in ("'s ", "’s ") for s, w in found):
            return True
    return False


def _backend(dc: dict[str, Any], capture: CaptureArtifact) -> str:
    choice = dc["backend"]
    if choice == "auto":
        if capture.model_extra.get("truth"):
            return "sim"
        return "owlvit" if dc["owlvit"]["model"] else "geometric"
    if choice == "sim" and not capture.model_extra.get("truth"):
        raise InputError("config detect.backend is 'sim' but the capture is not simulated "
                         "(no capture/truth/)")
    if choice not in ("sim", "owlvit", "geometric"):
        raise InputError(f"config detect.backend: expected auto, sim, owlvit or geometric, "
                         f"got {choice!r}")
    return choice


def _sim_observations(capture: CaptureArtifact, inputs: StageInputs, frames: list[int],
                      K: Intrinsics):
    """The sim annotator: instance masks and labels (never the true boxes)."""
    import cv2

    from photoagent.perception.detect import Observation

    truth = json.loads(inputs.file(capture.model_extra["truth"]).read_text())
    observations = []
    for frame in frames:
        path = inputs.file(f"capture/truth/instance/{frame:04d}.png")
        instance = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if instance is None or instance.shape[:2] != (K.height, K.width):
            raise InputError(f"{path}: unreadable, or not {K.width}x{K.height}")
        instance = instance.astype(np.int32) - 1
        for obj in truth["objects"]:
            facing = obj.get("facing_yaw_deg")
            observations.append(Observation(
                view=frame, label=obj["label"], score=1.0, mask=instance == obj["index"],
                track=obj["index"], facing_yaw=None if facing is None else math.radians(facing)))
    return observations


def _write_overlay(path: Path, rgb: np.ndarray, records: list[dict[str, Any]], objects,
                   reference: int, T: np.ndarray, K: Intrinsics) -> None:
    """The reference view with each object's box and label, its 3D centre reprojected
    (a ring), faces, and facing arrows; `records` are the `objects`, in order."""
    import cv2

    from photoagent.geometry import project
    from photoagent.images import write_rgb

    image = np.ascontiguousarray(rgb).copy()
    h, w = image.shape[:2]
    scale = max(1.0, 640 / w)
    image = cv2.resize(image, (round(w * scale), round(h * scale)))
    h, w = image.shape[:2]
    palette = [(230, 25, 75), (60, 180, 75), (0, 130, 200), (245, 130, 48), (145, 30, 180),
               (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 190), (0, 128, 128)]
    for n, (record, obj) in enumerate(zip(records, objects, strict=True)):
        if not record["in_reference_view"]:
            continue
        color = palette[n % len(palette)]
        x0, y0, x1, y1 = (np.array(record["bbox_xyxy"]) * [w, h, w, h]).astype(int)
        cv2.rectangle(image, (x0, y0), (x1, y1), color, 3 if record["likely_subject"] else 1)
        text = f"{record['id']} ({record['label_source']})"
        cv2.putText(image, text, (x0 + 2, max(14, y0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(image, text, (x0 + 2, max(14, y0 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    color, 1, cv2.LINE_AA)
        cu, cv_ = (np.array(record["center_uv"]) * [w, h]).astype(int)
        cv2.circle(image, (cu, cv_), 6, color, 2)
        if obj.facing_yaw is not None:
            tip = obj.box.center + 0.25 * np.array([math.cos(obj.facing_yaw),
                                                    math.sin(obj.facing_yaw), 0.0])
            uv, z = project(tip, T, K)
            if z[0] > 0:
                tu, tv = (uv[0] * scale).astype(int)
                cv2.arrowedLine(image, (cu, cv_), (int(tu), int(tv)), color, 2, tipLength=0.25)
        for view, face in obj.faces:
            if view == reference:
                fx0, fy0, fx1, fy1 = (np.array(face.box_px) * scale).astype(int)
                cv2.rectangle(image, (fx0, fy0), (fx1, fy1), (255, 255, 255), 2)
    write_rgb(path, image)


STAGE = register(Stage(
    name="detect",
    summary="Find the objects in 3D (labels, boxes, centres, faces): detections.json.",
    artifact=DetectionsArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact),
    main=main,
    run_fields=("instruction",),
))
