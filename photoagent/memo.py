"""Work several stages repeat on the same inputs, computed once and kept on disk (the run
directory's `.cache/`, which the stages pass down): the planning scene's unseen voxels
that solve, reflect and execute each build from the same capture and points.ply.

An entry is named by the sha256 of everything it is computed from, its arrays and its
configuration, so a changed input or setting is a new name and never a stale hit. It
is a cache, not an artifact: no stage's output depends on whether it was there, and
deleting `.cache/` only costs the time to compute it again. A file that cannot be read
(cut short, another format) is computed and written again.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def digest(*parts: Any) -> str:
    """sha256 of `parts`: arrays by dtype, shape and bytes; anything else by its JSON
    (sorted keys), so equal configurations give equal digests."""
    h = hashlib.sha256()
    for part in parts:
        if isinstance(part, np.ndarray):
            a = np.ascontiguousarray(part)
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
        else:
            h.update(json.dumps(part, sort_keys=True, default=str).encode())
        h.update(b"\0")
    return h.hexdigest()


def arrays(folder: Path | None, name: str, key: str,
           compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays `compute()` returns, read from `folder`/<name>-<key>.npz when it was
    computed before, else computed and kept there (atomically; the entries of `name`
    under other keys are removed: they are of inputs since changed). No folder: computed."""
    if folder is None:
        return compute()
    path = folder / f"{name}-{key[:32]}.npz"
    try:
        with np.load(path, allow_pickle=False) as stored:
            return {k: stored[k] for k in stored.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        pass  # not there, or unreadable: compute it again
    result = compute()
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}-", suffix=".npz")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **result)
        os.chmod(tmp, 0o644)  # as the stages' files (mkstemp makes it the owner's only)
        os.replace(tmp, path)
        for old in folder.glob(f"{name}-*.npz"):
            if old != path:
                old.unlink(missing_ok=True)
    except OSError:  # a read-only or full disk: the result stands, the next run pays again
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    return result
