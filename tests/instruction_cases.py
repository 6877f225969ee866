"""Instructions (none of them the paper's) with the checks the ground truth must pass,
shared by tests/test_solve.py and tests/benchmarks/bench_intent.py."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from photoagent.artifacts import CaptureArtifact, IntentArtifact, SolveArtifact
from photoagent.config import load_config
from photoagent.errors import PhotoAgentError
from photoagent.geometry import Intrinsics
from photoagent.rundir import load_artifact
from photoagent.sim.evaluate import evaluate_pose
from photoagent.sim.scene import load_scene
from stages.registry import get_stage, run_stage

# (scene, instruction, checks); none of these instructions is the paper's. A check is
# (kind, label[, region]) on the ground-truth metrics of the solved pose.
CASES: list[tuple[str, str, list[tuple[str, ...]]]] = [
    ("teddy_lab", "Give the teddy a tight close-up.", [("close-up", "teddy bear")]),
    ("teddy_lab", "Photograph the teddy from behind.", [("behind", "teddy bear")]),
    ("teddy_lab", "Show the teddy bear's left side at eye level.", [("side", "teddy bear")]),
    ("teddy_lab", "A top-down shot of the mug.", [("top-down", "mug")]),
    ("teddy_lab", "Put the duck in the upper-left corner.",
     [("region", "duck", "upper-left quadrant")]),
    ("teddy_lab", "The teddy bear from the front, centred.",
     [("front", "teddy bear"), ("center", "teddy bear")]),
    ("cup_can", "Centre the mug.", [("center", "cup")]),
    ("cup_can", "Put the duck in the left third.", [("region", "duck", "left third")]),
    ("cup_can", "Frame the book from directly overhead.", [("top-down", "book")]),
    ("cup_can", "Keep the mug in the middle and put the duck in the lower-left quadrant.",
     [("center", "cup"), ("region", "duck", "lower-left quadrant")]),
    ("banana", "Place the banana in the lower-right quadrant.",
     [("region", "banana", "lower-right quadrant")]),
    ("banana", "A close-up of the banana.", [("close-up", "banana")]),
    ("truck_warehouse", "A side view of the truck.", [("side", "truck")]),
    ("girl_portrait", "Photograph her in profile.", [("side", "person")]),
    ("girl_portrait", "A headshot of the woman, from the front.",
     [("front", "person"), ("close-up", "person")]),
    ("cabin", "Shoot the pail from above.", [("top-down", "bucket")]),
    ("robodog_factory", "Show the quadruped from its right side.", [("side", "robot dog")]),
    ("robodog_factory", "Centre the robot dog in the frame.", [("center", "robot dog")]),
    ("robodog_factory", "The robot dog from behind.", [("behind", "robot dog")]),
    # one of the two dolls would be ambiguous: the judge's "doll" is the scene's first
    ("dolls_confrontation", "A close-up of the block.", [("close-up", "block")]),
    ("man_whiteboard", "Frame the man from the front.", [("front", "person")]),
    ("girl_library", "Put the woman in the left third.", [("region", "person", "left third")]),
    ("truck_warehouse", "A view of the truck from its right side.", [("side", "truck")]),
    ("cabin", "Show the whole robot vacuum.", [("full", "cleaning robot")]),
]


def solve_case(source: Path, run: Path, instruction: str) -> dict[str, Any]:
    """parse-intent and solve for one instruction on a copy of a detected run; the truth
    metrics of the solved pose and of the reference view, or {"error"} when a stage
    stopped (a named object not detected, no reachable pose), as a user's run stops."""
    shutil.copytree(source, run, ignore=shutil.ignore_patterns("parse-intent", "solve"))
    config = load_config(cli_overrides=[f"parse-intent.instruction={json.dumps(instruction)}"])
    try:
        run_stage(get_stage("parse-intent"), run, config)
        run_stage(get_stage("solve"), run, config)
    except PhotoAgentError as e:
        return {"error": str(e)}
    capture = load_artifact(run, CaptureArtifact)
    solved = load_artifact(run, SolveArtifact)
    K = Intrinsics.from_json(capture.intrinsics.model_dump())
    reference = np.array(capture.frames[capture.reference_view].T_world_cam)
    scene = load_scene(capture.scene, capture.seed)
    intent = load_artifact(run, IntentArtifact)
    return {"solved": evaluate_pose(scene, np.array(solved.T_star), K, reference),
            "reference": evaluate_pose(scene, reference, K, reference),
            "reachability": solved.model_extra["reachability"],
            "seconds": {"parse-intent": intent.seconds, "solve": solved.seconds},
            "T_star": solved.T_star}
