"""The Python API's contract: shapes, dtypes, layouts, errors that name the problem."""

import subprocess
import sys

import numpy as np
import pytest

import rcube
from conftest import ASYMMETRIC_TOML, random_states


def test_shapes_follow_the_input(dev):
    th, dth, ddth, f = random_states(dev, 7)
    assert dev.forward_kinematics(th[0]).shape == (3,)
    assert dev.forward_kinematics(th).shape == (7, 3)
    assert dev.jacobian(th[0]).shape == (3, 3)
    assert dev.jacobian(th).shape == (7, 3, 3)
    assert dev.mass_matrix(th).shape == (7, 3, 3)
    assert dev.inverse_dynamics(th, dth, ddth).shape == (7, 3)
    assert isinstance(dev.kinetic_energy(th[0], dth[0]), float)
    assert dev.kinetic_energy(th, dth).shape == (7,)
    assert dev.leg_angles(th).shape == (7, 3, 2)
    assert dev.joint_points(th)["p4"].shape == (7, 3, 3)
    assert dev.body_poses(th[0])["link5_2"]["rotation"].shape == (3, 3)
    ik = dev.inverse_kinematics(dev.forward_kinematics(th))
    assert type(ik) is np.ndarray and ik.dtype == np.float64 and ik.shape == (7, 3)
    assert dev.inverse_dynamics_parts(th, dth, ddth)["newton_euler"].shape == (7, 3)
    assert dev.gravity_torque_parts(th[0])["legs_in_plane"].shape == (3,)


def test_any_layout_and_dtype(dev):
    th, dth, ddth, f = random_states(dev, 40)
    want = dev.inverse_dynamics(th, dth, ddth, force=f)
    fortran = np.asfortranarray(th)
    strided = np.repeat(th, 2, axis=0)[::2]
    assert not fortran.flags.c_contiguous and not strided.flags.c_contiguous
    np.testing.assert_array_equal(dev.inverse_dynamics(fortran, dth, ddth, force=f), want)
    np.testing.assert_array_equal(dev.inverse_dynamics(strided, dth, ddth, force=f), want)
    np.testing.assert_allclose(dev.forward_kinematics(th.astype(np.float32)),
                               dev.forward_kinematics(th.astype(np.float32).astype(np.float64)), atol=0)
    np.testing.assert_array_equal(dev.forward_kinematics([0, 0, 0]), [0.233] * 3)
    # a single (3,) force next to a batch is broadcast
    f0 = np.array([0.1, -0.2, 0.3])
    np.testing.assert_array_equal(dev.inverse_dynamics(th, dth, ddth, force=f0),
                                  dev.inverse_dynamics(th, dth, ddth, force=np.tile(f0, (40, 1))))


def test_force_none_and_gravity_flag(dev):
    th, dth, ddth, f = random_states(dev, 10)
    np.testing.assert_array_equal(dev.inverse_dynamics(th, dth, ddth),
                                  dev.inverse_dynamics(th, dth, ddth, force=np.zeros(3)))
    np.testing.assert_allclose(dev.inverse_dynamics(th, dth, ddth) - dev.inverse_dynamics(th, dth, ddth, gravity=False),
                               dev.gravity_torque(th), atol=1e-14)


@pytest.mark.parametrize("bad, match", [
    (np.zeros(4), r"theta must have shape \(3,\) or \(N, 3\), got \(4,\)"),
    (np.zeros((2, 2)), r"got \(2, 2\)"),
    (np.zeros((2, 3, 1)), r"got \(2, 3, 1\)"),
])
def test_wrong_shapes(dev, bad, match):
    with pytest.raises(ValueError, match=match):
        dev.forward_kinematics(bad)


def test_mismatched_batches(dev):
    with pytest.raises(ValueError, match="same length"):
        dev.inverse_dynamics(np.zeros((4, 3)), np.zeros((5, 3)), np.zeros((4, 3)))


