"""`photoagent view`: the frame conversion to viser, what a partly finished run shows,
the reflect candidates' poses, and a screenshot of the served page in headless Chromium
(the splats are drawn where the world model is)."""

from __future__ import annotations

import json
import math
import re
import shutil
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import torch

from photoagent.artifacts import (
    CaptureArtifact,
    DetectionsArtifact,
    IntentArtifact,
    ReconstructArtifact,
    ReflectArtifact,
    SolveArtifact,
)
from photoagent.geometry import look_at
from photoagent.images import read_rgb, write_rgb
from photoagent.rundir import Artifact, atomic_write_text
from photoagent.viewer import (
    CANDIDATE_HIGH,
    CANDIDATE_LOW,
    load_run_scene,
    serve,
    splats_of,
    viser_pose,
)
from photoagent.world.gaussians import Gaussians, write_ply

viser_transforms = pytest.importorskip("viser.transforms")

INTRINSICS = {"width": 64, "height": 48, "fx": 60.0, "fy": 60.0, "cx": 32.0, "cy": 24.0}
BALL_RADIUS = 0.3  # m: a red ball of Gaussians at the world origin
# reflect's candidates: where each was rendered from, and its score
CANDIDATES = [(np.array([1.1, 0.2, 0.4]), 0.7), (np.array([0.5, -0.6, 0.5]), 0.4)]


def _write(run: Path, artifact: Artifact) -> None:
    path = run / artifact.FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, artifact.to_json())


def _reconstructed_run(run: Path) -> None:
    """capture (four views around the origin, 1 m away, 30 deg up) and reconstruct (a
    red ball of Gaussians on the origin), as the stages would have written them."""
    (run / "capture/rgb").mkdir(parents=True)
    frames = []
    for i in range(4):
        azimuth, elevation = i * math.pi / 2, math.radians(30)
        eye = np.array([math.cos(elevation) * math.cos(azimuth),
                        math.cos(elevation) * math.sin(azimuth), math.sin(elevation)])
        write_rgb(run / f"capture/rgb/{i:04d}.png", np.full((48, 64, 3), 40 * i, np.uint8))
        frames.append({"rgb": f"capture/rgb/{i:04d}.png",
                       "T_world_cam": look_at(eye, np.zeros(3)).tolist()})
    _write(run, CaptureArtifact(intrinsics=INTRINSICS, frames=frames, source="sim"))
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(2000, 3))
    points = (directions / np.linalg.norm(directions, axis=1, keepdims=True)
              * BALL_RADIUS * rng.uniform(0, 1, (2000, 1)) ** (1 / 3))
    colors = np.tile([0.9, 0.05, 0.05], (len(points), 1))
    (run / "reconstruct").mkdir()
    write_ply(run / "reconstruct/gaussians.ply",
              Gaussians.from_points(points, colors, scale=0.04, sh_degree=1, opacity=0.95))
    _write(run, ReconstructArtifact(
        num_gaussians=len(points), heldout={"psnr": 30.0, "ssim": 0.9, "views": [3]},
        init="test", resolution=[64, 48], background=[1.0, 1.0, 1.0]))


def _solved_and_reflected(run: Path) -> None:
    """detect (the ball), parse-intent, solve and reflect on top of `_reconstructed_run`:
    two scored candidates with their images, as the stages would have written them."""
    _write(run, DetectionsArtifact(view=0, objects=[{
        "id": "ball", "label": "ball", "score": 0.9, "bbox_xyxy": [0.3, 0.3, 0.7, 0.7],
        "center_uv": [0.5, 0.5], "center_world": [0.0, 0.0, 0.0],
        "extent": [2 * BALL_RADIUS] * 3}]))
    _write(run, IntentArtifact(
        anchor="ball", g={"u": 0.4, "v": 0.6, "s": 1.0, "theta_deg": 0.0, "phi_deg": 20.0},
        criteria={"shot": "medium", "target_fill": 0.5, "anchor_whole": True},
        reasoning="", backend="offline"))
    T0 = look_at(np.array([1.2, 0.0, 0.4]), np.zeros(3))
    _write(run, SolveArtifact(T0=T0.tolist(), T_star=T0.tolist(),
                              x_star={"rho": 1.26, "theta_deg": 0.0, "phi_deg": 18.4},
                              servo={"iterations": 0, "final_error_px": 0.0}))
    (run / "reflect/candidates").mkdir(parents=True)
    candidates = []
    for j, (eye, score) in enumerate(CANDIDATES):
        write_rgb(run / f"reflect/candidates/{j:02d}.png", np.zeros((48, 64, 3), np.uint8))
        candidates.append({"x": {"rho": float(np.linalg.norm(eye)), "theta_deg": 0.0,
                                 "phi_deg": 20.0}, "score": score, "explanation": "",
                           "image": f"reflect/candidates/{j:02d}.png",
                           "T_world_cam": look_at(eye, np.zeros(3)).tolist()})
    _write(run, ReflectArtifact(iterations=[{"candidates": candidates, "best": 0}],
                                x_star=candidates[0]["x"], T_star=T0.tolist(),
                                chosen={"image": candidates[0]["image"], "score": 0.7,
                                        "explanation": ""}))


