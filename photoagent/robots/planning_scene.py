"""The planning scene: the obstacles the robot knows of, built from its own world model
(reconstruct's points.ply), as a real controller's planning scene is built from its
depth camera (an occupancy map), never from the simulator's meshes.

The points are binned into cubic voxels; a voxel with at least `min_points` points is
occupied (one stray point is noise, not an obstacle). Points on the floor are left out:
the floor is part of the robot's own model, it stands on it. How far above it a point
is still floor depends on the depth noise there, which grows with the distance from the
camera: in each `floor_tile_m` tile the noise is measured from the points that fell
below the floor (only noise puts them there), and a point is floor up to
`floor_noise_sigmas` of it above, never less than `floor_margin_m` (so a book lying
near the cameras stays an obstacle while the noisy far floor does not). In
pybullet the occupied voxels become one static triangle mesh, so the arm's collision
checks (photoagent/sim/robot.py) treat it as any other body.

The mobile base gets a 2-D map, as a base's costmap: a floor cell is blocked under any
occupied voxel lower than `footprint_height_m` (a little above the base's top: it may
slide under a table's top, the arm's links are checked against the voxels), and under
every hit of the base's planar lidar and its floor-facing depth ring (`with_scan`: at
each captured view's base pose and, while driving, every `robot.motion.scan_every_m`:
the legs of that table, which no camera view shows, a book lying on the floor), except
where the robot itself stood.
Floor neither saw is taken as free; an obstacle there is met at execute, where the true
world stops the motion and the run fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from photoagent.errors import InputError

_CORNERS = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], float)
_FACES = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                   (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)])


@dataclass(frozen=True)
class PlanningScene:
    voxels: np.ndarray  # [M, 3] int, occupied voxel indices: world corner = index * size
    blocked_cells: np.ndarray  # [B, 2] int, floor cells (x, y indices) the base keeps off
    size: float  # voxel side (m)
    source: str  # the points file it was built from

    @classmethod
    def from_points(cls, points: np.ndarray, conf: dict[str, Any], source: str,
                    floor_z: float = 0.0) -> PlanningScene:
        """`points` [N, 3] world; `conf` the `robot.planning_scene` config section."""
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise InputError(f"{source}: the planning scene needs points [N, 3], got an "
                             f"array of shape {points.shape}; rebuild the world model: "
                             "`photoagent reconstruct RUN --force`")
        if not np.isfinite(points).all():
            raise InputError(f"{source}: the world model's points are not all finite; "
                             "rebuild it: `photoagent reconstruct RUN --force`")
        size = float(conf["voxel_m"])
        on_floor = points[:, 2] <= floor_z + floor_margin(points[:, :2], points[:, 2] - floor_z,
                                                         conf)
        keys, counts = np.unique(np.floor(points[~on_floor] / size).astype(np.int64), axis=0,
                                 return_counts=True)
        occupied = keys[counts >= conf["min_points"]]
        low = occupied[occupied[:, 2] * size < conf["footprint_height_m"]]
        return cls(occupied, np.unique(low[:, :2], axis=0).reshape(-1, 2), size, source)

    def with_scan(self, hits: np.ndarray) -> PlanningScene:
        """This scene with the floor cells of the base lidar's hits [S, 2] world blocked."""
        cells = np.floor(np.asarray(hits, dtype=float).reshape(-1, 2) / self.size)
        blocked = np.unique(np.concatenate([self.blocked_cells, cells.astype(np.int64)]),
                            axis=0)
        return PlanningScene(self.voxels, blocked, self.size, self.source)

    def base_cells_free(self, corners: np.ndarray, stood: set[tuple[int, int]]) -> bool:
        """Whether a base footprint, the convex quadrilateral `corners` [4, 2] world,
        keeps off the blocked cells (those in `stood`, where the robot stood, are free)."""
        blocked = self.__dict__.get("_blocked")
        if blocked is None:
            blocked = {tuple(c) for c in self.blocked_cells.tolist()}
            object.__setattr__(self, "_blocked", blocked)
        return not any(c in blocked and c not in stood for c in self.cells_under(corners))

    def cells_under(self, corners: np.ndarray) -> set[tuple[int, int]]:
        """The cells a footprint `corners` [4, 2] world covers."""
        lo = np.floor(corners.min(axis=0) / self.size).astype(int)
        hi = np.floor(corners.max(axis=0) / self.size).astype(int)
        ii, jj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1),
                             indexing="ij")
        cells = np.stack([ii.ravel(), jj.ravel()], axis=1)
        return {tuple(c) for c in cells[_in_convex(corners, (cells + 0.5) * self.size,
                                                   self.size)].tolist()}

    def centres(self) -> np.ndarray:
        """[M, 3] world: the occupied voxels' centres."""
        return (self.voxels + 0.5) * self.size

    def mesh(self) -> tuple[np.ndarray, np.ndarray]:
        """The occupied voxels' surfaces: vertices [8M, 3] world and triangles [12M, 3]."""
        lower = self.voxels * self.size
        return _boxes(lower, lower + self.size)

    def add_to(self, pb: Any, client: int) -> int | None:
        """Add the voxels to a pybullet client as one static body; None when empty."""
        if len(self.voxels) == 0:
            return None
        vertices, triangles = self.mesh()
        shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=vertices.tolist(),
                                        indices=triangles.reshape(-1).tolist(),
                                        flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
                                        physicsClientId=client)
        return pb.createMultiBody(0, shape, physicsClientId=client)


