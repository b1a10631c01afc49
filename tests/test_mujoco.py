"""rcube against MuJoCo: the projection check (docs/MODEL.md §6), the MJCF export, the
forward-simulation check and the side-by-side benchmark."""

import json
import subprocess
import sys

import numpy as np
import pytest

import rcube
from conftest import ROOT

mujoco = pytest.importorskip("mujoco")

from rcube.mujoco.closure import JOINTS, LoopClosure  # noqa: E402
from rcube.mujoco.mjcf import load_model  # noqa: E402
from rcube.mujoco.simulate import simulate_tracking  # noqa: E402
from rcube.mujoco.verify import OpenTree, random_states, verify  # noqa: E402

CI_STATES = 10000  # the accuracy goal: >= 10000 states per device


def rcube_cli(*args, check=True):
    r = subprocess.run([sys.executable, "-m", "rcube", *args], capture_output=True, text=True, cwd=ROOT)
    if check and r.returncode not in (0, 1):
        raise AssertionError(r.stderr)
    return r


@pytest.fixture(params=["dev", "asym_file", "asym"])
def any_dev(request):
    return request.getfixturevalue(request.param)


# -- the projection check ----------------------------------------------------------------------
def test_verify_passes(any_dev):
    r = verify(any_dev, states=CI_STATES)
    assert r["passed"], r["failures"]
    assert r["states"] == CI_STATES
    assert r["max_abs_error_nm"] <= 1e-12
    assert r["rms_error_nm"] <= r["max_abs_error_nm"]
    assert max(r["per_motor"]["max_abs_error_nm"]) == r["max_abs_error_nm"]
    assert r["closure_residual_m"] <= 1e-12
    assert r["body_pose_residual"] <= 1e-12
    assert r["model_problems"] == []
    names = [t["name"] for t in r["trajectories"]]
    assert names == ["x_world_7hz_4cm", "u1_worst_4cm_7hz", "u1_worst_2cm_7hz", "u1_worst_4cm_14hz", "u1_worst_4cm_21hz"]
    for t in r["trajectories"]:
        assert t["motions"] == (1 if t["name"].startswith("x_world") else 27)
        assert t["relative_error"] <= 1e-12
    # the fast motions reach torques of order ten N·m
    assert r["trajectories"][-1]["max_abs_torque_nm"] > 10.0


@pytest.mark.parametrize("old, new", [
    ("m4_g = 44.1", "m4_g = 44.541"),  # 1 % more mass on every link i4
    ("coupler_joint_mm = [40.0, 130.0]", "coupler_joint_mm = [40.0, 131.0]"),  # p_i3 moved by 1 mm
    ("rotor_kg_mm2 = 164.65", "rotor_kg_mm2 = 164.66"),  # 6e-5 relative on the rotors
])
def test_verify_fails_when_the_analytic_side_is_changed(dev, old, new):
    """One parameter changed on the analytic side only: the check must see it."""
    text = rcube.Device.prototype_toml()
    assert old in text
    changed = rcube.Device.from_toml_str(text.replace(old, new))
    r = verify(dev, analytic=changed, states=500, trajectories=False)
    assert not r["passed"]
    assert r["max_abs_error_nm"] > 1e-6
    assert any("random states" in f for f in r["failures"])
    # the MuJoCo side still closes its loops: the failure is the torques'
    assert r["closure_residual_m"] <= 1e-12


def test_chosen_inertias_do_not_enter(dev):
    """The principal moments about the non-rotation axes (off_axis) and the rotational inertia of
    the translating coupler and platform (point_radius) are not in the device file: they must not
    change the torques."""
    th, dth, ddth = random_states(LoopClosure(dev.params), 300, seed=3)
    base = OpenTree(dev).evaluate(th, dth, ddth, kinematics=False)["tau"]
    for kw in ({"off_axis": 0.95}, {"off_axis": 0.51}, {"point_radius": 0.05}):
        other = OpenTree(dev, **kw).evaluate(th, dth, ddth, kinematics=False)["tau"]
        assert np.abs(other - base).max() < 1e-13, kw


