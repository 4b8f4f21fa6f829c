"""The translation step's product: the cached fields (``basis.py``) as dense blocks, one matrix product each.

Kept apart from ``basis.py``, whose code is part of the fields' cache key: how the product is laid out
does not change the fields, so changing it must not invalidate every model's cache.
"""
from __future__ import annotations

import numpy as np

from .. import faps


RUN_GAP = 16  # vertices: runs of moved vertices closer than this are added as one slice (the gap's rows are zero)


class TranslationBasis:
    """The translational FAPs' fields as one dense float32 block over the vertices they move: a batch is
    one matrix product (linear in the values, so morph targets reproduce it exactly), added to the frames
    slice by slice. The moved vertices lie in about 200 runs of consecutive indices (the mesh is built
    part by part), so the product's columns are laid out run after run (with the few vertices of gaps
    shorter than ``RUN_GAP`` as zero columns) and each run is one contiguous add; a fancy-indexed scatter
    of every frame's 130 000 coordinates took most of the translation step."""

    CHUNK = 128  # frames per product: big enough for BLAS, the (frames, 3 x vertices) float32 temporary ~50 MB

    def __init__(self, model, fields):
        from .knees import FIRST_KEY

        nv = len(model.vertices)
        nums = sorted(fields)
        touched = np.zeros(nv, dtype=bool)  # the union of the supports (cheaper than np.unique)
        for k in nums:
            touched[fields[k][0]] = True
        moved = np.flatnonzero(touched)
        if len(moved):
            breaks = np.flatnonzero(np.diff(moved) > RUN_GAP)
            starts, ends = np.r_[moved[0], moved[breaks + 1]], np.r_[moved[breaks] + 1, moved[-1] + 1]
        else:
            starts = ends = np.zeros(0, dtype=np.int64)
        lengths = ends - starts
        offsets = np.r_[0, np.cumsum(lengths)]
        covered = np.repeat(starts - offsets[:-1], lengths) + np.arange(offsets[-1])  # the runs, end to end
        pos = np.full(nv, -1, dtype=np.int64)
        pos[covered] = np.arange(len(covered))
        B = np.zeros((len(nums), len(covered), 3), dtype=np.float32)
        for r, k in enumerate(nums):
            ids, vec, _ = fields[k]
            B[r, pos[ids]] = vec
        # (first, last + 1) coordinate of each run in a frame, and in the product's columns
        self.runs = [(3 * int(a), 3 * int(b), 3 * int(o), 3 * int(p))
                     for a, b, o, p in zip(starts, ends, offsets[:-1], offsets[1:])]
        # a FAP's field takes its value's column; a knee's (knees.py) the column after the 66 values
        self.cols = np.array([faps.get(k).index if k < FIRST_KEY else faps.N_FAPS + k - FIRST_KEY for k in nums],
                             dtype=np.int64)
        self.B = B.reshape(len(nums), -1)
        self.fields = fields
        self.fap_indices = sorted(faps.get(k).index for k in fields if k < FIRST_KEY)
        self.n_fap_rows = len(self.fap_indices)  # the FAPs' rows come first (keys sorted), the knees' after

    def field(self, index: int, n_vertices: int) -> np.ndarray:
        """(V, 3) displacement of the FAP at 0-based ``index`` per unit of its value."""
        out = np.zeros((n_vertices, 3))
        num = index + faps.FIRST_FAP
        if num in self.fields:
            ids, vec, _ = self.fields[num]
            out[ids] = vec  # float32 as stored, widened
        return out

    def add_to(self, out: np.ndarray, V: np.ndarray) -> None:
        """out[n] += Σ_k V[n, k] · field_k (V: the 66 values, then the knees' excesses, which may be left off).

        Products run in float32 (the fields are stored so; a millimetre move is exact to ~1e-10 m) and are
        added run by run to a chunk of frames at once (float64: the result is the same as adding the
        moved coordinates one by one)."""
        rows = len(self.cols) if V.shape[1] > faps.N_FAPS else self.n_fap_rows  # without excesses: FAPs only
        sub = V[:, self.cols[:rows]]
        if not np.any(sub):
            return
        sub = sub.astype(np.float32)
        B = self.B[:rows]
        flat_out = out.reshape(len(out), -1)
        for lo in range(0, len(V), self.CHUNK):
            u = sub[lo:lo + self.CHUNK] @ B  # (frames, 3 * the covered vertices)
            frames = flat_out[lo:lo + self.CHUNK]
            for a, b, i, j in self.runs:
                frames[:, a:b] += u[:, i:j]
