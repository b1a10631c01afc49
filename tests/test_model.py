"""The model through the Python API: reference vectors, identities of MODEL.md §6, batches."""

import numpy as np
import pytest

import rcube
from conftest import random_states


def test_reference_vectors_single_and_batched(dev, vectors):
    states = vectors["states"]
    th = np.array([s["theta_rad"] for s in states])
    dth = np.array([s["dtheta_rad_s"] for s in states])
    ddth = np.array([s["ddtheta_rad_s2"] for s in states])
    f = np.array([s["force_R_N"] for s in states])
    tau = dev.inverse_dynamics(th, dth, ddth, force=f)
    for k, s in enumerate(states):
        np.testing.assert_allclose(tau[k], s["inverse_dynamics_Nm"], rtol=0, atol=1e-12)
        one = dev.inverse_dynamics(th[k], dth[k], ddth[k], force=f[k])
        assert one.shape == (3,)
        np.testing.assert_array_equal(one, tau[k])
        np.testing.assert_allclose(dev.gravity_torque(th[k]), s["gravity_torque_Nm"], rtol=0, atol=1e-13)
        np.testing.assert_allclose(dev.mass_matrix(th[k]), s["mass_matrix_kg_m2"], rtol=0, atol=1e-15)
        np.testing.assert_allclose(
            dev.inverse_dynamics(th[k], dth[k], ddth[k], gravity=False),
            s["inverse_dynamics_no_gravity_no_force_Nm"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dev.forward_kinematics(th[k]), s["wrist_R_m"], rtol=0, atol=1e-15)
        angles = dev.leg_angles(th[k])
        pts = dev.joint_points(th[k])
        for i, leg in enumerate(s["legs"]):
            np.testing.assert_allclose(angles[i], [leg["alpha1_rad"], leg["alpha2_rad"]], rtol=0, atol=1e-12)
            np.testing.assert_allclose(pts["p3"][i], leg["p3_m"], rtol=0, atol=1e-15)
            np.testing.assert_allclose(pts["p5"][i], leg["p5_m"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(dev.gravity, vectors["gravity_R_m_s2"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(dev.C_WR, vectors["C_WR"], rtol=0, atol=1e-15)


@pytest.mark.parametrize("which", ["dev", "asym"])
def test_batched_equals_single_state(which, request):
    d = request.getfixturevalue(which)
    th, dth, ddth, f = random_states(d, 25, seed=3)
    batch = {
        "fk": d.forward_kinematics(th),
        "jac": d.jacobian(th),
        "g": d.gravity_torque(th),
        "M": d.mass_matrix(th),
        "h": d.bias(th, dth),
        "id": d.inverse_dynamics(th, dth, ddth, force=f),
        "fd": d.forward_dynamics(th, dth, ddth * 1e-3, force=f),
        "ke": d.kinetic_energy(th, dth),
        "pe": d.potential_energy(th),
        "angles": d.leg_angles(th),
    }
    for k in range(len(th)):
        single = {
            "fk": d.forward_kinematics(th[k]),
            "jac": d.jacobian(th[k]),
            "g": d.gravity_torque(th[k]),
            "M": d.mass_matrix(th[k]),
            "h": d.bias(th[k], dth[k]),
            "id": d.inverse_dynamics(th[k], dth[k], ddth[k], force=f[k]),
            "fd": d.forward_dynamics(th[k], dth[k], ddth[k] * 1e-3, force=f[k]),
            "ke": d.kinetic_energy(th[k], dth[k]),
            "pe": d.potential_energy(th[k]),
            "angles": d.leg_angles(th[k]),
        }
        for name, v in single.items():
            assert np.shape(v) == np.shape(batch[name][k]), name
            np.testing.assert_array_equal(v, batch[name][k], err_msg=name)


@pytest.mark.parametrize("which", ["dev", "asym"])
def test_mass_matrix_is_the_acceleration_map(which, request):
    d = request.getfixturevalue(which)
    th, dth, ddth, f = random_states(d, 500, seed=4)
    M = d.mass_matrix(th)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-18)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    full = d.inverse_dynamics(th, dth, ddth, force=f)
    no_acc = d.inverse_dynamics(th, dth, np.zeros_like(ddth), force=f)
    np.testing.assert_allclose(full - no_acc, np.einsum("nij,nj->ni", M, ddth), rtol=1e-12, atol=1e-12)
    # h + τ_g + JᵀF is the zero-acceleration torque; forward dynamics inverts it.
    h = d.bias(th, dth)
    np.testing.assert_allclose(no_acc, h + d.gravity_torque(th) + d.task_torque(th, f), rtol=0, atol=1e-12)
    back = d.forward_dynamics(th, dth, full, force=f)
    np.testing.assert_allclose(back, ddth, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("which", ["dev", "asym"])
def test_power_balance_along_a_trajectory(which, request):
    """τ·θ̇ = d/dt (T + V) with F = 0, dE/dt by an 8th-order central difference."""
    d = request.getfixturevalue(which)
    rng = np.random.default_rng(7)
    amp = 0.4 * d.theta_max
    w = rng.uniform(5, 40, 3)
    ph = rng.uniform(0, 2 * np.pi, 3)
    c0 = rng.uniform(-0.3, 0.3, 3) * d.theta_max

    def state(t):
        t = np.asarray(t)[..., None]
        return (c0 + amp * np.sin(w * t + ph), amp * w * np.cos(w * t + ph), -amp * w * w * np.sin(w * t + ph))

    def energy(t):
        th, dth, _ = state(t)
        return d.kinetic_energy(th, dth) + d.potential_energy(th)

    t = np.linspace(0, 0.5, 200)
    th, dth, ddth = state(t)
    power = np.einsum("ni,ni->n", d.inverse_dynamics(th, dth, ddth), dth)
    hstep = 1e-4
    coef = [(1, 4 / 5), (2, -1 / 5), (3, 4 / 105), (4, -1 / 280)]
    dedt = sum(c * (energy(t + k * hstep) - energy(t - k * hstep)) for k, c in coef) / hstep
    scale = np.abs(power).max()
    assert scale > 1.0  # the trajectory is fast enough for the check to mean something
    assert np.abs(dedt - power).max() <= 1e-9 * scale


def test_cyclic_leg_symmetry(dev):
    th, dth, ddth, f = random_states(dev, 300, seed=5)
    perm = [2, 0, 1]  # θ' = (θ3, θ1, θ2) turns the mechanism into itself, one leg on
    tau = dev.inverse_dynamics(th, dth, ddth, force=f)
    tau_p = dev.inverse_dynamics(th[:, perm], dth[:, perm], ddth[:, perm], force=f[:, perm])
    np.testing.assert_allclose(tau_p, tau[:, perm], rtol=0, atol=1e-12)
    M, Mp = dev.mass_matrix(th), dev.mass_matrix(th[:, perm])
    np.testing.assert_allclose(Mp, M[:, perm][:, :, perm], rtol=0, atol=1e-17)


@pytest.mark.parametrize("which", ["dev", "asym"])
def test_gravity_torque_is_the_potential_gradient(which, request):
    d = request.getfixturevalue(which)
    th = random_states(d, 200, seed=6)[0]
    h = 1e-5
    fd = np.stack([(d.potential_energy(th + h * e) - d.potential_energy(th - h * e)) / (2 * h)
                   for e in np.eye(3)], axis=1)
    g = d.gravity_torque(th)
    np.testing.assert_allclose(g, fd, rtol=0, atol=1e-9 * np.abs(g).max())
    parts = d.gravity_torque_parts(th)
    np.testing.assert_allclose(parts["platform_and_legs_normal"] + parts["legs_in_plane"] + parts["parallelograms"],
                               parts["total"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(parts["total"], g, rtol=0, atol=1e-15)


def test_torque_parts_sum_and_meaning(dev):
    th, dth, ddth, f = random_states(dev, 100, seed=8)
    p = dev.inverse_dynamics_parts(th, dth, ddth, force=f)
    np.testing.assert_allclose(p["lagrangian"] + p["newton_euler"] + p["gravity"] + p["task"], p["total"],
                               rtol=0, atol=1e-13)
    np.testing.assert_allclose(p["total"], dev.inverse_dynamics(th, dth, ddth, force=f), rtol=0, atol=1e-13)
    np.testing.assert_allclose(p["gravity"], dev.gravity_torque(th), rtol=0, atol=1e-15)
    np.testing.assert_allclose(p["task"], dev.task_torque(th, f), rtol=0, atol=1e-15)
    # eq. (22) in the paper's own form, for identical legs
    L = dev.params["legs"][0]
    c, s = np.cos(th), np.sin(th)
    m = dev.params["platform_mass"] + L["m4"] + L["m5"]
    eq22 = (m * (ddth * c**2 - dth**2 * c * s) * L["l1"] ** 2
            + (L["rotor"] + L["i1"] + L["m1"] * L["lm1"] ** 2 + L["m2"] * L["l1"] ** 2
               + L["i3"] + L["m3"] * L["lm3"] ** 2) * ddth)
    np.testing.assert_allclose(p["lagrangian"], eq22, rtol=1e-13, atol=1e-15)
    # eq. (17) for the prototype's equal g_i: −g_i Σ m l_m (cos θ − sin θ)
    gi = dev.gravity[0]
    eq17 = -gi * (L["m1"] * L["lm1"] + L["m2"] * L["l1"] + L["m3"] * L["lm3"]) * (c - s)
    np.testing.assert_allclose(p["gravity_parallelograms"], eq17, rtol=1e-13, atol=1e-16)


def test_kinematics_round_trips(dev):
    th, dth, ddth, _ = random_states(dev, 400, seed=9)
    p = dev.forward_kinematics(th)
    np.testing.assert_allclose(dev.inverse_kinematics(p), th, rtol=0, atol=1e-12)
    v = dev.cartesian_velocity(th, dth)
    np.testing.assert_allclose(dev.joint_velocity(th, v), dth, rtol=1e-12, atol=1e-12)
    a = dev.cartesian_acceleration(th, dth, ddth)
    np.testing.assert_allclose(dev.joint_acceleration(th, dth, a), ddth, rtol=1e-12, atol=1e-9)
    h = 1e-6
    J = dev.jacobian(th)
    fd = np.stack([(dev.forward_kinematics(th + h * e) - dev.forward_kinematics(th - h * e)) / (2 * h)
                   for e in np.eye(3)], axis=2)
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-10)
    corners = dev.workspace_corners()
    np.testing.assert_allclose(np.abs(dev.inverse_kinematics(corners)), np.tile(dev.theta_max, (8, 1)), atol=1e-12)
    assert np.degrees(rcube.total_sweep(0.120, 0.065)) == pytest.approx(134.76, abs=0.005)
    assert rcube.link_length(0.120, np.radians(134.76)) == pytest.approx(0.065, abs=1e-5)


def test_world_frame_options(dev):
    th, dth, ddth, f = random_states(dev, 50, seed=10)
    C = dev.C_WR
    p_w = dev.forward_kinematics(th, frame="world")
    np.testing.assert_allclose(p_w, dev.forward_kinematics(th) @ C.T, atol=1e-15)
    np.testing.assert_allclose(dev.inverse_kinematics(p_w, frame="world"), th, atol=1e-12)
    f_w = f @ C.T
    np.testing.assert_allclose(dev.inverse_dynamics(th, dth, ddth, force=f_w, frame="world"),
                               dev.inverse_dynamics(th, dth, ddth, force=f), atol=1e-13)
    np.testing.assert_allclose(dev.jacobian(th, frame="world"), C @ dev.jacobian(th), atol=1e-15)
    # gravity in R is C(W,R)ᵀ (0, 0, −g), equal on the three axes for the prototype
    np.testing.assert_allclose(dev.gravity, C.T @ [0, 0, -9.81], atol=1e-15)
    np.testing.assert_allclose(dev.gravity, -9.81 / np.sqrt(3) * np.ones(3), atol=1e-14)
    # the workspace centre moved along x(W) maps to a motion of all three actuators (Figure 9)
    ex = dev.to_device([1, 0, 0])
    assert np.all(np.abs(ex) > 0.4)
    with pytest.raises(ValueError, match="frame"):
        dev.forward_kinematics(th, frame="W")


def test_static_torque_convention(dev):
    """F is the force the device applies to the hand: pushing up along z(W) needs τ = τ_g + JᵀF."""
    th = np.zeros(3)
    up = np.array([0.0, 0.0, 0.8])
    tau = dev.static_torque(th, up, frame="world")
    np.testing.assert_allclose(tau, dev.gravity_torque(th) + 0.065 * dev.to_device(up), atol=1e-15)
    assert np.all(tau > dev.gravity_torque(th))  # holding the mechanism up and pushing up add


def test_leg_reach_matches_spec(dev):
    for r in dev.leg_reach():
        assert r["min"] * 1e3 == pytest.approx(88.0, abs=0.05)
        assert r["max"] * 1e3 == pytest.approx(222.9, abs=0.05)
        lo, hi = r["singular_radii"]
        assert lo * 1e3 == pytest.approx(61.85) and hi * 1e3 == pytest.approx(248.15)
        for at, want in ((r["min_at"], r["min"]), (r["max_at"], r["max"])):
            th = dev.inverse_kinematics(at)  # inside the workspace
            pts = dev.joint_points(th)
            dist = np.linalg.norm(pts["p5"] - pts["p3"], axis=1)
            assert want == pytest.approx(dist[dev.leg_reach().index(r)], abs=1e-12)


def test_body_poses_are_rigid_and_consistent(dev):
    th = random_states(dev, 20, seed=11)[0]
    bodies = dev.body_poses(th)
    pts = dev.joint_points(th)
    for b in bodies.values():
        R = b["rotation"]
        np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-14)
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-14)
    for i in range(3):
        np.testing.assert_allclose(bodies[f"link4_{i+1}"]["position"], pts["p3"][:, i], atol=1e-15)
        np.testing.assert_allclose(bodies[f"link5_{i+1}"]["position"], pts["p4"][:, i], atol=1e-15)
        np.testing.assert_allclose(bodies[f"crank{i+1}"]["position"], pts["pivot"][:, i], atol=1e-15)
        # link 4 runs from p3 to p4 along its x axis, link 5 from p4 to p5
        L = dev.params["legs"][i]
        np.testing.assert_allclose(pts["p4"][:, i] - pts["p3"][:, i], L["l4"] * bodies[f"link4_{i+1}"]["rotation"][..., 0],
                                   atol=1e-15)
        np.testing.assert_allclose(pts["p5"][:, i] - pts["p4"][:, i], L["l5"] * bodies[f"link5_{i+1}"]["rotation"][..., 0],
                                   atol=1e-15)
        np.testing.assert_allclose(pts["tip"][:, i] - pts["pivot"][:, i], L["l1"] * bodies[f"crank{i+1}"]["rotation"][..., 0],
                                   atol=1e-15)
        # the coupler translates: crank tips stay parallel (parallelogram)
        np.testing.assert_allclose(pts["tip"][:, i] - pts["crank3_tip"][:, i], pts["pivot"][:, i] - pts["crank3_pivot"][:, i],
                                   atol=1e-15)
    np.testing.assert_allclose(bodies["platform"]["position"], dev.forward_kinematics(th), atol=1e-15)


def test_wrist_orientation(dev):
    rng = np.random.default_rng(12)
    q = rng.uniform(-2, 2, (30, 3))
    readings = dev.wrist_readings(q)
    np.testing.assert_allclose(dev.wrist_angles(readings), q, atol=1e-13)
    np.testing.assert_allclose(dev.wrist_angles([2.5, 2.5, 2.5]), 0.0, atol=0)
    np.testing.assert_allclose(dev.wrist_angles([3.5, 2.5, 2.5]), [np.radians(68), 0, 0], atol=1e-15)

    def rz(a): return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    def ry(a): return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    def rx(a): return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    R = dev.handle_rotation(q)
    quat = dev.handle_quaternion(q)
    for k in range(len(q)):
        np.testing.assert_allclose(R[k], rz(q[k, 0]) @ ry(q[k, 1]) @ rx(q[k, 2]), atol=1e-14)
        w, x, y, z = quat[k]
        Rq = np.array([[1 - 2 * (y*y + z*z), 2 * (x*y - w*z), 2 * (x*z + w*y)],
                       [2 * (x*y + w*z), 1 - 2 * (x*x + z*z), 2 * (y*z - w*x)],
                       [2 * (x*z - w*y), 2 * (y*z + w*x), 1 - 2 * (x*x + y*y)]])
        np.testing.assert_allclose(Rq, R[k], atol=1e-14)
    np.testing.assert_allclose(dev.handle_rotation(np.zeros(3)), np.eye(3), atol=0)
    np.testing.assert_allclose(dev.handle_rotation(q, frame="device"), dev.C_WR.T @ R, atol=1e-15)
    pos, rot = dev.handle_pose(np.zeros(3), [2.5, 2.5, 2.5])
    np.testing.assert_allclose(pos, dev.C_WR @ np.full(3, 0.233), atol=1e-15)
    np.testing.assert_allclose(rot, np.eye(3), atol=0)


def test_gil_is_released_during_a_batch(dev):
    import sys
    import threading

    th, dth, ddth, _ = random_states(dev, 1_000_000, seed=13)
    counter = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            counter[0] += 1

    # A long switch interval: a thread holding the GIL keeps it for the whole call.
    old = sys.getswitchinterval()
    sys.setswitchinterval(1.0)
    t = threading.Thread(target=spin)
    t.start()
    try:
        while counter[0] == 0:
            pass
        before = counter[0]
        dev.inverse_dynamics(th, dth, ddth)
        during = counter[0] - before
    finally:
        stop.set()
        t.join()
        sys.setswitchinterval(old)
    # With the GIL held for the whole call the other thread could not count at all.
    assert during > 1000
