"""Deform a face model by FAP values: pure, batched functions of (model, values[N, 66]) -> vertices[N, V, 3].

Steps, in order (each skipped when its FAPs are all zero in the batch):

0. couplings — secondary motion tied to a FAP (``data/face/couplings.csv``: a raised cheek raises the
   lower lid), added to the values the steps see; then neighbouring lip points follow each other
   beyond the strain their skin takes (``follow.py``, ``data/face/follow.csv``; a dead zone, so values
   within it pass unchanged); then a lip group moved past its knee hands the excess to a field of its
   own (``knees.py``, ``data/face/knees.csv``: a lower lip dropped far takes the mandible region along);
1. translations — one dense matrix product: each translational FAP has a precomputed displacement
   field (``fields.py``, cached by ``basis.py``: a falloff around its feature point times its region
   mask and side, sliding along the head's coarse shape for the lip, brow and cheek-lift FAPs); its
   feature point moves exactly ``value × FAPU`` along the FAP's direction;
2. eyelids — rotate about the eyeball centre (they slide over the eye); the margin's height moves
   exactly ``value × IRISD``, and ``close_t + close_b = 1024`` makes the margins meet;
3. eyeballs — pupil dilation (scale ``1 + value/1024``), then yaw/pitch ``value × 1e-5`` rad about the centre;
4. tongue roll — the tongue's sides curl up about its midline;
5. jaw — ``open_jaw`` rotates the mandible about the hinge and slides it down so 2.1 drops exactly
   ``value × MNS``;
6. lip contact — where the lower lip would pass through the upper one, the lip that did not move is pushed;
7. head — pitch/yaw/roll about 7.1, the neck blending to its base.
"""
from __future__ import annotations

import numpy as np

from .. import faps
from ..errors import FacerenderError
from .basis import load_fields, model_key
from .translation import TranslationBasis
from .follow import Follow
from .knees import Knees
from .shapes import raised_cosine
from .tables import load_tables
from .weights import head_weight, jaw_weight

N = faps.N_FAPS
I = {f.name: f.index for f in faps.low_level()}
JAW_MAX_ANGLE = 0.45  # rad; beyond this the mandible slides down instead of rotating further
JAW_ROTATION_SHARE = 0.85  # part of the chin's drop made by rotation (the rest by the condyle's slide)
JAW_KNEE = 900  # MNS: a drop beyond this (the library's largest is 647) is carried by the wide jaw field
LIP_PUSH_RADIUS = 0.010  # metres over which a pushed lip carries its neighbours ...
LIP_PUSH_SPREAD = 2.5  # ... or this many times the push, if longer (a centimetre's push would crush 10 mm)
LIP_PUSH_REACH = 0.045  # metres: the farthest a push can spread
TONGUE_ROLL_KNEE = 0.42  # rad: the tongue curls as before up to here (the library's 0.2 rad, 0.4 at 2x) ...
TONGUE_ROLL_RIGID = 0.3  # ... and beyond it turns its sides nearly rigidly, from this share of its half-width out
# An upper lid opened past the first knee value (IRISD of -close_t) blends, by the second, into a
# rotation shaped for a wide-open lid (``lid_open_profile``): the margin nears the top of the eyeball,
# and the usual linear fade over the skin above it compressed the rows crowded just above the lid
# (where its surface meets the skin, some of them folded already at rest) until they turned over.
# Up to the knee (every library state: fear opens its lids 338, surprise 194) the lid moves as before;
# at (410, 450) mei's lid folded from -375 to the knee in the plain rotation (one triangle a side).
LID_OPEN_KNEE = (350.0, 390.0)
LID_OPEN_BAND = (0.20, 0.32)  # rad above the margin: the exact margin's rotation hands over to the smoothed one by the first; the crowded rows (the build's lid zone, 3 mm of a 12.75 mm lid: 0.235 rad) end by the second
LID_OPEN_SPAN = 2.0  # rad over the eye centre where an opened lid's rotation has faded out
LID_OPEN_SMOOTH = (0.006, 0.008)  # metres: the Gaussian over which the rotation is smoothed across x, and for a lid opened as far as LID_OPEN_FAR[1] (6 mm alone folds at -814, fear at 2x; 4, 7 or 8 mm alone from -562 or -581)
LID_OPEN_FAR = (600.0, 640.0)  # IRISD of opening over which the smoothing widens (a band to 800 folded 1-2 triangles a side from -608 to -800 on the default face, ada and noor: in-between widths fold; with 640 the default face is clean to -952)
LID_OPEN_SAMPLES = 97
LID_MEET = (768.0, 1e-9)  # close_t + close_b from which closing lids take up a gap between their margins (to meet at 1024), and the gap (m) below which there is none
LID_TOP_FADE = 0.01  # (sin of) the angle past LID_TOP[0] over which the margin hands over to the smoothed rotation
LID_TOP = (1.43, 1.53)  # rad over the eye centre: an opened margin's angle is exact to the first (past -600 IRISD on every model) and eases towards the second


