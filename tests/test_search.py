"""Looking again for what the instruction names (issue 42): what the capture observed,
the detections that are no object of their own, and the search a run makes for a named
thing no capture view showed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from photoagent.artifacts import CaptureArtifact, DetectionsArtifact
from photoagent.geometry import Intrinsics, backproject, look_at
from photoagent.perception.detect import Object3D, without_phantoms
from photoagent.perception.lift import robust_box
from photoagent.rundir import load_artifact
from photoagent.world.coverage import DepthView
from photoagent.world.search import box_surface, observed
from tests.conftest import TINY_WORLD

K = Intrinsics.from_fov(64, 48, 60.0)


def test_a_point_is_observed_in_front_of_or_on_what_a_view_saw_not_behind_it():
    """A view that saw a wall 2 m away observed the space before it and the wall; what
    lies behind the wall, outside its frame, or where it measured no depth, it did not."""
    T = look_at(np.zeros(3), np.array([0.0, 2.0, 0.0]))
    depth = np.full((K.height, K.width), 2.0, np.float32)
    depth[:, :8] = 0  # no depth on the left edge
    view = DepthView(T, K, depth)
    ahead = T[:3, 2]
    points = np.array([1.0 * ahead, 2.0 * ahead, 3.0 * ahead, -1.0 * ahead])
    assert observed([view], points).tolist() == [1, 1, 0, 0]
    edge = backproject(np.array([[2.5, K.height / 2]]), np.array([1.0]), T, K)  # column 2
    assert observed([view], edge).tolist() == [0]
    assert observed([view, view], points[:1]).tolist() == [2]


def _object(label: str, center: list[float], extent: list[float], views: list[int],
            score: float = 0.9, support: int | None = None) -> Object3D:
    rng = np.random.default_rng(0)
    points = np.array(center) + (rng.random((200, 3)) - 0.5) * np.array(extent)
    return Object3D(label, score, "learned", points, robust_box(points, trim=0.0), views,
                    support=support)


def test_detections_contradicted_or_unsure_inside_another_are_no_objects_of_their_own():
    """A banana that one of the four views that saw it names so is dropped; an unsure can
    inside the teddy bear's box is merged into it (a part of it); the debris inside a
    tray stays (a tray holds things), and so do a confident book inside a person (held),
    and a shelf only one view saw (nothing contradicts it)."""
    teddy = _object("teddy bear", [0, 0, 0.15], [0.2, 0.24, 0.3], [0, 1, 2], support=3)
    chest = _object("can", [0.02, 0, 0.18], [0.06, 0.06, 0.08], [1, 2, 3], 0.4, support=2)
    tray = _object("tray", [0.5, 0, 0.03], [0.3, 0.3, 0.06], [0, 1], support=2)
    debris = _object("debris", [0.5, 0, 0.02], [0.1, 0.1, 0.02], [0, 1], 0.3, support=2)
    person = _object("person", [1.0, 1.0, 0.8], [0.5, 0.5, 1.6], [0, 1, 2], support=3)
    book = _object("book", [1.0, 0.9, 0.9], [0.2, 0.15, 0.04], [0, 1], 0.85, support=2)
    shelf = _object("shelf", [0.0, 1.0, 0.8], [1.0, 0.4, 1.6], [2], 0.55, support=1)
    banana = _object("banana", [-1.0, 0.5, 0.1], [0.2, 0.1, 0.05], [0, 1, 2, 3], support=1)
    objects = [teddy, chest, tray, debris, person, book, shelf, banana]
    dropped = without_phantoms(objects, frozenset({"tray", "box"}), 0.5)
    assert [o.label for o in objects] == ["teddy bear", "tray", "debris", "person", "book",
                                          "shelf"]
    assert {d["label"]: d["why"] for d in dropped} == {
        "banana": "named so by 1 of the 4 views that saw it",
        "can": "inside the teddy bear's box: a part of it"}
    assert teddy.views == [0, 1, 2, 3] and len(teddy.points) == 400
    boxes = [teddy, _object("can", [0.02, 0, 0.18], [0.06, 0.06, 0.08], [1, 2], 0.4)]
    assert without_phantoms(boxes, None, 0.5) == [] and len(boxes) == 2  # no holders known


def test_box_surface_covers_the_top_and_sides_not_the_bottom():
    points = box_surface(np.array([0.0, 0.0, 0.5]), np.array([0.2, 0.4, 1.0]), per_side=4)
    assert len(points) == 5 * 16
    assert points[:, 2].min() > 0.0 and points[:, 2].max() == pytest.approx(1.0)
    assert np.abs(points[:, 0]).max() == pytest.approx(0.1)
    assert np.abs(points[:, 1]).max() == pytest.approx(0.2)


@pytest.mark.slow
def test_a_run_looks_again_for_a_named_thing_no_capture_view_showed(tmp_path):
    """PhotoBench's mission 4 asks for a cup that stands outside every capture view:
    detect does not find it and says where to look; `photoagent run` takes those views
    (capture --more, at most detect.search.views, each a step), rebuilds the world
    model and detects again, and finds the cup where the truth has it."""
    from typer.testing import CliRunner

    from photoagent.bench.missions import draw_mission, load_suite, write_mission
    from stages.cli import app

    mission = draw_mission(load_suite(), 4)
    scene = write_mission(mission, tmp_path / "missions")
    run = tmp_path / "run"
    overrides = [arg for o in TINY_WORLD for arg in ("-o", o)]
    result = CliRunner().invoke(app, ["run", str(run), "--scene", str(scene), "--until",
                                      "detect", *overrides])
    assert result.exit_code == 0, result.output
    capture = load_artifact(run, CaptureArtifact)
    more = capture.model_extra["more"]
    assert more and all(m["reason"] == "search" and m["from"] == DetectionsArtifact.FILE
                        for m in more)
    assert 1 <= sum(len(m["taken"]) for m in more) <= 4
    detections = load_artifact(run, DetectionsArtifact)
    assert detections.model_extra["missing_nouns"] == []
    truth = json.loads(Path(run / capture.truth).read_text())
    cup = next(o for o in truth["objects"] if o["label"] == "cup")
    found = next(o for o in detections.objects if o.label == "cup")
    assert np.linalg.norm(np.subtract(found.center_world, cup["center"])) < 0.05