def test_non_finite_inputs_are_named(dev):
    th = np.zeros((5, 3))
    th[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"theta\[3, 1\] is NaN: inputs must be finite"):
        dev.gravity_torque(th)
    with pytest.raises(ValueError, match=r"dtheta\[2\] is inf"):
        dev.inverse_dynamics(np.zeros(3), [0, 0, np.inf], np.zeros(3))
    with pytest.raises(ValueError, match=r"force\[0, 0\] is -inf"):
        dev.inverse_dynamics(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), force=[[-np.inf, 0, 0], [0, 0, 0]])
    with pytest.raises(TypeError, match="theta must be an array of numbers"):
        dev.forward_kinematics(["a", "b", "c"])


def test_inverse_kinematics_outside_the_workspace(dev):
    with pytest.raises(ValueError, match=r"point \(294\.0+, 233\.0+, 233\.0+\) mm \(R frame\) is outside the workspace: "
                                         r"its U1 coordinate 294\.0+ mm is not in \[173\.0+, 293\.0+\] mm"):
        dev.inverse_kinematics([0.294, 0.233, 0.233])
    pts = np.full((4, 3), 0.233)
    pts[2, 2] = 0.17
    with pytest.raises(ValueError, match=r"^state 2: point .* U3 coordinate 170\.0+ mm .* joint limit ±67\.38"):
        dev.inverse_kinematics(pts)
    # the boundary itself is inside
    assert np.isfinite(dev.inverse_kinematics([0.293, 0.173, 0.233])).all()


def test_a_leg_that_cannot_be_assembled_is_an_error_not_nan(dev):
    # θ far past the joint limits pulls p_i3 and p_i5 apart beyond l4 + l5 for some leg
    with pytest.raises(ValueError, match=r"leg \d cannot be assembled"):
        dev.inverse_dynamics(np.array([np.pi, np.pi / 2, np.pi / 2]), np.zeros(3), np.zeros(3))


def test_device_files(tmp_path, asym):
    assert asym.name == "asymmetric test device"
    assert asym.params["legs"][1]["m4"] == pytest.approx(0.060)
    assert asym.params["legs"][0]["m4"] == pytest.approx(0.0441)
    assert asym.params["legs"][2]["l1"] == pytest.approx(0.070)
    p = tmp_path / "asym.toml"
    p.write_text(ASYMMETRIC_TOML)
    d = rcube.Device.from_toml(p)
    th = random_states(d, 5)[0]
    np.testing.assert_array_equal(d.gravity_torque(th), asym.gravity_torque(th))
    # to_toml writes a file that loads back into the same device
    again = rcube.Device.from_toml_str(asym.to_toml(), "round trip")
    np.testing.assert_array_equal(again.mass_matrix(th), asym.mass_matrix(th))
    assert again.params == asym.params


@pytest.mark.parametrize("edit, match", [
    (("m4_g = 44.1", "m4_g = -1.0"), r"bad\.toml: leg1\.m4_g = -1: must be positive"),
    (("m4_g = 44.1", "m4g = 44.1"), r"(?s)bad\.toml: TOML parse error at line 24.*m4g = 44\.1.*unknown field `m4g`"),
    (("l5_mm = 155.0", "l5_mm = nan"), r"leg1\.l5_mm = NaN: must be a finite number"),
    (("[leg2]\ns_mm = 240.0", "[leg2]\ns_mm = 240.0\ni4_kg_mm2 = 0.0"), r"leg2\.i4_kg_mm2 = 0: must be positive"),
    (("workspace_mm = 110.0", "workspace_mm = 131.0"), r"leg 1: the crank cannot reach the workspace: workspace_mm = 131"),
    (("format_version = 1", "format_version = 2"), r"format_version = 2 is not supported"),
    (("l3_mm = 65.0", "l3_mm = 66.0"), r"leg1\.l3_mm = 66: must equal l1_mm = 65"),
    (("i5_kg_mm2 = 165.96\n", ""), r"leg1\.i5_kg_mm2: missing"),
    (("l5_mm = 155.0", "l5_mm = 120.0"), r"leg \d: \|p_\d5 − p_\d3\| = .* mm at the workspace point \(.*\) mm \(R frame\)"),
])
def test_bad_device_files_are_named(tmp_path, edit, match):
    old, new = edit
    assert old in ASYMMETRIC_TOML
    p = tmp_path / "bad.toml"
    p.write_text(ASYMMETRIC_TOML.replace(old, new, 1))
    with pytest.raises(ValueError, match=match):
        rcube.Device.from_toml(p)


