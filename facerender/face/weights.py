"""Per-vertex weight fields the deformation is made of: FAP region masks, the jaw field, the neck blend.

All fields are computed from a model's regions, neutral positions and feature points, so they work the
same for the shipped face and for a user's mesh with a feature-point file. Masks are hard across the
mouth slit and the eye openings (the opposite lip and the eyeballs are exactly 0) and soft elsewhere.
"""
from __future__ import annotations

import numpy as np

from .regions import ID, SKIN, member
from .shapes import raised_cosine, smootherstep, smoothstep

MIDLINE_BLEND = 0.004  # metres: a left FAP fades to 0 over this distance across the midline
NASAL_ROOT_DROP = 0.012  # metres: how far below the inner canthus a lowered brow's pull reaches at the midline
CHEEK_RAMP_SHARE = 1.0  # share of the cheek point's distance to the lids over which cheek FAPs fade out
CHEEK_PUFF_SHARE = 0.3  # a cheek sucked in (FAP 39/40 below 0: its knee, knees.csv cheek_l_suck, mask cheeks_puff) fades to the lids over this share of the cheek point's distance to them (5.8 mm on bruno) ...
CHEEK_PUFF_EASE = 0.25  # ... with this ease: the fade lies next to the lids, which a cheek lifted past its knee carries along, not over the 6-16 mm below them that the lift compresses (to 0.2-0.5 at 400 on bruno); over the lift's own ramp (share 1.0) the puff's sideways shear there folded AU6 and cheekSquint (lift 400 + puff -100) on bruno, chidi, mei
CHEEK_RAMP_EASE = 0.25  # ... with this ease at each end (steepest slope 1.33x the mean: the library's cheek lifts, up to 132 ENS, are shaped with it)
JAW_LIP_TAPER = (0.3, 1.0)  # the lower lip hangs on the mandible fully within this share of the corners' |x|, tapering out by the second
DROP_LIP_TAPER_END = 1.0  # a far-dropped lower lip (drop_weight) tapers out by the corners (share of their |x|) ...
DROP_LIP_EASE = 0.1  # ... nearly linearly (steepest slope 1.1x the mean): a long drop shears the lip, not folds it
NASAL_ROOT_BLEND = 1.0  # the foot reaches its full drop this far (share of the inner canthus's |x|) in from the canthus
ACROSS_EASE = 0.05  # a fade carried past the midline eases only this share at its ends: nearly even (both brows drawn in compress the glabella at most 1.05x the mean)
GLABELLA_BLEND = 0.004  # metres inside the inner canthi over which a squeeze's vertical fade to the lids hands over to none
BROW_LOW_GAP = 0.0  # metres above the margin where the ramp of a brow lowered beyond its knee ends ...
BROW_LOW_EASE = 0.1  # ... and its ease (steepest slope 1/(1 - ease) of the mean: 1.11, the ramp's 1.33) for the outer brow ...
BROW_MIDDLE_EASE = 0.01  # ... and the middle brow's, all but even (1.01x): at 0.1 ada and noor folded the lid skin 5-8 mm above the margin at -234 ENS (4, 16 triangles); the outer brow at 0.01 folded from -165 (the ramp's lateral end)
BROW_NASAL_DROP = 0.014  # metres the foot of an inner brow's ramp lowered beyond its knee sinks further where the skin lies in front of the inner canthus ...
BROW_NASAL_DEPTH = (0.004, 0.020)  # ... starting this far in front of the canthus and complete by the second (the canthus itself stays the foot; to 12 mm ada and noor folded the side of the nasal root 5-9 mm in front of it from -180/-195 ENS)
BROW_NASAL_LID_RIM = 0.0035  # metres from the lower lid over which that field fades in (raised cosine): the lid's skin in front of the canthus stays, so the rows above it are not crushed onto it
BROW_NASAL_GAP = 0.0025  # metres above the margin where that ramp ends (the brows' own 1.5 mm) ...
BROW_NASAL_EASE = 0.01  # ... and its ease: all but even (1.01x the mean; the brows' own 0.25, 1.33x)
BROW_OUTER_DROP = 0.010  # metres the foot of a brow's ramp lowered beyond its knee sinks further lateral to the outer canthus, where no lid bounds the strip ...
BROW_OUTER_BLEND = 0.012  # ... fully this far (metres in |x|) beyond the upper lid margin's outer end
BROW_LID_GAP = 0.0015  # metres above the upper lid margin (3.1) where a brow's pull on the lid skin ends
NECK_CAP = 0.00115  # metres above the neck's bottom where the blend's ease-out is based (its flat base holds still when the head turns); 4 mm folded mei's throat at the flexion's end (190 triangles at 96 000: its neck is 3.5 mm shorter)
NECK_TOP = 0.004  # metres under the chin (2.1) where the neck's blend into the turned head ends
NECK_EASE = 1.8  # exponent of the neck's ease-out blend (deform step 7)
NECK_EASE_IN = 0.0008  # metres above that base where the ease-out begins: below, a parabola that starts flat about as far below it (the kink at the base folded the identities' rim, whose rows lie 3-4 mm apart, 2 triangles from 84 000-96 000)
JAW_NECK_EASE = 2.3  # exponent of the wide jaw field's ease into the neck
JAW_WIDE_BACK = 0.06  # metres behind the hinge over which the wide jaw field fades out
JAW_WIDE_LIP_TAPER = (0.1, 1.0)  # the wide field's lower lip tapers evenly over this share of the corners' |x| ...
JAW_WIDE_LIP_EASE = 0.1  # ... nearly linearly (steepest slope 1.1x the mean, against the smootherstep's 1.9x)
JAW_WIDE_LIP_DEPTH = 0.004  # metres: the wide field's rise below the lip line takes at least this (not a step)
JAW_WIDE_CORNER = 0.008  # metres: within this of a lip corner the wide field's lower side ramps to the corner's value
JAW_THRUST_SEAM = 0.004  # metres below the bag's seam over which a thrust's lower bag takes hold ...
JAW_THRUST_DEPTH = (0.007, 0.017)  # ... behind the corners' depth: from the first to fully at the second
JAW_SHIFT_EASE = 0.5  # ease of a sideways jaw shift's ramp from the lip corners (steepest slope 2x the mean)
JAW_SHIFT_SWING_EASE = 0.3  # ease of its fade from the chin's depth back to the hinge's
JAW_SHIFT_CORNER = (0.5, 0.03)  # the corners go with a sideways jaw shift this share, fading (raised cosine) over this many metres