def test_world_frame_model_gives_the_same_torques(asym_file):
    closure = LoopClosure(asym_file.params)
    th, dth, ddth = random_states(closure, 300, seed=4)
    tree_w = OpenTree(asym_file, frame="world")
    assert tree_w.problems == []
    rw = tree_w.evaluate(th, dth, ddth)
    tau = asym_file.inverse_dynamics(th, dth, ddth)
    assert np.abs(rw["tau"] - tau).max() < 1e-12
    assert rw["body_pose_residual"].max() < 1e-12
    assert rw["closure_position_m"].max() < 1e-12


def test_closure_residuals_are_mujocos_site_velocities_and_accelerations(asym_file):
    """The velocity and acceleration closure of `verify` (from cvel, cacc) is what MuJoCo's
    mj_objectVelocity / mj_objectAcceleration give for the two sites of each cut."""
    tree = OpenTree(asym_file)
    m, d = tree.model, tree.data
    th, dth, ddth = random_states(tree.closure, 5, seed=6)
    q, dq, ddq, _ = tree.tree_state(th, dth, ddth)
    res = tree.evaluate(th, dth, ddth)
    for k in range(5):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[k], dq[k], ddq[k]
        mujoco.mj_inverse(m, d)
        mujoco.mj_rnePostConstraint(m, d)
        for leg in range(3):
            v, a = [], []
            for sid in (tree.site["leg"][leg], tree.site["platform"][leg]):
                vel, acc = np.zeros(6), np.zeros(6)
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, sid, vel, 0)
                mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_SITE, sid, acc, 0)
                v.append(vel[3:])
                a.append(acc[3:])
            assert np.linalg.norm(v[0]) > 0.01  # a moving point, not a trivial zero
            assert np.linalg.norm(v[0] - v[1]) == pytest.approx(res["closure_velocity_m_s"][k, leg], abs=1e-14)
            assert np.linalg.norm(a[0] - a[1]) == pytest.approx(res["closure_acceleration_m_s2"][k, leg], abs=1e-11)


def test_open_tree_has_nothing_but_the_mechanism(dev):
    tree = OpenTree(dev)
    m = tree.model
    assert tree.problems == []
    assert m.nv == 18 and m.neq == 0 and m.nu == 0
    assert [m.joint(j).name for j in range(m.njnt)] == list(JOINTS)
    total = dev.params["platform_mass"] + sum(leg[k] for leg in dev.params["legs"] for k in ("m1", "m2", "m3", "m4", "m5"))
    assert m.body_mass.sum() == pytest.approx(total, rel=1e-15)
    for i, leg in enumerate(dev.params["legs"]):
        assert m.dof_armature[m.joint(f"crank{i + 1}").dofadr[0]] == leg["rotor"]


def test_closure_kinematics(asym_file):
    """G = ∂q/∂θ and q̈ = G θ̈ + Ġ θ̇ against finite differences; leg angles as rcube's."""
    c = LoopClosure(asym_file.params)
    th, dth, ddth = random_states(c, 20, seed=5)
    s = c(th, dth, ddth)
    h = 1e-6
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fd = (c(th + e).q - c(th - e).q) / (2 * h)
        np.testing.assert_allclose(s.G[:, :, j], fd, atol=1e-8)
    # along θ(t) = θ + θ̇ t + θ̈ t²/2: d/dt q̇ at t = 0 is q̈
    v = lambda t: c(th + dth * t + ddth * t * t / 2, dth + ddth * t).dq  # noqa: E731
    np.testing.assert_allclose(s.ddq, (v(h) - v(-h)) / (2 * h), rtol=1e-6, atol=1e-4)
    np.testing.assert_allclose(s.alpha, asym_file.leg_angles(th), atol=1e-13)
    np.testing.assert_allclose(s.wrist, asym_file.forward_kinematics(th), atol=1e-15)


