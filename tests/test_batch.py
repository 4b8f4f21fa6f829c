"""``facerender batch``: manifests, designs, records, resuming, bad rows, local processes (64 px, few rows)."""
import json

import numpy as np
import pytest
from PIL import Image

from facerender.batch import BatchError, ManifestError, read_manifest, run_batch, write_manifest
from facerender import faps
from facerender.batch import designs, records
from facerender.cli import main
from facerender.golden import pixel_hash
from facerender.language import evaluate

ROWS = [
    {"name": "joy", "sentence": "joy", "size": "64"},
    {"name": "jaw", "faps": "open_jaw=400,raise_l_cornerlip=120", "size": "64", "background": "black"},
    {"name": "mix", "sentence": "anger + smile", "faps": "open_jaw=200", "view": "three-quarter-left", "size": "64x48"},
    {"name": "clear", "sentence": "0.5 * surprise", "size": "64", "background": "transparent"},
]


def pixels(path):
    with Image.open(path) as im:
        return np.asarray(im)


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    """The four rows rendered once in this process (the reference for the other tests)."""
    d = tmp_path_factory.mktemp("batch")
    m = write_manifest(d / "m.csv", ROWS)
    result = run_batch(m, d / "out", workers=1)
    return m, d / "out", result


def test_rows_render_with_their_records(done):
    from facerender.render import renderer_signature

    m, out, result = done
    assert result.ok and result.written == [r["name"] for r in ROWS]
    recs = [json.loads(line) for line in (out / "batch.jsonl").read_text().splitlines()]
    assert [r["name"] for r in recs] == [r["name"] for r in ROWS]  # compacted in manifest order
    by = {r["name"]: r for r in recs}
    assert pixels(out / "mix.png").shape == (48, 64, 3)
    assert pixels(out / "clear.png").shape == (64, 64, 4)  # transparent: RGBA
    for name in ("joy", "jaw", "mix"):
        assert by[name]["pixel_hash"] == pixel_hash(pixels(out / f"{name}.png"))
    assert by["clear"]["pixel_hash"] == records.image_hash(pixels(out / "clear.png"))
    assert by["joy"]["renderer_signature"] == renderer_signature()
    assert by["mix"]["inputs"]["view"] == "three-quarter-left" and by["mix"]["inputs"]["size"] == [64, 48]
    assert by["joy"]["inputs"]["values"] == {n: int(v) for n, v in zip(faps.names(), evaluate("joy").values) if v}
    # faps on top of the sentence, as on the command line
    assert by["mix"]["inputs"]["values"]["open_jaw"] == 200


def test_the_same_row_gives_the_same_bytes_as_facerender_render(done, tmp_path):
    m, out, _ = done
    png = tmp_path / "joy.png"
    assert main(["render", "joy", "--size", "64", "-o", str(png)]) == 0
    assert np.array_equal(pixels(png), pixels(out / "joy.png"))


def test_the_rgba_hash_covers_the_alpha_plane(done):
    img = pixels(done[1] / "clear.png").copy()
    before = records.image_hash(img)
    img[0, 0, 3] ^= 1
    assert records.image_hash(img) != before


def test_a_rerun_skips_finished_rows_and_redoes_changed_corrupt_or_missing_ones(done, tmp_path):
    import shutil

    m, out, _ = done
    folder = tmp_path / "out"
    shutil.copytree(out, folder)
    again = run_batch(m, folder, workers=1)
    assert again.written == [] and sorted(again.skipped) == sorted(r["name"] for r in ROWS)
    (folder / "jaw.png").unlink()  # missing
    img = pixels(folder / "joy.png").copy()
    img[10, 10] = 0
    Image.fromarray(img).save(folder / "joy.png")  # a readable PNG with other pixels: hash differs
    changed = [dict(r) for r in ROWS]
    changed[2]["view"] = "front"  # new inputs for mix
    m2 = write_manifest(tmp_path / "m2.jsonl", changed)
    third = run_batch(m2, folder, workers=1)
    assert sorted(third.written) == ["jaw", "joy", "mix"] and third.skipped == ["clear"]
    assert np.array_equal(pixels(folder / "joy.png"), pixels(out / "joy.png"))
    assert json.loads((folder / "batch.jsonl").read_text().splitlines()[2])["inputs"]["view"] == "front"
    assert len((folder / "batch.jsonl").read_text().splitlines()) == 4


def test_a_torn_record_line_is_ignored(done, tmp_path):
    import shutil

    folder = tmp_path / "out"
    shutil.copytree(done[1], folder)
    with open(folder / "batch.jsonl", "a") as fh:
        fh.write('{"name": "joy", "pixel_ha')  # a crash mid-line
    assert run_batch(done[0], folder, workers=1).written == []