def even_ramp(e0: float, e1: float, x: np.ndarray, ease: float = 0.25) -> np.ndarray:
    """0 below e0, 1 above e1, linear in between with quadratic ease-in/out over ``ease`` of the span at
    each end (C1): its steepest slope is only 1/(1 - ease) of the mean, so a move as long as about
    (1 - ease) of the span compresses the skin there without folding it."""
    t = np.clip((np.asarray(x, dtype=np.float64) - e0) / (e1 - e0), 0.0, 1.0)
    a = ease
    k = 1.0 / (1.0 - a)  # slope of the linear part
    lo = 0.5 * k * t * t / a
    mid = 0.5 * k * a + k * (t - a)
    hi = 1.0 - 0.5 * k * (1.0 - t) ** 2 / a
    return np.where(t < a, lo, np.where(t > 1.0 - a, hi, mid))


def _near_region(model, names, radius: float) -> np.ndarray:
    """1 on the region, falling (raised cosine) to 0 at ``radius`` from it: a soft version of the region."""
    from scipy.spatial import cKDTree

    sel = member(model.region, names)
    out = sel.astype(np.float64)
    if not sel.any():
        return out
    tree = cKDTree(model.vertices[sel])
    d, _ = tree.query(model.vertices[~sel], distance_upper_bound=radius)
    out[~sel] = raised_cosine(np.where(np.isfinite(d), d / radius, 1.0))
    return out


def mouth_line_y(model) -> float:
    """Height of the line where the lips meet (between 2.2 and 2.3)."""
    return 0.5 * (float(model.fp("2.2")[1]) + float(model.fp("2.3")[1]))


def lidness(model, radius: float = 0.009) -> np.ndarray:
    """1 on the eyelids, fading to 0 within ``radius``: masks FAPs that must not drag a lid off its eyeball."""
    key = f"lidness:{radius}"
    if key not in model._cache:
        model._cache[key] = _near_region(model, ("upper_lid_l", "upper_lid_r", "lower_lid_l", "lower_lid_r"), radius)
    return model._cache[key]


def mouth_side(model) -> np.ndarray:
    """+1 above the mouth line, -1 below: hard on the lips and mouth bag, a 6 mm soft ramp elsewhere."""
    y = model.vertices[:, 1]
    ym = mouth_line_y(model)
    s = 2 * smoothstep(ym - 0.003, ym + 0.003, y) - 1
    s = np.where(member(model.region, ("upper_lip", "mouth_upper", "teeth_upper")), 1.0, s)
    s = np.where(member(model.region, ("lower_lip", "mouth_lower", "teeth_lower", "tongue", "chin")), -1.0, s)
    return s


MASK_SKIN = ("scalp", "forehead", "brow_l", "brow_r", "upper_lid_l", "upper_lid_r", "lower_lid_l", "lower_lid_r",
             "nose", "cheek_l", "cheek_r", "upper_lip", "lower_lip", "chin", "jaw_l", "jaw_r", "neck")


def cheek_mask(model, ease: float = CHEEK_RAMP_EASE) -> np.ndarray:
    """The cheek FAPs' mask: the skin, fading to the lids (``cheek_to_lid`` with ``ease``)."""
    return member(model.region, MASK_SKIN).astype(np.float64) * cheek_to_lid(model, ease)