def test_missing_device_file(tmp_path):
    with pytest.raises(OSError, match="nothere.toml"):
        rcube.Device.from_toml(tmp_path / "nothere.toml")


def test_prototype_needs_no_file(tmp_path):
    """Device.prototype() works from anywhere: the device file ships inside the package."""
    code = "import rcube; d = rcube.Device.prototype(); print(d.name, d.forward_kinematics([0, 0, 0])[0])"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "R-CUBE prototype 0.233"
    assert "format_version = 1" in rcube.Device.prototype_toml()


def test_optional_sections(tmp_path, dev):
    assert dev.params["motors"]["continuous_torque"] == pytest.approx(0.6)
    assert dev.params["motors"]["max_speed"] == pytest.approx(600 * np.pi / 30)
    assert dev.params["friction"] == {"viscous": 1e-3, "coulomb": 5e-3}
    assert dev.params["encoder_counts_per_turn"] == 20000
    assert dev.params["hall_pole_pairs"] == 14
    text = rcube.Device.prototype_toml()
    bad = text.replace("peak_torque_nm = 3.6", "peak_torque_nm = 0.5")
    with pytest.raises(ValueError, match=r"p\.toml: motors\.peak_torque_nm = 0\.5: must be at least continuous_torque_nm = 0\.6"):
        rcube.Device.from_toml_str(bad, "p.toml")
    with pytest.raises(ValueError, match=r"friction\.coulomb_nm = -1: must be zero or positive"):
        rcube.Device.from_toml_str(text.replace("coulomb_nm = 5.0e-3", "coulomb_nm = -1.0"), "p.toml")
    with pytest.raises(ValueError, match=r"motors\.max_speed_rpm: missing"):
        rcube.Device.from_toml_str(text.replace("max_speed_rpm = 600.0", ""), "p.toml")
    # sections are optional: a device without them has None
    assert rcube.Device.from_toml_str(ASYMMETRIC_TOML).params["motors"] is None


def test_a_batch_error_carries_its_row():
    dev = rcube.Device.prototype()
    th = np.zeros((5, 3))
    th[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"theta\[3, 1\] is NaN") as e:
        dev.gravity_torque(th)
    assert e.value.row == 3
    with pytest.raises(ValueError, match="outside the workspace") as e:
        dev.inverse_kinematics([[0.25, 0.2, 0.23], [0.30, 0.2, 0.23]])
    assert e.value.row == 1


@pytest.mark.parametrize("call, message", [
    (lambda d: d.forward_kinematics([0, 0, 1j]), "theta must be real numbers"),
    (lambda d: d.handle_pose(np.zeros((3, 3)), np.full((2, 3), 2.5)), "batches of one length"),
    (lambda d: d.to_world([1, 2]), r"v must have shape \(\.\.\., 3\)"),
    (lambda d: rcube.link_length(-1, 2), "side must be a positive finite number, got -1.0"),
    (lambda d: rcube.link_length(float("nan"), 2), "side must be a positive finite number, got nan"),
    (lambda d: rcube.total_sweep(0.12, 0), "l1 must be a positive finite number"),
])
def test_inputs_that_would_lose_information_or_mean_nothing_are_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call(rcube.Device.prototype())
