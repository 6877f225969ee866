"""parse-intent: the instruction to an anchor, constraints g = (u*, v*, s, theta, phi) and
the critic's criteria (Sec. III-B). Backends (`parse-intent.backend`): `offline` (the
default: the photographer's vocabulary, photoagent/reasoning/offline.py), `openai` (any
OpenAI-compatible server, config `lmm`), `replay` (the LMM records of an earlier run).
`--instruction` overrides run.yaml's for this stage; `--reference IMAGE` composes like a
reference photo. Writes intent.json, and lmm/ with every model call."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from photoagent.artifacts import (
    CaptureArtifact,
    DetectionsArtifact,
    IntentArtifact,
    ReconstructArtifact,
)
from photoagent.errors import InputError, shorten
from photoagent.rundir import StageInputs
from stages.registry import Stage, register

FOLDER = "parse-intent"
BACKENDS = ("offline", "openai", "replay")


def main(conf: dict[str, Any], inputs: StageInputs, output_dir: Path) -> IntentArtifact:
    import cv2

    from photoagent.images import read_rgb, write_rgb
    from photoagent.perception.freespace import FreeSpace
    from photoagent.reasoning.offline import PlannerScene, plan
    from photoagent.reasoning.reference import measure_file
    from photoagent.views import capture_views, load_depth_views

    pc = conf["parse-intent"]
    if pc["backend"] not in BACKENDS:
        raise InputError(f"config parse-intent.backend: expected one of {', '.join(BACKENDS)}, "
                         f"got {pc['backend']!r}")
    capture = inputs.artifact(CaptureArtifact)
    world = inputs.artifact(ReconstructArtifact)
    detections = inputs.artifact(DetectionsArtifact)
    views = capture_views(capture, world)
    refinement = inputs.run_field("refine")
    if refinement:  # a follow-up: the earlier run's intent, changed
        return _refined(refinement, inputs, detections, views.poses[detections.view],
                        views.intrinsics)
    instruction = pc["instruction"] or inputs.run_field("instruction")
    if not instruction:
        raise InputError(f"{inputs.run_dir / 'run.yaml'}: field 'instruction' is empty; give "
                         "--instruction TEXT or `photoagent init RUN --instruction TEXT`")
    if not any(ch.isalnum() for ch in instruction):  # "!!!", ": {": no word to read
        raise InputError(f"the instruction {shorten(repr(instruction))} holds no word: say "
                         "what photo you want, e.g. 'Give the teddy bear a close-up shot.'")
    if not pc["instruction"]:  # detect looked for run.yaml's nouns
        _require_named(detections, instruction)
    supports = tuple(p.height for p in detections.planes if p.horizontal)
    scene = PlannerScene(detections.objects, views.intrinsics, views.poses[detections.view],
                         conf["solve"]["servo"], support_heights=supports)
    reference, composition, reference_png = None, None, None
    if pc["reference"]:
        path = Path(pc["reference"]).expanduser()
        composition = measure_file(path)
        write_rgb(output_dir / "reference.png", read_rgb(path))
        reference_png = (output_dir / "reference.png").read_bytes()
        reference = {"source": str(path), "image": f"{FOLDER}/reference.png",
                     "measured": {"center_uv": list(composition.center_uv),
                                  "fill": composition.fill,
                                  "horizon_tilt_deg": composition.horizon_tilt_deg}}
    lmm_summary = None
    if pc["backend"] == "offline":
        depth_views, depth_K, _ = load_depth_views(capture, world, views, inputs)
        free_space = FreeSpace([(v.T_world_cam, v.depth, v.K or depth_K)
                                for v in depth_views.values()])
        paraphraser = None
        if pc["paraphrase"]:
            from photoagent.reasoning.paraphrase import minilm

            paraphraser = minilm()
        result = plan(instruction, dataclasses.replace(scene, free_space=free_space),
                      composition, paraphraser)
    else:
        from photoagent.reasoning.lmm import LMM
        from photoagent.reasoning.lmm_planner import plan_with_lmm

        replay = None
        if pc["backend"] == "replay":
            replay = Path(pc["replay_from"] or inputs.run_dir / FOLDER / "lmm")
        lmm = LMM(conf["lmm"], output_dir / "lmm", replay)
        frame = capture.frames[detections.view]
        _, png = cv2.imencode(".png", cv2.cvtColor(read_rgb(inputs.file(frame.rgb)),
                                                    cv2.COLOR_RGB2BGR))
        result, lmm_summary = plan_with_lmm(lmm, pc["prompt"], instruction, scene,
                                            png.tobytes(), reference_png)
    return IntentArtifact(
        anchor=result.anchor, g=result.g, criteria=result.criteria.model_dump(),
        reasoning=result.reasoning.model_dump(),
        backend="openai" if pc["backend"] == "replay" else pc["backend"],
        instruction=instruction, anchor_point_world=result.anchor_point_world,
        anchor_facing_yaw_deg=result.anchor_facing_yaw_deg, group=result.group,
        notes=result.notes, unknown_words=result.unknown_words, reference=reference,
        lmm=lmm_summary,
    )


def _require_named(detections: DetectionsArtifact, instruction: str) -> None:
    """Stop when detect did not find a thing the instruction names (detections.json
    `missing_nouns`), after looking again where it could: no other object is framed in
    its place. The message says what was named, what was found and where it looked."""
    missing = detections.model_extra.get("missing_nouns") or []
    if not missing:
        return
    search = detections.model_extra.get("search") or {}
    found = ", ".join(sorted({o.label for o in detections.objects})) or "nothing"
    looked = search.get("looked", 0)
    views = search.get("next_best_views") or []
    where = (f"it looked again from {looked} more views (capture/capture.json `more`)"
             if looked else "it took no view to look again")
    if views:
        where += (f"; {len(views)} views to look from are in {DetectionsArtifact.FILE} "
                  "search.next_best_views (`photoagent capture RUN --more` takes them)")
    raise InputError(f"parse-intent: the instruction {instruction!r} names "
                     f"{', '.join(repr(m) for m in missing)}, but the {detections.backend} "
                     f"backend found only: {found}; {where}")


def _refined(words: str, inputs: StageInputs, detections: DetectionsArtifact,
             T_reference: Any, K: Any) -> IntentArtifact:
    """The previous run's intent (refine/previous.json) with the follow-up `words`
    applied to the pose its photo was taken from (photoagent/reasoning/refine.py)."""
    import json
    import math

    import numpy as np

    from photoagent.geometry import pose_to_spherical
    from photoagent.reasoning.refine import apply_refinement, read_refinement
    from photoagent.reasoning.solver import anchor_frame

    path = inputs.file(PREVIOUS)
    previous = json.loads(path.read_text())
    try:
        before = IntentArtifact.model_validate(previous["intent"])
        T_photo = np.array(previous["T_photo"], dtype=float)
    except (KeyError, ValueError) as e:
        raise InputError(f"{path}: not a refine record ({e}); make the run again with "
                         "`photoagent refine`") from None
    change = read_refinement(words)
    if change.empty:
        raise InputError(f"run.yaml: refine {words!r} asks for no change this planner "
                         "understands (closer, farther, from the left or right, lower, "
                         "higher, less space on a side, include an object)")
    facing = before.anchor_facing_yaw_deg
    frame = anchor_frame(np.array(before.anchor_point_world), None if facing is None
                         else math.radians(facing), T_reference)
    x = pose_to_spherical(T_photo, frame.point, frame.psi)
    g, criteria, group, notes, bounds = apply_refinement(
        change, x, frame, before.g, before.criteria, before.anchor, before.group,
        detections.objects, K)
    reasoning = (f"'{words}', relative to the photo of {previous['run']} "
                 f"(rho {x.rho:.3f}, theta {math.degrees(x.theta):.1f} deg, phi "
                 f"{math.degrees(x.phi):.1f} deg): " + "; ".join(change.why))
    return IntentArtifact(
        anchor=before.anchor, g=g, criteria=criteria, reasoning=reasoning, backend="refine",
        instruction=before.instruction, anchor_point_world=before.anchor_point_world,
        anchor_facing_yaw_deg=facing, group=group if len(group) > 1 else [], notes=notes,
        unknown_words=[], view_bounds=bounds.to_json(),
        refinement={"from": previous["run"], "words": words, "changes": change.why,
                    "chain": previous.get("chain", []) + [
                        {"run": previous["run"], "words": previous.get("words"),
                         "photo": previous.get("photo")}]})


PREVIOUS = "refine/previous.json"  # what `photoagent refine` keeps of the earlier run


def make_refined_run(run: Path, words: str, out: Path) -> Path:
    """`photoagent refine RUN WORDS --out OUT`: a new run from RUN's capture, world model
    and detections (copied), whose parse-intent applies `words` to RUN's intent relative
    to the pose RUN's photo was taken from: the arm's reached pose, else reflect's or
    solve's T*. OUT must not exist; RUN is not touched."""
    import json
    import shutil

    from photoagent.artifacts import ExecuteArtifact, ReflectArtifact, SolveArtifact
    from photoagent.rundir import load_artifact, load_run_spec, save_run_spec

    if not words.strip():
        raise InputError("refine: the follow-up is empty; say what to change, e.g. "
                         "'a bit closer' or 'more from the left'")
    if out.exists():
        raise InputError(f"{out}: exists; refine writes a new run (give another --out)")
    spec = load_run_spec(run)
    intent = load_artifact(run, IntentArtifact)
    pose, photo, source = None, None, ""
    for cls, pick in ((ExecuteArtifact, lambda a: (a.T_reached or a.T_target, a.photo)),
                      (ReflectArtifact, lambda a: (a.T_star, a.chosen.image)),
                      (SolveArtifact, lambda a: (a.T_star, a.model_extra.get("preview")))):
        if (run / cls.FILE).exists():
            pose, photo = pick(load_artifact(run, cls))
            source = cls.FILE
            if pose is not None:
                break
    if pose is None:
        raise InputError(f"{run}: no photo pose to refine from (no execute.json, reflect.json "
                         f"or solve.json); run `photoagent run {run}` first")
    earlier = (intent.model_extra.get("refinement") or {}).get("chain", [])
    out.mkdir(parents=True)
    try:
        for folder in ("capture", "reconstruct", "detect"):
            shutil.copytree(run / folder, out / folder)
        (out / "refine").mkdir()
        if photo and (run / photo).exists():
            shutil.copyfile(run / photo, out / "refine" / "previous.png")
        record = {"run": str(run), "words": spec.refine, "photo": photo,
                  "pose_source": source, "T_photo": pose, "chain": earlier,
                  "intent": json.loads((run / IntentArtifact.FILE).read_text())}
        (out / PREVIOUS).write_text(json.dumps(record, indent=1))
        save_run_spec(out, spec.model_copy(update={"refine": words}))
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)  # no half-made run left behind
        raise
    return out




STAGE = register(Stage(
    name="parse-intent",
    summary="The instruction to an anchor, constraints g and criteria: intent.json.",
    artifact=IntentArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact, DetectionsArtifact),
    main=main,
    run_fields=("instruction", "refine"),
    config_sections=("lmm", "solve"),
    flags=(("--instruction", "parse-intent.instruction"),
           ("--reference", "parse-intent.reference"),
           ("--backend", "parse-intent.backend")),
))