def region_mask(model, name: str) -> np.ndarray:
    """The (V,) mask of a FAP mask name from ``data/face/falloff.csv``."""
    key = f"mask:{name}"
    if key in model._cache:
        return model._cache[key]
    reg = model.region
    skin = member(reg, MASK_SKIN).astype(np.float64)
    not_lid = 1.0 - lidness(model)
    side = mouth_side(model)
    up = 0.5 * (1 + side)
    lo = 0.5 * (1 - side)
    bag_up = member(reg, ("mouth_upper",)).astype(np.float64)
    bag_lo = member(reg, ("mouth_lower",)).astype(np.float64)
    if name == "upper_mouth":
        m = (skin * not_lid + bag_up) * up
        m = np.where(member(reg, ("lower_lip", "mouth_lower", "chin")), 0.0, m)
    elif name == "lower_mouth":
        m = (skin * not_lid + bag_lo) * lo
        m = np.where(member(reg, ("upper_lip", "mouth_upper")), 0.0, m)
    elif name == "mouth":
        m = skin * not_lid + bag_up + bag_lo
    elif name == "chin":
        m = (skin * not_lid + bag_lo) * lo
        m = np.where(member(reg, ("upper_lip", "mouth_upper")), 0.0, m)
    elif name == "cheeks_puff":  # a cheek sucked in (its knee field cheek_puff): the skin, fading to the lids over a short rim
        m = member(reg, MASK_SKIN).astype(np.float64) * cheek_to_lid(model, CHEEK_PUFF_EASE, CHEEK_PUFF_SHARE)
    elif name in ("brows", "cheeks", "nose"):
        m = skin * (1.0 - lidness(model, 0.004)) if name == "brows" else skin * not_lid
        if name == "cheeks":
            m = cheek_mask(model)
        if name == "brows":
            m = m * np.where(member(reg, ("upper_lip", "lower_lip", "chin")), 0.0, 1.0)
            if "3.1" in model.fp_positions:  # brows move the forehead and the upper lids' skin, not the cheeks
                # the upper lid's skin takes a lowered brow down to just above the lid margin, with an
                # even ramp (a lowered brow compresses the whole strip, not a few rows next to the lid)
                m = skin * np.where(member(reg, ("upper_lip", "lower_lip", "chin", "lower_lid_l", "lower_lid_r")), 0.0, 1.0)
                m = m * brow_to_lid(model)
    elif name in ("brows_low", "brows_low_outer"):  # the part of a brow lowered beyond its knee: the whole lid skin, nearly evenly
        m = skin * np.where(member(reg, ("upper_lip", "lower_lip", "chin", "lower_lid_l", "lower_lid_r")), 0.0, 1.0)
        if "3.1" in model.fp_positions:  # the outer brow's foot also sinks lateral to the outer canthus
            outer = name == "brows_low_outer"
            m = m * brow_to_lid(model, BROW_LOW_GAP, BROW_LOW_EASE if outer else BROW_MIDDLE_EASE,
                                outer_drop=BROW_OUTER_DROP if outer else 0.0)
    elif name == "brows_nasal":  # the part of an inner brow lowered beyond its knee: down the nasal root's side
        m = skin * np.where(member(reg, ("upper_lip", "lower_lip", "chin", "lower_lid_l", "lower_lid_r")), 0.0, 1.0)
        if "3.1" in model.fp_positions:
            m = m * brow_to_lid(model, BROW_NASAL_GAP, BROW_NASAL_EASE, nasal_drop=BROW_NASAL_DROP)
        m = m * (1.0 - _near_region(model, ("lower_lid_l", "lower_lid_r"), BROW_NASAL_LID_RIM))
    elif name == "glabella":  # the brows drawn in (squeeze): glabella_mask
        m = glabella_mask(model)
    elif name == "tongue":
        m = member(reg, ("tongue",)).astype(np.float64)
    elif name in ("ear_l", "ear_r"):
        m = np.maximum(member(reg, (name,)).astype(np.float64), skin * not_lid)
    elif name in ("eye_l", "eye_r"):
        m = np.maximum(member(reg, (f"eyeball_{name[-1]}",)).astype(np.float64), skin)
    else:
        raise KeyError(name)
    model._cache[key] = m
    return m


def glabella_mask(model) -> np.ndarray:
    """Where a brow drawn towards the midline (squeeze) moves the skin: over the eyes the brows' mask (it
    fades down to the upper lid, ``brow_to_lid``), but between the inner canthi the glabella and the
    nasal root go along at full height (only the lids and a 4 mm rim stay): the corrugator bunches
    that skin sideways, and a fade towards the lids there sheared the skin a lowered brow compresses."""
    reg = model.region
    skin = member(reg, SKIN).astype(np.float64)
    m = skin * np.where(member(reg, ("upper_lip", "lower_lip", "chin", "lower_lid_l", "lower_lid_r")), 0.0, 1.0)
    m = m * (1.0 - lidness(model, 0.004))
    if "3.1" not in model.fp_positions:
        return m
    b = brow_to_lid(model)
    ins = [np.min(np.abs(model.vertices[np.asarray(model.contours[c]), 0]))
           for c in ("lid_upper_l", "lid_upper_r") if c in model.contours]
    if not ins:
        return m * b
    inner = 1.0 - smoothstep(min(ins) - GLABELLA_BLEND, min(ins), np.abs(model.vertices[:, 0]))
    return m * (b + (1.0 - b) * inner)


