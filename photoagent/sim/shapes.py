"""Objects pybullet_data does not ship, generated from code: banana, can, open box / bin,
debris, truck, shelf, whiteboard, book, cleaning robot and a humanoid with a head.

A generator returns parts in the object's own frame: origin at the centre of its
footprint on the support, z up, front along +x (so `front_deg: 0` in the scene file).
`color` replaces the main colour. Meshes are written as OBJ files to a cache folder named
by their content, so the same parameters give the same file.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

Color = tuple[float, float, float, float]


@dataclass(frozen=True)
class Part:
    geom: Literal["box", "cylinder", "sphere", "mesh"]
    size: tuple[float, ...]  # box: half extents; cylinder: radius, length; sphere: radius
    position: tuple[float, float, float]  # in the object frame
    rgba: Color
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    mesh_file: str | None = None
    collide: bool = True


@dataclass
class Parts:
    parts: list[Part] = field(default_factory=list)
    head: list[int] = field(default_factory=list)  # a figure's head: indices into parts

    def box(self, size, center, rgba, quat=(1.0, 0, 0, 0)) -> None:
        half = tuple(0.5 * float(s) for s in size)
        self.parts.append(Part("box", half, tuple(map(float, center)), _rgba(rgba), quat))

    def cylinder(self, radius, length, center, rgba, quat=(1.0, 0, 0, 0)) -> None:
        self.parts.append(
            Part("cylinder", (radius, length), tuple(map(float, center)), _rgba(rgba), quat)
        )

    def sphere(self, radius, center, rgba) -> None:
        self.parts.append(Part("sphere", (radius,), tuple(map(float, center)), _rgba(rgba)))


def _rgba(c) -> Color:
    c = list(map(float, c))
    return (c[0], c[1], c[2], c[3] if len(c) > 3 else 1.0)


def _quat_about(axis: str, angle: float) -> tuple[float, float, float, float]:
    a = {"x": np.array([1.0, 0, 0]), "y": np.array([0, 1.0, 0]), "z": np.array([0, 0, 1.0])}[axis]
    half = angle / 2
    return (math.cos(half), *(math.sin(half) * a))


ALONG_X = _quat_about("y", math.pi / 2)  # a cylinder's axis along x
ALONG_Y = _quat_about("x", math.pi / 2)  # a cylinder's axis along y


def banana(p: dict[str, Any], color: Color | None) -> Parts:
    """A curved, tapered tube swept along an arc in the xz-plane, lying on the support."""
    length, radius = p.get("length", 0.19), p.get("radius", 0.018)
    bend = math.radians(p.get("bend_deg", 60))
    rgba = color or (0.95, 0.8, 0.15, 1.0)
    arc_radius = length / bend
    rings, segments = 24, 12
    side = np.array([0.0, 1.0, 0.0])
    vertices, faces = [], []
    for i in range(rings + 1):
        t = i / rings
        a = -bend / 2 + t * bend
        centre = np.array([arc_radius * math.sin(a), 0.0, arc_radius * (1 - math.cos(a))])
        tangent = np.array([math.cos(a), 0.0, math.sin(a)])
        normal = np.cross(tangent, [0.0, 1.0, 0.0])
        r = radius * max(0.15, math.sin(math.pi * t) ** 0.5)
        for k in range(segments):
            phi = 2 * math.pi * k / segments
            vertices.append(centre + r * (math.cos(phi) * normal + math.sin(phi) * side))
    for i in range(rings):
        for k in range(segments):
            a, b = i * segments + k, i * segments + (k + 1) % segments
            faces += [(a, b, b + segments), (a, b + segments, a + segments)]
    v = np.array(vertices)
    v[:, 2] -= v[:, 2].min()
    v[:, 0] -= 0.5 * (v[:, 0].min() + v[:, 0].max())
    parts = Parts()
    parts.parts.append(Part("mesh", (1.0, 1.0, 1.0), (0.0, 0.0, 0.0), _rgba(rgba),
                            mesh_file=str(write_obj(v, faces))))
    return parts


def block(p: dict[str, Any], color: Color | None) -> Parts:
    """A plain box: a wall, a backdrop, a napkin, a crate."""
    w, d, h = p.get("size", (0.1, 0.1, 0.1))
    parts = Parts()
    parts.box((w, d, h), (0, 0, h / 2), color or (0.8, 0.8, 0.8, 1))
    return parts


def can(p: dict[str, Any], color: Color | None) -> Parts:
    radius, height = p.get("radius", 0.033), p.get("height", 0.12)
    parts = Parts()
    parts.cylinder(radius, height * 0.94, (0, 0, height * 0.47), color or (0.8, 0.1, 0.1, 1))
    parts.cylinder(radius * 0.96, height * 0.06, (0, 0, height * 0.97), (0.78, 0.78, 0.8, 1))
    return parts


def open_box(p: dict[str, Any], color: Color | None) -> Parts:
    """A box open at the top: a bottom and four walls (also the robot dog's box and bins)."""
    w, d, h = p.get("size", (0.25, 0.2, 0.15))
    wall = p.get("wall", 0.01)
    rgba = color or (0.6, 0.45, 0.28, 1)
    parts = Parts()
    parts.box((w, d, wall), (0, 0, wall / 2), rgba)
    for sign in (-1, 1):
        parts.box((wall, d, h), (sign * (w - wall) / 2, 0, h / 2), rgba)
        parts.box((w - 2 * wall, wall, h), (0, sign * (d - wall) / 2, h / 2), rgba)
    return parts


def debris(p: dict[str, Any], color: Color | None) -> Parts:
    """A few small pieces in a footprint of `spread` (contents of a bin or a box)."""
    rng = np.random.default_rng(p.get("seed", 1))
    spread, count = p.get("spread", 0.12), p.get("count", 5)
    palette = [(0.2, 0.6, 0.9, 1), (0.9, 0.3, 0.2, 1), (0.3, 0.8, 0.3, 1), (0.9, 0.9, 0.9, 1),
               (0.5, 0.3, 0.7, 1)]
    parts = Parts()
    for i in range(count):
        x, y = rng.uniform(-spread / 2, spread / 2, 2)
        s = rng.uniform(0.02, 0.035)
        if i % 2:
            parts.sphere(s / 2, (x, y, s / 2), color or palette[i % len(palette)])
        else:
            parts.box((s, s * 1.3, s), (x, y, s / 2), color or palette[i % len(palette)],
                      _quat_about("z", rng.uniform(0, math.pi)))
    return parts


def truck(p: dict[str, Any], color: Color | None) -> Parts:
    """A lorry with its cab at +x (its front)."""
    length = p.get("length", 0.6)
    s = length / 0.6
    rgba = color or (0.85, 0.25, 0.15, 1)
    parts = Parts()
    wheel_r, width = 0.05 * s, 0.22 * s
    parts.box((0.4 * s, width, 0.2 * s), (-0.08 * s, 0, wheel_r + 0.12 * s), (0.85, 0.85, 0.8, 1))
    parts.box((0.16 * s, width, 0.16 * s), (0.21 * s, 0, wheel_r + 0.1 * s), rgba)
    parts.box((0.02 * s, width * 0.8, 0.07 * s), (0.29 * s, 0, wheel_r + 0.13 * s),
              (0.2, 0.3, 0.4, 1))  # windscreen
    parts.box((0.58 * s, width * 0.9, 0.03 * s), (0, 0, wheel_r + 0.01 * s), (0.2, 0.2, 0.2, 1))
    for x in (-0.2 * s, 0.0, 0.2 * s):
        for y in (-width / 2, width / 2):
            parts.cylinder(wheel_r, 0.04 * s, (x, y, wheel_r), (0.08, 0.08, 0.08, 1), ALONG_Y)
    return parts


def shelf(p: dict[str, Any], color: Color | None) -> Parts:
    w, d, h = p.get("size", (0.8, 0.3, 1.6))
    levels = p.get("levels", 4)
    rgba = color or (0.45, 0.33, 0.22, 1)
    parts = Parts()
    for sign in (-1, 1):
        parts.box((d, 0.02, h), (0, sign * (w / 2 - 0.01), h / 2), rgba)
    parts.box((0.01, w, h), (-d / 2 + 0.005, 0, h / 2), rgba)
    rng = np.random.default_rng(p.get("seed", 2))
    for i in range(levels):
        z = 0.05 + i * (h - 0.08) / max(levels - 1, 1)
        parts.box((d, w - 0.04, 0.02), (0, 0, z), rgba)
        if i < levels - 1:
            y = -w / 2 + 0.06
            while y < w / 2 - 0.08:  # books on the shelf
                t, hh = rng.uniform(0.02, 0.05), rng.uniform(0.15, 0.25)
                c = (*rng.uniform(0.1, 0.9, 3), 1.0)
                parts.box((d * 0.7, t, hh), (0, y + t / 2, z + 0.01 + hh / 2), c)
                y += t + 0.005
    return parts


def whiteboard(p: dict[str, Any], color: Color | None) -> Parts:
    w, h, bottom = p.get("width", 1.2), p.get("height", 0.9), p.get("bottom", 0.8)
    parts = Parts()
    parts.box((0.03, w, h), (0, 0, bottom + h / 2), color or (0.96, 0.96, 0.96, 1))
    parts.box((0.04, w + 0.04, 0.03), (0, 0, bottom + h + 0.015), (0.6, 0.6, 0.65, 1))
    parts.box((0.04, w + 0.04, 0.03), (0, 0, bottom - 0.015), (0.6, 0.6, 0.65, 1))
    for sign in (-1, 1):
        parts.box((0.04, 0.04, bottom), (0, sign * w / 2, bottom / 2), (0.6, 0.6, 0.65, 1))
    for i, c in enumerate([(0.1, 0.2, 0.8, 1), (0.8, 0.1, 0.1, 1), (0.1, 0.6, 0.2, 1)]):
        parts.box((0.005, 0.4, 0.02), (0.02, -0.3 + 0.1 * i, bottom + h * (0.7 - 0.15 * i)), c)
    return parts


def book(p: dict[str, Any], color: Color | None) -> Parts:
    w, d, t = p.get("size", (0.15, 0.22, 0.03))
    parts = Parts()
    parts.box((w, d, t), (0, 0, t / 2), color or (0.2, 0.35, 0.7, 1))
    parts.box((w - 0.01, d - 0.004, t * 0.8), (0.006, 0, t / 2), (0.95, 0.93, 0.85, 1))
    return parts


def cleaning_robot(p: dict[str, Any], color: Color | None) -> Parts:
    """A disc-shaped floor cleaner; its cabin (an open bin) is a separate object on top."""
    radius, height = p.get("radius", 0.17), p.get("height", 0.08)
    parts = Parts()
    parts.cylinder(radius, height, (0, 0, height / 2), color or (0.25, 0.25, 0.28, 1))
    parts.cylinder(radius * 0.3, 0.01, (radius * 0.55, 0, height + 0.005), (0.1, 0.5, 0.9, 1))
    return parts


def humanoid(p: dict[str, Any], color: Color | None) -> Parts:
    """A person (or doll) facing +x: legs, torso, arms, neck, a head with eyes and a nose,
    hair at the back, so the facing is visible from any side."""
    height = p.get("height", 1.65)
    s = height / 1.65
    seated = p.get("seated", False)
    shirt = color or (0.3, 0.45, 0.75, 1)
    skin, trousers, hair = (0.92, 0.75, 0.62, 1), (0.2, 0.2, 0.3, 1), (0.25, 0.15, 0.08, 1)
    parts = Parts()
    hip = (0.45 if seated else 0.85) * s
    if seated:
        parts.box((0.42 * s, 0.4 * s, 0.45 * s), (-0.05 * s, 0, 0.225 * s), (0.35, 0.25, 0.2, 1))
        for y in (-0.1 * s, 0.1 * s):
            parts.cylinder(0.06 * s, 0.4 * s, (0.15 * s, y, hip), trousers, ALONG_X)
    else:
        for y in (-0.1 * s, 0.1 * s):
            parts.cylinder(0.065 * s, hip, (0, y, hip / 2), trousers)
    torso = 0.55 * s
    parts.box((0.22 * s, 0.38 * s, torso), (0, 0, hip + torso / 2), shirt)
    for y in (-0.24 * s, 0.24 * s):
        parts.cylinder(0.045 * s, 0.55 * s, (0, y, hip + torso - 0.28 * s), shirt)
    neck_z = hip + torso
    parts.cylinder(0.05 * s, 0.08 * s, (0, 0, neck_z + 0.04 * s), skin)
    head_r, head_z = 0.11 * s, neck_z + 0.08 * s + 0.11 * s
    first = len(parts.parts)
    parts.sphere(head_r, (0, 0, head_z), skin)
    parts.sphere(head_r * 0.97, (-0.03 * s, 0, head_z + 0.025 * s), hair)
    for y in (-0.04 * s, 0.04 * s):
        parts.sphere(0.015 * s, (head_r * 0.92, y, head_z + 0.02 * s), (0.1, 0.1, 0.1, 1))
    parts.sphere(0.02 * s, (head_r, 0, head_z - 0.01 * s), (0.85, 0.6, 0.5, 1))
    parts.box((0.01 * s, 0.05 * s, 0.01 * s), (head_r * 0.9, 0, head_z - 0.05 * s),
              (0.7, 0.3, 0.3, 1))
    parts.head = list(range(first, len(parts.parts)))
    return parts


GENERATORS: dict[str, Callable[[dict[str, Any], Color | None], Parts]] = {
    "banana": banana,
    "block": block,
    "can": can,
    "open_box": open_box,
    "debris": debris,
    "truck": truck,
    "shelf": shelf,
    "whiteboard": whiteboard,
    "book": book,
    "cleaning_robot": cleaning_robot,
    "humanoid": humanoid,
}


def write_obj(vertices: np.ndarray, faces: list[tuple[int, int, int]]) -> Path:
    """Write a triangle mesh as OBJ into the cache, named by its content."""
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    text = "\n".join(lines) + "\n"
    folder = Path(tempfile.gettempdir()) / "photoagent-meshes"
    folder.mkdir(exist_ok=True)
    path = folder / f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.obj"
    if not path.exists():
        tmp = path.with_suffix(f".{np.random.default_rng().integers(1 << 30)}.tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path
