"""The reconstruct stage on a real sim capture, at a small size so it runs in seconds:
artifacts, held-out quality, determinism, the render tool and bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from photoagent.artifacts import CaptureArtifact, ReconstructArtifact
from photoagent.config import load_config
from photoagent.errors import InputError, StaleArtifact
from photoagent.images import read_rgb
from photoagent.rundir import load_artifact
from photoagent.world.gaussians import Gaussians, read_ply, write_ply
from photoagent.world.train import TrainingDiverged, View, train
from stages.cli import app
from stages.registry import get_stage, run_stage

runner = CliRunner()
FOX = Path(__file__).resolve().parents[2] / "shared" / "data" / "fox"
SMALL = ["reconstruct.max_side=160", "reconstruct.iterations=40",
         "reconstruct.densify.from=20", "reconstruct.densify.until=30",
         "reconstruct.densify.every=10"]


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("runs") / "t"
    # Exact colours: the held-out figure measures the model, not the sensor's exposure.
    assert runner.invoke(app, ["capture", str(run), "--scene", "teddy_lab",
                               "-o", "capture.sensor=ideal"]).exit_code == 0
    args = ["reconstruct", str(run)] + [a for o in SMALL for a in ("-o", o)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return run


def copy_capture(world: Path, run: Path) -> Path:
    """A new run directory holding a copy of `world`'s run.yaml and capture."""
    shutil.copytree(world / "capture", run / "capture")
    shutil.copy(world / "run.yaml", run / "run.yaml")
    return run


def capture_and_reconstruct(run: Path, source: str, overrides: list[str]
                            ) -> ReconstructArtifact:
    """A run from a capture source, captured and reconstructed with SMALL + overrides."""
    from photoagent.rundir import RunSpec, save_run_spec

    save_run_spec(run, RunSpec(source=source))
    config = load_config(cli_overrides=SMALL + overrides)
    run_stage(get_stage("capture"), run, config)
    run_stage(get_stage("reconstruct"), run, config)
    return load_artifact(run, ReconstructArtifact)


def test_reconstruct_writes_the_world_model_and_reports_the_held_out_view(world):
    art = load_artifact(world, ReconstructArtifact)
    gaussians, notes = read_ply(world / "reconstruct/gaussians.ply")
    assert art.num_gaussians == len(gaussians) > 1000 and notes == {}
    assert art.heldout.views == [0] and art.init == "rgbd-fusion"
    assert art.heldout.psnr > 22 and art.heldout.ssim > 0.8  # 40 iterations at 160x120
    # What the other views saw is rendered better than what only the held-out view sees.
    assert 0.8 < art.heldout.covisible < 1 and art.heldout.psnr_covisible > art.heldout.psnr
    assert read_rgb(world / "reconstruct/heldout.png").shape == (120, 320, 3)  # 160x120 twice
    points = (world / "reconstruct/points.ply").read_bytes()
    assert b"property uchar red" in points and art.model_extra["init_points"] > 1000
    assert art.model_extra["train"]["losses_every_10"][-1] < art.model_extra["train"][
        "losses_every_10"][0]


def test_training_is_deterministic_under_a_seed(world, tmp_path):
    first = (world / "reconstruct/gaussians.ply").read_bytes()
    config = load_config(cli_overrides=SMALL)
    assert run_stage(get_stage("reconstruct"), world, config, force=True)
    assert (world / "reconstruct/gaussians.ply").read_bytes() == first


def test_render_tool_draws_the_world_model(world, tmp_path):
    capture = load_artifact(world, CaptureArtifact)
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"T_star": capture.frames[0].T_world_cam}))
    out, depth = tmp_path / "view.png", tmp_path / "depth.png"
    result = runner.invoke(app, ["render", str(world), "--pose", str(pose), "--out", str(out),
                                 "--depth", str(depth)])
    assert result.exit_code == 0, result.output
    rendered = read_rgb(out).astype(float)
    captured = read_rgb(world / capture.frames[0].rgb).astype(float)
    assert rendered.shape == captured.shape and np.abs(rendered - captured).mean() < 20
    result = runner.invoke(app, ["render", str(world), "--spherical", "0.8,10,30", "--out",
                                 str(out)])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["render", str(world), "--out", str(out)])
    assert result.exit_code == 2 and "exactly one of --pose" in result.output


def test_too_few_views_are_refused_and_the_capture_left_intact(world, tmp_path):
    run = copy_capture(world, tmp_path / "two")
    path = run / "capture/capture.json"
    data = json.loads(path.read_text())
    data["frames"] = data["frames"][:2]
    path.write_text(json.dumps(data))
    before = path.read_bytes()
    with pytest.raises(InputError, match="2 views, need at least 3"):
        run_stage(get_stage("reconstruct"), run, load_config(cli_overrides=SMALL))
    assert path.read_bytes() == before and not (run / "reconstruct").exists()


