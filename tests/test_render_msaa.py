"""The renderer's multisample count: 4 (pyrender's, every CLI picture) by default, 0 for a draft.

A small synthetic ball in its own Renderer; the alpha channel of a transparent render shows the sample
count directly: a pixel on the silhouette is covered by 0..n of its n samples, so its alpha takes only the
values k/n (no multisampling: 0 or 255).
"""
import hashlib
import importlib

import numpy as np
import pytest
import trimesh

from facerender import faps

import fap_values  # tests/fap_values.py

R = importlib.import_module("facerender.render")


class Ball:
    def __init__(self):
        m = trimesh.creation.icosphere(3)
        self.vertices = m.vertices * 0.09
        self.faces = m.faces.astype(np.int64)
        self.vertex_colors = np.tile(np.array([224, 172, 150, 255], np.uint8), (len(self.vertices), 1))


def squash(model, values):
    v = model.vertices.copy()
    v[:, 1] *= 1 - values[faps.index("open_jaw")] * 1e-4
    return v


@pytest.fixture(scope="module")
def ball():
    r = R.Renderer(model=Ball(), deform_fn=squash)
    yield r
    r.close()


def state(jaw=0):
    return fap_values.state(np.int64, open_jaw=jaw)


def digest(a):
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def edge_alphas(rgba):
    a = rgba[..., 3]
    return set(np.unique(a[(a > 0) & (a < 255)]).tolist())


def test_the_sample_count_is_what_the_silhouette_shows(ball):
    for n in ball.sample_counts:
        edges = edge_alphas(ball.render(state(), size=96, background="transparent", msaa=n))
        if n == 0:
            assert edges == set()  # hard edges
            continue
        allowed = {round(255 * k / n) + d for k in range(1, n) for d in (-1, 0, 1)}  # k of n samples covered
        assert edges and edges <= allowed, (n, edges)
    default = ball.render(state(), size=96, background="transparent")
    assert digest(default) == digest(ball.render(state(), size=96, background="transparent", msaa=4))


def test_the_default_picture_is_unchanged_by_draft_frames_in_between(ball):
    first = ball.render(state(300), size=96)
    draft = ball.render(state(300), size=96, msaa=0)
    assert not np.array_equal(first, draft)
    assert np.abs(first.astype(int) - draft.astype(int)).mean() < 2  # the same picture but its edges
    ball.render(state(600), size=(80, 64), msaa=0)
    ball.render(state(300), size=96, msaa=ball.sample_counts[-1])
    assert digest(ball.render(state(300), size=96)) == digest(first)
    assert digest(ball.render(state(300), size=96, msaa=0)) == digest(draft)


def test_a_renderer_made_for_drafts_draws_them_by_default_and_says_so(ball):
    r = R.Renderer(model=Ball(), deform_fn=squash, msaa=0)
    try:
        assert r.msaa == 0 and ball.msaa == R.MSAA_SAMPLES == 4
        assert digest(r.render(state(300), size=96)) == digest(ball.render(state(300), size=96, msaa=0))
        assert digest(r.render(state(300), size=96, msaa=4)) == digest(ball.render(state(300), size=96))
        assert "0x MSAA" in r.signature()["framebuffer"]
        assert ball.signature()["framebuffer"] == "offscreen FBO, 4x MSAA, RGBA8 + DEPTH24"
    finally:
        r.close()


@pytest.mark.parametrize("msaa", [3, -1, 64, True, 4.0, "4"])
def test_a_sample_count_the_context_cannot_draw_is_refused(ball, msaa):
    with pytest.raises(R.RenderError, match=r"msaa must be one of 0, (\d+, )*4\b.* not "):
        ball.render(state(), size=32, msaa=msaa)


def test_a_count_the_driver_would_round_up_is_refused_not_silently_changed(ball):
    """llvmpipe draws 4 samples for any count 1..4: asking for 2 must not silently give 4."""
    for n in (1, 2, 8):
        if n not in ball.sample_counts:
            with pytest.raises(R.RenderError, match=f"not {n}$"):
                ball.render(state(), size=32, msaa=n)


def test_a_renderer_asked_for_a_bad_sample_count_releases_its_context():
    live = len(R._LIVE)
    with pytest.raises(R.RenderError, match="msaa"):
        R.Renderer(model=Ball(), deform_fn=squash, msaa=3)
    assert len(R._LIVE) == live
