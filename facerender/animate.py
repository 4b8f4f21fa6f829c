"""Keyframes and envelopes to FAP streams: ``(frames, 66)`` int arrays sampled at a frame rate.

Interpolation runs in floating point on whole frames and rounds once per value, so a stream
passes exactly through its keyframes and never overshoots them (all easings are monotone).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .errors import FacerenderError
from .faps import N_FAPS

EASINGS = ("linear", "smooth", "step")


class AnimationError(FacerenderError, ValueError):
    """Bad keyframes, durations, frame rates or easing names."""


def _ease(t: np.ndarray, easing: str) -> np.ndarray:
    """Map segment progress t in [0, 1] through a monotone easing curve."""
    if easing == "linear":
        return t
    if easing == "smooth":  # cosine ease-in-out: zero velocity at each keyframe
        return 0.5 - 0.5 * np.cos(np.pi * t)
    if easing == "step":
        return (t >= 1.0).astype(np.float64)
    raise AnimationError(f"unknown easing {easing!r}; choose one of {', '.join(EASINGS)}")


def _values_of(state, where: str) -> np.ndarray:
    values = getattr(state, "values", state)
    arr = np.asarray(values)
    if arr.shape != (N_FAPS,):
        raise AnimationError(f"{where}: a keyframe needs 66 FAP values (FAP 3..68), got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number) or not np.all(np.isfinite(arr)):
        raise AnimationError(f"{where}: keyframe values must be finite numbers")
    return arr.astype(np.float64)


def _check_fps(fps: float) -> float:
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not math.isfinite(fps) or fps <= 0:
        raise AnimationError(f"frame rate must be a positive number, not {fps!r}")
    return float(fps)


def keyframes(times: Sequence[float], states: Sequence, fps: float = 25.0, easing: str = "smooth") -> np.ndarray:
    """Sample the path through ``states`` at ``times`` (seconds, increasing) at ``fps``.

    Returns ``(N, 66)`` int64 with ``N = round(times[-1] * fps) + 1`` frames; frame k is at
    ``k / fps``. Before the first keyframe the first state holds.
    """
    fps = _check_fps(fps)
    if easing not in EASINGS:
        _ease(np.zeros(1), easing)  # raises with the list of names
    if len(times) != len(states) or not len(times):
        raise AnimationError(f"need as many keyframe times as states, got {len(times)} times and {len(states)} states")
    t = np.asarray(times, dtype=np.float64)
    if not np.all(np.isfinite(t)) or t[0] < 0:
        raise AnimationError("keyframe times must be finite and >= 0")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0]) + 1
        raise AnimationError(f"keyframe times must increase: keyframe {k} at {t[k]} s is not after {t[k - 1]} s")
    vals = np.stack([_values_of(s, f"keyframe {i}") for i, s in enumerate(states)])
    n = int(round(t[-1] * fps)) + 1
    clock = np.arange(n) / fps
    seg = np.clip(np.searchsorted(t, clock, side="right") - 1, 0, len(t) - 1)
    nxt = np.minimum(seg + 1, len(t) - 1)
    span = np.where(nxt > seg, t[nxt] - t[seg], 1.0)
    progress = np.clip((clock - t[seg]) / span, 0.0, 1.0)
    w = _ease(progress, easing)[:, None]
    out = vals[seg] * (1.0 - w) + vals[nxt] * w
    return np.rint(out).astype(np.int64)


def envelope(apex, onset: float, hold: float, offset: float, fps: float = 25.0, easing: str = "smooth",
             start=None) -> np.ndarray:
    """An expression's time course: from ``start`` (neutral by default) to ``apex`` over ``onset``
    seconds, held for ``hold`` seconds, and back over ``offset`` seconds (the onset-apex-offset
    profile used in facial-expression research)."""
    for label, d in (("onset", onset), ("hold", hold), ("offset", offset)):
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d < 0:
            raise AnimationError(f"{label} must be a duration in seconds >= 0, not {d!r}")
    base = np.zeros(N_FAPS) if start is None else _values_of(start, "start")
    peak = _values_of(apex, "apex")
    # A zero onset starts at the apex; a zero hold and offset end there.
    times, states = [0.0], [base if onset > 0 else peak]
    for d, s in ((onset, peak), (hold, peak), (offset, base)):
        if d > 0:
            times.append(times[-1] + d)
            states.append(s)
    if len(times) == 1:
        return np.rint(states[0])[None, :].astype(np.int64)
    return keyframes(times, states, fps=fps, easing=easing)
