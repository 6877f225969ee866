"""Pose refinement (world/pose_refinement.py): moving the Gaussians renders the corrected
pose exactly, and training recovers a view's pose error from the photos."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from photoagent.config import load_config
from photoagent.geometry import Intrinsics, look_at, rotation_deg
from photoagent.world.gaussians import Gaussians
from photoagent.world.pose_refinement import PoseCorrections, rotation_quaternion
from photoagent.world.rasterize import quat_to_rotmat, render
from photoagent.world.train import View, train

K = Intrinsics(64, 48, 60.0, 60.0, 32.0, 24.0)


def textured_scene() -> Gaussians:
    """A 16x16 checker of coloured Gaussians on z = 0 and a row of blocks standing on
    it (depth to pin the translation along the optical axis)."""
    u, v = np.meshgrid(np.linspace(-0.3, 0.3, 16), np.linspace(-0.3, 0.3, 16))
    floor = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], axis=1)
    z = np.linspace(0.0, 0.2, 6)
    posts = np.array([[x, 0.0, h] for x in (-0.2, 0.0, 0.2) for h in z])
    points = np.concatenate([floor, posts])
    colors = np.random.default_rng(2).uniform(0.15, 0.85, (len(points), 3))
    return Gaussians.from_points(points, colors, 0.025, sh_degree=0, opacity=0.95)


def poses() -> list[np.ndarray]:
    return [look_at(np.array([x, -0.45, 0.8]), np.array([0.0, 0.0, 0.05]))
            for x in (-0.3, -0.1, 0.1, 0.3)]


def error_pose(omega: list[float], tau: list[float]) -> np.ndarray:
    E = np.eye(4)
    q = rotation_quaternion(torch.tensor(omega, dtype=torch.float64))
    E[:3, :3] = quat_to_rotmat(q[None])[0].numpy()
    E[:3, 3] = tau
    return E


def test_moved_gaussians_render_as_the_corrected_pose_does():
    g = textured_scene()
    T = poses()[1]
    corrections = PoseCorrections(4, anchor=0)
    with torch.no_grad():
        corrections.deltas[1].copy_(torch.tensor([0.02, -0.03, 0.015, 0.01, -0.02, 0.005]))
        moved = corrections.moved(g, 1, T)
        direct = render(g, corrections.corrected(1, T), K).rgb
        via_gaussians = render(moved, T, K).rgb
    assert torch.allclose(direct, via_gaussians, atol=2e-3)
    assert corrections.moved(g, 0, T) is g  # the anchor never moves


@pytest.mark.slow
def test_training_recovers_a_views_pose_error_from_the_photos():
    """View 2 believed 0.8 deg and 8 mm off where it photographed from: refinement brings
    it to within half of that; without refinement nothing moves."""
    truth = textured_scene()
    true_poses = poses()
    with torch.no_grad():
        out = [render(truth, T, K) for T in true_poses]
    believed = list(true_poses)
    believed[2] = true_poses[2] @ np.linalg.inv(error_pose([0.008, -0.011, 0.004],
                                                           [0.006, -0.004, 0.003]))
    views = [View(o.rgb, o.depth, T) for o, T in zip(out, believed, strict=True)]
    rc = load_config()["reconstruct"]
    rc.update(iterations=300)
    rc["densify"] = {**rc["densify"], "from": 10_000, "until": 0}
    rc["appearance"] = {**rc["appearance"], "enabled": False}
    rc["pose_refinement"] = {**rc["pose_refinement"], "enabled": True}
    start = Gaussians(*(t.clone() for t in (truth.means, truth.quats, truth.log_scales,
                                           truth.opacity_logits, truth.sh)))
    result = train(start, views, K, rc, torch.zeros(3), anchor=0)
    refined = np.array(result.poses[2]["T_world_cam"])
    before_deg = rotation_deg(believed[2][:3, :3], true_poses[2][:3, :3])
    before_mm = 1000 * np.linalg.norm(believed[2][:3, 3] - true_poses[2][:3, 3])
    after_deg = rotation_deg(refined[:3, :3], true_poses[2][:3, :3])
    after_mm = 1000 * np.linalg.norm(refined[:3, 3] - true_poses[2][:3, 3])
    assert after_deg <= 0.5 * before_deg and after_mm <= 0.5 * before_mm, (
        before_deg, after_deg, before_mm, after_mm)
    assert result.poses[0]["rotation_deg"] == 0 and result.poses[0]["translation_mm"] == 0
