"""Gaussians and the 3DGS PLY (INRIA layout, DESIGN.md §3), read and written with numpy.

The PLY stores per Gaussian: `x y z nx ny nz f_dc_0..2 f_rest_* opacity scale_0..2
rot_0..3`, opacity as a logit, scales as logs, rot as w, x, y, z, and the higher SH
coefficients channel-major (f_rest[c * (K - 1) + k] is coefficient k + 1 of channel c).
Files from INRIA, gsplat and nerfstudio load as they are; AnySplat writes opacities
after the sigmoid, which is detected (every value in [0, 1]) and converted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from photoagent.errors import InputError

SH_C0 = 0.28209479177387814
_PLY_TYPES = {"float": "<f4", "float32": "<f4", "double": "<f8", "float64": "<f8",
              "uchar": "u1", "uint8": "u1", "int": "<i4", "int32": "<i4", "uint": "<u4",
              "short": "<i2", "ushort": "<u2", "char": "i1"}


@dataclass
class Gaussians:
    means: Tensor  # [N, 3] world
    quats: Tensor  # [N, 4] w, x, y, z; not necessarily normalised
    log_scales: Tensor  # [N, 3]
    opacity_logits: Tensor  # [N]
    sh: Tensor  # [N, K, 3], K = (degree + 1) ** 2; sh[:, 0] is the DC term

    def __len__(self) -> int:
        return self.means.shape[0]

    @property
    def sh_degree(self) -> int:
        return int(math.isqrt(self.sh.shape[1])) - 1

    def subset(self, keep: Tensor) -> Gaussians:
        return Gaussians(*(getattr(self, f.name)[keep] for f in fields(self)))

    @classmethod
    def from_points(cls, points: np.ndarray, colors: np.ndarray, scale: np.ndarray | float,
                    sh_degree: int = 1, opacity: float = 0.5) -> Gaussians:
        """Isotropic Gaussians at `points` [N, 3] with RGB `colors` [N, 3] in [0, 1]."""
        n = len(points)
        sh = torch.zeros(n, (sh_degree + 1) ** 2, 3)
        sh[:, 0] = (torch.as_tensor(colors, dtype=torch.float32) - 0.5) / SH_C0
        scales = torch.tensor(np.broadcast_to(np.asarray(scale, dtype=np.float32), (n,)))
        return cls(
            means=torch.as_tensor(points, dtype=torch.float32).clone(),
            quats=torch.tensor([[1.0, 0.0, 0.0, 0.0]]).repeat(n, 1),
            log_scales=torch.log(scales.clamp_min(1e-6))[:, None].repeat(1, 3).contiguous(),
            opacity_logits=torch.full((n,), math.log(opacity / (1 - opacity))),
            sh=sh,
        )


def write_ply(path: Path, g: Gaussians) -> None:
    """Write the INRIA layout, binary little-endian float32."""
    n, k = len(g), g.sh.shape[1]
    sh = g.sh.detach().cpu().numpy()
    columns = {
        **{a: g.means[:, i] for i, a in enumerate("xyz")},
        **{a: torch.zeros(n) for a in ("nx", "ny", "nz")},
        **{f"f_dc_{c}": g.sh[:, 0, c] for c in range(3)},
    }
    data = {name: value.detach().cpu().numpy() for name, value in columns.items()}
    rest = sh[:, 1:, :].transpose(0, 2, 1).reshape(n, -1)  # channel-major
    data.update({f"f_rest_{i}": rest[:, i] for i in range(rest.shape[1])})
    data["opacity"] = g.opacity_logits.detach().cpu().numpy()
    data.update({f"scale_{i}": g.log_scales[:, i].detach().cpu().numpy() for i in range(3)})
    data.update({f"rot_{i}": g.quats[:, i].detach().cpu().numpy() for i in range(4)})
    array = np.empty(n, dtype=[(name, "<f4") for name in data])
    for name, values in data.items():
        array[name] = values
    header = "ply\nformat binary_little_endian 1.0\n"
    header += f"comment photoagent 3DGS, sh degree {int(math.isqrt(k)) - 1}\n"
    header += f"element vertex {n}\n" + "".join(f"property float {name}\n" for name in data)
    header += "end_header\n"
    path.write_bytes(header.encode() + array.tobytes())


def write_points_ply(path: Path, points: np.ndarray, colors: np.ndarray) -> None:
    """A coloured point cloud [N, 3] with colours [N, 3] in [0, 1], binary PLY."""
    array = np.empty(len(points), dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
                                         ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    for i, axis in enumerate("xyz"):
        array[axis] = points[:, i]
    for i, channel in enumerate(("red", "green", "blue")):
        array[channel] = np.clip(np.round(colors[:, i] * 255), 0, 255)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(points)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    path.write_bytes(header.encode() + array.tobytes())


def read_points(path: Path) -> np.ndarray:
    """The positions [N, 3] float64 (world) of a point-cloud PLY such as points.ply."""
    v = read_vertices(path)
    return np.stack([v["x"], v["y"], v["z"]], axis=1).astype(float)


def read_vertices(path: Path) -> np.ndarray:
    """The vertex element of a binary little-endian or ASCII PLY as a structured array."""
    raw = path.read_bytes()
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise InputError(f"{path}: not a PLY file (no 'ply' magic or 'end_header')")
    body = raw[raw.index(b"\n", end) + 1:]
    header = raw[:end].decode("ascii", errors="replace").splitlines()
    fmt, count, props, in_vertex, skip = None, 0, [], False, 0
    for line in header:
        words = line.split()
        if not words:
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            in_vertex = words[1] == "vertex"
            if in_vertex:
                if len(words) < 3 or not words[2].isdigit():
                    raise InputError(f"{path}: 'element vertex' expects a count, got "
                                     f"{line.strip()[:200]!r}")
                count = int(words[2])
        elif words[0] == "property" and in_vertex:
            if words[1] == "list" or words[1] not in _PLY_TYPES:
                raise InputError(f"{path}: unsupported vertex property '{line.strip()}'")
            props.append((words[2], _PLY_TYPES[words[1]]))
        elif words[0] == "property" and not props:
            skip += 1  # an element before the vertices is not supported
    if skip:
        raise InputError(f"{path}: elements before 'vertex' are not supported")
    dtype = np.dtype(props)
    if fmt == "binary_little_endian":
        if len(body) < count * dtype.itemsize:
            raise InputError(f"{path}: truncated ({len(body)} bytes for {count} vertices)")
        return np.frombuffer(body, dtype=dtype, count=count)
    if fmt == "ascii":
        # Each value takes a character and a separator at least: a header that claims more
        # vertices than the file can hold is refused before anything is allocated for them.
        if len(body) < count * 2 * len(props):
            raise InputError(f"{path}: truncated ({len(body)} bytes cannot hold {count} "
                             f"vertices of {len(props)} values)")
        rows = np.loadtxt(body.decode().splitlines()[:count], ndmin=2)
        out = np.empty(count, dtype=dtype)
        for i, (name, _) in enumerate(props):
            out[name] = rows[:, i]
        return out
    raise InputError(f"{path}: PLY format {fmt!r} is not supported (binary_little_endian, ascii)")


def read_ply(path: Path) -> tuple[Gaussians, dict[str, str]]:
    """Read a 3DGS PLY; returns the Gaussians and notes on conversions applied."""
    v = read_vertices(path)
    names = set(v.dtype.names or ())
    required = [*"xyz", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
                "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"]
    missing = [name for name in required if name not in names]
    if missing:
        raise InputError(f"{path}: missing 3DGS fields {', '.join(missing)} "
                         "(expected the INRIA layout: x y z f_dc_* f_rest_* opacity scale_* rot_*)")
    n_rest = sum(1 for name in names if name.startswith("f_rest_"))
    if n_rest % 3 or int(math.isqrt(n_rest // 3 + 1)) ** 2 != n_rest // 3 + 1:
        raise InputError(f"{path}: {n_rest} f_rest_* fields do not make an SH degree")
    k = n_rest // 3 + 1

    def col(name: str) -> np.ndarray:
        return np.asarray(v[name], dtype=np.float32)

    stacked = np.stack([col(n) for n in required], axis=1)
    if not np.all(np.isfinite(stacked)):
        bad = [n for i, n in enumerate(required) if not np.all(np.isfinite(stacked[:, i]))]
        raise InputError(f"{path}: non-finite values in {', '.join(bad)}")
    notes: dict[str, str] = {}
    opacity = col("opacity")
    if opacity.min() >= 0.0 and opacity.max() <= 1.0:
        notes["opacity"] = "values in [0, 1]: read as post-sigmoid (AnySplat) and converted"
        p = np.clip(opacity, 1e-6, 1 - 1e-6)
        opacity = np.log(p / (1 - p))
    sh = np.zeros((len(v), k, 3), dtype=np.float32)
    sh[:, 0] = np.stack([col(f"f_dc_{c}") for c in range(3)], axis=1)
    if k > 1:
        rest = np.stack([col(f"f_rest_{i}") for i in range(n_rest)], axis=1)
        sh[:, 1:] = rest.reshape(len(v), 3, k - 1).transpose(0, 2, 1)
    g = Gaussians(
        means=torch.from_numpy(np.stack([col(a) for a in "xyz"], axis=1)),
        quats=torch.from_numpy(np.stack([col(f"rot_{i}") for i in range(4)], axis=1)),
        log_scales=torch.from_numpy(np.stack([col(f"scale_{i}") for i in range(3)], axis=1)),
        opacity_logits=torch.from_numpy(opacity.astype(np.float32)),
        sh=torch.from_numpy(sh),
    )
    return g, notes
