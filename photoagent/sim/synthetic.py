"""Training data for the perception model: random layouts drawn from the object library,
rendered from capture-like arcs, with each object's mask, label and facing as targets.

Layouts are drawn, not taken from data/scenes: the scene files are the test set and never
go into training. The library names each kind by what a person would call it (a noun of
photoagent/vocabulary.py) from its shape and size alone, never from a scene's story: a
humanoid under a metre tall is a doll, a taller one a person. Distractors are kinds that
appear in no scene file, so the model also learns what is none of the named kinds.

Frames: world z up; the camera poses are OpenCV T_world_cam; facings are yaws in the
world xy-plane (DESIGN.md §3), and `facing_rel` is the facing minus the azimuth from the
object to the camera (0: the object faces the camera).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.geometry import (
    Intrinsics,
    Spherical,
    backproject,
    facing_relative,
    spherical_to_look_at,
    trimmed_bounds,
)
from photoagent.images import crop, crop_box
from photoagent.sim.scene import (
    CaptureSpec,
    LightSpec,
    ObjectSpec,
    RobotSpec,
    SceneSpec,
    SupportSpec,
)

Params = Callable[[np.random.Generator], dict[str, Any]]


@dataclass(frozen=True)
class Kind:
    """One kind of object of the library, and how to draw an instance of it."""

    name: str  # what the model learns to call it
    draw: Params  # ObjectSpec fields (asset or shape, params, scale, upright, front)
    large: bool = False  # stands on the floor of a room, not on a table
    distractor: bool = False  # in no scene file: the model learns to tell it apart
    holds: bool = False  # has a top (or a floor inside) that small things rest on


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def _humanoid(lo: float, hi: float) -> Params:
    return lambda r: {"shape": "humanoid", "front_deg": 0.0,
                      "params": {"height": _u(r, lo, hi), "seated": bool(r.random() < 0.2)}}


LIBRARY: tuple[Kind, ...] = (
    Kind("teddy bear", lambda r: {"asset": "teddy_vhacd.urdf", "scale": _u(r, 2.2, 3.6),
                                  "upright_rpy_deg": [90.0, 0.0, 0.0], "front_deg": 90.0}),
    Kind("cup", lambda r: {"asset": "objects/mug.urdf", "scale": _u(r, 0.8, 1.3)}),
    Kind("duck", lambda r: {"asset": "duck_vhacd.urdf", "scale": _u(r, 0.8, 1.3),
                            "upright_rpy_deg": [90.0, 0.0, 0.0]}),
    Kind("tray", lambda r: {"asset": "tray/traybox.urdf", "scale": _u(r, 0.3, 0.6)},
         holds=True),
    Kind("can", lambda r: {"shape": "can", "params": {"radius": _u(r, 0.025, 0.05),
                                                      "height": _u(r, 0.08, 0.16)}}),
    Kind("bucket", lambda r: {"shape": "can", "params": {"radius": _u(r, 0.08, 0.13),
                                                         "height": _u(r, 0.2, 0.32)}}),
    Kind("book", lambda r: {"shape": "book", "params": {"size": [_u(r, 0.12, 0.2),
                                                                 _u(r, 0.17, 0.27),
                                                                 _u(r, 0.015, 0.05)]}},
         holds=True),
    Kind("banana", lambda r: {"shape": "banana", "params": {"length": _u(r, 0.15, 0.22),
                                                            "bend_deg": _u(r, 40, 75)}}),
    Kind("block", lambda r: {"shape": "block", "params": {"size": [_u(r, 0.04, 0.12)] * 3}},
         holds=True),
    Kind("napkin", lambda r: {"shape": "block", "params": {
        "size": [_u(r, 0.14, 0.26), _u(r, 0.14, 0.26), _u(r, 0.002, 0.006)]}}),
    Kind("box", lambda r: {"shape": "open_box", "params": {
        "size": [_u(r, 0.16, 0.3), _u(r, 0.14, 0.24), _u(r, 0.08, 0.16)],
        "wall": _u(r, 0.006, 0.012)}}, holds=True),
    Kind("debris", lambda r: {"shape": "debris", "params": {
        "spread": _u(r, 0.08, 0.16), "count": int(r.integers(4, 8)),
        "seed": int(r.integers(1 << 16))}}),
    Kind("doll", _humanoid(0.22, 0.45)),
    Kind("person", _humanoid(1.45, 1.9), large=True),
    Kind("truck", lambda r: {"shape": "truck", "front_deg": 0.0,
                             "params": {"length": _u(r, 0.45, 0.8)}}, large=True),
    Kind("shelf", lambda r: {"shape": "shelf", "params": {
        "size": [_u(r, 0.8, 1.2), _u(r, 0.3, 0.45), _u(r, 1.4, 2.0)],
        "seed": int(r.integers(1 << 16))}}, large=True),
    Kind("whiteboard", lambda r: {"shape": "whiteboard", "params": {
        "width": _u(r, 1.0, 1.6), "height": _u(r, 0.7, 1.0), "bottom": _u(r, 0.7, 0.9)}},
        large=True),
    Kind("cleaning robot", lambda r: {"shape": "cleaning_robot", "front_deg": 0.0, "params": {
        "radius": _u(r, 0.14, 0.2), "height": _u(r, 0.06, 0.1)}}, large=True, holds=True),
    Kind("robot dog", lambda r: {"asset": "laikago/laikago_toes_zup.urdf", "front_deg": 0.0,
                                 "scale": _u(r, 0.85, 1.15)}, large=True, holds=True),
    Kind("crate", lambda r: {"shape": "block", "params": {"size": [_u(r, 0.28, 0.5)] * 3}},
         large=True, holds=True),
    Kind("pallet", lambda r: {"shape": "block", "params": {
        "size": [_u(r, 0.7, 1.0), _u(r, 0.5, 0.7), _u(r, 0.1, 0.15)]}}, large=True,
         holds=True),
    # Distractors: kinds of no scene file.
    Kind("ball", lambda r: {"asset": "soccerball.urdf", "scale": _u(r, 0.08, 0.16)},
         distractor=True),
    Kind("toy brick", lambda r: {"asset": "lego/lego.urdf", "scale": _u(r, 1.5, 3.0)},
         distractor=True),
    Kind("toy robot", lambda r: {"asset": "r2d2.urdf", "scale": _u(r, 0.25, 0.45)},
         distractor=True),
)
KIND_NAMES: tuple[str, ...] = tuple(k.name for k in LIBRARY)
BY_NAME: dict[str, Kind] = {k.name: k for k in LIBRARY}
FACING_KINDS: frozenset[str] = frozenset(
    k.name for k in LIBRARY if "front_deg" in k.draw(np.random.default_rng(0)))
HOLDER_KINDS: frozenset[str] = frozenset(k.name for k in LIBRARY if k.holds)


def _color(rng: np.random.Generator) -> list[float]:
    """A random colour, a quarter of them greys from near black to near white: much of
    what people own is white, grey or black."""
    if rng.random() < 0.25:
        return [round(_u(rng, 0.05, 0.97), 3)] * 3
    return rng.uniform(0.05, 0.97, 3).round(3).tolist()


def random_layout(rng: np.random.Generator, index: int, rest_share: float = 0.0,
                  fronted_only: bool = False) -> SceneSpec:
    """A table top with 3 to 8 small objects, or a room floor with 1 to 3 large ones and
    up to 4 small ones beside them; random colours, lights and capture arc.

    `fronted_only`: a facing layout, 1 or 2 kinds with a front (on the floor, the large
    ones) and up to 3 small things. `rest_share`: the share of the small things that rest
    on an earlier object that holds things (a bin on a cleaning robot, a box on a robot
    dog), where there is one."""
    small = [k for k in LIBRARY if not k.large]
    large = [k for k in LIBRARY if k.large]
    on_floor = rng.random() < 0.5
    if fronted_only:  # the kinds with a front first, then things that may rest on them
        first = [k for k in (large if on_floor else small) if k.name in FACING_KINDS]
        kinds = ([first[i] for i in rng.integers(len(first), size=int(rng.integers(1, 3)))]
                 + [small[i] for i in rng.integers(len(small), size=int(rng.integers(0, 4)))])
    else:
        kinds = ([large[i] for i in rng.integers(len(large), size=int(rng.integers(1, 4)))]
                 + [small[i] for i in rng.integers(len(small), size=int(rng.integers(0, 5)))]
                 if on_floor else
                 [small[i] for i in rng.integers(len(small), size=int(rng.integers(3, 9)))])
    half = np.array([2.2, 2.2]) if on_floor else rng.uniform([0.45, 0.3], [0.7, 0.45])
    placed: list[tuple[np.ndarray, float]] = []
    objects = []
    for kind in kinds:
        fields = kind.draw(rng)
        # a scene names what an object rests on by label: only the first of a label hosts
        hosts = [o for i, o in enumerate(objects) if BY_NAME[o.label].holds
                 and all(p.label != o.label for p in objects[:i])]
        rests_on = None
        if rest_share and not kind.large and hosts and rng.random() < rest_share:
            host = hosts[int(rng.integers(len(hosts)))]
            rests_on = host.label
            xy = np.array(host.position) + rng.uniform(-0.03, 0.03, 2)
        else:
            room = 0.5 if kind.large else 0.09  # rough footprint radius (m)
            for _ in range(30):  # rejection sampling for a free spot
                xy = rng.uniform(-half + room, half - room) * (0.55 if on_floor else 0.9)
                if all(np.linalg.norm(xy - p) > room + r for p, r in placed):
                    break
            else:
                continue
            placed.append((xy, room))
        # a third keep their own look (an asset's texture, a shape's own colours), as a
        # scene shows them when it names no colour; the rest get a random one
        own_look = rng.random() < 1 / 3 or fields.get("asset") in ("soccerball.urdf",
                                                                    "r2d2.urdf")
        color = None if own_look else _color(rng)
        objects.append(ObjectSpec(label=kind.name, position=xy.round(3).tolist(),
                                  yaw_deg=_u(rng, -180, 180), color=color, rests_on=rests_on,
                                  **fields))
    height = 0.0 if on_floor else _u(rng, 0.6, 0.8)
    support = SupportSpec(kind="floor" if on_floor else "table", height=height,
                          size=(2 * half).round(3).tolist(), color=_color(rng),
                          wall_color=_color(rng))
    lights = LightSpec(direction=[_u(rng, -1, 1), _u(rng, -1, 1), _u(rng, 0.5, 1.5)],
                       ambient=_u(rng, 0.4, 0.75), diffuse=_u(rng, 0.3, 0.6),
                       specular=_u(rng, 0.0, 0.15))
    focus = objects[int(rng.integers(len(objects)))]
    aim = _u(rng, 0.1, 1.3) if on_floor else _u(rng, 0.02, 0.2)  # a body's middle to a head
    capture = CaptureSpec(focus=[*focus.position[:2], height + aim],
                          # from near enough for a close-up of one thing to far enough
                          # for the whole room
                          radius=_u(rng, 0.7, 3.2) if on_floor else _u(rng, 0.45, 1.1),
                          elevation_deg=_u(rng, 2, 45), azimuth_deg=_u(rng, -180, 180))
    return SceneSpec(name=f"synthetic-{index:05d}", subject=objects[0].label, support=support,
                     lights=lights, robot=RobotSpec(base=[5.0, 5.0, 0.0]), capture=capture,
                     objects=objects, seed=index)


@dataclass(frozen=True)
class Frame:
    """One rendered view of a layout and its per-pixel targets."""

    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] m along the optical axis, inf where nothing is
    T_world_cam: np.ndarray  # [4, 4] OpenCV camera pose
    support_z: float  # world height of the top of what the objects stand on
    labels: np.ndarray  # [H, W] int64: 0 background, 1 + the KIND_NAMES index of the kind seen
    facing_rel: np.ndarray  # [H, W] float32 radians (facing minus the azimuth to the camera)
    #                         on the pixels of kinds with a front, nan elsewhere
    instance: np.ndarray  # [H, W] int32: the object seen (index of the layout's), -1 none
    bottoms: np.ndarray  # [objects] world height of each object's underside


@dataclass(frozen=True)
class Sample:
    """One object in one rendered view, as the crop classifier sees it."""

    rgb: np.ndarray  # [S, S, 3] uint8, the crop around the object's visible pixels
    mask: np.ndarray  # [S, S] bool, its visible pixels in the crop
    extent: np.ndarray  # [3] the size (m, world x, y, z) of the box of its seen surface
    kind: int  # 1 + its KIND_NAMES index; 0 for a patch of the support (no object)
    facing_rel: float  # radians, nan where the kind has no front


def samples(frame: Frame, intrinsics: Intrinsics, size: int, min_pixels: int = 60
            ) -> Iterator[Sample]:
    """Every object of `frame` seen by at least `min_pixels` pixels."""
    for index, bottom in enumerate(frame.bottoms):
        mask = frame.instance == index
        if mask.sum() < min_pixels:
            continue
        v, u = np.nonzero(mask & np.isfinite(frame.depth))
        seen = backproject(np.stack([u + 0.5, v + 0.5], 1), frame.depth[v, u],
                           frame.T_world_cam, intrinsics)
        # as the detector measures an object: its seen points, down to its support
        lo, hi = trimmed_bounds(seen, float(bottom))
        box = crop_box(mask)
        yield Sample(crop(frame.rgb, box, size),
                     crop(mask.astype(np.uint8), box, size).astype(bool),
                     (hi - lo).astype(np.float32), int(frame.labels[v[0], u[0]]),
                     float(frame.facing_rel[v[0], u[0]]))


SUPPORT_BAND = 0.012  # m: a patch of the support lies this near its top


def support_samples(frame: Frame, intrinsics: Intrinsics, size: int,
                    rng: np.random.Generator, min_pixels: int = 60) -> Iterator[Sample]:
    """Patches of the support on one side of about half the objects of `frame` (where
    their shadows fall, or where a segmenter's labels spill past their edge), as kind 0:
    fusion makes such a patch a group of its own, and the classifier learns that it is
    no object."""
    import cv2

    free = (frame.instance < 0) & np.isfinite(frame.depth)
    for index in range(len(frame.bottoms)):
        mask = frame.instance == index
        if mask.sum() < min_pixels or rng.random() < 0.5:
            continue
        reach = int(rng.integers(4, 16))
        ring = free & cv2.dilate(mask.astype(np.uint8),
                                 np.ones((2 * reach + 1, 2 * reach + 1), np.uint8)).astype(bool)
        v, u = np.nonzero(ring)
        rows, cols = np.nonzero(mask)
        angle = rng.uniform(0, 2 * math.pi)
        side = (u - cols.mean()) * math.cos(angle) + (v - rows.mean()) * math.sin(angle) > 0
        v, u = v[side], u[side]
        points = backproject(np.stack([u + 0.5, v + 0.5], 1), frame.depth[v, u],
                             frame.T_world_cam, intrinsics)
        on_support = np.abs(points[:, 2] - frame.support_z) < SUPPORT_BAND
        if on_support.sum() < min_pixels:
            continue
        patch = np.zeros_like(mask)
        patch[v[on_support], u[on_support]] = True
        lo, hi = trimmed_bounds(points[on_support])
        box = crop_box(patch)
        yield Sample(crop(frame.rgb, box, size),
                     crop(patch.astype(np.uint8), box, size).astype(bool),
                     (hi - lo).astype(np.float32), 0, float("nan"))


def frames(scene: SceneSpec, intrinsics: Intrinsics, views: int, rng: np.random.Generator
           ) -> Iterator[Frame]:
    """`views` renders on an arc around the scene's capture focus (azimuths over 90 deg,
    radius and elevation jittered), as capture takes them."""
    from photoagent.sim.world import SimWorld

    spec = scene.capture
    focus = np.array(spec.focus)
    with SimWorld(scene) as world:
        # indexed by the render's instance ids; the last entry answers id -1 (no object)
        kind = np.array([KIND_NAMES.index(o.label) + 1 for o in world.objects] + [0])
        bottoms = np.array([o.center[2] - o.extent[2] / 2 for o in world.objects])
        for _ in range(views):
            x = Spherical(spec.radius * _u(rng, 0.8, 1.25),
                          math.radians(spec.azimuth_deg + _u(rng, -45, 45)),
                          math.radians(float(np.clip(spec.elevation_deg + _u(rng, -10, 10),
                                                     0, 70))))
            T = spherical_to_look_at(focus, x, 0.0)
            render = world.render(T, intrinsics)
            facing = np.array([np.nan if o.facing_yaw_deg is None else
                               facing_relative(math.radians(o.facing_yaw_deg), o.center, T)
                               for o in world.objects] + [np.nan], np.float32)
            yield Frame(render.rgb, render.depth, T, world.support_top, kind[render.instance],
                        facing[render.instance], render.instance, bottoms)
