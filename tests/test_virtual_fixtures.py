"""Virtual fixtures in the servo loop, from scene files through `rcube.Session` stepped and `rcube run`: a
curve fixture holds the pushed hand to it with its stiffness, and with a release force lets go once
pulled past it and stays off. Short runs; no timing asserts."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

import rcube

K = 300.0          # the fixture's stiffness (N/m)
# A spline in the plane z = 0 (W, from the centre) through the centre: the push hand goes straight
# down from it, so its distance from the curve is −z.
CURVE = """format_version = 1
name = "guide"

[[field]]
type = "fixture_curve"
points_mm = [[-20, -5, 0], [0, 0, 0], [20, -5, 0]]
spline = true
stiffness_n_per_m = 300
damping_n_s_per_m = 0.2
"""
PUSH = "push:depth=0.015,move=0.5,hold=1.0"


def stepped(path, **kw):
    s = rcube.Session(scene=str(path), rate=10_000.0, **kw)
    s.run(realtime=False)
    return s


def test_a_curve_fixture_holds_the_pushed_hand_with_its_stiffness(tmp_path):
    guide = tmp_path / "guide.toml"
    guide.write_text(CURVE)
    s = stepped(guide, hand=PUSH, duration=1.5)
    held = (s.t > 1.0) & (s.t < 1.45)
    z, fz = s.displacement_w[held, 2], s.force_w[held, 2]
    # The hand (300 N/m toward 15 mm down) and the fixture in series: held 7.5 mm down, 2.25 N up.
    np.testing.assert_allclose(fz, -K * z, rtol=0.05, atol=0.02)
    assert abs(z.mean() + 0.0075) < 0.001 and abs(fz.mean() - 2.25) < 0.2
    # Across the curve only: no force along it.
    assert np.abs(s.force_w[held, :2]).max() < 0.05
    # A fixture acts everywhere: passive at 10 kHz (K_max = 2 (b − B)/T = 734 N/m here).
    assert s.summary["passivity"]["passive"] and s.faults == []


def test_a_released_fixture_lets_the_hand_go_and_stays_off(tmp_path):
    guide = tmp_path / "release.toml"
    # R = 1.5 N: the pull grows to R at 5 mm, falls to zero at 10 mm and lets go; the hand's
    # target is 15 mm down, beyond the 2.5 mm capture distance, so it stays off.
    guide.write_text(CURVE + "release_force_n = 1.5\n")
    s = stepped(guide, hand=PUSH, duration=1.5)
    fz, z = s.force_w[:, 2], s.displacement_w[:, 2]
    assert fz.max() <= 1.5 + 0.05 and fz.max() > 1.3
    late = s.t > 1.0
    assert z[late].max() < -0.012 and np.abs(fz[late]).max() < 0.02
    # Once past 10 mm it never pulls again.
    past = np.argmax(z < -0.0101)
    assert past > 0 and np.abs(fz[past:]).max() < 0.02
    r = subprocess.run([shutil.which("rcube") or str(Path(sys.executable).parent / "rcube"), "run", "--stepped",
                        "--scene", str(guide), "--hand", PUSH, "--duration", "0.5", "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["faults"] == [] and summary["passivity"]["passive"]


def test_a_bad_curve_fixture_is_refused_naming_the_field_and_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(CURVE.replace("[0, 0, 0], [20", "[-20, -5, 0], [20"))
    try:
        stepped(bad, duration=0.1)
    except ValueError as e:
        assert "field 0 (fixture_curve): points_mm[1]: points_mm[1] = [-20, -5, 0] is 0 mm from points_mm[0]" in str(e)
    else:
        raise AssertionError("a repeated point was accepted")
