"""The detect stage: 3D centres against the simulator's truth on every scene, facings,
the overlay, the geometric path on the real fox views, faces on a real photo, the
open-vocabulary backend's plumbing, and bad input."""

from __future__ import annotations

import itertools
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from photoagent.artifacts import DetectionsArtifact
from photoagent.config import load_config
from photoagent.errors import InputError, NothingDetected
from photoagent.geometry import Intrinsics, project
from photoagent.rundir import RunSpec, load_artifact, save_run_spec
from stages.registry import get_stage, run_stage
from tests.conftest import ORACLE, TINY_WORLD, detected_run

FOX = Path(__file__).resolve().parents[2] / "shared" / "data" / "fox"
def whole_in_some_view(obj: dict, capture: dict) -> bool:
    """Truth: whether the object's true box is entirely inside some captured view."""
    K = Intrinsics.from_json(capture["intrinsics"])
    corners = np.array([np.array(obj["center"]) + 0.5 * np.array(obj["extent"]) * s
                        for s in itertools.product((-1, 1), repeat=3)])
    for frame in capture["frames"]:
        uv, z = project(corners, np.array(frame["T_world_cam"]), K)
        if np.all(z > 0) and np.all((uv >= 0) & (uv <= [K.width, K.height])):
            return True
    return False


