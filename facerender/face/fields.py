"""Displacement fields of the translational FAPs: how far and which way each vertex moves per FAP unit.

A field is a scalar weight (how much of the FAP a vertex takes: a falloff around the feature point,
its region mask and side, shared among neighbouring points as a partition of unity) times a direction.
The direction is where the skin can go: FAPs marked ``slide`` in ``data/face/falloff.csv`` move the
skin *along the head* (the FAP's vector projected onto the tangent plane of the head's coarse shape,
so a lip corner pulled sideways travels back round the face instead of out of its silhouette), plus an
optional push along the coarse normal where anatomy bulges (the cheek's apple comes forward as it
rises). Each field is scaled so its feature point moves exactly ``value × FAPU`` along the FAP's vector;
it may move across it to stay on the skin. Everything is linear in the values: one matrix per model.
"""
from __future__ import annotations

import csv
from functools import lru_cache
from importlib import resources

import numpy as np

from .. import faps
from .regions import SKIN, member
from .shapes import raised_cosine, smoothstep
from .weights import brow_fields, drop_weight, jaw_shift_weight, jaw_weight, region_mask, side_weight

RIGID_OF_MASK = {"eye_l": "eyeball_l", "eye_r": "eyeball_r", "ear_l": "ear_l", "ear_r": "ear_r"}
SLIDE_MIN_TANGENT = 0.35  # below this tangent length (head facing the FAP's vector) the slide fades
COARSE_RADIUS = 0.018  # metres: the scale of the "head" the skin slides on (lips and nose are smaller)
KNEE_RIGID = (0.2, 0.45)  # a sideways knee field moves rigidly within the first share of its reach, blending to the slide by the second
KNEE_ACROSS = 2.0  # a corner pulled far in shifts the lips up to this many times its distance past the midline
KNEE_GLABELLA_ACROSS = 1.0  # a squeeze past its knee fades on past the midline over this share of the brow head's distance to it
KNEE_GLABELLA_PULL = 1.75  # a brow drawn in past its knee: its excess also takes this many times (even fade - own field) along, so the whole move tends to the even fade, up to the squeeze_*_end knee (155 ES), past which only the even fade moves on (glabella_end); was 2 with no end: at AU4's 150 ES both brows drawn in crushed the glabella's midline strip to 3-8 % of its area
KNEE_GLABELLA_LEVEL = 0.7  # share of the up/down part of a squeeze's knee field taken out (kept level): under the brow head the slide along the head also pushed the skin down, onto the lowered inner brow's compressed ramp (AU4 folded there)
KNEE_BAG_DEPTH = (0.008, 0.02)  # metres behind the lips over which a lip raised past its knee lets go of the bag
BAG_DEPTH = 0.7  # depth behind the lips counts this much in a mouth-bag vertex's distance to a vertical lip FAP


@lru_cache(maxsize=1)
def falloff_table() -> tuple[dict, ...]:
    """Rows of ``data/face/falloff.csv``: FAP, falloff radius (in the FAP's own unit distance), stretch
    along the motion, mask, how it moves (``world`` or ``slide``) and its normal bulge."""
    with resources.files("facerender.data").joinpath("face/falloff.csv").open(newline="") as fh:
        return tuple(csv.DictReader(fh))


@lru_cache(maxsize=1)
def partition_sets() -> tuple[tuple[tuple[int, ...], str, float], ...]:
    """Sets of FAPs (``data/face/partitions.csv``) whose fields share their region as a partition of unity,
    with how they share it: ``nearest`` (inverse distance to the points to the given power) or ``band``
    (the brows)."""
    with resources.files("facerender.data").joinpath("face/partitions.csv").open(newline="") as fh:
        return tuple((tuple(int(x) for x in r["faps"].split(";")), r["kind"], float(r.get("power") or 2.0))
                     for r in csv.DictReader(fh))


