"""The open-vocabulary backends (OWL-ViT, OWLv2, Grounding DINO) on tiny randomly
initialised checkpoints the tests write: where a model loads from, boxes in the image's
pixels labelled with the queries, the thresholds, Grounding DINO's prompt tokens mapped
back to the queries, and a detect-stage run with each backend. The boxes of random
weights are noise: these check the plumbing, never the detections' quality."""

from __future__ import annotations

import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from photoagent.artifacts import DetectionsArtifact
from photoagent.config import load_config
from photoagent.errors import InputError
from photoagent.perception.open_vocabulary import (
    BACKENDS,
    grounding_prompt,
    make_detector,
    model_source,
    token_owners,
)
from photoagent.rundir import RunSpec, load_artifact, save_run_spec
from stages.registry import get_stage, run_stage
from tests.conftest import TINY_WORLD
from tests.open_vocabulary_tiny import TINY

QUERIES = ["teddy bear", "cup"]
H, W = 48, 80  # not square: OWLv2 pads to a square, and its boxes must come back unpadded


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("tiny")
    return {name: write(root / name) for name, write in TINY.items()}


@pytest.fixture(scope="module")
def rgb() -> np.ndarray:
    return np.random.default_rng(0).integers(0, 256, (H, W, 3), dtype=np.uint8)


def section(model: Path | str, threshold: float = 0.0, text_threshold: float = 0.0) -> dict:
    return {"model": str(model), "threshold": threshold, "text_threshold": text_threshold,
            "queries": []}


def test_a_model_is_a_local_directory_or_a_hub_id(tmp_path):
    key = "detect.owlv2.model"
    assert model_source("google/owlv2-base-patch16-ensemble", key) == (
        "google/owlv2-base-patch16-ensemble", False)
    with pytest.raises(InputError, match=f"{key}: .*none holds no config.json"):
        model_source(str(tmp_path / "none"), key)  # a path, not an id: never asked of the hub
    with pytest.raises(InputError, match="holds no config.json"):
        model_source(str(tmp_path), key)  # a directory, but no checkpoint in it
    (tmp_path / "config.json").write_text("{}")
    assert model_source(str(tmp_path), key) == (tmp_path, True)


@pytest.mark.parametrize("name", sorted(BACKENDS))
def test_observe_gives_boxes_in_the_image_labelled_with_the_queries(tiny, rgb, name):
    detector = make_detector(name, section(tiny[name]))
    observations = detector.observe(rgb, QUERIES, view=3)
    assert observations
    for o in observations:
        x0, y0, x1, y1 = o.box_px
        assert 0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H, o.box_px
        assert o.view == 3 and o.label in QUERIES and 0 <= o.score <= 1


@pytest.mark.parametrize("name", ["owlvit", "owlv2"])
def test_owl_boxes_are_in_the_views_pixels(tiny, rgb, name):
    """The tiny OWL models' box head is at its prior, each of the 4x4 patches' own box
    (centred on the patch's far corner, a patch wide), so the boxes are known: OWL-ViT
    stretches the view to its square input, OWLv2 pads it at the bottom to a W x W square
    (boxes in the padding are dropped, those across its edge clipped)."""
    every = make_detector(name, section(tiny[name], threshold=-1))  # even scores of 0
    found = sorted(o.box_px for o in every.observe(rgb, QUERIES, 0))
    height = H if name == "owlvit" else W
    rows = [(c - height / 8, min(H, c + height / 8))
            for c in height * np.arange(1, 5) / 4 if c - height / 8 < H]
    cols = [(c - W / 8, min(W, c + W / 8)) for c in W * np.arange(1, 5) / 4]
    expected = sorted((x0, y0, x1, y1) for y0, y1 in rows for x0, x1 in cols)
    assert len(found) == len(expected) and np.allclose(found, expected, atol=0.05)


@pytest.mark.parametrize("name,key", [("owlvit", "threshold"), ("owlv2", "threshold"),
                                      ("grounding_dino", "threshold"),
                                      ("grounding_dino", "text_threshold")])
