"""The planned motion as a picture for the report: a top view of the planning scene with
the camera's and the base's paths, and each coordinate of the trajectory against time."""

from __future__ import annotations

import numpy as np

from photoagent.robots.trajectory import Trajectory

_SIZE = 420
_COLOURS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
            (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]


def trajectory_figure(trajectory: Trajectory, obstacles: np.ndarray) -> np.ndarray:
    """[H, W, 3] uint8 RGB: left the top view (obstacle voxel centres [M, 3] world in
    grey, the camera path in blue from a green start to a red goal, the base in orange),
    right the coordinates against time (radians and metres on one axis)."""
    import cv2

    assert trajectory.camera_poses is not None
    camera = trajectory.camera_poses[:, :3, 3]
    base = trajectory.positions[:, :2] if trajectory.names[0] == "base_x" else None
    shown = [camera[:, :2]] + ([base] if base is not None else [])
    lo = np.min([p.min(axis=0) for p in shown], axis=0) - 0.5
    hi = np.max([p.max(axis=0) for p in shown], axis=0) + 0.5
    scale = (_SIZE - 20) / float(np.max(hi - lo))

    def px(xy: np.ndarray) -> np.ndarray:
        uv = (xy - lo) * scale + 10
        return np.stack([uv[:, 0], _SIZE - uv[:, 1]], axis=1).astype(np.int32)

    top = np.full((_SIZE, _SIZE, 3), 255, np.uint8)
    near = obstacles[np.all((obstacles[:, :2] >= lo) & (obstacles[:, :2] <= hi), axis=1)]
    for u, v in px(near[:, :2]):
        top[max(v - 1, 0):v + 1, max(u - 1, 0):u + 1] = (170, 170, 170)
    if base is not None:
        cv2.polylines(top, [px(base)], False, _COLOURS[1], 2, cv2.LINE_AA)
    cv2.polylines(top, [px(camera[:, :2])], False, _COLOURS[0], 2, cv2.LINE_AA)
    ends = px(camera[[0, -1], :2])
    cv2.circle(top, tuple(int(v) for v in ends[0]), 5, (44, 160, 44), -1, cv2.LINE_AA)
    cv2.circle(top, tuple(int(v) for v in ends[1]), 5, (214, 39, 40), -1, cv2.LINE_AA)
    cv2.putText(top, "top view: camera (blue), base (orange)", (8, 16),
                cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)

    plot = np.full((_SIZE, int(1.4 * _SIZE), 3), 255, np.uint8)
    width = plot.shape[1] - 20
    t = trajectory.times / max(trajectory.duration_s, 1e-9)
    q = trajectory.positions
    low, span = float(q.min()), max(float(q.max() - q.min()), 1e-6)
    for d, name in enumerate(trajectory.names):
        uv = np.stack([10 + t * width, _SIZE - 30 - (q[:, d] - low) / span * (_SIZE - 60)], 1)
        colour = _COLOURS[d % len(_COLOURS)]
        cv2.polylines(plot, [uv.astype(np.int32)], False, colour, 2, cv2.LINE_AA)
        cv2.putText(plot, name.replace("panda_", ""), (10 + 110 * (d % 5), 14 + 14 * (d // 5)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.4, colour, 1, cv2.LINE_AA)
    cv2.putText(plot, f"0 - {trajectory.duration_s:.2f} s; {low:.2f} - {low + span:.2f} "
                "(rad, m)", (10, _SIZE - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1,
                cv2.LINE_AA)
    return np.concatenate([top, plot], axis=1)
