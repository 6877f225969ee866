"""Builds the C++ CPU kernels when the project is installed; the metadata is in
pyproject.toml.

Two sources, the rasterizer (photoagent/world/raster_cpu.cpp) and the SSIM loss
(photoagent/world/ssim_cpu.cpp), each as two extension modules, so that an install runs
on any CPU of its architecture rather than only the one that built it (as -march=native
did):
  photoagent.world._raster_cpu_avx2     AVX2 + FMA (x86-64 only): the 8 pixels of a
                                        tile row fill one 256-bit register
  photoagent.world._raster_cpu_generic  the compiler's baseline for the architecture
  photoagent.world._ssim_cpu_avx2       the same two builds of the SSIM loss
  photoagent.world._ssim_cpu_generic
rasterize.py and ssim.py pick one at run time from the CPU's flags.

It compiles against the torch already installed (the kernel links to it), so build
without isolation: `pip install -e . --no-build-isolation` (`make install` does).
"""

from __future__ import annotations

import os
import platform

from setuptools import setup

try:
    from torch.utils.cpp_extension import BuildExtension, CppExtension
except ImportError as e:
    raise SystemExit(
        "photoagent's CPU rasterizer compiles against the installed torch: install torch "
        "first, then `pip install -e . --no-build-isolation` (or run `make install`)"
    ) from e

SOURCES = {"raster_cpu": "photoagent/world/raster_cpu.cpp",
           "ssim_cpu": "photoagent/world/ssim_cpu.cpp"}
# -fno-trapping-math: the kernel runs with floating-point traps off (as everything does),
# and saying so lets GCC if-convert the 8-lane loops, computing a lane's arithmetic even
# where a select then drops it; without it the AVX2 build's lane loops stay scalar (only
# AVX-512's masks got round that). It changes no result: no reassociation, same rounding.
# Python's own CFLAGS come first: -fno-wrapv and -g0 undo their -fwrapv and -g, so the
# kernel compiles as the JIT build did (C++'s usual signed arithmetic; no debug info for
# torch's headers, which only slows the build).
COMMON = ["-O3", "-fopenmp", "-fno-trapping-math", "-fno-wrapv", "-g0"]
VARIANTS = {"generic": []}
if platform.machine().lower() in ("x86_64", "amd64"):
    VARIANTS["avx2"] = ["-mavx2", "-mfma"]


class BuildVariants(BuildExtension):
    """BuildExtension with an object directory per extension: both variants compile the
    same source, and distutils names the object after the source, so in one directory
    the second variant's raster_cpu.o would overwrite the first's."""

    def build_extension(self, ext) -> None:
        base = self.build_temp
        self.build_temp = os.path.join(base, ext.name.rsplit(".", 1)[-1])
        try:
            super().build_extension(ext)
        finally:
            self.build_temp = base


setup(
    ext_modules=[
        CppExtension(f"photoagent.world._{kernel}_{name}", [source],
                     extra_compile_args=COMMON + flags, extra_link_args=["-fopenmp"])
        for kernel, source in SOURCES.items() for name, flags in VARIANTS.items()
    ],
    # No ninja: each variant is one source file, so ninja would run the same single
    # compiler command; the plain distutils compile is as fast and needs no build tool.
    cmdclass={"build_ext": BuildVariants.with_options(use_ninja=False)},
)
