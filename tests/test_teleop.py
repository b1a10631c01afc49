"""Teleoperation: the stability of each stabiliser under delay (in lockstep, deterministic), the
probe's contact force against MuJoCo's own, transparency in free motion and on a compliant
object, the clutch, the slave's checks, the link's own watchdog, the messages with rosbags, and
`rcube teleop` over Zenoh as a user runs it (both processes, the recording, the report)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import rcube
from rcube import _native
from rcube.teleop import lockstep, metrics
from rcube.teleop.slave import LINK, Mapping, Slave
from rcube.teleop.world import PROBE_RADIUS, SPRING_AT, SPRING_STIFFNESS, SPRING_TOP

RCUBE = [sys.executable, "-m", "rcube"]
# A stiff contact, held: the table under a push held for 3 s.
STIFF_PUSH = {"hand": "push:hold=3", "duration": 5.0}


def test_the_plain_coupling_goes_unstable_under_delay_and_tdpa_and_waves_stay_stable():
    runs = {s: lockstep.run(stabiliser=s, delay=0.02, jitter=0.005, seed=3, **STIFF_PUSH)["summary"]
            for s in ("none", "tdpa", "wave")}
    none, tdpa, wave = runs["none"], runs["tdpa"], runs["wave"]
    assert not none["stable"]
    # Unstable both ways: the link generated energy and the force oscillates.
    assert min(none["energy_observed_min_j"].values()) < -metrics.ENERGY_EPS
    assert none["oscillation_rms_n"] > 2 * metrics.OSCILLATION_N
    for r in (tdpa, wave):
        assert r["stable"], r
        assert min(r["energy_observed_min_j"].values()) >= -metrics.ENERGY_EPS
        assert r["oscillation_rms_n"] < metrics.OSCILLATION_N
        assert r["max_contact_force_n"] > 0.5, "the probe touched the table"
    assert tdpa["energy_dissipated_j"]["slave"] > 0, "TDPA's slave port acted"
    # Without delay the plain coupling is stable too: the delay is what breaks it.
    assert lockstep.run(stabiliser="none", **STIFF_PUSH)["summary"]["stable"]


def test_a_run_is_reproducible_from_its_seed():
    a = lockstep.run(stabiliser="tdpa", delay=0.01, jitter=0.005, loss=0.05, seed=11, duration=2.0)["summary"]
    b = lockstep.run(stabiliser="tdpa", delay=0.01, jitter=0.005, loss=0.05, seed=11, duration=2.0)["summary"]
    c = lockstep.run(stabiliser="tdpa", delay=0.01, jitter=0.005, loss=0.05, seed=12, duration=2.0)["summary"]
    assert a == b
    assert a != c
    assert 0 < a["force_msgs_received"] < a["pose_msgs_sent"], "losses dropped some"


def test_the_probe_s_contact_force_is_mujoco_s_own():
    r = lockstep.run(stabiliser="tdpa", hand="push", duration=3.0)
    s = r["samples"]
    c, jc = s["contact"], s["joint_contact"]
    touching = np.linalg.norm(c, axis=1) > 0.5
    assert touching.sum() > 500
    # The constraint force on the probe's three slide joints (world axes) is the same force,
    # reached another way: within 1 %.
    err = np.linalg.norm(c[touching] - jc[touching], axis=1) / np.linalg.norm(jc[touching], axis=1)
    assert err.max() < 0.01, err.max()
    # And at one step, summed here from mj_contactForce in the world frame.
    import mujoco

    sl = Slave([0, 0, 0.4], mapping=Mapping(origin=(0, 0, PROBE_RADIUS - 0.001)))
    for _ in range(50):
        sl.step(0.0)
    m, d = sl.model, sl.data
    total = np.zeros(3)
    for i in range(d.ncon):
        con = d.contact[i]
        if sl.probe_geom in (con.geom1, con.geom2):
            f = np.zeros(6)
            mujoco.mj_contactForce(m, d, i, f)
            w = np.asarray(con.frame).reshape(3, 3).T @ f[:3]
            total += w if con.geom2 == sl.probe_geom else -w
    assert np.linalg.norm(total) > 0.1
    assert np.allclose(sl.contact_force(), total, rtol=0.01, atol=1e-9)
    assert total[2] > 0, "the table pushes the probe up"


def test_free_motion_is_transparent_and_a_soft_object_feels_its_stiffness():
    # Free motion: a 20 mm stroke at 1 Hz in the air.
    r = lockstep.run(stabiliser="tdpa", hand="sine:axis=x,amplitude=0.02,freq=1", duration=3.0,
                     mapping=Mapping(origin=(0, 0, 0.03)))["summary"]
    assert r["max_contact_force_n"] == 0.0
    assert r["free_motion_force_rms_n"] <= 0.1, r["free_motion_force_rms_n"]
    # The 300 N/m spring plate under the handle: the stiffness the hand feels (its force against
    # the handle's depth) against the stiffness the probe meets (the contact force against the
    # probe's depth), during the press.
    origin = (SPRING_AT[0], SPRING_AT[1], SPRING_TOP + PROBE_RADIUS + 0.002)
    out = lockstep.run(stabiliser="tdpa", hand="push:depth=0.02,hold=1", duration=3.5, mapping=Mapping(origin=origin))
    s = out["samples"]
    pressing = np.linalg.norm(s["contact"], axis=1) > 0.3
    k_hand = metrics.perceived_stiffness(s["x_master"], s["force_hand"], pressing)
    k_obj = metrics.perceived_stiffness(s["probe"], s["contact"], pressing)
    assert k_obj is not None and abs(k_obj - SPRING_STIFFNESS) / SPRING_STIFFNESS < 0.1, k_obj
    assert abs(k_hand - k_obj) / k_obj <= 0.2, (k_hand, k_obj)


def test_the_clutch_holds_the_slave_and_reanchors_without_a_jump():
    # Button 1 held from 1.0 to 1.6 s of a stroke in the air: the probe holds while the master
    # moves, and after the release it follows from where it was held.
    hand = "sine:axis=x,amplitude=0.02,freq=0.5,press=1@1.0-1.6"
    out = lockstep.run(stabiliser="tdpa", hand=hand, duration=3.0, mapping=Mapping(origin=(0, 0, 0.03)))
    s = out["samples"]
    t, probe, xm = s["t"], s["probe"], s["x_master"]
    held = (t > 1.05) & (t < 1.55)
    assert np.ptp(xm[held, 0]) > 0.01, "the master moved"
    assert np.ptp(probe[held, 0]) < 1e-3, "the slave held"
    after = (t > 1.6) & (t < 1.7)
    assert np.max(np.abs(np.diff(probe[after, 0]))) < 2e-4, "no jump at the release"
    # The master's motion since the release is the probe's.
    k0, k1 = np.searchsorted(t, 1.7), np.searchsorted(t, 2.5)
    assert abs((xm[k1, 0] - xm[k0, 0]) - (probe[k1, 0] - probe[k0, 0])) < 2e-3


def test_the_slave_drops_malformed_stale_and_out_of_order_samples():
    sl = Slave([0, 0, 0.4], timeout=0.02)
    good = {"seq": 5, "stamp": 1.0, "position": [0, 0, 0.4], "velocity": [0, 0, 0], "wave": [0, 0, 0], "energy_in": 0.0,
            "buttons": 0}
    assert sl.receive(good, 1.001) is None
    assert sl.receive({**good, "seq": 4, "stamp": 1.0005}, 1.002) == "out_of_order"
    assert sl.receive({**good, "seq": 6, "stamp": 0.9}, 1.002) == "stale"
    assert sl.receive({**good, "seq": 7, "position": [float("nan"), 0, 0]}, 1.002) == "malformed"
    assert sl.receive({**good, "seq": 8, "energy_in": -1.0}, 1.002) == "malformed"
    assert sl.receive({"seq": 9}, 1.002) == "malformed"
    c = sl.counts
    assert (c.taken, c.out_of_order, c.stale, c.malformed) == (1, 1, 1, 3)
    # A master started again after a silence (its sequence from 1) is taken as a new link.
    assert sl.receive({**good, "seq": 1, "stamp": 1.5}, 1.5) is None
    # And the master: the port drops what the slave sends wrong.
    port = _native.MasterPort(json.dumps({"stabiliser": "tdpa"}))
    ok = {"seq": 1, "stamp": 1.0, "force": [0, 0, 1.0], "wave": [0, 0, 0], "energy_in": 0.0, "energy_out": 0.0,
          "dissipated": 0.0, "observed": 0.0, "contact": [0, 0, 0], "clutched": False}
    assert port.receive(ok, 1.001) is None
    assert port.receive({**ok, "seq": 1}, 1.002) == "out_of_order"
    assert port.receive({**ok, "seq": 2, "force": [1e6, 0, 0]}, 1.002) == "malformed"
    assert port.receive({"seq": 3}, 1.002) == "malformed"
    assert port.stats()["dropped"] == {"malformed": 2, "stale": 0, "out_of_order": 1}


def test_a_silent_slave_s_force_is_off_the_hand_within_50_ms():
    r = lockstep.run(stabiliser="tdpa", hand="push:hold=3", duration=3.0, drop_slave_after=2.0)["summary"]
    assert r["force_zero_after_drop_ms"] is not None and r["force_zero_after_drop_ms"] <= 50.0, r["force_zero_after_drop_ms"]
    # Not before the link's timeout: the force was there until then.
    assert r["force_zero_after_drop_ms"] >= LINK["timeout_margin"] * 1e3 - 1.0
    assert r["watchdog_trips"] == 1


def test_bad_worlds_and_settings_are_refused_by_name(tmp_path):
    with pytest.raises(ValueError, match="probe"):
        Slave([0, 0, 0.4], world="<mujoco><worldbody><geom type='plane' size='1 1 1'/></worldbody></mujoco>")
    with pytest.raises(ValueError, match="not a MuJoCo world"):
        Slave([0, 0, 0.4], world="<mujoco><nonsense/></mujoco>", origin_name="bad.xml")
    with pytest.raises(ValueError, match="scale"):
        Slave([0, 0, 0.4], mapping=Mapping(scale=float("nan")))
    with pytest.raises(ValueError, match="stabiliser"):
        Slave([0, 0, 0.4], stabiliser="magic")
    with pytest.raises(ValueError, match="loss"):
        _native.Link(0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="reserve"):
        _native.MasterPort(json.dumps({"reserve": -1.0}))
    with pytest.raises(ValueError, match="bogus"):
        _native.MasterPort(json.dumps({"bogus": 1}))
    for args, msg in ((["--loss", "1.5"], "--loss"), (["--delay-ms", "nan"], "--delay-ms"), (["--duration", "0"], "--duration"),
                      (["--scene", str(tmp_path / "none.xml")], "none.xml"), (["--drop-slave-after", "9"], "--drop-slave-after"),
                      (["--seed", "-1"], "--seed"), (["--scale", "1e9"], "scale"), (["--offset", "0", "nan", "0"], "origin")):
        p = subprocess.run(RCUBE + ["teleop", "--lockstep", "--duration", "1", *args], capture_output=True, text=True)
        assert p.returncode == 2 and msg in p.stderr, (args, p.stderr)


def test_another_world_loads_with_scene(tmp_path):
    # A world of one's own: a plane at z = 0 and the probe, nothing else.
    world = tmp_path / "plane.xml"
    world.write_text(f"""<mujoco><option timestep="0.001"/><worldbody>
      <geom name="floor" type="plane" size="0.2 0.2 0.01" solref="0.002 1"/>
      <body name="probe" gravcomp="1">
        <joint name="probe_x" type="slide" axis="1 0 0"/><joint name="probe_y" type="slide" axis="0 1 0"/>
        <joint name="probe_z" type="slide" axis="0 0 1"/>
        <geom name="probe" type="sphere" size="{PROBE_RADIUS}" mass="0.05"/>
      </body></worldbody></mujoco>""")
    p = subprocess.run(RCUBE + ["teleop", "--lockstep", "--scene", str(world), "--hand", "push", "--duration", "3", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["max_contact_force_n"] > 0.5 and s["stable"], s
    # A world whose probe slides along the wrong axis is refused, by its file's name.
    z = 'name="probe_z" type="slide" axis='
    world.write_text(world.read_text().replace(z + '"0 0 1"', z + '"1 0 0"'))
    p = subprocess.run(RCUBE + ["teleop", "--lockstep", "--scene", str(world), "--duration", "1"], capture_output=True, text=True)
    assert p.returncode == 2 and "plane.xml" in p.stderr and "probe_z" in p.stderr, p.stderr


def test_the_link_s_messages_decode_with_rosbags():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from rcube.client import encode
    from rcube.live import SERVICE

    ts = get_typestore(Stores.ROS2_HUMBLE)
    types = get_types_from_msg(SERVICE["teleop_master_msg"], "rcube_msgs/msg/TeleopMaster")
    types.update(get_types_from_msg(SERVICE["teleop_slave_msg"], "rcube_msgs/msg/TeleopSlave"))
    ts.register(types)
    v = {"x": 0.1, "y": -0.2, "z": 0.3}
    master = {"header": {"stamp": {"sec": 5, "nanosec": 7}, "frame_id": "world"}, "seq": 42, "position": v, "velocity": v,
              "force": v, "buttons": 3, "stabiliser": "tdpa", "energy_in": 0.5, "energy_out": 0.25, "dissipated": 0.125,
              "observed": -0.01, "wave": v}
    m = ts.deserialize_cdr(encode("rcube_msgs/msg/TeleopMaster", master), "rcube_msgs/msg/TeleopMaster")
    assert (m.seq, m.buttons, m.stabiliser, m.energy_out, m.wave.z) == (42, 3, "tdpa", 0.25, 0.3)
    slave = {"header": {"stamp": {"sec": 5, "nanosec": 7}, "frame_id": "world"}, "seq": 9, "force": v, "wave": v,
             "energy_in": 1.0, "energy_out": 0.5, "dissipated": 0.0, "observed": 0.5, "contact": v, "clutched": True}
    s = ts.deserialize_cdr(encode("rcube_msgs/msg/TeleopSlave", slave), "rcube_msgs/msg/TeleopSlave")
    assert (s.seq, s.clutched, s.contact.y, s.energy_in) == (9, True, -0.2, 1.0)
    # rosbags' own encoding is ours, byte for byte.
    T = ts.types
    vec = T["geometry_msgs/msg/Vector3"](x=0.1, y=-0.2, z=0.3)
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=5, nanosec=7), frame_id="world")
    theirs = ts.serialize_cdr(T["rcube_msgs/msg/TeleopSlave"](header=hdr, seq=9, force=vec, wave=vec, energy_in=1.0,
                                                              energy_out=0.5, dissipated=0.0, observed=0.5, contact=vec,
                                                              clutched=True), "rcube_msgs/msg/TeleopSlave")
    assert bytes(theirs) == encode("rcube_msgs/msg/TeleopSlave", slave)


def test_rcube_teleop_over_zenoh_records_both_sides_and_the_report_shows_it(tmp_path):
    rec = tmp_path / "teleop.mcap"
    p = subprocess.run(RCUBE + ["teleop", "--slave", "mujoco", "--hand", "push", "--duration", "4", "--drop-slave-after", "3.5",
                                "--record", str(rec), "--json"], capture_output=True, text=True, timeout=240)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    # The master's port runs in the service's own thread at 1 kHz; the slave is a Python process
    # sharing two cores with it and the recorder, so its rate is a benchmark's figure (rcube
    # bench-teleop), not this test's: here every force it sent arrived, over most of the run.
    assert s["pose_msgs_sent"] > 3000, s
    assert s["force_msgs_received"] == s["force_msgs_sent"] > 1500, s
    assert s["latency_p99_ms"] is not None and s["latency_p99_ms"] < 50
    assert s["max_contact_force_n"] > 0.5, "the push touched the table"
    assert s["force_zero_after_drop_ms"] is not None and s["force_zero_after_drop_ms"] <= 50.0, s["force_zero_after_drop_ms"]
    assert s["stable"], s
    assert set(s["energy_observed_j"]) == {"master", "slave"}
    # The drop trips the link's watchdog (a loaded host's slave may have tripped it before).
    assert s["watchdog_trips"] >= 1
    for k in ("teleop/master", "teleop/slave", "teleop/contact", "teleop/slave_state"):
        assert s["messages_recorded"][k] > 0, k
    from rcube.teleop.record import FORMAT_VERSION, is_teleop, read

    assert is_teleop(str(rec))
    got = read(str(rec))
    assert len(got["samples"]["teleop/master"]) > 3000
    assert got["metadata"]["format_version"] == str(FORMAT_VERSION) == str(_native.RECORDING_FORMAT)
    out = tmp_path / "report"
    p = subprocess.run(RCUBE + ["report", "--out", str(out), "--session", str(rec)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    html = (out / "report.html").read_text()
    assert "Teleoperation session" in html and (out / "teleop.png").exists()
    results = json.loads((out / "results.json").read_text())
    assert results["teleop"]["master_samples"] > 3000 and results["teleop"]["stable"] is True


def test_the_slave_s_samples_go_under_the_lease_and_the_link_s_checks():
    """`serve --teleop` in this process: samples from the lease's holder are taken, another
    sender's are refused as not_owner, and a malformed one is counted, never rendered."""
    import socket
    import struct
    import time

    import zenoh

    from rcube.client import _stamp, encode, zenoh_config

    dev = rcube.Device.prototype()
    s = rcube.Session(dev, hand="hold", rate=1000, duration=60, keep_telemetry=False)
    cfg = s.runtime_config(realtime=True)
    cfg.pop("schedule", None)
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        ep = f"tcp/127.0.0.1:{sock.getsockname()[1]}"
    o = {"name": "teleop-lease", "listen": [ep], "publish_hz": 100, "teleop": {"stabiliser": "none"}}
    svc = _native.Service(dev._n, json.dumps(cfg), json.dumps(o))
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}

    def sample(seq, fz=1.0):
        return encode("rcube_msgs/msg/TeleopSlave", {
            "header": {"stamp": _stamp(), "frame_id": "world"}, "seq": seq, "force": {**zero, "z": fz}, "wave": zero,
            "energy_in": 0.0, "energy_out": 0.0, "dissipated": 0.0, "observed": 0.0, "contact": zero, "clutched": False})

    try:
        with zenoh.open(zenoh_config(ep)) as z:
            masters = []
            z.declare_subscriber("rcube/teleop-lease/teleop/master", lambda smp: masters.append(smp))
            key = "rcube/teleop-lease/teleop/slave"
            time.sleep(0.3)
            for k in range(1, 200):
                z.put(key, sample(k), attachment=b"sender=slave-a")
                if k == 100:
                    z.put(key, sample(1000, fz=3.0), attachment=b"sender=intruder")
                    z.put(key, b"\x00\x01\x00\x00garbage", attachment=b"sender=slave-a")
                    # A NaN force: our encoder refuses to write one, so it is put in by hand.
                    one = struct.pack("<d", 1.0)
                    nan = sample(k).replace(one, struct.pack("<d", float("nan")))
                    z.put(key, nan, attachment=b"sender=slave-a")
                time.sleep(0.002)
            time.sleep(0.1)
            st = svc.stats()
        t = st["teleop"]
        assert st["rejected"]["not_owner"] == 1
        assert t["taken"] == 199 and t["dropped"]["malformed"] == 2, t
        assert len(masters) > 100, "the master's samples are published"
        # The force on the hand, as the master's samples report it: the slave's 1 N once ramped in,
        # never the intruder's 3 N nor a bad sample's.
        fz = [_native.cdr_decode("rcube_msgs/msg/TeleopMaster", m.payload.to_bytes())["force"]["z"]
              for m in masters]
        assert max(fz) == pytest.approx(1.0, abs=0.05), max(fz)
        assert all(np.isfinite(fz))
    finally:
        out = svc.stop()
    assert out["service"]["teleop"]["taken"] == 199


