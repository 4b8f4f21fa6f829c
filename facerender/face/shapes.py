"""Small analytic shape functions the procedural face is made of: footprints, profiles, the eye opening.

Everything is vectorised over numpy arrays and deterministic (no randomness anywhere in the face).
"""
from __future__ import annotations

import numpy as np


def smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    """0 below e0, 1 above e1, a C1 cubic in between (e0 > e1 gives the falling ramp)."""
    t = np.clip((np.asarray(x, dtype=np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def smootherstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    """Like smoothstep but quintic (C2), for shape blends whose curvature shows in the shading."""
    t = np.clip((np.asarray(x, dtype=np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


def raised_cosine(rho: np.ndarray) -> np.ndarray:
    """½(1 + cos πρ) for ρ < 1, else 0: peaks at exactly 1 at ρ = 0 and never exceeds it."""
    rho = np.abs(np.asarray(rho, dtype=np.float64))
    return np.where(rho < 1.0, 0.5 * (1.0 + np.cos(np.pi * np.minimum(rho, 1.0))), 0.0)


def smooth_kernel(rho: np.ndarray) -> np.ndarray:
    """(1 - ρ²)³ for ρ < 1, else 0: 1 at the centre and C2 at the rim (no visible crease in shading)."""
    r2 = np.minimum(np.asarray(rho, dtype=np.float64) ** 2, 1.0)
    return (1.0 - r2) ** 3


def bump(x: np.ndarray, y: np.ndarray, cx: float, cy: float, rx: float, ry: float) -> np.ndarray:
    """Smooth footprint of an ellipse centred (cx, cy) with radii (rx, ry): 1 at the centre, 0 outside."""
    return smooth_kernel(np.hypot((x - cx) / rx, (y - cy) / ry))


def interp_smooth(x: np.ndarray, table: list[list[float]]) -> np.ndarray:
    """A monotone (PCHIP) curve through the table's (x, value) points, held constant beyond its ends."""
    from scipy.interpolate import PchipInterpolator

    pts = sorted((float(a), float(b)) for a, b in table)
    xs = np.array([p[0] for p in pts])
    vs = np.array([p[1] for p in pts])
    f = PchipInterpolator(xs, vs, extrapolate=False)
    xc = np.clip(np.asarray(x, dtype=np.float64), xs[0], xs[-1])
    return f(xc)


def ellipsoid_field(p: np.ndarray, centre, axes) -> np.ndarray:
    """A distance-like field of an ellipsoid (negative inside, about metres near the surface)."""
    q = (p - np.asarray(centre)) / np.asarray(axes)
    return (np.linalg.norm(q, axis=-1) - 1.0) * float(np.min(axes))


def soft_min(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Smooth union of two fields: exponential smooth minimum (C-infinity, so no crease in shading)."""
    m = np.minimum(a, b)
    return m - k * np.log(np.exp(-(a - m) / k) + np.exp(-(b - m) / k))


class EyeOpening:
    """The almond-shaped opening of one eye on its lid surface, in the eye's own frame.

    The lids lie on an ellipsoid around the eyeball centre (radius ``rho`` in y and z, ``rho * stretch``
    in x). A point of it is given by its lateral offset ``ex`` (metres from the eyeball centre, world x)
    and the sine ``q`` of its elevation about the eye's x axis. The upper and lower margins are
    ``q_top(ex)`` and ``q_bottom(ex)``; at ``ex = 0`` they sit exactly at ±(iris radius), so the lids are
    tangent to the iris in the neutral face.
    """

    def __init__(self, rho: float, stretch: float, iris_radius: float, corner_in, corner_out, mirror: bool):
        self.rho = float(rho)
        self.stretch = float(stretch)
        self.iris_radius = float(iris_radius)
        s = -1.0 if mirror else 1.0
        self.ex_in = s * float(corner_in[0])
        self.ex_out = s * float(corner_out[0])
        self.dy_in = float(corner_in[1])
        self.dy_out = float(corner_out[1])
        # Amplitudes so that the margins pass through ±iris radius at ex = 0.
        u0 = self._u(np.array(0.0))
        yc0 = self._y_corner_line(np.array(0.0))
        self.amp_top = (self.iris_radius - yc0) / self._shape_top(u0)
        self.amp_bottom = (self.iris_radius + yc0) / self._shape_bottom(u0)

    def _u(self, ex):
        return np.clip((np.asarray(ex, dtype=np.float64) - self.ex_in) / (self.ex_out - self.ex_in), 0.0, 1.0)

    def _y_corner_line(self, ex):
        u = self._u(ex)
        return self.dy_in + (self.dy_out - self.dy_in) * u

    @staticmethod
    def _shape_top(u):
        # Upper lid: a full arch, its highest point a little towards the nose.
        return np.sin(np.pi * np.clip(u, 0, 1) ** 0.92) ** 0.75

    @staticmethod
    def _shape_bottom(u):
        # Lower lid: flatter, its lowest point a little towards the ear.
        return np.sin(np.pi * np.clip(u, 0, 1) ** 1.08) ** 0.95

    def r_yz(self, ex):
        """Radius of the lid surface's circle about the eye's x axis at lateral offset ``ex``."""
        t = np.clip(np.asarray(ex, dtype=np.float64) / (self.rho * self.stretch), -0.995, 0.995)
        return self.rho * np.sqrt(1.0 - t * t)

    def y_top(self, ex):
        u = self._u(ex)
        return self._y_corner_line(ex) + self.amp_top * self._shape_top(u)

    def y_bottom(self, ex):
        u = self._u(ex)
        return self._y_corner_line(ex) - self.amp_bottom * self._shape_bottom(u)

    def q_top(self, ex):
        return np.clip(self.y_top(ex) / self.r_yz(ex), -0.99, 0.99)

    def q_bottom(self, ex):
        return np.clip(self.y_bottom(ex) / self.r_yz(ex), -0.99, 0.99)

    def point(self, centre, ex, q, radius_scale=1.0):
        """World positions of lid-surface points (ex, q), optionally on a scaled copy of the surface."""
        ex = np.asarray(ex, dtype=np.float64)
        q = np.clip(np.asarray(q, dtype=np.float64), -0.999, 0.999)
        r = self.r_yz(ex) * radius_scale
        return np.stack([centre[0] + ex, centre[1] + r * q, centre[2] + r * np.sqrt(1 - q * q)], axis=-1)