def cheek_to_lid(model, ease: float = CHEEK_RAMP_EASE, share: float = CHEEK_RAMP_SHARE) -> np.ndarray:
    """0 on the eyelids, 1 from the cheek points (5.3/5.4, the cheek lift's) away, an even ramp in the
    distance to the lids between: a lifted cheek compresses all the skin up to the lids evenly (at most
    1.33x the mean, ``CHEEK_RAMP_EASE``; a sucked-in cheek's knee over a short ``share`` of it) instead of
    folding it where a short fade holds it (beside the eye's outer corner)."""
    from scipy.spatial import cKDTree

    key = f"cheek_to_lid:{ease}:{share}"
    if key in model._cache:
        return model._cache[key]
    lids = member(model.region, ("upper_lid_l", "upper_lid_r", "lower_lid_l", "lower_lid_r"))
    points = [model.fp(p) for p in ("5.3", "5.4") if p in model.fp_positions]
    if not lids.any() or not points:
        out = 1.0 - lidness(model)
    else:
        tree = cKDTree(model.vertices[lids])
        reach = float(min(tree.query(np.asarray(points))[0]))
        d, _ = tree.query(model.vertices, distance_upper_bound=reach)
        out = even_ramp(0.0, share * reach, np.where(np.isfinite(d), d, reach), ease)
    model._cache[key] = out
    return out


def brow_to_lid(model, foot_gap: float = BROW_LID_GAP, ease: float = 0.25, nasal_drop: float = 0.0,
                outer_drop: float = 0.0) -> np.ndarray:
    """1 from the brow's feature points up, 0 from just above the upper lid margin down, an even ramp
    between (per side, following the lid margin and the brow line across x): a lowered brow compresses
    the whole strip of lid skin evenly instead of folding the rows next to the lid. ``nasal_drop`` sinks
    the foot further, inside the inner canthus's |x|, where the skin lies in front of the canthus
    (``BROW_NASAL_DEPTH``): the side of the nasal root below the brow head, which the lid's margin does
    not bound, takes an inner brow lowered far down a longer ramp. ``outer_drop`` sinks it lateral to the
    upper lid margin's outer end (``BROW_OUTER_BLEND``), where no lid bounds the outer brow's strip either."""
    v = model.vertices
    x, y = v[:, 0], v[:, 1]
    y_lid0 = float(model.fp("3.1")[1])
    out = smootherstep(y_lid0 - 0.006, y_lid0 + 0.010, y)  # fallback without contours / brow points
    for side, key, pts in (("left", "l", ("4.1", "4.3", "4.5")), ("right", "r", ("4.2", "4.4", "4.6"))):
        c = model.contours.get(f"lid_upper_{key}")
        if c is None or not all(p in model.fp_positions for p in pts):
            continue
        sel = x >= 0 if side == "left" else x < 0
        c = np.asarray(c)
        o = np.argsort(v[c, 0])
        y_lid = np.interp(x[sel], v[c, 0][o], v[c, 1][o])
        bx = np.array([model.fp(p)[0] for p in pts])
        by = np.array([model.fp(p)[1] for p in pts])
        ob = np.argsort(bx)
        y_brow = np.interp(x[sel], bx[ob], by[ob]) - BROW_LID_GAP
        lo = y_lid + foot_gap
        # between the eyes there is no lid to stop at: the nasal root takes the compression down the
        # bridge, the ramp's foot sinking from the inner canthus to NASAL_ROOT_DROP below it at the midline
        x_in = float(np.min(np.abs(v[c, 0])))
        inside = np.clip(1.0 - np.abs(x[sel]) / max(x_in, 1e-4), 0.0, 1.0)
        lo = lo - NASAL_ROOT_DROP * smoothstep(0.0, NASAL_ROOT_BLEND, inside)
        if nasal_drop:
            z_in = float(v[c, 2][np.argmin(np.abs(v[c, 0]))])
            front = smoothstep(z_in + BROW_NASAL_DEPTH[0], z_in + BROW_NASAL_DEPTH[1], v[sel, 2])
            lo = lo - nasal_drop * front * (1.0 - smoothstep(x_in - GLABELLA_BLEND, x_in, np.abs(x[sel])))
        if outer_drop:
            x_out = float(np.max(np.abs(v[c, 0])))
            lo = lo - outer_drop * smoothstep(x_out, x_out + BROW_OUTER_BLEND, np.abs(x[sel]))
        t = np.clip((y[sel] - lo) / np.maximum(y_brow - lo, 1e-4), 0.0, 1.0)
        out[sel] = even_ramp(0.0, 1.0, t, ease)
    return out


def side_weight(model, side: str, towards_midline_from: float | None = None, across: float = 0.0) -> np.ndarray:
    """1 on the FAP's own side of the face, 0 on the other, a narrow blend across the midline.

    A FAP that pushes skin towards the midline (``towards_midline_from`` = |x| of its feature point)
    fades out evenly from its point to the midline instead (``even_ramp``: steepest slope 1.25x the
    mean, flat at both ends), so the skin it pushes is compressed, not crushed into a fold, and the
    midline itself stays put: both sides pushing in (brows squeezed, lips puckered) meet there.
    ``across`` > 0 carries the fade on past the midline, over that share of the point's distance to it
    (a brow drawn in takes the skin of the glabella along, not only its own side's: moved alone it
    compresses twice the skin; with its mirror, the two fades meet as one even compression).
    """
    x = model.vertices[:, 0]
    if side not in ("left", "right"):
        return np.ones(len(x))
    s = x if side == "left" else -x
    if towards_midline_from:
        return even_ramp(-across * towards_midline_from, towards_midline_from, s, ease=0.2 if not across else ACROSS_EASE)
    return smoothstep(-MIDLINE_BLEND, MIDLINE_BLEND, s)