def test_bad_rows_are_reported_by_line_and_the_rest_renders(tmp_path, capsys):
    m = tmp_path / "m.csv"
    m.write_text("name,sentence,size\n"
                 "a,joy,64\n"
                 "# a comment line\n"
                 "b,jooy,64\n"
                 "c,joy,9999\n"
                 "a,sadness,64\n"
                 "d,\"anger + smile\",64\n")
    rows, errors = read_manifest(m)
    assert [r.name for r in rows] == ["a", "d"]
    assert [e.line for e in errors] == [4, 5, 6]
    assert "jooy" in errors[0].message and "did you mean joy" in errors[0].message
    assert "outside" in errors[1].message and "already used on line 2" in errors[2].message
    assert str(errors[0]).startswith(f"{m}:4: ")
    rc = main(["batch", str(m), "-o", str(tmp_path / "out"), "--no-progress"])
    assert rc == 1
    err = capsys.readouterr().err
    assert f"{m}:4:" in err and f"{m}:5:" in err and f"{m}:6:" in err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["a.png", "batch.jsonl", "d.png"]


def test_strict_renders_nothing_when_a_row_is_bad(tmp_path):
    m = tmp_path / "m.jsonl"
    m.write_text('{"name": "a", "sentence": "joy", "size": 64}\n{"name": "b", "sentence": "joy", "colour": "red"}\n')
    with pytest.raises(BatchError, match=r"m.jsonl:2: unknown column\(s\) 'colour'"):
        run_batch(m, tmp_path / "out", strict=True, workers=1)
    assert not (tmp_path / "out" / "a.png").exists()
    assert main(["batch", str(m), "-o", str(tmp_path / "out"), "--strict", "--no-progress"]) == 1


@pytest.mark.parametrize("text, match", [
    ("name,sentence,colour\na,joy,red\n", r"m.csv:1: unknown column\(s\) 'colour'"),
    ("sentence\njoy\n", r"m.csv:1: no 'name' column"),
    ("", r"m.csv: the manifest is empty"),
])
def test_a_bad_csv_header_is_an_error_naming_file_and_line(tmp_path, text, match):
    m = tmp_path / "m.csv"
    m.write_text(text)
    with pytest.raises(ManifestError, match=match):
        read_manifest(m)


@pytest.mark.parametrize("line, match", [
    ('{"name": "../x", "sentence": "joy"}', "not a plain file name"),
    ('{"name": "x"}', "neither a sentence nor faps"),
    ('{"name": "x", "faps": {"open_jaww": 3}}', "open_jaww"),
    ('{"name": "x", "sentence": "joy", "view": "top"}', "unknown view"),
    ('["x", "joy"]', "JSON object"),
    ('{"name": "x", "sentence": "joy",', "not JSON"),
])
def test_bad_jsonl_rows(tmp_path, line, match):
    m = tmp_path / "m.jsonl"
    m.write_text('{"name": "ok", "sentence": "joy"}\n\n' + line + "\n")
    rows, errors = read_manifest(m)
    assert [r.name for r in rows] == ["ok"] and len(errors) == 1
    assert errors[0].line == 3 and match in errors[0].message


def test_jsonl_faps_as_an_object(tmp_path):
    m = tmp_path / "m.jsonl"
    m.write_text('{"name": "x", "faps": {"open_jaw": 300, "raise_l_cornerlip": 50}}\n')
    (row,), _ = read_manifest(m)
    assert row.inputs()["values"] == {"open_jaw": 300, "raise_l_cornerlip": 50}


