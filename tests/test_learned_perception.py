"""The learned perception of the embedded world: its training data are random layouts of
the object library (never a scene file), the shipped model loads and fits the size
budget, a cluster is seen only where nothing hides it, and on scene files the model
names the objects a photo instruction talks about."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from photoagent.artifacts import DetectionsArtifact
from photoagent.config import load_config
from photoagent.geometry import Intrinsics, facing_from_relative, facing_relative, look_at
from photoagent.perception.classify import cluster_mask
from photoagent.perception.detect import View
from photoagent.perception.geometric import Cluster
from photoagent.perception.learned import Classifier
from photoagent.perception.lift import Box3D
from photoagent.rundir import load_artifact
from photoagent.sim.scene import load_scene, scene_names
from photoagent.sim.synthetic import FACING_KINDS, KIND_NAMES, LIBRARY, random_layout, samples
from photoagent.training import train
from photoagent.vocabulary import same_object
from stages.registry import get_stage, run_stage
from tests.conftest import TINY_WORLD

MODEL = Path(__file__).resolve().parent.parent / "data" / "models" / "perception"


def test_layouts_are_drawn_from_the_library_and_repeat_with_their_seed():
    a = random_layout(np.random.default_rng([0, 7]), 7)
    b = random_layout(np.random.default_rng([0, 7]), 7)
    assert a == b and a.name == "synthetic-00007"
    kinds = {k.name for k in LIBRARY}
    drawn = [random_layout(np.random.default_rng([0, i]), i) for i in range(40)]
    labels = {o.label for s in drawn for o in s.objects}
    assert labels <= kinds and len(labels) > 0.8 * len(kinds)
    assert any(k.distractor and k.name in labels for k in LIBRARY)
    scene_labels = {o.label for n in scene_names() for o in load_scene(n).objects}
    assert {k.name for k in LIBRARY if k.distractor}.isdisjoint(scene_labels)


def test_samples_carry_a_crop_its_mask_and_a_facing_only_for_kinds_with_a_front():
    rng = np.random.default_rng(3)
    found = list(samples(random_layout(rng, 0), Intrinsics.from_fov(160, 120, 42.0), 2, rng))
    assert found
    for s in found:
        assert s.rgb.shape == (64, 64, 3) and s.mask.shape == (64, 64) and s.mask.any()
        assert (s.facing_rel is not None) == (s.label in FACING_KINDS)
        assert s.facing_rel is None or -math.pi <= s.facing_rel < math.pi


def test_a_facing_relative_to_the_camera_turns_back_into_the_world_facing():
    T = look_at(np.array([1.0, 2.0, 1.0]), np.array([0.2, 0.1, 0.5]))
    for yaw in np.linspace(-3, 3, 7):
        rel = facing_relative(yaw, np.array([0.2, 0.1, 0.5]), T)
        assert math.isclose(facing_from_relative(rel, np.array([0.2, 0.1, 0.5]), T), yaw,
                            abs_tol=1e-9)
    toward = math.atan2(2.0 - 0.1, 1.0 - 0.2)  # the object turned to the camera
    assert abs(facing_relative(toward, np.array([0.2, 0.1, 0.5]), T)) < 1e-9


def test_a_cluster_is_seen_only_where_nothing_hides_it():
    K = Intrinsics.from_fov(80, 60, 42.0)
    T = look_at(np.array([0.0, -2.0, 0.0]), np.zeros(3))
    grid = np.stack(np.meshgrid(np.linspace(-0.2, 0.2, 30), [0.0], np.linspace(-0.2, 0.2, 30)),
                    -1).reshape(-1, 3)
    cluster = Cluster(grid, Box3D(np.zeros(3), np.full(3, 0.4), 0.0, np.full(3, 0.4)))
    depth = np.full((60, 80), 2.0, np.float32)
    assert cluster_mask(cluster, View(np.zeros((60, 80, 3), np.uint8), depth, T), K).sum() > 50
    depth[:, :40] = 1.0  # something nearer covers the left half
    half = cluster_mask(cluster, View(np.zeros((60, 80, 3), np.uint8), depth, T), K)
    assert half[:, 45:].any() and not half[:, :38].any()


def test_training_writes_a_model_the_detector_loads(tmp_path):
    card = train(tmp_path / "model", seed=1, layouts=8, views=1, epochs=1,
                 image_size=(160, 120))
    assert card["data"]["scene_files_used"] == 0 and card["classes"] == list(KIND_NAMES)
    classifier = Classifier.load(tmp_path / "model")
    crops = np.zeros((2, 64, 64, 3), np.uint8)
    out = classifier.predict(crops, np.ones((2, 64, 64), bool), np.full((2, 3), 0.1))
    assert out.probabilities.shape == (2, len(KIND_NAMES)) and out.facing_rel.shape == (2,)
    assert np.allclose(out.probabilities.sum(1), 1, atol=1e-5)


def test_the_shipped_model_fits_its_budget_and_its_card_says_how_it_was_made():
    card = json.loads((MODEL / "model.json").read_text())
    assert (MODEL / "model.pt").stat().st_size < 20 * 2**20
    assert card["data"]["scene_files_used"] == 0 and card["seconds"]["total"] < 30 * 60
    assert card["held_out"]["label_accuracy"] > 0.85  # on layouts it never trained on


@pytest.mark.parametrize(("scene", "named"), [("teddy_lab", ("teddy bear", "can")),
                                              ("banana", ("banana",))])
def test_the_learned_backend_names_what_the_instruction_talks_about(scenes, tmp_path, scene,
                                                                   named):
    run = tmp_path / scene
    shutil.copytree(scenes[scene], run)
    config = load_config(cli_overrides=[*TINY_WORLD, "detect.backend=learned"])
    run_stage(get_stage("detect"), run, config, force=True)
    found = load_artifact(run, DetectionsArtifact)
    assert found.backend == "learned" and not found.oracle
    for noun in named:
        assert any(same_object(o.label, noun) for o in found.objects), (
            noun, [o.label for o in found.objects])


def test_the_pipeline_runs_to_execute_with_the_truth_moved_away(scenes, tmp_path):
    """Nothing of the agent reads capture/truth: with it gone, a backend that works from
    pixels (here the geometric one) detects and the arm takes the photo; the judge, given
    the truth back, finds the subject in it."""
    from typer.testing import CliRunner

    from stages.cli import app

    run = tmp_path / "cup_can"
    shutil.copytree(scenes["cup_can"], run)
    hidden = tmp_path / "truth-kept-by-the-judge"
    (run / "capture/truth").rename(hidden)
    overrides = [arg for o in [*TINY_WORLD, "detect.backend=geometric"] for arg in ("-o", o)]
    result = CliRunner().invoke(app, ["run", str(run), "--instruction",
                                      "Center the cup.", *overrides])
    assert result.exit_code == 0, result.output
    assert not (run / "capture/truth").exists()
    detections = load_artifact(run, DetectionsArtifact)
    assert not detections.oracle and detections.backend == "geometric"
    assert not any("truth" in key for key in detections.inputs)
    hidden.rename(run / "capture/truth")
    judged = CliRunner().invoke(app, ["eval", str(run), "--json"])
    assert judged.exit_code == 0, judged.output
    cup = json.loads(judged.output)["objects"]["cup"]
    assert cup["in_frame"] and abs(cup["center_uv"][0] - 0.5) < 0.15, cup