@pytest.mark.skipif(not FOX.exists(), reason="../shared/data/fox is not in this checkout")
@pytest.mark.slow
def test_views_without_poses_get_them_from_sfm(tmp_path):
    """Ten fox views with their poses dropped: SfM registers them, in the normalised frame."""
    folder = tmp_path / "fox"
    (folder / "images").mkdir(parents=True)
    for name in sorted((FOX / "images").iterdir())[10:20]:
        shutil.copy(name, folder / "images" / name.name)
    art = capture_and_reconstruct(tmp_path / "run", f"folder:{folder}",
                                  ["reconstruct.max_side=240"])
    extra = art.model_extra
    assert art.init == "sfm" and extra["registered_views"] == 10
    assert extra["reprojection_error_px"] < 1.0 and "normalised" in extra["scale"]
    poses = [np.array(T) for T in art.estimated_poses.values()]
    distances = [np.linalg.norm(T[:3, 3]) for T in poses]
    assert len(poses) == 10 and abs(np.median(distances) - 1.0) < 0.2
    assert np.mean([-T[2, 1] for T in poses]) > 0.9  # cameras upright: z is up


@pytest.mark.skipif(not FOX.exists(), reason="../shared/data/fox is not in this checkout")
@pytest.mark.slow
def test_sfm_is_aligned_to_given_camera_locations(tmp_path):
    """Ten fox views without poses but with their camera positions (as an arm's forward
    kinematics would give): the SfM model is moved into that frame by Sim(3), so the
    estimated poses match transforms.json in position and orientation."""
    from photoagent.geometry import read_transforms_json

    _, posed = read_transforms_json(json.loads((FOX / "transforms.json").read_text()))
    chosen = sorted((e for e in posed if (FOX / e[0]).exists()), key=lambda e: e[0])[10:20]
    folder = tmp_path / "fox"
    (folder / "images").mkdir(parents=True)
    for path, _ in chosen:
        shutil.copy(FOX / path, folder / "images" / Path(path).name)
    (folder / "positions.json").write_text(json.dumps(
        {f"images/{Path(path).name}": T[:3, 3].tolist() for path, T in chosen}))
    art = capture_and_reconstruct(tmp_path / "run", f"folder:{folder}",
                                  ["reconstruct.max_side=240", "reconstruct.iterations=20"])
    extra = art.model_extra
    assert extra["frame"] == "aligned" and "metric" in extra["scale"] and art.metric
    spread = np.std([T[:3, 3] for _, T in chosen], axis=0).sum()
    assert extra["alignment_rms_m"] < 0.02 * spread
    for i, (_, T_true) in enumerate(chosen):
        T = np.array(art.estimated_poses[str(i)])
        assert np.linalg.norm(T[:3, 3] - T_true[:3, 3]) < 0.05 * spread
        cos = (np.trace(T[:3, :3].T @ T_true[:3, :3]) - 1) / 2
        assert np.degrees(np.arccos(np.clip(cos, -1, 1))) < 2.0


def textured_plane_folder(folder: Path, views: int = 5) -> None:
    """Views of a textured plane (z = 0, 1 m x 0.75 m) made by homography, with an OpenGL
    transforms.json: an RGB capture with exact poses and no depth."""
    import cv2

    from photoagent import geometry as g

    texture = cv2.resize(np.random.default_rng(3).integers(0, 255, (120, 160, 3), np.uint8),
                         (800, 600), interpolation=cv2.INTER_CUBIC)
    texture = cv2.GaussianBlur(texture, (0, 0), 2)
    K = g.Intrinsics.from_fov(320, 240, 50.0)
    # Texture pixel (x, y) is the plane point (x / 800 - 0.5, y / 800 - 0.375, 0).
    plane_from_texture = np.array([[1 / 800, 0, -0.5], [0, 1 / 800, -0.375], [0, 0, 1]])
    (folder / "images").mkdir(parents=True)
    frames = []
    for i in range(views):
        a = -0.5 + i * 0.25
        T = g.look_at([0.8 * np.sin(a), -0.8 * np.cos(a), 0.9], [0, 0, 0])
        T_cw = g.invert(T)
        H = K.K @ T_cw[:3, [0, 1, 3]] @ plane_from_texture  # texture -> image
        image = cv2.warpPerspective(texture, H, (K.width, K.height))
        cv2.imwrite(str(folder / "images" / f"{i}.png"), image)
        frames.append({"file_path": f"images/{i}.png",
                       "transform_matrix": g.opencv_to_opengl_pose(T).tolist()})
    data = g.write_transforms_json(K, [])
    data["frames"] = frames
    (folder / "transforms.json").write_text(json.dumps(data))


