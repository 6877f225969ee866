"""Timing shared by the benchmark scripts."""

from __future__ import annotations

import math
import time
from collections.abc import Callable


def best_of(fn: Callable[[], object], repeat: int = 3, warmup: bool = False) -> float:
    """The fastest of `repeat` runs of `fn`, in seconds (after one untimed run if `warmup`)."""
    if warmup:
        fn()
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best
