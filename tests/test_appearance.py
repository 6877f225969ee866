"""Photo sets: per-view colour transforms, the appearance-compensated held-out figure,
iterations scaled to the views, and the sky shell. Small synthetic scenes, seconds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from photoagent.config import load_config
from photoagent.geometry import Intrinsics, look_at
from photoagent.world.appearance import apply_affine, fit_affine, relative_gains
from photoagent.world.gaussians import Gaussians
from photoagent.world.heldout import check_heldout
from photoagent.world.init import RGBDView, sky_shell, with_sky_shell
from photoagent.world.rasterize import render
from photoagent.world.train import View, nearest_view, planned_iterations, train

K = Intrinsics(48, 36, 45.0, 45.0, 24.0, 18.0)
GAIN = torch.tensor([1.25, 0.9, 1.1])


def textured_plane() -> Gaussians:
    """A 12x12 checker of coloured Gaussians on the plane z = 0 (world, metres)."""
    u, v = np.meshgrid(np.linspace(-0.3, 0.3, 12), np.linspace(-0.3, 0.3, 12))
    points = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], axis=1)
    rng = np.random.default_rng(1)
    colors = rng.uniform(0.2, 0.7, (len(points), 3))
    return Gaussians.from_points(points, colors, 0.03, sh_degree=0, opacity=0.95)


def poses() -> list[np.ndarray]:
    return [look_at(np.array([x, -0.2, 1.0]), np.zeros(3)) for x in (-0.3, -0.1, 0.1, 0.3)]


def conf(**changes) -> dict:
    rc = load_config()["reconstruct"]
    rc.update(changes)
    rc["densify"] = {**rc["densify"], "from": 10_000, "until": 0}  # no densification
    rc["appearance"] = {**rc["appearance"], "enabled": True}  # `auto`: for photo sets
    return rc


@pytest.mark.slow
def test_a_view_with_scaled_colours_is_fitted_by_its_transform_and_the_anchor_kept():
    truth = textured_plane()
    background = torch.zeros(3)
    with torch.no_grad():
        images = [render(truth, T, K, background).rgb for T in poses()]
    images[2] = images[2] * GAIN  # view 2 was exposed and white-balanced differently
    views = [View(rgb, None, T) for rgb, T in zip(images, poses(), strict=True)]
    start = Gaussians(*(t.clone() for t in (truth.means, truth.quats, truth.log_scales,
                                           truth.opacity_logits, truth.sh)))
    result = train(start, views, K, conf(iterations=240), background, anchor=0)
    anchor, scaled, plain = (result.appearance[i] for i in (0, 2, 1))
    assert anchor == {"matrix": np.eye(3).tolist(), "offset": [0.0, 0.0, 0.0]}
    # The scaled view's transform carries the gain; the others stay near identity.
    gain = np.diag(scaled["matrix"]) + 0.45 * np.asarray(scaled["offset"]) / np.diag(
        scaled["matrix"])  # an offset at the scene's mean colour acts as gain
    assert np.allclose(gain, GAIN.numpy(), atol=0.06), scaled
    assert np.allclose(plain["matrix"], np.eye(3), atol=0.05)
    # The scene keeps the anchor's colours: rendering with no transform matches view 0.
    with torch.no_grad():
        rendered = render(result.gaussians, poses()[0], K, background).rgb
    assert float((rendered - images[0]).abs().mean()) < 0.02


def test_held_out_psnr_is_reported_plain_and_after_fitting_the_views_colours():
    truth = textured_plane()
    background = torch.zeros(3)
    T = poses()[1]
    with torch.no_grad():
        rgb = render(truth, T, K, background).rgb
    view = RGBDView((rgb * GAIN).clamp(0, 1).mul(255).round().byte().numpy(), None, T)
    metrics = check_heldout(truth, view, K, background, []).metrics
    assert metrics["psnr"] < 30 < metrics["psnr_appearance"]
    assert "psnr_appearance" in metrics["compensation"]


def test_fit_affine_recovers_a_colour_transform():
    rgb = torch.rand(500, 3)
    transform = torch.tensor([[1.2, 0.1, 0.0, 0.05], [0.0, 0.9, 0.0, -0.02],
                              [0.05, 0.0, 1.1, 0.0]])
    assert torch.allclose(fit_affine(rgb, apply_affine(rgb, transform)), transform, atol=1e-4)


def test_auto_iterations_scale_with_views_and_pixels_within_the_floor_and_cap():
    rc = load_config(cli_overrides=["reconstruct.iterations=auto"])["reconstruct"]
    auto = rc["auto_iterations"]

    def views(count: int, height: int, width: int) -> list[View]:
        return [View(torch.zeros(height, width, 3), None, np.eye(4))] * count

    side = int(np.sqrt(auto["reference_pixels"]))
    many = int(max(auto["min"], auto["max"]) // auto["passes"] // 2)
    assert planned_iterations(rc, views(many, side, side)) == pytest.approx(
        auto["passes"] * many, abs=1)
    assert planned_iterations(rc, views(many, 2 * side, 2 * side)) == pytest.approx(
        min(auto["max"], 2 * auto["passes"] * many), abs=2)
    assert planned_iterations(rc, views(1, side, side)) == auto["min"]
    assert planned_iterations(rc, views(10_000, side, side)) == auto["max"]
    assert planned_iterations({**rc, "iterations": 123}, views(many, side, side)) == 123


def test_the_anchor_is_the_training_view_nearest_the_held_out_one():
    views = [View(torch.zeros(1, 1, 3), None, T) for T in poses()]
    assert nearest_view(views, look_at(np.array([0.12, -0.2, 1.0]), np.zeros(3))) == 2


def test_the_sky_shell_lies_beyond_the_cameras_and_takes_the_views_colours():
    sky = np.array([40, 120, 220], np.uint8)
    views = [RGBDView(np.broadcast_to(sky, (K.height, K.width, 3)).copy(), None, T)
             for T in poses()]
    points = np.random.default_rng(0).uniform(-0.3, 0.3, (100, 3))
    conf_sky = load_config()["reconstruct"]["sky"]
    shell = sky_shell(views, [K] * len(views), points, conf_sky)
    centers = np.stack([T[:3, 3] for T in poses()])
    farthest = max(np.linalg.norm(centers - shell.center, axis=1).max(),
                   np.linalg.norm(points - shell.center, axis=1).max())
    distance = np.linalg.norm(shell.points - shell.center, axis=1)
    assert np.allclose(distance, shell.radius, rtol=1e-4) and distance.min() > 5 * farthest
    assert np.allclose(shell.colors, sky / 255.0, atol=1e-6)
    # Only directions some view sees: about the views' field of view, not the sphere.
    spacing = conf_sky["pixels"] / K.fx
    assert 10 < len(shell.points) < 0.5 * 4 * np.pi / spacing**2
    joined, record = with_sky_shell(textured_plane(), views, [K] * len(views), points,
                                    conf_sky)
    assert len(joined) == 144 + len(shell.points) == 144 + record["gaussians"]
    with torch.no_grad():  # the shell fills the frame where the plane is not
        alpha = render(joined, poses()[0], K, torch.zeros(3)).alpha
    assert float(alpha.min()) > 0.9


def plane_views(gain_of_view_2: torch.Tensor) -> list[RGBDView]:
    """The checker plane rendered with its depth from poses(), view 2 through a gain."""
    truth = textured_plane()
    views = []
    for i, T in enumerate(poses()):
        with torch.no_grad():
            out = render(truth, T, K, torch.zeros(3))
        rgb = out.rgb * (gain_of_view_2 if i == 2 else 1.0)
        depth = torch.where(out.alpha > 0.9, out.depth, torch.zeros_like(out.depth))
        views.append(RGBDView((rgb.clamp(0, 1) * 255).round().byte().numpy(),
                              depth.numpy(), T))
    return views


def test_posed_rgbd_views_learn_colour_transforms_only_when_their_colours_differ():
    """`auto` compares two views' colours of one surface: equal exposures keep one look;
    a view exposed 10% darker turns the transforms on, and its gain is what was measured."""
    from stages.reconstruct import _appearance_decision

    same = plane_views(torch.ones(3))
    assert all(np.abs(g).max() < 0.01 for g in relative_gains(same, [K] * 4))
    assert not _appearance_decision("auto", False, same, [K] * 4)["enabled"]
    darker = plane_views(torch.tensor([0.9, 0.9, 0.9]))
    gains = relative_gains(darker, [K] * 4)
    assert gains[2] == pytest.approx(np.log([0.9] * 3), abs=0.02)
    decided = _appearance_decision("auto", False, darker, [K] * 4)
    assert decided["enabled"] and decided["largest_gain"] > 0.08
    assert _appearance_decision("auto", True, same, [K] * 4)["enabled"]  # a photo set
    assert not _appearance_decision(False, False, darker, [K] * 4)["enabled"]
