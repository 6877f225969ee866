"""Builds the C++ CPU rasterizer when the project is installed; the metadata is in
pyproject.toml.

One source (photoagent/world/raster_cpu.cpp), two extension modules, so that an install
runs on any CPU of its architecture rather than only the one that built it (as
-march=native did):
  photoagent.world._raster_cpu_avx2     AVX2 + FMA (x86-64 only): the 8 pixels of a
                                        tile row fill one 256-bit register
  photoagent.world._raster_cpu_generic  the compiler's baseline for the architecture
rasterize.py picks one at run time from the CPU's flags.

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

SOURCE = "photoagent/world/raster_cpu.cpp"
# -g0: Python's CFLAGS ask for debug info, which for torch's headers is tens of MB and
# slows the compile; the kernel is debugged against the torch reference instead.
COMMON = ["-O3", "-fopenmp", "-g0"]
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
        CppExtension(f"photoagent.world._raster_cpu_{name}", [SOURCE],
                     extra_compile_args=COMMON + flags, extra_link_args=["-fopenmp"])
        for name, flags in VARIANTS.items()
    ],
    # No ninja: each variant is one source file, which ninja cannot split across cores,
    # and without it setuptools skips variants already up to date.
    cmdclass={"build_ext": BuildVariants.with_options(use_ninja=False)},
)