def test_a_camera_looking_along_world_x_is_the_viser_quaternion_expected():
    # Looking along +x with zero roll: the camera's x (right) is world -y, y (down) is
    # world -z, z (forward) is world +x.
    T = look_at(np.zeros(3), np.array([1.0, 0.0, 0.0]))
    wxyz, position = viser_pose(T)
    assert np.allclose(np.abs(wxyz), 0.5) and np.allclose(wxyz * np.sign(wxyz[0]),
                                                          [0.5, -0.5, 0.5, -0.5])
    rotation = viser_transforms.SO3(wxyz)
    assert np.allclose(rotation.as_matrix(), T[:3, :3])
    # viser draws a frustum's image at local +z with its top edge towards local -y.
    assert np.allclose(rotation.apply(np.array([0.0, 0.0, 1.0])), [1, 0, 0])
    assert np.allclose(rotation.apply(np.array([0.0, -1.0, 0.0])), [0, 0, 1])
    assert np.allclose(position, 0)


def test_viser_pose_round_trips_any_camera_pose():
    rng = np.random.default_rng(1)
    for _ in range(20):
        eye, target = rng.normal(size=3), rng.normal(size=3)
        T = look_at(eye, target)
        wxyz, position = viser_pose(T)
        back = viser_transforms.SE3.from_rotation_and_translation(
            viser_transforms.SO3(wxyz), position).as_matrix()
        assert np.allclose(back, T, atol=1e-9)


