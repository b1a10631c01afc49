"""Scenes rendered in the servo loop, through `rcube.Session` stepped and `rcube run`: the wall
pushes back with its stiffness and is not passed through, every shipped scene runs with every
hand, the wall gives the hand no energy, bad scene files are clear errors, passivity is checked
and the schedule swaps scenes in. Short runs; no timing asserts."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rcube
from rcube.session import HANDS, SHIPPED_SCENES

WALL_Z, WALL_K = -0.010, 500.0          # the shipped wall: the plane z = -10 mm (W, from the centre), 500 N/m


def rcube_cmd(*args):
    exe = shutil.which("rcube") or str(Path(sys.executable).parent / "rcube")
    return subprocess.run([exe, *args], capture_output=True, text=True)


def stepped(**kw):
    kw.setdefault("rate", 2000.0)
    s = rcube.Session(**kw)
    s.run(realtime=False)
    return s


def test_a_steady_press_on_the_wall_is_k_times_the_penetration():
    s = stepped(scene="wall", hand="push:depth=0.015,move=0.5,hold=1.5", duration=2.0)
    z = s.displacement_w[:, 2]
    held = (s.t > 1.0) & (s.t < 1.9)
    depth = WALL_Z - z[held]
    fz = s.force_w[held, 2]
    assert depth.min() > 1e-3                               # pressing into the wall
    np.testing.assert_allclose(fz, WALL_K * depth, rtol=0.05, atol=0.02)
    # hand (300 N/m, 5 mm beyond the wall) and wall in series: 300·500/800 · 5 mm ≈ 0.94 N
    assert abs(fz.mean() - 0.94) < 0.1
    sm = s.summary
    assert sm["wall_stiffness_n_per_m"] == WALL_K
    assert abs(sm["max_penetration_mm"] - 1e3 * depth.max()) < 0.2
    assert sm["passivity"]["passive"] and sm["passivity"]["margin_n_per_m"] > 0
    assert sm["faults"] == []


def test_a_fast_push_does_not_pass_through_the_wall():
    # The hand target 15 mm beyond the wall in 20 ms, no ramp-in, the force limit raised so
    # that the wall acts with its stiffness: the handle sinks in as far as the arm's momentum
    # takes it against 500 N/m, and the proxy stays on the surface (F = k · depth throughout).
    s = stepped(scene="wall", hand="push:depth=0.025,move=0.02,hold=0.4", duration=0.6, rate=5000.0,
                safety={"ramp_in": 0.0, "max_force": 20.0})
    depth = WALL_Z - s.displacement_w[:, 2]
    assert 0.005 < depth.max() < 0.020
    inside = depth > 1e-3
    np.testing.assert_allclose(s.force_cmd_w[inside, 2], WALL_K * depth[inside], rtol=0.05, atol=0.1)
    assert (s.force_cmd_w[:, 2] >= 0).all()
    # A fast sine under the default 4 N limit: at 3 Hz the arm (0.25 kg on 300 N/m, 5.5 Hz)
    # swings the handle about ±50 mm at up to about 1 m/s, so the limited wall force lets it in
    # deep; the proxy still never goes through: the rendered force is k · depth on every
    # tick inside, and the handle comes back out above the plane every cycle.
    s = stepped(scene="wall", hand="sine:axis=z,amplitude=0.02,freq=3", duration=1.5, rate=5000.0)
    depth = WALL_Z - s.displacement_w[:, 2]
    assert depth.max() > 0.02
    inside = depth > 1e-3
    np.testing.assert_allclose(s.force_cmd_w[inside, 2], WALL_K * depth[inside], rtol=0.05, atol=0.1)
    assert (depth[s.t > 1.0] < 0).any()            # out again
    assert s.summary["max_force_n"] <= 4.0 + 1e-9


@pytest.mark.parametrize("scene", SHIPPED_SCENES)
def test_every_shipped_scene_runs_with_every_hand(scene):
    for hand in HANDS:
        s = stepped(scene=scene, hand=hand, duration=0.5)
        assert s.summary["ticks"] == 1000 and s.faults == [], (scene, hand, s.faults)
        assert np.isfinite(s.torque).all()
        assert np.isfinite(s.summary["energy_to_hand_j"])


def test_the_wall_gives_the_hand_no_energy():
    s = stepped(scene="wall", hand="push:depth=0.02,move=0.3,hold=0.3", duration=1.5)
    e = s.summary["energy_to_hand_j"]
    assert e <= 1e-3, e
    # The work done on the handle from its positions: the summary's ∫ F·v dt is the trapezoid
    # Σ ½ (F_k + F_k+1)·(x_k+1 − x_k), taken in the loop (to rounding); the held force alone,
    # Σ F_k·(x_k+1 − x_k), differs from it by the wall's K Δx²/2 at each count crossed.
    dx = np.diff(s.position_w, axis=0)
    trapezoid = np.einsum("ij,ij->i", 0.5 * (s.force_w[:-1] + s.force_w[1:]), dx).sum()
    held = np.einsum("ij,ij->i", s.force_w[:-1], dx).sum()
    assert abs(trapezoid - e) < 1e-9, (trapezoid, e)
    assert held <= 1e-3, held
    assert abs(held - e) < 1e-3, (held, e)


def test_a_bad_scene_file_names_the_object_and_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('format_version = 1\nname = "bad"\n\n[[object]]\ntype = "plane"\npoint_mm = [0, 0, -10]\n'
                   'normal = [0, 0, 1]\nstiffness_n_per_m = -5\n')
    with pytest.raises(ValueError, match=r"object 0 \(plane\).*stiffness_n_per_m"):
        rcube.Session(scene=str(bad), duration=0.1).run(realtime=False)
    r = rcube_cmd("run", "--stepped", "--duration", "0.1", "--scene", str(bad), "--json")
    assert r.returncode == 2 and r.stdout == ""
    assert "object 0 (plane)" in r.stderr and "stiffness_n_per_m" in r.stderr
    r = rcube_cmd("run", "--stepped", "--duration", "0.1", "--scene", "walls")
    assert r.returncode == 2 and "wall, box, ice, stick-slip, texture, viscous, magnet" in r.stderr


def test_a_scene_file_runs_and_passivity_is_checked(tmp_path):
    wall = (Path(__file__).parent.parent / "scenes" / "wall.toml").read_text()
    ok = tmp_path / "wall.toml"
    ok.write_text(wall)
    s = stepped(scene=str(ok), hand="push", duration=0.5)
    assert s.summary["wall_stiffness_n_per_m"] == WALL_K and s.summary["passivity"]["passive"]
    stiff = tmp_path / "stiff.toml"
    stiff.write_text(wall.replace("stiffness_n_per_m = 500.0", "stiffness_n_per_m = 9000.0"))
    s = stepped(scene=str(stiff), hand="hold", duration=0.2, rate=10_000.0)
    p = s.summary["passivity"]
    assert not p["passive"] and p["margin_n_per_m"] < 0 and p["warnings"]
    with pytest.raises(ValueError, match="not passive"):
        rcube.Session(scene=str(stiff), duration=0.1, refuse_nonpassive=True).run(realtime=False)
    r = rcube_cmd("run", "--stepped", "--duration", "0.1", "--scene", str(stiff), "--json")
    assert r.returncode == 0 and "breaks the passivity condition" in r.stderr
    assert not json.loads(r.stdout)["passivity"]["passive"]
    r = rcube_cmd("run", "--stepped", "--duration", "0.1", "--scene", str(stiff), "--refuse-nonpassive", "--json")
    assert r.returncode == 2 and "not passive" in r.stderr


def test_the_schedule_swaps_the_wall_in():
    # free until 0.2 s, then the wall, before the hand (15 mm down at 0.6 s) reaches it at 10 mm
    kw = dict(hand="push:depth=0.015,move=0.6,hold=1", duration=1.2)
    swapped = stepped(scene="free", schedule=[(0.2, {"scene": "wall"})], **kw)
    free = stepped(scene="free", **kw)
    late = swapped.t > 1.0
    assert np.abs(free.force_w[late, 2]).max() < 0.05
    assert swapped.force_w[late, 2].min() > 0.5
    assert np.abs(swapped.force_w[swapped.t < 0.15, 2]).max() < 0.05
    assert swapped.summary["wall_stiffness_n_per_m"] == WALL_K


def test_the_ice_scene_runs_with_its_feedforward():
    s = stepped(scene="ice", hand="stroke", duration=2.0)
    assert s.faults == [] and np.isfinite(s.torque).all()
    # Without the measured-motion feed-forward, the torque is τ_g + Jᵀ F of the commanded force
    # (after the ramp) plus the ice slide's drive alone: the residual is the feed-forward, zero
    # before the slide and not during it.
    dev = s.device
    f_r = (s.force_cmd_w * s.telemetry["force_scale"][:, None]) @ dev.C_WR   # C_WRᵀ f per row
    tau_force = np.einsum("nji,nj->ni", dev.jacobian(s.theta), f_r)
    ff = s.torque - dev.gravity_torque(s.theta) - tau_force
    before = s.t < 0.5                                # the hand is still going down
    assert np.abs(ff[before]).max() < 1e-12
    assert np.abs(ff).max() > 5e-3, "the slide's feed-forward torque was applied"


def test_wall_push_summary_through_the_cli():
    r = rcube_cmd("run", "--stepped", "--scene", "wall", "--hand", "push", "--duration", "2", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["scene"] == "wall" and s["wall_stiffness_n_per_m"] == WALL_K
    assert abs(s["max_force_n"] - WALL_K * s["max_penetration_mm"] * 1e-3) < 0.05
    assert s["energy_to_hand_j"] <= 1e-3
    r = rcube_cmd("run", "--stepped", "--scene", "spring", "--hand", "push", "--duration", "0.3", "--json")
    assert json.loads(r.stdout)["wall_stiffness_n_per_m"] is None
