"""SSIM (Wang et al. 2004) as the 3DGS training loss and the held-out metric: the mean over
pixels and channels of the SSIM map of two [H, W, 3] images, with an 11x11 Gaussian
window (sigma 1.5) zero padded at the borders.

On the CPU it runs the compiled kernel (photoagent/world/ssim_cpu.cpp, forward and an
analytic backward), built by the install in the same two variants as the rasterizer and
picked the same way; `ssim_torch` is the torch version, used on other devices and as the
kernel's reference in the tests.
"""

from __future__ import annotations

from types import ModuleType

import torch
import torch.nn.functional as F
from torch import Tensor

from photoagent.world import rasterize


def ssim_kernel(variant: str | None = None) -> ModuleType:
    """The compiled SSIM kernel (`variant` 'avx2' or 'generic', by default the one this CPU
    runs, as for the rasterizer); like the rasterizer's, a missing build is an error
    rather than a quiet switch to the slower torch version."""
    return rasterize.compiled_kernel("ssim_cpu", "SSIM", variant)


class _SSIMCPU(torch.autograd.Function):
    @staticmethod
    def forward(ctx, a: Tensor, b: Tensor, kernel: ModuleType) -> Tensor:
        a, b = a.detach().contiguous(), b.detach().contiguous()
        value, d_mu, d_xx, d_xy = kernel.forward(a, b)
        ctx.save_for_backward(a, b, d_mu, d_xx, d_xy)
        ctx.kernel = kernel  # the backward of the same build as the forward
        return value

    @staticmethod
    def backward(ctx, grad: Tensor):
        return ctx.kernel.backward(*ctx.saved_tensors, float(grad)), None, None


def ssim(a: Tensor, b: Tensor, variant: str | None = None) -> Tensor:
    """Mean SSIM of two images [H, W, 3] in [0, 1] (11x11 Gaussian window, sigma 1.5), a 0-d
    tensor; differentiable in `a`. Float32 CPU images with `b` a constant (the target)
    go through the compiled kernel (`variant` picks a build, by default the one this CPU
    runs); anything else through `ssim_torch`."""
    if (a.device.type == "cpu" and b.device.type == "cpu" and a.dtype == torch.float32
            and b.dtype == torch.float32 and not b.requires_grad):
        return _SSIMCPU.apply(a, b, ssim_kernel(variant))
    return ssim_torch(a, b)


def ssim_torch(a: Tensor, b: Tensor) -> Tensor:
    """`ssim` in torch: a separable blur by grouped conv2d, autograd for the gradient."""
    x, y = a.permute(2, 0, 1)[None], b.permute(2, 0, 1)[None]
    coords = torch.arange(11, dtype=torch.float32, device=a.device) - 5
    g1 = torch.exp(-coords**2 / (2 * 1.5**2))
    g1 = g1 / g1.sum()
    rows = g1.reshape(1, 1, 1, 11).expand(3, 1, 1, 11).contiguous().to(a.dtype)
    columns = rows.reshape(3, 1, 11, 1)

    def blur(t: Tensor) -> Tensor:  # the Gaussian window is separable: rows, then columns
        return F.conv2d(F.conv2d(t, rows, padding=(0, 5), groups=3), columns, padding=(5, 0),
                        groups=3)

    mu_x, mu_y = blur(x), blur(y)
    var_x = blur(x * x) - mu_x**2
    var_y = blur(y * y) - mu_y**2
    cov = blur(x * y) - mu_x * mu_y
    c1, c2 = 0.01**2, 0.03**2
    numerator = (2 * mu_x * mu_y + c1) * (2 * cov + c2)
    return (numerator / ((mu_x**2 + mu_y**2 + c1) * (var_x + var_y + c2))).mean()