def jaw_weight(model, sliding: bool = False, wide: bool = False) -> np.ndarray:
    """How much each vertex follows the mandible: 1 for the chin, lower lip, lower teeth and tongue; 0 above.

    A geometric field, continuous over the skin: below the lip line in front, below the line from the
    lip corners back to the hinge at the sides, fading under the chin into the neck and behind the hinge.
    ``sliding``: the field of the jaw thrust: the upper half of the mouth bag stays
    with the maxilla (a thrust crushed it against the lower half), and the lower half lets go of it
    evenly over ``JAW_THRUST_SEAM`` below their seam in the bag's depths (the seam's triangles turned over
    from 400 MNS). ``wide``: the field that carries a jaw
    drop beyond the library's (deform step 5, past ``JAW_KNEE``): it fades over ``JAW_WIDE_BACK`` behind
    the hinge instead of 30 mm and into the neck with an ease-out (as the head's neck blend), so the
    throat's sides, which the mandible pulls back, are not crushed (the narrow field folds them past
    1680 MNS); its lower lip tapers evenly to the corners, rises below the lip line over at least
    ``JAW_WIDE_LIP_DEPTH`` and ramps to each corner's own value within ``JAW_WIDE_CORNER``, so the lip's
    top surface and the lower bag's fan round the corners are not turned over (from 1840 MNS).
    """
    key = f"jaw_weight:{'sliding' if sliding else ''}:{'wide' if wide else ''}"
    if key not in model._cache:
        model._cache[key] = _mandible(model, sliding, wide)
    return model._cache[key]


def jaw_shift_weight(model, radius: float) -> np.ndarray:
    """The field of a sideways jaw shift: the mandible's (the wide field's gentle rise below the lip line,
    the lower lip carried whole out to the corners) capped by an even ramp (``JAW_SHIFT_EASE``) of the
    distance from the nearer lip corner over ``radius`` metres, and the corners themselves dragged along
    by a share (``JAW_SHIFT_CORNER``: the modiolus follows the mandible part of the way, and the teeth
    do not pass through the lips beside it). Near the corners no skin takes more than about 2/radius of
    the shift per metre, so a 12 mm shift (250 MW) shears the lower lip instead of crushing it: the jaw's
    own field, its lip tapering over the outer two thirds and rising steeply below the lip line by the
    corners, folded it from 120 MW. Behind the chin the move fades to the hinge's depth, the x part of the
    mandible's swing about the far condyle in a lateral excursion (the jaw angles barely move out)."""
    key = f"jaw_shift_weight:{radius!r}"
    if key not in model._cache:
        v = np.asarray(model.vertices, dtype=np.float64)
        corner = np.minimum(np.linalg.norm(v - model.fp("2.4"), axis=1), np.linalg.norm(v - model.fp("2.5"), axis=1))
        w = np.minimum(_mandible(model, wide=True, lip_whole=True), even_ramp(0.0, radius, corner, ease=JAW_SHIFT_EASE))
        share, reach = JAW_SHIFT_CORNER
        soft = member(model.region, ("upper_lip", "lower_lip", "mouth_upper", "mouth_lower", "cheek_l", "cheek_r",
                                     "chin", "jaw_l", "jaw_r"))
        w = np.maximum(w, np.where(soft, share * raised_cosine(corner / reach), 0.0))
        # the mandible swings about the far condyle rather than sliding whole: the sideways move fades from
        # the chin (2.1) back to the hinge's depth, so the jaw angles hardly move out of the outline
        hinge = np.asarray(model.pivots.get("jaw_hinge", _default_hinge(model)), dtype=np.float64)
        w = w * even_ramp(hinge[2], float(model.fp("2.1")[2]), v[:, 2], ease=JAW_SHIFT_SWING_EASE)
        model._cache[key] = np.where(member(model.region, ("teeth_lower", "tongue")), 1.0, w)
    return model._cache[key]


def drop_weight(model, points) -> np.ndarray:
    """The mandible region as a lower lip dropped far carries it (``knees.py``): the jaw's field, with the
    lower lip taken fully out to the farthest of ``points`` (its feature points, each exactly 1) and
    tapering from there to the corners, and the throat stretching evenly from under the chin to the
    neck's base (``even_ramp``: a drop of a few centimetres does not crush it as the jaw's short fade would)."""
    key = "drop_weight:" + ",".join(sorted(points))
    if key not in model._cache:
        xs = [abs(float(model.fp(p)[0])) for p in points]
        w = _mandible(model, lip_from=max(xs), even_neck=True)
        for p in points:
            w[model.feature_points[p]] = 1.0
        model._cache[key] = w
    return model._cache[key]


