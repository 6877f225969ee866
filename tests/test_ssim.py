"""The compiled SSIM kernel (photoagent/world/ssim_cpu.cpp) against the torch version it
replaces: the value and the gradient on random images of odd sizes, some smaller than
the window, for both builds; identical images give 1."""

from __future__ import annotations

import platform
import shutil
import subprocess
import sys

import pytest
import torch

from photoagent.world import rasterize
from photoagent.world import ssim as ssim_module
from photoagent.world.rasterize import KernelNotBuilt
from photoagent.world.ssim import ssim, ssim_kernel, ssim_torch

VARIANTS = ["generic"] + (["avx2"] if rasterize.cpu_has_avx2_fma() else [])
SIZES = [(37, 53), (240, 320), (8, 9), (1, 2)]


def images(height: int, width: int, seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    """A random image and a noisy copy of it (SSIM well inside (0, 1), as in training)."""
    gen = torch.Generator().manual_seed(seed)
    a = torch.rand(height, width, 3, generator=gen)
    b = (a + 0.2 * torch.randn(height, width, 3, generator=gen)).clamp(0, 1)
    return a, b


def value_and_grad(fn, a: torch.Tensor, b: torch.Tensor, **kwargs):
    x = a.clone().requires_grad_()
    value = fn(x, b, **kwargs)
    (3.0 * value).backward()  # an upstream gradient other than 1
    return value.detach(), x.grad


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("size", SIZES)
def test_the_kernel_matches_the_torch_version(variant, size):
    a, b = images(*size, seed=size[0])
    value, grad = value_and_grad(ssim, a, b, variant=variant)
    want, want_grad = value_and_grad(ssim_torch, a, b)
    assert float(value) == pytest.approx(float(want), rel=1e-5)
    # Relative to the largest gradient: a pixel's own gradient sums terms of both signs.
    assert float((grad - want_grad).abs().max()) <= 1e-5 * float(want_grad.abs().max())


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_gradient_matches_float64(variant):
    """The analytic backward against autograd of the torch version in double precision."""
    a, b = images(19, 23, seed=1)
    _, grad = value_and_grad(ssim, a, b, variant=variant)
    _, want = value_and_grad(ssim_torch, a.double(), b.double())
    assert float((grad.double() - want).abs().max()) <= 1e-5 * float(want.abs().max())


@pytest.mark.parametrize("variant", VARIANTS)
def test_identical_images_give_one(variant):
    a, _ = images(31, 17, seed=2)
    value, grad = value_and_grad(ssim, a, a.clone(), variant=variant)
    assert float(value) == pytest.approx(1.0, abs=1e-6)
    assert float(grad.abs().max()) < 1e-6  # a maximum: no gradient


def test_the_cpu_path_uses_the_chosen_build(monkeypatch):
    a, b = images(12, 10, seed=3)
    calls = []
    monkeypatch.setattr(ssim_module, "ssim_kernel",
                        lambda variant=None: calls.append(variant) or ssim_kernel("generic"))
    ssim(a, b)
    assert calls == [None]
    monkeypatch.setattr(rasterize, "cpu_has_avx2_fma", lambda: False)
    assert ssim_kernel().__name__ == "photoagent.world._ssim_cpu_generic"


def test_other_inputs_go_through_torch():
    """Float64 images, or a target that wants a gradient, take the torch version."""
    a, b = images(16, 16, seed=4)
    x, y = a.double().requires_grad_(), b.double()
    ssim(x, y).backward()
    assert x.grad is not None and x.grad.dtype == torch.float64
    target = b.clone().requires_grad_()
    ssim(a, target).backward()
    assert target.grad is not None


def test_a_missing_build_is_an_error_that_says_how_to_build_it(monkeypatch):
    monkeypatch.setattr(rasterize, "_KERNELS", {})
    # None in sys.modules makes the import fail as a missing module does.
    monkeypatch.setitem(sys.modules, "photoagent.world._ssim_cpu_generic", None)
    a, b = images(12, 10, seed=5)
    with pytest.raises(KernelNotBuilt, match=r"not built: run `make install`"):
        ssim(a, b, variant="generic")


@pytest.mark.skipif(shutil.which("objdump") is None, reason="needs objdump (binutils)")
def test_the_builds_are_compiled_for_what_their_names_say():
    def disassembly(variant: str) -> str:
        return subprocess.run(["objdump", "-d", ssim_kernel(variant).__file__],
                              capture_output=True, text=True, check=True).stdout

    generic = disassembly("generic")
    assert "ymm" not in generic and "vfmadd" not in generic  # runs on any x86-64 (or arm)
    if platform.machine() in ("x86_64", "AMD64"):  # where setup.py builds it
        avx2 = disassembly("avx2")
        assert "ymm" in avx2 and "vfmadd" in avx2
