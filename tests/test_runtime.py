"""The haptic runtime through its Python API and its commands: `rcube.Session` (stepped runs for
physics, safety and determinism; short real-time runs for the plumbing only: timing goals
belong to `make bench`, not to tests), MCAP recordings, playback, `rcube run`, `rcube replay`,
`rcube report --session`, and the wrist calibration."""

import json
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rcube
from rcube.session import FAULT_BITS, read_recording

FIXTURES = Path(__file__).parent / "fixtures"

RATE = 10_000.0
FLOAT3 = ("theta", "dtheta", "pos_w", "vel_w", "force_cmd_w", "force_w", "torque", "pots", "wrist_q")
SUMMARY_KEYS = ("scene", "rate_hz_target", "rate_hz", "ticks", "deadline_misses", "period_jitter_p99_us",
                "tick_compute_p99_us", "rt_policy", "max_force_n", "max_torque_nm", "faults")


def rcube_cmd(*args, cwd=None):
    exe = shutil.which("rcube") or str(Path(sys.executable).parent / "rcube")
    return subprocess.run([exe, *args], capture_output=True, text=True, cwd=cwd)


def stepped(**kw):
    s = rcube.Session(**kw)
    s.run(realtime=False)
    return s


def in_r(dev, v_w):
    """World-frame rows to the device frame R."""
    return np.asarray(v_w) @ dev.C_WR


def kinds(s):
    return [f["kind"] for f in s.faults]


@pytest.fixture(scope="module")
def push_spring():
    return stepped(scene="spring", hand="push", duration=4.0)


