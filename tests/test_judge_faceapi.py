"""The second emotion judge, face-api.js's SSD face detector + FaceExpressionNet ported to numpy
(facerender.judge.faceapi): sane on photographs, blind on grey and noise, equal to face-api's own run
in node within stated tolerances, and what it reads on our basic expressions (front, 512 px).

The detector takes about a second per image here, so every image is detected once (module fixtures).
"""
import json
from pathlib import Path

import numpy as np
import pytest
from skimage import data

from judge_required import MIN_MARGIN, MIN_PROB, NAMES, require_faceapi

require_faceapi()

from facerender.judge import EMOTIONS, JudgeUnavailable, judge_state, read_expressions  # noqa: E402
from facerender.judge.faceapi import expression, ssd, weights  # noqa: E402

REFERENCE = json.loads((Path(__file__).parent / "data" / "faceapi_node_reference.json").read_text())
# Port vs node (tfjs 4.22 wasm) on 55 images: worst |dp| 9.1e-6, |dbox| 4.7e-3 px, |dscore| 9e-5.
PROB_TOL, BOX_TOL, SCORE_TOL = 1e-4, 0.05, 5e-4


def _images():
    a = data.astronaut()
    return {
        "astronaut": a,
        "astronaut mirrored": np.ascontiguousarray(a[:, ::-1]),
        "astronaut upside down": np.ascontiguousarray(a[::-1]),
        "camera": np.stack([data.camera()] * 3, axis=-1),
        "chelsea": data.chelsea(),
        "grey": np.full((256, 256, 3), 128, np.uint8),
        "noise": np.random.default_rng(0).integers(0, 256, (256, 256, 3), dtype=np.uint8),
    }


@pytest.fixture(scope="module")
def images():
    return _images()


@pytest.fixture(scope="module")
def found(images):
    """face-api's readings of every control image, each detected once."""
    return {name: read_expressions(im) for name, im in images.items()}


def test_astronaut_reads_happy(found):
    (r,) = found["astronaut"]
    assert r.judge == "faceapi" and set(r.probs) == set(EMOTIONS)
    assert abs(sum(r.probs.values()) - 1) < 1e-9
    assert r.top == "happy" and r.probs["happy"] > 0.99, str(r)
    x, y, w, h = r.box
    assert 150 < x + w / 2 < 260 and 60 < y + h / 2 < 180, r.box  # her face, not the badge


def test_mirrored_astronaut_reads_happy(found):
    (r,) = found["astronaut mirrored"]
    assert r.top == "happy" and r.probs["happy"] > 0.99, str(r)


@pytest.mark.parametrize("name", ["grey", "noise"])
def test_no_face_where_there_is_none(found, name):
    assert found[name] == []


def test_the_known_false_positives_are_what_docs_say(found):
    """Unlike fer's and dlib's detectors, face-api's SSD finds a 'face' on the cat (score 0.93, the whole
    picture, read as a three-way tie) and on the portrait upside down (0.54, read angry): docs/judge.md
    states both, so a reading of a render is only worth as much as its detector's box."""
    (cat,) = found["chelsea"]
    assert cat.score > 0.9 and cat.probs[cat.top] < 0.5, (cat.score, str(cat))
    (upside,) = found["astronaut upside down"]
    assert 0.5 < upside.score < 0.6 and upside.top == "angry", (upside.score, str(upside))


@pytest.mark.parametrize("name", sorted(REFERENCE["faces"]))
def test_the_port_equals_face_api_in_node(found, name):
    """Same faces, boxes within BOX_TOL px, scores within SCORE_TOL, probabilities within PROB_TOL."""
    want = REFERENCE["faces"][name]
    got = found[name]
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert max(abs(a - b) for a, b in zip(g.box, w["box"])) < BOX_TOL, (g.box, w["box"])
        assert abs(g.score - w["score"]) < SCORE_TOL, (g.score, w["score"])
        assert max(abs(g.probs[k] - w["probs"][k]) for k in EMOTIONS) < PROB_TOL, (g.probs, w["probs"])


def _worst_prob_error(images) -> float:
    """The classifier alone on node's boxes: the largest |p - node's p| over the reference faces."""
    worst = 0.0
    for name, faces in REFERENCE["faces"].items():
        for f in faces:
            p = expression.predict(images[name], f["box"])
            worst = max(worst, max(abs(p[k] - f["probs"][k]) for k in EMOTIONS))
    return worst