def _elongated_distance(delta: np.ndarray, direction, along: float) -> np.ndarray:
    """Distance with the component along the FAP's direction divided by ``along`` (>1 stretches the
    falloff in the direction of motion, so a large move shears the skin instead of folding it)."""
    d = np.asarray(direction, dtype=np.float64)
    n = np.linalg.norm(d)
    if n == 0 or along == 1.0:
        return np.linalg.norm(delta, axis=1)
    d = d / n
    par = delta @ d
    perp = delta - par[:, None] * d
    return np.sqrt(np.einsum("ij,ij->i", perp, perp) + (par / along) ** 2)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals."""
    a, b, c = vertices[faces[:, 0]], vertices[faces[:, 1]], vertices[faces[:, 2]]
    fn = np.cross(b - a, c - a)
    n = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(n, faces[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)


def coarse_normals(model, radius: float = COARSE_RADIUS) -> np.ndarray:
    """Unit normals (V, 3) of the head's coarse shape at every vertex.

    The normal is the smallest principal axis of the skin around the vertex (a Gaussian-weighted fit
    over about ``radius`` to a regular sample of the skin), facing the way the skin's own normals do.
    The lips, nostrils and lid rims are smaller than ``radius``, so they do not count as slopes the skin
    slides down; the mouth bag behind the lips takes the normal of its lip, so lips and bag move alike."""
    from scipy.spatial import cKDTree

    key = f"coarse_normals:{radius}"
    if key in model._cache:
        return model._cache[key]
    v = np.asarray(model.vertices, dtype=np.float64)
    skin_ids = np.nonzero(member(model.region, SKIN))[0]
    vn = vertex_normals(v, model.faces)
    # samples: the mean skin position and normal in each cell of a grid radius/4 wide, laid
    # symmetrically about x = 0 (a mirror-symmetric face gets mirror-symmetric fields)
    h = 0.25 * radius
    cell = np.floor((v[skin_ids] + 0.5 * h) / h).astype(np.int64)
    _, inv = np.unique(cell, axis=0, return_inverse=True)
    inv = inv.ravel()
    cnt = np.bincount(inv).astype(np.float64)
    ps = np.stack([np.bincount(inv, v[skin_ids, c]) for c in range(3)], axis=1) / cnt[:, None]
    ons = np.stack([np.bincount(inv, vn[skin_ids, c]) for c in range(3)], axis=1)
    tree = cKDTree(ps)
    k = int(min(len(ps), 96))
    sigma = 0.6 * radius

    def fit(p, want_orient):
        d, j = tree.query(p, k=k + 1)
        # Gaussian weights that reach 0 smoothly at the (k+1)-th sample: no jump when a sample enters
        w = np.exp(-0.5 * (d[:, :k] / sigma) ** 2) * (1.0 - (d[:, :k] / np.maximum(d[:, k:], 1e-12)) ** 2) ** 2
        j = j[:, :k]
        q = ps[j]
        c = np.einsum("ck,ckj->cj", w, q) / w.sum(1, keepdims=True)
        r = q - c[:, None, :]
        _, vecs = np.linalg.eigh(np.einsum("ck,cki,ckj->cij", w, r, r))
        n = vecs[:, :, 0]
        orient = np.einsum("ck,ckj->cj", w, want_orient[j])
        return n * np.where(np.einsum("cj,cj->c", n, orient) < 0, -1.0, 1.0)[:, None]

    ns = np.empty_like(ps)
    for lo in range(0, len(ps), 4096):  # in chunks: (chunk, k, 3) arrays stay small
        ns[lo:lo + 4096] = fit(ps[lo:lo + 4096], ons)
    normals = np.empty_like(v)
    for lo in range(0, len(v), 4096):
        normals[lo:lo + 4096] = fit(v[lo:lo + 4096], ns)
    # the mouth bag is the lips' lining: it takes the normal of the nearest vertex of its own lip, so
    # lip and lining slide alike and the seam between them stays closed
    for bag, lip in (("mouth_upper", "upper_lip"), ("mouth_lower", "lower_lip")):
        b, lp = np.nonzero(member(model.region, (bag,)))[0], np.nonzero(member(model.region, (lip,)))[0]
        if len(b) and len(lp):
            _, near = cKDTree(v[lp]).query(v[b])
            normals[b] = normals[lp[near]]
    mirror = _mirror_of(v)
    if mirror is not None:  # a mirror-symmetric mesh gets exactly mirror-symmetric fields
        normals = 0.5 * (normals + normals[mirror] * np.array([-1.0, 1.0, 1.0]))
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-30)
    model._cache[key] = normals
    return normals


def _mirror_of(v: np.ndarray, tol: float = 1e-9) -> np.ndarray | None:
    """Index of each vertex's mirror image across x = 0, or None if the mesh is not mirror-symmetric."""
    from scipy.spatial import cKDTree

    d, j = cKDTree(v).query(v * np.array([-1.0, 1.0, 1.0]))
    return j if np.all(d <= tol) else None



