"""The studio's session (library, the one file it writes, timeline streams) and its click-to-region map.

No server and no GL context: these are the pure parts behind the API.
"""
from __future__ import annotations

import io

import numpy as np
import pytest

from facerender import animate
from facerender.errors import FacerenderError
from facerender.language import LanguageError, MAX_LENGTH, evaluate
from facerender.library import default_library
from facerender.studio import regions
from facerender.studio.session import (Session, StudioError, encode_preview, preview_quality, stream,
                                      view_args)


def test_a_defined_word_is_saved_to_the_library_file_and_loads_as_library_does(tmp_path):
    path = tmp_path / "mine.fr"
    path.write_text("# kept as it was\nfirst = 0.5 * joy\n", encoding="utf-8")
    s = Session(path)
    out = s.define("grin2(w=1) =\n    w * smile[mouth]", "a mouth-only smile")
    assert out == {"name": "grin2", "saved_to": str(path)}
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# kept as it was\nfirst = 0.5 * joy\n")  # appended, nothing rewritten
    lib = default_library().load(path)  # exactly what --library FILE does
    assert lib.describe("grin2") == "a mouth-only smile"
    assert evaluate("grin2(2)", library=lib) == evaluate("2 * smile[mouth]")
    assert s.evaluate("grin2(2) & first") == evaluate("grin2(2) & first", library=lib)


def test_the_library_file_is_created_on_the_first_word(tmp_path):
    path = tmp_path / "new.fr"
    s = Session(path)
    assert not path.exists()
    s.define("wide = 2 * smile")
    assert default_library().load(path).lookup("wide") is not None


def test_a_bad_definition_writes_nothing_and_says_where(tmp_path):
    path = tmp_path / "mine.fr"
    s = Session(path)
    with pytest.raises(LanguageError) as err:
        s.define("oops = 2 * smle")
    assert "smle" in str(err.value) and "did you mean smile" in str(err.value) and "^" in str(err.value)
    with pytest.raises(LanguageError, match="recursive"):
        s.define("loop(E) = loop(E)")
    with pytest.raises(LanguageError, match="already defined"):
        s.define("smile = joy")
    with pytest.raises(StudioError, match="exactly one"):
        s.define("a = joy\nb = smile")
    with pytest.raises(StudioError, match="one line"):
        s.define("c = joy", "two\nlines")
    with pytest.raises(StudioError, match="limit"):
        s.define("d = " + "joy + " * MAX_LENGTH)
    assert not path.exists()


def test_without_a_library_file_words_live_in_the_session_only(tmp_path):
    s = Session(None)
    assert s.define("wide = 2 * smile") == {"name": "wide", "saved_to": None}
    assert s.evaluate("wide") == evaluate("2 * smile")
    assert list(tmp_path.iterdir()) == []


def test_a_library_file_the_studio_could_not_write_or_read_is_refused_at_start(tmp_path):
    with pytest.raises(StudioError, match=".fr"):
        Session(tmp_path / "x.csv")
    with pytest.raises(StudioError, match="does not exist"):
        Session(tmp_path / "no" / "such.fr")
    bad = tmp_path / "bad.fr"
    bad.write_text("oops = smle\n", encoding="utf-8")
    with pytest.raises(LanguageError, match="bad.fr"):
        Session(bad)


def test_entries_list_the_library_with_what_a_click_inserts():
    entries = {e["name"]: e for e in Session().entries()}
    assert entries["joy"]["kind"] == "basic" and entries["joy"]["insert"] == "joy"
    assert entries["viseme_aa"]["kind"] == "viseme"
    assert entries["asym"]["insert"] == "asym(E)" and entries["asym"]["signature"] == "asym(E, w=2)"
    assert {e["kind"] for e in entries.values()} >= {"basic", "viseme", "words"}


def test_sentences_are_checked_with_the_clis_domains_and_limits():
    s = Session()
    assert s.evaluate("2 * surprise", "human", "clip") == evaluate("2 * surprise", domain="human", on_range="clip")
    with pytest.raises(StudioError, match="unknown domain"):
        s.evaluate("joy", "alien")
    with pytest.raises(LanguageError, match="limit is 10,000"):
        s.evaluate("joy + " * 2000 + "joy")
    with pytest.raises(LanguageError, match="must be a string"):
        s.evaluate(["joy"])