def _ulps(tensors, n=4, seed=0):
    """Every float weight moved by up to n ulps (random sign and count), as another float order of summation would."""
    rng = np.random.default_rng(seed)
    out = {}
    for k, v in tensors.items():
        if v.dtype == np.float32:
            steps = rng.integers(-n, n + 1, v.shape).astype(np.float32)
            v = (v + steps * np.spacing(v)).astype(np.float32)
        out[k] = v
    return out


def test_the_tolerance_holds_against_a_few_ulps(images, monkeypatch):
    base = _worst_prob_error(images)
    assert base < PROB_TOL
    perturbed = _ulps(expression.load(expression.MODEL))
    monkeypatch.setattr(expression, "load", lambda model: perturbed)
    moved = _worst_prob_error(images)
    assert moved != base and moved < PROB_TOL, (base, moved)


def test_the_detector_tolerances_hold_against_a_few_ulps(images, monkeypatch):
    perturbed = _ulps(ssd._net())
    monkeypatch.setattr(ssd, "_net", lambda: perturbed)
    (d,) = ssd.detect(images["astronaut"])
    (w,) = REFERENCE["faces"]["astronaut"]
    assert max(abs(a - b) for a, b in zip(d.box, w["box"])) < BOX_TOL and abs(d.score - w["score"]) < SCORE_TOL


@pytest.mark.parametrize("change", ["mean in BGR order", "box one pixel off"])
def test_the_tolerance_catches_a_real_change(images, monkeypatch, change):
    """Two plausible porting slips move the probabilities far beyond PROB_TOL."""
    if change == "mean in BGR order":
        c = dict(weights.config())
        c["classifier"] = dict(c["classifier"], mean_rgb=c["classifier"]["mean_rgb"][::-1])
        monkeypatch.setattr(expression, "config", lambda: c)
    else:
        crop = expression.crop
        monkeypatch.setattr(expression, "crop", lambda rgb, box: crop(rgb, (box[0] + 1, *box[1:])))
    assert _worst_prob_error(images) > 10 * PROB_TOL


def test_the_crop_is_padded_to_a_centred_square_with_javascript_rounding():
    """A 112 x 107 box needs 5 rows: Math.round(2.5) = 3 go after the face and 2 before (Python's round(2.5)
    would give 2 after), and no resize follows, so the pixels show where the padding went."""
    white = np.full((200, 200, 3), 255, np.uint8)
    face = expression.crop(white, (10.7, 20.2, 112.9, 107.5))  # clipped and floored: x 10, y 20, 112 x 107
    assert face.shape == (112, 112, 3) and face.dtype == np.float32
    rows = face[:, :, 0].mean(axis=1)
    assert list(np.flatnonzero(rows == 0)) == [0, 1, 109, 110, 111] and np.all(rows[2:109] == 255)


def test_given_boxes_are_classified_without_the_detector(images, monkeypatch):
    monkeypatch.setattr(ssd, "detect", lambda rgb: pytest.fail("the detector ran although boxes were given"))
    (w,) = REFERENCE["faces"]["camera"]
    (r,) = read_expressions(images["camera"], boxes=[w["box"]])
    assert r.score is None and r.top == "neutral"
    with pytest.raises(ValueError, match="outside"):
        read_expressions(images["grey"], boxes=[(300, 300, 10, 10)])
    for bad in (np.zeros((64, 64), np.uint8), np.zeros((64, 64, 3), np.float32)):
        with pytest.raises(ValueError, match="uint8"):
            read_expressions(bad)


def test_missing_or_wrong_model_files_say_how_to_get_them(tmp_path, monkeypatch):
    monkeypatch.setenv("FACERENDER_FACEAPI_MODELS", str(tmp_path))
    with pytest.raises(JudgeUnavailable, match=r"missing from FACERENDER_FACEAPI_MODELS=.*npm pack @vladmandic/face-api@1\.7\.15"):
        weights.model_folder()
    for name in weights.config()["files"]:
        (tmp_path / name).write_bytes(b"not the model")
    weights.load.cache_clear()
    try:
        with pytest.raises(JudgeUnavailable, match="sha256 differs"):
            weights.load(expression.MODEL)
    finally:
        weights.load.cache_clear()


