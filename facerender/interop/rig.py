"""A morph-target and joint rig of a face model, derived only through the public ``deform()``.

Translational FAPs whose effect ``deform`` shows to be linear become morph targets (weight 1 = the FAP
at ``REFERENCE``); FAPs that are not linear and are no joint (eyelids, pupils, tongue roll, ...) become
baked poses sampled over the human range and blended piecewise linearly; head, jaw and eyeballs become
skinned joints whose weights and per-frame transforms are fitted to ``deform``'s output. Nothing here
reads the deformer's fields, so the rig follows whatever fields ``deform`` has (docs/interop.md §4).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import domains, faps
from ..errors import FacerenderError

REFERENCE = 1024  # FAP value at morph weight 1: the feature point moves one FAPU distance (e.g. MNS0)
STEP = 100  # FAP units of the finite differences that measure a field (exact for a linear field) ...
STEP_LINKED = 5  # ... and for linked lip points: small, so a probe stays inside the dead zones
# of deform's dead-zone coupling (data/face/follow.csv)
LINEAR_TOL = 1e-9  # metres: a field is linear when its differences agree this closely
# lips held apart while the fields are measured, so the lip-contact step never fires
OPEN_LIPS = {"lower_t_midlip": -200, "lower_t_lip_lm": -200, "lower_t_lip_rm": -200,
             "raise_b_midlip": -200, "raise_b_lip_lm": -200, "raise_b_lip_rm": -200,
             "lower_t_midlip_o": -200, "lower_t_lip_lm_o": -200, "lower_t_lip_rm_o": -200,
             "raise_b_midlip_o": -200, "raise_b_lip_lm_o": -200, "raise_b_lip_rm_o": -200}
JOINTS = ("root", "head", "jaw", "eye_l", "eye_r")
PARENT = {"root": None, "head": "root", "jaw": "head", "eye_l": "head", "eye_r": "head"}
JOINT_FAPS = {"head": ("head_pitch", "head_yaw", "head_roll"), "jaw": ("open_jaw",),
              "eye_l": ("yaw_l_eyeball", "pitch_l_eyeball"), "eye_r": ("yaw_r_eyeball", "pitch_r_eyeball")}
PROBE = {"head": ({"head_yaw": 20000}, {"head_pitch": 20000}), "jaw": ({"open_jaw": 400}, {"open_jaw": 800}),
         "eye_l": ({"yaw_l_eyeball": 20000},), "eye_r": ({"yaw_r_eyeball": 20000},)}
JAW_SAMPLES = (300, 600, 1200, 2560)  # open_jaw values where the jaw's corrective poses make it exact
BAKED_FRACTIONS = (0.25, 0.5, 0.75, 1.0)  # baked poses at these fractions of each side's human range
RIGID_REGIONS = {"head": ("scalp", "forehead", "nose"), "jaw": ("teeth_lower",), "eye_l": ("eyeball_l",),
                 "eye_r": ("eyeball_r",)}


class RigError(FacerenderError, ValueError):
    """The model cannot be rigged (a joint's reference region is missing, ...)."""


def _vec(mapping: dict) -> np.ndarray:
    v = np.zeros(faps.N_FAPS)
    for name, value in mapping.items():
        v[faps.index(name)] = value
    return v


def _deform(model, values: np.ndarray, chunk: int = 24) -> np.ndarray:
    from ..face.deform import deform

    values = np.atleast_2d(values)
    return np.concatenate([deform(model, values[i:i + chunk]) for i in range(0, len(values), chunk)])


def kabsch(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The rigid 4x4 transform that best maps points p (n, 3) onto q (n, 3), least squares."""
    cp, cq = p.mean(axis=0), q.mean(axis=0)
    H = (p - cp).T @ (q - cq)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = cq - R @ cp
    return M


def _apply(M: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ M[:3, :3].T + M[:3, 3]


@dataclass(frozen=True)
class Baked:
    """A non-linear FAP as poses at sample values (sorted, 0 excluded), blended piecewise linearly."""

    fap: int  # index 0..65
    samples: np.ndarray  # FAP values of the poses

    def weights(self, value: np.ndarray) -> np.ndarray:
        """(N,) FAP values -> (N, len(samples)) pose weights: hat functions on [samples + 0]."""
        nodes = np.sort(np.concatenate([self.samples, [0.0]]))
        value = np.asarray(value, dtype=np.float64)
        out = np.zeros((len(value), len(nodes)))
        for k, x in enumerate(value):
            j = int(np.clip(np.searchsorted(nodes, x) - 1, 0, len(nodes) - 2))  # segment (past the ends: extrapolate)
            t = (x - nodes[j]) / (nodes[j + 1] - nodes[j])
            out[k, j], out[k, j + 1] = 1.0 - t, t
        zero = int(np.flatnonzero(nodes == 0.0)[0])
        return np.delete(out, zero, axis=1)


@dataclass(eq=False)
class Rig:
    """Morph targets and joints reproducing ``deform`` for a model (see the module docstring)."""

    vertices: np.ndarray  # (V, 3) neutral
    linear: tuple[int, ...]  # FAP indices with a linear morph target each
    knees: tuple[str, ...]  # deform's knees (face/knees.py), a linear morph target each
    baked: tuple[Baked, ...]
    targets: np.ndarray  # (T, V, 3): the linear targets at REFERENCE, the knees', then each baked FAP's poses
    pivots: dict[str, np.ndarray]
    skin_joints: np.ndarray  # (V, 4) indices into JOINTS
    skin_weights: np.ndarray  # (V, 4), rows sum to 1
    rigid: dict[str, np.ndarray]  # joint -> vertex indices whose motion defines its transform
    model: object

    @property
    def target_names(self) -> list[str]:
        names = [faps.low_level()[i].name for i in self.linear] + [f"knee:{k}" for k in self.knees]
        for b in self.baked:
            names += [f"{faps.low_level()[b.fap].name}@{int(s)}" for s in b.samples]
        return names

    def weights(self, values) -> np.ndarray:
        """(N, 66) FAP values -> (N, T) morph weights, after deform's own dead-zone coupling of linked lip
        points (a point moved far from its neighbour drags it: face/follow.py) and its knees (a lip group
        moved past its knee hands the excess to a field of its own: face/knees.py), so the exported
        weights move the mesh as deform does."""
        from ..face.deform import deformer

        d = deformer(self.model)
        V, excess = d.knees(d.follow(np.atleast_2d(np.asarray(values, dtype=np.float64))))
        parts = [V[:, list(self.linear)] / REFERENCE, excess / REFERENCE]
        parts += [b.weights(V[:, b.fap]) for b in self.baked]
        return np.concatenate(parts, axis=1)

    def joint_transforms(self, values) -> dict[str, np.ndarray]:
        """(N, 66) FAP values -> joint -> (N, 4, 4) world rigid transforms, each fitted to ``deform`` of the
        state with only that joint's FAPs (the jaw's and eyes' in the head's unmoved frame)."""
        V = np.atleast_2d(np.asarray(values, dtype=np.float64))
        out = {"root": np.broadcast_to(np.eye(4), (len(V), 4, 4)).copy()}
        for joint, names in JOINT_FAPS.items():
            cols = [faps.index(n) for n in names]
            iso = np.zeros_like(V)
            iso[:, cols] = V[:, cols]
            Ms = np.broadcast_to(np.eye(4), (len(V), 4, 4)).copy()
            moving = np.flatnonzero(np.any(iso != 0, axis=1))
            if len(moving):
                ids = self.rigid[joint]
                posed = _deform(self.model, iso[moving])[:, ids]
                for k, q in zip(moving, posed):
                    Ms[k] = kabsch(self.vertices[ids], q)
            out[joint] = Ms
        # the hierarchy: jaw and eyes move with the head
        for j in ("jaw", "eye_l", "eye_r"):
            out[j] = out["head"] @ out[j]
        return out

    def pose(self, values) -> np.ndarray:
        """(N, 66) -> (N, V, 3): what a glTF player shows (morph targets, then linear blend skinning)."""
        V = np.atleast_2d(np.asarray(values, dtype=np.float64))
        W = self.weights(V)
        morphed = self.vertices[None] + np.einsum("nt,tvc->nvc", W, self.targets)
        Ms = self.joint_transforms(V)
        stack = np.stack([Ms[j] for j in JOINTS], axis=1)  # (N, J, 4, 4)
        out = np.zeros_like(morphed)
        for c in range(4):
            M = stack[:, self.skin_joints[:, c]]  # (N, V, 4, 4)
            moved = np.einsum("nvij,nvj->nvi", M[..., :3, :3], morphed) + M[..., :3, 3]
            out += self.skin_weights[None, :, c, None] * moved
        return out


def build_rig(model) -> Rig:
    """Derive the rig of ``model`` from ``deform`` (a few seconds: about 200 deformed frames)."""
    cache = model._cache.get("gltf_rig")
    if cache is not None:
        return cache
    v0 = np.asarray(model.vertices, dtype=np.float64)
    joint_cols = {faps.index(n) for names in JOINT_FAPS.values() for n in names}
    active = [i for i in range(faps.N_FAPS) if i not in joint_cols and (i + faps.FIRST_FAP) not in model.disabled]
    base = _vec(OPEN_LIPS)
    from ..face.deform import deformer

    step = np.full(faps.N_FAPS, float(STEP))
    step[deformer(model).follow.columns] = STEP_LINKED
    for _, cols, side, knee in deformer(model).knees.rows:  # a knee nearer than STEP (the brows'): probe inside it
        if knee < STEP:
            step[cols] = np.minimum(step[cols], knee / 2.0)
    frames = [base]
    for i in active:
        for k in (1, -1, 2):
            f = base.copy()
            f[i] += k * step[i]
            frames.append(f)
    D = _deform(model, np.array(frames))
    ref = D[0]
    linear, lin_targets, nonlinear = [], [], []
    for n, i in enumerate(active):
        plus, minus, twice = D[1 + 3 * n] - ref, D[2 + 3 * n] - ref, D[3 + 3 * n] - ref
        if not np.any(plus):
            continue  # the FAP moves nothing on this model
        if np.max(np.abs(plus + minus)) <= LINEAR_TOL and np.max(np.abs(twice - 2 * plus)) <= LINEAR_TOL:
            linear.append(i)
            lin_targets.append((plus - minus) * (REFERENCE / (2 * step[i])))
        else:
            nonlinear.append(i)
    knee_names, knee_targets = _knee_targets(model, base, dict(zip(linear, lin_targets)))
    human = domains.get("human")
    baked, baked_targets = [], []
    for i in nonlinear:
        lo, hi = float(human.lo[i]), float(human.hi[i])
        samples = np.array(sorted({f * x for x in (lo, hi) for f in BAKED_FRACTIONS} - {0.0}))
        poses = _deform(model, np.stack([_vec({}) + np.eye(faps.N_FAPS)[i] * s for s in samples])) - v0
        baked.append(Baked(i, samples))
        baked_targets.extend(poses)
    everything = lin_targets + knee_targets + baked_targets
    targets = np.array(everything) if everything else np.zeros((0,) + v0.shape)

    # joints: which vertices move rigidly with each, and the skin weights, fitted to deform
    regions = model.regions
    rigid = {}
    for joint, names in RIGID_REGIONS.items():
        ids = np.concatenate([regions[n] for n in names if n in regions])
        if not len(ids):
            raise RigError(f"the model has no {' or '.join(names)} region to define the {joint} joint")
        rigid[joint] = ids
    w = {}
    for joint, probes in PROBE.items():
        P = _deform(model, np.stack([_vec(p) for p in probes]))
        num = np.zeros(len(v0))
        den = np.zeros(len(v0))
        for posed in P:
            M = kabsch(v0[rigid[joint]], posed[rigid[joint]])
            e = _apply(M, v0) - v0
            d = posed - v0
            num += np.einsum("vc,vc->v", d, e)
            den += np.einsum("vc,vc->v", e, e)
        w[joint] = np.clip(np.where(den > 1e-14, num / np.maximum(den, 1e-30), 0.0), 0.0, 1.0)
    for e in ("eye_l", "eye_r"):
        w[e] = np.where(w[e] > 0.5, 1.0, 0.0)  # eyeballs are rigid: a vertex is in or out
    eye = np.maximum(w["eye_l"], w["eye_r"])
    jaw = np.where(eye > 0, 0.0, w["jaw"])
    head = w["head"]
    skin_w = np.stack([1.0 - head, head * (1.0 - jaw - eye), head * jaw, head * eye], axis=1)
    skin_j = np.zeros((len(v0), 4), dtype=np.uint16)
    skin_j[:, 1], skin_j[:, 2] = JOINTS.index("head"), JOINTS.index("jaw")
    skin_j[:, 3] = np.where(w["eye_r"] > 0, JOINTS.index("eye_r"), JOINTS.index("eye_l"))
    skin_w = np.clip(skin_w, 0.0, 1.0)
    skin_w /= skin_w.sum(axis=1, keepdims=True)
    pivots = {"root": np.zeros(3), "head": np.asarray(model.fp(faps.get("head_pitch").feature_point), dtype=np.float64),
              "jaw": np.asarray(model.pivots.get("jaw_hinge", model.fp("2.1")), dtype=np.float64)}
    for e in ("eye_l", "eye_r"):
        piv = model.pivots.get(e)
        pivots[e] = np.asarray(piv["centre"] if piv else v0[rigid[e]].mean(axis=0), dtype=np.float64)
    rig = Rig(v0, tuple(linear), tuple(knee_names), tuple(baked), targets, pivots, skin_j, skin_w, rigid, model)
    _add_jaw_correctives(rig)
    model._cache["gltf_rig"] = rig
    return rig


def _knee_targets(model, base: np.ndarray, lin: dict[int, np.ndarray]) -> tuple[list[str], list[np.ndarray]]:
    """Each knee's field at REFERENCE, measured through ``deform``: its group held at the knee and moved
    past it by STEP, or by half the way to a further knee of the same group. The lip fields take the knee
    in both, so the difference is the knee's field alone; where it is not (past a further knee the nearer
    one's excess grows too and the FAP's own value falls back: the squeeze's end, ``knees.csv``), the
    parts the other targets carry (``lin``: the linear FAPs' targets by column) are taken out."""
    from ..face.deform import deformer

    d = deformer(model)
    rows = d.knees.rows
    targets: list = [None] * len(rows)

    def shares(i, j):  # knees i and j act on the same side of a common FAP
        return rows[i][2] == rows[j][2] and bool(set(rows[i][1].tolist()) & set(rows[j][1].tolist()))

    for i in sorted(range(len(rows)), key=lambda r: rows[r][3]):  # nearer knees first
        _, cols, side, knee = rows[i]
        step = min([STEP] + [(rows[j][3] - knee) / 2.0 for j in range(len(rows)) if rows[j][3] > knee and shares(i, j)])
        at, past = base.copy(), base.copy()
        at[cols] = side * knee
        past[cols] = side * (knee + step)
        D = _deform(model, np.array([at, past]))
        V, e = d.knees(d.follow(np.array([at, past])))
        dV, de = V[1] - V[0], e[1] - e[0]
        t = D[1] - D[0]
        for k in np.flatnonzero(np.abs(dV) > 1e-9):
            if k in lin:
                t = t - dV[k] * lin[k] / REFERENCE
        for j in np.flatnonzero(np.abs(de) > 1e-9):
            if j != i and targets[j] is not None:
                t = t - de[j] * targets[j] / REFERENCE
        targets[i] = t * (REFERENCE / de[i])  # de[i] is side * step
    return list(d.knees.names), targets


def _add_jaw_correctives(rig: Rig) -> None:
    """Skinning turns the whole jaw rigidly, while ``deform`` turns each vertex by its own share of the
    angle; corrective poses (in the bind space, so skinning carries them) make the jaw exact at
    ``JAW_SAMPLES`` and piecewise linear between."""
    i = faps.index("open_jaw")
    samples = np.array(JAW_SAMPLES, dtype=np.float64)
    states = np.stack([np.eye(faps.N_FAPS)[i] * s for s in samples])
    rig.baked = rig.baked + (Baked(i, samples),)
    rig.targets = np.concatenate([rig.targets, np.zeros((len(samples),) + rig.vertices.shape)])
    skinned = rig.pose(states)  # the correctives are still zero here
    wanted = _deform(rig.model, states)
    Ms = rig.joint_transforms(states)
    stack = np.stack([Ms[j] for j in JOINTS], axis=1)
    for k in range(len(samples)):
        A = np.zeros(rig.vertices.shape + (3,))
        for c in range(4):
            A += rig.skin_weights[:, c, None, None] * stack[k, rig.skin_joints[:, c], :3, :3]
        residual = wanted[k] - skinned[k]
        residual[np.linalg.norm(residual, axis=1) < 1e-12] = 0.0
        rig.targets[len(rig.targets) - len(samples) + k] = np.linalg.solve(A, residual[..., None])[..., 0]