def coupling_matrix(model) -> np.ndarray | None:
    """(66, 66) matrix C of the secondary motions in ``data/face/couplings.csv``: the values the steps
    see are ``V + V @ C`` (a raised cheek also raises the lower lid: ratio mm of target per mm of
    source, converted between the two FAPs' units). None when there is nothing to couple."""
    import csv
    from importlib import resources

    C = np.zeros((N, N))
    with resources.files("facerender.data").joinpath("face/couplings.csv").open(newline="") as fh:
        for line, r in enumerate(csv.DictReader(fh), start=2):
            try:
                src, tgt, ratio = faps.get(int(r["source"])), faps.get(int(r["target"])), float(r["ratio"])
            except (KeyError, ValueError, FacerenderError) as exc:
                raise DeformError(f"data/face/couplings.csv line {line}: {exc}") from None
            if src.number in model.disabled or tgt.number in model.disabled:
                continue
            C[src.index, tgt.index] += ratio * model.fapu[src.unit] / model.fapu[tgt.unit]
    return C if np.any(C) else None


class DeformError(FacerenderError, ValueError):
    """Bad FAP values for deform (shape, non-finite numbers)."""


def _median(x: np.ndarray) -> float:
    """np.median without its lazy import of numpy.ma (20 ms of the deformer's cold start)."""
    s = np.sort(np.asarray(x, dtype=np.float64).ravel())
    n = len(s)
    return float(s[n // 2]) if n % 2 else float(0.5 * (s[n // 2 - 1] + s[n // 2]))


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


class Deformer:
    """Everything precomputed for one model: the translation basis, lid/eye/jaw/lip tables."""

    def __init__(self, model):
        self.model = model
        v0 = np.asarray(model.vertices, dtype=np.float64)
        self.v0 = v0
        nv = len(v0)
        self.disabled = np.zeros(N, dtype=bool)
        for num in model.disabled:
            self.disabled[num - faps.FIRST_FAP] = True

        # ---- 1. translation basis: one field per FAP (fields.py), cached next to the shipped face
        key = model_key(model)
        fields, self.fields_source = load_fields(model, key=key)
        self.translation = TranslationBasis(model, fields)
        self.translation_faps = self.translation.fap_indices
        self.translation_mask = np.zeros(N, dtype=bool)
        self.translation_mask[self.translation_faps] = True

        self.coupling = coupling_matrix(model)
        self.follow = Follow(model)
        self.knees = Knees(model)
        # the lids', jaw's and lips' per-vertex tables: cached beside the fields (tables.py)
        tables, self.tables_source = load_tables(model, key, self._compute_tables)
        for name, value in tables.items():
            setattr(self, name, value)
        self._init_eyes()
        self._init_tongue()
        self.head_neck = np.nonzero(self.head_w < 1.0)[0]
        self.head_pivot = model.fp("7.1") if "7.1" in model.fp_positions else None

    # ---- tables ----------------------------------------------------------------------------------
    TABLES = ("lids", "jaw_ok", "jaw_ids", "jaw_w", "jaw_chin_w", "jaw_wide_w", "hinge", "mns", "chin_vertex",
              "lips_ok", "lip_up", "lip_lo", "lip_push", "head_w")

    def _compute_tables(self) -> dict:
        """The lids', jaw's and lips' tables, computed (``tables.py`` caches them)."""
        self._init_lids()
        self._init_jaw()
        self._init_lips()
        self.head_w = head_weight(self.model)
        return {name: getattr(self, name) for name in self.TABLES if hasattr(self, name)}

    def _init_lids(self):
        m = self.model
        self.lids = []
        for key, f_top, f_bot in (("l", "close_t_l_eyelid", "close_b_l_eyelid"),
                                  ("r", "close_t_r_eyelid", "close_b_r_eyelid")):
            piv = m.pivots.get(f"eye_{key}")
            up_c, lo_c = m.contours.get(f"lid_upper_{key}"), m.contours.get(f"lid_lower_{key}")
            if piv is None or up_c is None or lo_c is None:
                continue
            E = np.asarray(piv["centre"], dtype=np.float64)
            rel = self.v0 - E
            ex = rel[:, 0]
            psi = np.arctan2(rel[:, 1], rel[:, 2])
            ryz = np.hypot(rel[:, 1], rel[:, 2])

            def margin(contour):
                c = np.asarray(contour)
                order = np.argsort(ex[c])
                return ex[c][order], psi[c][order], ryz[c][order]

            ux, upsi, ur = margin(up_c)
            lx, lpsi, _ = margin(lo_c)
            x_lo, x_hi = max(ux[0], lx[0]), min(ux[-1], lx[-1])
            rho = float(np.max(ryz[np.asarray(up_c)]))
            cand = np.nonzero((np.abs(ex) < x_hi - x_lo) & (rel[:, 2] > -0.2 * rho)
                              & np.isin(m.region, [m.region_names.index(n) for n in
                                                   ("upper_lid_l", "upper_lid_r", "lower_lid_l", "lower_lid_r",
                                                    "brow_l", "brow_r", "forehead", "cheek_l", "cheek_r",
                                                    "nose", "scalp")]))[0]
            cand = cand[(ex[cand] >= x_lo) & (ex[cand] <= x_hi)]
            pt = np.interp(ex[cand], ux, upsi)
            pb = np.interp(ex[cand], lx, lpsi)
            gap = pt - pb
            is_up = psi[cand] >= 0.5 * (pt + pb)
            span_up = np.minimum(1.45, pt + 1.15) - pt
            span_lo = pb - np.maximum(-1.3, pb - 0.9)
            t_up = np.clip(1.0 - (psi[cand] - pt) / span_up, 0.0, 1.0)
            t_lo = np.clip(1.0 - (pb - psi[cand]) / span_lo, 0.0, 1.0)
            r_margin = np.interp(ex[cand], ux, ur)  # the lid surface's radius over this lateral position
            radial = raised_cosine(np.maximum(ryz[cand] - r_margin, 0.0) / 0.004)
            t = np.where(is_up, t_up, t_lo) * radial
            u = psi[cand] - pt  # angle above the upper margin
            t_open = np.where(is_up, lid_open_profile(u, LID_OPEN_SPAN - pt) * radial, 0.0)
            keep = (np.maximum(t, t_open) > 1e-6) & (gap > 1e-6)
            # the rotation of an opened lid is smooth across x: sampled along the lid, smoothed over
            # LID_OPEN_SMOOTH (a Gaussian) and read back at each vertex
            xs = np.linspace(x_lo, x_hi, LID_OPEN_SAMPLES)
            along = np.argsort(ex[np.asarray(up_c)])  # the margins' points in x order (paired by index)

            def smoothing(width):
                g = np.exp(-0.5 * ((xs[:, None] - xs[None, :]) / width) ** 2)
                return (g / g.sum(axis=1, keepdims=True)).T

            self.lids.append({
                "ids": cand[keep], "psi": psi[cand][keep], "ryz": ryz[cand][keep], "pt": pt[keep], "pb": pb[keep],
                "t": t[keep], "up": is_up[keep], "E": E, "top": I[f_top], "bot": I[f_bot],
                "hi": (pt + span_up)[keep], "lo": (pb - span_lo)[keep],
                "t_open": t_open[keep], "w_exact": np.clip(1.0 - u / LID_OPEN_BAND[0], 0.0, 1.0)[keep],
                "xs_pt": np.interp(xs, ux, upsi), "xs_pb": np.interp(xs, lx, lpsi),
                "xs_smooth": smoothing(LID_OPEN_SMOOTH[0]), "xs_smooth_far": smoothing(LID_OPEN_SMOOTH[1]),
                "xs_at": (np.interp(ex[cand][keep], xs, np.arange(len(xs)))),
                # the margins' points, paired by index (same x), for _lids_meet
                "m_up": np.asarray(up_c)[along], "m_lo": np.asarray(lo_c)[along], "m_x": ex[np.asarray(up_c)][along],
                "x": ex[cand][keep],
            })

    def _init_eyes(self):
        m = self.model
        self.eyes = []
        for key, yaw, pitch, dil in (("l", "yaw_l_eyeball", "pitch_l_eyeball", "dilate_l_pupil"),
                                     ("r", "yaw_r_eyeball", "pitch_r_eyeball", "dilate_r_pupil")):
            piv = m.pivots.get(f"eye_{key}")
            ids = np.nonzero(m.region == m.region_names.index(f"eyeball_{key}"))[0]
            if piv is None or len(ids) == 0:
                continue
            E = np.asarray(piv["centre"], dtype=np.float64)
            local = self.v0[ids] - E
            r = np.linalg.norm(local, axis=1)
            gamma = np.arccos(np.clip(local[:, 2] / np.maximum(r, 1e-12), -1, 1))
            xy = local[:, :2]
            nxy = np.linalg.norm(xy, axis=1, keepdims=True)
            u = np.where(nxy > 1e-12, xy / np.maximum(nxy, 1e-12), 0.0)
            R = float(piv["radius"]) if "radius" in piv else _median(r)
            # the drawn iris (pivot 'iris_radius'; without it, IRISD0/2: the lids' distance) and its pupil of 1/3
            iris_r = float(piv.get("iris_radius", m.fapu["IRISD"] * 1024.0 / 2))
            gi = float(np.arcsin(min(0.99, iris_r / R)))
            gp = float(np.arcsin(min(0.99, iris_r / 3 / R)))
            self.eyes.append({"ids": ids, "E": E, "local": local, "r": r, "gamma": gamma, "u": u, "gi": gi, "gp": gp,
                              "yaw": I[yaw], "pitch": I[pitch], "dil": I[dil]})

    def _init_jaw(self):
        m = self.model
        self.jaw_ok = "2.1" in m.fp_positions and not self.disabled[I["open_jaw"]]
        if not self.jaw_ok:
            return
        w = jaw_weight(m)
        wide = jaw_weight(m, wide=True)
        self.jaw_ids = np.nonzero((w > 1e-7) | (wide > 1e-7))[0]
        self.jaw_w = w[self.jaw_ids]
        chin = m.feature_points.get("2.1")
        self.jaw_chin_w = float(w[chin]) if chin is not None else 1.0
        self.jaw_wide_w = wide[self.jaw_ids] / (float(wide[chin]) if chin is not None else 1.0)
        from .weights import _default_hinge

        self.hinge = np.asarray(m.pivots.get("jaw_hinge", _default_hinge(m)), dtype=np.float64)
        self.mns = m.fapu["MNS"]
        self.chin_vertex = chin

    def _init_lips(self):
        m = self.model
        up, lo = m.contours.get("lip_upper"), m.contours.get("lip_lower")
        self.lips_ok = up is not None and lo is not None and len(up) == len(lo) and len(up) > 2
        if not self.lips_ok:
            return
        self.lip_up = np.asarray(up)[1:-1]
        self.lip_lo = np.asarray(lo)[1:-1]
        x_c = self.v0[self.lip_up, 0]
        from .weights import mouth_side

        side = mouth_side(m)
        out = {}
        soft = np.isin(m.region, [m.region_names.index(n) for n in ("teeth_upper", "teeth_lower", "tongue")], invert=True)
        for name, contour, sel in (("up", self.lip_up, (side > 0.999) & soft), ("lo", self.lip_lo, (side < -0.999) & soft)):
            cand = np.nonzero(sel)[0]
            # the lip's point at the vertex's x, interpolated between the contour's vertices (the nearest
            # one's push and distance stepped from one to the next: 2-4 folded triangles beside the nose
            # wing on four identities when a raised lower lip pushed the upper one 10 mm)
            x = np.clip(self.v0[cand, 0], x_c[0], x_c[-1])
            j = np.clip(np.searchsorted(x_c, x, side="right") - 1, 0, len(x_c) - 2)
            f = (x - x_c[j]) / (x_c[j + 1] - x_c[j])
            p = (1.0 - f)[:, None] * self.v0[contour[j]] + f[:, None] * self.v0[contour[j + 1]]
            d = np.linalg.norm(self.v0[cand] - p, axis=1)
            keep = d < LIP_PUSH_REACH
            out[name] = (cand[keep], j[keep], f[keep], d[keep])
        self.lip_push = out

    def _init_tongue(self):
        m = self.model
        ids = np.nonzero(m.region == m.region_names.index("tongue"))[0]
        self.tongue_ids = ids
        if len(ids):
            tv = self.v0[ids]
            self.tongue_axis_y = _median(tv[:, 1])
            self.tongue_half_w = float(np.max(np.abs(tv[:, 0])))

    # ---- the deformation -------------------------------------------------------------------------
    def __call__(self, values: np.ndarray) -> np.ndarray:
        vals = _check_values(values)
        single = vals.ndim == 1
        V = vals[None, :] if single else vals
        V = np.where(self.disabled[None, :], 0.0, V)
        if self.coupling is not None:
            src = np.any(self.coupling != 0, axis=1)
            if np.any(V[:, src]):
                V = V + V[:, src] @ self.coupling[src]
        if len(self.follow.columns) and np.any(V[:, self.follow.columns]):
            V = self.follow(V)
        extra = None
        if len(self.knees.columns) and np.any(V[:, self.knees.columns]):
            V, extra = self.knees(V)
        n = len(V)
        out = np.empty((n,) + self.v0.shape)
        nz = np.any(V != 0, axis=0)
        out[:] = self.v0
        if extra is not None and np.any(extra):
            self.translation.add_to(out, np.concatenate([V, extra], axis=1))
        elif np.any(nz & self.translation_mask):
            self.translation.add_to(out, V)
        for lid in self.lids:
            _frames(self._lids, out, V, [lid["top"], lid["bot"]], lid)
        for eye in self.eyes:
            _frames(self._eye, out, V, [eye["yaw"], eye["pitch"], eye["dil"]], eye)
        if len(self.tongue_ids):
            _frames(self._tongue_roll, out, V, [I["tongue_roll"]])
        if self.jaw_ok:
            _frames(self._jaw, out, V, [I["open_jaw"]])
        if self.lips_ok:
            self._lip_contact(out)
        if self.head_pivot is not None:
            _frames(self._head, out, V, [I["head_pitch"], I["head_yaw"], I["head_roll"]])
        return out[0] if single else out

    def _lids(self, out, V, lid):
        ct = V[:, lid["top"]][:, None] / 1024.0
        cb = V[:, lid["bot"]][:, None] / 1024.0
        qt, qb = np.sin(lid["pt"])[None, :], np.sin(lid["pb"])[None, :]
        nt = qt - ct * (qt - qb)
        nb = qb + cb * (qt - qb)
        meet = nt < nb  # over-closed: the lids meet in between and go no further
        mid = 0.5 * (nt + nb)
        nt = np.where(meet, mid, nt)
        nb = np.where(meet, mid, nb)
        nt_open = nt
        nt = np.minimum(nt, np.sin(lid["hi"] - 0.08)[None, :])
        nb = np.maximum(nb, np.sin(lid["lo"] + 0.08)[None, :])
        d_up = np.arcsin(np.clip(nt, -1, 1)) - lid["pt"][None, :]
        d_lo = np.arcsin(np.clip(nb, -1, 1)) - lid["pb"][None, :]
        delta = np.where(lid["up"][None, :], d_up, d_lo) * lid["t"][None, :]
        a = np.clip((-V[:, lid["top"]] - LID_OPEN_KNEE[0]) / (LID_OPEN_KNEE[1] - LID_OPEN_KNEE[0]), 0.0, 1.0)[:, None]
        rows = np.nonzero(a[:, 0] > 0)[0]  # only the frames opened past the knee
        if len(rows):
            h, ar = nt_open[rows], a[rows]
            d_open = lid_margin_angle(h) - lid["pt"][None, :]
            # exact where the margin can be (up to LID_TOP[0]); asked past it, even the margin takes the
            # rotation smoothed across x (easing towards the top kinked it where the easing began)
            exact = np.clip((np.sin(LID_TOP[0]) + LID_TOP_FADE - h) / LID_TOP_FADE, 0.0, 1.0)
            delta[rows] = (1.0 - ar) * delta[rows] + ar * self._lid_open_delta(lid, ct[rows], d_open, exact)
        psi = lid["psi"][None, :] + delta
        r = lid["ryz"][None, :]
        E = lid["E"]
        ids = lid["ids"]
        y_new = E[1] + r * np.sin(psi)
        z_new = E[2] + r * np.cos(psi)
        moved = delta != 0  # a vertex the rotation does not reach stays bit-exact
        out[:, ids, 1] += np.where(moved, y_new - self.v0[ids, 1][None, :], 0.0)
        out[:, ids, 2] += np.where(moved, z_new - self.v0[ids, 2][None, :], 0.0)
        self._lids_meet(out, 1024.0 * (ct + cb)[:, 0], lid)

    @staticmethod
    def _lids_meet(out, closure, lid):
        """Closed lids meet exactly even where the translation step moved their margins apart (a cheek lifted
        past its knee carries the lower lid up more than the upper one): as ``close_t + close_b`` goes from
        ``LID_MEET[0]`` to 1024, each margin takes half the gap to its pair, the lid's rotation share
        (1 at the margin) of it at every lid vertex, read across x. Zero where the margins were moved alike
        (every library state), so those deform as before."""
        q = np.clip((closure - LID_MEET[0]) / (1024.0 - LID_MEET[0]), 0.0, 1.0)
        rows = np.flatnonzero(q > 0)
        if not len(rows):
            return
        up, lo, ids = lid["m_up"], lid["m_lo"], lid["ids"]
        half = 0.5 * (out[np.ix_(rows, up)] - out[np.ix_(rows, lo)])  # (frames, margin points, 3)
        if not np.any(np.abs(half) > LID_MEET[1]):
            return
        xm, x = lid["m_x"], lid["x"]
        share = lid["t"] * np.where(lid["up"], -1.0, 1.0)  # the upper lid comes down, the lower one up
        for n, r in enumerate(rows):
            at = np.stack([np.interp(x, xm, half[n, :, c]) for c in range(3)], axis=-1)
            out[r, ids] += (q[r] * share)[:, None] * at

    @staticmethod
    def _lid_open_delta(lid, ct, d_up, exact):
        """The upper lid's rotation per vertex when opened past the knee: ``lid_open_profile`` of the
        angle above the margin times the margin's rotation, exact at the margin and smoothed across x
        above it (the rows crowded above the lid take the same rotation as their neighbours)."""
        qt, qb = np.sin(lid["xs_pt"]), np.sin(lid["xs_pb"])
        d = lid_margin_angle(qt[None, :] - ct * (qt - qb)[None, :]) - lid["xs_pt"][None, :]
        far = np.clip((-1024.0 * ct - LID_OPEN_FAR[0]) / (LID_OPEN_FAR[1] - LID_OPEN_FAR[0]), 0.0, 1.0)
        d = (1.0 - far) * (d @ lid["xs_smooth"]) + far * (d @ lid["xs_smooth_far"])
        k = lid["xs_at"]
        j = np.minimum(k.astype(np.int64), d.shape[1] - 2)
        f = k - j
        d_s = d[:, j] * (1.0 - f) + d[:, j + 1] * f
        w = lid["w_exact"][None, :] * exact
        return np.where(lid["up"][None, :], (w * d_up + (1.0 - w) * d_s) * lid["t_open"][None, :], 0.0)

    def _eye(self, out, V, eye):
        n = len(V)
        local = np.broadcast_to(eye["local"], (n,) + eye["local"].shape)
        dil = V[:, eye["dil"]]
        if np.any(dil != 0):
            s = np.clip(1.0 + dil / 1024.0, 0.25, 2.2)[:, None]
            g = eye["gamma"][None, :]
            gp, gi = eye["gp"], eye["gi"]
            g_new = np.where(g <= gp, g * s, np.where(g < gi, gi - (gi - g) * (gi - s * gp) / (gi - gp), g))
            r = eye["r"][None, :]
            sg = np.sin(g_new) * r
            local = np.stack([sg * eye["u"][None, :, 0], sg * eye["u"][None, :, 1], np.cos(g_new) * r], axis=-1)
        R = _rot_y(V[:, eye["yaw"]] * 1e-5) @ _rot_x(V[:, eye["pitch"]] * 1e-5)
        ids = eye["ids"]
        shift = out[:, ids[0], :] - self.v0[ids[0]]  # thrust (a rigid translation of the whole eyeball)
        out[:, ids, :] = np.einsum("nij,nvj->nvi", R, local) + eye["E"] + shift[:, None, :]

    def _tongue_roll(self, out, V):
        ids = self.tongue_ids
        theta = V[:, I["tongue_roll"]][:, None] * 1e-5
        p = out[:, ids, :]
        x = self.v0[ids, 0][None, :]
        from .shapes import smoothstep

        # each side turns about the midline by its own angle, rising from 0 at the midline to theta at the
        # border; a surface's tilt is then the angle plus |x| times its slope, which passes 90 degrees where
        # a steep ramp meets a large angle (the dorsum folded past 78 750). Up to TONGUE_ROLL_KNEE the ramp
        # is as before; the angle beyond it turns the sides nearly rigidly, which tilts the surface least
        hw = self.tongue_half_w
        s = np.abs(x)
        inner = np.minimum(theta, TONGUE_ROLL_KNEE) * smoothstep(0.15 * hw, hw, s)
        phi = np.sign(x) * (inner + np.maximum(theta - TONGUE_ROLL_KNEE, 0.0) * _even_turn(s, TONGUE_ROLL_RIGID * hw, hw))
        c, s = np.cos(phi), np.sin(phi)
        dy = p[..., 1] - self.tongue_axis_y
        px = p[..., 0]
        out[:, ids, 0] = px * c - dy * s
        out[:, ids, 1] = self.tongue_axis_y + px * s + dy * c

    def _jaw(self, out, V):
        d = V[:, I["open_jaw"]] * self.mns  # wanted drop of 2.1 (n,)
        if self.chin_vertex is not None:
            chin = out[:, self.chin_vertex, :]
        else:
            chin = np.broadcast_to(self.model.fp("2.1"), (len(V), 3))
        h = self.hinge
        a, b = chin[:, 1] - h[1], chin[:, 2] - h[2]
        r = np.hypot(a, b)
        phi = np.arctan2(a, b)
        def turn(drop):  # the mandible's angle and the condyle's slide that lower the chin by ``drop``
            theta = np.clip(JAW_ROTATION_SHARE * drop / np.maximum(r, 1e-9), -JAW_MAX_ANGLE, JAW_MAX_ANGLE)
            return theta, drop - (a - r * np.sin(phi - theta))  # the slide makes up the rest, exactly

        theta, slide = turn(d)
        wj = self.jaw_w / self.jaw_chin_w
        ids = self.jaw_ids
        ang = theta[:, None] * wj[None, :]
        down = slide[:, None] * wj[None, :]
        beyond = d > JAW_KNEE * self.mns
        if np.any(beyond):  # the drop past the knee is carried by the wide field (both are 1 at the chin)
            th_k, sl_k = turn(np.minimum(d, JAW_KNEE * self.mns))
            ww = self.jaw_wide_w[None, :]
            ang = np.where(beyond[:, None], th_k[:, None] * wj[None, :] + (theta - th_k)[:, None] * ww, ang)
            down = np.where(beyond[:, None], sl_k[:, None] * wj[None, :] + (slide - sl_k)[:, None] * ww, down)
        p = out[:, ids, :]
        py, pz = p[..., 1] - h[1], p[..., 2] - h[2]
        c, s = np.cos(ang), np.sin(ang)
        out[:, ids, 1] = h[1] + py * c - pz * s - down
        out[:, ids, 2] = h[2] + py * s + pz * c

    def _lip_contact(self, out):
        yu = out[:, self.lip_up, 1]
        yl = out[:, self.lip_lo, 1]
        over = yl - yu
        if not np.any(over > 0):
            return
        over = np.maximum(over, 0.0)
        y0u, y0l = self.v0[self.lip_up, 1], self.v0[self.lip_lo, 1]
        a_u = np.maximum(0.0, y0u - yu)  # how far the upper lip came down
        a_l = np.maximum(0.0, yl - y0l)  # how far the lower lip came up
        tot = a_u + a_l
        share_u = np.where(tot > 1e-12, a_l / np.maximum(tot, 1e-12), 0.5)
        for name, push, sign in (("up", over * share_u, 1.0), ("lo", over * (1 - share_u), -1.0)):
            ids, j, f, d = self.lip_push[name]
            # the push fades over LIP_PUSH_RADIUS, or over LIP_PUSH_SPREAD times itself when that is longer
            rad = np.minimum(np.maximum(LIP_PUSH_RADIUS, LIP_PUSH_SPREAD * np.max(push, axis=1)), LIP_PUSH_REACH)
            near = d < rad.max()  # only the vertices some frame's push reaches (usually those within 10 mm)
            ids, j, f, d = ids[near], j[near], f[near], d[near]
            g = raised_cosine(d[None, :] / rad[:, None])
            out[:, ids, 1] += sign * (push[:, j] * (1.0 - f) + push[:, j + 1] * f) * g

    def _head(self, out, V):
        R = (_rot_y(V[:, I["head_yaw"]] * 1e-5) @ _rot_x(V[:, I["head_pitch"]] * 1e-5)
             @ _rot_z(V[:, I["head_roll"]] * 1e-5))
        c = self.head_pivot
        neck = self.head_neck
        keep = out[:, neck, :]
        out -= c
        out[:] = np.einsum("nvj,nij->nvi", out, R, optimize=True)
        out += c
        w = self.head_w[neck][None, :, None]  # the neck blends from the rotated head to its fixed base
        out[:, neck, :] = w * out[:, neck, :] + (1 - w) * keep


def _even_turn(s: np.ndarray, w: float, hw: float) -> np.ndarray:
    """Share of a tongue curl's angle at |x| = s whose surface tilt d(s g)/ds is a smoothstep from 0 at the
    midline to its flat top at ``w``: g = (1/s) ∫ tilt, scaled so g(hw) = 1. The tilt never exceeds
    hw / (hw - w/2) of the border's angle (a smoothstep ramp over the whole width tilts up to ~1.8x)."""
    t = np.clip(s / w, 0.0, 1.0)
    area = np.where(s < w, w * (t ** 3 - 0.5 * t ** 4), 0.5 * w + (s - w))  # ∫0^s smoothstep(0, w, u) du
    return area / np.maximum(s, 1e-12) / (hw - 0.5 * w) * hw

def lid_margin_angle(h: np.ndarray) -> np.ndarray:
    """The angle over the eye centre of an opened upper margin asked to reach height ``h`` (in units of
    its radius): exactly asin(h) up to LID_TOP[0], then easing (C1) towards LID_TOP[1], short of the top
    of the eyeball, however far it is asked to go (a hard stop kinked the margin where it began)."""
    p1, p2 = LID_TOP
    h1 = np.sin(p1)
    s = 1.0 / np.cos(p1)  # d asin / dh at the knee
    soft = p1 + (p2 - p1) * np.tanh(s * (np.asarray(h) - h1) / (p2 - p1))
    return np.where(h <= h1, np.arcsin(np.clip(h, -1.0, h1)), soft)


def lid_open_profile(u: np.ndarray, span: np.ndarray) -> np.ndarray:
    """How much of an opened upper lid's rotation the skin ``u`` rad above its margin takes: all of it
    up to the end of the band where the lid's rows crowd into the skin (LID_OPEN_BAND: the lid and
    those rows, a fraction of a millimetre apart, turn as one instead of being compressed), then
    falling linearly to 0 at ``span``."""
    b1 = LID_OPEN_BAND[1]
    return np.clip(np.where(u <= b1, 1.0, (span - u) / np.maximum(span - b1, 1e-6)), 0.0, 1.0)


def _frames(step, out, V, columns, *args) -> None:
    """Run ``step`` only on the frames where one of its FAPs is non-zero (the others stay bit-exact)."""
    rows = np.nonzero(np.any(V[:, columns] != 0, axis=1))[0]
    if len(rows) == 0:
        return
    if len(rows) == len(V):
        step(out, V, *args)
        return
    sub = out[rows]
    step(sub, V[rows], *args)
    out[rows] = sub


def _check_values(values) -> np.ndarray:
    vals = np.asarray(values, dtype=np.float64)
    if vals.ndim not in (1, 2) or vals.shape[-1] != N:
        raise DeformError(f"FAP values must have shape (66,) or (N, 66), got {vals.shape}")
    if not np.all(np.isfinite(vals)):
        raise DeformError("FAP values contain NaN or infinity")
    return vals


def deformer(model) -> Deformer:
    """The model's cached Deformer (built on first use)."""
    d = model._cache.get("deformer")
    if d is None:
        d = Deformer(model)
        model._cache["deformer"] = d
    return d


def deform(model, values) -> np.ndarray:
    """Vertices of ``model`` deformed by FAP values: (66,) -> (V, 3), (N, 66) -> (N, V, 3)."""
    return deformer(model)(values)


def out_of_range(values) -> list[str]:
    """Messages naming each FAP whose value lies outside the standard's range (deform still applies it)."""
    vals = np.atleast_2d(_check_values(values))
    lo, hi = faps.std_range()
    msgs = []
    for f in faps.low_level():
        col = vals[:, f.index]
        bad = (col < lo[f.index]) | (col > hi[f.index])
        if np.any(bad):
            v = col[bad][0]
            msgs.append(f"FAP {f.number} ({f.name}) = {v:g} is outside the standard range "
                        f"[{lo[f.index]}, {hi[f.index]}]")
    return msgs
