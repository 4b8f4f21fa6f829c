"""Shared by the judge tests: skip when the judge packages are missing, except on CI (CI=true), where a
missing judge is a broken install and must fail; and the one rule by which a judge names an expression."""
import os

import pytest

from facerender.judge import missing
from facerender.judge.deps import INSTALL


# The label each judge (under fer's names) must give each basic expression, and the bar for it.
NAMES = {"neutral": "neutral", "joy": "happy", "sadness": "sad", "anger": "angry", "fear": "fear",
         "disgust": "disgust", "surprise": "surprise"}
MIN_PROB, MIN_MARGIN = 0.4, 0.1


def skip_or_fail(message: str) -> None:
    """Skip here; fail on CI, where a missing judge is a broken install."""
    if os.environ.get("CI") == "true":
        pytest.fail(message + " -- CI must install them")
    pytest.skip(message)


def require_judge() -> None:
    gone = missing()
    if gone:
        skip_or_fail(f"judge packages missing: {', '.join(gone)} (install: {INSTALL})")


def require_faceapi() -> None:
    """face-api's model files (not packages: .ci/setup fetches them), with the same skip/fail rule."""
    from facerender.judge import JudgeUnavailable
    from facerender.judge.faceapi.weights import model_folder

    try:
        model_folder()
    except JudgeUnavailable as exc:
        skip_or_fail(str(exc))
