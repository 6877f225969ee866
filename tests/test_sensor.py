"""The D435-class sensor model and the pose errors of the simulated robot: each error the
issue names is present at its size, the ideal sensor changes nothing, and a sim capture
records the robot's belief while the truth keeps where the camera was."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from photoagent.config import load_config
from photoagent.depth_filter import drop_mixed_pixels
from photoagent.geometry import Intrinsics
from photoagent.images import read_depth
from photoagent.sim.pose_errors import PoseErrors, true_from_believed
from photoagent.sim.sensor import sense, sensor_rng, true_intrinsics
from stages.cli import app

runner = CliRunner()
F = 600.0  # focal length (px) of the synthetic frames


def capture_conf(sensor: str = "d435") -> dict:
    conf = load_config()["capture"]
    return {**conf, "sensor": sensor}


def grey(h: int = 120, w: int = 160, level: int = 128) -> np.ndarray:
    return np.full((h, w, 3), level, np.uint8)


def test_the_ideal_sensor_reports_the_render_unchanged():
    depth = np.full((120, 160), 1.5, np.float32)
    depth[0, 0] = np.inf
    out = sense(grey(), depth, F, capture_conf("ideal"), np.random.default_rng(0))
    assert np.array_equal(out.rgb, grey()) and out.depth[0, 0] == 0
    assert np.all(out.depth.ravel()[1:] == np.float32(1.5))


@pytest.mark.parametrize("z", [1.0, 2.0])
def test_depth_noise_grows_with_distance_squared(z):
    conf = capture_conf()
    out = sense(grey(240, 320), np.full((240, 320), z, np.float32), F, conf,
                np.random.default_rng(1))
    valid = out.depth > 0
    expected = z**2 * conf["d435"]["disparity_noise_px"] / (F * conf["d435"]["baseline_m"])
    measured = float(np.std(out.depth[valid] - z))
    assert 0.8 * expected < measured < 1.25 * expected, (measured, expected)
    assert np.allclose(out.depth * 1000, np.round(out.depth * 1000), atol=1e-3)  # 1 mm steps


def test_no_depth_too_near_on_dark_surfaces_or_highlights():
    conf = capture_conf()
    depth = np.full((120, 160), 1.0, np.float32)
    depth[:, :20] = 0.2  # nearer than the minimum range
    rgb = grey()
    rgb[:, 60:80] = 5  # black
    rgb[:, 100:120] = 255  # a specular highlight
    out = sense(rgb, depth, F, conf, np.random.default_rng(2)).depth
    assert np.all(out[:, 2:18] == 0)
    assert 0.3 < np.mean(out[:, 62:78] == 0) < 0.7  # dark_hole_share 0.5
    assert np.all(out[:, 101:119] == 0)
    assert np.mean(out[:, 30:50] == 0) < 0.01


def test_a_near_edge_casts_a_stereo_shadow_to_its_left_and_flying_pixels_at_its_edges():
    conf = capture_conf()
    depth = np.full((120, 160), 2.0, np.float32)
    depth[:, 80:] = 1.0  # a near surface on the right half
    out = sense(grey(), depth, F, conf, np.random.default_rng(3)).depth
    fb = F * conf["d435"]["baseline_m"]
    shadow = int(fb / 1.0 - fb / 2.0)  # the disparity step (px)
    assert np.all(out[:, 80 - shadow + 1:79] == 0)  # the far side, left of the edge
    assert np.mean(out[:, 40:60] > 0) > 0.99 and np.mean(out[:, 90:150] > 0) > 0.99
    edge = out[:, 80][out[:, 80] > 0]
    assert np.any((edge > 1.1) & (edge < 1.9))  # between the two surfaces


def test_the_edge_filter_drops_the_mixed_pixels_and_keeps_edges_slopes_and_noise():
    conf = capture_conf()
    filter_conf = conf["depth_filter"]
    rng = np.random.default_rng(4)
    depth = np.full((120, 160), 2.0, np.float32)
    depth[40:80, 60:100] = 1.0  # a box in front of a wall
    rows = np.arange(120, dtype=np.float32)[:, None]
    depth[:, :40] = 1.0 + rows / 120 * 0.5 * np.ones((1, 40))  # a floor-like slope
    edge = np.zeros_like(depth, bool)
    edge[40:80, [59, 100]] = True  # mixed: between the box and the wall
    depth[edge] = rng.uniform(1.1, 1.9, int(edge.sum()))
    sigma = depth**2 * filter_conf["disparity_noise_px"] / (F * filter_conf["baseline_m"])
    noisy = depth + sigma * rng.standard_normal(depth.shape).astype(np.float32)
    out = drop_mixed_pixels(noisy, F, filter_conf)
    assert np.all(out[edge] == 0)
    assert np.all(out[42:78, 60:100] > 0)  # the box, its own edge columns included
    assert np.mean(out[:, 2:38] > 0) > 0.99 and np.mean(out[:, 110:150] > 0) > 0.99
    assert np.mean(out[~edge] > 0) > 0.95
    assert np.array_equal(drop_mixed_pixels(noisy, F, {**filter_conf, "enabled": False}),
                          noisy)


def test_the_edge_filter_leaves_few_of_the_sensor_models_flying_pixels():
    conf = capture_conf()
    depth = np.full((240, 320), 2.0, np.float32)
    depth[60:180, 100:220] = 0.9
    sensed = sense(grey(240, 320), depth, F, conf, np.random.default_rng(5)).depth
    sigma = depth**2 * conf["d435"]["disparity_noise_px"] / (F * conf["d435"]["baseline_m"])

    def flying(d: np.ndarray) -> int:
        return int(np.sum((d > 0) & (np.abs(d - depth) > np.maximum(0.02, 5 * sigma))))

    kept = drop_mixed_pixels(sensed, F, conf["depth_filter"])
    assert flying(sensed) > 50 and flying(kept) < 0.1 * flying(sensed)
    assert np.sum(kept > 0) > 0.97 * np.sum(sensed > 0)


def test_colour_changes_by_exposure_and_noise_and_the_lens_is_off_by_about_half_a_percent():
    conf = capture_conf()
    rgb = sense(grey(), np.ones((120, 160), np.float32), F, conf,
                np.random.default_rng(4)).rgb.astype(float)
    assert 0.5 < np.std(rgb - rgb.mean(axis=(0, 1))) < 4
    K = Intrinsics.from_fov(640, 480, 42.0)
    lenses = [true_intrinsics(K, conf, np.random.default_rng(s)) for s in range(50)]
    errors = np.array([lens.fx / K.fx - 1 for lens in lenses])
    assert 0.003 < np.std(errors) < 0.008
    assert true_intrinsics(K, capture_conf("ideal"), sensor_rng(0)) == K


def test_pose_errors_are_drawn_in_their_ranges_and_drift_with_distance_driven():
    conf = load_config()["robot"]["pose_errors"]
    errors = PoseErrors.from_config(conf, 7)
    record = errors.to_json()
    assert 1.0 <= record["hand_eye_mm"] <= 2.0 and 0.2 <= record["hand_eye_deg"] <= 0.5
    assert errors.to_json() == PoseErrors.from_config(conf, 7).to_json()  # fixed per run
    still = [np.zeros(3)] * 4
    assert all(np.all(o == 0) for o in errors.base_offsets(still))
    far = [np.array([x, 0.0, 0.0]) for x in np.arange(0, 41.0)]  # 40 one-metre moves
    drifts = np.array([PoseErrors.from_config(conf, s).base_offsets(far)[-1]
                       for s in range(40)])
    expected = conf["odometry_m_per_m"] * math.sqrt(40)
    assert 0.6 * expected < np.std(drifts[:, 0]) < 1.5 * expected
    off = PoseErrors.from_config({**conf, "enabled": False}, 7)
    assert np.array_equal(off.T_mount_error, np.eye(4)) and off.encoder_sigma_rad == 0
    moved = true_from_believed(np.array([1.0, 0.0, 0.5]), np.array([0.01, 0.0, 0.0]))
    assert np.allclose(moved[:3, 3] + moved[:3, :3] @ [1.0, 0.0, 0.0], [1.01, 0.0, 0.0])


def test_a_sim_capture_records_the_belief_and_keeps_the_truth_for_the_judge(tmp_path):
    run = tmp_path / "run"
    result = runner.invoke(app, ["capture", str(run), "--scene", "banana", "--seed", "2"])
    assert result.exit_code == 0, result.output
    capture = json.loads((run / "capture/capture.json").read_text())
    truth = json.loads((run / "capture/truth/scene.json").read_text())
    assert truth["sensor"] == "d435" and len(truth["cameras"]) == len(capture["frames"])
    for frame, camera in zip(capture["frames"], truth["cameras"], strict=True):
        believed, true = np.array(frame["T_world_cam"]), np.array(camera["T_world_cam"])
        gap = np.linalg.norm(believed[:3, 3] - true[:3, 3])
        assert 0.0003 < gap < 0.02  # the hand-eye error, at least
    assert capture["intrinsics"]["fx"] != truth["intrinsics"]["fx"]
    sensed = read_depth(run / capture["frames"][0]["depth"])
    exact = read_depth(run / "capture/truth/depth/0000.png")
    both = (sensed > 0) & (exact > 0)
    assert 0.0005 < np.mean(sensed == 0) - np.mean(exact == 0) < 0.3  # holes
    assert 0.0005 < np.median(np.abs(sensed[both] - exact[both])) < 0.01
