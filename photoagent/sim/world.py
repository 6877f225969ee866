"""The embedded simulated world: a pybullet DIRECT client holding a scene, rendered with
the CPU TinyRenderer from any `T_world_cam` and pinhole intrinsics.

`render` returns RGB, metric z-depth and an instance mask whose values index
`world.objects` (-1 for the support, floor and robot), the equivalent of Isaac Sim's
annotators; only evaluation and the explicit `sim` detector read the mask and the truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from photoagent.geometry import (
    Intrinsics,
    invert,
    matrix_to_quat_wxyz,
    opencv_to_opengl_pose,
    quat_wxyz_to_matrix,
    quat_wxyz_to_xyzw,
)
from photoagent.sim import import_pybullet
from photoagent.sim.scene import ObjectSpec, SceneSpec, object_rotation
from photoagent.sim.shapes import GENERATORS, Part

NEAR, FAR = 0.02, 30.0


@dataclass
class SimObject:
    """One labelled object of the scene and the pybullet bodies it is made of."""

    label: str
    bodies: list[int]
    facing_yaw_deg: float | None
    center: np.ndarray  # [3] world, centre of its axis-aligned box
    extent: np.ndarray  # [3] size of its axis-aligned box (m)
    rest_height: float  # where an object put `on` it rests: its top, or an open box's floor
    head_bodies: list[int] = field(default_factory=list)  # a figure's head, its skull first


@dataclass(frozen=True)
class Render:
    rgb: np.ndarray  # [H, W, 3] uint8
    depth: np.ndarray  # [H, W] float32, z along the optical axis in metres; inf where empty
    instance: np.ndarray  # [H, W] int32, index into world.objects, -1 elsewhere


class SimWorld:
    def __init__(self, scene: SceneSpec) -> None:
        import pybullet_data

        pb = import_pybullet()
        self.pb = pb
        self.scene = scene
        self.client = pb.connect(pb.DIRECT)
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        self.objects: list[SimObject] = []
        self._body_to_object: dict[int, int] = {}
        self.support_bodies: list[int] = []
        self.arm_only_bodies: list[int] = []  # none here: every body stops the base too
        self._build_support()
        for spec in scene.objects:
            self._add_object(spec)
        # pybullet body id -> index into self.objects; -1 for support, floor and robot.
        self._instance_of_body = np.full(max(self._body_to_object, default=0) + 2, -1,
                                         dtype=np.int32)
        for body, index in self._body_to_object.items():
            self._instance_of_body[body] = index

    def head_center(self, obj: SimObject) -> np.ndarray | None:
        """[3] world: the centre of a figure's skull; None for an object with no head."""
        if not obj.head_bodies:
            return None
        position, _ = self.pb.getBasePositionAndOrientation(obj.head_bodies[0],
                                                            physicsClientId=self.client)
        return np.array(position)

    def base_allowed(self, corners: np.ndarray) -> bool:
        """In the true world the base may go anywhere; contacts are what stop it."""
        return True

    def buried(self, points: np.ndarray) -> bool:
        """The true bodies are solid: their contacts find whatever is inside them."""
        return False

    def close(self) -> None:
        if self.client is not None:
            self.pb.disconnect(self.client)
            self.client = None

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------------- building

    @property
    def support_top(self) -> float:
        return self.scene.support.height if self.scene.support.kind == "table" else 0.0

    def _build_support(self) -> None:
        pb, c = self.pb, self.client
        floor = pb.loadURDF("plane.urdf", physicsClientId=c)
        pb.changeVisualShape(floor, -1, rgbaColor=[0.78, 0.78, 0.76, 1], physicsClientId=c)
        self.support_bodies.append(floor)
        support = self.scene.support
        if support.room is not None:
            sx, sy, h = support.room
            wall = (*support.wall_color[:3], 1.0)
            for size, center in (((0.05, sy, h), (sx / 2, 0, h / 2)),
                                 ((0.05, sy, h), (-sx / 2, 0, h / 2)),
                                 ((sx, 0.05, h), (0, sy / 2, h / 2)),
                                 ((sx, 0.05, h), (0, -sy / 2, h / 2))):
                part = Part("box", tuple(s / 2 for s in size), center, wall)
                self.support_bodies.append(self._create_body(part, np.eye(3), np.zeros(3)))
        if support.kind == "table":
            w, d = support.size
            top = Part("box", (w / 2, d / 2, 0.02), (0, 0, support.height - 0.02),
                       (*support.color[:3], 1.0))
            self.support_bodies.append(self._create_body(top, np.eye(3), np.zeros(3)))
            for sx in (-1, 1):
                for sy in (-1, 1):
                    leg = Part("box", (0.025, 0.025, (support.height - 0.04) / 2),
                               (sx * (w / 2 - 0.05), sy * (d / 2 - 0.05),
                                (support.height - 0.04) / 2), (0.3, 0.25, 0.2, 1.0))
                    self.support_bodies.append(self._create_body(leg, np.eye(3), np.zeros(3)))

    def _create_body(self, part: Part, R: np.ndarray, origin: np.ndarray) -> int:
        pb, c = self.pb, self.client
        kind = {"box": pb.GEOM_BOX, "cylinder": pb.GEOM_CYLINDER, "sphere": pb.GEOM_SPHERE,
                "mesh": pb.GEOM_MESH}[part.geom]
        visual: dict = {"shapeType": kind, "rgbaColor": list(part.rgba)}
        collision: dict = {"shapeType": kind}
        if part.geom == "box":
            visual["halfExtents"] = collision["halfExtents"] = list(part.size)
        elif part.geom == "cylinder":
            visual["radius"] = collision["radius"] = part.size[0]
            visual["length"] = collision["height"] = part.size[1]
        elif part.geom == "sphere":
            visual["radius"] = collision["radius"] = part.size[0]
        else:
            visual["fileName"] = collision["fileName"] = part.mesh_file
            visual["meshScale"] = collision["meshScale"] = list(part.size)
        vis = pb.createVisualShape(physicsClientId=c, **visual)
        col = pb.createCollisionShape(physicsClientId=c, **collision) if part.collide else -1
        R_part = R @ quat_wxyz_to_matrix(np.array(part.quat_wxyz))
        position = origin + R @ np.array(part.position)
        return pb.createMultiBody(
            0, col, vis, position.tolist(),
            quat_wxyz_to_xyzw(matrix_to_quat_wxyz(R_part)).tolist(), physicsClientId=c,
        )

    def _rest_height(self, spec: ObjectSpec) -> float:
        if len(spec.position) == 3:
            return spec.position[2]
        if spec.rests_on is None:
            return self.support_top
        return next(o for o in self.objects if o.label == spec.rests_on).rest_height

    def _add_object(self, spec: ObjectSpec) -> None:
        pb, c = self.pb, self.client
        R = object_rotation(spec)
        base_xy = np.array(spec.position[:2], dtype=float)
        z = self._rest_height(spec)
        bodies: list[int] = []
        head: list[int] = []
        if spec.shape is not None:
            if spec.shape not in GENERATORS:
                raise ValueError(f"unknown shape {spec.shape!r}; known: {sorted(GENERATORS)}")
            color = tuple(spec.color) if spec.color is not None else None
            if color is not None and len(color) == 3:
                color = (*color, 1.0)
            generated = GENERATORS[spec.shape](spec.params, color)
            for part in generated.parts:
                scaled = _scaled(part, spec.scale)
                bodies.append(self._create_body(scaled, R, np.array([*base_xy, z])))
            head = [bodies[i] for i in generated.head]
        else:
            quat = quat_wxyz_to_xyzw(matrix_to_quat_wxyz(R)).tolist()
            body = pb.loadURDF(spec.asset, [0, 0, 0], quat, globalScaling=spec.scale,
                               useFixedBase=True, physicsClientId=c)
            lo, hi = self._aabb([body])
            shift = np.array([*base_xy, z]) - np.array([(lo[0] + hi[0]) / 2,
                                                         (lo[1] + hi[1]) / 2, lo[2]])
            # The base pose pybullet reports and takes is its inertial frame: move by a delta.
            current = np.array(pb.getBasePositionAndOrientation(body, physicsClientId=c)[0])
            pb.resetBasePositionAndOrientation(body, (current + shift).tolist(), quat,
                                               physicsClientId=c)
            if spec.color is not None:
                for link in range(-1, pb.getNumJoints(body, physicsClientId=c)):
                    pb.changeVisualShape(body, link, rgbaColor=[*spec.color[:3], 1],
                                         physicsClientId=c)
            bodies.append(body)
        lo, hi = self._aabb(bodies)
        index = len(self.objects)
        for body in bodies:
            self._body_to_object[body] = index
        rest = float(hi[2])
        if spec.shape == "open_box":
            rest = z + spec.scale * spec.params.get("wall", 0.01)
        self.objects.append(SimObject(spec.label, bodies, spec.facing_yaw_deg,
                                      (lo + hi) / 2, hi - lo, rest, head))

    def _aabb(self, bodies: list[int]) -> tuple[np.ndarray, np.ndarray]:
        pb, c = self.pb, self.client
        pb.performCollisionDetection(physicsClientId=c)  # refresh the broadphase boxes
        boxes = []
        for body in bodies:
            for link in range(-1, pb.getNumJoints(body, physicsClientId=c)):
                boxes.append(np.array(pb.getAABB(body, link, physicsClientId=c)))
        boxes = np.array(boxes)
        return boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)

    # --------------------------------------------------------------- rendering

    def render(self, T_world_cam: np.ndarray, intrinsics: Intrinsics) -> Render:
        """Render the scene (and anything else in the client, such as the robot)."""
        pb = self.pb
        W, H = intrinsics.width, intrinsics.height
        view = invert(opencv_to_opengl_pose(T_world_cam))
        proj = gl_projection(intrinsics, NEAR, FAR)
        light = self.scene.lights
        _, _, rgba, zbuffer, seg = pb.getCameraImage(
            W, H, view.T.flatten().tolist(), proj.T.flatten().tolist(),
            lightDirection=light.direction, lightAmbientCoeff=light.ambient,
            lightDiffuseCoeff=light.diffuse, lightSpecularCoeff=light.specular, shadow=1,
            renderer=pb.ER_TINY_RENDERER, physicsClientId=self.client,
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(H, W, 4)[..., :3].copy()
        zb = np.asarray(zbuffer, dtype=np.float64).reshape(H, W)
        depth = FAR * NEAR / (FAR - (FAR - NEAR) * zb)
        depth[zb >= 1.0] = np.inf
        bodies = np.asarray(seg, dtype=np.int64).reshape(H, W)
        lookup = self._instance_of_body
        inside = (bodies >= 0) & (bodies < len(lookup) - 1)
        instance = np.full((H, W), -1, dtype=np.int32)
        instance[inside] = lookup[bodies[inside]]
        return Render(rgb, depth.astype(np.float32), instance)


def gl_projection(K: Intrinsics, near: float, far: float) -> np.ndarray:
    """OpenGL projection [4, 4] of pinhole intrinsics (principal point off-centre allowed).

    OpenCV puts pixel centres at integer coordinates, OpenGL at half-integers: the
    principal point shifts by half a pixel.
    """
    W, H = K.width, K.height
    cx, cy = K.cx + 0.5, K.cy + 0.5
    return np.array([
        [2 * K.fx / W, 0, 1 - 2 * cx / W, 0],
        [0, 2 * K.fy / H, 2 * cy / H - 1, 0],
        [0, 0, -(far + near) / (far - near), -2 * far * near / (far - near)],
        [0, 0, -1, 0],
    ])


def _scaled(part: Part, scale: float) -> Part:
    if scale == 1.0:
        return part
    size = part.size
    if part.geom in ("box", "mesh", "sphere"):
        size = tuple(s * scale for s in size)
    else:
        size = (size[0] * scale, size[1] * scale)
    return Part(part.geom, size, tuple(p * scale for p in part.position), part.rgba,
                part.quat_wxyz, part.mesh_file, part.collide)

