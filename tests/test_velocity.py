"""The velocity estimators through the public API and the CLI: specs and their refusals, the
session and the device file choosing one, the comparison's figures, a recording compared, and
an older recording replayed with the estimator it ran with."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

import rcube
from rcube import velocity

PROTOTYPE = rcube.Device.prototype()


def cli(*args):
    return subprocess.run([sys.executable, "-m", "rcube", *args], capture_output=True, text=True, timeout=300)


def test_specs_parse_and_bad_ones_name_the_problem():
    assert velocity.parse("foaw") == {"method": "foaw"}
    assert velocity.parse("tracker:bandwidth_hz=120") == {"method": "tracker", "bandwidth_hz": 120.0}
    assert velocity.parse({"method": "levant", "lipschitz_rad_s2": 500}) == {"method": "levant", "lipschitz_rad_s2": 500.0}
    assert velocity.label({"method": "foaw"}) == "foaw:window_ms=6,noise_counts=1"
    for bad, words in [("kalman", 'servo.velocity = {"method":"kalman"}: must be {method: "filtered", ...} or '
                                  '{method: "foaw", ...}'),
                       ("tracker:cutoff_hz=3", "servo.velocity.cutoff_hz = 3: unknown setting"),
                       ("foaw:window_ms=-1", "servo.velocity.window_ms = -1: more than 0 ms"),
                       ("foaw:window_ms=nan", "servo.velocity.window_ms = NaN: "),
                       ("filtered:cutoff_hz=x", "not a number"), ("tracker:bandwidth_hz", "key=value"), ("", "method name")]:
        with pytest.raises(ValueError, match=re.escape(words)):
            velocity.parse(bad)
    # What the runtime refuses is its SettingError, with the key path.
    with pytest.raises(rcube.SettingError) as e:
        velocity.parse("levant:lipschitz_rad_s2=-5")
    assert e.value.key == "servo.velocity.lipschitz_rad_s2" and e.value.value == "-5"


def test_a_session_runs_the_estimator_it_is_given_and_the_device_default_otherwise():
    s = rcube.Session(scene="spring", hand="push", duration=2.0, velocity="tracker:bandwidth_hz=120", keep_telemetry=False)
    assert s.run(realtime=False)["velocity"] == {"method": "tracker", "bandwidth_hz": 120.0}
    d = rcube.Session(scene="free", duration=0.2, keep_telemetry=False).run(realtime=False)
    assert d["velocity"] == {"method": "filtered", "cutoff_hz": 300.0}
    # Past the Nyquist rate at 1 kHz: refused by the runtime, naming the key.
    with pytest.raises(ValueError, match="servo.velocity"):
        rcube.Session(rate=1000, duration=0.2, velocity="tracker:bandwidth_hz=600").run(realtime=False)


def test_the_device_file_sets_the_estimator_and_refuses_an_unknown_one():
    text = PROTOTYPE.to_toml() + '\n[velocity]\nmethod = "filtered"\ncutoff_hz = 150\n'
    dev = rcube.Device.from_toml_str(text)
    assert dev.params["velocity"]["method"] == "filtered"
    out = rcube.Session(dev, scene="free", duration=0.2, keep_telemetry=False).run(realtime=False)
    assert out["velocity"] == {"method": "filtered", "cutoff_hz": 150.0}
    with pytest.raises(ValueError, match=r"velocity\.method.*kalman"):
        rcube.Device.from_toml_str(PROTOTYPE.to_toml() + '\n[velocity]\nmethod = "kalman"\n')


def test_the_filtered_lag_is_the_low_pass_and_half_a_period():
    lag = velocity.lag("filtered", 0.002, 10.0)
    want = -(np.degrees(np.arctan(10 / 300)) + 180 * 10 / 10_000)
    # Through the quantiser a 2 mm sine is 100 counts: the phase within a few hundredths.
    assert abs(lag["phase_deg"] - want) < 0.05, lag
    assert abs(lag["gain"] - 1) < 0.01


def test_rcube_velocity_compares_the_estimators_and_the_foaw_cuts_the_ripple_five_fold(tmp_path):
    r = cli("velocity", "--velocity", "filtered", "--velocity", "foaw", "--duration", "4", "--json")
    assert r.returncode == 0, r.stderr
    rows = {row["velocity"]: row for row in json.loads(r.stdout)}
    before, after = rows["filtered:cutoff_hz=300"], rows["foaw:window_ms=6,noise_counts=1"]
    assert after["force_ripple_rms_n"] < before["force_ripple_rms_n"] / 5
    assert after["motion_noise_mm_s"] < before["motion_noise_mm_s"] / 5
    assert after["rest_noise_mm_s"] < before["rest_noise_mm_s"]
    # What the FOAW pays: more lag on the test motions (stated, not hidden).
    assert after["phase_50hz_deg"] < before["phase_50hz_deg"]
    text = cli("velocity", "--velocity", "tracker", "--duration", "1")
    assert text.returncode == 0 and "phase 50 Hz" in text.stdout and "tracker:bandwidth_hz=150" in text.stdout
    bad = cli("velocity", "--velocity", "kalman")
    assert bad.returncode != 0 and 'servo.velocity = {"method":"kalman"}: must be' in bad.stderr


def test_rcube_run_takes_the_estimator_and_prints_the_ripple(tmp_path):
    r = cli("run", "--scene", "spring", "--hand", "push", "--duration", "2", "--stepped", "--json",
            "--velocity", "filtered:cutoff_hz=200")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["velocity"] == {"method": "filtered", "cutoff_hz": 200.0}
    assert s["force_ripple_rms_n"] > 0
    bad = cli("run", "--velocity", "foaw:window=3", "--stepped", "--duration", "0.1")
    assert bad.returncode != 0 and "servo.velocity.window = 3: unknown setting" in bad.stderr


def test_estimators_over_a_recording_and_its_replay_with_the_estimator_it_ran_with(tmp_path):
    path = tmp_path / "push.mcap"
    s = rcube.Session(scene="spring", hand="push", duration=3.0, velocity="filtered", record=path, keep_telemetry=False)
    s.run(realtime=False)
    rows = {r["velocity"]: r for r in velocity.recorded(path, ["filtered", "foaw"])}
    assert rows["foaw:window_ms=6,noise_counts=1"]["motion_noise_mm_s"] < rows["filtered:cutoff_hz=300"]["motion_noise_mm_s"]
    assert all(r["ticks_moving"] > 1000 and r["lag_ms"] is not None for r in rows.values())
    # The recording replays under its own estimator, not the device's default.
    replay = rcube.Session.from_recording(path)
    assert replay.config["velocity"] == {"method": "filtered", "cutoff_hz": 300.0}
    out = replay.run(realtime=False)
    assert out["playback"]["identical"], out["playback"]
    r = cli("velocity", "--recording", str(path), "--velocity", "tracker")
    assert r.returncode == 0 and "tracker" in r.stdout, r.stderr
