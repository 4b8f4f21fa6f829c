"""glTF export: morph targets reproduce deform() on the translational FAPs, joints and baked poses the rest,
an animation drives them, and the file passes the Khronos validator when it is installed."""
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from facerender import faps
from facerender.cli import cli
from facerender.face.deform import deform
from facerender.face.model import FaceModel
from facerender.interop import gltf, rig as rigmod
from facerender.language import evaluate

from fap_values import state as vec

TOL = 1e-6  # metres, on the translational part (float32 positions of a 0.2 m head: about 1e-8)


@pytest.fixture(scope="module")
def model():
    return FaceModel.default()


@pytest.fixture(scope="module")
def rig(model):
    return rigmod.build_rig(model)


@pytest.fixture(scope="module")
def translational(rig):
    """A random state of every linear FAP, lips held apart (deform's lip contact is not a morph target)."""
    rng = np.random.default_rng(12)
    x = rigmod._vec(rigmod.OPEN_LIPS)
    x[list(rig.linear)] += rng.integers(-150, 151, len(rig.linear))
    return x


ANIMATION = {
    "neutral": vec(),
    "head and eyes": vec(head_yaw=30000, head_pitch=-12000, head_roll=6000, yaw_l_eyeball=25000,
                         pitch_r_eyeball=-15000),
    "jaw sample": vec(open_jaw=600),
    # a surprise-like state with fixed values (the library's surprise is re-tuned over time): jaw and lids
    # between their baked samples, brows and lips on the linear targets
    "surprise": vec(open_jaw=500, close_t_l_eyelid=-450, close_t_r_eyelid=-450, raise_l_i_eyebrow=300,
                    raise_r_i_eyebrow=300, raise_l_m_eyebrow=280, raise_r_m_eyebrow=280, raise_l_o_eyebrow=300,
                    raise_r_o_eyebrow=300, raise_b_midlip=-550, lower_t_midlip=-100),
    "blink half": vec(close_t_l_eyelid=512, close_t_r_eyelid=512),
}


@pytest.fixture(scope="module")
def glb(tmp_path_factory, model, translational):
    frames = np.stack(list(ANIMATION.values()))
    path = tmp_path_factory.mktemp("glb") / "face.glb"
    return gltf.write_glb(path, model, state=translational, animation=frames, fps=25), frames


def test_the_rig_is_derived_from_deform(rig):
    names = {faps.low_level()[i].name for i in rig.linear}
    assert {"raise_l_cornerlip", "lower_t_midlip", "raise_l_i_eyebrow", "stretch_l_nose", "thrust_jaw"} <= names
    baked = {faps.low_level()[b.fap].name for b in rig.baked}
    assert {"close_t_l_eyelid", "close_b_r_eyelid", "dilate_l_pupil", "tongue_roll", "open_jaw"} <= baked
    assert not names & baked
    assert np.allclose(rig.skin_weights.sum(axis=1), 1.0)


def test_morph_weights_reproduce_deform_on_the_translational_part(glb, model, translational):
    path, _ = glb
    posed = gltf.posed_vertices(path)  # re-imported with pygltflib: default weights, joints at rest
    err = np.max(np.linalg.norm(posed - deform(model, translational), axis=1))
    assert err <= TOL, f"{err:.3g} m"
    # ... and the tolerance sees a real change: one FAP unit more on one FAP is far outside it (a brow FAP:
    # a linked lip FAP of this random state may share its unit with an opposite-pulling twin, face/follow.py)
    moved = translational.copy()
    moved[faps.index("raise_l_i_eyebrow")] += 1
    assert np.max(np.linalg.norm(posed - deform(model, moved), axis=1)) > 10 * TOL


def test_the_knees_have_targets_of_their_own(rig, model):
    """Past a knee (face/knees.py) deform hands a lip group's (or a brow's, or a cheek's) excess to a field of its own; the rig
    measures each as a target and splits the weights the same way, so far moves stay exact."""
    from facerender.face.knees import table

    # one target per row of data/face/knees.csv, in its order (the list grows with the knees: the cheek's suck
    # and the squeeze's end since this session's squint and au4 branches)
    knees = [n for n in rig.target_names if n.startswith("knee:")]
    assert knees == [f"knee:{r['name']}" for r in table()]
    assert {"knee:lower_lip_drop", "knee:squeeze_l_end", "knee:cheek_r_suck", "knee:corner_r_down"} <= set(knees)
    far = rigmod._vec(rigmod.OPEN_LIPS)
    for name in ("raise_b_midlip", "raise_b_lip_lm", "raise_b_lip_rm", "raise_b_midlip_o", "raise_b_lip_lm_o",
                 "raise_b_lip_rm_o"):
        far[faps.index(name)] = -2000
    far[faps.index("stretch_l_cornerlip")] = 350
    far[faps.index("stretch_r_cornerlip")] = 300
    far[faps.index("squeeze_l_eyebrow")] = 170  # the brows past theirs
    far[faps.index("squeeze_r_eyebrow")] = -140
    far[faps.index("raise_l_m_eyebrow")] = -220
    far[faps.index("raise_r_o_eyebrow")] = -180
    far[faps.index("raise_l_i_eyebrow")] = -200  # the inner brow past its knee (100)
    err = np.max(np.linalg.norm(rig.pose(far)[0] - deform(model, far), axis=1))
    assert err <= TOL, f"{err:.3g} m"