def test_splats_carry_the_gaussians_covariance_colour_and_opacity():
    # One Gaussian 0.1 m long along its x, turned 90 deg about world z: long along world y.
    g = Gaussians.from_points(np.zeros((1, 3)), np.array([[0.2, 0.4, 0.6]]), 0.01,
                              opacity=0.8)
    g.log_scales[0, 0] = math.log(0.1)
    g.quats[0] = torch.tensor([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    s = splats_of(g)
    assert np.allclose(s.covariances[0], np.diag([0.01**2, 0.1**2, 0.01**2]), atol=1e-8)
    assert np.allclose(s.rgbs[0], [0.2, 0.4, 0.6], atol=1e-6)
    assert np.allclose(s.opacities, [[0.8]], atol=1e-6)


def test_a_run_shows_the_stages_it_has_and_names_those_left_out(tmp_path):
    run = tmp_path / "run"
    _reconstructed_run(run)
    scene = load_run_scene(run)
    assert scene.shown == ["2000 Gaussians", "4 capture cameras"]
    assert scene.left_out == ["detect (not run)", "parse-intent (not run)", "solve (not run)",
                              "reflect (not run)"]
    assert [c.name for c in scene.cameras] == [f"/capture/{i:04d}" for i in range(4)]
    assert scene.cameras[2].image.shape == (120, 160, 3) and scene.cameras[2].image[0, 0, 0] == 80

    _solved_and_reflected(run)
    scene = load_run_scene(run)
    assert scene.left_out == [] and scene.notes == []
    names = [c.name for c in scene.cameras]
    assert "/solve/T0" in names and "/reflect/T_star" in names and "/solve/T_star" not in names
    assert scene.labels[0][1] == "anchor: ball"

    # solve made from a capture that has changed since: shown, and said to be stale
    solve = json.loads((run / SolveArtifact.FILE).read_text())
    solve["inputs"] = {CaptureArtifact.FILE: "0" * 64}
    (run / SolveArtifact.FILE).write_text(json.dumps(solve))
    scene = load_run_scene(run)
    assert "/solve/T0" in [c.name for c in scene.cameras]
    assert len(scene.notes) == 1 and "solve.json: stale" in scene.notes[0]


def test_candidates_are_drawn_where_reflect_rendered_them(tmp_path):
    run = tmp_path / "run"
    _reconstructed_run(run)
    _solved_and_reflected(run)
    scene = load_run_scene(run)
    candidates = [c for c in scene.cameras if c.name.startswith("/reflect/candidates/")]
    assert len(candidates) == 2
    for camera, (eye, _) in zip(candidates, CANDIDATES, strict=True):
        assert np.allclose(camera.T_world_cam, look_at(eye, np.zeros(3)))
    assert candidates[0].color == CANDIDATE_HIGH and candidates[1].color == CANDIDATE_LOW
    assert candidates[0].image.shape == (120, 160, 3)
    # A reflect.json from before candidates carried their poses: they are left out, saying so.
    reflected = json.loads((run / ReflectArtifact.FILE).read_text())
    for c in reflected["iterations"][0]["candidates"]:
        del c["T_world_cam"]
    (run / ReflectArtifact.FILE).write_text(json.dumps(reflected))
    scene = load_run_scene(run)
    assert not any(c.name.startswith("/reflect/candidates/") for c in scene.cameras)
    assert any("2 reflect candidates (reflect.json records no pose" in w
               for w in scene.left_out)


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="chromium is not installed (the Makefile's sysdeps install it)")
def test_the_served_page_draws_the_splats_where_the_world_model_is(tmp_path):
    run = tmp_path / "run"
    _reconstructed_run(run)
    server = serve(run, "127.0.0.1", 0)
    fov = server.initial_camera.fov
    eye = np.asarray(server.initial_camera.position)
    look_at_point = np.asarray(server.initial_camera.look_at)
    radius_px = 300 / math.tan(fov / 2) * BALL_RADIUS / np.linalg.norm(eye - look_at_point)
    inner, far = int(0.4 * radius_px), int(2 * radius_px)
    try:
        # Virtual time lets the page load, the splats arrive and sort before the shot; on a
        # loaded machine the websocket can still miss the budget, so a blank first shot is
        # taken again (twice at most): a broken viewer draws nothing in any of them.
        for attempt in range(3):
            shot = tmp_path / f"shot{attempt}.png"
            subprocess.run(
                ["chromium", "--headless=new", "--no-sandbox", "--disable-gpu",
                 "--use-gl=swiftshader", "--enable-unsafe-swiftshader", "--window-size=800,600",
                 "--virtual-time-budget=60000", f"--user-data-dir={tmp_path / 'profile'}",
                 f"--screenshot={shot}", f"http://127.0.0.1:{server.get_port()}"],
                check=True, capture_output=True, timeout=120)
            rgb = read_rgb(shot).astype(int)
            # Red over the white background (pale while the splats fade in), not orange.
            r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
            red = (r > g + 60) & (r > b + 60) & (abs(g - b) < 40)
            if red.any():
                break
    finally:
        server.stop()
    assert rgb.shape == (600, 800, 3)
    # The view looks at the ball's centre: it is drawn in the middle of the canvas, as
    # large as the ball's radius at that distance with the page's vertical field of view.
    assert np.allclose(look_at_point, 0, atol=0.05)
    assert red[300 - inner:300 + inner, 400 - inner:400 + inner].mean() > 0.9
    rows, cols = np.nonzero(red[300 - far:300 + far, 400 - far:400 + far])
    assert abs(rows.mean() - far) < 15 and abs(cols.mean() - far) < 15
    # Far from it (below the ball, clear of the control panel and the axes) nothing is.
    assert red[300 + far:, 100:700].mean() < 0.005


def test_the_view_command_prints_what_it_shows_and_its_url_and_stops_on_ctrl_c(tmp_path):
    run = tmp_path / "run"
    _reconstructed_run(run)
    # SIGINT as the default, so the child gets KeyboardInterrupt even where this test
    # runs in a background job (which ignores SIGINT).
    command = subprocess.Popen(
        [sys.executable, "-m", "stages.cli", "view", str(run), "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        printed = ""
        for line in command.stdout:
            printed += line
            if "Ctrl-C" in line:
                break
        url = re.search(r"view: (http://\S+)", printed).group(1)
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200
        command.send_signal(signal.SIGINT)
        rest, _ = command.communicate(timeout=30)
    finally:
        command.kill()
    words = " ".join((printed + rest).split())
    assert ("shown: 2000 Gaussians, 4 capture cameras; left out: detect (not run), "
            "parse-intent (not run), solve (not run), reflect (not run)") in words
    assert command.returncode == 0 and "viewer stopped" in words


@pytest.mark.parametrize(("option", "value", "words"), [
    ("--port", "99999", "expected a port from 0 to 65535"),
    ("--host", "999.1.1.1", "not an address or a known host name"),
    ("--host", "10.255.255.1", "not an address of this machine"),
])
def test_the_view_command_refuses_an_address_it_cannot_serve_on(tmp_path, option, value,
                                                                 words):
    """At once, with exit 2 and the option named, instead of a server thread that fails
    or hangs."""
    run = tmp_path / "run"
    _reconstructed_run(run)
    command = subprocess.run([sys.executable, "-m", "stages.cli", "view", str(run), option,
                              value], capture_output=True, text=True, timeout=60)
    assert command.returncode == 2, command.stderr
    assert f"{option} {value}: {words}" in " ".join(command.stderr.split())
