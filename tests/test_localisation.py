"""The base's lidar localisation (photoagent/robots/localisation.py) on scans of a
made-up room: walls, a shelf, four table legs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from photoagent.config import load_config
from photoagent.robots.localisation import ScanMap, localise, to_base_frame, to_world

CONF = load_config()["robot"]["localisation"]


def _segments() -> list[tuple[np.ndarray, np.ndarray]]:
    room = [(-2.0, -1.5), (3.0, -1.5), (3.0, 2.5), (-2.0, 2.5)]
    walls = [(np.array(room[i]), np.array(room[(i + 1) % 4])) for i in range(4)]
    shelf = [(np.array([1.5, 1.2]), np.array([2.5, 1.2])), (np.array([1.5, 1.2]),
                                                             np.array([1.5, 1.6]))]
    legs = []
    for x, y in [(0.0, 0.5), (0.8, 0.5), (0.0, 1.1), (0.8, 1.1)]:
        legs += [(np.array([x, y]), np.array([x + 0.04, y])),
                 (np.array([x, y]), np.array([x, y + 0.04]))]
    return walls + shelf + legs


def scan(true_base: np.ndarray, believed_base: np.ndarray, rng: np.random.Generator,
         segments: list[tuple[np.ndarray, np.ndarray]] | None = None) -> np.ndarray:
    """[S, 2] world: a 1-degree lidar's hits (1 cm noise) from `true_base`, placed from
    `believed_base`, as the sim base's lidar places them."""
    segments = _segments() if segments is None else segments
    local = []
    for a in np.radians(np.arange(360.0)):
        d = np.array([math.cos(a + true_base[2]), math.sin(a + true_base[2])])
        best = math.inf
        for p, q in segments:
            e = q - p
            det = d[0] * -e[1] - d[1] * -e[0]
            if abs(det) < 1e-12:
                continue
            w = p - true_base[:2]
            t = (w[0] * -e[1] - w[1] * -e[0]) / det
            u = (d[0] * w[1] - d[1] * w[0]) / det
            if t > 0.3 and 0 <= u <= 1:
                best = min(best, t)
        if best < 8.0:
            r = best + 0.01 * rng.standard_normal()
            local.append([r * math.cos(a), r * math.sin(a)])
    return to_world(np.array(local), believed_base)


def test_frames_round_trip():
    base = np.array([0.4, -1.2, 2.5])
    hits = np.random.default_rng(0).uniform(-3, 3, (10, 2))
    assert np.allclose(to_world(to_base_frame(hits, base), base), hits)


@pytest.mark.parametrize("drift", [[0.03, -0.02, 2.0], [-0.06, 0.04, -3.5]])
def test_a_drifted_scan_is_laid_back_on_the_map(drift):
    rng = np.random.default_rng(1)
    stops = [np.array([0.5, -0.5, 0.3]), np.array([-0.5, 1.5, -1.0]), np.array([1.8, 0.2, 2.0])]
    scan_map = ScanMap.from_hits(np.concatenate([scan(b, b, rng) for b in stops]),
                                 CONF["line_m"])
    truth = np.array([1.0, 0.0, 0.8])
    believed = truth - np.array([drift[0], drift[1], math.radians(drift[2])])
    local = to_base_frame(scan(truth, believed, rng), believed)
    found = localise(local, believed, scan_map, CONF)
    assert found is not None
    assert np.linalg.norm(found[:2] - truth[:2]) < 0.005
    assert abs(math.degrees(found[2] - truth[2])) < 0.3


def test_a_scan_that_pins_down_one_direction_moves_the_pose_only_along_it():
    rng = np.random.default_rng(2)
    wall = [(np.array([-10.0, 1.0]), np.array([10.0, 1.0]))]
    here = np.array([0.0, 0.0, 0.0])
    scan_map = ScanMap.from_hits(scan(here, here, rng, wall), CONF["line_m"])
    truth = np.array([0.5, 0.03, 0.0])
    believed = np.array([0.52, 0.0, 0.0])  # 2 cm off along the wall, 3 cm across it
    local = to_base_frame(scan(truth, believed, rng, wall), believed)
    found = localise(local, believed, scan_map, CONF)
    assert found is not None
    assert abs(found[1] - truth[1]) < 0.005  # across the wall: found
    assert abs(found[0] - believed[0]) < 0.005  # along it: the odometry stands


def test_no_fix_from_a_scan_that_meets_nothing_on_the_map():
    rng = np.random.default_rng(3)
    here = np.array([0.0, 0.0, 0.0])
    scan_map = ScanMap.from_hits(scan(here, here, rng), CONF["line_m"])
    elsewhere = [(np.array([20.0, -5.0]), np.array([20.0, 5.0]))]
    far = np.array([17.0, 0.0, 0.0])
    assert localise(to_base_frame(scan(far, far, rng, elsewhere), far), far, scan_map,
                    CONF) is None
