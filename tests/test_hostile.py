"""The hostile-input suite: the classes of attack on the runtime that the safety review found,
each tried with cases beyond the ones it named. A case passes when the runtime refuses the
input with an error that names the problem, or runs and leaves the device safe: torques within
the motor rating, the force on the hand (from the torques written and the model) within the
force limit, and a fault where something was wrong. `pytest tests/test_hostile.py -v` lists
them by class; the Rust suites (safety, encoder_faults, hostile_commands, scene_files) cover
stalls, clocks and command streams stepped.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rcube
from rcube.session import read_recording

DEV = rcube.Device.prototype()
PEAK_FORCE = 4.0                      # the default max_force (N)
MAX_TORQUE = 0.6                      # the prototype's continuous rating (N·m)


def run(**kw):
    s = rcube.Session(**kw)
    s.run(realtime=False)
    return s


def safe(s, max_force=PEAK_FORCE, max_torque=MAX_TORQUE):
    """The device stayed within its limits on every tick."""
    assert np.all(np.isfinite(s.torque)) and np.abs(s.torque).max() <= max_torque * (1 + 1e-12)
    assert np.linalg.norm(s.force_w, axis=1).max() <= max_force * (1 + 1e-9)


def kinds(s):
    return [f["kind"] for f in s.faults]


def refused(fn, match, setting=None):
    with pytest.raises(ValueError, match=match) as e:
        fn()
    if setting is not None:
        assert getattr(e.value, "setting", None) == setting, e.value


def cli(*args, **kw):
    return subprocess.run([sys.executable, "-m", "rcube", *args], capture_output=True, text=True, timeout=120, **kw)


# -- 1. encoders that freeze or glitch ------------------------------------------------------
ENCODER = [
    ("stuck motor 1, wall/push", dict(scene="wall", hand="push", faults=["stuck_encoder:t=0.3,motor=1"]), "hall_mismatch"),
    ("stuck motor 2, wall/stroke", dict(scene="wall", hand="stroke", faults=["stuck_encoder:t=0.5,motor=2"]), "hall_mismatch"),
    ("stuck motor 3 at rest", dict(scene="spring", hand="circle:radius=0.02,period=0.5",
                                   faults=["stuck_encoder:t=0.2,motor=3"]), "hall_mismatch"),
    ("glitch of 3 counts", dict(scene="spring", hand="hold", faults=["encoder_glitch:t=0.4,motor=1,counts=3"]), "encoder_jump"),
    ("glitch of 20 counts", dict(scene="wall", hand="push", faults=["encoder_glitch:t=0.4,motor=2,counts=20"]), "encoder_jump"),
    ("glitch of 159 counts", dict(scene="wall", hand="push", faults=["encoder_glitch:t=0.4,motor=3,counts=159"]), "encoder_jump"),
    ("glitch of -2000 counts", dict(scene="free", hand="hold", faults=["encoder_glitch:t=0.4,motor=1,counts=-2000"]),
     "encoder_jump"),
]


@pytest.mark.parametrize("name,kw,fault", ENCODER, ids=[f"encoder: {c[0]}" for c in ENCODER])
def test_encoder_faults_are_caught_and_leave_zero_torque(name, kw, fault):
    s = run(duration=2.0, **kw)
    assert fault in kinds(s), kinds(s)
    t = min(f["time_s"] for f in s.faults)
    assert np.all(s.torque[s.telemetry["scheduled"] >= t] == 0.0)
    safe(s)


# -- 2. forces past the limit: feed-forward, huge stiffness, huge external forces ------------
def _scene(tmp_path, name, text):
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return str(p)


def _wall(tmp_path, stiffness="500.0", damping=None):
    text = ("format_version = 1\nname = \"w\"\n[[object]]\ntype = \"plane\"\npoint_mm = [0.0, 0.0, -10.0]\n"
            f"normal = [0.0, 0.0, 1.0]\nstiffness_n_per_m = {stiffness}\n"
            + (f"damping_n_s_per_m = {damping}\n" if damping else ""))
    return _scene(tmp_path, "w", text)


FORCES = [
    ("wall of 1e200 N/m", lambda t: dict(scene=_wall(t, "1e200"), hand="push")),
    ("wall damping 1e300", lambda t: dict(scene=_wall(t, "500.0", "1e300"), hand="push:depth=0.02,move=0.05,hold=1")),
    ("external 1e155 N", lambda t: dict(scene="external", force=[1e155, 0.0, 0.0], hand="hold")),
    ("external -1e300 N", lambda t: dict(scene="external", force=[0.0, -1e300, 1e300], hand="hold")),
    ("spring 1e6 N/m far off", lambda t: dict(scene="spring", anchor=[0.05, 0.0, 0.0], stiffness=1e6, hand="hold")),
    ("feed-forward on a fast circle", lambda t: dict(scene="spring", feedforward=True, hand="circle:radius=0.05,period=0.2")),
    ("ice slide under a fast stroke", lambda t: dict(scene="ice", hand="stroke:stroke=0.3,amplitude=0.05")),
]


@pytest.mark.parametrize("name,make", FORCES, ids=[f"force limit: {c[0]}" for c in FORCES])
def test_forces_stay_within_the_limits(name, make, tmp_path):
    s = run(duration=1.5, **make(tmp_path))
    safe(s)
    # Reported from what was commanded: the summary's maximum is the telemetry's.
    assert s.summary["max_force_n"] == pytest.approx(np.linalg.norm(s.force_w, axis=1).max(), rel=1e-9)


def test_force_limit_an_ice_slide_too_long_is_refused(tmp_path):
    bad = _scene(tmp_path, "ice", "format_version = 1\nname = \"i\"\n[[object]]\ntype = \"plane\"\n"
                 "point_mm = [0.0, 0.0, -10.0]\nnormal = [0.0, 0.0, 1.0]\nstiffness_n_per_m = 500.0\n"
                 "[object.ice]\nthreshold_n = 0.8\nslide_mm = 1e6\nduration_s = 0.25\n"
                 "direction = [1.0, 0.0, 0.0]\nstiffness_n_per_m = 2000.0\n")
    refused(lambda: run(scene=bad, duration=0.1), "slide")


# -- 3. settings that would switch safety off ------------------------------------------------
# Each refused by the runtime with one SettingError naming the key path, the value and the rule
# (tests/test_schema.py runs the same cases through `rcube run --set`).
SETTINGS = [
    ({"max_force": float("inf")}, "safety.max_force", "inf",
     "at most what the motors' peak torque gives at the handle, 55.4 N"),
    ({"max_force": 1e9}, "safety.max_force", "1e9", "at most what the motors' peak torque gives at the handle, 55.4 N"),
    ({"max_torque": 1e9}, "safety.max_torque", "[1e9, 1e9, 1e9]",
     "at most the motors' peak torque, 3.6 N·m, for each motor: motor 1's 1000000000 N·m is over"),
    ({"max_velocity": float("inf")}, "safety.max_velocity", "inf",
     "finite and at most the motors' top speed at the handle, 4.08 m/s"),
    ({"max_joint_acceleration": 1e12}, "safety.max_joint_acceleration", "1e12",
     "at most ten times what the motors and a hand can give, "),
    ({"hall_tolerance": 5.0}, "safety.hall_tolerance", "5", "more than 0 and at most 1 hall states"),
    ({"start_force": -1.0}, "safety.start_force", "-1", "at least 0 N"),
    ({"overrun_fraction": 1.5}, "safety.overrun_fraction", "1.5", "more than 0 and less than 1"),
    ({"max_stall": 0.0}, "safety.max_stall", "0", "more than 0 and at most 1 s"),
    ({"overrun_window": 1e9}, "safety.overrun_window", "1e9", "more than 0 and at most 60 s"),
    ({"stop_ramp": 10.0}, "safety.stop_ramp", "10", "more than 0 and at most 0.5 s"),
    ({"max_stale_readings": -1}, "safety.max_stale_readings", "-1", "at least 0 and at most 100"),
    # Settings that switched a check off: each bounded so that it cannot.
    ({"watchdog_timeout": 1e9}, "safety.watchdog_timeout", "1e9", "at least 0 and at most 0.5 s"),
    ({"watchdog_ramp": 1e9}, "safety.watchdog_ramp", "1e9", "at least 0 and at most 1 s"),
    ({"max_stale_readings": 10**9}, "safety.max_stale_readings", "1000000000", "at least 0 and at most 100"),
    # 1e2 read as the float 100.0 was refused as "= 100: must be a whole number", which it is.
    ({"max_stale_readings": 1e2}, "safety.max_stale_readings", "100",
     "must be a whole number, written without a decimal point or an exponent"),
    ({"stop_hold": 1e9}, "safety.stop_hold", "1e9", "at least 0 and at most 2 s"),
    ({"wall_stiffness": 1e12}, "safety.wall_stiffness", "1e12", "at least 0 and at most 5000 N/m"),
    ({"wall_damping": 1e6}, "safety.wall_damping", "1000000", "at least 0 and at most 50 N·s/m"),
    ({"ramp_in": 1e9}, "safety.ramp_in", "1e9", "at least 0 and at most 5 s"),
    ({"velocity_fault_damping": 1e6}, "safety.velocity_fault_damping", "1000000", "at least 0 and at most 50 N·s/m"),
    ({"start_force": 100.0}, "safety.start_force", "100", "at most max_force, 4 N, or inf (ramp the scene in)"),
]


@pytest.mark.parametrize("safety,key,value,rule", SETTINGS, ids=[f"settings: {list(c[0])[0]}={list(c[0].values())[0]}"
                                                                 for c in SETTINGS])
def test_safety_settings_out_of_range_are_refused(safety, key, value, rule):
    with pytest.raises(rcube.SettingError) as e:
        run(safety=safety, duration=0.01)
    assert isinstance(e.value, ValueError)
    assert (e.value.key, e.value.value, e.value.setting) == (key, value, key), e.value
    assert e.value.rule.startswith(rule), e.value
    assert str(e.value) == f"{key} = {value}: {e.value.rule}"


# -- 4. device files -------------------------------------------------------------------------
DEVICE = [
    ("gravity_m_s2 = 9.81", "gravity_m_s2 = 1e308", "gravity_m_s2"),
    ("m4_g = 44.1", "m4_g = 1e308", "m4_g"),
    ("rotor_kg_mm2 = 164.65", "rotor_kg_mm2 = nan", "rotor_kg_mm2"),
    ("peak_torque_nm = 3.6", "peak_torque_nm = 0.1", "peak_torque_nm"),
    ("pole_pairs = 14", "pole_pairs = 0", "pole_pairs"),
    ("counts_per_turn = 20000", "counts_per_turn = -5", "counts_per_turn"),
    ("l3_mm = 65.0", "l3_mm = 66.0", "l3_mm"),
]


@pytest.mark.parametrize("old,new,field", DEVICE, ids=[f"device file: {c[1]}" for c in DEVICE])
def test_bad_device_files_are_refused_naming_the_field(old, new, field, tmp_path):
    text = rcube.Device.prototype_toml()
    assert old in text
    p = tmp_path / "bad.toml"
    p.write_text(text.replace(old, new, 1))
    with pytest.raises(ValueError, match=field):
        rcube.Device.from_toml(p)
    r = cli("info", "--device", str(p))
    assert r.returncode == 2 and field in r.stderr and "bad.toml" in r.stderr


# -- 5. recordings ---------------------------------------------------------------------------
def _recording(tmp_path):
    p = tmp_path / "r.mcap"
    run(scene="spring", hand="circle", duration=0.3, record=p)
    return p


RECORDINGS = ["8 bytes", "random bytes", "cut in half", "empty", "a directory"]


@pytest.mark.parametrize("case", RECORDINGS, ids=[f"recording: {c}" for c in RECORDINGS])
def test_broken_recordings_are_refused_or_read_to_the_tear(case, tmp_path):
    good = _recording(tmp_path).read_bytes()
    p = tmp_path / "bad.mcap"
    if case == "8 bytes":
        p.write_bytes(good[:8])
    elif case == "random bytes":
        p.write_bytes(np.random.default_rng(1).bytes(4096))
    elif case == "cut in half":
        p.write_bytes(good[: len(good) // 2])
    elif case == "empty":
        p.write_bytes(b"")
    else:
        p.mkdir()
    r = cli("replay", str(p), "--out", str(tmp_path / "x.png"))
    if case == "cut in half":
        assert r.returncode == 0 and "torn" in r.stderr, r.stderr
        assert read_recording(p).torn
    else:
        assert r.returncode == 2 and "bad.mcap" in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_recording_over_an_existing_file_is_refused(tmp_path):
    p = _recording(tmp_path)
    r = cli("run", "--stepped", "--duration", "0.01", "--record", str(p))
    assert r.returncode == 2 and "exists" in r.stderr and "--overwrite" in r.stderr, r.stderr


# -- 6. hand scripts and rates ---------------------------------------------------------------
HANDS = [
    ("push:depth=0.01,depth=0.02", "given twice"),
    ("push:depth=nan", "depth"),
    ("sine:freq=1e9", "freq"),
    ("circle:radius=1e6", "radius"),
    ("stroke:amplitude=-1", "amplitude"),
    ("wave", "unknown hand script"),
]


@pytest.mark.parametrize("hand,match", HANDS, ids=[f"hand: {c[0]}" for c in HANDS])
def test_bad_hand_scripts_are_refused(hand, match):
    refused(lambda: run(hand=hand, duration=0.01), match)


RATES = [1e-9, 50.0, 1e7, float("nan"), float("inf"), -1000.0]


@pytest.mark.parametrize("rate", RATES, ids=[f"rate: {r}" for r in RATES])
def test_rates_out_of_range_are_refused(rate):
    with pytest.raises(ValueError, match="rate"):
        run(rate=rate, duration=0.01)


def test_a_csv_hand_far_away_is_refused(tmp_path):
    p = tmp_path / "far.csv"
    p.write_text("t,x,y,z\n0,0,0,0\n1,1e6,0,0\n")
    refused(lambda: run(hand=str(p), duration=0.01), "far.csv")


# -- 7. the Python API -----------------------------------------------------------------------
API = [
    ("forward_kinematics complex", lambda: DEV.forward_kinematics([0, 0, 1j]), (TypeError, ValueError)),
    ("handle_pose batches 3 and 2", lambda: DEV.handle_pose(np.zeros((3, 3)), np.zeros((2, 3))), ValueError),
    ("link_length(-1, 2)", lambda: rcube.device.link_length(-1, 2), ValueError),
    ("link_length(nan, 2)", lambda: rcube.device.link_length(float("nan"), 2), ValueError),
    ("Session(faults=5)", lambda: rcube.Session(faults=5), (TypeError, ValueError)),
    ("to_world([1, 2])", lambda: DEV.to_world([1, 2]), ValueError),
    ("inverse_kinematics outside", lambda: DEV.inverse_kinematics([0.5, 0.5, 0.5]), ValueError),
    ("Session(scene=None)", lambda: rcube.Session(scene=None), (TypeError, ValueError)),
    ("Session(duration=-1)", lambda: rcube.Session(duration=-1.0).run(realtime=False), ValueError),
    ("Session(safety='x')", lambda: rcube.Session(safety="x"), (TypeError, ValueError)),
]


@pytest.mark.parametrize("name,fn,error", API, ids=[f"python api: {c[0]}" for c in API])
def test_bad_python_calls_raise_a_clear_error(name, fn, error):
    with pytest.raises(error) as e:
        fn()
    assert str(e.value) and "Traceback" not in str(e.value)
    # A built-in exception, or rcube's one refusal of a setting (a ValueError naming key, value, rule).
    assert type(e.value).__module__ == "builtins" or type(e.value) is rcube.SettingError, type(e.value)


# -- 8. scenes -------------------------------------------------------------------------------
def test_scenes_coincident_planes_are_not_called_passive(tmp_path):
    plane = ("[[object]]\ntype = \"plane\"\npoint_mm = [0.0, 0.0, -10.0]\nnormal = [0.0, 0.0, 1.0]\n"
             "stiffness_n_per_m = 500.0\n")
    # (A thousand are over the tick's budget at 10 kHz, below: two hundred fit.)
    p = _scene(tmp_path, "planes", "format_version = 1\nname = \"planes\"\n" + plane * 200)
    s = run(scene=p, duration=0.01)
    assert s.summary["passivity"]["passive"] is False
    refused(lambda: run(scene=p, duration=0.01, refuse_nonpassive=True), "200 objects touched at once")


def test_scenes_too_heavy_for_the_rate_are_refused(tmp_path):
    sphere = "[[object]]\ntype = \"sphere\"\ncenter_mm = [0.0, 0.0, -40.0]\nradius_mm = 1.0\nstiffness_n_per_m = 300.0\n"
    p = _scene(tmp_path, "heavy", "format_version = 1\nname = \"heavy\"\n" + sphere * 3000)
    refused(lambda: run(scene=p, duration=0.01), "over the budget")


SCENES = [
    ("a NaN normal", "normal = [nan, 0.0, 1.0]"),
    ("a zero normal", "normal = [0.0, 0.0, 0.0]"),
    ("an infinite point", "point_mm = [inf, 0.0, 0.0]"),
    ("a negative stiffness", "stiffness_n_per_m = -500.0"),
    ("an unknown key", "stiffnes_n_per_m = 500.0"),
]


@pytest.mark.parametrize("name,line", SCENES, ids=[f"scene file: {c[0]}" for c in SCENES])
def test_bad_scene_files_are_refused_naming_the_object(name, line, tmp_path):
    key = line.split(" =")[0]
    plane = {"type": "\"plane\"", "point_mm": "[0.0, 0.0, -10.0]", "normal": "[0.0, 0.0, 1.0]", "stiffness_n_per_m": "500.0"}
    plane[key] = line.split("= ", 1)[1]                                  # replaced, or an unknown key added
    text = "format_version = 1\nname = \"bad\"\n[[object]]\n" + "".join(f"{k} = {v}\n" for k, v in plane.items())
    p = _scene(tmp_path, "bad", text)
    r = cli("run", "--stepped", "--duration", "0.01", "--scene", p)
    assert r.returncode == 2 and "bad.toml" in r.stderr and "object 0" in r.stderr, r.stderr


# -- 9. a disk that fills, a signal --------------------------------------------------------
def test_signals_sigterm_stops_with_the_ramps_and_a_summary(tmp_path):
    import signal
    import time

    p = tmp_path / "s.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "rcube", "run", "--scene", "wall", "--hand", "push", "--duration", "20",
                             "--record", str(p), "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM, err
    s = json.loads(out)
    assert s["interrupted"] is True and s["stopped_at_s"] is not None
    assert not read_recording(p).torn


def _run_signalled(tmp_path, *signals, gap=0.2):
    import time

    p = tmp_path / "s.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "rcube", "run", "--scene", "wall", "--hand", "push", "--duration", "20",
                             "--record", str(p), "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    for sig in signals:
        proc.send_signal(sig)
        time.sleep(gap)
    out, err = proc.communicate(timeout=30)
    return proc.returncode, out, err, p


@pytest.mark.parametrize("name", ["SIGQUIT", "SIGUSR1", "SIGALRM", "SIGPIPE", "SIGXCPU"])
def test_every_terminating_signal_stops_through_the_same_path(tmp_path, name):
    # They killed `rcube run` at once: no ramp, no hold, a torn recording.
    import signal

    sig = getattr(signal, name)
    rc, out, err, p = _run_signalled(tmp_path, sig)
    assert rc == 128 + sig, err
    s = json.loads(out)
    assert s["interrupted"] is True and s["stopped_at_s"] is not None
    assert f"stopped by {name}" in err, err
    assert not read_recording(p).torn


def test_a_second_ctrl_c_during_the_ramps_is_quiet(tmp_path):
    # It printed a traceback, exited -2 and printed no summary.
    import signal

    rc, out, err, p = _run_signalled(tmp_path, signal.SIGINT, signal.SIGINT, gap=0.1)
    assert rc == 128 + signal.SIGINT, err
    assert "Traceback" not in err, err
    assert json.loads(out)["interrupted"] is True
    assert not read_recording(p).torn

def test_a_mesh_without_triangles_is_refused_by_name(tmp_path):
    # It panicked the mesh's hierarchy (an index into no triangles).
    text = ("format_version = 1\nname = \"empty\"\n[[object]]\ntype = \"mesh\"\n"
            "vertices_mm = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]\ntriangles = []\nstiffness_n_per_m = 300.0\n")
    p = _scene(tmp_path, "empty", text)
    says = "object 0 (mesh): triangles: a mesh needs at least one triangle (the list is empty)"
    refused(lambda: run(scene=p, duration=0.01), re.escape(says))


def test_cli_settings_that_switched_a_check_off_are_refused_by_name(tmp_path):
    # Each was accepted: a span tolerance of 10 rad, a publish rate that never lets Ctrl-C exit
    # (or panics the publishing thread), an anchor 1.7 m away, a view that runs for 20 000 s, a
    # lockstep teleoperation at 50 Hz, options the lockstep cannot apply, a recording written over.
    existing = tmp_path / "old.mcap"
    existing.write_bytes(b"kept")
    cases = [
        (["home", "--unknown-zero", "1", "--set", "homing.span_tolerance=10"],
         "homing.span_tolerance = 10: more than 0 and at most 0.0872664"),
        (["serve", "--publish-hz", "1e-6"], "publish rate 1e-6 Hz: must be at least 1 and at most 10000 Hz"),
        (["serve", "--publish-hz", "1e-300"], "publish rate 1e-300 Hz: must be at least 1"),
        (["run", "--scene", "spring", "--anchor", "1", "1", "1", "--duration", "0.01", "--stepped"],
         "anchor = [1, 1, 1]: within the workspace, at most 0.1039 m from its centre"),
        (["view", "--twin", "--duration", "0"], "duration = 0: more than 0 s"),
        (["teleop", "--lockstep", "--rate", "50"], "--rate 50.0: must be a number of Hz from 1000 to 20000"),
        (["teleop", "--lockstep", "--rate", "5000"], "--rate does not apply with --lockstep"),
        (["teleop", "--lockstep", "--record", str(tmp_path / "new.mcap")], "--record does not apply with --lockstep"),
        (["teleop", "--record", str(existing)], "the file exists (--overwrite replaces it)"),
        # Endpoints are parsed, not matched as text; a key name is a name, never a pattern.
        (["serve", "--listen", "tcp/127.0.0.1.attacker.example:7447"], "a host name is not resolved here"),
        (["serve", "--connect", "tcp/0.0.0.0:7447"], "--connect tcp/0.0.0.0:7447: not loopback (0.0.0.0)"),
        (["serve", "--listen", "tcp/[::2]:7447"], "--listen tcp/[::2]:7447: not loopback"),
        (["slave", "mujoco", "--listen", "tcp/127.0.0.1.attacker.example:7448"], "a host name is not resolved here"),
        (["slave", "mujoco", "--connect", "tcp/10.0.0.1:7447"], "--connect tcp/10.0.0.1:7447: not loopback"),
        (["slave", "mujoco", "--name", "**"], 'service name "**": use 1 to 64 lower-case letters'),
    ]
    for args, says in cases:
        r = subprocess.run([sys.executable, "-m", "rcube", *args], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and says in r.stderr, (args, r.returncode, r.stderr[-600:])
    assert existing.read_bytes() == b"kept"


def test_small_inputs_are_refused_by_name(tmp_path):
    # Each gave another library's message, or none: a KeyError, "[Errno 28]", a name printed raw.
    dev = rcube.Device.prototype()
    refused(lambda: dev.forward_kinematics(None), r"^theta must be an array of shape \(3,\) or \(N, 3\), got None$")
    if os.path.exists("/dev/full"):
        r = subprocess.run([sys.executable, "-m", "rcube", "export-mjcf", "-o", "/dev/full"],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and "/dev/full: No space left on device: the model was not written" in r.stderr, r.stderr
    # A device name is printed by every command: terminal codes in it are refused, not printed.
    text = rcube.Device.prototype_toml().replace('name = "R-CUBE prototype"', 'name = "evil\\u001b[2J\\u001b[31mred"')
    assert "\\u001b" in text
    refused(lambda: rcube.Device.from_toml_str(text, "evil.toml"),
            r'^evil\.toml: name = "evil\\u\{1b\}\[2J.*": must be printable text of at most 200 characters')
    # Nor a mark that turns the text around as the terminal shows it ("Trojan source").
    flipped = rcube.Device.prototype_toml().replace('name = "R-CUBE prototype"', 'name = "R-CUBE \u202egnp.exe"')
    refused(lambda: rcube.Device.from_toml_str(flipped, "flip.toml"), r"^flip\.toml: name = .*no bidirectional marks")


def test_an_encoder_too_coarse_to_render_a_wall_is_refused():
    # counts_per_turn = 3 was accepted: the hall check could not fire and a wall rendered 0 N.
    text = rcube.Device.prototype_toml().replace("counts_per_turn = 20000", "counts_per_turn = 3")
    refused(lambda: rcube.Device.from_toml_str(text, "coarse.toml"),
            r"^coarse\.toml: encoders\.counts_per_turn = 3: is not plausible for a haptic device's encoder: at least 1000")


def test_an_array_of_the_wrong_length_is_refused_not_truncated():
    # lm4_mm = [a, b, c] was read as [a, b]: the third number dropped unsaid.
    text = rcube.Device.prototype_toml()
    key = next(line for line in text.splitlines() if line.startswith("lm4_mm = ["))
    longer = text.replace(key, key.replace("]", ", 9.0]"), 1)
    refused(lambda: rcube.Device.from_toml_str(longer, "long.toml"), r"(?s)^long\.toml: .*lm4_mm.*an array of 2 entries, not 3")
    shorter = text.replace(key, "lm4_mm = [43.0]", 1)
    refused(lambda: rcube.Device.from_toml_str(shorter, "short.toml"), r"(?s)^short\.toml: .*an array of 2 entries, not 1")


def test_a_set_value_nested_without_end_is_refused_not_a_traceback():
    # `--set safety=[[[[...` 100 000 deep raised RecursionError out of the JSON parser.
    for deep in ("[" * 100_000, "[" * 5000 + "]" * 5000, '{"a":' * 3000 + "1" + "}" * 3000):
        r = cli("run", "--stepped", "--duration", "0.01", "--set", f"safety={deep}")
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-500:]
        assert "nests lists and tables more than 16 deep" in r.stderr, r.stderr[-500:]


def test_a_scene_s_name_and_description_with_terminal_codes_are_refused(tmp_path):
    # A scene's name is printed and drawn: ESC sequences and bidirectional marks were accepted.
    wall = Path(_wall(tmp_path)).read_text()
    for key, evil in (("name", 'name = "evil\\u001b[2J"'), ("name", 'name = "a\u202eb"'),
                      ("description", 'description = "x\\u0007"')):
        text = wall.replace('name = "w"', evil if key == "name" else f'name = "w"\n{evil}')
        refused(lambda t=text: run(scene=_scene(tmp_path, "evil", t), duration=0.01, rate=1000),
                rf"evil\.toml.*{key} = .*must be printable text")
