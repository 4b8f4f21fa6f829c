"""``facerender render`` and ``facerender sheet``: the done-when case, errors with exit codes, help, sheets."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from facerender.cli import main
from facerender.commands._state import DOMAIN_CHOICES, ON_RANGE_CHOICES, StateInputError, parse_faps

FACERENDER = str(Path(sys.executable).with_name("facerender"))


def read(path):
    with Image.open(path) as im:
        return np.asarray(im)


def run_cli(*args, backend=None):
    env = dict(os.environ)
    env.pop("PYOPENGL_PLATFORM", None)
    return subprocess.run([FACERENDER, *args] + (["--backend", backend] if backend else []), env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def open_mouth(tmp_path_factory):
    d = tmp_path_factory.mktemp("done")
    out = {}
    for backend in ("egl", "osmesa"):
        path = d / f"{backend}.png"
        proc = run_cli("render", "--faps", "open_jaw=600", "-o", str(path), backend=backend)
        assert proc.returncode == 0, proc.stderr
        assert backend in proc.stdout
        out[backend] = path
    return out


def test_done_when_same_bytes_on_egl_and_osmesa(open_mouth):
    assert open_mouth["egl"].read_bytes() == open_mouth["osmesa"].read_bytes()
    img = read(open_mouth["egl"])
    assert img.shape == (512, 512, 3) and img.dtype == np.uint8


def test_done_when_the_mouth_is_open(open_mouth, tmp_path):
    assert main(["render", "neutral", "-o", str(tmp_path / "n.png")]) == 0
    neutral, opened = read(tmp_path / "n.png").astype(int), read(open_mouth["egl"]).astype(int)
    changed = np.abs(neutral - opened).max(axis=-1) > 8  # visible change, not a 1-level edge flicker
    rows = np.flatnonzero(changed.any(axis=1))
    assert changed.sum() > 2000, "open_jaw=600 barely changed the picture"
    assert rows.min() > 512 * 0.45, "pixels above the mouth changed"
    # an open mouth shows a dark opening where the neutral face has lips/skin
    dark_new = (opened.sum(axis=-1) < 200) & (neutral.sum(axis=-1) >= 200)
    assert dark_new.sum() > 300


def test_help_has_an_example_on_every_command():
    for cmd in ("render", "sheet"):
        proc = run_cli(cmd, "--help")
        assert proc.returncode == 0 and "Examples:" in proc.stdout and "facerender " + cmd in proc.stdout


@pytest.mark.parametrize("args, message", [
    (["joyy"], "did you mean joy"),
    (["joy", "--view", "frontal"], "did you mean front"),
    (["joy", "--size", "100000"], "outside 16..2048"),
    (["joy", "--size", "huge"], "not a number of pixels"),
    (["joy", "--background", "#12"], "#rrggbb"),
    (["--faps", "open_jw=600"], "did you mean open_jaw"),
    (["--faps", "open_jaw=6x0"], "not an integer"),
    (["--faps", "open_jaw=-50"], "open_jaw"),
    ([], "give an expression"),
])
def test_bad_input_is_one_clear_line_and_exit_1(tmp_path, capsys, args, message):
    out = tmp_path / "x.png"
    assert main(["render", *args, "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_unwritable_path_fails_before_rendering(tmp_path, capsys):
    assert main(["render", "joy", "-o", str(tmp_path / "no" / "x.png")]) == 1
    assert "does not exist" in capsys.readouterr().err
    assert main(["render", "joy", "-o", str(tmp_path / "x.jpeg")]) == 1
    assert ".png" in capsys.readouterr().err


def test_unknown_backend_is_a_usage_error(tmp_path):
    assert main(["render", "joy", "--backend", "vulkan", "-o", str(tmp_path / "x.png")]) == 2


def test_render_options_reach_the_picture(tmp_path):
    out = tmp_path / "t.png"
    assert main(["render", "joy", "--size", "96x64", "--view", "profile-left", "--background", "transparent",
                 "-o", str(out)]) == 0
    img = read(out)
    assert img.shape == (64, 96, 4) and img[0, 0, 3] == 0 and img[..., 3].max() == 255


def test_faps_on_top_of_an_expression(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert main(["render", "joy", "--size", "64", "-o", str(a)]) == 0
    assert main(["render", "joy", "--faps", "open_jaw=800", "--size", "64", "-o", str(b)]) == 0
    assert not np.array_equal(read(a), read(b))


def test_sheet_with_labels_and_columns(tmp_path):
    out, bare = tmp_path / "s.png", tmp_path / "bare.png"
    assert main(["sheet", "joy", "sadness", "surprise", "--cols", "2", "--size", "64", "-o", str(out)]) == 0
    assert main(["sheet", "joy", "sadness", "surprise", "--cols", "2", "--size", "64", "--no-labels",
                 "-o", str(bare)]) == 0
    s, b = read(out), read(bare)
    assert s.shape[1] == b.shape[1] == 2 * 64 + 3 * 8
    assert s.shape[0] > b.shape[0] == 2 * 64 + 3 * 8


def test_sheet_errors(tmp_path, capsys):
    assert main(["sheet", "joy", "nosuchface", "-o", str(tmp_path / "s.png")]) == 1
    assert "nosuchface" in capsys.readouterr().err
    assert main(["sheet", "-o", str(tmp_path / "s.png")]) == 2
    assert not (tmp_path / "s.png").exists()


def test_parse_faps_names_numbers_and_errors():
    assert parse_faps("open_jaw=400, 12=120") == {3: 400, 12: 120}
    for text, message in [("open_jaw", "not name=value"), ("open_jaw=1,,x=2", "item 2 is empty"),
                          ("open_jaw=1,3=2", "given twice"), ("1=5", "high-level"), ("99=1", "unknown FAP number")]:
        with pytest.raises(StateInputError, match=message):
            parse_faps(text)


def test_state_option_choices_match_the_language():
    from facerender.language import DOMAINS, ON_RANGE

    assert DOMAIN_CHOICES == DOMAINS and ON_RANGE_CHOICES == ON_RANGE