def test_rgb_views_with_poses_start_from_triangulated_points(tmp_path):
    """Without depth, SIFT matches are triangulated with the given poses (pycolmap)."""
    from photoagent.world.gaussians import read_vertices

    textured_plane_folder(tmp_path / "views")
    run = tmp_path / "run"
    art = capture_and_reconstruct(run, f"folder:{tmp_path / 'views'}",
                                  ["reconstruct.heldout_view=2"])
    extra = art.model_extra
    assert art.init == "triangulation" and extra["registered_views"] == extra["views"] == 4
    assert extra["reprojection_error_px"] < 1.0 and extra["init_points"] > 150
    v = read_vertices(run / "reconstruct/points.ply")
    assert np.median(np.abs(v["z"])) < 0.005  # on the plane
    assert art.metric is False  # poses from a folder: the scale is not known


def test_nan_during_training_is_reported_with_the_iteration():
    from photoagent.geometry import Intrinsics, look_at

    g = Gaussians.from_points(np.random.default_rng(0).normal(0, 0.1, (200, 3)),
                              np.full((200, 3), 0.5), 0.02)
    K = Intrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
    rgb = torch.full((24, 32, 3), 0.5)
    rgb[3, 3] = float("nan")
    conf = load_config()["reconstruct"]
    views = [View(rgb, None, look_at([0, -1, 0.2], [0, 0, 0]))]
    with pytest.raises(TrainingDiverged, match="loss is nan at iteration 1"):
        train(g, views, K, conf, torch.zeros(3))


def test_training_stops_early_once_its_loss_levels_off_and_only_after_densifying():
    """A target the Gaussians fit at once: the loss levels off and training stops at a
    whole window after the densification's end, well before the planned count; with
    the early stop off it runs them all."""
    from photoagent.geometry import Intrinsics, look_at
    from photoagent.world.train import levelled_off

    assert levelled_off([1.0] * 10 + [0.995] * 10, {"enabled": True, "window": 10,
                                                    "min_improvement": 0.01})
    assert not levelled_off([1.0] * 10 + [0.9] * 10, {"enabled": True, "window": 10,
                                                      "min_improvement": 0.01})
    K = Intrinsics(32, 24, 30.0, 30.0, 16.0, 12.0)
    conf = {**load_config()["reconstruct"], "iterations": 300,
            "densify": {**load_config()["reconstruct"]["densify"], "until": 60}}
    flat = [View(torch.full((24, 32, 3), 0.5), None, look_at([0, -1, 0.2], [0, 0, 0]))]

    def trained(early_stop: dict) -> int:
        g = Gaussians.from_points(np.random.default_rng(0).normal(0, 0.1, (200, 3)),
                                  np.full((200, 3), 0.5), 0.02)
        result = train(g, flat, K, {**conf, "early_stop": early_stop}, torch.full((3,), 0.5))
        assert result.planned == 300
        return result.iterations

    stopped = trained({"enabled": True, "window": 20, "min_improvement": 0.01})
    assert 60 < stopped < 300 and stopped % 20 == 0
    assert trained({"enabled": False, "window": 20, "min_improvement": 0.01}) == 300


def test_import_takes_a_ply_from_another_tool_and_checks_it(world, tmp_path):
    """An AnySplat-style PLY (post-sigmoid opacities) becomes the world model, converted."""
    ours = load_artifact(world, ReconstructArtifact)
    g, _ = read_ply(world / "reconstruct/gaussians.ply")
    foreign = tmp_path / "anysplat.ply"
    write_ply(foreign, Gaussians(g.means, g.quats, g.log_scales,
                                 torch.sigmoid(g.opacity_logits), g.sh))
    run = copy_capture(world, tmp_path / "imported")
    args = ["reconstruct", str(run), "--import", str(foreign)]
    result = runner.invoke(app, args + [a for o in SMALL for a in ("-o", o)])
    assert result.exit_code == 0, result.output
    art = load_artifact(run, ReconstructArtifact)
    assert art.init == "import" and "post-sigmoid" in art.model_extra["conversions"]["opacity"]
    assert art.num_gaussians == ours.num_gaussians
    assert abs(art.heldout.psnr - ours.heldout.psnr) < 0.05
    imported, _ = read_ply(run / "reconstruct/gaussians.ply")
    assert torch.allclose(imported.opacity_logits, g.opacity_logits, atol=1e-3)
    foreign.write_bytes(foreign.read_bytes() + b"\0")  # the source changed: stale
    with pytest.raises(StaleArtifact, match="anysplat.ply changed"):
        load_artifact(run, ReconstructArtifact)
    bad = runner.invoke(app, ["reconstruct", str(run), "--imprt", "x.ply"])
    assert bad.exit_code == 2 and "unknown option '--imprt'" in bad.output


