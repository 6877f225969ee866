"""detect: the objects of the scene in 3D (Sec. III-B's perceptual inputs Z).

Backends (`detect.backend`): `sim` reads the simulator's instance masks and labels
(capture/truth/instance, the equivalent of Isaac Sim's annotators) and the persons'
facings, an oracle that detections.json records as `oracle: true`; `learned` finds
the objects by the per-pixel labels of a segmenter trained on renders of the embedded
world (data/models/perception), fused over the views in 3D, and names each with a crop
classifier trained on the same renders; `owlvit`, `owlv2` and `grounding_dino` run an
open-vocabulary detector (transformers); `geometric` labels nothing and names the
capture-focus cluster after the instruction's subject noun (`label_source: assumed`).
`auto` picks learned for sim runs (the oracle `sim` only when named), and asks the first
open-vocabulary backend with a model configured about the nouns of the instruction the
learned model did not find (`open_vocabulary` in detections.json); for other captures it
picks that backend, else geometric.
Every backend's objects are lifted with depth (the capture's, else the world model's
rendered depth), merged across views, and checked against the geometric clusters; a
detection only one of the views that saw it names so, or an unsure one inside a larger
one (not a thing that holds things), is dropped (`dropped`). A label scored below
`detect.confident_score` is reported unsure. When the instruction names something not
found, found unsure or mostly unseen, `search` lists the views to look again from
(photoagent/world/search.py), which `photoagent run` takes (capture --more, at most
detect.search.views); parse-intent stops when a named thing is still missing. Only the
`sim` backend reads capture/truth. Writes detections.json and overlay.png.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Callable, Iterator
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
    dropped: list[dict[str, Any]] = []  # what no object of its own explains (learned, boxes)
    open_vocabulary = None  # what the auto backend asked a second, open-vocabulary model
    if backend == "sim":
        observations = _sim_observations(capture, inputs, list(views), K)
        objects = d.from_masks(observations, views, K, discovery, dc["min_pixels"])
    elif backend == "learned":
        from photoagent.perception.crop_classifier import Classifier
        from photoagent.perception.fuse import from_segmentation
        from photoagent.perception.learned import Segmenter

        folder = _learned_model(dc["learned"]["model"])
        classifier = Classifier.load(folder)
        objects = from_segmentation(Segmenter.load(folder), classifier, views, K,
                                    discovery, focus,
                                    _in_world_units(dc["discovery"], world, distance),
                                    dc["min_pixels"], nouns)
        dropped = d.without_phantoms(objects, classifier.holders, dc["confident_score"])
        # What the user names and the learned model did not find (a noun outside its
        # kinds, or missed): an open-vocabulary model, where one is configured, is asked.
        asked = [n for n in dict.fromkeys(nouns + ([own_words] if own_words else []))
                 if not any(same_object(o.label, n) for o in objects)]
        second = _open_vocabulary_backend(dc) if dc["backend"] == "auto" else None
        if asked and second:
            found, more_dropped = _open_vocabulary(second, dc, views, K, discovery, asked)
            objects += found
            dropped += more_dropped
            open_vocabulary = {"backend": second, "queries": asked,
                               "found": sorted({o.label for o in found})}
    elif backend in ("owlvit", "owlv2", "grounding_dino"):
        queries = list(dict.fromkeys(nouns + ([own_words] if own_words else [])
                                     + list(dc[backend]["queries"])))
        objects, dropped = _open_vocabulary(backend, dc, views, K, discovery, queries)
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
    missing: list[str] = []
    if backend != "geometric":
        labels = [o.label for o in objects]
        missing = list(dict.fromkeys(n for n in nouns
                                     if not any(same_object(label, n) for label in labels)))
        unseen = [n for n in missing if part_of_found(instruction, n, labels)]
        missing = [n for n in missing if n not in unseen]
    if dc["faces"]:
        from photoagent.perception.faces import detect_faces

        faces = [(i, f) for i, v in views.items() for f in detect_faces(v.rgb)]
        d.attach_faces(objects, faces, views, K)
    search = {"needed": False}
    if backend != "geometric":
        search = _search(conf, inputs, capture, world, cv, views, K, discovery, focus,
                         radius, objects, [n for n in nouns if n not in unseen], missing)
    reference = cv.reference
    records = d.to_records(objects, cv.poses[reference], K, dc["confident_score"])
    write_rgb(output_dir / "overlay.png", draw_overlay(views[reference].rgb, records, objects,
                                                      reference, cv.poses[reference], K))
    return DetectionsArtifact(
        view=reference, objects=records, backend=backend, oracle=backend == "sim",
        depth_source=depth_source,
        focus_world=[round(float(v), 4) for v in focus],
        planes=discovery.planes, clusters=len(discovery.clusters),
        instruction_nouns=nouns, unseen_nouns=unseen, missing_nouns=missing, search=search,
        dropped=dropped, open_vocabulary=open_vocabulary,
        overlay=f"{FOLDER}/overlay.png",
        intrinsics=K.to_json(),
    )


def _search(conf: dict[str, Any], inputs: StageInputs, capture: CaptureArtifact,
            world: ReconstructArtifact, cv: Any, views: dict[int, Any], K: Intrinsics,
            discovery: Any, focus: np.ndarray, radius: float, objects: list[Any],
            nouns: list[str], missing: list[str]) -> dict[str, Any]:
    """detections.json's `search`: whether to look again for what the instruction names
    (`missing`: not found; or found with a score below detect.confident_score, or with
    less than detect.search.min_seen_share of its box's surface seen), and where:
    photoagent/world/search.py's views, at most what is left of detect.search.views
    after the views taken to search already (capture.json `more`), each one the sim arm
    can take (photoagent/robots/feasibility.py; another driver checks its own at
    `capture --more`)."""
    from photoagent.perception.fuse import support_height
    from photoagent.vocabulary import same_object
    from photoagent.world import search as s
    from photoagent.world.coverage import DepthView, small_camera

    sc = conf["detect"]["search"]
    confident = conf["detect"]["confident_score"]
    seen = [DepthView(v.T_world_cam, v.K or K, v.depth) for v in views.values()]
    reasons = [{"noun": n, "why": "not found"} for n in missing]
    targets, have, need = [], [], []
    if missing:
        scale = 1.0 if world.metric else cv.distance_to(focus)
        points = s.unseen_support(seen, focus, radius, support_height(discovery, views, K, focus),
                                  scale, radius / sc["grid"])
        targets.append(points)
        have.append(np.zeros(len(points), int))
        need.append(np.ones(len(points), int))
    for noun in nouns:
        named = [o for o in objects if same_object(o.label, noun)]
        if not named:
            continue
        best = max(named, key=lambda o: o.score)
        share = s.seen_share(seen, best.box.center, best.box.extent)
        why = (f"found unsure (score {best.score:.2f} < {confident})"
               if best.score < confident else
               f"mostly unseen ({share:.0%} of its surface < {sc['min_seen_share']:.0%})"
               if share < sc["min_seen_share"] else None)
        if why:
            reasons.append({"noun": noun, "why": why})
            points = s.box_surface(best.box.center, best.box.extent)
            targets.append(points)
            have.append(s.observed(seen, points))
            need.append(np.full(len(points), 2))
    if not reasons:
        return {"needed": False}
    looked = sum(len(m["taken"]) for m in capture.model_extra.get("more") or []
                 if m.get("reason") == "search")
    budget = max(sc["views"] - looked, 0)
    chosen = []
    if budget and targets:
        from photoagent.world.model import WorldModel

        with _sim_feasibility(conf, inputs, capture, world) as allowed:
            chosen = s.search_views(WorldModel.load(inputs, world), small_camera(K, sc["width"]),
                                    focus, np.concatenate(targets), np.concatenate(have),
                                    np.concatenate(need), [cv.poses[i] for i in cv.registered],
                                    budget, allowed)
    what = "; ".join(f"the {r['noun']}: {r['why']}" for r in reasons)
    return {"needed": True, "reasons": reasons, "looked": looked,
            "budget": sc["views"],
            "next_best_views": [v.to_json() for v in chosen],
            "statement": f"{what}; {len(chosen)} views to look again"
                         + (f" (after {looked} taken to search)" if looked else "")}


@contextlib.contextmanager
def _sim_feasibility(conf: dict[str, Any], inputs: StageInputs, capture: CaptureArtifact,
                     world: ReconstructArtifact) -> Iterator[Callable[[np.ndarray], bool] | None]:
    """`allowed(T_world_cam)`: whether the sim arm can take a view (its pose; the path is
    planned when it is taken), or None when no sim arm takes the views."""
    from photoagent.robots import driver_name, open_robot
    from photoagent.robots.feasibility import Feasibility
    from photoagent.views import sim_arm_start
    from photoagent.world.gaussians import read_points

    sim_start = sim_arm_start(capture, inputs.run_dir)
    name = driver_name(conf["execute"]["driver"], sim_start is not None, "execute.driver",
                       handheld=True)
    if name != "sim":
        yield None
        return
    points_file = inputs.file(world.points)
    with open_robot(name, conf, sim_start, points_file, inputs.cache) as robot:
        feasibility = Feasibility.from_config(robot, conf, read_points(points_file),
                                              str(points_file))
        yield lambda T: feasibility.target(T).ok


def _in_world_units(conf: dict[str, Any], world: ReconstructArtifact, distance: float
                    ) -> dict[str, Any]:
    """Discovery lengths are in metres; a world without metric scale (SfM, a folder of
    images) gets them scaled as if its cameras stood 1 m from the focus."""
    if world.metric:
        return conf
    lengths = ("voxel", "plane_distance", "cluster_eps")
    return {k: v * distance if k in lengths else v for k, v in conf.items()}


def _open_vocabulary(backend: str, dc: dict[str, Any], views: dict[int, Any], K: Intrinsics,
                     discovery: Any, queries: list[str]) -> tuple[list[Any], list[dict]]:
    """The objects an open-vocabulary detector (config detect.<backend>; `dc`: the
    detect section) finds for `queries` in every view, lifted and merged, and what was
    dropped (d.without_phantoms)."""
    from photoagent.perception import detect as d
    from photoagent.perception.open_vocabulary import make_detector

    detector = make_detector(backend, dc[backend])
    if not queries:
        raise InputError(f"detect: the {backend} backend needs something to look for: "
                         f"an instruction naming an object, or detect.{backend}.queries")
    observations = [o for i, v in views.items() for o in detector.observe(v.rgb, queries, i)]
    objects = d.from_boxes(observations, views, K, discovery.clusters, backend)
    return objects, d.without_phantoms(objects, None, dc["confident_score"])


def _open_vocabulary_backend(dc: dict[str, Any]) -> str | None:
    """The first open-vocabulary backend with a model configured, if any."""
    return next((b for b in ("owlvit", "owlv2", "grounding_dino") if dc[b]["model"]), None)


def _backend(dc: dict[str, Any], capture: CaptureArtifact) -> str:
    choice = dc["backend"]
    if choice == "auto":
        if capture.source == "sim":
            return "learned"  # never the oracle: the truth stays with the judge
        return _open_vocabulary_backend(dc) or "geometric"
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
    config_sections=("camera", "robot", "arm", "execute"),
))