def test_base_frame_is_c_wr(asym_file):
    """The base body's orientation, as MuJoCo compiles it from the axes written, is C(W,R)."""
    for dev in (asym_file, rcube.Device.prototype()):
        m = load_model(dev, frame="world")
        r = np.zeros(9)
        mujoco.mju_quat2Mat(r, m.body("base").quat)
        np.testing.assert_allclose(r.reshape(3, 3), dev.C_WR, atol=1e-15)


# -- the command line --------------------------------------------------------------------------
def test_verify_json_schema():
    r = rcube_cli("verify", "--states", "300", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)  # exactly one JSON object, nothing else on stdout
    assert isinstance(out, dict)
    assert r.stdout.strip().startswith("{") and r.stdout.strip().endswith("}")
    assert "verify:" in r.stderr  # progress goes to stderr
    assert out["engine"] == "MuJoCo"
    assert out["mujoco_version"] == mujoco.__version__
    assert out["states"] == 300
    for key in ("max_abs_error_nm", "rms_error_nm", "closure_residual_m"):
        assert isinstance(out[key], float) and 0 <= out[key] < 1e-12
    assert len(out["per_motor"]["max_abs_error_nm"]) == 3 and len(out["per_motor"]["rms_error_nm"]) == 3
    assert {t["name"] for t in out["trajectories"]} >= {"x_world_7hz_4cm", "u1_worst_4cm_21hz"}
    assert all("relative_error" in t for t in out["trajectories"])
    assert out["passed"] is True and out["failures"] == []


def test_verify_exit_codes(tmp_path):
    r = rcube_cli("verify", "--states", "50", "--no-trajectories", "--tol", "1e-30")
    assert r.returncode == 1
    assert "FAIL" in r.stdout and "random states: max error" in r.stdout
    r = rcube_cli("verify", "--states", "50", "--no-trajectories", "--device", str(ROOT / "devices/asymmetric.toml"))
    assert r.returncode == 0 and "PASS" in r.stdout
    r = rcube_cli("verify", "--device", str(tmp_path / "missing.toml"), check=False)
    assert r.returncode == 2 and "rcube: error:" in r.stderr


# -- export-mjcf -------------------------------------------------------------------------------
def _wrist_drift(m, dev, ctrl_fn, seconds):
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    crank = [m.joint(f"crank{k}").qposadr[0] for k in (1, 2, 3)]
    p0 = d.site("wrist").xpos.copy()
    drift = 0.0
    for _ in range(int(round(seconds / m.opt.timestep))):
        d.ctrl[:] = ctrl_fn(d.qpos[crank])
        mujoco.mj_step(m, d)
        drift = max(drift, np.linalg.norm(d.site("wrist").xpos - p0))
    return drift


@pytest.mark.parametrize("which", ["dev", "asym_file"])
def test_export_mjcf(tmp_path, request, which):
    dev = request.getfixturevalue(which)
    out = tmp_path / "device.xml"
    args = ["export-mjcf", "-o", str(out)] + ([] if which == "dev" else ["--device", str(ROOT / "devices/asymmetric.toml")])
    r = rcube_cli(*args)
    assert r.returncode == 0, r.stderr
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nu == 3 and [m.actuator(k).name for k in range(3)] == ["motor1", "motor2", "motor3"]
    assert m.neq == 6
    np.testing.assert_array_equal(m.opt.gravity, [0.0, 0.0, -dev.params["gravity"]])
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    # loops closed at the initial pose, the wrist where rcube has it (W)
    for k in (1, 2, 3):
        assert np.linalg.norm(d.site(f"leg{k}_p5").xpos - d.site(f"platform_p5_{k}").xpos) < 1e-15
        assert np.linalg.norm(d.site(f"leg{k}_crank3_tip").xpos - d.site(f"leg{k}_coupler_back").xpos) < 1e-15
    np.testing.assert_allclose(d.site("wrist").xpos, dev.forward_kinematics(np.zeros(3), frame="world"), atol=1e-15)
    if d.nefc:
        assert np.abs(d.efc_pos).max() < 1e-15
    np.testing.assert_allclose(d.ctrl, dev.gravity_torque(np.zeros(3)), rtol=1e-15)
    # under rcube's gravity compensation (evaluated at the measured crank angles) it stays still;
    # with no torque it falls (to the joint limits)
    assert _wrist_drift(m, dev, dev.gravity_torque, 1.0) < 5e-5
    assert _wrist_drift(m, dev, lambda th: np.zeros(3), 1.0) > 0.02
    # the keyframe's constant torque holds too while the unstable equilibrium's drift is small
    # (gravity's negative stiffness: it grows about e-fold in 0.3 s)
    assert _wrist_drift(m, dev, lambda th: dev.gravity_torque(np.zeros(3)), 0.3) < 1e-5


