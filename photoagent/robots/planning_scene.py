"""The planning scene: the obstacles the robot knows of, built from its own world model
(reconstruct's points.ply) and its capture's depth and lidar, as a real controller's
planning scene is built from its sensors (an occupancy map), never from the simulator's
meshes.

The points are binned into cubic voxels; a voxel with at least `min_points` points is
occupied (one stray point is noise, not an obstacle). Points on the floor are left out:
the floor is part of the robot's own model, it stands on it. How far above it a point
is still floor depends on the depth noise there, which grows with the distance from the
camera: in each `floor_tile_m` tile the noise is measured from the points that fell
below the floor (only noise puts them there), and a point is floor up to
`floor_noise_sigmas` of it above, never less than `floor_margin_m` (so a book lying
near the cameras stays an obstacle while the noisy far floor does not). The voxels the
capture left unseen but an obstacle may fill (photoagent/robots/occlusion.py: behind
measured surfaces, above and behind the lidar's hits, a seen surface's continuation) are
solid for the arm; each scan the base takes while driving adds the columns above its
hits (`with_scan`, `PlanningWorld.add_unseen`). In pybullet both become static meshes
of their surfaces (photoagent/robots/voxel_mesh.py), so the arm's collision checks
(photoagent/sim/robot.py) treat them as any other body; a link wholly inside them is
caught by `solid_at`.

The mobile base gets a 2-D map, as a base's costmap: a floor cell is blocked under any
occupied voxel lower than `footprint_height_m` (a little above the base's top: it may
slide under a table's top, the arm's links are checked against the voxels), and under
every hit of the base's planar lidar and its floor-facing depth ring (at each captured
view's base pose and, while driving, every `robot.motion.scan_every_m`:
the legs of that table, which no camera view shows, a book lying on the floor), except
where the robot itself stood. The base keeps `base_inflation_m` off blocked cells (its
odometry drifts). The unseen voxels do not stop the base: its lidar guards the floor,
and floor neither saw is taken as free; an obstacle there is met at execute, where the
true world stops the motion and the run fails.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from photoagent import memo
from photoagent.errors import InputError
from photoagent.robots.occlusion import (
    DepthView,
    LidarColumns,
    LidarScan,
    unique_cells,
    unseen_solid,
)
from photoagent.robots.voxel_mesh import surface_mesh

_QUADS_PER_BODY = 30000
_NEIGHBOURS = np.array([[i, j, k] for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)])
_FLOOR_NEIGHBOURS = np.unique(_NEIGHBOURS[:, :2], axis=0)  # a floor cell's 8 and itself


@dataclass(frozen=True)
class PlanningScene:
    voxels: np.ndarray  # [M, 3] int, occupied voxel indices: world corner = index * size
    unseen: np.ndarray  # [U, 3] int, unseen voxels an obstacle may fill (occlusion.py)
    blocked_cells: np.ndarray  # [B, 2] int, floor cells (x, y indices) the base keeps off
    size: float  # voxel side (m)
    inflation: float  # the base keeps this far (m) off blocked cells
    source: str  # the points file it was built from
    columns: LidarColumns  # what stands above a lidar hit, for the scans while driving
    column_cells: np.ndarray  # [C, 2] int, the floor cells whose columns are in `unseen`

    @classmethod
    def from_points(cls, points: np.ndarray, conf: dict[str, Any], source: str,
                    views: Sequence[DepthView] = (), scans: Sequence[LidarScan] = (),
                    floor_z: float = 0.0, cache: Path | None = None) -> PlanningScene:
        """`points` [N, 3] world; `conf` the `robot.planning_scene` config section;
        `views` the captured depth and `scans` the base lidar's, for what they leave
        unseen; the base keeps off the lidar's hits. The unseen voxels, the costly part,
        are kept in the folder `cache` (photoagent/memo.py), keyed by all of these."""
        points = np.asarray(points, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
            raise InputError(f"{source}: the planning scene needs points [N, 3], got an "
                             f"array of shape {points.shape}; rebuild the world model: "
                             "`photoagent reconstruct RUN --force`")
        if not np.isfinite(points).all():
            raise InputError(f"{source}: the world model's points are not all finite; "
                             "rebuild it: `photoagent reconstruct RUN --force`")
        size = float(conf["voxel_m"])

        def on_floor(p: np.ndarray) -> np.ndarray:
            return p[:, 2] <= floor_z + floor_margin(p[:, :2], p[:, 2] - floor_z, conf)

        keys, counts = np.unique(np.floor(points[~on_floor(points)] / size).astype(np.int64),
                                 axis=0, return_counts=True)
        occupied = keys[counts >= conf["min_points"]]

        def compute() -> dict[str, np.ndarray]:
            unseen, columns = unseen_solid(list(views), occupied, list(scans), size, floor_z,
                                           on_floor, conf)
            return {"unseen": unseen, **{k: np.asarray(v) for k, v in asdict(columns).items()}}

        key = memo.digest(points, conf, floor_z, *[a for v in views for a in (
            v.depth, v.T_world_cam, asdict(v.intrinsics))],
            *[a for s in scans for a in (s.origin, s.hits)])
        kept = memo.arrays(cache, "unseen_voxels", key, compute)
        unseen = kept.pop("unseen")
        columns = LidarColumns(**{k: (v.item() if v.ndim == 0 else v) for k, v in kept.items()})
        low = occupied[occupied[:, 2] * size < conf["footprint_height_m"]]
        scene = cls(occupied, unseen[~_member(unseen, occupied)],
                    unique_cells(low[:, :2].reshape(-1, 2)), size,
                    float(conf["base_inflation_m"]), source, columns, columns.cells(list(scans)))
        return scene.with_hits(np.concatenate([np.zeros((0, 2)), *[s.hits for s in scans]]))

    def clear_of(self, body: np.ndarray) -> PlanningScene:
        """This scene with no voxel, unseen or occupied, within one voxel of the robot's
        body points [P, 3] world: where it stood during the capture, nothing was (an
        occupied one there is depth noise, or the robot's own body seen by a later view)."""
        cells = self._cells_of(body)
        return replace(self, unseen=self.unseen[~_beside(self.unseen, cells, _NEIGHBOURS)],
                       voxels=self.voxels[~_beside(self.voxels, cells, _NEIGHBOURS)])

    def with_hits(self, hits: np.ndarray) -> PlanningScene:
        """This scene with the floor cells of the base lidar's hits [S, 2] world blocked."""
        cells = np.floor(np.asarray(hits, dtype=float).reshape(-1, 2) / self.size)
        blocked = unique_cells(np.concatenate([self.blocked_cells, cells.astype(np.int64)]))
        return replace(self, blocked_cells=blocked)

    def with_scan(self, scan: LidarScan, body: np.ndarray) -> PlanningScene:
        """This scene with a scan taken while driving: its hits blocked for the base, the
        columns (`LidarColumns`) on the floor cells it met first solid for the arm,
        except within one voxel of the robot's body points [P, 3] world (where it stands,
        nothing is). A cell beside one met before is left out: it is the same surface
        again through the lidar's noise and the localisation's error (about 1 cm each,
        a third of a cell), and a new thing it met does not end there. The unseen voxels
        it adds come last in `unseen`."""
        cells = self.columns.cells([scan])
        cells = cells[~_beside(cells, self.column_cells, _FLOOR_NEIGHBOURS)]
        columns = self.columns.voxels(cells)
        new = columns[~self.solid_at((columns + 0.5) * self.size)]
        new = new[~_beside(new, self._cells_of(body), _NEIGHBOURS)]
        return replace(self.with_hits(scan.hits), unseen=np.concatenate([self.unseen, new]),
                       column_cells=np.concatenate([self.column_cells, cells]))

    def _cells_of(self, points: np.ndarray) -> np.ndarray:
        """[C, 3] int: the voxels of points [P, 3] world."""
        return unique_cells(np.floor(np.asarray(points, float) / self.size).astype(np.int64))

    def base_cells_free(self, corners: np.ndarray, stood: set[tuple[int, int]],
                        inflation: float | None = None) -> bool:
        """Whether a base footprint, the convex quadrilateral `corners` [4, 2] world,
        keeps `inflation` (default: the scene's) off the blocked cells (those in `stood`,
        the cells under where the robot stood and its inflation, are free)."""
        grow = self.inflation if inflation is None else inflation
        covered = self._covered(corners, grow)
        blocked = covered[_lookup(self._blocked_grid(), covered)]
        return all(c in stood for c in map(tuple, blocked.tolist()))

    def cells_under(self, corners: np.ndarray, grow: float = 0.0) -> set[tuple[int, int]]:
        """The cells a footprint `corners` [4, 2] world, grown by `grow` (m), covers."""
        return set(map(tuple, self._covered(corners, grow).tolist()))

    def _covered(self, corners: np.ndarray, grow: float) -> np.ndarray:
        """[C, 2] int: the cells of `cells_under`."""
        lo = np.floor((corners.min(axis=0) - grow) / self.size).astype(int)
        hi = np.floor((corners.max(axis=0) + grow) / self.size).astype(int)
        ii, jj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1),
                             indexing="ij")
        cells = np.stack([ii.ravel(), jj.ravel()], axis=1)
        return cells[_in_convex(corners, (cells + 0.5) * self.size, self.size + grow)]

    def _blocked_grid(self) -> tuple[np.ndarray, np.ndarray]:
        """The blocked cells as a dense grid (built once: the planner asks for every base
        pose it tries)."""
        cached = self.__dict__.get("_blocked")
        if cached is None:
            cached = _grid_of(self.blocked_cells, 2)
            object.__setattr__(self, "_blocked", cached)
        return cached

    def solid(self) -> np.ndarray:
        """[S, 3] int: the voxels the arm keeps out of, occupied or unseen."""
        return np.concatenate([self.voxels, self.unseen])

    def centres(self) -> np.ndarray:
        """[S, 3] world: the solid voxels' centres."""
        return (self.solid() + 0.5) * self.size

    def solid_at(self, points: np.ndarray) -> np.ndarray:
        """[N] bool: which points [N, 3] world lie in a solid voxel."""
        cached = self.__dict__.get("_grid")
        if cached is None:  # built once: the planner asks for every configuration it tries
            cached = _grid_of(self.solid(), 3)
            object.__setattr__(self, "_grid", cached)
        cells = np.floor(np.asarray(points, float).reshape(-1, 3) / self.size).astype(int)
        return _lookup(cached, cells)

    def add_to(self, pb: Any, client: int, cells: np.ndarray) -> list[int]:
        """Add the surface of `cells` [C, 3] int (voxel_mesh.py) to a pybullet client as
        static bodies, at most `_QUADS_PER_BODY` rectangles each (a pybullet mesh takes
        131072 vertices)."""
        vertices, triangles = surface_mesh(cells, self.size)
        bodies = []
        for first in range(0, len(triangles) // 2, _QUADS_PER_BODY):
            part = triangles[2 * first:2 * (first + _QUADS_PER_BODY)] - 4 * first
            shape = pb.createCollisionShape(
                pb.GEOM_MESH, vertices=vertices[4 * first:4 * first + part.max() + 1].tolist(),
                indices=part.reshape(-1).tolist(), flags=pb.GEOM_FORCE_CONCAVE_TRIMESH,
                physicsClientId=client)
            bodies.append(pb.createMultiBody(0, shape, physicsClientId=client))
        return bodies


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


_DENSE_CELLS = 1 << 26  # a set of cells spanning a larger box is kept as a set of tuples


def _grid_of(cells: np.ndarray, dims: int) -> tuple[np.ndarray, np.ndarray | set]:
    """The cells [C, dims] int for `_lookup`: cell 0's index [dims] and a dense bool
    grid of their box, or, where that box is larger than _DENSE_CELLS (points strewn
    kilometres apart), the set of their tuples."""
    if not len(cells):
        return np.zeros(dims, np.int64), np.zeros((0,) * dims, bool)
    lower = cells.min(axis=0)
    shape = cells.max(axis=0) - lower + 1
    if float(np.prod(shape.astype(float))) > _DENSE_CELLS:
        return lower, set(map(tuple, cells.tolist()))
    grid = np.zeros(shape, bool)
    grid[tuple((cells - lower).T)] = True
    return lower, grid


def _lookup(grid: tuple[np.ndarray, np.ndarray | set], cells: np.ndarray) -> np.ndarray:
    """[C] bool: which cells [C, D] int are among those of a `_grid_of`."""
    lower, dense = grid
    if isinstance(dense, set):
        return np.array([c in dense for c in map(tuple, cells.tolist())], bool).reshape(-1)
    local = cells - lower
    inside = np.all((local >= 0) & (local < dense.shape), axis=1)
    found = np.zeros(len(cells), bool)
    found[inside] = dense[tuple(local[inside].T)]
    return found


def _beside(cells: np.ndarray, of: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """[C] bool: which cells [C, D] int are among `of` [O, D] int or have a neighbour,
    one of `steps` [N, D] int away, among them."""
    found = np.zeros(len(cells), bool)
    if len(cells) == 0 or len(of) == 0:
        return found
    grid = _grid_of(of, of.shape[1])
    for step in steps:
        found |= _lookup(grid, cells + step)
    return found


def _member(cells: np.ndarray, of: np.ndarray) -> np.ndarray:
    """[C] bool: which cells `cells` [C, D] int are among `of` [O, D] int."""
    if len(cells) == 0 or len(of) == 0:
        return np.zeros(len(cells), bool)
    return _lookup(_grid_of(of, of.shape[1]), cells)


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
    SimWorld. The scene is loaded after the robot (`load`): the robot's own body
    clears it first (PlanningScene.clear_of)."""

    def __init__(self) -> None:
        import pybullet_data

        from photoagent.sim import import_pybullet

        pb = import_pybullet()
        self.pb = pb
        self.client = pb.connect(pb.DIRECT)
        pb.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        self.support_bodies = [pb.loadURDF("plane.urdf", physicsClientId=self.client)]
        self.planning_scene: PlanningScene | None = None
        self.stood: set[tuple[int, int]] = set()  # floor cells the base stood on
        self.objects: list[Any] = []  # SimObject
        self.arm_only_bodies: list[int] = []  # the unseen voxels: the base's lidar guards it

    def load(self, planning_scene: PlanningScene) -> None:
        """Add the scene's solid voxels (once)."""
        self.planning_scene = planning_scene
        self._add(planning_scene.voxels, "seen")
        self._add(planning_scene.unseen, "unseen")

    def add_unseen(self, planning_scene: PlanningScene) -> list[int]:
        """Take `planning_scene`, the loaded one with more unseen voxels after its own
        (PlanningScene.with_scan), and add those; returns the bodies added."""
        assert self.planning_scene is not None, "load a planning scene first"
        new = planning_scene.unseen[len(self.planning_scene.unseen):]
        self.planning_scene = planning_scene
        return self._add(new, "unseen")

    def _add(self, cells: np.ndarray, what: str) -> list[int]:
        from photoagent.sim.world import SimObject

        scene = self.planning_scene
        bodies = scene.add_to(self.pb, self.client, cells)
        if bodies:
            centres = (cells + 0.5) * scene.size
            lo, hi = centres.min(axis=0), centres.max(axis=0)
            self.objects.append(SimObject(f"the planning scene's {what} voxels "
                                          f"({scene.source})", bodies, None, (lo + hi) / 2,
                                          hi - lo, float(hi[2])))
            if what == "unseen":
                self.arm_only_bodies += bodies
        return bodies

    def buried(self, points: np.ndarray) -> bool:
        """Whether any of the points [N, 3] world lies inside the scene's solid voxels
        (the mesh is their surface only: a link wholly inside touches none of it)."""
        return self.planning_scene is not None and bool(self.planning_scene.solid_at(points).any())

    def base_allowed(self, corners: np.ndarray) -> bool:
        """The base's map (above): a footprint `corners` [4, 2] world only
        on floor seen free or stood on."""
        return (self.planning_scene is None
                or self.planning_scene.base_cells_free(corners, self.stood))

    def close(self) -> None:
        if self.client is not None:
            self.pb.disconnect(self.client)
            self.client = None

    def __enter__(self) -> PlanningWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
