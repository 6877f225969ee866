"""What the capture did not see but an obstacle may fill. A planning scene of the
measured points alone lets the arm plan through the unseen parts of what it saw: the
table under its top, a shelf's back, the near edge of a table below the cameras, the
upper part of a shelf whose foot only the base's lidar met. In the true world the arm then
hits them. So a voxel is solid, though no point fell in it, when it is

- hidden: within `occluded_depth_m` behind a surface a depth ray measured (rays that
  ended on the floor hide nothing: nothing stands below it);
- above a lidar hit or the `occluded_depth_m` behind it: the base's lidar saw something at
  its height, how tall and how deep it is only a camera can tell, so those columns are
  solid up to the highest voxel a camera saw in them or next to them, and where none did,
  up to `lidar_column_m` (`LidarColumns`; the scans taken while driving add theirs);
- a seen surface's continuation: within `continuation_m` sideways of a seen occupied
  voxel (a table top goes on past the cameras' view);

and no depth ray crossed it, and the robot's own body was not in it (PlanningScene.
clear_of: where it stood, nothing was). The hidden and the continued voxels are looked
for within `unseen_range_m` sideways of the capture's cameras, the columns within
`unseen_range_m` of where the base scanned. Space no view looked at and no lidar met
stays free, as an occupancy map's unknown cells: the true world's contacts guard it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import binary_dilation, maximum_filter

from photoagent.geometry import Intrinsics, backproject, camera_center


@dataclass(frozen=True)
class DepthView:
    """One captured view as the robot has it."""

    depth: np.ndarray  # [H, W] metres along the optical axis, 0 where the sensor gave none
    T_world_cam: np.ndarray  # [4, 4] the pose the robot believes
    intrinsics: Intrinsics  # its calibration


@dataclass(frozen=True)
class LidarScan:
    """One scan of the base's planar lidar as the robot has it."""

    origin: np.ndarray  # [2] world: where it believed the base stood
    hits: np.ndarray  # [S, 2] world


@dataclass(frozen=True)
class LidarColumns:
    """The rule for what stands above the base lidar's hits (see above), with what the
    capture's cameras saw around them: kept with the planning scene, so a scan taken
    while driving adds its columns as the capture's did. A scan's columns stand within
    `reach` of where it was taken (farther, the arm cannot come before the next scans
    see it nearer). Beyond the grid no camera looked: a column there goes up to
    `lidar_column_m`."""

    size: float  # voxel side (m)
    behind: float  # the lidar's shadow behind each hit (m): occluded_depth_m
    reach: float  # the columns of a scan's hits this near its origin (m): unseen_range_m
    low_k: int  # the first voxel above the floor
    top_k: int  # the voxel at lidar_column_m
    lower: np.ndarray  # [3] int, the voxel at the grid's cell 0
    tops: np.ndarray  # [X, Y] int, the voxel each column of the grid ends at (inclusive)
    seen: np.ndarray  # [X, Y, Z] bool, crossed by a depth ray or seen occupied: not unseen

    def cells(self, scans: list[LidarScan]) -> np.ndarray:
        """[C, 2] int floor cells (x, y voxel indices), unique: the scans' hits and their
        shadows, where the columns stand."""
        near = [LidarScan(scan.origin, scan.hits[np.linalg.norm(scan.hits - scan.origin, axis=1)
                                                 <= self.reach]) for scan in scans]
        met = [_lidar_shadow(scan, self.behind, self.size / 2) for scan in near
               if len(scan.hits)]
        if not met:
            return np.zeros((0, 2), np.int64)
        return unique_cells(np.floor(np.concatenate(met) / self.size).astype(np.int64))

    def voxels(self, cells: np.ndarray) -> np.ndarray:
        """[V, 3] int voxel indices: the columns standing on `cells` [C, 2] int."""
        grid = cells - self.lower[:2]
        inside = np.all((grid >= 0) & (grid < self.tops.shape), axis=1)
        tops = np.full(len(cells), self.top_k)
        tops[inside] = self.tops[tuple(grid[inside].T)]
        heights = np.maximum(tops - self.low_k + 1, 0)
        first = np.cumsum(heights) - heights
        k = self.low_k + np.arange(heights.sum()) - np.repeat(first, heights)
        voxels = np.column_stack([np.repeat(cells, heights, axis=0), k]).astype(np.int64)
        local = voxels - self.lower
        in_grid = np.all((local >= 0) & (local < self.seen.shape), axis=1)
        keep = np.ones(len(voxels), bool)
        keep[in_grid] = ~self.seen[tuple(local[in_grid].T)]
        return voxels[keep]


