"""facerender studio's HTTP API on a real server (a child process with the real renderer), over plain HTTP.

Compared with the CLI's own output where the issue asks for "exactly the CLI's": PNG, .fap and GLB bytes,
and the caret error text. Skipped when the studio's extra (starlette, uvicorn) is missing, except under
CI=true, where that is a failure.
"""
from __future__ import annotations

import io
import json
import os
import socket
import subprocess
import sys
import threading
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from facerender.language import evaluate

CI = os.environ.get("CI", "").lower() == "true"


def _require(module: str) -> None:
    try:
        __import__(module)
    except ImportError as exc:
        reason = f"facerender studio needs {module} (pip install 'facerender[studio]'): {exc}"
        if CI:
            pytest.fail(reason)
        pytest.skip(reason)


def _cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "facerender", *args], capture_output=True, text=True, cwd=cwd,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])})


@pytest.fixture(scope="module")
def library_file(tmp_path_factory):
    return tmp_path_factory.mktemp("studio-lib") / "words.fr"


@pytest.fixture(scope="module")
def url(library_file):
    _require("starlette")
    _require("uvicorn")
    from facerender.studio.launch import running_studio

    with running_studio("--library", str(library_file)) as u:
        yield u


def post(url: str, path: str, body, *, headers=None, raw: bytes | None = None):
    """(status, content-type, bytes) of a POST."""
    data = raw if raw is not None else json.dumps(body).encode()
    req = urllib.request.Request(url.rstrip("/") + path, data=data, method="POST",
                                 headers=headers or {"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=120) as r:
            return r.status, r.headers.get("Content-Type", ""), r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get("Content-Type", ""), e.read()


def _post_oversized(url: str, n: int) -> int:
    """Status of a POST whose body is ``n`` bytes; the server may answer and close before it is all sent."""
    import http.client
    from urllib.parse import urlparse

    u = urlparse(url)
    conn = http.client.HTTPConnection(u.hostname, u.port, timeout=60)
    body = b'{"sentence": "' + b"x" * n + b'"}'
    conn.putrequest("POST", "/api/eval")
    conn.putheader("Content-Type", "application/json")
    conn.putheader("Content-Length", str(len(body)))
    conn.endheaders()
    try:
        conn.send(body)
    except (BrokenPipeError, ConnectionResetError):
        pass  # refused early, as it should be: the answer is waiting
    try:
        return conn.getresponse().status
    finally:
        conn.close()


def get(url: str, path: str, headers=None):
    req = urllib.request.Request(url.rstrip("/") + path, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def _pixels(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)))


def test_the_page_and_its_scripts_are_served_by_the_package(url):
    status, html = get(url, "/")
    assert status == 200 and b'<script type="module" src="/static/studio.js">' in html
    assert b"http" not in html.replace(b"http-equiv", b"")  # nothing from a CDN or any other host
    for name in ("studio.js", "api.js", "sentence.js", "studio.css"):
        status, body = get(url, f"/static/{name}")
        assert status == 200 and b"http://" not in body and b"https://" not in body, name


def test_eval_gives_the_languages_values(url):
    status, _, body = post(url, "/api/eval", {"sentence": "anger + smile", "domain": "human", "on_range": "clip"})
    assert status == 200
    out = json.loads(body)
    want = evaluate("anger + smile", domain="human", on_range="clip")
    assert out["values"] == [int(v) for v in want.values]
    assert out["nonzero"] == {k: int(v) for k, v in want.to_dict().items()}


def test_a_typo_gets_the_clis_caret_message(url):
    status, _, body = post(url, "/api/eval", {"sentence": "smile + angr"})
    assert status == 422
    err = json.loads(body)["error"]
    cli = _cli("eval", "smile + angr")
    assert cli.returncode == 1
    assert cli.stderr.strip() == f"facerender: error: {err['message']}"
    assert (err["line"], err["column"]) == (1, 9) and "^" in err["message"]


def test_exports_are_the_clis_bytes(url, tmp_path):
    sentence, view, size, bg = "0.5 * surprise", "three-quarter-left", 96, "#203040"
    status, ctype, png = post(url, "/api/export/png", {"sentence": sentence, "view": view, "size": size,
                                                       "background": bg})
    assert status == 200 and ctype == "image/png"
    out = tmp_path / "cli.png"
    r = _cli("render", sentence, "-o", str(out), "--view", view, "--size", str(size), "--background", bg)
    assert r.returncode == 0, r.stderr
    assert png == out.read_bytes()

    status, _, fap = post(url, "/api/timeline/export/fap", {"mode": "envelope", "sentence": "joy", "onset": 0.2,
                                                            "hold": 0.2, "offset": 0.2, "fps": 10})
    r = _cli("animate", "joy", "-o", str(tmp_path / "facerender.fap"), "--onset", "0.2", "--hold", "0.2",
             "--offset", "0.2", "--fps", "10")
    assert r.returncode == 0, r.stderr
    assert status == 200 and fap == (tmp_path / "facerender.fap").read_bytes()

    sentence = "keys(0: neutral, 0.3: joy, 0.6: 0.5 * anger)"  # a stream sentence in the timeline
    status, _, fap = post(url, "/api/timeline/export/fap", {"mode": "stream", "sentence": sentence, "fps": 20})
    r = _cli("animate", sentence, "-o", str(tmp_path / "facerender.fap"), "--fps", "20", "--overwrite")
    assert r.returncode == 0, r.stderr
    assert status == 200 and fap == (tmp_path / "facerender.fap").read_bytes()

    status, ctype, glb = post(url, "/api/export/glb", {"sentence": "{open_jaw: 400, raise_l_cornerlip: 120}"})
    r = _cli("model", "export", str(tmp_path / "x.glb"), "--faps", "open_jaw=400,raise_l_cornerlip=120")
    assert r.returncode == 0, r.stderr
    assert status == 200 and glb == (tmp_path / "x.glb").read_bytes()

    status, _, rig = post(url, "/api/export/glb", {"sentence": "{open_jaw: 400, raise_l_cornerlip: 120}",
                                                   "morph_targets": True})
    r = _cli("model", "export", str(tmp_path / "rig.glb"), "--faps", "open_jaw=400,raise_l_cornerlip=120",
             "--morph-targets")
    assert r.returncode == 0, r.stderr
    assert status == 200 and rig == (tmp_path / "rig.glb").read_bytes() and rig != glb

    status, _, anim = post(url, "/api/timeline/export/glb", {"mode": "envelope", "sentence": "joy", "onset": 0.2,
                                                             "hold": 0.2, "offset": 0.2, "fps": 10})
    r = _cli("animate", "joy", "-o", str(tmp_path / "anim.glb"), "--onset", "0.2", "--hold", "0.2",
             "--offset", "0.2", "--fps", "10")
    assert r.returncode == 0, r.stderr
    assert status == 200 and anim == (tmp_path / "anim.glb").read_bytes()


def _preview(url: str, body: dict):
    """(content type, quality header, values header, bytes) of a preview."""
    req = urllib.request.Request(url + "api/preview", data=json.dumps(body).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=120) as r:
        return (r.headers["Content-Type"], r.headers["X-Facerender-Quality"],
                json.loads(r.headers["X-Facerender-Values"]), r.read())


def test_the_preview_is_the_clis_file_and_carries_its_values(url, tmp_path):
    body = {"sentence": "joy", "size": 96, "client": "t-preview"}
    ctype, quality, values, preview = _preview(url, body)
    assert values == [int(v) for v in evaluate("joy").values]
    assert ctype == "image/png" and quality == "full"
    _, _, export = post(url, "/api/export/png", body)
    assert preview == export  # the picture the page keeps on screen is the export's (and the CLI's) file
    out = tmp_path / "cli.png"
    r = _cli("render", "joy", "-o", str(out), "--size", "96")
    assert r.returncode == 0, r.stderr
    assert preview == out.read_bytes()


def test_a_draft_preview_is_the_draft_renderers_picture_as_jpeg(url):
    """A draft (the page's request while a slider moves) is data/studio.json's draft: the lightest level of
    detail without MSAA, as JPEG; drawn here with the same renderer settings it gives the same bytes."""
    from facerender.render import Renderer
    from facerender.studio import session as ses

    sentence = "{open_jaw: 500} & (smile)"
    values = evaluate(sentence).values
    body = {"sentence": sentence, "size": 128, "client": "t-draft", "quality": "draft"}
    ctype, quality, got_values, draft = _preview(url, body)
    assert ctype == "image/jpeg" and quality == "draft" and got_values == [int(v) for v in values]
    _, how = ses.preview_quality({"quality": "draft"})
    from facerender.face import lod

    assert how == {"detail": lod.level_names()[0], "msaa": 0}  # the lightest level, no multisampling
    r = Renderer()
    try:
        mine = r.render(values, size=128, **how)
        full = r.render(values, size=128)
        transparent = r.render(values, size=128, background="transparent", **how)
    finally:
        r.close()
    assert draft == ses.encode_preview(mine, "draft")[0]
    assert not np.array_equal(mine, full)  # really a draft, not the full picture in JPEG
    assert np.abs(mine.astype(int) - full.astype(int)).mean() < 3  # but the same face
    assert np.abs(_pixels(draft).astype(int) - mine.astype(int)).mean() < 2  # JPEG at quality 90
    ctype, quality, _, png = _preview(url, {**body, "background": "transparent"})
    assert ctype == "image/png" and quality == "draft"  # JPEG has no alpha: a fast PNG
    assert np.array_equal(_pixels(png), transparent)


def test_concurrent_tabs_get_their_own_pictures_uncorrupted(url):
    sentences = ["joy", "anger", "surprise", "{open_jaw: 600}", "asym(smile)", "sadness"]
    expected = {s: _pixels(post(url, "/api/export/png", {"sentence": s, "size": 64})[2]) for s in sentences}
    got, errors = {}, []

    def tab(k: int) -> None:
        for round_ in range(3):
            s = sentences[(k + round_) % len(sentences)]
            status, _, png = post(url, "/api/preview", {"sentence": s, "size": 64, "client": f"tab{k}"})
            if status != 200:
                errors.append((s, status))
                continue
            got.setdefault(s, []).append(_pixels(png))

    threads = [threading.Thread(target=tab, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    assert not errors  # one request at a time per tab: nothing superseded
    assert sum(len(v) for v in got.values()) == 18
    for s, images in got.items():
        for image in images:
            assert np.array_equal(image, expected[s]), s


def test_a_burst_from_one_tab_is_coalesced_to_its_newest_request(url):
    results = []
    # another tab's large picture keeps the render thread busy while the burst arrives
    blocker = threading.Thread(target=post, args=(url, "/api/preview", {"sentence": "joy", "size": 1024,
                                                                        "client": "big"}))
    blocker.start()

    def send(v: int) -> None:
        results.append((v, post(url, "/api/preview", {"sentence": f"{{open_jaw: {v}}}", "size": 64,
                                                      "client": "burst"})[0]))

    threads = [threading.Thread(target=send, args=(10 * k,)) for k in range(12)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    blocker.join(120)
    statuses = [s for _, s in results]
    assert set(statuses) <= {200, 409} and 409 in statuses and 200 in statuses
    status, body = get(url, "/api/stats")
    assert json.loads(body)["superseded"] >= statuses.count(409)


def test_limits_and_what_the_server_refuses(url):
    status, _, body = post(url, "/api/eval", {"sentence": "joy + " * 2000 + "joy"})
    assert status == 422 and "limit is 10,000" in json.loads(body)["error"]["message"]
    assert _post_oversized(url, 2_100_000) == 413
    status, _, _ = post(url, "/api/eval", None, raw=b'{"sentence": "joy"}', headers={"Content-Type": "text/plain"})
    assert status == 415  # a cross-site form cannot send JSON without a preflight this server never grants
    status, _, body = post(url, "/api/preview", {"sentence": "joy", "size": 5000})
    assert status == 422 and "outside 16..2048 px" in json.loads(body)["error"]["message"]
    status, _ = get(url, "/api/meta", headers={"Host": "attacker.example"})
    assert status == 400  # DNS rebinding: only this server's own host names


@pytest.mark.parametrize("path, body", [
    ("/api/eval", {"sentence": 42}),
    ("/api/eval", {"sentence": "joy", "domain": ["human"]}),
    ("/api/eval", {}),
    ("/api/preview", {"sentence": "joy", "size": [1, 2]}),
    ("/api/preview", {"sentence": "joy", "view": {"yaw": 3}}),
    ("/api/preview", {"sentence": "joy", "background": "url(http://x)"}),
    ("/api/preview", {"sentence": "joy", "quality": "best"}),
    ("/api/preview", {"sentence": "joy", "quality": ["draft"]}),
    ("/api/preview", {"sentence": "joy", "detail": "ultra"}),
    ("/api/export/exe", {"sentence": "joy"}),
    ("/api/export/png", {"sentence": "joy", "size": "1e9"}),
    ("/api/define", {"text": ["a = joy"]}),
    ("/api/define", {"text": "a = joy", "description": 7}),
    ("/api/timeline/stream", {"mode": "keyframes", "keyframes": "joy"}),
    ("/api/timeline/stream", {"mode": "keyframes", "keyframes": [1, 2]}),
    ("/api/timeline/stream", {"mode": "envelope", "sentence": "joy", "fps": "fast"}),
    ("/api/timeline/stream", {"mode": "envelope", "sentence": "joy", "onset": float("nan")}),
    ("/api/timeline/export/exe", {"mode": "envelope", "sentence": "joy"}),
    ("/api/eval", [1, 2, 3]),
])
def test_malformed_requests_get_a_message_not_a_traceback(url, path, body):
    status, ctype, out = post(url, path, body)
    assert 400 <= status < 500, (status, out[:300])
    assert ctype.startswith("application/json")
    message = json.loads(out)["error"]["message"]
    assert message and "Traceback" not in message


def test_words_are_saved_only_to_the_library_file(url, library_file, tmp_path):
    elsewhere = tmp_path / "evil.fr"
    status, _, body = post(url, "/api/define", {"text": "studio_grin(w=1) = w * smile[mouth]",
                                                "description": "made in the studio", "path": str(elsewhere)})
    assert status == 200, body
    assert json.loads(body) == {"name": "studio_grin", "saved_to": str(library_file)}
    assert not elsewhere.exists()
    r = _cli("eval", "studio_grin(2)", "--json", "--library", str(library_file))
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == json.loads(_cli("eval", "2 * smile[mouth]", "--json").stdout)
    status, body = get(url, "/api/library")
    entry = [e for e in json.loads(body)["entries"] if e["name"] == "studio_grin"]
    assert entry and entry[0]["kind"] == "user" and entry[0]["description"] == "made in the studio"
    status, _, body = post(url, "/api/define", {"text": "broken = 2 * smle"})
    assert status == 422 and "did you mean smile" in json.loads(body)["error"]["message"]


def test_timeline_animation_export(url):
    from PIL import Image

    body = {"mode": "keyframes", "fps": 10, "size": 48, "easing": "linear",
            "keyframes": [{"time": 0, "sentence": "neutral"}, {"time": 0.3, "sentence": "joy"}]}
    status, ctype, gif = post(url, "/api/timeline/export/gif", body)
    assert status == 200 and ctype == "image/gif"
    im = Image.open(io.BytesIO(gif))
    assert im.n_frames == 4 and im.size == (48, 48)
    status, _, body = post(url, "/api/timeline/stream", body)
    frames = np.array(json.loads(body)["frames"])
    assert frames.shape == (4, 66) and np.array_equal(frames[-1], evaluate("joy").values)


def test_the_command_has_help_with_examples():
    r = _cli("studio", "--help")
    assert r.returncode == 0 and "Examples:" in r.stdout and "--library" in r.stdout and "127.0.0.1" in r.stdout


def test_a_host_other_than_loopback_gets_a_warning():
    _require("uvicorn")
    with socket.socket() as busy:  # keep the port taken, so the command stops right after its warning
        busy.bind(("127.0.0.2", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        r = _cli("studio", "--host", "127.0.0.2", "--port", str(port))
    assert r.returncode == 1
    assert "warning: listening on 127.0.0.2" in r.stderr
    assert f"cannot listen on 127.0.0.2:{port}" in r.stderr
