"""The `rcube` command as a user runs it."""

import json
import shutil
import subprocess
import sys

import numpy as np
import pytest

import rcube
from conftest import ASYMMETRIC_TOML


def rcube_cmd(*args, cwd=None):
    exe = shutil.which("rcube") or str(__import__("pathlib").Path(sys.executable).parent / "rcube")
    return subprocess.run([exe, *args], capture_output=True, text=True, cwd=cwd)


def test_info_prints_the_summary():
    r = rcube_cmd("info")
    assert r.returncode == 0, r.stderr
    assert "R-CUBE prototype" in r.stdout
    assert "theta_T = 134.76, 134.76, 134.76 deg" in r.stdout
    assert "U1 173.0..293.0 mm" in r.stdout


def test_info_json_agrees_with_the_api(dev):
    r = rcube_cmd("info", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["theta_total_deg"][0] == pytest.approx(134.76, abs=0.005)
    th = dev.inverse_kinematics(np.array(s["gravity_max_at_mm"]) * 1e-3)
    assert np.abs(dev.gravity_torque(th)).max() == pytest.approx(s["gravity_max_torque_nm"], rel=1e-12)
    np.testing.assert_allclose(s["gravity_torque_center_nm"], dev.gravity_torque(np.zeros(3)), rtol=1e-15)


def test_info_on_another_device(tmp_path, asym):
    p = tmp_path / "asym.toml"
    p.write_text(ASYMMETRIC_TOML)
    r = rcube_cmd("info", "--device", str(p), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["name"] == "asymmetric test device"
    assert s["l1_mm"] == pytest.approx([65.0, 65.0, 70.0])
    np.testing.assert_allclose(s["gravity_torque_center_nm"], asym.gravity_torque(np.zeros(3)), rtol=1e-15)


def test_bad_device_file_is_a_clear_error(tmp_path):
    p = tmp_path / "typo.toml"
    p.write_text(ASYMMETRIC_TOML.replace("m5_g = 61.3", "m5_g = 0"))
    r = rcube_cmd("info", "--device", str(p))
    assert r.returncode == 2
    assert "typo.toml" in r.stderr and "leg1.m5_g = 0: must be positive" in r.stderr
    assert r.stdout == ""


def test_device_file_command_round_trips(tmp_path):
    r = rcube_cmd("device-file")
    assert r.returncode == 0
    p = tmp_path / "proto.toml"
    p.write_text(r.stdout)
    d = rcube.Device.from_toml(p)
    np.testing.assert_array_equal(d.mass_matrix([0.1, 0.2, 0.3]), rcube.Device.prototype().mass_matrix([0.1, 0.2, 0.3]))