def unseen_solid(views: list[DepthView], occupied: np.ndarray, scans: list[LidarScan],
                 size: float, floor_z: float, on_floor: Callable[[np.ndarray], np.ndarray],
                 conf: dict[str, Any]) -> tuple[np.ndarray, LidarColumns]:
    """[U, 3] int voxel indices (world corner = index * size), the unseen solid above
    (none of them among `occupied`), and the lidar columns' rule for later scans.

    occupied: [M, 3] int, the voxels seen occupied. on_floor: which surface points [N, 3]
    world are floor ([N] bool). conf: the `robot.planning_scene` section."""
    behind, stride = float(conf["occluded_depth_m"]), int(conf["ray_stride_px"])
    margin, step = float(conf["carve_margin_m"]), size / 2
    reach = float(conf["unseen_range_m"])
    low_k = int(np.floor((floor_z + conf["floor_margin_m"]) / size)) + 1  # above the floor
    top_k = int(np.floor((floor_z + conf["lidar_column_m"]) / size))
    rays = [r for r in (_rays(v, stride) for v in views) if len(r[2])]
    if not rays:  # no camera saw anything: every column goes up to lidar_column_m
        columns = LidarColumns(size, behind, reach, low_k, top_k, np.zeros(3, np.int64),
                               np.zeros((0, 0), np.int64), np.zeros((0, 0, 0), bool))
        return columns.voxels(columns.cells(scans)), columns
    # The region modelled: around the cameras, from the floor to the columns' top.
    cameras = np.array([origin for origin, _, _ in rays])
    lower = np.floor((cameras.min(axis=0) - conf["unseen_range_m"]) / size).astype(int)
    upper = np.floor((cameras.max(axis=0) + conf["unseen_range_m"]) / size).astype(int)
    lower[2], upper[2] = low_k - 1, max(top_k, upper[2])
    shape = tuple(upper - lower + 1)
    seen_free = np.zeros(shape, bool)
    solid = np.zeros(shape, bool)

    floor = on_floor(np.concatenate([o + d * t[:, None] for o, d, t in rays]))
    first = 0
    for origin, direction, t in rays:
        standing = ~floor[first:first + len(t)]
        first += len(t)
        seen_free[_index(_samples(origin, direction, np.zeros_like(t), t - margin, step),
                         size, lower, upper)] = True
        behind_surface = _samples(origin, direction[standing], t[standing] - margin,
                                  t[standing] + behind, step)
        solid[_index(behind_surface, size, lower, upper)] = True

    seen = np.zeros(shape, bool)
    seen[tuple((_within(occupied, lower, upper) - lower).T)] = True
    # A column's top: the highest voxel seen in it or next to it, where a ray passed
    # above it (a camera saw the top of what the lidar met); else `lidar_column_m` (the
    # views may have ended below the top).
    highest = np.where(seen.any(axis=2), shape[2] - 1 - np.argmax(seen[:, :, ::-1], axis=2), -1)
    highest = maximum_filter(highest, size=3)
    i, j = np.indices(highest.shape)
    above_free = seen_free[i, j, np.minimum(highest + 1, shape[2] - 1)]
    tops = np.where((highest >= 0) & above_free, highest + lower[2], top_k)
    columns = LidarColumns(size, behind, reach, low_k, top_k, lower, tops, seen_free | seen)
    reach = int(np.ceil(conf["continuation_m"] / size))
    if reach:
        sideways = np.zeros((3, 3, 1), bool)
        sideways[:, :, 0] = True
        solid |= binary_dilation(seen, sideways, iterations=reach)
    solid[:, :, :low_k - lower[2]] = False
    hidden = np.argwhere(solid & ~seen_free & ~seen) + lower  # seen occupied: not unseen
    return (unique_cells(np.concatenate([hidden, columns.voxels(columns.cells(scans))])),
            columns)


def unique_cells(cells: np.ndarray) -> np.ndarray:
    """[U, D] int: the distinct rows of `cells` [C, D] int, sorted as np.unique(axis=0)
    sorts them, by one index per cell (np.unique's row sort is several times slower)."""
    cells = np.asarray(cells, np.int64)
    if len(cells) == 0:
        return cells.reshape(0, cells.shape[1] if cells.ndim == 2 else 0)
    lower = cells.min(axis=0)
    span = cells.max(axis=0) - lower + 1
    if float(np.prod(span.astype(float))) >= 2.0**62:  # no int64 index: cells strewn far
        return np.unique(cells, axis=0)
    keys = np.unique(np.ravel_multi_index(tuple((cells - lower).T), span))
    return np.column_stack(np.unravel_index(keys, span)) + lower


def _lidar_shadow(scan: LidarScan, behind: float, step: float) -> np.ndarray:
    """[P, 2] world: each hit and the `behind` beyond it along its ray, every `step`."""
    offset = scan.hits - scan.origin
    direction = offset / np.maximum(np.linalg.norm(offset, axis=1, keepdims=True), 1e-9)
    along = np.arange(0.0, behind + 1e-9, step)
    return (scan.hits[:, None, :] + direction[:, None, :] * along[None, :, None]).reshape(-1, 2)


def _rays(view: DepthView, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The camera centre [3] and, for every `stride`-th pixel with depth, its unit ray
    [R, 3] world and the distance along it to the measured surface [R]."""
    depth = view.depth[::stride, ::stride]
    v, u = np.nonzero(depth > 0)
    uv = np.stack([u, v], axis=1) * stride
    origin = camera_center(view.T_world_cam)
    offset = backproject(uv, depth[v, u], view.T_world_cam, view.intrinsics) - origin
    distance = np.linalg.norm(offset, axis=1)
    return origin, offset / distance[:, None], distance


def _samples(origin: np.ndarray, direction: np.ndarray, start: np.ndarray,
             stop: np.ndarray, step: float) -> np.ndarray:
    """[S, 3] world: points every `step` along each ray from `start` to `stop` [R]."""
    count = np.maximum(np.ceil((stop - start) / step).astype(int) + 1, 0)
    ray = np.repeat(np.arange(len(count)), count)
    first = np.cumsum(count) - count
    along = np.minimum(start[ray] + (np.arange(len(ray)) - first[ray]) * step, stop[ray])
    return origin + direction[ray] * along[:, None]


def _index(points: np.ndarray, size: float, lower: np.ndarray, upper: np.ndarray
           ) -> tuple[np.ndarray, ...]:
    """The grid index (its cell 0 is voxel `lower`, its last `upper`) of each point
    [N, 3] world inside the grid."""
    cells = _within(np.floor(points / size).astype(int), lower, upper)
    return tuple((cells - lower).T)


def _within(cells: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """The voxels [N, D] int from `lower` to `upper` [D] (inclusive)."""
    return cells[np.all((cells >= lower) & (cells <= upper), axis=1)]