def _mandible(model, sliding: bool = False, wide: bool = False, lip_from: float | None = None,
              even_neck: bool = False, lip_whole: bool = False) -> np.ndarray:
    """``jaw_weight``'s field; ``lip_from`` (metres of |x|) widens the lower lip's full part, ``even_neck``
    fades it into the neck with an even ramp from under the chin to the neck's base, ``lip_whole`` carries
    the lower lip fully out to the corners' |x| (``jaw_shift_weight`` tapers it by the corners instead)."""
    v = model.vertices
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    reg = model.region
    ym = mouth_line_y(model)
    hinge = np.asarray(model.pivots.get("jaw_hinge", _default_hinge(model)), dtype=np.float64)
    xc = 0.5 * (float(model.fp("2.4")[0]) - float(model.fp("2.5")[0]))
    zc = 0.5 * (float(model.fp("2.4")[2]) + float(model.fp("2.5")[2]))
    # reference line: the lip line in front, rising to the hinge behind the mouth corners
    t = np.clip((zc - z) / max(zc - hinge[2], 1e-6), 0.0, 1.0)
    y_ref = ym + (hinge[1] - ym) * t
    lower_side = member(reg, ("lower_lip", "mouth_lower", "chin", "teeth_lower", "tongue"))
    yy = np.where(lower_side, np.minimum(y, y_ref - 1e-4), y)
    u = smoothstep(0.3 * xc, 1.6 * xc, np.abs(x))
    top = y_ref + 0.006 * u
    # the wide field rises below the lip line over at least JAW_WIDE_LIP_DEPTH: a near step under the lip
    # line beside the midline made the lip's top surface take a different share of the turn than its front
    depth = np.maximum(0.02 * u, JAW_WIDE_LIP_DEPTH) if wide else 0.02 * u
    bottom = y_ref - 1e-4 - depth
    w = smoothstep(top, bottom, yy)
    # the lower lip itself hangs on the mandible, tapering to the field's value at the corners
    if lip_whole:
        lip = (np.abs(x) <= xc).astype(np.float64)
    elif lip_from is not None:  # a near-linear taper from lip_from to the corners: a long drop shears the lip gently
        lip = 1.0 - even_ramp(lip_from, DROP_LIP_TAPER_END * xc, np.abs(x), ease=DROP_LIP_EASE)
    elif wide:  # the same for a drop past the jaw's knee (the smootherstep's steep middle folded the lip at x = 15 mm)
        lip = 1.0 - even_ramp(JAW_WIDE_LIP_TAPER[0] * xc, JAW_WIDE_LIP_TAPER[1] * xc, np.abs(x), ease=JAW_WIDE_LIP_EASE)
    else:
        lip = 1.0 - smootherstep(JAW_LIP_TAPER[0] * xc, JAW_LIP_TAPER[1] * xc, np.abs(x))
    w = np.where(lower_side, np.maximum(w, lip), w)
    w = w * smootherstep(hinge[2] - (JAW_WIDE_BACK if wide else 0.03), hinge[2] + 0.01, z)
    # under the chin: fade into the neck below the line from the chin bottom to the jaw angles
    chin = model.fp("2.1")
    ang = model.fp("2.13") if "2.13" in model.fp_positions else chin + [0.055, 0.03, -0.05]
    s = np.clip((chin[2] - z) / max(chin[2] - ang[2], 1e-6), 0.0, 1.0)
    y_under = chin[1] + (ang[1] - chin[1]) * s
    y_base = float(np.min(y))  # the neck's base holds still; the throat stretches all the way down
    if even_neck:
        w = w * even_ramp(y_base, y_under, y)
    elif wide:
        t = np.clip((y - y_base - 0.005) / np.maximum(y_under - 0.002 - y_base - 0.005, 1e-6), 0.0, 1.0)
        w = w * (1.0 - (1.0 - t) ** JAW_NECK_EASE)
    else:
        w = w * smootherstep(y_base + 0.005, y_under - 0.002, y)
    w = np.where(member(reg, ("teeth_lower", "tongue")), 1.0, w)
    if wide:
        w = _corner_cone(model, w, JAW_WIDE_CORNER)
    if sliding:
        w = np.where(member(reg, ("mouth_upper",)), 0.0, w)
        # the lower bag lets go of the upper one where they meet in the depths (behind the corners)
        deep = smoothstep(zc - JAW_THRUST_DEPTH[0], zc - JAW_THRUST_DEPTH[1], z)
        seam = smoothstep(ym, ym - JAW_THRUST_SEAM, y)
        w = np.where(member(reg, ("mouth_lower",)), w * (1.0 - deep * (1.0 - seam)), w)
    return np.where(member(reg, ("teeth_upper", "eyeball_l", "eyeball_r", "ear_l",
                                 "ear_r", "nose", "upper_lid_l", "upper_lid_r", "lower_lid_l", "lower_lid_r")), 0.0, w)


def _corner_cone(model, w: np.ndarray, radius: float) -> np.ndarray:
    """``w`` with the lower lip, lower bag and chin within ``radius`` of each lip corner (2.4/2.5)
    ramping linearly from the corner's own value: the thin triangles of the lower bag's fan round the corner
    then take a share of the turn that grows evenly away from it (the corner at 0.13 beside bag vertices at
    0.45-0.72 turned them over from 1840 MNS)."""
    lower = member(model.region, ("lower_lip", "mouth_lower", "chin"))
    for c in ("2.4", "2.5"):
        cv = model.feature_points.get(c)
        if cv is None:
            continue
        d = np.linalg.norm(model.vertices - model.vertices[cv], axis=1)
        near = lower & (d < radius)
        w = np.where(near, w[cv] + (w - w[cv]) * np.clip(d / radius, 0.0, 1.0), w)
    return w