def test_an_image_the_batch_did_not_write_is_not_replaced_unless_asked(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(out / "a.png")
    m = write_manifest(tmp_path / "m.csv", [{"name": "a", "sentence": "joy", "size": "64"}])
    result = run_batch(m, out, workers=1)
    assert result.written == [] and "not written by this batch" in result.errors[0].message
    assert pixels(out / "a.png").shape == (8, 8, 3)
    assert run_batch(m, out, workers=1, overwrite=True).written == ["a"]


def test_designs_morph_intensity_grid(tmp_path):
    rows = designs.morph("anger", "smile", designs.parse_range("0:1:0.1"), size=64)
    assert len(rows) == 11 and rows[3]["sentence"] == "anger +[0.3] smile" and rows[3]["name"] == "morph_anger_smile_0.3"
    m = write_manifest(tmp_path / "morph.csv", rows)
    got, errors = read_manifest(m)
    assert not errors
    assert got[-1].values == tuple(evaluate("anger").values) and got[0].values == tuple(evaluate("smile").values)
    series = designs.intensity("anger + smile", [0, 0.5, 2])
    assert [r["sentence"] for r in series] == ["0 * (anger + smile)", "0.5 * (anger + smile)", "2 * (anger + smile)"]
    g = designs.grid(["joy", "fear"], ["front", "profile-left"])
    assert [(r["sentence"], r["view"]) for r in g] == [("joy", "front"), ("joy", "profile-left"),
                                                       ("fear", "front"), ("fear", "profile-left")]
    assert designs.parse_range("0, 0.25 ,1") == [0, 0.25, 1]
    for bad in ("1:0:0.1", "0:1:0", "0:1", "a:b:c", ""):
        with pytest.raises(ManifestError):
            designs.parse_range(bad)
    with pytest.raises(ManifestError, match="0..1"):
        designs.morph("a", "b", [1.5])


def test_generate_cli_writes_a_manifest_that_reads_back(tmp_path, capsys):
    out = tmp_path / "g.jsonl"
    assert main(["batch", "generate", "grid", "joy", "fear", "--views", "front,profile-left", "--size", "64",
                 "-o", str(out)]) == 0
    assert len(read_manifest(out)[0]) == 4
    assert main(["batch", "generate", "grid", "joy", "-o", str(out)]) == 1  # exists: not overwritten
    assert "exists" in capsys.readouterr().err
    assert main(["batch", "generate", "morph", "anger", "nosuchword", "--weights", "0,1", "-o",
                 str(tmp_path / "m.csv")]) == 1
    assert not (tmp_path / "m.csv").exists()
    err = capsys.readouterr().err
    assert err.count("nosuchword'") == 1 and "2 bad row(s)" in err  # one report, not one per row
    assert main(["batch", "generate", "morph", "anger", "nosuchword", "--weights", "0,1", "-o", str(out),
                 "--overwrite"]) == 1
    assert len(read_manifest(out)[0]) == 4  # a bad design leaves the user's manifest as it was
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.jsonl"]  # and no temporary file behind


def test_spawned_processes_give_the_same_bytes_as_this_process(done, tmp_path):
    m, out, _ = done
    result = run_batch(m, tmp_path / "out", workers=2, lp_threads=1, chunk=1)
    assert sorted(result.written) == sorted(r["name"] for r in ROWS)
    for r in ROWS:
        assert (tmp_path / "out" / f"{r['name']}.png").read_bytes() == (out / f"{r['name']}.png").read_bytes()


def test_a_row_that_fails_at_render_time_is_reported_and_the_rest_lands(done, tmp_path):
    import dataclasses

    (good,), _ = read_manifest(write_manifest(tmp_path / "one.csv", [ROWS[0]]))
    broken = dataclasses.replace(good, name="broken", line=7, values=good.values[:65])  # 65 values
    result = run_batch([good, broken], tmp_path / "out", workers=1)
    assert result.written == ["joy"] and [(e.line, "66 numbers" in e.message) for e in result.errors] == [(7, True)]
    with pytest.raises(BatchError, match=r"<rows>:7: row 'broken'"):
        run_batch([broken, good], tmp_path / "strict", workers=1, strict=True)


def test_manifests_use_the_library_coercer_not_the_command_line_layer(tmp_path):
    """batch/manifest.py reads states with facerender._shared.states, the same coercer the CLI re-exports;
    reading a manifest never imports facerender.commands (the library does not depend on its CLI)."""
    import subprocess
    import sys

    from facerender._shared import states
    from facerender.commands import _state

    assert _state.resolve_state is states.resolve_state and _state.parse_faps is states.parse_faps
    m = tmp_path / "m.csv"
    m.write_text("name,sentence,faps\na,joy,open_jaw=100\n", encoding="utf-8")
    code = ("import sys, json; from facerender.batch import read_manifest; rows, bad = read_manifest(sys.argv[1]); "
            "print(json.dumps([len(rows), len(bad), sorted(k for k in sys.modules if k.startswith('facerender.commands'))]))")
    r = subprocess.run([sys.executable, "-c", code, str(m)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == [1, 0, []]


def test_rerender_redoes_every_row_and_the_old_force_spelling_warns(done, tmp_path, capsys):
    import shutil

    m, out, _ = done
    folder = tmp_path / "out"
    shutil.copytree(out, folder)
    assert main(["batch", str(m), "-o", str(folder), "--no-progress", "--workers", "1"]) == 0
    assert "0 written, 4 already done" in capsys.readouterr().out
    assert main(["batch", str(m), "-o", str(folder), "--no-progress", "--workers", "1", "--rerender"]) == 0
    assert "4 written, 0 already done" in capsys.readouterr().out
    assert main(["batch", str(m), "-o", str(folder), "--no-progress", "--workers", "1", "--force"]) == 0
    captured = capsys.readouterr()
    assert "4 written" in captured.out and "--rerender" in captured.err
    for row in ROWS:  # re-rendered rows are the same bytes
        assert np.array_equal(pixels(folder / f"{row['name']}.png"), pixels(out / f"{row['name']}.png"))