def test_contents_of_a_found_object_are_unseen_not_absent(scenes, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(scenes["robodog_factory"], run)
    save_run_spec(run, RunSpec(scene="robodog_factory", instruction="Carefully photograph "
                               "the contents of the box on the robotic dog."))
    run_stage(get_stage("detect"), run, load_config(cli_overrides=TINY_WORLD + ORACLE))
    found = load_artifact(run, DetectionsArtifact)
    assert found.model_extra["unseen_nouns"] == ["contents"]
    assert found.backend == "sim" and found.oracle  # the simulator labelled them: said so
    assert any(o.label == "box" for o in found.objects)


def test_labelled_centres_match_the_truth_on_every_scene(scenes):
    """Objects seen whole are within 5 cm of the true box centre and most within 3 cm
    (the rest are self-occluded: no view of the capture arc sees their backs); objects
    flagged truncated are indeed not whole in any view; persons get the simulator's
    facing."""
    errors, checked = [], 0
    for name, run in scenes.items():
        capture = json.loads((run / "capture/capture.json").read_text())
        truth = json.loads((run / "capture/truth/scene.json").read_text())
        found = load_artifact(run, DetectionsArtifact).objects
        for obj in truth["objects"]:
            mine = [d for d in found if d.label == obj["label"]]
            if not mine:
                continue  # hidden in every view (the box's contents, a book behind a shelf)
            d = min(mine, key=lambda d: np.linalg.norm(np.subtract(d.center_world,
                                                                   obj["center"])))
            if obj["facing_yaw_deg"] is not None:
                assert d.facing_yaw_deg == pytest.approx(obj["facing_yaw_deg"], abs=1e-6)
            if d.truncated:
                assert not whole_in_some_view(obj, capture), f"{name}: {obj['key']}"
                continue
            error = float(np.linalg.norm(np.subtract(d.center_world, obj["center"])))
            errors.append(error)
            checked += 1
            assert error < 0.05, f"{name}: {obj['key']} centre is {100 * error:.1f} cm off"
    assert checked >= 20
    assert np.mean(np.array(errors) < 0.03) >= 0.85


def test_the_subject_is_marked_and_the_overlay_is_written(scenes):
    import cv2

    for name in ("teddy_lab", "cup_can", "banana"):
        art = load_artifact(scenes[name], DetectionsArtifact)
        subject = next(o for o in art.objects if o.model_extra["likely_subject"])
        truth = json.loads((scenes[name] / "capture/truth/scene.json").read_text())
        assert subject.label == truth["subject"]
        assert art.objects[0] is subject  # ids list the likely subject first
        overlay = cv2.imread(str(scenes[name] / "detect/overlay.png"))
        assert overlay.shape[1] >= 640 and overlay.std() > 10


def test_an_absent_named_object_is_looked_for_then_refused(scenes, tmp_path):
    """detect records what it did not find and the views to look again from (each one
    the sim arm can take); parse-intent then stops, naming what was found and where it
    looked, and frames nothing else."""
    run = tmp_path / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    spec = RunSpec(scene="teddy_lab", instruction="Photograph the cat next to the teddy.")
    save_run_spec(run, spec)
    config = load_config(cli_overrides=TINY_WORLD + ORACLE)
    run_stage(get_stage("detect"), run, config)
    found = load_artifact(run, DetectionsArtifact)
    search = found.model_extra["search"]
    assert found.model_extra["missing_nouns"] == ["cat"]
    assert search["needed"] and search["reasons"] == [{"noun": "cat", "why": "not found"}]
    views = search["next_best_views"]
    assert 1 <= len(views) <= config["detect"]["search"]["views"]
    assert all(v["gain"] > 0 for v in views)
    with pytest.raises(InputError, match="names 'cat'.*found only: book, can, duck.*took no "
                                         "view to look again.*search.next_best_views"):
        run_stage(get_stage("parse-intent"), run, config)
    assert not (run / "parse-intent").exists()


def test_no_objects_found_is_a_clear_error(scenes, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(scenes["banana"], run)
    shutil.rmtree(run / "detect")
    config = load_config(cli_overrides=TINY_WORLD + [
        "detect.backend=geometric", "detect.discovery.focus_radius_fraction=0.001"])
    with pytest.raises(NothingDetected, match="no objects found .*geometric backend"):
        run_stage(get_stage("detect"), run, config)
    assert not (run / "detect").exists()


def test_owlvit_backend_loads_a_local_checkpoint_and_lifts_its_boxes(scenes, tmp_path):
    """The plumbing, with a randomly initialised tiny model: its boxes are noise, but
    they are asked for the instruction's nouns, lifted to 3D and recorded as owlvit."""
    from tests.owlvit_tiny import write_tiny_owlvit

    model = write_tiny_owlvit(tmp_path / "owlvit")
    run = tmp_path / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    save_run_spec(run, RunSpec(scene="teddy_lab", instruction="Give the teddy a close-up."))
    config = load_config(cli_overrides=TINY_WORLD + [
        "detect.backend=owlvit", f"detect.owlvit.model={model}", "detect.owlvit.threshold=0"])
    run_stage(get_stage("detect"), run, config)
    art = load_artifact(run, DetectionsArtifact)
    assert art.backend == "owlvit" and not art.oracle
    assert art.model_extra["instruction_nouns"] == ["teddy bear"]
    assert any(o.model_extra["label_source"] == "owlvit" and o.label == "teddy bear"
               for o in art.objects)


def test_a_missing_owlvit_checkpoint_names_the_directory(scenes, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(scenes["teddy_lab"], run)
    config = load_config(cli_overrides=TINY_WORLD + [
        "detect.backend=owlvit", f"detect.owlvit.model={tmp_path / 'none'}"])
    with pytest.raises(InputError, match="holds no config.json"):
        run_stage(get_stage("detect"), run, config)


def test_faces_on_a_real_photo():
    """scikit-image's astronaut: one frontal face, on her head, looking near the camera."""
    from skimage import data

    from photoagent.perception.faces import detect_faces

    faces = detect_faces(data.astronaut())
    assert len(faces) == 1 and faces[0].kind == "frontal"
    x0, y0, x1, y1 = faces[0].box_px
    assert 150 < (x0 + x1) / 2 < 300 and 50 < (y0 + y1) / 2 < 180
    assert abs(faces[0].yaw_deg) < 30


def test_facing_from_a_head_yaw_points_at_the_camera_when_frontal():
    import math

    from photoagent.geometry import look_at
    from photoagent.perception.faces import facing_yaw_world

    T = look_at(np.array([2.0, 0.0, 1.5]), np.array([0.0, 0.0, 1.5]))
    assert facing_yaw_world(0.0, T) == pytest.approx(0.0, abs=1e-9)  # toward +x, the camera
    # Turned toward the image's right: for a camera looking along -x, that is +y.
    assert facing_yaw_world(90.0, T) == pytest.approx(math.pi / 2, abs=1e-9)


@pytest.mark.skipif(not FOX.exists(), reason="../shared/data/fox is not in this checkout")
@pytest.mark.slow
def test_the_fox_is_found_as_the_subject_on_the_real_views(tmp_path):
    """No depth and no labels: the world model's rendered depth, geometric clusters, and
    the capture-focus cluster named after the instruction's noun (16 of the views)."""
    from photoagent.world.gaussians import read_vertices

    folder = tmp_path / "views"
    (folder / "images").mkdir(parents=True)
    transforms = json.loads((FOX / "transforms.json").read_text())
    frames = [f for f in transforms["frames"] if (FOX / f["file_path"]).exists()][::3][:16]
    for f in frames:
        shutil.copy(FOX / f["file_path"], folder / f["file_path"])
    (folder / "transforms.json").write_text(json.dumps({**transforms, "frames": frames}))
    art = detected_run(tmp_path / "fox", RunSpec(source=f"folder:{folder}",
                                                  instruction="A close-up of the fox."),
                       ["reconstruct.max_side=240", "reconstruct.iterations=150"])
    fox = art.objects[0]
    assert fox.label == "fox" and fox.model_extra["label_source"] == "assumed"
    assert art.model_extra["depth_source"] == "world model"
    points = read_vertices(tmp_path / "fox/reconstruct/points.ply")
    xyz = np.stack([points["x"], points["y"], points["z"]], axis=1)
    lo, hi = np.quantile(xyz, 0.05, axis=0), np.quantile(xyz, 0.95, axis=0)
    assert np.all((lo < fox.center_world) & (fox.center_world < hi))
    assert 0.3 < fox.center_uv[0] < 0.7 and 0.3 < fox.center_uv[1] < 0.7
