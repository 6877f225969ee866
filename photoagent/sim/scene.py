"""Scene files (data/scenes/*.yaml): what the simulated world holds, and seeded variants.

A scene lists objects resting on a support (a table or the floor), the lights, the arm's
base pose and where the capture arc is centred. Each object is a pybullet_data `asset`
or a generated `shape` (photoagent/sim/shapes.py). A `seed` other than 0 jitters object
positions, yaws and colours within the scene's `jitter` ranges; seed 0 is the layout as
written.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from photoagent.errors import InputError

SCENES_DIR = Path(__file__).resolve().parents[2] / "data" / "scenes"


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ObjectSpec(_Spec):
    label: str
    asset: str | None = None  # a URDF in pybullet_data, e.g. teddy_vhacd.urdf
    shape: str | None = None  # a generator in photoagent/sim/shapes.py
    params: dict[str, Any] = Field(default_factory=dict)  # generator parameters
    scale: float = Field(1.0, gt=0)
    position: list[float] = Field(min_length=2, max_length=3)  # xy on the support, or xyz
    yaw_deg: float = 0.0
    upright_rpy_deg: list[float] = Field([0.0, 0.0, 0.0], min_length=3, max_length=3)  # asset fix
    front_deg: float | None = None  # the subject's front, in its own frame; None: no front
    color: list[float] | None = Field(None, min_length=3, max_length=4)
    rests_on: str | None = None  # label of an object this one rests on (else the support)
    jitter: bool = True

    @model_validator(mode="after")
    def _one_source(self) -> ObjectSpec:
        if (self.asset is None) == (self.shape is None):
            raise ValueError("give exactly one of 'asset' or 'shape'")
        return self

    @property
    def facing_yaw_deg(self) -> float | None:
        """Direction the subject faces in the world xy-plane (DESIGN.md §3 psi), if any."""
        return None if self.front_deg is None else self.yaw_deg + self.front_deg


class SupportSpec(_Spec):
    kind: Literal["table", "floor"] = "table"
    height: float = Field(0.0, ge=0)  # top surface above the floor (table only)
    size: list[float] = Field([1.2, 0.8], min_length=2, max_length=2)
    color: list[float] = Field([0.55, 0.42, 0.3], min_length=3, max_length=4)
    # The room's walls (x, y extent and height, centred on the origin), so every view sees
    # a bounded world; None leaves the floor to the horizon.
    room: list[float] | None = Field([7.0, 7.0, 2.6], min_length=3, max_length=3)
    wall_color: list[float] = Field([0.86, 0.84, 0.8], min_length=3, max_length=4)


class LightSpec(_Spec):
    direction: list[float] = Field([0.6, -0.4, 1.0], min_length=3, max_length=3)
    ambient: float = 0.6
    diffuse: float = 0.45
    specular: float = 0.05


class RobotSpec(_Spec):
    base: list[float] = Field(min_length=3, max_length=3)  # x, y (m), yaw (deg)


class CaptureSpec(_Spec):
    """Where the initialisation arc is centred (the rough region the operator points the
    robot at), its radius, elevation and the azimuth of its middle view."""

    focus: list[float] = Field(min_length=3, max_length=3)
    radius: float = Field(gt=0)
    elevation_deg: float = 25.0
    azimuth_deg: float = 0.0


class JitterSpec(_Spec):
    position_m: float = Field(0.02, ge=0)
    yaw_deg: float = Field(10.0, ge=0)
    color: float = Field(0.06, ge=0)


class SceneSpec(_Spec):
    name: str
    description: str = ""
    instruction: str | None = None  # the paper's instruction for this scenario
    subject: str  # label of the principal subject
    support: SupportSpec = Field(default_factory=SupportSpec)
    lights: LightSpec = Field(default_factory=LightSpec)
    robot: RobotSpec
    capture: CaptureSpec
    jitter: JitterSpec = Field(default_factory=JitterSpec)
    objects: list[ObjectSpec] = Field(min_length=1)
    seed: int = 0

    @model_validator(mode="after")
    def _labels(self) -> SceneSpec:
        labels = [o.label for o in self.objects]
        if self.subject not in labels:
            raise ValueError(f"subject {self.subject!r} is not the label of an object")
        for i, o in enumerate(self.objects):
            if o.rests_on is not None and o.rests_on not in labels[:i]:
                raise ValueError(f"object {o.label!r}: 'rests_on' must name an object listed "
                                 f"before it, got {o.rests_on!r}")
        return self


def scene_names() -> list[str]:
    """The scenes in data/scenes/, by name."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.yaml"))


def scene_path(name_or_path: str) -> Path:
    """A scene name in data/scenes/ or a path to a scene YAML."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.exists():
            raise InputError(f"{path}: scene file not found")
        return path
    candidate = SCENES_DIR / f"{name_or_path}.yaml"
    if not candidate.exists():
        known = ", ".join(scene_names())
        raise InputError(f"unknown scene {name_or_path!r}; known scenes: {known}")
    return candidate


def load_scene(name_or_path: str, seed: int = 0) -> SceneSpec:
    """Read a scene file and apply the seed's jitter."""
    path = scene_path(name_or_path)
    try:
        data = yaml.safe_load(path.read_text())
        spec = SceneSpec.model_validate(data)
    except yaml.YAMLError as e:
        raise InputError(f"{path}: not valid YAML ({e})") from None
    except ValidationError as e:
        err = e.errors()[0]
        field = ".".join(str(p) for p in err["loc"]) or "(top level)"
        raise InputError(f"{path}: field '{field}': {err['msg']}") from None
    return jittered(spec, seed)


def jittered(spec: SceneSpec, seed: int) -> SceneSpec:
    if seed == 0:
        return spec
    rng = np.random.default_rng(seed)
    j = spec.jitter
    objects = []
    for o in spec.objects:
        if not o.jitter:
            objects.append(o)
            continue
        dxy = rng.uniform(-j.position_m, j.position_m, 2)
        position = [o.position[0] + dxy[0], o.position[1] + dxy[1], *o.position[2:]]
        color = None
        if o.color is not None:
            rgb = np.clip(np.array(o.color[:3]) + rng.uniform(-j.color, j.color, 3), 0, 1)
            color = [*rgb.tolist(), *o.color[3:]]
        yaw = o.yaw_deg + rng.uniform(-j.yaw_deg, j.yaw_deg)
        objects.append(o.model_copy(update={"position": position, "yaw_deg": yaw, "color": color}))
    return spec.model_copy(update={"objects": objects, "seed": seed})


def unique_labels(labels: list[str]) -> list[str]:
    """Labels made unique with `#2`, `#3` suffixes, in order (the eval tool's keys)."""
    seen: dict[str, int] = {}
    out = []
    for label in labels:
        seen[label] = seen.get(label, 0) + 1
        out.append(label if seen[label] == 1 else f"{label}#{seen[label]}")
    return out


def object_rotation(spec: ObjectSpec) -> np.ndarray:
    """R_world_object: the asset's upright correction (roll, pitch, yaw about its own axes,
    applied first), then the yaw on the support."""
    from scipy.spatial.transform import Rotation

    upright = Rotation.from_euler("xyz", spec.upright_rpy_deg, degrees=True).as_matrix()
    c, s = math.cos(math.radians(spec.yaw_deg)), math.sin(math.radians(spec.yaw_deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]) @ upright
