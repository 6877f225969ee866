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
from photoagent.errors import InputError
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
    instruction = pc["instruction"] or inputs.run_field("instruction")
    if not instruction:
        raise InputError(f"{inputs.run_dir / 'run.yaml'}: field 'instruction' is empty; give "
                         "--instruction TEXT or `photoagent init RUN --instruction TEXT`")
    views = capture_views(capture, world)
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
        result = plan(instruction, dataclasses.replace(scene, free_space=free_space),
                      composition)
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


STAGE = register(Stage(
    name="parse-intent",
    summary="The instruction to an anchor, constraints g and criteria: intent.json.",
    artifact=IntentArtifact,
    inputs=(CaptureArtifact, ReconstructArtifact, DetectionsArtifact),
    main=main,
    run_fields=("instruction",),
    config_sections=("lmm", "solve"),
    flags=(("--instruction", "parse-intent.instruction"),
           ("--reference", "parse-intent.reference"),
           ("--backend", "parse-intent.backend")),
))