def test_the_threshold_keeps_the_scores_above_it(tiny, rgb, name, key):
    everything = make_detector(name, section(tiny[name])).observe(rgb, QUERIES, 0)
    scores = sorted({o.score for o in everything})
    cut = scores[len(scores) // 2]  # a score itself: no float32 rounding at the cut
    kept = make_detector(name, section(tiny[name], **{key: cut})).observe(rgb, QUERIES, 0)
    assert kept == [o for o in everything if o.score > cut]
    assert 0 < len(kept) < len(everything)


def test_grounding_dino_boxes_are_those_of_transformers_post_processing(tiny, rgb):
    """The boxes, converted here from the model's normalised centre and size, are the ones
    transformers' own post-processing gives in the view's pixels (clipped to the view)."""
    import torch

    detector = make_detector("grounding_dino", section(tiny["grounding_dino"]))
    inputs = detector.processor(images=rgb, text=grounding_prompt(QUERIES)[0],
                                return_tensors="pt")
    with torch.inference_mode():
        outputs = detector.model(**inputs)
    theirs = detector.processor.post_process_grounded_object_detection(
        outputs, inputs.input_ids, threshold=0, text_threshold=0, target_sizes=[(H, W)])[0]
    theirs = np.clip(theirs["boxes"].numpy(), 0, [W, H, W, H])
    ours = detector.observe(rgb, QUERIES, 0)
    assert ours
    for o in ours:
        assert np.abs(theirs - o.box_px).max(axis=1).min() < 1e-3, o.box_px


def test_grounding_dino_maps_prompt_tokens_back_to_the_queries(tiny):
    from transformers import AutoTokenizer

    queries = ["Teddy bear", "cup", "st. bernard"]
    prompt, spans = grounding_prompt(queries)
    assert prompt == "teddy bear . cup . st bernard ."  # one full stop per phrase, lowercase
    tokenizer = AutoTokenizer.from_pretrained(tiny["grounding_dino"])
    encoding = tokenizer(prompt, return_offsets_mapping=True)
    owner = token_owners(encoding["offset_mapping"], spans)
    ids = np.array(encoding["input_ids"])
    for j, text in enumerate(["teddy bear", "cup", "st bernard"]):
        assert tokenizer.decode(ids[owner == j]) == text
    # What belongs to no query: [CLS], [SEP] and the separators.
    assert sorted(set(tokenizer.convert_ids_to_tokens(ids[owner == -1]))) == [
        ".", "[CLS]", "[SEP]"]


def test_a_checkpoint_of_another_family_is_refused(tiny):
    with pytest.raises(InputError, match="detect.owlvit.model: .* is not a owlvit checkpoint "
                                         r"\(its model_type is owlv2\)"):
        make_detector("owlvit", section(tiny["owlv2"]))


def test_auto_takes_the_first_open_vocabulary_backend_with_a_model():
    from stages.detect import _backend

    real = SimpleNamespace(source="folder:photos", truth=None)
    sim = SimpleNamespace(source="sim", truth="capture/truth/truth.json")

    def auto(*overrides: str) -> str:
        return _backend(load_config(cli_overrides=list(overrides))["detect"], real)

    assert auto() == "geometric"
    assert auto("detect.owlv2.model=google/owlv2-base-patch16-ensemble") == "owlv2"
    assert auto("detect.grounding_dino.model=models/gd") == "grounding_dino"
    assert auto("detect.grounding_dino.model=a/b", "detect.owlvit.model=c/d") == "owlvit"
    dc = load_config(cli_overrides=["detect.owlv2.model=a/b"])["detect"]
    assert _backend(dc, sim) == "learned"  # sim runs: the model, never the oracle unasked


def test_the_new_keys_are_declared():
    with pytest.raises(InputError, match="detect.backend"):
        load_config(cli_overrides=["detect.backend=owlv3"])
    with pytest.raises(InputError, match="detect.grounding_dino.text_threshold"):
        load_config(cli_overrides=["detect.grounding_dino.text_threshold=1.5"])
    with pytest.raises(InputError, match="detect.owlv2.threshold"):
        load_config(cli_overrides=["detect.owlv2.threshold=-0.1"])


@pytest.fixture(scope="module")
def captured(tmp_path_factory) -> Path:
    """teddy_lab captured (three views) and reconstructed (a tiny world), once."""
    run = tmp_path_factory.mktemp("captured") / "run"
    save_run_spec(run, RunSpec(scene="teddy_lab", instruction="Give the teddy a close-up."))
    config = load_config(cli_overrides=TINY_WORLD + ["capture.views=3"])
    for stage in ("capture", "reconstruct"):
        run_stage(get_stage(stage), run, config)
    return run


def detect_with(captured: Path, tmp_path: Path, name: str, model: Path,
                *overrides: str) -> Path:
    run = tmp_path / "run"
    shutil.copytree(captured, run)
    config = load_config(cli_overrides=TINY_WORLD + [
        "capture.views=3", f"detect.backend={name}", f"detect.{name}.model={model}",
        f"detect.{name}.threshold=0", *overrides])
    run_stage(get_stage("detect"), run, config)
    return run


@pytest.mark.parametrize("name", sorted(BACKENDS))
def test_the_detect_stage_records_the_backends_labels(captured, tiny, tmp_path, name):
    extra = ["detect.grounding_dino.text_threshold=0"] if name == "grounding_dino" else []
    art = load_artifact(detect_with(captured, tmp_path, name, tiny[name], *extra),
                        DetectionsArtifact)
    assert art.backend == name and not art.oracle
    sources = {o.model_extra["label_source"] for o in art.objects}
    assert sources <= {name, "geometric"}
    assert any(o.model_extra["label_source"] == name and o.label == "teddy bear"
               for o in art.objects)


@pytest.mark.parametrize("name,key", [("owlv2", "threshold"),
                                      ("grounding_dino", "text_threshold")])
def test_the_stage_passes_the_thresholds_on(captured, tiny, tmp_path, name, key):
    """At 1 nothing scores above the threshold, so the instruction's teddy is not found."""
    run = detect_with(captured, tmp_path, name, tiny[name], f"detect.{name}.{key}=1")
    art = load_artifact(run, DetectionsArtifact)
    assert art.model_extra["missing_nouns"] == ["teddy bear"]
    assert {o.label for o in art.objects} == {"object"}


def test_a_box_reaching_past_the_image_edge_still_lifts_its_pixels():
    from photoagent.geometry import Intrinsics, look_at
    from photoagent.perception.detect import Observation, View, from_boxes

    K = Intrinsics.from_fov(80, 60, 42.0)
    T = look_at(np.array([0.0, -1.0, 0.0]), np.zeros(3))
    view = View(np.zeros((60, 80, 3), np.uint8), np.full((60, 80), 1.0, np.float32), T)
    seen = Observation(view=0, label="cup", score=0.9, box_px=(-30.0, -20.0, 30.0, 40.0))
    objects = from_boxes([seen], {0: view}, K, [], "owlv2")
    assert len(objects) == 1 and len(objects[0].points) > 50


def test_auto_on_a_sim_run_asks_the_open_vocabulary_model_about_what_the_learned_missed(
        captured, tiny, tmp_path):
    """A noun outside the learned model's kinds: `auto` runs the learned model, then asks
    the configured open-vocabulary model about that noun alone; its objects join the
    learned ones, and detections.json says what was asked."""
    run = tmp_path / "run"
    shutil.copytree(captured, run)
    save_run_spec(run, RunSpec(scene="teddy_lab",
                               instruction="Photograph the lantern."))
    config = load_config(cli_overrides=TINY_WORLD + [
        "capture.views=3", "detect.backend=auto", f"detect.owlvit.model={tiny['owlvit']}",
        "detect.owlvit.threshold=0", "detect.search.views=0"])
    run_stage(get_stage("detect"), run, config)
    art = load_artifact(run, DetectionsArtifact)
    assert art.backend == "learned"
    asked = art.model_extra["open_vocabulary"]
    assert asked["backend"] == "owlvit" and asked["queries"] == ["lantern"]
    sources = {o.model_extra["label_source"] for o in art.objects}
    assert "learned" in sources
    assert asked["found"] == ["lantern"] and "owlvit" in sources
    assert all(o.label == "lantern" for o in art.objects
               if o.model_extra["label_source"] == "owlvit")
