"""The compiled CPU rasterizer comes from the install: importing it compiles nothing, the
build matching the CPU is chosen, both builds render alike, and a missing build is an
error that says how to build it."""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from photoagent import geometry as g
from photoagent.world import rasterize as raster
from photoagent.world.rasterize import KernelNotBuilt, project, rasterize_cpu, rasterize_torch
from tests.test_rasterize import POSES, random_gaussians

ROOT = Path(__file__).resolve().parent.parent
K = g.Intrinsics(40, 30, 36.0, 36.0, 19.5, 14.5)
AVX2 = raster.cpu_has_avx2_fma()

# Run in a fresh interpreter, so nothing this test process loaded counts: any way torch
# has of compiling an extension raises, then a render goes through the default kernel.
FRESH_RENDER = """
import torch.utils.cpp_extension as ext

def refuse(*args, **kwargs):
    raise AssertionError("torch.utils.cpp_extension compiled at run time")

for name in ("load", "load_inline", "_jit_compile", "_write_ninja_file_and_build_library"):
    setattr(ext, name, refuse)

from photoagent import geometry as g
from photoagent.world import rasterize as raster
from tests.test_rasterize import random_gaussians

K = g.Intrinsics(16, 12, 15.0, 15.0, 7.5, 5.5)
out = raster.render(random_gaussians(20, 0), g.look_at([0.3, -0.2, -2.0], [0, 0, 0]), K)
assert float(out.alpha.max()) > 0.5
print(raster.kernel_variant(), raster.cpu_kernel().__file__)
"""


def test_rendering_in_a_fresh_process_compiles_nothing(tmp_path):
    extensions = tmp_path / "torch_extensions"
    extensions.mkdir()
    env = {**os.environ, "TORCH_EXTENSIONS_DIR": str(extensions)}
    out = subprocess.run([sys.executable, "-c", FRESH_RENDER], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    variant, path = out.stdout.split()
    assert variant == ("avx2" if AVX2 else "generic")
    # The module is the install's shared object beside rasterize.py, not a JIT build.
    assert Path(path).parent == Path(raster.__file__).parent
    assert Path(path).name.startswith(f"_raster_cpu_{variant}.") and path.endswith(".so")
    assert list(extensions.iterdir()) == []


def test_the_generic_build_is_chosen_without_avx2(monkeypatch):
    monkeypatch.setattr(raster, "cpu_has_avx2_fma", lambda: False)
    assert raster.kernel_variant() == "generic"
    assert raster.cpu_kernel().__name__ == "photoagent.world._raster_cpu_generic"
    monkeypatch.setattr(raster, "cpu_has_avx2_fma", lambda: True)
    assert raster.kernel_variant() == "avx2"
    assert raster.cpu_kernel().__name__ == "photoagent.world._raster_cpu_avx2"


def test_render_on_the_cpu_uses_the_chosen_build(monkeypatch):
    calls = []
    generic = raster.cpu_kernel("generic")

    class Spy:
        def __getattr__(self, name):
            def call(*args):
                calls.append(name)
                return getattr(generic, name)(*args)

            return call

    monkeypatch.setattr(raster, "cpu_has_avx2_fma", lambda: False)
    monkeypatch.setitem(raster._KERNELS, "photoagent.world._raster_cpu_generic", Spy())
    gs = random_gaussians(14, 0)
    gs.means.requires_grad_(True)
    raster.render(gs, POSES[0], K).rgb.sum().backward()
    assert calls == ["project_forward", "forward", "backward", "project_backward"]


@pytest.mark.skipif(not AVX2, reason="this CPU has no AVX2 + FMA to run that build on")
@pytest.mark.parametrize("seed", [0, 1])
def test_both_builds_match_the_torch_reference(seed):
    gs = random_gaussians(30, seed)
    bg = torch.tensor([0.1, 0.5, 0.9])
    pg = project(gs, POSES[seed], K)
    ref = rasterize_torch(pg, K.width, K.height, bg)
    assert ref.alpha.max() > 0.5  # the scene is in view

    def composited(out: raster.RenderOutput) -> dict[str, torch.Tensor]:
        # Depth as composited (sum of w z): the expected depth divides it by alpha, which
        # magnifies float32 rounding where alpha is small.
        return {"rgb": out.rgb, "alpha": out.alpha, "depth x alpha": out.depth * out.alpha}

    want = composited(ref)
    got = {v: composited(rasterize_cpu(pg, K.width, K.height, bg, variant=v))
           for v in raster.KERNEL_VARIANTS}
    for variant, out in got.items():
        for name, image in out.items():
            diff = float((image - want[name]).abs().max())
            assert diff < 1e-5, (variant, name, diff)
            assert float((image - got["generic"][name]).abs().max()) < 1e-5, (variant, name)


@pytest.mark.skipif(not AVX2, reason="this CPU has no AVX2 + FMA to run that build on")
def test_both_builds_give_the_same_gradients():
    gs = random_gaussians(30, 2)
    target = torch.rand(K.height, K.width, 3, generator=torch.Generator().manual_seed(1))

    def grads(variant: str) -> list[torch.Tensor]:
        params = [gs.means, gs.quats, gs.log_scales, gs.opacity_logits, gs.sh]
        for p in params:
            p.grad = None
            p.requires_grad_(True)
        out = rasterize_cpu(project(gs, POSES[0], K), K.width, K.height, torch.zeros(3),
                            variant=variant)
        (((out.rgb - target) ** 2).sum() + out.alpha.sum()).backward()
        return [p.grad.clone() for p in params]

    for a, b in zip(grads("avx2"), grads("generic"), strict=True):
        assert a.abs().max() > 0
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-5)


def test_a_missing_build_is_an_error_that_says_how_to_build_it(monkeypatch):
    monkeypatch.setattr(raster, "cpu_has_avx2_fma", lambda: False)
    monkeypatch.setattr(raster, "_KERNELS", {})
    # None in sys.modules makes the import fail as a missing module does.
    monkeypatch.setitem(sys.modules, "photoagent.world._raster_cpu_generic", None)
    with pytest.raises(KernelNotBuilt, match=r"not built: run `make install`"):
        raster.render(random_gaussians(5, 0), POSES[0], K)


@pytest.mark.skipif(shutil.which("objdump") is None, reason="needs objdump (binutils)")
def test_the_builds_are_compiled_for_what_their_names_say():
    def disassembly(variant: str) -> str:
        path = raster.cpu_kernel(variant).__file__
        return subprocess.run(["objdump", "-d", path], capture_output=True, text=True,
                              check=True).stdout

    generic = disassembly("generic")
    assert "ymm" not in generic and "vfmadd" not in generic  # runs on any x86-64 (or arm)
    if platform.machine() in ("x86_64", "AMD64"):  # where setup.py builds it
        avx2 = disassembly("avx2")
        assert "ymm" in avx2 and "vfmadd" in avx2