def _teleop_file(path, version):
    """A teleoperation recording as the writer lays it out, of format `version` (None: none
    written, as before the recordings carried it), with one master sample."""
    from mcap.writer import Writer

    from rcube.client import TYPES, encode

    meta = {"kind": "teleop"} | ({} if version is None else {"format_version": str(version)})
    v = lambda x, y, z: {"x": x, "y": y, "z": z}  # noqa: E731
    msg = {"header": {"stamp": {"sec": 1, "nanosec": 5}, "frame_id": "world"}, "seq": 3, "position": v(0.1, 0.2, 0.3),
           "velocity": v(0.0, 0.0, 0.0), "force": v(0.0, 0.0, 1.0), "buttons": 0, "stabiliser": "tdpa", "energy_in": 0.0,
           "energy_out": 0.0, "dissipated": 0.0, "observed": 0.0, "wave": v(0.0, 0.0, 0.0)}
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="rcube")
        w.add_metadata("rcube", meta)
        ty = TYPES["teleop/master"]
        sid = w.register_schema(name=ty, encoding="ros2msg", data=_native.ros2msg_schema(ty).encode())
        ch = w.register_channel(topic="/teleop/master", message_encoding="cdr", schema_id=sid)
        w.add_message(channel_id=ch, log_time=2_000_000_000, publish_time=2_000_000_000, data=encode(ty, msg))
        w.finish()


