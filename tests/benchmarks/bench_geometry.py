"""Geometry figures that the solve and reflect stages lean on: the visual servo (each
reflect candidate is servoed) and projection of many points.

Prints figures and ratios against a baseline run in the same process:
- servo with the interaction-matrix Jacobian vs a finite-difference Jacobian baseline;
- vectorised projection vs a per-point loop.
"""

from __future__ import annotations

import math

import numpy as np
from timing import best_of

from photoagent import geometry as g
from photoagent.reasoning.servo import servo_to_target

INTR = g.Intrinsics.from_fov(640, 480, vertical_fov_deg=55.0)


def servo_finite_difference(T, anchor, target, intr, tolerance_px=0.5, max_updates=20):
    """Baseline: the same loop with a numerical 2x2 Jacobian (three projections a step)."""
    position = g.camera_center(T)
    yaw, pitch = g.yaw_pitch_of(T[:3, :3])

    def error(yaw, pitch):
        pose = g.se3(g.rotation_from_yaw_pitch(yaw, pitch), position)
        return g.project(anchor, pose, intr)[0][0] - target

    e = error(yaw, pitch)
    for updates in range(max_updates):
        if np.linalg.norm(e) < tolerance_px:
            return updates, float(np.linalg.norm(e))
        h = 1e-6
        J = np.stack([(error(yaw + h, pitch) - e) / h, (error(yaw, pitch + h) - e) / h], axis=1)
        gain = min(1.0, 0.05 * intr.width / np.linalg.norm(e))
        step = -gain * np.linalg.solve(J, e)
        yaw, pitch = yaw + step[0], pitch + step[1]
        e = error(yaw, pitch)
    return max_updates, float(np.linalg.norm(e))


def servo_cases(n: int, rng: np.random.Generator):
    for _ in range(n):
        anchor = rng.uniform(-1, 1, 3)
        x = g.Spherical(rng.uniform(0.4, 2.5), rng.uniform(-math.pi, math.pi),
                        math.radians(rng.uniform(-40, 55)))
        target = INTR.to_pixels(rng.uniform(0.2, 0.8, 2))
        yield anchor, g.spherical_to_look_at(anchor, x, 0.0), target


def main() -> None:
    cases = list(servo_cases(300, np.random.default_rng(0)))
    results = [servo_to_target(T, a, t, INTR) for a, T, t in cases]
    ours = best_of(lambda: [servo_to_target(T, a, t, INTR) for a, T, t in cases])
    base = best_of(lambda: [servo_finite_difference(T, a, t, INTR) for a, T, t in cases])
    iterations = np.array([r.iterations for r in results])
    errors = np.array([r.final_error_px for r in results])
    print("servo (300 random poses and targets, 640x480)")
    print(f"  updates: mean {iterations.mean():.1f}, max {iterations.max()}; "
          f"final error: max {errors.max():.3f} px")
    print(f"  per solve: {1e3 * ours / len(cases):.3f} ms (finite-difference baseline "
          f"{1e3 * base / len(cases):.3f} ms, ratio {base / ours:.2f}x)")

    rng = np.random.default_rng(1)
    points = rng.uniform(-1, 1, (20_000, 3)) + [0, 0, 3]
    T = np.eye(4)
    vectorised = best_of(lambda: g.project(points, T, INTR))
    loop = best_of(lambda: [g.project(p, T, INTR) for p in points[:2000]], repeat=1) * 10
    print("project (20k points)")
    print(f"  vectorised {1e3 * vectorised:.2f} ms, per-point loop {1e3 * loop:.0f} ms "
          f"(ratio {loop / vectorised:.0f}x)")


if __name__ == "__main__":
    main()