def test_export_mjcf_to_stdout_and_open_tree():
    r = rcube_cli("export-mjcf", "--open-tree", "--frame", "device")
    assert r.returncode == 0
    m = mujoco.MjModel.from_xml_string(r.stdout)
    assert m.neq == 0 and m.nu == 0 and m.nv == 18


# -- the forward-simulation check ------------------------------------------------------------------
def test_simulation_tracks_with_feedforward(dev):
    ff = simulate_tracking(dev, timestep=1e-3, duration=0.3)
    assert ff["wrist_max_mm"] < 0.02  # 20 µm; about 6 µm at 1 ms
    assert ff["pd_share"] < 1e-3
    assert ff["loop_violation_max_mm"] < 0.02
    fine = simulate_tracking(dev, timestep=2.5e-4, duration=0.3)
    assert fine["wrist_max_mm"] < ff["wrist_max_mm"] / 4  # falls with the step
    pd = simulate_tracking(dev, timestep=1e-3, duration=0.3, feedforward=False)
    assert pd["wrist_max_mm"] > 100 * ff["wrist_max_mm"]  # the weak PD alone does not track


def test_verify_with_simulation_cli():
    r = rcube_cli("verify", "--states", "100", "--no-trajectories", "--simulate", "--simulate-duration", "0.15", "--json")
    assert r.returncode == 0, r.stdout[-2000:]
    out = json.loads(r.stdout)
    sim = out["simulation"]
    assert [run["timestep_s"] for run in sim["runs"]] == [1e-3, 2.5e-4, 1e-4]
    assert sim["passed"] and sim["pd_only"]["feedforward"] is False
    assert sim["runs"][0]["settings"]["integrator"] == "RK4"


# -- bench and imports -----------------------------------------------------------------------------
def test_bench_side_by_side(dev):
    from rcube.bench import format_side_by_side, mujoco_run, side_by_side

    mj = mujoco_run(dev, n=300, repeats=1)
    assert mj["installed"] and mj["closed_chain"]["max_abs_diff_from_rcube_nm"] < 1e-12
    r = {"inverse_dynamics": {"ns_per_state": 100.0}, "inverse_dynamics_single_call_us": 1.0}
    s = side_by_side(dev, r, mj)
    assert s["ratios"]["mj_inverse_alone / rcube_batched"] == pytest.approx(mj["mj_inverse_alone"]["ns_per_state"] / 100)
    assert s["goal"]["met"] == (s["goal"]["ratio"] >= 50)
    text = format_side_by_side(s)
    assert "mj_inverse alone" in text and "Pinocchio" in text and "goal" in text
    if not mj["pinocchio"]["installed"]:
        assert "not installed" in text
    else:
        assert mj["pinocchio"]["closed_chain"]["max_abs_diff_from_rcube_nm"] < 1e-12


def test_bench_cli_json():
    r = rcube_cli("bench", "--states", "2000", "--mujoco-states", "200", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["side_by_side"]["mujoco"]["installed"] is True
    assert "mj_inverse_alone / rcube_batched" in out["side_by_side"]["ratios"]


def test_import_rcube_does_not_import_mujoco():
    code = "import sys, rcube, rcube.cli; rcube.cli.build_parser(); print('mujoco' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.stdout.strip() == "False", r.stderr
