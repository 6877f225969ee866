"""The SSIM loss of the 3DGS training loop: forward + backward of the compiled CPU kernel
(photoagent/world/ssim.py) beside the torch version it replaced, measured in the same run
(ratio), at 320x240 and 640x480, on one thread and on all of them.
Target: <= 4 ms forward + backward at 320x240 on one core.
"""

from __future__ import annotations

import os

import torch
from timing import best_of

from photoagent.world.ssim import ssim, ssim_torch


def forward_backward(fn, a: torch.Tensor, b: torch.Tensor) -> float:
    """Seconds for the loss 1 - fn(a, b) and its gradient in a (best of 50)."""

    def step() -> None:
        (1 - fn(a.clone().requires_grad_(), b)).backward()

    return best_of(step, 50, warmup=True)


def main() -> None:
    threads = [1] + ([os.cpu_count()] if (os.cpu_count() or 1) > 1 else [])
    gen = torch.Generator().manual_seed(0)
    print("SSIM forward + backward (best of 50), compiled kernel vs torch")
    for count in threads:
        torch.set_num_threads(count)  # the kernel's OpenMP follows torch's thread count
        for width, height in ((320, 240), (640, 480)):
            a = torch.rand(height, width, 3, generator=gen)
            b = (a + 0.1 * torch.randn(height, width, 3, generator=gen)).clamp(0, 1)
            ours, torch_s = forward_backward(ssim, a, b), forward_backward(ssim_torch, a, b)
            print(f"  {count} thread{'s' if count > 1 else ' '} {width}x{height}: kernel "
                  f"{1e3 * ours:6.2f} ms, torch {1e3 * torch_s:6.2f} ms "
                  f"(kernel {torch_s / ours:4.1f}x faster)")


if __name__ == "__main__":
    main()
