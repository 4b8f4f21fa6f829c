"""Do our expressions read as their names to judges that have never seen our face?

fer's emotion classifier (trained on FER-2013 photographs) must name neutral and the six basic
expressions of the library right in the front view at 512 px, each with a top probability >= 0.4 and
>= 0.1 above the runner-up; dlib's 68-point landmarks must see the smile's corners rise, sadness's fall,
surprise's brows rise and jaw open, and a blink close the eyes. One render per expression (module-scoped).
The judges themselves are checked on real photographs in test_judge.py.
"""
import pytest

from judge_required import MIN_MARGIN, MIN_PROB, NAMES, require_judge

require_judge()

from facerender.judge import judge_state  # noqa: E402

SIZE = 512


@pytest.fixture(scope="module")
def front():
    return {name: judge_state(name, view="front", size=SIZE) for name in (*NAMES, "smile", "blink")}


@pytest.mark.parametrize("expression", list(NAMES))
def test_the_emotion_judge_names_the_expression(front, expression):
    e = front[expression].emotion
    assert e is not None, f"{expression}: fer's face cascade found no face"
    want = NAMES[expression]
    assert e.top == want, f"{expression} reads as {e}"
    assert e.probs[want] >= MIN_PROB, f"{expression}: {want} only {e.probs[want]:.2f} ({e})"
    assert e.margin >= MIN_MARGIN, f"{expression}: runner-up too close ({e})"


def _marks(front, name):
    m = front[name].landmarks
    assert m is not None, f"{name}: dlib found no face"
    return m


def test_the_smile_raises_the_mouth_corners(front):
    neutral, smile, joy = (_marks(front, n).corner_height for n in ("neutral", "smile", "joy"))
    assert smile > neutral + 0.03 and joy > neutral + 0.03, (neutral, smile, joy)


def test_sadness_lowers_the_mouth_corners(front):
    neutral, sad = _marks(front, "neutral").corner_height, _marks(front, "sadness").corner_height
    assert sad < neutral - 0.02, (neutral, sad)


def test_surprise_raises_the_brows_and_opens_the_jaw(front):
    n, s = _marks(front, "neutral"), _marks(front, "surprise")
    assert s.brow_height > n.brow_height + 0.08, (n.brow_height, s.brow_height)
    assert s.mouth_opening > n.mouth_opening + 0.1, (n.mouth_opening, s.mouth_opening)
    assert s.jaw_drop > n.jaw_drop + 0.1, (n.jaw_drop, s.jaw_drop)


def test_a_blink_closes_the_eyes(front):
    n, b = _marks(front, "neutral").eye_aperture, _marks(front, "blink").eye_aperture
    assert b < 0.5 * n, (n, b)