def _default_hinge(model):
    """A jaw hinge for meshes without one: in front of the ears at the height of the jaw angles + 3 cm."""
    if "2.13" in model.fp_positions and "2.14" in model.fp_positions:
        a, b = model.fp("2.13"), model.fp("2.14")
        return [0.0, 0.5 * (a[1] + b[1]) + 0.045, 0.5 * (a[2] + b[2]) + 0.01]
    c = model.fp("2.1")
    return [0.0, c[1] + 0.08, c[2] - 0.09]


def head_weight(model) -> np.ndarray:
    """1 for the whole head down to just under the chin, fading to 0 at the bottom of the neck.

    The head turns rigidly about 7.1; only the neck bends, and its base holds still (the flat cap and the
    rim's lowest rows do not move at all). The neck takes the turn as a blend of positions
    (deform step 7) with an ease-out profile ``1 - (1 - t)^NECK_EASE`` from the base up to ``NECK_TOP``
    under the chin: steep low down, where the turned head's displacement is short, flat under the chin,
    where it is long, so the front of the neck is never compressed past nothing by a flexion of 55 deg
    nor its back by an extension of 63 deg (a smootherstep over the same span folded both from 48 000 AU,
    and rotating the neck by a share of the angle instead of blending positions folded sooner). The
    blend starts flat (``NECK_EASE_IN``) just above the bottom (``NECK_CAP``), so the rim's rows do not
    sample a kink and a short neck (mei's) still spreads the turn over all its length.
    """
    key = "head_weight"
    if key not in model._cache:
        y = model.vertices[:, 1]
        top = float(model.fp("2.1")[1]) - NECK_TOP if "2.1" in model.fp_positions else float(np.percentile(y, 20))
        base = float(y.min()) + NECK_CAP
        span = max(top - base, 1e-6)
        tt = (y - base) / span
        t = np.clip(tt, 0.0, 1.0)
        w = 1.0 - (1.0 - t) ** NECK_EASE
        # below NECK_EASE_IN the blend is a parabola with the ease-out's value and slope there, flat
        # where it starts (about as far below the base: the cap's flat bottom still holds still)
        a = min(NECK_EASE_IN / span, 0.5)
        wa, da = 1.0 - (1.0 - a) ** NECK_EASE, NECK_EASE * (1.0 - a) ** (NECK_EASE - 1.0)
        t0 = a - 2.0 * wa / da
        w = np.where(tt < a, da * np.clip(tt - t0, 0.0, None) ** 2 / (2.0 * (a - t0)), w)
        neck_or_skin = member(model.region, ("neck", "jaw_l", "jaw_r", "chin", "scalp"))
        model._cache[key] = np.where(neck_or_skin, w, 1.0)
    return model._cache[key]


def brow_band(model, radius: float = 0.030, along: float = 2.0, margin: float = 0.004) -> np.ndarray:
    """How much of a brow raise each vertex takes: 1 on the brows plus ``margin`` (so the painted band,
    soft edge included, moves as one piece), then a raised-cosine fall over ``radius`` sideways and
    ``along × radius`` up and down, so the forehead takes the raise gently instead of crumpling."""
    from scipy.spatial import cKDTree

    key = f"brow_band:{radius}:{along}:{margin}"
    if key in model._cache:
        return model._cache[key]
    sel = member(model.region, ("brow_l", "brow_r"))
    out = sel.astype(np.float64)
    if sel.any():
        scaled = model.vertices * np.array([1.0, 1.0 / along, 1.0])
        d, _ = cKDTree(scaled[sel]).query(scaled[~sel], distance_upper_bound=radius + margin)
        rho = np.where(np.isfinite(d), np.maximum(d - margin, 0.0) / radius, 1.0)
        out[~sel] = raised_cosine(rho)
    model._cache[key] = out
    return out


def along_partition(s: np.ndarray, nodes: list[float]) -> list[np.ndarray]:
    """A partition of unity along one coordinate: weight k is 1 at node k, blends to its neighbours with
    smootherstep (flat at every node, C2 between), and stays 1 beyond the first and last node."""
    order = np.argsort(nodes)
    xs = [nodes[i] for i in order]
    hs = [np.zeros_like(s) for _ in xs]
    hs[0] = np.where(s <= xs[0], 1.0, 0.0)
    hs[-1] = hs[-1] + np.where(s >= xs[-1], 1.0, 0.0)
    for j in range(len(xs) - 1):
        inside = (s > xs[j]) & (s < xs[j + 1])
        t = smootherstep(xs[j], xs[j + 1], s)
        hs[j] = hs[j] + np.where(inside, 1.0 - t, 0.0)
        hs[j + 1] = hs[j + 1] + np.where(inside, t, 0.0)
    out = [None] * len(xs)
    for j, i in enumerate(order):
        out[i] = hs[j]
    return out