def test_teleop_recordings_are_versioned_and_older_ones_still_read(tmp_path):
    from rcube.teleop.record import FORMAT_VERSION, is_teleop, read

    for version in (None, FORMAT_VERSION):
        p = tmp_path / f"v{version}.mcap"
        _teleop_file(p, version)
        assert is_teleop(str(p))
        (t, m), = read(str(p))["samples"]["teleop/master"]
        assert t == 2.0 and m["seq"] == 3 and m["force"]["z"] == 1.0
    newer = tmp_path / "newer.mcap"
    _teleop_file(newer, FORMAT_VERSION + 1)
    refusal = f"recording format version {FORMAT_VERSION + 1}: this rcube reads up to {FORMAT_VERSION}"
    with pytest.raises(ValueError, match=refusal):
        read(str(newer))
    garbled = tmp_path / "garbled.mcap"
    _teleop_file(garbled, "1e308")
    with pytest.raises(ValueError, match=r"garbled.mcap: format_version = '1e308': not a recording format version"):
        read(str(garbled))


def test_an_authenticated_slave_answers_as_its_principal_and_another_s_password_cannot(monkeypatch):
    """`serve --teleop` with authenticated senders (the shipped example): `rcube slave
    --principal alice` with alice's password is taken, under her name; the same slave with
    bob's password and alice's name is dropped by access control, never taken."""
    import socket
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    auth = root / "examples" / "zenoh-authenticated"
    monkeypatch.chdir(root)
    dev = rcube.Device.prototype()
    s = rcube.Session(dev, hand="hold", rate=1000, duration=60, keep_telemetry=False)
    cfg = s.runtime_config(realtime=True)
    cfg.pop("schedule", None)

    def port():
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            return sock.getsockname()[1]

    ep = f"tcp/127.0.0.1:{port()}"
    o = {"name": "teleop-auth", "listen": [ep], "publish_hz": 100, "teleop": {"stabiliser": "tdpa"},
         "senders": "authenticated", "zenoh_config": str(auth / "service.json5")}
    svc = _native.Service(dev._n, json.dumps(cfg), json.dumps(o))
    try:
        def slave(password_of):
            return subprocess.run(RCUBE + ["slave", "mujoco", "--name", "teleop-auth", "--listen", f"tcp/127.0.0.1:{port()}",
                                           "--connect", ep, "--principal", "alice", "--zenoh-config",
                                           str(auth / f"{password_of}.json5"), "--duration", "1.5", "--json"],
                                  capture_output=True, text=True, timeout=120, cwd=root)

        forged = slave("bob")
        assert forged.returncode == 0, forged.stderr
        assert json.loads(forged.stdout)["sent"] > 100
        time.sleep(0.1)
        assert svc.stats()["teleop"]["taken"] == 0, svc.stats()
        honest = slave("alice")
        assert honest.returncode == 0, honest.stderr
        st = svc.stats()
        assert st["teleop"]["taken"] > 100, st
        assert st["lease_changes"] == 1 and st["rejected"]["not_owner"] == 0, st
    finally:
        svc.stop()
