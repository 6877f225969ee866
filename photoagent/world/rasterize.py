"""A differentiable Gaussian rasterizer: a compiled C++ kernel on the CPU (raster_cpu.cpp,
built at install: the projection and the compositing), and the PyTorch reference below
(`project_torch`, `rasterize_torch`), which it is tested against and which runs on CUDA.

`render(gaussians, T_world_cam, intrinsics)` follows 3DGS (Kerbl et al. 2023):
EWA projection of each 3D covariance to the image, depth sorting, and front-to-back alpha
compositing per pixel with alpha clamped to 0.99, contributions under 1/255 skipped and
early termination once transmittance would fall below 1e-4.

The pixel loop of the CUDA original becomes array work with no per-pixel sort:
1. each Gaussian is listed once per image tile its 3-sigma box touches, in depth order,
   and a stable sort by tile groups the list (a short sort: one entry per tile touched);
2. every (tile pixel, Gaussian of that tile) pair is enumerated pixel-major by index
   arithmetic, so the pairs of one pixel are contiguous and in depth order;
3. pairs under 1/255 are dropped, and transmittance is a segmented cumulative sum of
   log(1 - alpha) over each pixel's run, which autograd differentiates.
Pixel centres are at integer coordinates (OpenCV).
"""

from __future__ import annotations

import functools
import importlib
import math
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np
import torch
from torch import Tensor

from photoagent.errors import PhotoAgentError
from photoagent.geometry import Intrinsics, invert
from photoagent.world.gaussians import SH_C0, Gaussians

TILE = 8
CHUNK = 4096  # Gaussians composited per pass, in depth order
NEAR = 0.01
ALPHA_MIN = 1.0 / 255.0
ALPHA_MAX = 0.99
T_MIN = 1e-4
_SH_C1 = 0.4886025119029199
_SH_C2 = (1.0925484305920792, -1.0925484305920792, 0.31539156525252005,
          -1.0925484305920792, 0.5462742152960396)
_SH_C3 = (-0.5900435899266435, 2.890611442640554, -0.4570457994644658, 0.3731763325901154,
          -0.4570457994644658, 1.445305721320277, -0.5900435899266435)


@dataclass
class RenderOutput:
    rgb: Tensor  # [H, W, 3], background composited
    depth: Tensor  # [H, W] expected z-depth of what was hit (sum w z / alpha), 0 where empty
    alpha: Tensor  # [H, W] accumulated opacity


@dataclass
class Projected:
    """Gaussians in the image: the rasterizer's input, in the camera's frame."""

    mean2d: Tensor  # [N, 2] pixels
    conic: Tensor  # [N, 3] inverse 2D covariance (a, b, c) of [[a, b], [b, c]]
    depth: Tensor  # [N] camera z
    radius: Tensor  # [N] 3-sigma radius in pixels (0: culled)
    opacity: Tensor  # [N] in (0, 1)
    color: Tensor  # [N, 3] RGB from the SH for this viewpoint


