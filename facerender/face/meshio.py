"""Byte-exact reading and writing of the shipped mesh (binary PLY with RGBA vertex colours).

The PLY is written by hand, not by trimesh, so the same arrays always give the same bytes (the
regression test compares the shipped files with a fresh build byte for byte).
"""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from ..errors import FacerenderError

_HEADER = (
    "ply\nformat binary_little_endian 1.0\ncomment facerender procedural MPEG-4 face\n"
    "element vertex {nv}\nproperty double x\nproperty double y\nproperty double z\n"
    "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n"
    "element face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
)

_VERTEX = np.dtype([("p", "<f8", 3), ("c", "u1", 4)])
_FACE = np.dtype([("n", "u1"), ("i", "<i4", 3)])


def ply_bytes(vertices: np.ndarray, faces: np.ndarray, colors: np.ndarray) -> bytes:
    """The binary PLY file of a triangle mesh with RGBA vertex colours."""
    vrec = np.empty(len(vertices), dtype=_VERTEX)
    vrec["p"] = vertices
    vrec["c"] = colors
    frec = np.empty(len(faces), dtype=_FACE)
    frec["n"] = 3
    frec["i"] = faces
    buf = io.BytesIO()
    buf.write(_HEADER.format(nv=len(vertices), nf=len(faces)).encode("ascii"))
    buf.write(vrec.tobytes())
    buf.write(frec.tobytes())
    return buf.getvalue()


def read_own_ply(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(vertices, faces, colors) if ``path`` is a PLY in exactly our layout, else None (use trimesh)."""
    data = Path(path).read_bytes()
    end = data.find(b"end_header\n")
    if end < 0:
        return None
    header = data[: end + len("end_header\n")].decode("ascii", "replace")
    lines = header.splitlines()
    try:
        nv = int(next(ln.split()[2] for ln in lines if ln.startswith("element vertex")))
        nf = int(next(ln.split()[2] for ln in lines if ln.startswith("element face")))
    except (StopIteration, ValueError, IndexError):
        return None
    if header != _HEADER.format(nv=nv, nf=nf):
        return None
    body = data[len(header):]
    need = nv * _VERTEX.itemsize + nf * _FACE.itemsize
    if len(body) != need:
        raise FacerenderError(f"{path}: truncated or padded PLY ({len(body)} bytes of data, expected {need})")
    vrec = np.frombuffer(body, dtype=_VERTEX, count=nv)
    frec = np.frombuffer(body, dtype=_FACE, count=nf, offset=nv * _VERTEX.itemsize)
    return (vrec["p"].astype(np.float64), frec["i"].astype(np.int64), vrec["c"].astype(np.uint8))