def test_view_args_use_the_renderers_validators():
    assert view_args({"size": 128, "view": "front", "background": "#ff0000"})["size"] == 128
    for bad in ({"size": 5}, {"view": "top"}, {"background": "plaid"}, {"size": True}):
        with pytest.raises(FacerenderError):
            view_args(bad)


def test_a_preview_is_full_quality_unless_the_page_asks_for_a_draft():
    from facerender.face import lod

    assert preview_quality({}) == ("full", {"detail": "full"})
    assert preview_quality({"detail": "auto"}) == ("full", {"detail": "auto"})
    quality, how = preview_quality({"quality": "draft", "detail": "full"})  # a draft is the draft, whatever else
    assert quality == "draft" and how == {"detail": lod.level_names()[0], "msaa": 0}
    for bad in ({"quality": "best"}, {"quality": None}, {"detail": 3}, {"detail": "ultra"}):
        with pytest.raises(FacerenderError, match="quality|detail"):
            preview_quality(bad)


def test_a_full_preview_is_the_clis_png_file_and_a_draft_a_jpeg(tmp_path):
    from PIL import Image

    from facerender.imagefile import write_png

    rng = np.random.default_rng(7)
    rgb = np.zeros((48, 64, 3), np.uint8)
    rgb[8:40, 10:50] = rng.integers(90, 110, (32, 40, 3))  # a noisy patch on black
    rgb[:, :5] = 255
    rgba = np.dstack([rgb, np.where(rgb[..., 0] > 0, 255, 0).astype(np.uint8)])
    for image in (rgb, rgba):
        data, media = encode_preview(image, "full")
        assert media == "image/png" and data == write_png(tmp_path / "cli.png", image).read_bytes()
    data, media = encode_preview(rgb, "draft")
    assert media == "image/jpeg" and data[:3] == b"\xff\xd8\xff"
    back = np.asarray(Image.open(io.BytesIO(data)).convert("RGB")).astype(int)
    assert np.abs(back - rgb).mean() < 4  # JPEG at quality 90: close, not equal
    data, media = encode_preview(rgba, "draft")  # a transparent background keeps its alpha: PNG
    assert media == "image/png" and np.array_equal(np.asarray(Image.open(io.BytesIO(data))), rgba)


def test_the_timeline_is_the_clis_envelope_and_keyframes():
    s = Session()
    values, fps = stream(s, {"mode": "envelope", "sentence": "joy", "onset": 0.2, "hold": 0.4, "offset": 0.2,
                             "fps": 10})
    assert fps == 10
    np.testing.assert_array_equal(values, animate.envelope(evaluate("joy"), 0.2, 0.4, 0.2, fps=10))
    values, _ = stream(s, {"mode": "keyframes", "fps": 5, "easing": "linear",
                           "keyframes": [{"time": 0, "sentence": "neutral"}, {"time": 1, "sentence": "2 * smile"}]})
    np.testing.assert_array_equal(values, animate.keyframes([0, 1], [evaluate("neutral"), evaluate("2 * smile")],
                                                            fps=5, easing="linear"))
    with pytest.raises(StudioError, match="limit is 3000"):
        stream(s, {"mode": "envelope", "sentence": "joy", "onset": 100, "hold": 100, "offset": 100, "fps": 25})
    with pytest.raises(StudioError, match="keyframe 2"):
        stream(s, {"mode": "keyframes", "keyframes": [{"time": 0, "sentence": "joy"}, {"time": 1, "sentence": "jyo"}]})
    with pytest.raises(StudioError, match="fps"):
        stream(s, {"mode": "envelope", "sentence": "joy", "fps": 500})


def test_a_stream_sentence_plays_in_the_timeline_and_is_an_error_as_a_state():
    from facerender import streams
    from facerender.streams.align import resample

    s = Session()
    sentence = "keys(0: neutral, 0.4: joy) ; envelope(anger, onset=0.2, hold=0.2, offset=0.2)"
    values, fps = stream(s, {"mode": "stream", "sentence": sentence, "fps": 10})
    want = resample(streams.evaluate(sentence, fps=10), 10)
    assert fps == 10 and np.array_equal(values, want.values)
    with pytest.raises(LanguageError, match="play it in the timeline") as err:
        s.evaluate(sentence)
    assert "^" in str(err.value)
    with pytest.raises(StudioError, match="not a stream"):
        stream(s, {"mode": "stream", "sentence": "joy"})
    with pytest.raises(StudioError, match="velocity"):
        stream(s, {"mode": "stream", "sentence": "d(envelope(joy))"})


