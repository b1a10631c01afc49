"""Moving objects through the public API: a scene file whose floor rises and falls under the held
hand (stepped, through `rcube.Session` and `rcube run`), an application moving a driven plate at
100 Hz in a live session and over the service, and the updates they refuse."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rcube
from rcube.client import Client
from test_service import serving

# A floor 5 mm below the centre rising to 5 mm above it and back, twice a second (amplitude 10 mm,
# at most 126 mm/s), under a hand the script holds at the centre.
RISING = """
format_version = 1
name = "rising floor"

[[object]]
type = "plane"
name = "floor"
point_mm = [0, 0, -5]
normal = [0, 0, 1]
stiffness_n_per_m = 300
motion = { type = "periodic", amplitude_mm = [0, 0, 10], period_s = 0.5 }
"""

# A plate the application drives, 28 mm below the centre, and a sphere that stays put.
PLATE = """
format_version = 1
name = "driven plate"

[[object]]
type = "box"
name = "plate"
center_mm = [0, 0, -30]
size_mm = [60, 60, 4]
stiffness_n_per_m = 300
damping_n_s_per_m = 1
motion = { type = "driven", max_speed_mm_s = 200 }

[[object]]
type = "sphere"
name = "still"
center_mm = [40, 40, 40]
radius_mm = 5
stiffness_n_per_m = 300
"""


def rcube_cmd(*args):
    exe = shutil.which("rcube") or str(Path(sys.executable).parent / "rcube")
    return subprocess.run([exe, *args], capture_output=True, text=True)


def test_a_rising_floor_pushes_the_held_hand_each_period_and_runs_from_the_cli(tmp_path):
    f = tmp_path / "rising.toml"
    f.write_text(RISING)
    s = rcube.Session(scene=str(f), hand="hold", duration=1.0, rate=2000.0)
    s.run(realtime=False)
    fz = s.force_w[:, 2]
    # The floor is above the centre while sin(4π t) > 1/2, and more than 3 mm above it (where the
    # two 300 N/m springs, the floor's and the hand's arm, hold the hand half way) while
    # sin(4π t) > 0.8: for phases 0.15 to 0.35 of each period. Below it for phases 0.5 to 1.
    phase = (s.t % 0.5) / 0.5
    above = (phase > 0.17) & (phase < 0.33)
    below = (phase > 0.6) & (phase < 0.9)
    assert fz[above & (s.t > 0.3)].min() > 0.1, "the floor pushes the hand up while above it"
    assert np.abs(s.force_w[below]).max() < 1e-6, "no force while the floor is below the hand"
    assert np.all(fz > -1e-9), "a floor only pushes up"
    r = rcube_cmd("run", "--stepped", "--duration", "1", "--scene", str(f), "--hand", "hold", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["max_penetration_mm"] > 1.0
    bad = tmp_path / "fast.toml"
    bad.write_text(RISING.replace("period_s = 0.5", "period_s = 0.01"))
    r = rcube_cmd("run", "--stepped", "--duration", "0.1", "--scene", str(bad), "--json")
    assert r.returncode != 0 and "object 0 (plane): motion" in r.stderr and "at most 2000 mm/s" in r.stderr, r.stderr


def test_an_application_drives_a_plate_in_a_live_session_and_bad_moves_raise_with_their_cause():
    with rcube.Session(hand="hold", rate=1000, duration=30, safety={"max_stall": 0.5, "overrun_fraction": 0.9}).start() as live:
        live.set_scene(PLATE, refuse_nonpassive=False)
        for k in range(100):
            live.move_object("plate", [0.0, 0.0, min(-0.030 + 0.0005 * k, 0.002)])
            time.sleep(0.01)
        time.sleep(0.3)
        st = live.state()
        assert st["force_w"][2] > 0.2, st["force_w"]  # the plate's top 4 mm above the held hand pushes it up
        for args, cause in [
            (("lid", [0, 0, 0]), "bad_scene"),
            (("still", [0, 0, 0]), "bad_scene"),
            (("plate", [np.nan, 0, 0]), "non_finite"),
            (("plate", [3.0, 0, 0]), "absurd"),
        ]:
            with pytest.raises(ValueError) as e:
                live.move_object(*args)
            assert e.value.cause == cause, (args, str(e.value))
        with pytest.raises(ValueError, match="faster than"):
            live.move_object("plate", [0, 0, 0.002], velocity=[1.0, 0, 0])
        assert live.state()["force_w"][2] > 0.2


def test_a_client_moves_a_driven_plate_over_the_service():
    with serving(hand="hold") as (svc, ep, name), Client(name, ep) as c:
        # Passive at the service's 1 kHz (the service refuses a scene that is not).
        c.set_scene(PLATE.replace("stiffness_n_per_m = 300", "stiffness_n_per_m = 150").replace("damping_n_s_per_m = 1\n", ""))
        deadline = time.monotonic() + 5
        while c.view() is None or c.view().get("scene_name") != "driven plate":
            assert time.monotonic() < deadline, "the scene is set"
            time.sleep(0.02)
        for k in range(100):
            c.move_object("plate", [0.0, 0.0, min(-0.030 + 0.0005 * k, 0.002)], velocity=[0.0, 0.0, 0.05 if k < 64 else 0.0])
            time.sleep(0.01)
        time.sleep(0.3)
        assert c.view()["record"]["contacts"] == 1, c.view()["record"]
        before = c.stats()["rejected"]
        c.move_object("lid", [0, 0, 0])
        c.move_object(0, [0, 0, 5.0])
        time.sleep(0.3)
        after = c.stats()["rejected"]
        assert after["bad_scene"] == before["bad_scene"] + 1 and after["absurd"] == before["absurd"] + 1, (before, after)