def scalar_fields(model) -> dict[int, np.ndarray]:
    """How much of each translational FAP every vertex takes, (V,) per FAP number: 1 at its feature point."""
    v0 = np.asarray(model.vertices, dtype=np.float64)
    fields: dict[int, np.ndarray] = {}
    shares: dict[int, np.ndarray] = {}
    bag = member(model.region, ("mouth_upper", "mouth_lower"))
    for row in falloff_table():
        f = faps.get(int(row["fap"]))
        if f.number in model.disabled:
            continue
        unit = model.fapu[f.unit]
        p = model.fp(f.feature_point)
        if row["mask"] in ("jaw", "jaw_shift"):
            if row["mask"] == "jaw_shift":  # sideways: the corners hold, the lower lip shears evenly
                w = jaw_shift_weight(model, float(row["radius_x0"]) * unit * 1024.0).copy()
            else:
                w = jaw_weight(model, sliding=f.vector[2] != 0).copy()  # a thrust leaves the upper bag behind
            chin_w = w[model.feature_points["2.1"]] if "2.1" in model.feature_points else 1.0
            w = w / max(chin_w, 1e-9)
            share = w
        else:
            radius = float(row["radius_x0"]) * unit * 1024.0
            # a sideways FAP that pushes skin towards the midline (its vector points there, or it is a
            # lip corner, which streams pull both ways) fades out evenly from its point to the midline
            inward = f.side in ("left", "right") and f.vector[0] != 0 and (
                f.vector[0] * p[0] < 0 or (f.bidirectional and row["mask"] == "mouth"))
            share = region_mask(model, row["mask"]) * side_weight(model, f.side, abs(p[0]) if inward else None)
            fpv = model.feature_points.get(f.feature_point)
            if fpv is not None and 0.0 < share[fpv] < 1.0:  # a point at a mask's edge: rescale, no spike
                share = np.minimum(1.0, share / share[fpv])
            delta = v0 - p
            if f.vector[1] != 0:  # a lip moved up or down takes its lining deeper in along: the bag's wall
                delta[bag, 2] *= BAG_DEPTH  # behind a raised corner is not crushed (joy at 2x)
            w = raised_cosine(_elongated_distance(delta, f.vector, float(row["along"] or 1.0)) / radius) * share
            rigid = RIGID_OF_MASK.get(row["mask"])
            if rigid is not None:
                w = np.where(model.region == model.region_names.index(rigid), 1.0, w)
        fields[f.number] = w
        shares[f.number] = share
    for members, kind, power in partition_sets():
        present = [k for k in members if k in fields]
        if len(present) < 2:
            continue
        if kind == "band":
            fields.update(brow_fields(model, {k: (faps.get(k).side, model.fp(faps.get(k).feature_point))
                                              for k in present}))
            continue
        union = 1.0 - np.prod([1.0 - np.clip(fields[k], 0.0, 1.0) for k in present], axis=0)  # soft union
        inv = []
        for k in present:
            d = np.linalg.norm(v0 - model.fp(faps.get(k).feature_point), axis=1)
            inv.append(shares[k] / np.maximum(d, 1e-9) ** power)
        total = np.sum(inv, axis=0)
        for k, iv in zip(present, inv):
            fields[k] = np.where(total > 0, union * iv / np.where(total > 0, total, 1.0), 0.0)
    for num, w in fields.items():
        fpv = model.feature_points.get(faps.get(num).feature_point)
        if fpv is not None:
            w[fpv] = 1.0  # the feature point itself takes all of its FAP
    return fields