def test_an_animation_too_big_for_memory_is_refused_before_rendering():
    from facerender.studio.session import animation_job

    values = np.zeros((3000, 66), dtype=np.int64)
    with pytest.raises(StudioError, match="MiB"):
        animation_job(values, 25.0, "gif", {"size": 1024, "view": "front", "background": "white"})
    animation_job(values[:10], 25.0, "gif", {"size": 1024, "view": "front", "background": "white"})  # fine
    with pytest.raises(StudioError, match="even"):
        animation_job(values[:10], 25.0, "mp4", {"size": 101, "view": "front", "background": "white"})


def test_click_points_project_where_pyrenders_camera_puts_them():
    """The feature points' pixels agree with pyrender's own projection matrix for the framed camera."""
    import pyrender

    from facerender.render import frame_camera, framing_vertices, get_view, presets

    model = regions._model()
    cam = presets()["camera"]
    w, h = 200, 200
    yfov = float(np.radians(cam["yfov_deg"]))
    pose, znear, zfar = frame_camera(framing_vertices(model, np.asarray(model.vertices)), get_view("front"), yfov,
                                     w / h, float(cam["margin"]))
    proj = pyrender.PerspectiveCamera(yfov=yfov, aspectRatio=w / h, znear=znear, zfar=zfar).get_projection_matrix(w, h)
    points = regions.click_points("front", w, h)
    assert len(points) > 20
    for p in points:
        world = np.append(model.vertices[model.feature_points[p["fp"]]], 1.0)
        clip = proj @ np.linalg.inv(pose) @ world
        x = (clip[0] / clip[3] + 1) / 2 * w
        y = (1 - clip[1] / clip[3]) / 2 * h
        assert abs(x - p["x"]) < 0.1 and abs(y - p["y"]) < 0.1, p


def test_a_click_picks_the_region_of_the_nearest_feature_point():
    pts = regions.click_points("front", 256, 256)
    by = {}
    for p in pts:
        by.setdefault(p["region"], []).append(p)
    assert {"mouth", "eyes", "brows", "cheeks", "nose"} <= set(by)
    mean_y = {r: np.mean([p["y"] for p in ps]) for r, ps in by.items()}
    assert mean_y["brows"] < mean_y["eyes"] < mean_y["nose"] < mean_y["mouth"]  # top to bottom on the picture
    chin = next(p for p in pts if p["fp"] == "2.1")
    assert regions.region_at("front", 256, 256, chin["x"], chin["y"] - 1) == "mouth"
    assert regions.region_at("front", 256, 256, 2, 2) is None  # the corner of the picture is no region
    # a profile shows one side only: fewer points, none from the hidden side's eye
    assert len(regions.click_points("profile-left", 256, 256)) < len(pts)


def test_the_page_is_package_data_so_an_installed_studio_serves_it():
    import fnmatch
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    setup = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert "facerender.studio" in setup["packages"]
    globs = setup["package-data"]["facerender.studio"]
    static = root / "facerender" / "studio" / "static"
    files = [p.relative_to(static.parent).as_posix() for p in static.rglob("*") if p.is_file()]
    assert {"static/index.html", "static/studio.js", "static/api.js", "static/sentence.js"} <= set(files)
    for f in files:
        assert any(fnmatch.fnmatch(f, g) for g in globs), f


def test_the_host_check_reads_ipv4_ipv6_and_names():
    pytest.importorskip("starlette")
    from facerender.studio.app import host_name

    assert host_name("127.0.0.1:8765") == "127.0.0.1"
    assert host_name("[::1]:8765") == "::1" and host_name("[::1]") == "::1"
    assert host_name("LocalHost") == "localhost"
    assert host_name("attacker.example:80") == "attacker.example"
    assert host_name("[::1") == ""