def test_an_animation_drives_weights_and_joints(glb, model):
    path, frames = glb
    errors = {}
    for k, name in enumerate(ANIMATION):
        errors[name] = np.max(np.linalg.norm(gltf.posed_vertices(path, frame=k) - deform(model, frames[k]), axis=1))
    assert errors["neutral"] <= TOL and errors["head and eyes"] <= TOL  # rigid joints: exact
    assert errors["jaw sample"] <= TOL  # the jaw's corrective poses make it exact at their samples
    assert errors["blink half"] <= TOL  # a lid value at a baked pose
    assert errors["surprise"] <= 2e-5, errors  # between samples (jaw 500, lids -450): piecewise linear


def test_lip_contact_is_the_one_step_the_targets_leave_out(rig, model):
    # deform pushes a lower lip that would pass through the upper one; morph targets cannot (docs/interop.md)
    smile = evaluate("smile").values.astype(float)
    err = np.max(np.linalg.norm(rig.pose(smile)[0] - deform(model, smile), axis=1))
    assert TOL < err < 2e-3


def test_the_file_holds_what_players_need(glb):
    from pygltflib import GLTF2

    path, frames = glb
    g = GLTF2().load_binary(str(path))
    mesh = g.meshes[0]
    assert len(mesh.primitives[0].targets) == len(mesh.weights) == len(mesh.extras["targetNames"])
    assert [n.name for n in g.nodes] == ["face"] + list(rigmod.JOINTS)
    anim = g.animations[0]
    paths = {(g.nodes[c.target.node].name, c.target.path) for c in anim.channels}
    assert ("face", "weights") in paths and ("jaw", "rotation") in paths and ("head", "rotation") in paths
    assert g.accessors[anim.samplers[0].input].count == len(frames)


def _validator():
    """node + the gltf-validator npm package, if installed (FACERENDER_GLTF_VALIDATOR = its node_modules)."""
    node = shutil.which("node")
    if not node:
        return None
    roots = [os.environ.get("FACERENDER_GLTF_VALIDATOR", "")]
    try:
        roots.append(subprocess.run(["npm", "root", "-g"], capture_output=True, text=True, timeout=30).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        pass
    for root in filter(None, roots):
        if (Path(root) / "gltf-validator").is_dir():
            return node, root
    return None


def test_the_khronos_validator_accepts_the_file(glb):
    found = _validator()
    if found is None:
        why = "gltf-validator (npm) not installed; npm install -g gltf-validator or set FACERENDER_GLTF_VALIDATOR"
        if os.environ.get("CI") == "true":  # .ci/setup installs it: a CI without it must not pass silently
            pytest.fail(why)
        pytest.skip(why)
    node, root = found
    script = ("const v=require('gltf-validator');const fs=require('fs');"
              "v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[1])),{maxIssues:0})"
              ".then(r=>console.log(JSON.stringify(r.issues)))")
    out = subprocess.run([node, "-e", script, str(glb[0])], capture_output=True, text=True, timeout=300,
                         env={**os.environ, "NODE_PATH": root})
    issues = json.loads(out.stdout)
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, issues["messages"][:5]


def test_cli_exports_morph_targets_and_animations(tmp_path, model, rig):
    run = CliRunner().invoke
    r = run(cli, ["model", "export", str(tmp_path / "f.glb"), "--morph-targets", "--faps",
                  "raise_l_i_eyebrow=200,stretch_l_cornerlip=100"])
    assert r.exit_code == 0, r.output
    assert f"{len(rig.target_names)} morph targets" in r.output
    want = deform(model, vec(raise_l_i_eyebrow=200, stretch_l_cornerlip=100))
    assert np.max(np.linalg.norm(gltf.posed_vertices(tmp_path / "f.glb") - want, axis=1)) <= TOL
    r = run(cli, ["model", "export", str(tmp_path / "f.obj"), "--morph-targets"])
    assert r.exit_code != 0 and "needs a .glb" in str(r.exception)
    r = run(cli, ["animate", "--faps", "head_yaw=20000", "--onset", "0.04", "--hold", "0", "--offset", "0",
                  "-o", str(tmp_path / "a.glb")])
    assert r.exit_code == 0, r.output
    last = gltf.posed_vertices(tmp_path / "a.glb", frame=1)
    assert np.max(np.linalg.norm(last - deform(model, vec(head_yaw=20000)), axis=1)) <= TOL
