"""The capture stage: sim captures with consistent depth and poses, the folder source
(generated folders and the real fox views), and clear errors for missing devices."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from photoagent import geometry as g
from photoagent.artifacts import CaptureArtifact
from photoagent.config import load_config
from photoagent.errors import InputError
from photoagent.images import read_depth, read_rgb
from photoagent.rundir import RunSpec, load_artifact, save_run_spec
from stages.cli import app
from stages.registry import get_stage, run_stage

FOX = Path(__file__).resolve().parents[2] / "shared" / "data" / "fox"
runner = CliRunner()


def capture(run: Path, **spec) -> CaptureArtifact:
    save_run_spec(run, RunSpec(**spec))
    run_stage(get_stage("capture"), run, load_config())
    return load_artifact(run, CaptureArtifact)


@pytest.fixture(scope="module")
def teddy(tmp_path_factory) -> tuple[Path, CaptureArtifact]:
    run = tmp_path_factory.mktemp("runs") / "t"
    result = runner.invoke(app, ["capture", str(run), "--scene", "teddy_lab"])
    assert result.exit_code == 0, result.output
    return run, load_artifact(run, CaptureArtifact)


def test_sim_capture_writes_six_views_with_depth_and_truth(teddy):
    run, art = teddy
    assert len(art.frames) == 6 and art.source == "sim" and art.scene == "teddy_lab"
    for frame in art.frames:
        assert read_rgb(run / frame.rgb).shape == (480, 640, 3)
        assert read_depth(run / frame.depth).max() > 0
    truth = json.loads((run / "capture/truth/scene.json").read_text())
    assert truth["subject"] == "teddy bear" and truth["objects"][0]["label"] == "teddy bear"
    assert all(v.pos_err_m < 1e-3 and v.rot_err_deg < 0.5 for v in art.views)
    mask = cv2.imread(str(run / "capture/truth/instance/0000.png"), cv2.IMREAD_UNCHANGED)
    assert mask.dtype == np.uint16 and 1 in np.unique(mask)  # the teddy (index 0, stored +1)


def test_depth_back_projects_consistently_across_views(teddy):
    """Pixels of one view, lifted with depth and T_world_cam, land in another view at the
    depth that view measured, within 1 cm where they are not occluded."""
    run, art = teddy
    K = g.Intrinsics.from_json(art.intrinsics.model_dump())
    a, b = art.frames[2], art.frames[3]
    depth_a, depth_b = read_depth(run / a.depth), read_depth(run / b.depth)
    mask_a = cv2.imread(str(run / "capture/truth/instance/0002.png"), cv2.IMREAD_UNCHANGED)
    mask_b = cv2.imread(str(run / "capture/truth/instance/0003.png"), cv2.IMREAD_UNCHANGED)
    v, u = np.nonzero(depth_a > 0)
    pick = np.random.default_rng(0).choice(len(u), 4000, replace=False)
    uv = np.stack([u[pick], v[pick]], axis=1).astype(float)
    points = g.backproject(uv, depth_a[v[pick], u[pick]], np.array(a.T_world_cam), K)
    uv_b, z_b = g.project(points, np.array(b.T_world_cam), K)
    ub, vb = np.round(uv_b).astype(int).T
    inside = (z_b > 0) & (ub >= 0) & (ub < K.width) & (vb >= 0) & (vb < K.height)
    ub, vb, z_b = ub[inside], vb[inside], z_b[inside]
    same_surface = mask_b[vb, ub] == mask_a[v[pick], u[pick]][inside]
    measured = depth_b[vb, ub]
    # Away from depth edges, where rounding to a pixel can jump to another surface.
    kernel = np.ones((5, 5), np.uint8)
    spread = cv2.dilate(depth_b, kernel) - cv2.erode(depth_b, kernel)
    smooth = spread[vb, ub] < 0.02
    unoccluded = same_surface & smooth & (measured > 0) & (z_b <= measured + 0.01)
    assert unoccluded.mean() > 0.6
    error = np.abs(measured[unoccluded] - z_b[unoccluded])
    assert np.median(error) < 0.003 and np.mean(error < 0.01) > 0.97


def test_rerunning_an_up_to_date_capture_is_skipped(teddy):
    run, _ = teddy
    result = runner.invoke(app, ["capture", str(run)])
    assert result.exit_code == 0 and "up to date" in result.output


def test_an_edited_scene_file_makes_the_capture_stale(tmp_path):
    from photoagent.errors import StaleArtifact
    from photoagent.sim.scene import SCENES_DIR

    scene = tmp_path / "mine.yaml"
    scene.write_text((SCENES_DIR / "banana.yaml").read_text())
    capture(tmp_path / "run", scene=str(scene))
    scene.write_text(scene.read_text().replace("position: [-0.08, -0.1]", "position: [0, 0]"))
    with pytest.raises(StaleArtifact, match="mine.yaml changed"):
        load_artifact(tmp_path / "run", CaptureArtifact)


def test_sim_render_and_eval_tools(teddy, tmp_path):
    run, art = teddy
    truth = json.loads((run / "capture/truth/scene.json").read_text())
    pose = tmp_path / "pose.json"
    pose.write_text(json.dumps({"T_star": truth["cameras"][1]["T_world_cam"]}))
    out = tmp_path / "render.png"
    result = runner.invoke(app, ["sim", "render", str(run), "--pose", str(pose), "--out", str(out)])
    assert result.exit_code == 0, result.output
    captured = read_rgb(run / art.frames[1].rgb).astype(float)
    rendered = read_rgb(out).astype(float)
    # Same scene, same true pose and lens: what is left is the sensor's exposure, white
    # balance and noise.
    gain = captured.mean(axis=(0, 1)) / rendered.mean(axis=(0, 1))
    assert np.abs(rendered * gain - captured).mean() < 4
    result = runner.invoke(app, ["eval", str(run), "--pose", str(pose), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["objects"]["teddy bear"]["whole_in_frame"] and data["anchor"] is None
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"T_star": [[1, 0, 0], [0, 1, 0]]}))
    result = runner.invoke(app, ["eval", str(run), "--pose", str(bad)])
    assert result.exit_code == 2 and f"{bad}: field 'T_star'" in result.output


def make_folder(folder: Path, n: int = 5, missing: int = 1, unreadable: int = 1) -> list:
    """Images of a textured plane seen from an arc, with an OpenGL transforms.json."""
    folder.mkdir()
    (folder / "images").mkdir()
    K = g.Intrinsics.from_fov(200, 150, 50.0)
    rng = np.random.default_rng(0)
    frames, poses = [], []
    for i in range(n + missing + unreadable):
        T = g.look_at([np.cos(i / 3), np.sin(i / 3), 1.0], [0, 0, 0])
        name = f"images/{i:03d}.png"
        if i < n:
            cv2.imwrite(str(folder / name), rng.integers(0, 255, (150, 200, 3), dtype=np.uint8))
        elif i < n + unreadable:
            (folder / name).write_text("not an image")
        frames.append({"file_path": name, "transform_matrix": g.opencv_to_opengl_pose(T).tolist()})
        poses.append(T)
    data = g.write_transforms_json(K, [])
    data["frames"] = frames
    (folder / "transforms.json").write_text(json.dumps(data))
    return poses


def test_folder_source_imports_posed_images_and_lists_what_it_skipped(tmp_path):
    folder = tmp_path / "views"
    poses = make_folder(folder)
    art = capture(tmp_path / "run", source=f"folder:{folder}")
    assert len(art.frames) == 5 and art.metric is False
    assert np.allclose(art.frames[2].T_world_cam, poses[2])
    assert {s["reason"] for s in art.skipped} == {"missing", "unreadable"}
    assert art.frames[0].depth is None and art.source == f"folder:{folder}"


def test_folder_without_poses_leaves_them_to_reconstruct(tmp_path):
    folder = tmp_path / "views"
    make_folder(folder, missing=0, unreadable=0)
    (folder / "transforms.json").unlink()
    art = capture(tmp_path / "run", source=f"folder {folder}")
    assert len(art.frames) == 5 and all(f.T_world_cam is None for f in art.frames)


def test_a_photo_set_from_several_cameras_keeps_each_photos_camera(tmp_path):
    """Internet photos: sizes, orientations and cameras mixed; the EXIF 35 mm-equivalent
    focal length where a photo has one, else a 60 deg field of view across the longer side;
    one camera group per camera model and size, for SfM."""
    from PIL import Image

    folder = tmp_path / "photos"
    folder.mkdir()
    rng = np.random.default_rng(0)

    def photo(name: str, w: int, h: int, focal_35mm: int | None = None,
              model: str | None = None) -> None:
        image = Image.fromarray(rng.integers(0, 255, (h, w, 3), dtype=np.uint8))
        exif = Image.Exif()
        if model:
            exif[0x0110] = model
        if focal_35mm:
            exif.get_ifd(0x8769)[0xA405] = focal_35mm
        image.save(folder / name, exif=exif)

    photo("a.jpg", 400, 300, 28, "Phone X")
    photo("b.jpg", 400, 300, 28, "Phone X")
    photo("c.jpg", 300, 400, 28, "Phone X")  # the same phone, held upright
    photo("d.jpg", 640, 480)  # no EXIF: a guessed field of view
    art = capture(tmp_path / "run", source=f"folder:{folder}")
    assert len(art.frames) == 4 and not art.skipped and not art.calibrated
    cams = [f.intrinsics for f in art.frames]
    assert [(c.width, c.height) for c in cams] == [(400, 300), (400, 300), (300, 400),
                                                    (640, 480)]
    # 28 mm on the 36 x 24 mm diagonal: f = 28 * 500 px / 43.27 mm
    assert cams[0].fx == pytest.approx(28 * 500 / np.hypot(36, 24), rel=1e-6)
    assert cams[2].fx == pytest.approx(cams[0].fx) and cams[2].cx == 150
    assert cams[3].fx == pytest.approx(320 / np.tan(np.radians(30)), rel=1e-6)
    groups = [f.model_extra["camera"] for f in art.frames]
    assert groups[0] == groups[1] != groups[2] != groups[3] and "Phone X" in groups[0]
    assert art.intrinsics == cams[0]  # the reference camera is the first photo's


def test_folder_with_too_few_readable_images_is_refused_and_lists_them(tmp_path):
    folder = tmp_path / "views"
    make_folder(folder, n=2, missing=1, unreadable=1)
    with pytest.raises(InputError, match=r"2 readable images, need at least 3; skipped: .*002"
                                         r".png \(unreadable\)"):
        capture(tmp_path / "run", source=f"folder:{folder}")
    assert not (tmp_path / "run" / "capture").exists()


def test_a_truncated_jpeg_is_an_error_naming_it_unless_damage_is_allowed(tmp_path):
    folder = tmp_path / "photos"
    make_folder(folder, missing=0, unreadable=0)
    (folder / "transforms.json").unlink()  # a photo set
    photo = folder / "images" / "001.jpg"
    rng = np.random.default_rng(1)
    cv2.imwrite(str(photo), rng.integers(0, 255, (150, 200, 3), dtype=np.uint8))
    photo.write_bytes(photo.read_bytes()[: photo.stat().st_size * 2 // 3])  # cut short
    with pytest.raises(InputError, match=r"001\.jpg: a damaged image .*capture.allow_damaged"):
        capture(tmp_path / "run", source=f"folder:{folder}")
    assert not (tmp_path / "run" / "capture").exists()
    save_run_spec(tmp_path / "run", RunSpec(source=f"folder:{folder}"))
    run_stage(get_stage("capture"), tmp_path / "run",
              load_config(cli_overrides=["capture.allow_damaged=true"]))
    art = load_artifact(tmp_path / "run", CaptureArtifact)
    assert any(f.name.endswith("001.jpg") for f in art.frames)


def test_a_photo_smaller_than_32_px_is_skipped_and_listed(tmp_path):
    folder = tmp_path / "photos"
    make_folder(folder, missing=0, unreadable=0)
    (folder / "transforms.json").unlink()
    cv2.imwrite(str(folder / "images" / "icon.png"), np.zeros((1, 1, 3), np.uint8))
    art = capture(tmp_path / "run", source=f"folder:{folder}")
    assert len(art.frames) == 5
    assert [s["reason"] for s in art.skipped] == ["1x1: smaller than 32 px on a side"]


def test_distorted_views_are_undistorted_without_black_margins(tmp_path):
    """A lens with barrel distortion (k1 < 0): the images come out pinhole, every pixel from
    inside the photo (a world model would learn black margins as scene), and the recorded
    camera is the undistorted one."""
    folder = tmp_path / "views"
    make_folder(folder, missing=0, unreadable=0)
    data = json.loads((folder / "transforms.json").read_text())
    data.update(k1=-0.3, k2=0.05)
    (folder / "transforms.json").write_text(json.dumps(data))
    for image in (folder / "images").iterdir():  # bright photos: a black pixel is a margin
        cv2.imwrite(str(image), np.full((150, 200, 3), 180, np.uint8))
    art = capture(tmp_path / "run", source=f"folder:{folder}")
    rgb = read_rgb(tmp_path / "run" / art.frames[0].rgb)
    assert rgb.min() > 150
    distorted = g.Intrinsics.from_fov(200, 150, 50.0)
    assert (art.intrinsics.width, art.intrinsics.height) == (200, 150)
    assert art.intrinsics.fx != pytest.approx(distorted.fx, rel=1e-3)


@pytest.mark.skipif(not FOX.exists(), reason="../shared/data/fox is not in this checkout")
def test_folder_source_imports_the_real_fox_views(tmp_path):
    art = capture(tmp_path / "run", source=f"folder:{FOX}")
    assert len(art.frames) == 50 and len(art.skipped) == 17
    assert (art.intrinsics.width, art.intrinsics.height) == (540, 960)
    # Undistorted to the pinhole whose every pixel lies inside the photo: 1% more zoom.
    assert art.intrinsics.fx == pytest.approx(1390.75 / 2, rel=1e-3)
    assert read_rgb(tmp_path / "run" / art.frames[0].rgb).sum(axis=2).min() > 0
    first = json.loads((FOX / "transforms.json").read_text())["frames"][0]
    expected = g.opengl_to_opencv_pose(np.array(first["transform_matrix"]))
    assert np.allclose(art.frames[0].T_world_cam, expected)
    assert read_rgb(tmp_path / "run" / art.frames[0].rgb).shape == (960, 540, 3)


def test_live_sources_say_what_is_missing(tmp_path):
    save_run_spec(tmp_path, RunSpec(source="realsense"))
    with pytest.raises(InputError, match="pyrealsense2"):
        run_stage(get_stage("capture"), tmp_path, load_config())
    save_run_spec(tmp_path, RunSpec(source="opencv:57"))
    with pytest.raises(InputError, match="cannot open camera 57"):
        run_stage(get_stage("capture"), tmp_path, load_config())
    save_run_spec(tmp_path, RunSpec(source="kinect"))
    with pytest.raises(InputError, match="expected sim, folder:DIR, realsense or opencv:N"):
        run_stage(get_stage("capture"), tmp_path, load_config())


def test_folder_source_reads_a_colmap_model(tmp_path):
    """COLMAP text model (world-to-camera, quaternion w x y z) beside the images."""
    folder = tmp_path / "views"
    (folder / "images").mkdir(parents=True)
    (folder / "sparse" / "0").mkdir(parents=True)
    rng = np.random.default_rng(1)
    lines, poses = [], {}
    quats = [[1, 0, 0, 0], [0.9238795, 0, 0.3826834, 0], [0.9238795, 0.3826834, 0, 0]]
    for i, q in enumerate(quats):
        name = f"{i}.png"
        cv2.imwrite(str(folder / "images" / name), rng.integers(0, 255, (150, 200, 3), np.uint8))
        t = [0.1 * i, -0.2, 1.5]
        lines += [f"{i + 1} {' '.join(map(str, q))} {' '.join(map(str, t))} 1 {name}", ""]
        poses[f"images/{name}"] = g.colmap_to_pose(g.quat_wxyz_to_matrix(np.array(q)), t)
    (folder / "sparse/0/cameras.txt").write_text("1 PINHOLE 200 150 180 181 100 75\n")
    (folder / "sparse/0/images.txt").write_text("\n".join(lines) + "\n")
    (folder / "sparse/0/points3D.txt").write_text("")
    art = capture(tmp_path / "run", source=f"folder:{folder}")
    assert (art.intrinsics.fx, art.intrinsics.fy, art.intrinsics.cx) == (180, 181, 100)
    for frame in art.frames:
        assert np.allclose(frame.T_world_cam, poses[frame.name], atol=1e-6)
