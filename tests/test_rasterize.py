"""The fast rasterizer against a slow, obviously-correct per-pixel reference: forward and
gradients; and the PLY layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from photoagent import geometry as g
from photoagent.errors import InputError
from photoagent.world import rasterize as raster
from photoagent.world.gaussians import Gaussians, read_ply, write_ply
from photoagent.world.rasterize import (
    ALPHA_MAX,
    ALPHA_MIN,
    T_MIN,
    eval_sh,
    project,
    project_torch,
    quat_to_rotmat,
    rasterize_cpu,
    rasterize_torch,
)

K = g.Intrinsics(23, 17, 20.0, 21.0, 11.3, 7.9)


def random_gaussians(n: int, seed: int, sh_degree: int = 1) -> Gaussians:
    gen = torch.Generator().manual_seed(seed)
    k = (sh_degree + 1) ** 2
    return Gaussians(
        means=torch.rand(n, 3, generator=gen) * torch.tensor([1.2, 0.9, 0.8])
        - torch.tensor([0.6, 0.45, 0.4]),
        quats=torch.randn(n, 4, generator=gen),
        log_scales=torch.log(torch.rand(n, 3, generator=gen) * 0.12 + 0.02),
        opacity_logits=torch.randn(n, generator=gen) * 1.5,
        sh=torch.randn(n, k, 3, generator=gen) * 0.6,
    )


def reference_render(gs: Gaussians, T_world_cam: np.ndarray, K: g.Intrinsics,
                     background: torch.Tensor | None = None):
    """One Gaussian and one pixel at a time, straight from the 3DGS equations."""
    bg = torch.zeros(3) if background is None else background
    T_cw = torch.as_tensor(g.invert(T_world_cam), dtype=torch.float32)
    R, t = T_cw[:3, :3], T_cw[:3, 3]
    center = torch.as_tensor(T_world_cam[:3, 3], dtype=torch.float32)
    splats = []
    for i in range(len(gs)):
        p = R @ gs.means[i] + t
        if p[2] <= 0.01:
            continue
        rot = quat_to_rotmat(gs.quats[i:i + 1])[0]
        S = torch.diag(torch.exp(gs.log_scales[i]))
        cov_cam = R @ rot @ S @ S @ rot.T @ R.T
        lim_x, lim_y = 1.3 * 0.5 * K.width / K.fx, 1.3 * 0.5 * K.height / K.fy
        tx = torch.clamp(p[0] / p[2], -lim_x, lim_x) * p[2]
        ty = torch.clamp(p[1] / p[2], -lim_y, lim_y) * p[2]
        J = torch.stack([torch.stack([K.fx / p[2], torch.zeros(()), -K.fx * tx / p[2] ** 2]),
                         torch.stack([torch.zeros(()), K.fy / p[2], -K.fy * ty / p[2] ** 2])])
        cov2d = J @ cov_cam @ J.T + 0.3 * torch.eye(2)
        if torch.det(cov2d) <= 0:
            continue
        mean = torch.stack([K.fx * p[0] / p[2] + K.cx, K.fy * p[1] / p[2] + K.cy])
        d = gs.means[i] - center
        color = eval_sh(gs.sh[i:i + 1], (d / d.norm())[None])[0]
        splats.append((p[2], mean, torch.linalg.inv(cov2d), torch.sigmoid(gs.opacity_logits[i]),
                       color))
    splats.sort(key=lambda s: float(s[0].detach()))
    rgb, depth, alpha = [], [], []
    for y in range(K.height):
        for x in range(K.width):
            T, c, dsum = torch.ones(()), torch.zeros(3), torch.zeros(())
            pix = torch.tensor([float(x), float(y)])
            for z, mean, conic, opacity, color in splats:
                d = pix - mean
                a = torch.clamp_max(opacity * torch.exp(-0.5 * d @ conic @ d), ALPHA_MAX)
                if a < ALPHA_MIN:
                    continue
                if T * (1 - a) < T_MIN:
                    break
                c = c + a * T * color
                dsum = dsum + a * T * z
                T = T * (1 - a)
            rgb.append(c + T * bg)
            alpha.append(1 - T)
            depth.append(dsum / (1 - T) if 1 - T > 1e-6 else torch.zeros(()))
    shape = (K.height, K.width)
    return (torch.stack(rgb).reshape(*shape, 3), torch.stack(depth).reshape(shape),
            torch.stack(alpha).reshape(shape))


POSES = [g.look_at([0.3, -0.2, -2.0], [0, 0, 0]), g.look_at([1.5, 0.4, 0.8], [0.1, 0, 0])]
PATHS = ["cpu-kernel", "torch", "torch-chunked"]


@pytest.fixture(params=PATHS)
def render(request, monkeypatch):
    """render() through one path: the compiled kernel's projection and compositing (built
    by the install; a missing one fails) or the torch arrays' (also with chunks of 3
    Gaussians, to exercise the carried transmittance)."""
    if request.param == "torch-chunked":
        monkeypatch.setattr(raster, "CHUNK", 3)

    def fn(gs, pose, K, background=None):
        bg = torch.zeros(3) if background is None else background
        if request.param == "cpu-kernel":
            return rasterize_cpu(project(gs, pose, K), K.width, K.height, bg)
        return rasterize_torch(project_torch(gs, pose, K), K.width, K.height, bg)

    return fn


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("pose", POSES)
def test_forward_matches_the_per_pixel_reference(seed, pose, render):
    gs = random_gaussians(14, seed)
    fast = render(gs, pose, K)
    rgb, depth, alpha = reference_render(gs, pose, K)
    assert alpha.max() > 0.5  # the scene is in view
    assert torch.allclose(fast.rgb, rgb, atol=1e-4)
    assert torch.allclose(fast.alpha, alpha, atol=1e-4)
    assert torch.allclose(fast.depth, depth, atol=1e-3)


def test_dense_gaussians_terminate_early_like_the_reference(render):
    gs = random_gaussians(40, 5)
    gs.opacity_logits = torch.full((40,), 4.0)  # nearly opaque: transmittance runs out
    fast = render(gs, POSES[0], K)
    rgb, _, alpha = reference_render(gs, POSES[0], K)
    assert torch.allclose(fast.rgb, rgb, atol=1e-4) and torch.allclose(fast.alpha, alpha,
                                                                          atol=1e-4)


def test_gradients_match_the_reference(render):
    gs = random_gaussians(10, 3)
    bg = torch.tensor([0.1, 0.5, 0.9])
    params = [gs.means, gs.quats, gs.log_scales, gs.opacity_logits, gs.sh, bg]
    target = torch.rand(K.height, K.width, 3, generator=torch.Generator().manual_seed(9))

    def grads(fn):
        for p in params:
            p.grad = None
            p.requires_grad_(True)
        rgb, depth, alpha = fn()
        loss = ((rgb - target) ** 2).sum() + 0.1 * (depth * alpha).sum() + alpha.sum()
        loss.backward()
        return [p.grad.clone() for p in params]

    fast = grads(lambda: (lambda o: (o.rgb, o.depth, o.alpha))(render(gs, POSES[1], K, bg)))
    ref = grads(lambda: reference_render(gs, POSES[1], K, bg))
    for name, a, b in zip(["means", "quats", "log_scales", "opacity", "sh", "background"],
                          fast, ref,
                          strict=True):
        assert torch.allclose(a, b, rtol=1e-3, atol=1e-4), name
        assert a.abs().max() > 0, name


def test_background_fills_what_is_empty(render):
    gs = random_gaussians(5, 0)
    out = render(gs, g.look_at([0, 0, 5], [0, 0, 10]), K, background=torch.tensor([0.2, 0.4, 0.6]))
    assert torch.allclose(out.rgb, torch.tensor([0.2, 0.4, 0.6]).expand_as(out.rgb))
    assert out.alpha.abs().max() == 0 and out.depth.abs().max() == 0


@pytest.mark.parametrize("degree", [0, 1, 3])
def test_ply_round_trip_keeps_every_field(tmp_path, degree):
    gs = random_gaussians(50, 4, sh_degree=degree)
    write_ply(tmp_path / "g.ply", gs)
    back, notes = read_ply(tmp_path / "g.ply")
    assert notes == {} and back.sh_degree == degree
    for name in ("means", "quats", "log_scales", "opacity_logits", "sh"):
        assert torch.allclose(getattr(back, name), getattr(gs, name)), name
    header = (tmp_path / "g.ply").read_bytes().split(b"end_header")[0].decode()
    names = [line.split()[-1] for line in header.splitlines() if line.startswith("property")]
    rest = [f"f_rest_{i}" for i in range(3 * ((degree + 1) ** 2 - 1))]
    assert names == [*"xyz", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2", *rest, "opacity",
                     "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]


def test_post_sigmoid_opacity_is_detected_and_converted(tmp_path):
    gs = random_gaussians(30, 6)
    anysplat = Gaussians(gs.means, gs.quats, gs.log_scales, torch.sigmoid(gs.opacity_logits),
                         gs.sh)
    write_ply(tmp_path / "a.ply", anysplat)
    back, notes = read_ply(tmp_path / "a.ply")
    assert "post-sigmoid" in notes["opacity"]
    assert torch.allclose(back.opacity_logits, gs.opacity_logits, atol=1e-4)


def test_ply_with_missing_fields_names_them(tmp_path):
    path = tmp_path / "bad.ply"
    path.write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 1\n"
                     b"property float x\nproperty float y\nproperty float z\nend_header\n"
                     + np.zeros(3, "<f4").tobytes())
    with pytest.raises(InputError, match=r"missing 3DGS fields f_dc_0, .*rot_3"):
        read_ply(path)
    path.write_bytes(b"not a ply")
    with pytest.raises(InputError, match="not a PLY file"):
        read_ply(path)


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian"])
def test_a_ply_that_claims_more_vertices_than_it_holds_is_refused_before_allocating(
        tmp_path, fmt):
    from photoagent.world.gaussians import read_points

    path = tmp_path / "points.ply"
    path.write_bytes(f"ply\nformat {fmt} 1.0\nelement vertex 100000000000\n".encode()
                     + b"property float x\nproperty float y\nproperty float z\nend_header\n"
                     + b"0 0 0\n1 1 1\n")
    with pytest.raises(InputError, match="truncated"):
        read_points(path)


def test_kernel_and_torch_paths_agree_on_many_gaussians():
    gs = random_gaussians(3000, 7)
    big = g.Intrinsics(64, 48, 50.0, 50.0, 32.0, 24.0)
    pg = project(gs, POSES[0], big)
    a = rasterize_cpu(pg, 64, 48, torch.zeros(3))
    b = rasterize_torch(pg, 64, 48, torch.zeros(3))
    assert torch.equal(a.rgb, rasterize_cpu(pg, 64, 48, torch.zeros(3)).rgb)  # deterministic
    assert a.alpha.max() > 0.9 and math.isfinite(float(a.rgb.sum()))
    # Borderline calls (alpha at 1/255, transmittance at 1e-4) may round differently in
    # the two float32 paths: a handful of pixels, by ~1e-3.
    diff = (a.rgb - b.rgb).abs().amax(dim=-1)
    assert diff.max() < 3e-3 and (diff > 2e-4).float().mean() < 0.01
    assert (a.depth - b.depth).abs().max() < 5e-3


# Inside the cloud: some Gaussians are behind the near plane.
INSIDE = g.look_at([0.0, 0.0, -0.1], [0.0, 0.0, 1.0])


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("pose", [*POSES, INSIDE])
def test_kernel_projection_matches_the_torch_one(seed, pose):
    """Values and gradients, at the small test camera (most Gaussians off the image: the
    clamped Jacobian) and at a 320x240 one."""
    gs = random_gaussians(400, seed)
    params = [gs.means, gs.quats, gs.log_scales]
    for camera in (K, g.Intrinsics(320, 240, 300.0, 310.0, 160.2, 119.7)):
        weights = [torch.randn(shape, generator=torch.Generator().manual_seed(seed))
                   for shape in ((400, 2), (400, 3), (400,))]
        results = []
        for fn in (project, project_torch):
            for p in params:
                p.grad = None
                p.requires_grad_(True)
            pg = fn(gs, pose, camera)
            loss = sum((x * w).sum() for x, w in zip((pg.mean2d, pg.conic, pg.depth), weights,
                                                      strict=True))
            loss.backward()
            results.append([pg.mean2d.detach(), pg.conic.detach(), pg.depth.detach(),
                            pg.radius, *(p.grad.clone() for p in params)])
        radius = results[1][3]
        assert (radius > 0).any() and (pose is not INSIDE or (radius == 0).any())
        names = ["mean2d", "conic", "depth", "radius", "means", "quats", "log_scales"]
        for name, a, b in zip(names, *results, strict=True):
            assert torch.allclose(a, b, rtol=1e-5, atol=1e-5 * float(b.abs().max())), name