# -- the Session object -----------------------------------------------------------------------
def test_stepped_run_returns_arrays_of_the_right_shapes():
    s = stepped(duration=0.25, rate=2000.0)
    n = 500
    assert s.summary["ticks"] == n and s.summary["mode"] == "stepped"
    tel = s.telemetry
    for k in ("scheduled", "lateness", "compute", "time", "force_scale", "torque_scale"):
        assert tel[k].shape == (n,) and tel[k].dtype == np.float64, k
    for k in FLOAT3:
        assert tel[k].shape == (n, 3) and tel[k].dtype == np.float64, k
    assert tel["quat"].shape == (n, 4)
    for k in ("tick", "counts", "fault_bits"):
        assert tel[k].dtype == np.int64, k
    assert tel["counts"].shape == (n, 3)
    np.testing.assert_array_equal(tel["tick"], np.arange(n))
    np.testing.assert_allclose(s.t, np.arange(n) / 2000.0, rtol=0, atol=1e-12)
    assert s.position_w.shape == (n, 3) and s.torque.shape == (n, 3)
    assert np.all(tel["lateness"] == 0) and np.all(tel["compute"] == 0)   # stepped: no timing in the records
    assert s.summary["telemetry_dropped"] == 0
    # the quaternion is a unit quaternion and the wrist angles follow the potentiometers
    np.testing.assert_allclose(np.linalg.norm(tel["quat"], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(tel["wrist_q"], s.device.wrist_angles(tel["pots"]), atol=1e-12)


def test_stepped_runs_are_deterministic():
    kw = dict(scene="spring", hand="circle:radius=0.015,period=1", duration=1.5, faults=["dropped_ticks:t=1.2,count=3"])
    a, b = stepped(**kw), stepped(**kw)
    assert a.telemetry.keys() == b.telemetry.keys()
    for k in a.telemetry:
        assert np.array_equal(a.telemetry[k], b.telemetry[k]), k   # bit for bit
    assert a.truth == b.truth


def test_gravity_compensation_holds_the_free_handle_and_without_it_it_falls():
    s = stepped(duration=5.0)
    drift = np.linalg.norm(s.position_w - s.position_w[0], axis=1).max()
    assert drift < 1e-4
    truth = np.array(s.truth["theta"])
    assert np.linalg.norm(s.device.forward_kinematics(truth) - s.device.forward_kinematics(np.zeros(3))) < 1e-4
    assert s.faults == []
    fall = stepped(duration=1.0, gravity_compensation=False)
    assert fall.displacement_w[-1, 2] < -0.02


def test_friction_is_on_by_default_and_off_on_request():
    kw = dict(initial_theta=[0.1, -0.1, 0.05], duration=0.5, twin={"initial_dtheta": [2.0, -1.0, 1.0]})
    on, off = stepped(**kw), stepped(friction=False, **kw)
    speed_on = np.linalg.norm(np.array(on.truth["dtheta"]))
    speed_off = np.linalg.norm(np.array(off.truth["dtheta"]))
    assert speed_on < speed_off


def test_dynamic_feedforward_runs_with_the_hand_moving():
    s = stepped(scene="damping", hand="circle:radius=0.02,period=0.5", duration=1.0, feedforward=True)
    plain = stepped(scene="damping", hand="circle:radius=0.02,period=0.5", duration=1.0)
    assert s.faults == [] and np.all(np.isfinite(s.torque))
    assert not np.array_equal(s.torque, plain.torque)     # M θ̈ + h of the measured motion is added


def test_spring_pulls_the_handle_back_to_the_anchor():
    anchor = np.array([0.0, 0.0, 0.005])
    s = stepped(scene="spring", anchor=anchor, initial_theta=[0.2, -0.1, 0.15], duration=3.0)
    d = np.linalg.norm(s.displacement_w - anchor, axis=1)
    assert d[0] > 0.01
    assert d[-1] < 1e-4
    # the force points back to the anchor while the handle is away from it (after the ramp-in)
    k = np.searchsorted(s.t, 0.25)
    back = -(s.displacement_w[k] - anchor)
    assert np.dot(s.force_w[k], back) > 0


def test_push_against_the_spring_gives_the_series_stiffness_force(push_spring):
    s = push_spring
    k_spring, k_hand, depth = 200.0, 300.0, 0.015           # the spring scene's and the arm's defaults; push depth
    expected = k_spring * k_hand / (k_spring + k_hand) * depth   # the hand's spring and the scene's in series: 1.8 N
    hold = (s.t > 1.8) & (s.t < 3.0)                         # push: 1 s down, 2 s held
    f = s.force_w[hold]
    assert f[:, 2].mean() == pytest.approx(expected, rel=0.01)
    assert np.abs(f[:, :2]).max() < 1e-9
    assert f[:, 2].std() < 0.01 * expected
    # the handle sits where the two springs balance
    assert s.displacement_w[hold, 2].mean() == pytest.approx(-k_hand / (k_spring + k_hand) * depth, rel=0.01)
    assert s.summary["max_force_n"] == pytest.approx(np.linalg.norm(s.force_w, axis=1).max())


# -- safety through the API ----------------------------------------------------------------------
def test_torque_limit_keeps_gravity_compensation_and_scales_the_rest_along_its_direction(dev):
    # Gravity compensation is kept whole and the motor limits scale the rest (#11: scaling the
    # whole vector scaled the compensation too, and the handle moved off in another direction).
    lim = 0.2
    s = stepped(scene="spring", hand="push", duration=2.0, safety={"max_torque": lim})
    tel = s.telemetry
    scaled = tel["torque_scale"] < 1.0
    assert scaled.sum() > 1000 and s.summary["torque_limited_ticks"] == scaled.sum()
    assert np.abs(s.torque).max() <= lim * (1 + 1e-12)
    # the torque requested: Jᵀ F (F = the commanded force after the ramp) + τ_g, recomputed from the telemetry
    f_r = in_r(dev, s.force_cmd_w) * tel["force_scale"][:, None]
    jd = np.einsum("nii->ni", dev.jacobian(s.theta))
    tau_g = dev.gravity_torque(s.theta)
    tau_req = jd * f_r + tau_g
    i = np.where(scaled & (tel["force_scale"] == 1.0))[0]
    assert len(i) > 1000
    rest = (tau_req - tau_g)[i] * tel["torque_scale"][i, None]
    np.testing.assert_allclose(s.torque[i], tau_g[i] + rest, rtol=1e-9, atol=1e-12)
    unit = lambda v: v / np.linalg.norm(v, axis=1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(unit(s.torque[i] - tau_g[i]), unit(jd[i] * f_r[i]), atol=1e-9)
    assert np.abs(tau_req[i]).max(axis=1).min() > lim            # it really was over the limit


def test_force_limit_caps_the_applied_force_along_the_commanded_direction():
    s = stepped(scene="spring", hand="push", duration=2.5, safety={"max_force": 0.5})
    fn = np.linalg.norm(s.force_w, axis=1)
    assert fn.max() <= 0.5 + 1e-9 and s.summary["max_force_n"] <= 0.5 + 1e-9
    assert s.summary["force_limited_ticks"] > 1000
    hold = (s.t > 1.5) & (s.t < 2.5)
    np.testing.assert_allclose(fn[hold], 0.5, rtol=1e-9)
    cmd = s.force_cmd_w[hold]
    np.testing.assert_allclose(s.force_w[hold], 0.5 * cmd / np.linalg.norm(cmd, axis=1, keepdims=True), atol=1e-9)


def test_velocity_threshold_latches_damping_only():
    s = stepped(hand="sine:axis=x,amplitude=0.02,freq=2", scene="spring", duration=1.5,
                safety={"max_velocity": 0.1, "velocity_fault_damping": 5.0})
    assert kinds(s) == ["velocity_limit"]
    f = s.faults[0]
    assert f["value"] > 0.1 and "latched" in f["message"]
    after = s.t > f["time_s"] + 1e-9
    assert np.all(s.fault_bits[after] & FAULT_BITS["velocity_limit"])
    # after the fault, damping only: F = −b v (the spring is gone), even when the handle slows down again
    np.testing.assert_allclose(s.force_w[after], -5.0 * s.velocity_w[after], atol=1e-9)
    assert (np.linalg.norm(s.velocity_w[after], axis=1) < 0.1).sum() > 100
    assert np.abs(s.torque).max() > 0            # not a zero-torque fault


def test_soft_walls_push_the_handle_back_inside(dev, tmp_path):
    # a hand path to 62 mm along U1(R) from the centre, past the wall that starts 3 mm inside the 60 mm face
    p = dev.C_WR @ np.array([0.062, 0.0, 0.0])
    csv = tmp_path / "out.csv"
    csv.write_text("t,x,y,z\n0,0,0,0\n" + "".join(f"{t},{p[0]},{p[1]},{p[2]}\n" for t in (1.0, 3.0)))
    s = stepped(hand=str(csv), duration=3.0)
    x_r = in_r(dev, s.position_w) - dev.workspace_center
    f_r = in_r(dev, s.force_w)
    half = (dev.workspace_bounds[0, 1] - dev.workspace_bounds[0, 0]) / 2
    inside_wall = x_r[:, 0] > half - 0.003
    assert inside_wall.sum() > 1000
    assert np.all(f_r[inside_wall & (s.t > 0.3), 0] < 0)            # inward, with the free scene commanding nothing
    assert np.all(s.force_cmd_w == 0)
    pen = x_r[-1, 0] - (half - 0.003)
    assert f_r[-1, 0] == pytest.approx(-800.0 * pen, rel=1e-6)       # the wall spring at rest
    assert s.faults == []


def test_watchdog_ramps_a_stale_external_force_to_zero():
    updates = [(0.01 * k, {"force": [0.0, 0.0, 1.0]}) for k in range(50)]    # every 10 ms until 0.49 s
    s = stepped(scene="external", force=[0.0, 0.0, 1.0], hand="hold", duration=1.0, schedule=updates)
    assert kinds(s) == ["watchdog"]
    assert s.faults[0]["time_s"] == pytest.approx(0.49 + 0.05, abs=1e-3)
    at = lambda t: np.searchsorted(s.t, t)  # noqa: E731
    assert s.force_w[at(0.45), 2] == pytest.approx(1.0, rel=1e-9)
    assert s.force_w[at(0.59), 2] == pytest.approx(0.5, abs=0.02)              # half-way down the 0.1 s ramp
    assert np.abs(s.force_w[at(0.65):]).max() < 1e-9                          # zero after it
    fz = s.force_w[at(0.54):at(0.64), 2]
    assert np.all(np.diff(fz) <= 1e-12)
    assert np.abs(s.torque[at(0.7):]).max() > 0.1                             # gravity still compensated


def test_force_ramps_in_at_start():
    s = stepped(scene="spring", anchor=[0.0, 0.0, 0.01], hand="hold", duration=0.5)
    scale = s.telemetry["force_scale"]
    ramp = s.t < 0.2
    np.testing.assert_allclose(scale[ramp], s.t[ramp] / 0.2, atol=1e-12)
    assert np.all(scale[s.t >= 0.2] == 1.0)
    np.testing.assert_allclose(s.force_w[ramp], s.force_cmd_w[ramp] * scale[ramp, None], atol=1e-9)
    assert np.linalg.norm(s.force_w[0]) == 0.0


def test_a_non_finite_force_zeroes_the_torque_and_latches():
    updates = [(0.01 * k, {"force": [0.0, 0.0, 0.5]}) for k in range(40)] + [(0.3, {"force": [np.nan, 0.0, 0.0]})]
    s = stepped(scene="external", force=[0.0, 0.0, 0.5], hand="hold", duration=0.8, schedule=updates)
    assert "non_finite_force" in kinds(s)
    t_fault = s.faults[0]["time_s"]
    assert 0.3 < t_fault < 0.302
    after = s.t >= t_fault
    assert np.all(s.torque[after] == 0.0)                                    # zero torque, latched...
    assert np.abs(s.torque[~after]).max() > 0.1
    assert np.all(np.isfinite(s.torque))
    assert np.all(s.fault_bits[after] & FAULT_BITS["non_finite_force"])      # ...although the force comes back


def test_encoder_glitch_raises_encoder_jump_and_zero_torque():
    s = stepped(hand="hold", duration=0.8, faults=["encoder_glitch:t=0.5,motor=2,counts=500"])
    # The step breaks the acceleration bound, and the offset of 2.1 hall states the halls.
    assert kinds(s) == ["encoder_jump", "hall_mismatch"]
    f = s.faults[0]
    assert f["motor"] == 2 and f["time_s"] == pytest.approx(0.5)
    # The implied acceleration: 500 counts in one 0.1 ms tick, r / (½ Δt (Δt + Δt)).
    assert f["value"] == pytest.approx(500 * 2 * np.pi / 20000 / 1e-8, rel=0.01)
    assert s.faults[1]["motor"] == 2 and s.faults[1]["time_s"] == pytest.approx(0.5)
    after = s.t >= 0.5
    assert np.all(s.torque[after] == 0.0) and np.abs(s.torque[~after]).min() > 0.1


def test_a_stuck_encoder_keeps_the_forces_bounded():
    s = stepped(scene="spring", hand="circle:radius=0.02,period=1", duration=2.5,
                faults=["stuck_encoder:t=0.5,motor=1"], safety={"max_force": 3.0})
    after = s.t > 0.5
    assert np.all(np.diff(s.telemetry["counts"][after, 0]) == 0)     # the encoder is stuck
    # The halls see the rotor turn on: zero torque from then on.
    assert kinds(s) == ["hall_mismatch"] and s.faults[0]["motor"] == 1
    assert np.all(s.torque[s.t >= s.faults[0]["time_s"]] == 0.0)
    assert np.all(np.isfinite(s.force_w)) and np.all(np.isfinite(s.torque))
    assert np.linalg.norm(s.force_w, axis=1).max() <= 3.0 + 1e-9
    assert np.abs(s.torque).max() <= 0.6 + 1e-12
    assert np.all(np.isfinite(s.truth["theta"]))


def test_dropped_ticks_raise_stale_readings():
    s = stepped(hand="hold", duration=0.8, faults=["dropped_ticks:t=0.5,count=10"])
    assert kinds(s) == ["stale_readings"]
    assert s.faults[0]["time_s"] == pytest.approx(0.5 + 5e-4, abs=1e-6)    # the sixth repeat
    k = np.searchsorted(s.telemetry["scheduled"], 0.5 - 1e-9)              # the first tick at 0.5 s
    assert np.all(s.t[k:k + 10] == s.t[k - 1]) and s.t[k + 10] > s.t[k - 1]  # the same sample ten more times
    np.testing.assert_array_equal(s.telemetry["counts"][k:k + 10], s.telemetry["counts"][[k - 1] * 10])
    assert np.all(s.torque[s.t > s.faults[0]["time_s"] + 1e-3] == 0.0)


def test_a_short_tolerance_of_stale_readings_is_configurable():
    s = stepped(hand="hold", duration=0.7, faults=["dropped_ticks:t=0.5,count=4"])
    assert s.faults == []                          # 4 repeats are within the default 5
    s = stepped(hand="hold", duration=0.7, faults=["dropped_ticks:t=0.5,count=4"], safety={"max_stale_readings": 2})
    assert kinds(s) == ["stale_readings"]


# -- configuration errors ------------------------------------------------------------------------
@pytest.mark.parametrize("kw, match", [
    (dict(scene="walll"), r'^scene = "walll": unknown scene: use one of free, spring, damping, wall, '),
    (dict(rate=0), r"^servo\.rate_hz = 0: at least 100 and at most 100000 Hz$"),
    (dict(duration=float("nan")), r"^duration = NaN: must be a finite number$"),
    (dict(scene="free", stiffness=100), r'^stiffness = 100: does not apply to the "free" scene$'),
    (dict(initial_theta=[2.0, 0, 0]), r"^backend\.twin\.initial_theta\[0\] = 2: within the joint limits, ±1\.1760 rad$"),
    (dict(safety={"max_forse": 1}), r"^safety\.max_forse = 1: unknown setting: use one of .*max_force"),
    (dict(safety={"max_force": -1}), r"^safety\.max_force = -1: more than 0 N$"),
    (dict(faults=["encoder_glitch:t=1,motor=4,counts=5"]),
     r"^backend\.twin\.faults\.encoder_glitch\.motor = 4: at least 1 and at most 3$"),
    (dict(faults=["melted:t=1"]), r'^backend\.twin\.faults\.melted = \{"t":1\.0\}: unknown setting: use one of dropped_ticks, '),
    (dict(schedule=[(0.1, {"stifness": 3})]), r"^schedule\[0\]\.stifness = 3: unknown setting: use one of anchor, "),
    (dict(arm={"mass": -1}), r"^backend\.twin\.arm\.mass = -1: at least 0 kg$"),
    (dict(faults=["encoder_glitch:t=0.1,motor=1,counts=5", "encoder_glitch:t=0.2,motor=2,counts=5"]),
     r'^backend\.twin\.faults\.encoder_glitch = \{"t": 0\.2, "motor": 2, "counts": 5\}: given twice'),
    (dict(faults=["stuck_encoder:t=0.1,motor=1,t=0.2"]),
     r'^backend\.twin\.faults\.stuck_encoder\.t = "stuck_encoder:t=0\.1,motor=1,t=0\.2": given twice$'),
    (dict(faults=["encoder_glitch:t=0.1,motor=1,counts=99999999999999999999"]),
     r"^backend\.twin\.faults\.encoder_glitch\.counts = 1e20: must be a whole number$"),
    (dict(faults=["dropped_ticks:t=0.1,count=5000000000"]),
     r"^backend\.twin\.faults\.dropped_ticks\.count = 5000000000: at least 1 and at most 4294967295$"),
    (dict(safety={"max_stale_readings": 2**40}),
     r"^safety\.max_stale_readings = 1099511627776: at least 0 and at most 100$"),
    (dict(duration=0.1, faults=["stuck_encoder:t=5,motor=1"]),
     r"^backend\.twin\.faults\.stuck_encoder\.t = 5: before the session's end \(0\.1 s\)$"),
    (dict(duration=0.1, schedule=[(5.0, {"gravity_compensation": False})]),
     r"^schedule\[0\]\.t = 5: before the session's end \(0\.1 s\)$"),
    (dict(schedule=[(0.1, {"stiffness": 100})]), r'^schedule\[0\]\.stiffness = 100: does not apply to the "free" scene$'),
    (dict(scene="spring", schedule=[(0.1, {"scene": "walll"})]), r'^schedule\[0\]\.scene = "walll": unknown scene: '),
    (dict(scene="spring", schedule=[(0.2, {"anchor": [0, 0, 0]}), (0.1, {"scene": "damping"})]),
     r'^schedule\[0\]\.anchor = \[0\.0, 0\.0, 0\.0\]: does not apply to the "damping" scene$'),
    (dict(schedule=5), r"^schedule = 5: must be a list of tables of settings$"),
    (dict(twin=[1]), r"^backend\.twin = \[1\]: must be a table of settings$"),
    (dict(record=""), r'^record = "": must not be empty$'),
    (dict(playback=5), r"^backend\.playback = 5: must be a file path$"),
])
def test_bad_settings_are_errors_naming_the_argument(kw, match):
    # One exception, naming the setting's key path, its value and the rule.
    with pytest.raises(rcube.SettingError, match=match) as e:
        rcube.Session(**kw)
    assert isinstance(e.value, ValueError) and str(e.value).startswith(f"{e.value.key} = ")


def test_a_bad_hand_script_is_an_error_at_run(tmp_path):
    for hand, match in [("wave", 'unknown hand script "wave"'), ("push:depth=x", "depth=x is not a number"),
                        (str(tmp_path / "missing.csv"), "missing.csv")]:
        with pytest.raises(ValueError, match=match):
            rcube.Session(hand=hand, duration=0.01).run(realtime=False)


# -- recording, replay, playback -----------------------------------------------------------------
@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "session.mcap"
    s = rcube.Session(scene="spring", hand="push:depth=0.01,move=0.3,hold=0.4", duration=1.2345, record=path,
                      faults=["encoder_glitch:t=1.1,motor=3,counts=400"], safety={"max_force": 3.5})
    s.run(realtime=False)
    return path, s


def test_mcap_recording_round_trips_through_the_mcap_package(recorded):
    from mcap.reader import make_reader

    path, s = recorded
    n = s.summary["ticks"]
    assert n == 12345
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {ch.topic: cid for cid, ch in summary.channels.items()}
        foxglove = {"/tf", "/scene", "/handle_pose"}  # Foxglove's channels (test_foxglove.py)
        assert set(topics) == {"/rcube/ticks", "/rcube/faults", "/rcube/summary"} | foxglove
        counts = summary.statistics.channel_message_counts
        assert counts[topics["/rcube/ticks"]] == -(-n // 100)            # batches of 100 ticks
        assert counts[topics["/rcube/faults"]] == 2                      # the jump and the halls' mismatch
        assert counts[topics["/rcube/summary"]] == 1
        every = 10_000 // 200                                            # 200 Hz of 10 kHz
        assert all(counts[topics[t]] == -(-n // every) for t in foxglove)
        # The ticks, the two faults, the summary, Foxglove's.
        assert summary.statistics.message_count == -(-n // 100) + 2 + 1 + 3 * -(-n // every)
        # zstd chunks: the JSON ticks compress several times over.
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        chunks = summary.chunk_indexes
        assert sum(c.compressed_size for c in chunks) < 0.4 * sum(c.uncompressed_size for c in chunks)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["rcube.session"]["scene"] == "spring" and meta["rcube.session"]["mode"] == "stepped"
        sizes = [len(json.loads(m.data)["tick"]) for _, _, m in reader.iter_messages(topics=["/rcube/ticks"])]
        assert sizes == [100] * (n // 100) + [n % 100]
    rec = read_recording(path)
    assert rec.telemetry.keys() == s.telemetry.keys()
    for k in s.telemetry:
        assert rec.telemetry[k].dtype == s.telemetry[k].dtype, k
        assert np.array_equal(rec.telemetry[k], s.telemetry[k]), k          # the decoded telemetry is the Session's
    assert [f["kind"] for f in rec.faults] == ["encoder_jump", "hall_mismatch"] == kinds(s)
    assert rec.summary == s.summary
    assert rec.config["scene"] == "spring" and rec.config["max_force"] == 3.5


def test_playback_through_the_loop_reproduces_the_recorded_torques(recorded):
    path, s = recorded
    p = rcube.Session.from_recording(path)
    assert p.config["scene"] == "spring" and p.config["max_force"] == 3.5
    summary = p.run(realtime=False)
    assert summary["backend"] == "playback" and summary["ticks"] == s.summary["ticks"]
    assert summary["playback"]["identical"] and summary["playback"]["max_abs_torque_diff_nm"] == 0.0
    np.testing.assert_array_equal(p.playback_torques["written"], s.torque)
    np.testing.assert_array_equal(p.torque, s.torque)
    np.testing.assert_array_equal(p.position_w, s.position_w)
    assert kinds(p) == kinds(s)                       # the recorded encoder jump trips the same fault
    # another scene on the same sensor stream gives other torques
    q = rcube.Session.from_recording(path, scene="free")
    q.run(realtime=False)
    assert not q.summary["playback"]["identical"]


def test_replay_writes_a_png(recorded, tmp_path):
    path, _ = recorded
    r = rcube_cmd("replay", str(path))
    assert r.returncode == 0, r.stderr
    png = path.with_suffix(".png")
    assert r.stdout.strip() == str(png)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = tmp_path / "plot.png"
    r = rcube_cmd("replay", str(path), "--out", str(out))
    assert r.returncode == 0 and out.stat().st_size > 10_000
    r = rcube_cmd("replay", str(tmp_path / "nothing.mcap"))
    assert r.returncode == 2 and "nothing.mcap" in r.stderr


# -- the command line ----------------------------------------------------------------------------
def test_rcube_run_json_prints_one_summary_object(tmp_path):
    rec = tmp_path / "rt.mcap"
    r = rcube_cmd("run", "--scene", "spring", "--hand", "hold", "--duration", "0.5", "--record", str(rec), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)                      # exactly one JSON object on stdout
    assert isinstance(s, dict)
    for k in SUMMARY_KEYS:
        assert k in s, k
    assert s["scene"] == "spring" and s["mode"] == "realtime" and s["rate_hz_target"] == RATE
    # Release points a stall passed over are skipped, and counted (none on a quiet machine).
    assert s["overrun"] == "skip" and s["ticks"] + s["periods_skipped"] == 5000 and isinstance(s["faults"], list)
    assert s["release_points_missed"] == s["deadline_misses"] + s["periods_skipped"]
    assert s["release_points_missed_fraction"] == pytest.approx(s["release_points_missed"] / 5000)
    assert isinstance(s["rt_policy"], str) and s["rt_policy"]
    assert "rcube run:" in r.stderr
    assert read_recording(rec).telemetry["tick"].shape == (s["ticks"],)


def test_rcube_run_playback_and_stepped(recorded):
    path, s = recorded
    r = rcube_cmd("run", "--playback", str(path), "--stepped", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["playback"]["identical"] and out["ticks"] == s.summary["ticks"]
    assert [f["kind"] for f in out["faults"]] == ["encoder_jump", "hall_mismatch"]


def test_rcube_run_finishes_with_faults_and_lists_them():
    r = rcube_cmd("run", "--stepped", "--duration", "0.6", "--hand", "hold", "--fault", "dropped_ticks:t=0.5,count=8", "--json")
    assert r.returncode == 0, r.stderr
    assert [f["kind"] for f in json.loads(r.stdout)["faults"]] == ["stale_readings"]
    r = rcube_cmd("run", "--stepped", "--duration", "0.2")
    assert r.returncode == 0 and "faults" in r.stdout and "none" in r.stdout


@pytest.mark.parametrize("args, message", [
    (["--scene", "walll"], 'scene = "walll": unknown scene: use one of free, spring, damping, wall, box'),
    (["--hand", "wave"], 'unknown hand script "wave"'),
    (["--hand", "sine:axis=w"], "axis=w must be x, y or z"),
    (["--rate", "-5"], "servo.rate_hz = -5: at least 100 and at most 100000 Hz"),
])
def test_rcube_run_bad_input_exits_2_with_a_message(args, message):
    r = rcube_cmd("run", "--duration", "0.01", "--stepped", *args, "--json")
    assert r.returncode == 2
    assert message in r.stderr
    assert r.stdout == ""


def test_a_disk_that_fills_mid_run_keeps_the_partial_recording_and_prints_the_summary(tmp_path):
    # The writer's failure is injected by a file-size limit: writes past 256 KiB fail with
    # EFBIG, as on a full disk (SIGXFSZ ignored, so that the write fails rather than kills).
    # Through the library (which installs no signal handlers), the session goes on to its end.
    import resource

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (256 * 1024, 256 * 1024))

    path = tmp_path / "full.mcap"
    code = ("import json, sys, rcube; s = rcube.Session(scene='spring', hand='circle', duration=3, record=sys.argv[1]); "
            "print(json.dumps(s.run(realtime=False)))")
    r = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, preexec_fn=limit, timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["ticks"] == 30000 and s["recording_error"]
    assert any("the recording failed" in w for w in s["warnings"])
    assert path.exists() and 0 < path.stat().st_size <= 256 * 1024
    rec = read_recording(path)
    n = len(rec.telemetry["tick"])
    assert rec.torn and 1000 < n < 30000 and np.array_equal(rec.telemetry["tick"], np.arange(n))
    # The CLI takes the limit's SIGXFSZ as it does every terminating signal: the session stops
    # with its ramps, prints its summary, keeps the ticks written, and exits 128 + the signal.
    path.unlink()
    r = subprocess.run([sys.executable, "-m", "rcube", "run", "--scene", "spring", "--hand", "circle", "--stepped",
                        "--duration", "3", "--record", str(path), "--json"],
                       capture_output=True, text=True, preexec_fn=limit, timeout=120)
    assert r.returncode == 128 + signal.SIGXFSZ, r.stderr
    s = json.loads(r.stdout)
    assert s["interrupted"] and s["ticks"] < 30000 and "stopped by SIGXFSZ" in r.stderr
    assert path.exists() and 0 < path.stat().st_size <= 256 * 1024
    rec = read_recording(path)
    assert 1000 < len(rec.telemetry["tick"]) < 30000
    # A file that cannot even be created: nothing runs.
    r = rcube_cmd("run", "--stepped", "--duration", "0.1", "--record", str(tmp_path / "no" / "such" / "dir.mcap"))
    assert r.returncode == 2 and "no/such/dir.mcap" in r.stderr and "recording failed" not in r.stderr


def test_a_real_time_session_runs_through_the_api():
    s = rcube.Session(scene="damping", hand="hold", duration=0.3, rate=5000.0)
    summary = s.run()                              # nothing asserted about timing here: see make bench
    assert summary["mode"] == "realtime" and summary["ticks"] + summary["periods_skipped"] == 1500
    assert s.t.shape == (summary["ticks"],) and np.all(np.diff(s.telemetry["scheduled"]) > 0)
    assert np.all(s.telemetry["compute"] > 0)
    assert summary["rt_policy"].startswith(("SCHED_FIFO", "SCHED_OTHER"))
    # The CPU wake-up latency request is made by default and reported, granted or not.
    assert "CPU latency" in summary["rt_policy"] and isinstance(summary["cpu_latency_qos"], bool)
    assert summary["cpu_latency_qos"] == ("CPU latency 0 µs" in summary["rt_policy"])
    assert summary["spin_us"] == pytest.approx(70.0)


def test_the_servo_thread_can_be_pinned_and_a_refused_cpu_is_reported():
    s = rcube.Session(hand="hold", duration=0.05, cpu=0).run()
    assert ", on CPU 0" in s["rt_policy"]
    s = rcube.Session(hand="hold", duration=0.05, cpu=1000).run()        # no such CPU: runs anyway
    assert ", CPU 1000 refused: Invalid argument" in s["rt_policy"] and s["ticks"] + s["periods_skipped"] == 500
    with pytest.raises(rcube.SettingError, match="^realtime.cpu = -1: at least 0$"):
        rcube.Session(cpu=-1)
    r = rcube_cmd("run", "--duration", "0.01", "--cpu", "-1")
    assert r.returncode == 2 and "--cpu: invalid nonneg_int value: '-1'" in r.stderr


def test_the_spin_is_capped_so_that_the_servo_thread_sleeps_every_period():
    s = rcube.Session(hand="hold", duration=0.05, rate=20_000.0, spin_us=100.0).run()
    assert s["spin_us"] == pytest.approx(0.7 * 50.0)             # 70 % of the 50 µs period
    assert rcube.Session(hand="hold", duration=0.05, spin_us=20.0).run()["spin_us"] == pytest.approx(20.0)
    assert rcube.Session(hand="hold", duration=0.05).run(realtime=False)["spin_us"] == 0.0


def test_the_latency_request_and_fifo_can_be_declined_and_catch_up_chosen():
    r = rcube_cmd("run", "--duration", "0.05", "--no-fifo", "--no-latency-qos", "--overrun", "catch-up", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert s["rt_policy"] == "SCHED_OTHER (not requested)" and s["cpu_latency_qos"] is False
    assert s["overrun"] == "catch-up" and s["ticks"] == 500 and s["periods_skipped"] == 0
    with pytest.raises(rcube.SettingError, match='^realtime.overrun = "drop": must be "skip" or "catch-up"$'):
        rcube.Session(overrun="drop")


# -- the wrist calibration -----------------------------------------------------------------------
def test_wrist_calibration_recovers_known_gains_and_offsets(dev):
    rng = np.random.default_rng(3)
    gain = np.array([1.15, -0.9, 1.3])               # rad per unit
    offset = np.array([2.4, 2.6, 2.45])              # units
    q = rng.uniform(-1.0, 1.0, (12, 3))
    readings = q / gain + offset
    c = rcube.calibrate_wrist(readings, q)
    np.testing.assert_allclose(c["gain"], gain, rtol=1e-12)
    np.testing.assert_allclose(c["offset"], offset, rtol=1e-12)
    assert np.all(c["rms_residual"] < 1e-12)
    # the device's own calibration, from its readings at known poses, with 1 mV of noise
    r = dev.wrist_readings(q) + rng.normal(0, 1e-3, q.shape)
    c = rcube.calibrate_wrist(r, q)
    np.testing.assert_allclose(c["gain"], dev.params["wrist_gain"], rtol=5e-3)
    np.testing.assert_allclose(c["offset"], dev.params["wrist_offset"], atol=5e-3)
    assert np.all(c["rms_residual"] < 5e-3)
    with pytest.raises(ValueError, match="at least 2 known poses"):
        rcube.calibrate_wrist(readings[:1], q[:1])
    with pytest.raises(ValueError, match="joint 5: the poses give the same reading"):
        rcube.calibrate_wrist(np.column_stack([readings[:, 0], np.full(12, 2.0), readings[:, 2]]), q)
    with pytest.raises(ValueError, match=r"readings must have shape \(K, 3\)"):
        rcube.calibrate_wrist(np.zeros((4, 2)), q[:4])


def test_bad_recordings_are_errors_naming_the_file(tmp_path, recorded):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all" * 10)
    half = tmp_path / "half.mcap"
    half.write_bytes(recorded[0].read_bytes()[:5000])
    for p in (junk, half):
        with pytest.raises(ValueError, match=f"{p.name}: not a readable MCAP recording"):
            read_recording(p)
        for args in (["replay", str(p)], ["run", "--stepped", "--playback", str(p)]):
            r = rcube_cmd(*args)
            assert r.returncode == 2 and p.name in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_a_playback_takes_another_scene_and_a_shorter_duration(recorded):
    path, s = recorded                             # spring scene, recorded with its stiffness
    p = rcube.Session.from_recording(path, scene="damping")
    assert p.config["scene"] == "damping" and "stiffness" not in p.config and "anchor" not in p.config
    p.run(realtime=False)
    short = rcube.Session.from_recording(path, duration=0.05)
    short.run(realtime=False)
    assert short.summary["duration_s"] == pytest.approx(0.05)
    longer = rcube.Session.from_recording(path, duration=5.0)          # more than was recorded
    assert longer.run(realtime=False)["duration_s"] == pytest.approx(1.2345)
    pb = short.summary["playback"]
    assert pb["ticks_compared"] == 500 and pb["max_abs_torque_diff_nm"] == 0.0
    with pytest.raises(ValueError, match="faults is a setting of the twin"):
        rcube.Session.from_recording(path, faults=["stuck_encoder:t=0.1,motor=1"])
    r = rcube_cmd("run", "--stepped", "--playback", str(path), "--no-friction")
    assert r.returncode == 2 and "friction is a setting of the twin" in r.stderr


def test_replay_writes_the_image_it_names(recorded, tmp_path):
    path, _ = recorded
    r = rcube_cmd("replay", str(path), "--out", str(tmp_path / "plot"))
    assert r.returncode == 0 and r.stdout.split() == [str(tmp_path / "plot.png")] and (tmp_path / "plot.png").is_file()
    r = rcube_cmd("replay", str(path), "--out", str(tmp_path))
    assert r.returncode == 2 and "a directory" in r.stderr
    r = rcube_cmd("replay", str(path), "--out", str(tmp_path / "plot.xyz"))
    assert r.returncode == 2 and "unknown image type '.xyz'" in r.stderr


def test_wrist_calibration_refuses_a_fit_that_is_not_finite():
    q = np.array([[0.0, 0.1, 0.2], [0.3, -0.2, 0.1], [-0.4, 0.5, -0.3], [0.2, 0.2, 0.2]])
    with pytest.raises(ValueError, match="wrist joint 1: the fit is not finite"):
        rcube.calibrate_wrist(1e300 * (q + 2.0), q)


def test_a_playback_on_another_device_warns(tmp_path):
    root = Path(__file__).resolve().parent.parent
    other = rcube.Device.load(root / "devices" / "long_crank.toml")
    path = tmp_path / "other.mcap"
    rcube.Session(other, hand="hold", duration=0.05, record=path).run(realtime=False)
    with pytest.warns(UserWarning, match="recorded on device .*; playing it back on 'R-CUBE prototype'"):
        rcube.Session.from_recording(path)
    rcube.Session.from_recording(path, other).run(realtime=False)          # its own device: no warning


def test_soft_walls_deeper_than_half_the_workspace_are_refused():
    with pytest.raises(rcube.SettingError, match=re.escape("safety.wall_margin = 0.1: less than half the workspace's side, "
                                                           "0.0600 m (the soft walls would cover it all)")):
        rcube.Session(hand="hold", duration=0.01, safety={"wall_margin": 0.1}).run(realtime=False)


def test_a_recording_of_the_first_format_plays_back_identically():
    # Written before recordings carried a format version: its settings are the Python API's.
    p = rcube.Session.from_recording(FIXTURES / "session_v0.mcap")
    assert p.config["scene"] == "spring" and p.config["stiffness"] == 250.0
    assert p.config["schedule"] == [(0.03, {"stiffness": 300.0})]
    s = p.run(realtime=False)
    assert s["playback"]["identical"] and s["playback"]["ticks_compared"] == 600


def test_new_recordings_carry_the_format_and_the_runtime_configuration(tmp_path):
    path = tmp_path / "s.mcap"
    stepped(scene="spring", hand="push", duration=0.05, stiffness=180.0, record=path)
    meta = rcube.read_recording(path, telemetry=False).metadata
    assert int(meta["format_version"]) == rcube.session.SCHEMA["recording_format"]
    cfg = json.loads(meta["session_config"])
    assert cfg["scene"] == "spring" and cfg["stiffness"] == 180.0 and cfg["servo"]["rate_hz"] == 10_000.0
    assert cfg["backend"]["twin"]["hand"].startswith("push:depth=0.015")


def test_the_name_lists_are_the_runtimes():
    from rcube import session
    assert session.SHIPPED_SCENES == ("wall", "box", "ice", "stick-slip", "texture", "viscous", "magnet")
    assert set(session.SAFETY_KEYS) == set(session.SCHEMA["safety"])
    assert {c["name"] for c in session.SCHEMA["tick_columns"]} == set(stepped(duration=0.01).telemetry)
    integer = {c["name"] for c in session.SCHEMA["tick_columns"] if c["integer"]}
    assert integer == {"tick", "counts", "halls", "fault_bits", "latched_faults", "buttons", "presence", "state", "contacts"}
    help_text = rcube_cmd("run", "--help").stdout
    for name in session.SHIPPED_SCENES + session.FIELDS + tuple(session.INJECTABLE):
        assert name in help_text, name


def test_a_runtime_setting_error_names_the_setting():
    with pytest.raises(ValueError, match="soft walls would cover it all") as e:
        stepped(duration=0.01, safety={"wall_margin": 0.5})
    assert e.value.setting == e.value.key == "safety.wall_margin" and e.value.value == "0.5"


def test_limits_above_the_ratings_and_recordings_over_files_are_refused_from_the_cli(tmp_path):
    r = rcube_cmd("run", "--stepped", "--duration", "0.01", "--max-force", "inf")
    assert r.returncode == 2 and "safety.max_force = inf: at most what the motors' peak torque gives" in r.stderr, r.stderr
    r = rcube_cmd("run", "--stepped", "--duration", "0.01", "--max-torque", "1e9")
    assert r.returncode == 2 and "peak torque, 3.6 N·m" in r.stderr, r.stderr
    path = tmp_path / "s.mcap"
    path.write_bytes(b"keep me")
    r = rcube_cmd("run", "--stepped", "--duration", "0.01", "--record", str(path))
    assert r.returncode == 2 and "the file exists" in r.stderr, r.stderr
    assert path.read_bytes() == b"keep me"
    r = rcube_cmd("run", "--stepped", "--duration", "0.01", "--record", str(path), "--overwrite", "--json")
    assert r.returncode == 0, r.stderr
    assert read_recording(path).summary["ticks"] == 100


@pytest.mark.parametrize("kw, message", [
    (dict(faults=5), "backend.twin.faults = 5: must be a table of settings"),
    (dict(faults=[5]), "faults: 5 is not a fault spec"),
    (dict(hand="push:depth=0.01,depth=0.02"), "depth given twice"),
    (dict(hand="sine:freq=1e9"), "at most 20 Hz"),
    (dict(rate=1e-9), "servo.rate_hz = 1e-9: at least 100 and at most 100000 Hz"),
])
def test_more_bad_session_settings_are_named(kw, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        stepped(**{"duration": 0.01, **kw})


def _run_then_signal(tmp_path, sig, *, ignore_sigint=False, duration="10"):
    """Start `rcube run` in real time, wait until it runs, send `sig`; its exit code, summary, recording."""
    import signal as signals
    import time

    path = tmp_path / f"sig{int(sig)}.mcap"
    cmd = [sys.executable, "-m", "rcube", "run", "--no-fifo", "--no-latency-qos", "--rate", "2000", "--duration", duration,
           "--scene", "spring", "--hand", "push", "--record", str(path), "--json"]
    # A child inherits an ignored SIGINT (a suite started in the background by a shell without job
    # control has it ignored), and Python then keeps it ignored: set it as the test means it.
    pre = lambda: signals.signal(signals.SIGINT, signals.SIG_IGN if ignore_sigint else signals.SIG_DFL)  # noqa: E731
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=pre)
    try:
        deadline = time.monotonic() + 30
        while not path.exists() and time.monotonic() < deadline:   # recording started: the loop runs
            time.sleep(0.05)
        time.sleep(0.5)
        sent = time.monotonic()
        p.send_signal(sig)
        out, err = p.communicate(timeout=30)
        took = time.monotonic() - sent
    finally:
        p.kill()
    return p.returncode, json.loads(out), path, took, err


@pytest.mark.parametrize("sig, code", [(2, 130), (15, 143), (1, 129)])
def test_a_signal_stops_the_session_with_its_ramps_and_a_finished_recording(tmp_path, sig, code):
    rc, s, path, took, err = _run_then_signal(tmp_path, sig)
    assert rc == code, err
    assert s["interrupted"] is True and s["stopped_at_s"] > 0.3, s
    assert took < 3.0, f"the stop took {took:.2f} s"                 # 5 ms + 0.5 s + 0.5 s, and the summary
    rec = read_recording(path)
    assert rec.summary["interrupted"] is True
    t, torque = rec.telemetry["scheduled"], rec.telemetry["torque"]
    t0 = s["stopped_at_s"]
    held = (t > t0 + 0.01) & (t < t0 + 0.5)
    assert np.abs(rec.telemetry["force_w"][held]).max() < 1e-9    # force off, then only gravity compensation
    assert np.abs(torque[held]).max() > 0.05                      # the handle is held up
    assert np.array_equal(torque[-1], np.zeros(3))                # and let go at the end
    assert t[-1] - t0 < 1.01


def test_a_sigint_the_shell_ignored_stays_ignored(tmp_path):
    rc, s, _, _, err = _run_then_signal(tmp_path, 2, ignore_sigint=True, duration="2")
    assert rc == 0, err
    assert s["interrupted"] is False and s["ticks"] + s["periods_skipped"] == 4000


def test_a_recording_torn_by_kill_9_is_read_and_played_up_to_the_tear(tmp_path):
    import time

    path = tmp_path / "torn.mcap"
    p = subprocess.Popen([sys.executable, "-m", "rcube", "run", "--no-fifo", "--no-latency-qos", "--rate", "2000",
                          "--duration", "20", "--scene", "spring", "--hand", "circle", "--record", str(path)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while (not path.exists() or path.stat().st_size < 600_000) and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        p.kill()
        p.wait()
    rec = read_recording(path)
    assert rec.torn and "read up to the tear" in rec.torn, rec.torn
    n = len(rec.telemetry["tick"])
    assert n > 500 and np.array_equal(rec.telemetry["tick"], np.arange(n))
    r = rcube_cmd("replay", str(path), "--out", str(tmp_path / "torn.png"))
    assert r.returncode == 0 and "is torn" in r.stderr, r.stderr
    s = rcube.Session.from_recording(path).run(realtime=False)
    # Equal torques up to the tear, but a torn recording is not called identical.
    p = s["playback"]
    assert p["torques_equal"] and p["torn"] and not p["identical"] and s["ticks"] == n
    assert any("played up to the tear" in w for w in s["warnings"]), s["warnings"]


def _rewrite_recording(src, dst, *, metadata=None, drop_batch=None):
    """Copy a recording with its metadata changed and/or one /rcube/ticks message left out."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with open(src, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        msgs = list(reader.iter_messages())
    meta["rcube.session"].update(metadata or {})
    with open(dst, "wb") as f:
        w = Writer(f)
        w.start()
        w.add_metadata("rcube.session", meta["rcube.session"])
        ids, batch = {}, 0
        for schema, channel, m in msgs:
            if channel.topic not in ids:
                sid = w.register_schema(schema.name, schema.encoding, schema.data) if schema else 0
                ids[channel.topic] = w.register_channel(channel.topic, channel.message_encoding, sid)
            if channel.topic == "/rcube/ticks":
                batch += 1
                if batch == drop_batch:
                    continue
            w.add_message(ids[channel.topic], m.log_time, m.data, m.publish_time)
        w.finish()


def test_a_recording_with_lost_ticks_or_edited_metadata_is_not_called_identical(recorded, tmp_path):
    path, _ = recorded
    whole = rcube.Session.from_recording(path).run(realtime=False)["playback"]
    assert whole["identical"] and whole["problems"] == []
    lost = tmp_path / "lost.mcap"
    _rewrite_recording(path, lost, drop_batch=5)                     # ticks 400..499
    p = rcube.Session.from_recording(lost).run(realtime=False)["playback"]
    assert not p["identical"] and any("ticks 400..499 are missing (100 lost)" in x for x in p["problems"]), p
    edited = tmp_path / "edited.mcap"
    _rewrite_recording(path, edited, metadata={"rate_hz": "5000"})
    p = rcube.Session.from_recording(edited).run(realtime=False)["playback"]
    assert not p["identical"] and any("rate_hz = 5000 Hz does not match" in x for x in p["problems"]), p
    r = rcube_cmd("run", "--playback", str(edited), "--stepped")
    assert r.returncode == 0 and "rate_hz = 5000 Hz does not match" in r.stdout + r.stderr, r.stdout + r.stderr



def test_a_recording_whose_end_summary_or_faults_were_changed_is_not_called_identical(recorded, tmp_path):
    from mcap.reader import make_reader
    from mcap.writer import Writer

    path, _ = recorded

    def rewrite(dst, keep):
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            msgs = list(reader.iter_messages())
        ticks = [m for _, c, m in msgs if c.topic == "/rcube/ticks"]
        with open(dst, "wb") as f:
            w = Writer(f)
            w.start()
            w.add_metadata("rcube.session", meta["rcube.session"])
            ids = {}
            for schema, channel, m in msgs:
                data = keep(channel.topic, m, ticks)
                if data is None:
                    continue
                if channel.topic not in ids:
                    sid = w.register_schema(schema.name, schema.encoding, schema.data) if schema else 0
                    ids[channel.topic] = w.register_channel(channel.topic, channel.message_encoding, sid)
                w.add_message(ids[channel.topic], m.log_time, data, m.publish_time)
            w.finish()

    cases = {
        "last ticks dropped": (lambda t, m, ticks: None if t == "/rcube/ticks" and m in ticks[-10:] else m.data,
                               "its summary counts 12345 ticks, 11400 are in the file"),
        "summary removed": (lambda t, m, ticks: None if t == "/rcube/summary" else m.data, "has no summary"),
        "a fault added": (lambda t, m, ticks: (json.dumps({"kind": "encoder_jump", "time_s": 0.5}).encode()
                                               if t == "/rcube/faults" and b"hall_mismatch" in m.data else m.data),
                          "the recording's faults"),
    }
    for name, (keep, says) in cases.items():
        dst = tmp_path / f"{name.replace(' ', '_')}.mcap"
        rewrite(dst, keep)
        p = rcube.Session.from_recording(dst).run(realtime=False)["playback"]
        assert not p["identical"] and any(says in x for x in p["problems"]), (name, p)


def test_a_session_with_the_feed_forward_on_warns_of_its_noise():
    on = stepped(scene="free", hand="push", duration=0.2, feedforward=True)
    assert any("feed-forward's θ̈" in w for w in on.summary["warnings"]), on.summary["warnings"]
    off = stepped(scene="free", hand="push", duration=0.2)
    assert not any("feed-forward" in w for w in off.summary["warnings"])
    late = stepped(scene="free", hand="push", duration=0.2, schedule=[(0.1, {"feedforward": True})])
    assert any("feed-forward's θ̈" in w for w in late.summary["warnings"])
