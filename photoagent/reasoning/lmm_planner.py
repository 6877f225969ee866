"""parse-intent through an LMM: the versioned chain-of-thought prompt of Sec. III-B with
Z (the camera and the detections) and the images attached, answered as `LMMIntent`."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from photoagent.errors import InputError
from photoagent.geometry import Intrinsics
from photoagent.reasoning.intent import LMMIntent, Plan
from photoagent.reasoning.lmm import LMM
from photoagent.reasoning.offline import PlannerScene

PROMPTS = Path(__file__).resolve().parent / "prompts"


def load_prompt(name: str) -> tuple[str, str, str]:
    """(system, user template, sha256 of both) of a prompt version, e.g. parse_intent.v1."""
    system_path, user_path = PROMPTS / f"{name}.md", PROMPTS / f"{name}.user.md"
    if not system_path.exists() or not user_path.exists():
        known = sorted(p.stem for p in PROMPTS.glob("*.md") if not p.stem.endswith(".user"))
        raise InputError(f"config parse-intent.prompt: no prompt {name!r} in {PROMPTS} "
                         f"(known: {', '.join(known)})")
    system, user = system_path.read_text(), user_path.read_text()
    return system, user, hashlib.sha256((system + user).encode()).hexdigest()


def scene_json(scene: PlannerScene) -> str:
    K: Intrinsics = scene.K
    objects = [{"id": o.id, "label": o.label, "center_uv": o.center_uv,
                "bbox_xyxy": o.bbox_xyxy, "center_world": o.center_world,
                "extent_m": o.extent, "facing_yaw_deg": o.facing_yaw_deg,
                "in_first_view": o.in_reference_view}
               for o in scene.objects]
    return json.dumps({"intrinsics": K.to_json(), "objects": objects}, indent=1)


def plan_with_lmm(lmm: LMM, prompt: str, instruction: str, scene: PlannerScene,
                  first_view_png: bytes, reference_png: bytes | None
                  ) -> tuple[Plan, dict[str, Any]]:
    system, user, digest = load_prompt(prompt)
    note = (" Image 2 is a reference photo: compose the new photo like it (where its "
            "subject sits, how large it is)." if reference_png is not None else "")
    text = user.format(instruction=instruction, scene=scene_json(scene), reference_note=note)
    by_id = {o.id: o for o in scene.objects}

    def check(answer: LMMIntent) -> None:
        named = [answer.anchor] + [p.object for p in answer.criteria.placements]
        unknown = [i for i in named if i not in by_id]
        if unknown:
            raise ValueError(f"unknown object ids {unknown}; the ids are {sorted(by_id)}")

    images = [first_view_png] + ([reference_png] if reference_png is not None else [])
    answer, summary = lmm.ask("parse-intent", system, text, images, LMMIntent, check)
    anchor = by_id[answer.anchor]
    plan = Plan(anchor=anchor.id, anchor_point_world=anchor.center_world,
                anchor_facing_yaw_deg=anchor.facing_yaw_deg, g=answer.g,
                criteria=answer.criteria, reasoning=answer.reasoning)
    return plan, {**summary, "prompt": prompt, "prompt_sha256": digest}
