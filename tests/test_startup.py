"""The first minutes with a device, as a user runs them: `rcube home` on a twin with an unknown
encoder offset, `rcube selftest` on a healthy and on miswired twins, a session that homes first
(or writes no torque unhomed), and the thermal model through the API and the CLI."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rcube

RCUBE = [shutil.which("rcube") or str(Path(sys.executable).parent / "rcube")]


def rcube_cmd(*args):
    return subprocess.run(RCUBE + list(args), capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("seed", [3, 17])
def test_rcube_home_finds_the_twins_unknown_zero_within_a_count_in_under_five_seconds(seed):
    r = rcube_cmd("home", "--unknown-zero", str(seed), "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    h = out["homing"]
    assert out["homed"] and out["disabled"] and h["method"] == "stops"
    assert all(abs(e) <= 1 for e in out["zero_error_counts"]), out
    assert h["duration_s"] < 5.0, h
    # The stops lie the joint range apart, and the halls agreed with the encoders all the way.
    np.testing.assert_allclose(h["span_deg"], h["expected_span_deg"], atol=0.2)
    assert h["hall_transitions"] > 50 and h["hall_worst_states"] < 0.25
    text = rcube_cmd("home", "--unknown-zero", str(seed))
    assert text.returncode == 0 and "homed at the stops" in text.stdout and "error against the twin's true zero" in text.stdout


def test_rcube_selftest_passes_a_healthy_twin():
    r = rcube_cmd("selftest", "--unknown-zero", "5")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "rcube selftest: passed" in r.stdout and "FAIL" not in r.stdout
    for what in ("potentiometer 1", "potentiometer 3", "motor 1 moves encoder 1", "motor 3 moves encoder 3",
                 "gravity compensation holds", "homed at the stops"):
        assert what in r.stdout, (what, r.stdout)


@pytest.mark.parametrize("miswire, names", [
    ("reversed_motor=2", "motor 2 turns against its command"),
    ("swapped_encoder=3", "encoder 3 counts backwards"),
    ("dead_pot=1", "potentiometer 1"),
])
def test_rcube_selftest_names_each_miswiring_and_leaves_the_device_disabled(miswire, names):
    r = rcube_cmd("selftest", "--unknown-zero", "8", "--miswire", miswire, "--json")
    assert r.returncode == 1, r.stdout + r.stderr
    out = json.loads(r.stdout)
    failed = [c for c in out["selftest"]["checks"] if not c["passed"]]
    assert len(failed) == 1 and names in failed[0]["message"], failed
    assert out["disabled"] is True
    assert failed[0]["unit"] == int(miswire[-1])


def test_bad_twin_start_options_are_refused_by_name():
    r = rcube_cmd("selftest", "--miswire", "reversed_motor=4")
    assert r.returncode == 2 and "backend.twin.wiring.reversed_motor = 4: at least 1 and at most 3" in r.stderr, r.stderr
    r = rcube_cmd("home", "--miswire", "crossed_wires=1")
    assert r.returncode == 2 and "crossed_wires" in r.stderr, r.stderr
    r = rcube_cmd("home", "--miswire", "reversed_motor")
    assert r.returncode == 2 and "FAULT=N" in r.stderr, r.stderr
    with pytest.raises(rcube.SettingError, match=r"^backend\.twin\.wiring\.dead_pot = 0: at least 1 and at most 3$"):
        rcube.Session(twin={"wiring": {"dead_pot": 0}})
    with pytest.raises(rcube.SettingError, match=r"^backend\.twin\.unknown_zero_seed = -1: at least 0"):
        rcube.Session(twin={"unknown_zero_seed": -1})
    # Hostile procedure settings: named, refused before any torque.
    s = rcube.Session(twin={"unknown_zero_seed": 1})
    for bad, says in [({"pulse_torque": 5.0}, r"^selftest\.pulse_torque = 5: more than 0 and at most 0\.5 N·m$"),
                      ({"pulse_time": float("nan")}, r"^selftest\.pulse_time = NaN: must be a finite number$"),
                      ({"homing": {"torque": 3.0}}, r"^selftest\.homing\.torque = 3: more than 0 and at most 1 N·m$")]:
        with pytest.raises(rcube.SettingError, match=says):
            s.selftest(**bad)
    for bad, says in [({"speed": 7.0}, r"^homing\.speed = 7: below max_speed, 5 rad/s$"),
                      ({"speed": 1e308}, r"^homing\.speed = 1e308: more than 0 and at most 10 rad/s$"),
                      ({"bogus": 1}, r"^homing\.bogus = 1: unknown setting: use one of ")]:
        with pytest.raises(rcube.SettingError, match=says):
            s.home(**bad)


def test_home_selftest_and_serve_take_any_setting_by_its_key_path():
    # Applied: the homing's own speed (a slower homing takes longer), a self-test pulse.
    fast, slow = (json.loads(rcube_cmd("home", "--unknown-zero", "3", "--json", *extra).stdout)["homing"]["duration_s"]
                  for extra in ((), ("--set", "homing.speed=1")))
    assert slow > fast * 1.3, (fast, slow)
    r = rcube_cmd("selftest", "--unknown-zero", "5", "--json", "--set", "selftest.pulse_torque=0.04")
    assert r.returncode == 0 and json.loads(r.stdout)["selftest"]["passed"], r.stderr
    # Refused by key path, value and rule, through each command, before anything runs.
    for cmd, spec, says in [("home", "homing.torque=3", "homing.torque = 3: more than 0 and at most 1 N·m"),
                            ("selftest", "selftest.pulse_torque=5", "selftest.pulse_torque = 5: more than 0 and at most 0.5 N·m"),
                            ("selftest", "safety.max_force=1e9", "safety.max_force = 1e9: at most"),
                            ("selftest", "selftest=5", "selftest = 5: must be a table of the self-test's settings"),
                            ("home", "homing=5", "homing = 5: must be a table of settings or null"),
                            ("serve", "safety.max_force=1e9", "safety.max_force = 1e9: at most")]:
        r = rcube_cmd(cmd, "--set", spec)
        assert r.returncode == 2 and says in r.stderr, (cmd, r.stderr)
    assert "--set KEY=VALUE" in rcube_cmd("serve", "--help").stdout


def test_a_homing_fault_exits_with_the_motor_named():
    r = rcube_cmd("home", "--unknown-zero", "2", "--miswire", "reversed_motor=1")
    assert r.returncode == 2, r.stdout + r.stderr
    assert "motor 1" in r.stderr and "device disabled" in r.stderr, r.stderr


def test_a_session_homes_first_or_gets_no_torque_unhomed():
    r = rcube_cmd("run", "--unknown-zero", "4", "--scene", "spring", "--hand", "push", "--duration", "1", "--stepped", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["homed"] is True and s["homing"]["method"] == "stops" and s["max_torque_nm"] > 0.05, s
    r = rcube_cmd("run", "--unknown-zero", "4", "--no-home", "--scene", "spring", "--hand", "push", "--duration", "1",
                  "--stepped", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["homed"] is False and s["homing"] is None and s["max_torque_nm"] == 0.0, s
    assert "homing is off" in r.stderr


def test_the_winding_model_through_the_api_follows_its_analytic_solution():
    dev = rcube.Device.prototype()
    th, m = dev.params["thermal"], dev.params["motors"]
    # A torque step held: T(t) = T_ss + (T_amb − T_ss) e^(−t/τ), sampled at 1 ms.
    tau = np.tile([1.5, 0.0, -0.8], (20_000, 1))
    got = dev.winding_temperature(tau, 1e-3)
    t = np.arange(1, 20_001) * 1e-3
    for k, x in enumerate((1.5, 0.0, -0.8)):
        ss = th["ambient"] + th["thermal_resistance"] * th["winding_resistance"] * (x / m["torque_constant"]) ** 2
        np.testing.assert_allclose(got[:, k], ss + (th["ambient"] - ss) * np.exp(-t / th["time_constant"]), rtol=1e-12)
    lim = dev.thermal_torque_limit([25.0, th["max_winding"] - th["derate_band"], th["max_winding"], 200.0])
    np.testing.assert_array_equal(lim, [m["peak_torque"], m["peak_torque"], m["continuous_torque"], m["continuous_torque"]])
    with pytest.raises(ValueError, match=r"torque\[1, 2\]"):
        dev.winding_temperature([[0, 0, 0], [0, 0, np.nan]], 1e-3)
    with pytest.raises(ValueError, match="dt"):
        dev.winding_temperature(tau[:2], 0.0)


def test_the_figure_9_motion_runs_unclipped_and_reports_the_windings():
    r = rcube_cmd("run", "--scene", "free", "--hand", "sine:axis=x,amplitude=0.02,freq=7", "--feedforward",
                  "--max-force", "40", "--duration", "2", "--stepped", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["torque_limited_ticks"] == 0 and s["force_limited_ticks"] == 0, s
    assert s["max_torque_nm"] > 0.9 and s["thermal_limited_s"] == 0.0
    assert 25.0 < s["max_winding_temp_c"] < 110.0
    # The old clamp to the continuous rating cuts it.
    r = rcube_cmd("run", "--scene", "free", "--hand", "sine:axis=x,amplitude=0.02,freq=7", "--feedforward",
                  "--max-force", "40", "--max-torque", "0.6", "--duration", "2", "--stepped", "--json")
    assert json.loads(r.stdout)["torque_limited_ticks"] > 1000


def test_a_miswired_twin_is_refused_before_a_session_and_caught_in_one_that_waives_the_checks():
    # The attack's case: `rcube run --miswire reversed_motor=2 --scene wall --hand push` ran with
    # faults: [] while the hand felt 8.9 N. The self-test now runs first and refuses it.
    base = ("run", "--miswire", "reversed_motor=2", "--scene", "wall", "--hand", "push", "--duration", "1",
            "--stepped", "--json")
    r = rcube_cmd(*base)
    assert r.returncode == 2 and not r.stdout, r.stdout
    assert "the self-test before the session failed" in r.stderr and "motor 2" in r.stderr, r.stderr
    # Waived, the run-time check latches zero torque within 15 ms, naming the motor.
    r = rcube_cmd(*base, "--set", "startup_checks=waived")
    assert r.returncode == 0, r.stderr
    assert "startup_checks is waived" in r.stderr, r.stderr
    faults = json.loads(r.stdout)["faults"]
    assert [(f["kind"], f["motor"]) for f in faults] == [("motion_against_command", 2)], faults
    assert faults[0]["time_s"] <= 0.02
    # Through the API: the torque is zero from the fault on; a dead potentiometer is a fault too.
    s = rcube.Session(scene="wall", hand="push", duration=0.3, rate=2000, twin={"wiring": {"reversed_motor": 3}},
                      startup_checks="waived")
    s.run(realtime=False)
    t_fault = s.faults[0]["time_s"]
    assert s.faults[0]["kind"] == "motion_against_command" and s.faults[0]["motor"] == 3
    after = s.telemetry["scheduled"] > t_fault + 1e-9
    assert after.any() and np.all(s.telemetry["torque"][after] == 0.0)
    s = rcube.Session(scene="wall", hand="push", duration=0.1, rate=2000, twin={"wiring": {"dead_pot": 2}},
                      startup_checks="waived")
    s.run(realtime=False)
    assert [(f["kind"], f["motor"]) for f in s.faults] == [("dead_potentiometer", 2)], s.faults
    with pytest.raises(rcube.SettingError, match=r"^startup_checks = \"sometimes\": "):
        rcube.Session(startup_checks="sometimes")
