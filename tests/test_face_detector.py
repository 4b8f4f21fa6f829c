"""An independent judge: OpenCV's stock Haar cascades (trained on photographs, not on our face) must find
the rendered face in the front and profile views, for neutral and for every basic expression.

This catches a face that stops looking like a face to standard tools (proportions, contrast, eyes),
which our own geometric tests cannot see.
"""
import numpy as np
import pytest

cv2 = pytest.importorskip("cv2", reason="opencv-python-headless (the [test] extra) provides the stock cascades")

from facerender.render import render  # noqa: E402

BASIC = ["neutral", "joy", "sadness", "anger", "fear", "disgust", "surprise"]


def cascade(name):
    c = cv2.CascadeClassifier(cv2.data.haarcascades + name)
    assert not c.empty(), name
    return c


def faces(image, name="haarcascade_frontalface_default.xml"):
    gray = cv2.cvtColor(np.ascontiguousarray(image[..., :3]), cv2.COLOR_RGB2GRAY)
    return cascade(name).detectMultiScale(gray, scaleFactor=1.05, minNeighbors=5, minSize=(40, 40))


def state(expr):
    from facerender.language import evaluate

    return evaluate(expr)


@pytest.mark.parametrize("expr", BASIC)
def test_frontal_detector_finds_exactly_one_face(expr):
    image = render(state(expr), size=256, view="front")
    found = faces(image)
    assert len(found) == 1, f"{expr}: the stock frontal-face cascade found {len(found)} faces"
    x, y, w, h = found[0]
    assert w > 256 * 0.35, f"{expr}: detected face box is only {w}px wide"  # the face, not a patch of it


def test_second_frontal_cascade_agrees_on_neutral():
    assert len(faces(render(state("neutral"), size=256), "haarcascade_frontalface_alt2.xml")) == 1


@pytest.mark.parametrize("view", ["profile-left", "profile-right"])
def test_profile_detector_finds_the_profile(view):
    image = render(state("neutral"), size=256, view=view)
    found = faces(image, "haarcascade_profileface.xml")
    if not len(found):  # the stock cascade is trained on one facing direction; mirror for the other
        found = faces(image[:, ::-1], "haarcascade_profileface.xml")
    assert len(found) >= 1, f"{view}: the stock profile cascade found no face"


def test_detector_rejects_a_non_face_render():
    """The judge itself can fail: the back of the head is not a face."""
    from facerender.render import get_renderer
    from facerender.face.model import FaceModel

    m = FaceModel.default()
    v = m.vertices.copy()
    v[:, [0, 2]] *= -1  # turn the head 180 degrees about the vertical axis
    image = get_renderer().render_vertices(v, size=256)
    assert len(faces(image)) == 0