def directions(model, fap, how: str, bulge: float) -> np.ndarray:
    """(V, 3) direction of one FAP per vertex, scaled so its feature point moves 1 along the FAP's vector.

    ``world``: the FAP's vector everywhere. ``slide``: the vector projected onto the coarse tangent plane
    (skin slides over the head), plus ``bulge`` × the coarse normal (a swelling that comes forward).
    """
    d = np.asarray(fap.vector, dtype=np.float64)
    nv = len(model.vertices)
    if how == "world":
        return np.broadcast_to(d, (nv, 3))
    if how != "slide":
        raise ValueError(f"data/face/falloff.csv: FAP {fap.number} ({fap.name}): unknown motion {how!r} "
                         f"(expected 'world' or 'slide')")
    n = coarse_normals(model)
    t = d[None, :] - (n @ d)[:, None] * n
    # the same distance along the skin wherever the head turns away from the FAP's vector (the skin is
    # carried round the curve, not piled up where the projection shortens), fading only where the
    # head faces the vector head-on (a tangent shorter than SLIDE_MIN_TANGENT)
    t = t / np.maximum(np.linalg.norm(t, axis=1), SLIDE_MIN_TANGENT)[:, None] + bulge * n
    fpv = model.feature_points.get(fap.feature_point)
    along = float(t[fpv] @ d) if fpv is not None else 1.0
    return t / max(along, 1e-3)


