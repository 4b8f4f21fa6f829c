"""Negative and positive controls of the tier-2 comparison, on the real face at 256 px.

Negative: for FAPs of every group, the smallest step we claim to catch must fail the comparison with the
default thresholds. Positive: the same goldens rendered with another llvmpipe CPU feature set
(GALLIUM_OVERRIDE_CPU_CAPS=sse4.1, in a subprocess) must still pass tier 2.

The claimed steps (FAP units, from neutral):
  * 20 for every translational FAP (ENS, ES, IRISD, MNS, MW units) and for head rotations
    (20 units = 2e-4 rad); at 256 px 20 MNS is roughly half a pixel of feature-point travel;
  * 200 for eyeball rotations (0.002 rad);
  * tongue FAPs with the jaw open (open_jaw 1080): 50, and tongue_roll 10000 (0.1 rad).
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from facerender import faps
from facerender import golden as G
from facerender.render import render

ROOT = Path(__file__).resolve().parents[1]
SIZE = 256
OPEN_JAW = 1080

# FAPs spread over every group 2..10 (two or three each, both sides, every unit).
CONTROL_FAPS = (
    "open_jaw", "raise_b_midlip", "stretch_l_cornerlip", "push_t_lip", "depress_chin",  # 2
    "close_t_l_eyelid", "close_b_r_eyelid", "yaw_l_eyeball", "pitch_r_eyeball", "thrust_r_eyeball",
    "dilate_l_pupil",  # 3
    "raise_l_i_eyebrow", "raise_r_o_eyebrow", "squeeze_l_eyebrow",  # 4
    "puff_r_cheek", "lift_l_cheek",  # 5
    "shift_tongue_tip", "raise_tongue", "tongue_roll",  # 6
    "head_pitch", "head_yaw", "head_roll",  # 7
    "lower_t_midlip_o", "raise_r_cornerlip_o", "stretch_l_cornerlip_o",  # 8
    "stretch_r_nose", "raise_nose", "bend_nose",  # 9
    "raise_l_ear", "pull_r_ear",  # 10
)


def claimed_step(name: str) -> int:
    """The smallest step of this FAP that the tier-2 comparison is claimed to catch (see module docstring)."""
    f = faps.get(name)
    if f.group == 6:
        return 10000 if f.kind == "curl" else 50
    if f.unit == "AU" and f.group == 3:
        return 200
    return 20


def base_values(name: str) -> np.ndarray:
    v = np.zeros(faps.N_FAPS, np.int64)
    if faps.get(name).group == 6:
        v[faps.index("open_jaw")] = OPEN_JAW
    return v


@pytest.fixture(scope="module")
def bases():
    return {"closed": render(base_values("open_jaw"), size=SIZE),
            "open": render(base_values("raise_tongue"), size=SIZE)}


def test_controls_cover_every_group():
    assert {faps.get(n).group for n in CONTROL_FAPS} == set(range(2, 11))


@pytest.mark.parametrize("name", CONTROL_FAPS)
def test_smallest_claimed_step_fails_tier2(bases, name):
    v = base_values(name)
    ref = bases["open" if faps.get(name).group == 6 else "closed"]
    v[faps.index(name)] += claimed_step(name)
    result = G.compare(render(v, size=SIZE), ref, tier=2)
    assert not result.passed, (f"{name} +{claimed_step(name)} was not caught: {result.summary()}")


def test_an_identical_render_passes_both_tiers(bases):
    again = render(base_values("open_jaw"), size=SIZE)
    assert G.compare(again, bases["closed"], tier=2).passed
    sig = G.current_signature()
    assert G.compare(again, bases["closed"], actual_signature=sig, expected_signature=sig).tier == 1


CAPS_SCRIPT = r"""
import json, sys
from facerender import golden as G
store = G.GoldenStore(sys.argv[1])
out = {"signature": G.current_signature(), "images": {}}
for name in sys.argv[3:]:
    G.write_png(f"{sys.argv[2]}/{name.replace('/', '__')}.png", G.render_from_inputs(store.load(name).inputs))
print(json.dumps(out["signature"]))
"""


def test_other_cpu_feature_set_still_passes_tier2(tmp_path):
    store = G.GoldenStore(ROOT / G.DEFAULT_ROOT)
    names = [n for n in store.names() if n.startswith("face/")] + ["faps/open_jaw_1080", "figures/fig5"]
    missing = [n for n in names if not store.exists(n)]
    assert not missing, f"goldens missing (run the golden tests with --golden-update): {missing}"
    env = dict(os.environ, GALLIUM_OVERRIDE_CPU_CAPS="sse4.1")
    proc = subprocess.run([sys.executable, "-c", CAPS_SCRIPT, str(store.root), str(tmp_path), *names], env=env,
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    other_sig = json.loads(proc.stdout.strip().splitlines()[-1])
    worst = []
    for name in names:
        gold = store.load(name)
        actual = G.read_png(tmp_path / f"{name.replace('/', '__')}.png")
        result = G.compare(actual, gold.image, actual_signature=other_sig, expected_signature=gold.signature)
        if other_sig != gold.signature:
            assert result.tier == 2  # the signature records the CPU feature set (llvmpipe's vector width)
        assert result.passed, f"{name} under sse4.1: {result.summary()}"
        if not result.exact:
            worst.append((result.ssim_min, result.max_abs_diff, name))
    print("sse4.1 vs default, non-identical goldens (ssim_min, max diff):", sorted(worst)[:5])
