"""One session schema, the runtime's: Python reads it (`rcube.schema.load`), maps the Session's
keywords onto it and leaves every check to the runtime; the CLI builds its help and `--set`
from it. A setting added to a copy of the schema reaches the Session, the CLI's help and the
refusals with no Python edit, and every refusal of a hostile setting names its key path, its
value and the rule, through `rcube.Session` and through `rcube run`."""

from __future__ import annotations

import copy
import subprocess
import sys

import pytest

import rcube
from rcube import cli, schema
from test_hostile import SETTINGS

DEV = rcube.Device.prototype()


def rcube_cmd(*args):
    return subprocess.run([sys.executable, "-m", "rcube", *args], capture_output=True, text=True, timeout=120)


def test_the_schema_has_each_setting_s_type_default_unit_range_and_help():
    s = schema.load(DEV)
    f = schema.lookup(s, "safety.max_force")
    assert (f["type"], f["unit"], f["exclusiveMinimum"], f["default"]) == ("number", "N", 0, 4.0)
    assert f["description"].startswith("Largest force applied to the hand")
    rate = schema.lookup(s, "servo.rate_hz")
    assert (rate["minimum"], rate["maximum"], rate["default"]) == (100.0, 100000.0, 10000.0)
    # Through the backend's twin variant, with the device's defaults.
    assert schema.lookup(s, "backend.twin.hand")["default"] == "free"
    assert schema.lookup(s, "backend.twin.arm.mass")["unit"] == "kg"
    assert schema.lookup(s, "safety.max_torque")["default"] == [DEV.params["motors"]["peak_torque"]] * 3
    assert schema.lookup(s, "safety.no_such_setting") is None
    paths = [p for p, _ in schema.leaves(s)]
    assert "safety.stop_ramp" in paths and "backend.twin.faults.encoder_glitch.counts" in paths
    assert schema.describe(schema.lookup(s, "safety.stop_ramp")).endswith("more than 0 and at most 0.5 s; default 0.5")


def test_a_session_s_keywords_map_onto_the_schema_s_key_paths():
    s = rcube.Session(scene="spring", hand="push", rate=2000, safety={"max_force": 3.0}, twin={"max_step": 1e-4},
                      arm={"mass": 0.3}, fifo=False, spin_us=20, settings={"safety": {"wall_margin": 0.002}})
    cfg = s.runtime_config(realtime=True)
    assert cfg["servo"] == {"rate_hz": 2000}
    assert cfg["backend"]["twin"]["hand"] == "push" and cfg["backend"]["twin"]["max_step"] == 1e-4
    assert cfg["backend"]["twin"]["arm"] == {"mass": 0.3}
    assert cfg["safety"] == {"max_force": 3.0, "wall_margin": 0.002}
    assert cfg["realtime"]["fifo_priority"] is None and cfg["realtime"]["spin"] == pytest.approx(20e-6)
    assert rcube.Session(hand="hold").runtime_config(realtime=False)["realtime"] is None


def test_a_setting_added_to_a_copy_of_the_schema_reaches_the_session_the_help_and_the_refusals(monkeypatch, capsys):
    extended = copy.deepcopy(schema.load(DEV))
    extended["properties"]["safety"]["properties"]["max_jerk"] = {
        "type": "number", "exclusiveMinimum": 0, "maximum": 1e4, "unit": "m/s³",
        "description": "The largest jerk of the handle.", "default": 100.0,
    }
    monkeypatch.setattr(schema, "load", lambda device: extended)
    # The Session sends it, as any safety setting, and the schema's rule refuses a bad value.
    s = rcube.Session(hand="hold", safety={"max_jerk": 50.0})
    assert s.runtime_config()["safety"]["max_jerk"] == 50.0
    with pytest.raises(rcube.SettingError) as e:
        rcube.Session(hand="hold", safety={"max_jerk": 2e6})
    assert (e.value.key, e.value.value, e.value.rule) == ("safety.max_jerk", "2000000", "more than 0 and at most 10000 m/s³")
    with pytest.raises(rcube.SettingError, match=r"^safety\.max_jerk = -1: more than 0 and at most 10000 m/s³$"):
        rcube.Session(settings={"safety": {"max_jerk": -1}})
    # The CLI's help lists it with its help, range, unit and default.
    with pytest.raises(SystemExit):
        cli.main(["run", "--help"])
    out = capsys.readouterr().out
    assert "safety.max_jerk\n      The largest jerk of the handle; more than 0 and at most 10000 m/s³; default 100" in out
    # And `rcube run --set` refuses a bad value in one line naming key, value and rule.
    assert cli.main(["run", "--stepped", "--duration", "0.01", "--set", "safety.max_jerk=2e6"]) == 2
    err = capsys.readouterr().err
    assert err == "rcube: error: safety.max_jerk = 2000000: more than 0 and at most 10000 m/s³\n"


def test_the_runtime_s_own_schema_refuses_a_setting_it_does_not_have():
    with pytest.raises(rcube.SettingError) as e:
        rcube.Session(safety={"max_jerk": 50.0})
    assert e.value.key == "safety.max_jerk" and e.value.rule.startswith("unknown setting: use one of ")
    assert "max_force" in e.value.rule


@pytest.mark.parametrize("safety,key,value,rule", SETTINGS, ids=[f"cli: {list(c[0])[0]}={list(c[0].values())[0]}"
                                                                 for c in SETTINGS])
def test_every_hostile_setting_is_refused_by_rcube_run_naming_key_value_and_rule(safety, key, value, rule):
    (k, v), = safety.items()
    text = {float("inf"): "inf"}.get(v, repr(v)) if isinstance(v, float) else str(v)
    if k == "max_torque":
        text = f"[{v}, {v}, {v}]"
    r = rcube_cmd("run", "--stepped", "--duration", "0.01", "--set", f"safety.{k}={text}")
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("rcube: error:")]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"rcube: error: {key} = {value}: {rule}"), lines[0]


def test_the_run_help_shows_the_schema_s_defaults_units_and_ranges():
    r = rcube_cmd("run", "--help")
    assert r.returncode == 0
    help_text = " ".join(r.stdout.split())
    assert "--rate HZ The servo rate (Hz): below 100 Hz" in help_text
    assert "at least 100 and at most 100000 Hz; default 10000" in help_text
    assert "safety.overrun_fraction" in r.stdout and "more than 0 and less than 1; default 0.2" in help_text


def test_homing_and_self_test_settings_are_refused_by_their_key_path():
    s = rcube.Session(twin={"unknown_zero_seed": 1})
    with pytest.raises(rcube.SettingError) as e:
        s.home(torque=3.0)
    assert str(e.value) == "homing.torque = 3: more than 0 and at most 1 N·m"
    with pytest.raises(rcube.SettingError, match=r"^selftest\.homing\.speed = 9: below max_speed, 5 rad/s$"):
        s.selftest(homing={"speed": 9.0})