def knee_field(model, row: dict) -> np.ndarray:
    """(V, 3) displacement per unit of a knee's excess (``knees.py``), moving each of the group's feature
    points exactly 1 along the group's vector:

    - ``mandible``: the mandible region moved along the vector (``weights.drop_weight``);
    - ``lip`` (made in ``translation_fields``, from the group's own fields): the group's fields at equal
      values with the mouth bag's depths left out (``_bag_depth_fade``);
    - ``broad``: the group's corners carried with the skin far round the face (an even ramp over ``reach``
      in the horizontal distance from the points and ``height`` up and down, fading evenly to the
      midline, which stays put), so a corner pulled far out does not crush the cheek and mouth bag
      behind it;
    - ``across``: the same, fading evenly across the midline to the opposite corner instead, so a
      corner pulled far in shifts the middle of the lips rather than crushing them against it;
    - ``lift``: the ``broad`` fade (reach and height, to the midline), straight along the vector with no
      slide: a lip corner pair raised or lowered far carries the mouth bag's fan behind it;
    - ``cheek_orbit``: the cheek lift carried up to the upper lid's top edge, lower lid and canthus included,
      and lateral to the eye up the temple (``_cheek_orbit_field``).
    The sliding kinds move along each point's vector slid along the head and kept level
    (``_level_slide``), shared between the group's points by inverse distance; near the points
    (``KNEE_RIGID``, shares of the reach) all the skin takes the points' own direction, so the lip corner
    and the thin triangles of the mouth bag's fan behind it move as one."""
    f = row["faps"][0]
    unit = model.fapu[f.unit]
    if row["field"] == "mandible":
        w = drop_weight(model, [g.feature_point for g in row["faps"]])
        return unit * w[:, None] * np.asarray(f.vector, dtype=np.float64)[None, :]
    if row["field"] in ("glabella", "glabella_even", "glabella_end", "brows_low", "brows_low_outer", "brows_nasal"):
        return _brow_knee_field(model, row)
    if row["field"] == "cheek_orbit":
        return _cheek_orbit_field(model, row)
    if row["field"] == "cheek_puff":
        return _cheek_puff_field(model, row)
    if row["field"] not in ("broad", "across", "lift"):
        raise ValueError(f"data/face/knees.csv: knee {row['name']!r}: unknown field {row['field']!r} "
                         f"(expected 'mandible', 'lip', 'broad', 'across', 'lift', 'glabella', 'glabella_even', 'glabella_end', 'brows_low', 'brows_low_outer', "
                         f"'brows_nasal', 'cheek_orbit' or 'cheek_puff')")
    from .weights import even_ramp

    v0 = np.asarray(model.vertices, dtype=np.float64)
    pts = np.array([model.fp(g.feature_point) for g in row["faps"]])
    # distance to the segment between the points (one plateau holds them all at 1), horizontal and vertical apart
    a, b = pts[np.argmin(np.abs(pts[:, 0]))], pts[np.argmax(np.abs(pts[:, 0]))]
    ab = b - a
    t = np.clip((v0 - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    delta = v0 - (a + t[:, None] * ab)
    # a corner pulled in: the skin across to the other corner takes it by the even ramp below, so only depth counts
    across = delta[:, 2] if row["field"] == "across" else np.hypot(delta[:, 0], delta[:, 2])
    rho = np.hypot(across / row["reach"], delta[:, 1] / row["height"])
    x_in = float(np.min(np.abs(pts[:, 0])))
    s_side = v0[:, 0] if f.side == "left" else -v0[:, 0]
    side = even_ramp(0.0, x_in, s_side) if row["field"] in ("broad", "lift") else even_ramp(-KNEE_ACROSS * x_in, x_in, s_side)
    w = (1.0 - even_ramp(KNEE_RIGID[0], 1.0, rho)) * side * region_mask(model, "mouth")
    if row["field"] == "lift":  # a corner raised or lowered far: the same fade, straight along the vector
        for g in row["faps"]:
            w[model.feature_points[g.feature_point]] = 1.0
        return unit * w[:, None] * np.asarray(f.vector, dtype=np.float64)[None, :]
    inv = [1.0 / np.maximum(np.linalg.norm(v0 - p, axis=1), 1e-9) for p in pts]
    total = np.sum(inv, axis=0)
    out = np.zeros_like(v0)
    n = coarse_normals(model)
    # near the corner pulled out all the skin takes one direction (the lip corner and the bag's fan move as one)
    rigid = 1.0 - smoothstep(KNEE_RIGID[0], KNEE_RIGID[1], rho)
    if row["field"] == "across":  # the mouth bag pulled across has no head to slide on: one direction
        rigid = np.where(member(model.region, ("mouth_upper", "mouth_lower")), 1.0, rigid)
    rigid = rigid[:, None]
    slides = [_level_slide(model, g, n) for g in row["faps"]]
    # the points' mean direction: each one's moves 1 along the vector, so the mean does too
    common = np.mean([sl[model.feature_points[g.feature_point]] for g, sl in zip(row["faps"], slides)], axis=0)
    for sl, iv in zip(slides, inv):
        out += (iv / total)[:, None] * (rigid * common[None, :] + (1.0 - rigid) * sl)
    for g in row["faps"]:
        w[model.feature_points[g.feature_point]] = 1.0
    return unit * w[:, None] * out


def _brow_knee_field(model, row: dict) -> np.ndarray:
    """(V, 3) per unit of a brow FAP's value past its knee, sliding on the head like the FAP's own field:

    - ``glabella`` (a squeeze): an even fade from the brow head on past the midline to the other brow
      head (``KNEE_GLABELLA_ACROSS``, nearly linear, no falloff across x), over the glabella and, between
      the inner canthi, the nasal root at full height (``weights.glabella_mask``), with the FAP's own
      falloff up and down; ``glabella_even`` (a brow drawn in) the same, plus ``KNEE_GLABELLA_PULL`` times
      its difference from the FAP's own field (added in ``translation_fields``): the more a brow is drawn
      in past the knee, the nearer the whole move comes to the even fade (the own field's steep fall to
      the midline and down to the lids compresses and shears the glabella under lowered brows);
      ``glabella_end`` (a brow drawn in further still, past its second knee): ``(1 + KNEE_GLABELLA_PULL)``
      times the own field less ``KNEE_GLABELLA_PULL`` times the even fade, so from there on the whole move
      grows by the even fade alone (the pull's negative share of the own field stops growing: squeeze alone
      clean to 206 with a pull of 1.75, which folds it without the end).
      The knee fields of a squeeze slide on the head but keep only ``1 - KNEE_GLABELLA_LEVEL`` of the slide's
      up/down part: the skin under the brow head faces down, where sliding it in also lowered it onto the
      ramp a lowered inner brow compresses (AU4: the two fields' shears added up to folds);
    - ``brows_low`` (a middle or outer brow lowered; ``brows_low_outer`` the outer, whose foot also sinks
      lateral to the outer canthus, ``weights.BROW_OUTER_DROP``): the FAP's band along the brow (``brow_fields``, the
      side's three brow points) over the lid skin down to the margin itself, nearly evenly
      (``weights.BROW_LOW_GAP``, ``BROW_MIDDLE_EASE``; the outer ``BROW_LOW_EASE``);
    - ``brows_nasal`` (an inner brow lowered): the same band over a nearly even ramp ending just above the
      margin (``weights.BROW_NASAL_GAP``, ``BROW_NASAL_EASE``), whose foot sinks down the side of the nasal
      root in front of the inner canthus (``weights.BROW_NASAL_DROP``, ``BROW_NASAL_DEPTH``)."""
    f = row["faps"][0]
    v0 = np.asarray(model.vertices, dtype=np.float64)
    p = model.fp(f.feature_point)
    if row["field"] in ("glabella", "glabella_even", "glabella_end"):
        frow = {int(r["fap"]): r for r in falloff_table()}[f.number]
        share = region_mask(model, "glabella") * side_weight(model, f.side, abs(p[0]), KNEE_GLABELLA_ACROSS)
        delta = v0 - p
        delta[:, 0] = 0.0  # the even fade carries the field across x: it falls off up and down only
        radius = float(frow["radius_x0"]) * model.fapu[f.unit] * 1024.0
        w = raised_cosine(_elongated_distance(delta, f.vector, float(frow["along"] or 1.0)) / radius) * share
    else:
        side = [g for g in faps.low_level() if g.name.startswith(f"raise_{f.name.split('_')[1]}_")
                and g.name.endswith("_eyebrow")]
        w = brow_fields(model, {g.number: (g.side, model.fp(g.feature_point)) for g in side}, row["field"])[f.number]
    w = np.asarray(w, dtype=np.float64).copy()
    fpv = model.feature_points[f.feature_point]
    w[fpv] = 1.0
    dirs = np.array(directions(model, f, "slide", 0.0), dtype=np.float64)
    if row["field"] in ("glabella", "glabella_even", "glabella_end") and KNEE_GLABELLA_LEVEL:
        dirs[:, 1] *= 1.0 - KNEE_GLABELLA_LEVEL
        dirs = dirs / max(float(dirs[fpv] @ np.asarray(f.vector, dtype=np.float64)), 1e-3)
    return model.fapu[f.unit] * w[:, None] * dirs


def _bag_depth_fade(model) -> np.ndarray:
    """1 everywhere but in the mouth bag, where it fades (raised cosine) from KNEE_BAG_DEPTH[0] to
    KNEE_BAG_DEPTH[1] behind the nearest lip vertex: a lip raised far leaves the bag's depths, where the
    upper and lower halves meet in long thin triangles behind the corners, where they are."""
    from scipy.spatial import cKDTree

    v0 = np.asarray(model.vertices, dtype=np.float64)
    out = np.ones(len(v0))
    bag = member(model.region, ("mouth_upper", "mouth_lower"))
    lips = member(model.region, ("upper_lip", "lower_lip"))
    if bag.any() and lips.any():
        depth, _ = cKDTree(v0[lips]).query(v0[bag])
        a, b = KNEE_BAG_DEPTH
        out[bag] = raised_cosine(np.clip((depth - a) / (b - a), 0.0, 1.0))
    return out


def _level_slide(model, fap, n: np.ndarray) -> np.ndarray:
    """(V, 3) a sideways FAP's vector slid along the head and kept level (no up or down: the long, thin
    triangles of the mouth bag's corner fan turn over when the corner rises past the bag behind it),
    unit length, scaled so its feature point moves 1 along the vector."""
    d = np.asarray(fap.vector, dtype=np.float64)
    t = d[None, :] - (n @ d)[:, None] * n
    t[:, 1] = 0.0
    t = t / np.maximum(np.linalg.norm(t, axis=1), SLIDE_MIN_TANGENT)[:, None]
    return t / max(float(t[model.feature_points[fap.feature_point]] @ d), 1e-3)


def translation_fields(model) -> dict[int, tuple[np.ndarray, np.ndarray, bool]]:
    """Per translational FAP number: (vertex ids, (k, 3) displacement per FAP unit in metres, slides?);
    then each knee's field under its key (``knees.key``)."""
    from . import knees

    w_of = scalar_fields(model)
    rows = {int(r["fap"]): r for r in falloff_table()}
    out = {}
    for num, w in w_of.items():
        f = faps.get(num)
        row = rows[num]
        how = (row.get("motion") or "world").strip()
        dirs = directions(model, f, how, float(row.get("bulge") or 0.0))
        ids = np.nonzero(w > 1e-7)[0]
        out[num] = (ids, model.fapu[f.unit] * w[ids, None] * dirs[ids], how == "slide")
    for k, row in enumerate(knees.table()):
        if any(g.number in model.disabled for g in row["faps"]):
            continue
        if row["field"] == "lip":  # the group's own fields at equal values, the mouth bag's depths left out
            vec = np.zeros((len(model.vertices), 3))
            for g in row["faps"]:
                vec[out[g.number][0]] += out[g.number][1] / model.fapu[g.unit]
            vec *= _bag_depth_fade(model)[:, None] * model.fapu[row["faps"][0].unit]
        else:
            vec = knee_field(model, row)
        if row["field"] == "glabella_end":  # past the pull's end only the even fade: (1 + PULL) own - PULL even
            f = row["faps"][0]
            own = np.zeros_like(vec)
            own[out[f.number][0]] = out[f.number][1]
            i = model.feature_points[f.feature_point]
            fp_move = vec[i].copy()
            vec = (1.0 + KNEE_GLABELLA_PULL) * own - KNEE_GLABELLA_PULL * vec
            vec[i] = fp_move
        if row["field"] == "glabella_even":  # the excess also evens out the squeeze's own field
            f = row["faps"][0]
            own = np.zeros_like(vec)
            own[out[f.number][0]] = out[f.number][1]
            i = model.feature_points[f.feature_point]
            fp_move = vec[i].copy()
            vec = vec + KNEE_GLABELLA_PULL * (vec - own)
            vec[i] = fp_move  # the feature point: exactly 1 per unit, as the plain glabella field
        ids = np.nonzero(np.linalg.norm(vec, axis=1) > 1e-7 * model.fapu[row["faps"][0].unit])[0]
        out[knees.key(k)] = (ids, vec[ids], False)
    return out


def _cheek_puff_field(model, row: dict) -> np.ndarray:
    """(V, 3) per unit of a cheek sucked in past its knee: the puff's own falloff and motion, but fading
    to the lids over the rim next to them (mask ``cheeks_puff``), which a lifted cheek carries along, not
    over the strip below them that the lift compresses (AU6's lift 400 + puff -100 folded it)."""
    f = row["faps"][0]
    frow = {int(r["fap"]): r for r in falloff_table()}[f.number]
    unit = model.fapu[f.unit]
    p = model.fp(f.feature_point)
    fpv = model.feature_points[f.feature_point]
    share = region_mask(model, "cheeks_puff") * side_weight(model, f.side, None)
    if 0.0 < share[fpv] < 1.0:
        share = np.minimum(1.0, share / share[fpv])
    radius = float(frow["radius_x0"]) * unit * 1024.0
    w = raised_cosine(_elongated_distance(np.asarray(model.vertices, dtype=np.float64) - p, f.vector,
                                          float(frow["along"] or 1.0)) / radius) * share
    w[fpv] = 1.0
    dirs = np.array(directions(model, f, frow["motion"], float(frow.get("bulge") or 0.0)), dtype=np.float64)
    return unit * w[:, None] * dirs


def _cheek_orbit_field(model, row: dict) -> np.ndarray:
    """(V, 3) per unit of a cheek lift past its knee: the lift carried up to the upper lid's top edge
    (``weights.cheek_orbit_ramp``: the lower lid, the outer canthus and the skin under the eye rise with
    the cheek, and lateral to the eye the skin of the temple), over the FAP's falloff across (the falloff
    does not fall upwards, where the ramp fades it); the lids turn about the eyeball (the tangent of that
    turn) so they stay on it, the skin slides on the head."""
    from .weights import CHEEK_ORBIT_FRONT, CHEEK_ORBIT_LID, CHEEK_ORBIT_SPREAD, MASK_SKIN, cheek_orbit_ramp, lidness

    f = row["faps"][0]
    frow = {int(r["fap"]): r for r in falloff_table()}[f.number]
    v0 = np.asarray(model.vertices, dtype=np.float64)
    p = model.fp(f.feature_point)
    fpv = model.feature_points[f.feature_point]
    delta = v0 - p
    delta[:, 1] = np.minimum(delta[:, 1], 0.0)  # above the point only the ramp fades the lift
    radius = CHEEK_ORBIT_SPREAD * float(frow["radius_x0"]) * model.fapu[f.unit] * 1024.0
    w = raised_cosine(_elongated_distance(delta, f.vector, float(frow["along"] or 1.0)) / radius)
    w = w * cheek_orbit_ramp(model, f.side) * side_weight(model, f.side, None)
    w = w * member(model.region, MASK_SKIN)
    w[fpv] = 1.0
    dirs = np.array(directions(model, f, "slide", float(frow.get("bulge") or 0.0)), dtype=np.float64)
    key = "l" if f.side == "left" else "r"
    piv = model.pivots.get(f"eye_{key}")
    if piv is not None:
        rel = v0 - np.asarray(piv["centre"], dtype=np.float64)
        turn = np.zeros_like(v0)
        turn[:, 1] = 1.0
        turn[:, 2] = -rel[:, 1] / np.maximum(rel[:, 2], 1e-3)  # tangent of a turn about the eyeball's x axis
        front = rel[:, 2] / np.maximum(np.linalg.norm(rel, axis=1), 1e-9)  # over the eyeball, not beside it
        b = (lidness(model, CHEEK_ORBIT_LID) * smoothstep(CHEEK_ORBIT_FRONT[0], CHEEK_ORBIT_FRONT[1], front))[:, None]
        b[fpv] = 0.0
        dirs = b * turn + (1.0 - b) * dirs
    return model.fapu[f.unit] * w[:, None] * dirs
