"""detect: the objects of the scene in 3D (Sec. III-B's perceptual inputs Z).

Backends (`detect.backend`): `sim` reads the simulator's instance masks and labels
(capture/truth/instance, the equivalent of Isaac Sim's annotators) and the persons'
facings, an oracle that detections.json records as `oracle: true`; `learned` finds
the objects by the per-pixel labels of a segmenter trained on renders of the embedded
world (data/models/perception), fused over the views in 3D, and names each with a crop
classifier trained on the same renders; `owlvit`, `owlv2` and `grounding_dino` run an
open-vocabulary detector (transformers); `geometric` labels nothing and names the
capture-focus cluster after the instruction's subject noun (`label_source: assumed`).
`auto` picks learned for sim runs (the oracle `sim` only when named), else the first
open-vocabulary backend with a model configured, else geometric.
Every backend's objects are lifted with depth (the capture's, else the world model's
rendered depth), merged across views, and checked against the geometric clusters. Only
the `sim` backend reads capture/truth. Writes detections.json and overlay.png.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import CaptureArtifact, DetectionsArtifact, ReconstructArtifact
from photoagent.errors import InputError, NothingDetected
from photoagent.geometry import Intrinsics
from photoagent.rundir import StageInputs
from photoagent.views import capture_views, load_depth_views
from stages.registry import Stage, register

FOLDER = "detect"
# The perception model trained on renders of the embedded world (`make train-perception`).
LEARNED_MODEL = Path(__file__).resolve().parent.parent / "data" / "models" / "perception"


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> DetectionsArtifact:
    from photoagent.images import write_rgb
    from photoagent.perception import detect as d
    from photoagent.perception.overlay import draw_overlay
    from photoagent.reasoning.parsing import normalised, subject_in_own_words
    from photoagent.vocabulary import object_mentions, part_of_found, same_object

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
    nouns = [noun for _, _, noun in object_mentions(normalised(instruction))]
    own = subject_in_own_words(instruction)
    own_words = own[1] if own else None  # a subject outside the vocabulary, as written
    backend = _backend(dc, capture)
    if backend == "sim":
        observations = _sim_observations(capture, inputs, list(views), K)
        objects = d.from_masks(observations, views, K, discovery, dc["min_pixels"])
    elif backend == "learned":
        from photoagent.perception.crop_classifier import Classifier
        from photoagent.perception.fuse import from_segmentation
        from photoagent.perception.learned import Segmenter

        folder = _learned_model(dc["learned"]["model"])
        objects = from_segmentation(Segmenter.load(folder), Classifier.load(folder), views, K,
                                    discovery, focus,
                                    _in_world_units(dc["discovery"], world, distance),
                                    dc["min_pixels"], nouns)
    elif backend in ("owlvit", "owlv2", "grounding_dino"):
        from photoagent.perception.open_vocabulary import make_detector

        detector = make_detector(backend, dc[backend])
        queries = list(dict.fromkeys(nouns + ([own_words] if own_words else [])
                                     + list(dc[backend]["queries"])))
        if not queries:
            raise InputError(f"detect: the {backend} backend needs something to look for: "
                             f"an instruction naming an object, or detect.{backend}.queries")
        observations = [o for i, v in views.items() for o in detector.observe(v.rgb, queries, i)]
        objects = d.from_boxes(observations, views, K, discovery.clusters, backend)
        objects += d.from_clusters(discovery.clusters, objects)
    else:
        objects = d.from_clusters(discovery.clusters, [])
    if not objects:
        raise NothingDetected(
            f"detect: no objects found ({backend} backend; {len(discovery.planes)} planes "
            f"removed, {len(discovery.clusters)} clusters within {radius:.2f} m of the capture "
            "focus): is the subject in the captured views, and does the depth cover it?")
    d.mark_subject(objects, focus)
    subject = next(o for o in objects if o.likely_subject)
    if backend == "geometric":
        subject.label = nouns[0] if nouns else own_words or "subject"
        subject.source = "assumed"
    elif own_words and not any(same_object(o.label, own_words) for o in objects):
        # No detector could name it: the likely subject takes the user's words.
        subject.detector_label, subject.label = subject.label, own_words
        subject.source = "instruction"
    unseen: list[str] = []
    if backend != "geometric":
        labels = [o.label for o in objects]
        missing = [n for n in nouns if not any(same_object(label, n) for label in labels)]
        unseen = [n for n in missing if part_of_found(instruction, n, labels)]
        missing = [n for n in missing if n not in unseen]
        if missing:
            found = ", ".join(sorted(set(labels)))
            raise InputError(f"run.yaml: the instruction {instruction!r} names "
                             f"{', '.join(repr(m) for m in missing)}, but the {backend} "
                             f"backend found only: {found}")
    if dc["faces"]:
        from photoagent.perception.faces import detect_faces

        faces = [(i, f) for i, v in views.items() for f in detect_faces(v.rgb)]
        d.attach_faces(objects, faces, views, K)
    reference = cv.reference
    records = d.to_records(objects, cv.poses[reference], K)
    write_rgb(output_dir / "overlay.png", draw_overlay(views[reference].rgb, records, objects,
                                                      reference, cv.poses[reference], K))
    return DetectionsArtifact(
        view=reference, objects=records, backend=backend, oracle=backend == "sim",
        depth_source=depth_source,
        focus_world=[round(float(v), 4) for v in focus],
        planes=discovery.planes, clusters=len(discovery.clusters),
        instruction_nouns=nouns, unseen_nouns=unseen, overlay=f"{FOLDER}/overlay.png",
        intrinsics=K.to_json(),
    )


def _in_world_units(conf: dict[str, Any], world: ReconstructArtifact, distance: float
                    ) -> dict[str, Any]:
    """Discovery lengths are in metres; a world without metric scale (SfM, a folder of
    images) gets them scaled as if its cameras stood 1 m from the focus."""
    if world.metric:
        return conf
    lengths = ("voxel", "plane_distance", "cluster_eps")
    return {k: v * distance if k in lengths else v for k, v in conf.items()}


def _backend(dc: dict[str, Any], capture: CaptureArtifact) -> str:
    choice = dc["backend"]
    if choice == "auto":
        if capture.source == "sim":
            return "learned"  # never the oracle: the truth stays with the judge
        # The first open-vocabulary backend with a model configured.
        return next((b for b in ("owlvit", "owlv2", "grounding_dino") if dc[b]["model"]),
                    "geometric")
    if choice == "sim" and not capture.truth:
        raise InputError("config detect.backend is 'sim' but the capture is not simulated "
                         "(no capture/truth/)")
    return choice


def _learned_model(configured: str | None) -> Path:
    """The configured model folder, or the one trained for the embedded world."""
    return Path(configured).expanduser() if configured else LEARNED_MODEL


def _sim_observations(capture: CaptureArtifact, inputs: StageInputs, frames: list[int],
                      K: Intrinsics):
    """The sim annotator: instance masks and labels (never the true boxes)."""
    import cv2

    from photoagent.perception.detect import Observation

    truth = json.loads(inputs.file(capture.truth).read_text())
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


STAGE = register(Stage(
    name="detect",
    summary="Find the objects in 3D (labels, boxes, centres, faces): detections.json.",
    artifact=DetectionsArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact),
    main=main,
    run_fields=("instruction",),
))