def brow_fields(model, fap_points: dict[int, tuple[str, np.ndarray]], mask: str = "brows") -> dict[int, np.ndarray]:
    """Fields of the vertical brow FAPs as one smooth band per brow.

    ``fap_points`` maps FAP number -> (side, feature point). Each field is the brow mask (``mask``) times the brow
    band (``brow_band``) times a partition of unity along the brow (``along_partition`` over the points'
    |x|), times a blend across the midline as wide as the inner brow points are apart: equal values on
    all points lift the whole band by that value, with no ridges between the points.
    """
    x = model.vertices[:, 0]
    base = region_mask(model, mask) * brow_band(model)
    out = {}
    for side in ("left", "right"):
        ks = [k for k, (sd, _) in fap_points.items() if sd == side]
        if not ks:
            continue
        s = x if side == "left" else -x
        nodes = [abs(float(fap_points[k][1][0])) for k in ks]
        inner = max(min(nodes), 1e-3)
        across = smootherstep(-inner, inner, s)
        for k, h in zip(ks, along_partition(s, nodes)):
            out[k] = base * h * across
    return out


CHEEK_ORBIT_RISE = 0.025  # metres the foot of a cheek lift's ramp past its knee rises towards the temple ...
CHEEK_ORBIT_BLEND = (0.008, 0.012)  # ... from this far (metres in |x|) inside the outer canthus (the lid margin's outer end) to this far beyond it, where no lid bounds the skin above the cheek
CHEEK_ORBIT_EASE = 0.05  # ... and its ease, nearly even (steepest 1.05x the mean; at 0.25, 1.33x, it folded the lateral cheek from 440-480 on every model, 420 on bruno)
CHEEK_ORBIT_FISSURE = 0.5  # share of the eye's opening taken out of the height below the lower lid (the lids rise nearly together, the opening is not crushed)
CHEEK_ORBIT_SMOOTH = 0.002  # metres: the Gaussian over which the lid's top edge is smoothed across x
CHEEK_ORBIT_SPREAD = 1.0  # the falloff across of a cheek lift past its knee, in shares of the FAP's own radius
CHEEK_ORBIT_FRONT = (0.5, 0.8)  # ... only over the eyeball (the lid's direction from its centre: this cosine to the front), not beside it at the canthus
CHEEK_ORBIT_LID = 0.004  # metres from the lids over which the skin's slide hands over to the lids' turn about the eyeball


def cheek_orbit_ramp(model, side: str) -> np.ndarray:
    """(V,) the ramp of a cheek lift past its knee: 0 from the upper lid's top edge up (followed across x,
    rising ``CHEEK_ORBIT_RISE`` lateral to the lid's outer end), 1 from the cheek point's height down, an
    even ramp in the height below that edge between: the lower lid, the canthus and the skin under the eye
    are carried up with a large lift (the lid closing from below) instead of the skin being crushed
    against a fixed lower lid."""
    key = f"cheek_orbit_ramp:{side}"
    if key in model._cache:
        return model._cache[key]
    v = model.vertices
    k = "l" if side == "left" else "r"
    s = v[:, 0] if side == "left" else -v[:, 0]
    lid = member(model.region, (f"upper_lid_{k}",))
    p = model.fp("5.3" if side == "left" else "5.4")
    xs = np.arange(0.0, 0.12, 0.0005)
    ls, ly = s[lid], v[lid, 1]
    top = np.full(len(xs), np.nan)
    for i, x in enumerate(xs):
        near = np.abs(ls - x) < 0.0005
        if near.any():
            top[i] = ly[near].max()
    have = np.flatnonzero(np.isfinite(top))
    x_in, x_out = xs[have[0]], xs[have[-1]]
    top = np.interp(xs, xs[have], top[have])  # constant beyond the ends
    g = np.exp(-0.5 * ((xs[:, None] - xs[None, :]) / CHEEK_ORBIT_SMOOTH) ** 2)
    top = (g / g.sum(axis=1, keepdims=True)) @ top
    c = model.contours.get(f"lid_upper_{k}")
    x_c = float(np.max(s[np.asarray(c)])) if c is not None else x_out  # the outer canthus (the margin's outer end)
    top = top + CHEEK_ORBIT_RISE * even_ramp(x_c - CHEEK_ORBIT_BLEND[0], x_c + CHEEK_ORBIT_BLEND[1], xs)
    foot = np.interp(s, xs, top)
    up_c, lo_c = model.contours.get(f"lid_upper_{k}"), model.contours.get(f"lid_lower_{k}")
    if up_c is not None and lo_c is not None:  # below the lower lid margin the opening counts only in part
        ux, uy = s[np.asarray(up_c)], v[np.asarray(up_c), 1]
        lx, ly_ = s[np.asarray(lo_c)], v[np.asarray(lo_c), 1]
        ou, ol = np.argsort(ux), np.argsort(lx)
        y_lo = np.interp(s, lx[ol], ly_[ol])
        gap = np.where((s > lx.min()) & (s < lx.max()), np.interp(s, ux[ou], uy[ou]) - y_lo, 0.0)
        below = member(model.region, (f"lower_lid_{k}",)) | (v[:, 1] < y_lo)
        foot = foot - CHEEK_ORBIT_FISSURE * np.where(below, np.maximum(gap, 0.0), 0.0)
    p_s = p[0] if side == "left" else -p[0]
    span = float(np.interp(p_s, xs, top)) - float(p[1])
    out = even_ramp(0.0, span, foot - v[:, 1], CHEEK_ORBIT_EASE)
    model._cache[key] = out
    return out
