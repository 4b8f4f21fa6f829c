"""The vocabularies users drive the face with, at full intensity: every FACS Action Unit of the packaged
table (Greta's values) and every ARKit blendshape at weight 1 folds no skin, crosses no lips and keeps the
lids apart, on the default face and on every shipped identity.

Measured misses are strict xfails per model (``FOLDS_KNOWN``), so a fix shows up as an XPASS and a new fold
as a failure of the subset test. Refresh with ``python tests/test_vocabulary_folds.py`` (prints the lists)."""
from __future__ import annotations

import numpy as np
import pytest

from facerender.face.deform import deform
from facerender.face.registry import resolve_model, shipped_dirs
from facerender.interop import blendshapes, facs

from test_deform import _lids_apart, flipped

MODELS = ["default", *sorted(shipped_dirs())]

# Measured 2026-12-22 after cheek400 and browknees; AU22 off since au22 (its inner corners -240, not Greta's -400);
# AU6 and cheekSquintLeft/Right off on bruno, chidi, mei since squint (the puff's fade to the lids, mask cheeks_puff);
# AU4 and browDown since au4 (the squeeze's knee fields kept 70 % level, its pull 1.75 ending at 155 ES: AU4 was
# 26/40/22/30/20/40, browDown 3/6/63/11/51/9 a side): {model: {entry: folded triangles}}.
FOLDS_KNOWN: dict[str, dict[str, int]] = {
    "default": {"AU12": 2, "mouthClose": 1, "mouthSmileLeft": 1, "mouthSmileRight": 1},
    "ada": {"AU20": 1, "mouthStretchRight": 1},
    "bruno": {"mouthClose": 2},
    "chidi": {"mouthClose": 2},
    "mei": {"mouthClose": 1},
    "noor": {"AU12": 2, "mouthSmileLeft": 1, "mouthSmileRight": 1},
}
_MEASURED: dict = {}


def entries() -> tuple[list[str], np.ndarray]:
    """Names and (N, 66) values: the AUs at full intensity, then the blendshapes at weight 1."""
    aus = facs.table()
    names = list(aus) + list(blendshapes.names())
    values = [aus[a].values for a in aus] + [blendshapes.to_faps(w) for w in np.eye(len(blendshapes.names()))]
    return names, np.asarray(values, dtype=np.float64)


def measure(model_name: str) -> tuple[dict[str, int], list[str], bool]:
    """{entry: folded triangles}, entries whose lips cross, lids apart in every entry?"""
    if model_name not in _MEASURED:
        m = resolve_model(None if model_name == "default" else model_name)
        names, values = entries()
        out = deform(m, values)
        up, lo = m.contours["lip_upper"], m.contours["lip_lower"]
        crossed = [n for n, o in zip(names, out) if (o[up, 1] < o[lo, 1] - 1e-12).any()]
        _MEASURED[model_name] = ({n: int(k) for n, k in zip(names, flipped(m, out)) if k}, crossed,
                                 _lids_apart(m, out))
    return _MEASURED[model_name]


@pytest.mark.parametrize("model_name", MODELS)
def test_no_vocabulary_entry_folds_more_than_measured_nor_crosses_lips_or_lids(model_name):
    folds, crossed, lids_ok = measure(model_name)
    known = FOLDS_KNOWN.get(model_name, {})
    worse = {n: k for n, k in folds.items() if k > known.get(n, 0)}
    assert not worse, f"{model_name}: new or larger folds {worse} (known {known})"
    assert not crossed, f"{model_name}: the lips cross in {crossed}"
    assert lids_ok, f"{model_name}: a lid margin passes the other"


@pytest.mark.parametrize("model_name", [pytest.param(n, marks=pytest.mark.xfail(
    bool(FOLDS_KNOWN.get(n)), reason=f"folds in {sorted(FOLDS_KNOWN.get(n, {}))} (measured)", strict=True))
    for n in MODELS])
def test_every_vocabulary_entry_at_full_intensity_folds_no_skin(model_name):
    folds, _, _ = measure(model_name)
    assert not folds, f"{model_name}: {folds}"


def test_the_fold_count_sees_a_fold():
    """The control: an entry pushed far past its human range (AU12 at 3x) folds: the count is not blind."""
    m = resolve_model(None)
    names, values = entries()
    out = deform(m, 3.0 * values[[names.index("AU12")]])
    assert flipped(m, out)[0] > 0


if __name__ == "__main__":
    for n in MODELS:
        print(f"    {n!r}: {measure(n)[0]},")