def floor_margin(xy: np.ndarray, height: np.ndarray, conf: dict[str, Any]) -> np.ndarray:
    """[N] how far above the floor each point [N, 2] (its `height` [N] above the floor)
    still counts as floor, from the noise of its tile (see above)."""
    tiles = np.floor(xy / conf["floor_tile_m"]).astype(np.int64)
    _, tile = np.unique(tiles, axis=0, return_inverse=True)
    tile = tile.reshape(-1)
    below = height < 0
    count = np.bincount(tile, weights=below.astype(float))
    square = np.bincount(tile, weights=np.where(below, height**2, 0.0))
    sigma = np.sqrt(square / np.maximum(count, 1.0))
    return np.maximum(conf["floor_margin_m"], conf["floor_noise_sigmas"] * sigma)[tile]


def _boxes(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis-aligned boxes [B, 3] corner to corner as vertices [8B, 3], triangles [12B, 3]."""
    vertices = (lower[:, None, :] + _CORNERS[None] * (upper - lower)[:, None, :]).reshape(-1, 3)
    triangles = np.arange(len(lower))[:, None, None] * 8 + _FACES[None]
    return vertices, triangles.reshape(-1, 3)


def _in_convex(corners: np.ndarray, points: np.ndarray, grow: float) -> np.ndarray:
    """[P] bool: points [P, 2] within `grow` of the convex polygon `corners` [4, 2] (in
    order), so a cell the footprint only grazes counts as covered."""
    inside = np.ones(len(points), bool)
    centre = corners.mean(axis=0)
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        normal = np.array([b[1] - a[1], a[0] - b[0]])
        normal /= np.linalg.norm(normal)
        if normal @ (centre - a) > 0:
            normal = -normal  # outward
        inside &= (points - a) @ normal <= grow
    return inside


class PlanningWorld:
    """The world as the robot knows it, for its own collision checks: a pybullet client
    with the floor it stands on and its planning scene (photoagent/robots/
    this module), no object of the true scene. `MobilePanda` plans in it as in a
    SimWorld."""

    def __init__(self, planning_scene: PlanningScene) -> None:
        import pybullet_data

        from photoagent.sim import import_pybullet
        from photoagent.sim.world import SimObject

        pb = import_pybullet()
        self.pb = pb
        self.client = pb.connect(pb.DIRECT)
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        self.support_bodies = [pb.loadURDF("plane.urdf", physicsClientId=self.client)]
        self.planning_scene = planning_scene
        self.stood: set[tuple[int, int]] = set()  # floor cells the base stood on
        self.objects: list[Any] = []  # SimObject
        body = planning_scene.add_to(pb, self.client)
        if body is not None:
            centres = planning_scene.centres()
            lo, hi = centres.min(axis=0), centres.max(axis=0)
            self.objects.append(SimObject(f"the planning scene ({planning_scene.source})",
                                          [body], None, (lo + hi) / 2, hi - lo, float(hi[2])))

    def base_allowed(self, corners: np.ndarray) -> bool:
        """The base's map (above): a footprint `corners` [4, 2] world only
        on floor seen free or stood on."""
        return self.planning_scene.base_cells_free(corners, self.stood)

    def close(self) -> None:
        if self.client is not None:
            self.pb.disconnect(self.client)
            self.client = None

    def __enter__(self) -> PlanningWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