def _plane_view(depth: np.ndarray, rgb: np.ndarray, x: float = 0.0):
    from photoagent.world.init import RGBDView

    T = np.eye(4)
    T[0, 3] = x
    return RGBDView(rgb, depth.astype(np.float32), T)


def test_fusion_sizes_its_cells_by_depth_and_fits_the_budget():
    """A wall 1 m away on the left of the image, 3 m away on the right: the far half gets
    cells (and Gaussians) about three times as large, each keeps its pixels' colour, and a
    small budget coarsens the cells instead of leaving holes."""
    from photoagent.geometry import Intrinsics
    from photoagent.world.init import fused_points

    K = Intrinsics(160, 120, 100.0, 100.0, 79.5, 59.5)
    depth = np.where(np.arange(160) < 80, 1.0, 3.0)[None].repeat(120, 0)
    rgb = np.zeros((120, 160, 3), np.uint8)
    rgb[:, :80] = (200, 0, 0)
    rgb[:, 80:] = (0, 0, 200)
    conf = load_config()["reconstruct"]["init"]
    fused = fused_points([_plane_view(depth, rgb)], K, 100_000, conf)
    near = fused.points[:, 2] < 2
    assert fused.cell_pixels == conf["cell_pixels"]
    assert 2 <= np.median(fused.scales[~near]) / np.median(fused.scales[near]) <= 4
    assert np.allclose(fused.colors[near], (200 / 255, 0, 0), atol=1e-6)
    assert np.allclose(fused.colors[~near], (0, 0, 200 / 255), atol=1e-6)
    small = fused_points([_plane_view(depth, rgb)], K, len(fused.points) // 3, conf)
    assert len(small.points) <= len(fused.points) // 3 and small.cell_pixels > 2
    # Coarser cells still cover the wall: no gap across it wider than two cells.
    u = np.unique(small.points[:, 0] / small.points[:, 2] * 100 + 79.5)
    assert u.min() < 2 * small.cell_pixels and u.max() > 159 - 2 * small.cell_pixels
    assert np.diff(u).max() <= 2 * small.cell_pixels


def test_covisible_pixels_are_those_another_view_saw():
    """A wall 2 m away seen by a view moved 1 m sideways: the held-out view's pixels past
    the other's frame are not covisible; an object in front of the other view hides the
    wall behind it."""
    from photoagent.geometry import Intrinsics
    from photoagent.world.heldout import covisible

    K = Intrinsics(160, 120, 100.0, 100.0, 79.5, 59.5)
    rgb = np.zeros((120, 160, 3), np.uint8)
    wall = np.full((120, 160), 2.0)
    heldout = _plane_view(wall, rgb)
    assert covisible(heldout, [heldout], K).all()
    shifted = covisible(heldout, [_plane_view(wall, rgb, x=1.0)], K)
    # 1 m at 2 m is 50 pixels: held-out column u is the other view's column u - 50.
    assert not shifted[:, :50].any() and shifted[:, 50:].all()
    occluded = wall.copy()
    occluded[:, 90:] = 0.5  # something near the other camera, over its right part
    hidden = covisible(heldout, [_plane_view(occluded, rgb, x=1.0)], K)
    assert hidden[:, 50:140].all() and not hidden[:, 140:].any()


def test_posed_views_are_matched_with_their_neighbours_only():
    """24 cameras on a circle, looking at its centre: each is matched with the views
    beside it, never with the one across (which sees the subject's other side)."""
    from photoagent.geometry import look_at
    from photoagent.world.sfm import overlapping_pairs

    angles = np.radians(np.arange(0, 360, 15))
    poses = [look_at(np.array([np.cos(a), np.sin(a), 0.3]), np.zeros(3)) for a in angles]
    names = [f"{i:02d}.png" for i in range(len(poses))]
    pairs = overlapping_pairs(names, poses, neighbours=4)
    partners = {name: {b if a == name else a for a, b in pairs if name in (a, b)}
                for name in names}
    assert partners["00.png"] >= {"01.png", "02.png", "23.png", "22.png"}
    assert all("12.png" not in partners[n] for n in ("00.png", "01.png", "23.png"))
    assert len(pairs) < len(names) * (len(names) - 1) / 2 / 4  # far fewer than every pair