def quat_to_rotmat(q: Tensor) -> Tensor:
    """[N, 4] w, x, y, z (any norm) to [N, 3, 3]."""
    q = q / q.norm(dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    return torch.stack([
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
        2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
    ], dim=-1).reshape(-1, 3, 3)


def eval_sh(sh: Tensor, dirs: Tensor) -> Tensor:
    """RGB [N, 3] of SH coefficients [N, K, 3] (degree <= 3) towards unit `dirs` [N, 3],
    with the 3DGS +0.5 offset and clamped at 0."""
    k = sh.shape[1]
    out = SH_C0 * sh[:, 0]
    if k > 1:
        x, y, z = (dirs[:, i:i + 1] for i in range(3))
        out = out + _SH_C1 * (-y * sh[:, 1] + z * sh[:, 2] - x * sh[:, 3])
        if k > 4:
            xx, yy, zz, xy, yz, xz = x * x, y * y, z * z, x * y, y * z, x * z
            out = (out + _SH_C2[0] * xy * sh[:, 4] + _SH_C2[1] * yz * sh[:, 5]
                   + _SH_C2[2] * (2 * zz - xx - yy) * sh[:, 6] + _SH_C2[3] * xz * sh[:, 7]
                   + _SH_C2[4] * (xx - yy) * sh[:, 8])
            if k > 9:
                out = (out + _SH_C3[0] * y * (3 * xx - yy) * sh[:, 9]
                       + _SH_C3[1] * xy * z * sh[:, 10]
                       + _SH_C3[2] * y * (4 * zz - xx - yy) * sh[:, 11]
                       + _SH_C3[3] * z * (2 * zz - 3 * xx - 3 * yy) * sh[:, 12]
                       + _SH_C3[4] * x * (4 * zz - xx - yy) * sh[:, 13]
                       + _SH_C3[5] * z * (xx - yy) * sh[:, 14]
                       + _SH_C3[6] * x * (xx - 3 * yy) * sh[:, 15])
    return (out + 0.5).clamp_min(0.0)


def project(g: Gaussians, T_world_cam: np.ndarray, K: Intrinsics) -> Projected:
    """EWA projection of 3D Gaussians into the camera (differentiable): on the CPU the
    compiled kernel's (one pass over the Gaussians instead of some 60 tensor operations,
    which took about a third of a render), on other devices `project_torch`."""
    if g.means.device.type != "cpu":
        return project_torch(g, T_world_cam, K)
    R, t = _camera_from_world(T_world_cam, g.means.device)
    mean2d, conic, depth, radius = _ProjectCPU.apply(g.means, g.quats, g.log_scales, R, t,
                                                     _camera(K), cpu_kernel())
    return Projected(mean2d, conic, depth, radius, *_opacity_and_color(g, T_world_cam))


def project_torch(g: Gaussians, T_world_cam: np.ndarray, K: Intrinsics) -> Projected:
    """EWA projection of 3D Gaussians into the camera (differentiable), in tensor
    operations: the reference of the kernel's, and what runs off the CPU."""
    R, t = _camera_from_world(T_world_cam, g.means.device)
    p = g.means @ R.T + t
    z = p[:, 2]
    z_safe = torch.where(z > NEAR, z, torch.full_like(z, 1.0))
    # Clamp the Jacobian's evaluation point just outside the image (as 3DGS does), so
    # Gaussians far off-screen do not blow up.
    fx, fy, cx, cy, lim_x, lim_y = _camera(K)
    tx = (p[:, 0] / z_safe).clamp(-lim_x, lim_x)
    ty = (p[:, 1] / z_safe).clamp(-lim_y, lim_y)
    zeros = torch.zeros_like(z)
    J = torch.stack([
        fx / z_safe, zeros, -fx * tx / z_safe,
        zeros, fy / z_safe, -fy * ty / z_safe,
    ], dim=-1).reshape(-1, 2, 3)
    M = quat_to_rotmat(g.quats) * torch.exp(g.log_scales)[:, None, :]  # R S
    JW = J @ R
    JWM = JW @ M
    cov2d = JWM @ JWM.transpose(1, 2)
    a = cov2d[:, 0, 0] + 0.3  # the low-pass filter of 3DGS: at least a pixel wide
    b = cov2d[:, 0, 1]
    c = cov2d[:, 1, 1] + 0.3
    det = a * c - b * b
    det_safe = torch.where(det > 0, det, torch.ones_like(det))
    conic = torch.stack([c / det_safe, -b / det_safe, a / det_safe], dim=-1)
    mid = 0.5 * (a + c)
    lam = mid + torch.sqrt(torch.clamp(mid * mid - det, min=0.1))
    radius = torch.ceil(3.0 * torch.sqrt(lam)).detach()
    radius = torch.where((z > NEAR) & (det > 0), radius, torch.zeros_like(radius))
    mean2d = torch.stack([fx * p[:, 0] / z_safe + cx, fy * p[:, 1] / z_safe + cy], -1)
    return Projected(mean2d, conic, z, radius, *_opacity_and_color(g, T_world_cam))


def _camera_from_world(T_world_cam: np.ndarray, device: torch.device) -> tuple[Tensor, Tensor]:
    """The rotation [3, 3] and translation [3] of the camera's frame from the world's."""
    T_cam_world = torch.as_tensor(invert(np.asarray(T_world_cam, dtype=np.float64)),
                                  dtype=torch.float32, device=device)
    return T_cam_world[:3, :3], T_cam_world[:3, 3]


def _camera(K: Intrinsics) -> tuple[float, float, float, float, float, float]:
    """fx, fy, cx, cy and the bounds of x / z and y / z where the projection's Jacobian
    is evaluated: 1.3 times the image's half-extent, as in 3DGS."""
    return (K.fx, K.fy, K.cx, K.cy, 1.3 * 0.5 * K.width / K.fx, 1.3 * 0.5 * K.height / K.fy)


def _opacity_and_color(g: Gaussians, T_world_cam: np.ndarray) -> tuple[Tensor, Tensor]:
    """Opacity [N] in (0, 1), and RGB [N, 3] of the SH towards the camera centre."""
    center = torch.as_tensor(T_world_cam[:3, 3], dtype=torch.float32, device=g.means.device)
    dirs = g.means - center
    dirs = dirs / dirs.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    return torch.sigmoid(g.opacity_logits), eval_sh(g.sh, dirs)


def render(
    g: Gaussians,
    T_world_cam: np.ndarray,
    intrinsics: Intrinsics,
    background: Tensor | None = None,
) -> RenderOutput:
    """Render RGB, expected depth and alpha of the Gaussians from `T_world_cam`.

    On the CPU the compiled kernel (raster_cpu.cpp, built by the install) composites,
    deterministically for a given thread count; on other devices the array version
    `rasterize_torch` does, with the same rules.
    """
    pg = project(g, T_world_cam, intrinsics)
    if background is None:
        background = torch.zeros(3, device=g.means.device)
    return composite(pg, intrinsics.width, intrinsics.height, background)


def composite(pg: Projected, width: int, height: int, background: Tensor) -> RenderOutput:
    """Alpha-composite projected Gaussians: the compiled kernel on the CPU (an error if it
    is not built), the torch arrays on any other device."""
    if pg.mean2d.device.type == "cpu":
        return rasterize_cpu(pg, width, height, background)
    return rasterize_torch(pg, width, height, background)


def rasterize_torch(pg: Projected, width: int, height: int, background: Tensor | None = None
                    ) -> RenderOutput:
    """Composite projected Gaussians front to back, `CHUNK` of them at a time in depth
    order; pixels (and whole tiles) whose transmittance has run out are skipped in the
    chunks behind, which is where most of the work of an opaque scene would go."""
    device = pg.mean2d.device
    if background is None:
        background = torch.zeros(3, device=device)
    n_pix = width * height
    acc = torch.zeros(n_pix, device=device)
    rgb = torch.zeros(n_pix, 3, device=device)
    dep = torch.zeros(n_pix, device=device)
    log_t_carry = torch.zeros(n_pix, device=device)  # log transmittance so far
    done = torch.zeros(n_pix, dtype=torch.bool, device=device)
    for ids in _visible_in_depth_order(pg, width, height).split(CHUNK):
        pixel, gauss = _pairs(pg, ids, width, height, done)
        if not len(pixel):
            continue
        px = (pixel % width).to(pg.mean2d.dtype)
        py = torch.div(pixel, width, rounding_mode="floor").to(pg.mean2d.dtype)
        alpha = _alpha(pg, gauss, px, py)
        log1m = torch.log1p(-alpha)
        # Segmented exclusive cumulative sum over each pixel's contiguous run, in float64
        # so the running total over all runs does not eat the precision of each.
        starts = torch.ones_like(pixel, dtype=torch.bool)
        starts[1:] = pixel[1:] != pixel[:-1]
        run = torch.cumsum(starts.to(torch.int64), 0) - 1
        total = torch.cumsum(log1m.double(), 0)
        exclusive = total - log1m.double()
        log_t = (exclusive - exclusive[starts][run]).float() + log_t_carry[pixel]
        keep = (log_t + log1m).detach() >= math.log(T_MIN)  # early termination
        w = torch.where(keep, alpha * torch.exp(log_t), torch.zeros_like(alpha))
        acc = acc.index_add(0, pixel, w)
        rgb = rgb.index_add(0, pixel, w[:, None] * pg.color[gauss])
        dep = dep.index_add(0, pixel, w * pg.depth[gauss])
        log_t_carry = log_t_carry.index_add(0, pixel, torch.where(keep, log1m,
                                                                  torch.zeros_like(log1m)))
        done[pixel[~keep]] = True
    rgb = rgb + (1.0 - acc)[:, None] * background
    depth = torch.where(acc > 1e-6, dep / acc.clamp_min(1e-6), torch.zeros_like(dep))
    return RenderOutput(rgb.reshape(height, width, 3), depth.reshape(height, width),
                        acc.reshape(height, width))


def _alpha(pg: Projected, gauss: Tensor, px: Tensor, py: Tensor) -> Tensor:
    dx = px - pg.mean2d[gauss, 0]
    dy = py - pg.mean2d[gauss, 1]
    conic = pg.conic[gauss]
    power = -0.5 * (conic[:, 0] * dx * dx + conic[:, 2] * dy * dy) - conic[:, 1] * dx * dy
    return torch.clamp_max(pg.opacity[gauss] * torch.exp(torch.clamp_max(power, 0.0)), ALPHA_MAX)


class KernelNotBuilt(PhotoAgentError):
    """The compiled CPU rasterizer is missing from this install."""


KERNEL_VARIANTS = ("avx2", "generic")  # the extension modules setup.py builds
_KERNELS: dict[str, ModuleType] = {}  # by module name


@functools.cache
def cpu_has_avx2_fma() -> bool:
    """Whether this CPU runs AVX2 + FMA code. Linux's /proc/cpuinfo flags are what the
    hardware and kernel enable; torch's capability is the fallback elsewhere (it can be
    forced upwards by ATEN_CPU_CAPABILITY, so it comes second). AVX512 implies both."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return torch.backends.cpu.get_cpu_capability() in ("AVX2", "AVX512")
    for line in lines:
        if line.startswith("flags"):
            return {"avx2", "fma"} <= set(line.partition(":")[2].split())
    return False  # no x86 flags line (e.g. aarch64): the generic build


def kernel_variant() -> str:
    """The CPU kernel build this process uses, 'avx2' or 'generic' (for versions)."""
    return "avx2" if cpu_has_avx2_fma() else "generic"


def cpu_kernel(variant: str | None = None) -> ModuleType:
    """The compiled CPU rasterizer (`variant`, by default the one this CPU runs), built by
    the install; it is never compiled here, and a missing one is an error, not a quiet
    switch to the much slower torch path."""
    return compiled_kernel("raster_cpu", "rasterizer", variant)


def compiled_kernel(stem: str, what: str, variant: str | None = None) -> ModuleType:
    """The build `variant` (default: this CPU's) of the extension module
    photoagent.world._<stem>_<variant> that setup.py compiles, loaded once; KernelNotBuilt,
    naming `what` it is, when the install did not build it."""
    variant = variant or kernel_variant()
    name = f"photoagent.world._{stem}_{variant}"
    if name not in _KERNELS:
        try:
            _KERNELS[name] = importlib.import_module(name)
        except ImportError as e:
            raise KernelNotBuilt(
                f"the CPU {what} kernel ({name}) is not built: run `make install` (or "
                f"`pip install -e . --no-build-isolation`); {e}") from e
    return _KERNELS[name]


class _CompositeCPU(torch.autograd.Function):
    @staticmethod
    def forward(ctx, mean2d, conic, opacity, color, depth, radius, background, width, height,
                kernel):
        inputs = [t.detach().float().contiguous() for t in
                  (mean2d, conic, opacity, color, depth, radius, background)]
        rgb, depth_sum, alpha, *for_backward = kernel.forward(*inputs, width, height)
        # final transmittance, entries walked, depth order, tile offsets, tile entries
        ctx.save_for_backward(*inputs[:5], inputs[6], *for_backward)
        ctx.size = (width, height)
        ctx.kernel = kernel  # the backward of the same build as the forward
        return rgb, depth_sum, alpha

    @staticmethod
    def backward(ctx, grad_rgb, grad_depth_sum, grad_alpha):
        width, height = ctx.size
        saved = ctx.saved_tensors
        grads = [torch.zeros_like(like) if g is None else g.contiguous() for g, like in
                 ((grad_rgb, saved[6].new_zeros(height, width, 3)),
                  (grad_depth_sum, saved[6]), (grad_alpha, saved[6]))]
        g_mean, g_conic, g_op, g_col, g_z, g_bg = ctx.kernel.backward(
            *saved, *grads, width, height)
        return g_mean, g_conic, g_op, g_col, g_z, None, g_bg, None, None, None


class _ProjectCPU(torch.autograd.Function):
    @staticmethod
    def forward(ctx, means, quats, log_scales, R, t, camera, kernel):
        inputs = [x.detach().float().contiguous() for x in (means, quats, log_scales, R, t)]
        mean2d, conic, depth, radius = kernel.project_forward(*inputs, *camera)
        ctx.mark_non_differentiable(radius)
        ctx.save_for_backward(*inputs)
        ctx.camera, ctx.kernel = camera, kernel
        return mean2d, conic, depth, radius

    @staticmethod
    def backward(ctx, grad_mean2d, grad_conic, grad_depth, _grad_radius):
        saved = ctx.saved_tensors
        n = saved[0].shape[0]
        grads = [torch.zeros(n, *shape) if g is None else g.contiguous() for g, shape in
                 ((grad_mean2d, (2,)), (grad_conic, (3,)), (grad_depth, ()))]
        g_means, g_quats, g_scales = ctx.kernel.project_backward(*saved, *ctx.camera, *grads)
        return g_means, g_quats, g_scales, None, None, None, None


def rasterize_cpu(pg: Projected, width: int, height: int, background: Tensor,
                  variant: str | None = None) -> RenderOutput:
    """Composite with the compiled kernel; `variant` picks a build ('avx2', 'generic'),
    by default the one this CPU runs."""
    rgb, depth_sum, alpha = _CompositeCPU.apply(pg.mean2d, pg.conic, pg.opacity, pg.color,
                                                pg.depth, pg.radius, background, width, height,
                                                cpu_kernel(variant))
    depth = torch.where(alpha > 1e-6, depth_sum / alpha.clamp_min(1e-6),
                        torch.zeros_like(depth_sum))
    return RenderOutput(rgb, depth, alpha)


@torch.no_grad()
def _visible_in_depth_order(pg: Projected, width: int, height: int) -> Tensor:
    mx, my, r = pg.mean2d[:, 0], pg.mean2d[:, 1], pg.radius
    visible = ((r > 0) & (mx + r >= 0) & (mx - r <= width - 1)
               & (my + r >= 0) & (my - r <= height - 1))
    ids = torch.nonzero(visible).squeeze(1)
    return ids[torch.argsort(pg.depth[ids], stable=True)]


@torch.no_grad()
def _pairs(pg: Projected, ids: Tensor, width: int, height: int, done: Tensor
           ) -> tuple[Tensor, Tensor]:
    """(pixel, gaussian) pairs of the Gaussians `ids` (in depth order) with alpha >= 1/255
    on pixels not `done`, ordered by pixel, then by depth."""
    device = pg.mean2d.device
    tiles_x, tiles_y = -(-width // TILE), -(-height // TILE)
    empty = torch.zeros(0, dtype=torch.long, device=device)
    mx, my, r = pg.mean2d[ids, 0], pg.mean2d[ids, 1], pg.radius[ids]
    x0 = torch.clamp(torch.floor((mx - r) / TILE), 0, tiles_x - 1).long()
    x1 = torch.clamp(torch.floor((mx + r) / TILE), 0, tiles_x - 1).long()
    y0 = torch.clamp(torch.floor((my - r) / TILE), 0, tiles_y - 1).long()
    y1 = torch.clamp(torch.floor((my + r) / TILE), 0, tiles_y - 1).long()
    span_x = x1 - x0 + 1
    counts = span_x * (y1 - y0 + 1)
    # 1. One entry per (gaussian, tile), generated in depth order, grouped by tile; tiles
    #    whose pixels are all done are dropped.
    which = torch.repeat_interleave(torch.arange(len(ids), device=device), counts)
    k = torch.arange(len(which), device=device) - (torch.cumsum(counts, 0) - counts)[which]
    tile = (y0[which] + torch.div(k, span_x[which], rounding_mode="floor")) * tiles_x + (
        x0[which] + k % span_x[which])
    tile_done = _tiles_done(done, width, height, tiles_x, tiles_y)
    active = ~tile_done[tile]
    tile, which = tile[active], which[active]
    if not len(tile):
        return empty, empty
    tile, order = torch.sort(tile, stable=True)
    gauss_of_entry = ids[which[order]]
    per_tile = torch.bincount(tile, minlength=tiles_x * tiles_y)
    tile_start = torch.cumsum(per_tile, 0) - per_tile
    # 2. Every (pixel of the tile, entry of the tile) pair, pixel-major.
    block = per_tile * (TILE * TILE)
    block_tile = torch.repeat_interleave(torch.arange(len(per_tile), device=device), block)
    local = torch.arange(len(block_tile), device=device) - (torch.cumsum(block, 0) - block)[
        block_tile]
    n = per_tile[block_tile]
    pixel_in_tile = torch.div(local, n, rounding_mode="floor")
    gauss = gauss_of_entry[tile_start[block_tile] + local - pixel_in_tile * n]
    px = (block_tile % tiles_x) * TILE + pixel_in_tile % TILE
    py = torch.div(block_tile, tiles_x, rounding_mode="floor") * TILE + torch.div(
        pixel_in_tile, TILE, rounding_mode="floor")
    # 3. Keep pairs inside the image, on pixels still open, whose alpha reaches 1/255.
    inside = (px < width) & (py < height)
    pixel = torch.where(inside, py * width + px, torch.zeros_like(px))
    keep = inside & ~done[pixel]
    pixel, gauss, px, py = pixel[keep], gauss[keep], px[keep], py[keep]
    keep = _alpha(pg, gauss, px.float(), py.float()) >= ALPHA_MIN
    return pixel[keep], gauss[keep]


def _tiles_done(done: Tensor, width: int, height: int, tiles_x: int, tiles_y: int) -> Tensor:
    """[tiles] True where every pixel of the tile is done (pixels past the edge count)."""
    padded = torch.ones(tiles_y * TILE, tiles_x * TILE, dtype=torch.bool, device=done.device)
    padded[:height, :width] = done.reshape(height, width)
    return padded.reshape(tiles_y, TILE, tiles_x, TILE).all(dim=3).all(dim=1).reshape(-1)