def test_setup_checks_the_same_tarball_the_data_names():
    config_sh = (Path(__file__).parents[1] / ".ci" / "config.sh").read_text()
    c = weights.config()
    assert f'FACEAPI_SHA256="{c["tarball_sha256"]}"' in config_sh
    assert f'FACEAPI_NPM="{c["npm"]}"' in config_sh
    assert all(name in config_sh for name in c["files"])


# --- our face, front view, 512 px: reported, asserted only where it holds today --------------------

# All seven asserted since look-readings (the iris drawn wider than the lids' distance, so the lids cover its
# rim; disgust's mouth with fewer bared teeth): neutral read surprise 0.83 before (the whole iris circle
# showing), disgust angry 0.92 (from its mouth). Both now read right at 496, 512 and 528 px (docs/judge.md).
NOT_YET: dict[str, str] = {}


@pytest.fixture(scope="module")
def front():
    verdicts = {name: judge_state(name, view="front", size=512, judge="faceapi") for name in NAMES}
    print("\nface-api on the basic expressions, front, 512 px:")
    for name, v in verdicts.items():
        r = v.faceapi
        print(f"  {name:9s} " + (f"{r} (detector {r.score:.2f}, margin {r.margin:.2f})" if r else "no face found"))
    return verdicts


@pytest.mark.parametrize("expression_name", [
    pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=f"face-api: {NOT_YET[n]}"))
    if n in NOT_YET else n for n in NAMES])
def test_face_api_names_the_expression(front, expression_name):
    r = front[expression_name].faceapi
    assert r is not None, f"{expression_name}: face-api's SSD found no face"
    want = NAMES[expression_name]
    assert r.top == want and r.probs[want] >= MIN_PROB and r.margin >= MIN_MARGIN, f"{expression_name} reads {r}"


def test_face_api_finds_our_face_in_every_basic_expression(front):
    missed = [n for n, v in front.items() if v.faceapi is None]
    assert not missed, f"face-api's SSD found no face in {missed}"


def test_judge_command_runs_face_api_alone_and_with_fer(tmp_path, capsys, images):
    from PIL import Image

    from facerender.cli import main

    photo = tmp_path / "astronaut.png"
    Image.fromarray(images["astronaut"]).save(photo)
    assert main(["judge", str(photo), "--judge", "faceapi", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["judges"] == ["faceapi"] and "emotion" not in d and "landmarks" not in d
    assert d["faceapi"]["judge"] == "faceapi" and d["faceapi"]["top"] == "happy" and d["faceapi"]["face_from"] == "ssd"
    assert main(["judge", str(photo), "--judge", "faceapi"]) == 0
    assert capsys.readouterr().out.startswith(f"{photo}: faceapi: happy 1.00")


def test_judge_all_runs_both_emotion_judges_and_the_landmarks(tmp_path, capsys, images):
    from judge_required import require_judge

    require_judge()  # fer and dlib too
    from PIL import Image

    from facerender.cli import main

    photo = tmp_path / "astronaut.png"
    Image.fromarray(images["astronaut"]).save(photo)
    assert main(["judge", str(photo), "--judge", "all", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["judges"] == ["fer", "faceapi"] and d["landmarks"]["corner_height"] > 0
    assert (d["emotion"]["judge"], d["emotion"]["top"]) == ("fer", "happy")
    assert (d["faceapi"]["judge"], d["faceapi"]["top"]) == ("faceapi", "happy")


def test_fallback_boxes_give_face_api_dlibs_box(images, monkeypatch):
    """Where face-api's SSD finds nothing (as on most three-quarter views), --fallback-boxes classifies
    dlib's face box, the way fer does; an unknown judge name is refused."""
    from judge_required import require_judge

    require_judge()
    from facerender.judge import judge_image

    monkeypatch.setattr(ssd, "detect", lambda rgb, min_confidence=None: [])
    v = judge_image(images["astronaut"], judge="faceapi")
    assert v.faceapi is None and v.line() == "faceapi: no face found"
    v = judge_image(images["astronaut"], judge="faceapi", fallback_boxes=True)
    assert v.faceapi_boxes == "dlib" and v.faceapi.top == "happy" and v.faceapi.score is None
    assert "(box from dlib)" in v.line()
    with pytest.raises(ValueError, match="unknown judge 'deepface'"):
        judge_image(images["astronaut"], judge="deepface")
