"""The Zenoh service over a real session on loopback, with the Python client: every state key
decodes with an independent ROS 2 implementation (rosbags), commands encoded by rosbags act, a
client that joins late receives continuously, the lease and its takeover, the watchdog when
commands stop, button presses reaching a client, `rcube serve` / `list` / `echo` as a user runs
them, and the service refusing, then serving, an endpoint across two network namespaces."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import rcube
from rcube import _native
from rcube.client import Client, encode
from rcube.live import SERVICE, STATE_KEYS

RCUBE = [sys.executable, "-m", "rcube"]
ROOT = Path(__file__).resolve().parents[1]
# The shipped example of authenticated senders: two users, each commanding under its own name.
AUTH = ROOT / "examples" / "zenoh-authenticated"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def serving(hand="hold", rate=1000, name="py-svc", publish_hz=1000, **opts):
    """A service on the prototype's twin, in this process, on a free loopback port."""
    dev = rcube.Device.prototype()
    s = rcube.Session(dev, hand=hand, rate=rate, duration=120, keep_telemetry=False,
                      safety={"max_stall": 0.5, "overrun_fraction": 0.9})
    cfg = s.runtime_config(realtime=True)
    cfg.pop("schedule", None)
    ep = f"tcp/127.0.0.1:{free_port()}"
    o = {"name": name, "listen": [ep], "publish_hz": publish_hz, **opts}
    svc = _native.Service(dev._n, json.dumps(cfg), json.dumps(o))
    try:
        yield svc, ep, name
    finally:
        svc.stop()


@pytest.fixture(scope="module")
def typestore():
    ts = get_typestore(Stores.ROS2_HUMBLE)
    crtk = "std_msgs/Header header\nstring state\nbool is_homed\nbool is_busy\n"
    types = get_types_from_msg(crtk, "crtk_msgs/msg/OperatingState")
    types.update(get_types_from_msg(SERVICE["operating_state_msg"], "rcube_msgs/msg/OperatingState"))
    types.update(get_types_from_msg(SERVICE["motor_thermal_msg"], "rcube_msgs/msg/MotorThermal"))
    ts.register(types)
    return ts


def test_every_state_key_decodes_with_rosbags_and_a_rosbags_command_acts(typestore):
    import zenoh

    from rcube.client import zenoh_config

    with serving(hand="hold:press=1@0.0-100") as (svc, ep, name):
        raw: dict[str, bytes] = {}
        with zenoh.open(zenoh_config(ep)) as z:
            for k in SERVICE["keys"]:
                if k["role"] == "state" and k["type"] != "application/json":
                    def keep(sample, k=k["suffix"]):
                        raw[k] = sample.payload.to_bytes()

                    z.declare_subscriber(f"rcube/{name}/{k['suffix']}", keep)
            time.sleep(0.5)
            # A WrenchStamped encoded by rosbags, streamed, in the device frame.
            T = typestore.types
            f_r = np.array([0.3, 0.2, -0.8])
            for _ in range(150):
                t = time.time()
                msg = T["geometry_msgs/msg/WrenchStamped"](
                    header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=int(t % 1 * 1e9)),
                                                    frame_id="device"),
                    wrench=T["geometry_msgs/msg/Wrench"](force=T["geometry_msgs/msg/Vector3"](x=f_r[0], y=f_r[1], z=f_r[2]),
                                                         torque=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)))
                z.put(f"rcube/{name}/servo_cf", bytes(typestore.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped")),
                      attachment=b"sender=rosbags")
                time.sleep(0.005)
            got = dict(raw)
        de = typestore.deserialize_cdr
        cf = de(got["measured_cf"], "geometry_msgs/msg/WrenchStamped")
        c_wr = rcube.Device.prototype().C_WR
        applied = np.array([cf.wrench.force.x, cf.wrench.force.y, cf.wrench.force.z])
        assert np.allclose(applied, c_wr @ f_r, atol=0.05), (applied, c_wr @ f_r)
        assert cf.header.frame_id == "world"
        cp = de(got["measured_cp"], "geometry_msgs/msg/PoseStamped")
        st = svc.state()
        assert np.allclose([cp.pose.position.x, cp.pose.position.y, cp.pose.position.z], st["position_w"], atol=1e-3)
        assert abs(time.time() - (cp.header.stamp.sec + cp.header.stamp.nanosec * 1e-9)) < 0.5
        q = cp.pose.orientation
        assert abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1) < 1e-9
        de(got["measured_cv"], "geometry_msgs/msg/TwistStamped")
        js = de(got["measured_js"], "sensor_msgs/msg/JointState")
        assert list(js.name) == SERVICE["joint_names"] and len(js.effort) == 3
        joy = de(got["buttons"], "sensor_msgs/msg/Joy")
        assert list(joy.buttons) == [1, 0]
        op = de(got["operating_state"], "rcube_msgs/msg/OperatingState")
        assert (op.state, op.is_homed, list(op.faults)) == ("ENABLED", True, [])
        # A CRTK reader reads the same payload's first four fields.
        crtk = de(got["operating_state"][: len(got["operating_state"]) - 4], "crtk_msgs/msg/OperatingState")
        assert crtk.state == "ENABLED"
        # The windings warmed a little by the hold, below the limit; the peak torque allowed.
        th = de(got["motor_thermal"], "rcube_msgs/msg/MotorThermal")
        dev = rcube.Device.prototype()
        assert list(th.name) == ["motor1", "motor2", "motor3"] and th.max_winding == dev.params["thermal"]["max_winding"]
        assert all(dev.params["thermal"]["ambient"] <= t < th.max_winding for t in th.winding_temperature), th
        assert list(th.torque_limit) == [dev.params["motors"]["peak_torque"]] * 3
        assert svc.stats()["received"]["servo_cf"] == 150


def test_a_client_that_joins_late_receives_continuously():
    with serving(publish_hz=1000) as (svc, ep, name):
        time.sleep(2.0)
        stamps = []
        with Client(name, ep) as c:
            c.on("measured_cp", lambda m: stamps.append(m["header"]["stamp"]["sec"] + m["header"]["stamp"]["nanosec"] * 1e-9))
            time.sleep(3.0)
            n = len(stamps)
        gaps = np.diff(stamps)
        assert n > 0.9 * 3000, n
        assert gaps.max() < 0.05, f"a gap of {gaps.max() * 1e3:.1f} ms"
        assert svc.finished() is False


def test_the_client_state_commands_queries_and_watchdog():
    with serving() as (svc, ep, name), Client(name, ep) as c:
        info = c.info()
        assert info["format_version"] == SERVICE["info_format"] and info["name"] == name
        assert info["limits"]["max_force_n"] == 4.0
        model = c.model()
        m = np.array(model["mass_matrix_kg_m2"])
        assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0)
        for _ in range(100):
            c.set_force([0.0, 1.0, 0.0])
            time.sleep(0.005)
        st = c.state()
        # One state, one set of names: the client's keys are the live session's (the runtime's list).
        local = svc.state()
        assert set(STATE_KEYS) <= set(st) and set(STATE_KEYS) <= set(local)
        q = st["orientation_wxyz"]
        assert abs(np.linalg.norm(q) - 1) < 1e-9 and np.allclose(q, local["orientation_wxyz"], atol=0.05)
        assert st["is_homed"] is True and local["is_homed"] is True
        assert np.allclose(st["torque_limit_nm"], local["torque_limit_nm"]) and len(st["winding_temp_c"]) == 3
        assert np.allclose(st["force_w"], [0, 1, 0], atol=0.05), st["force_w"]
        assert st["state"] == "ENABLED" and st["buttons"] == [False, False] and st["presence"] is None
        # Commands stop: after the 50 ms timeout the force ramps out over 100 ms.
        time.sleep(0.3)
        assert np.linalg.norm(c.state()["force_w"]) < 0.05
        # A hold pulls the handle toward a point 8 mm away; the scripted hand holds it at the
        # centre with its arm's 300 N/m, so the two springs settle at 200/(200+300) of the way.
        centre = np.array(info["workspace"]["centre_w_m"])
        c.hold(centre + [0.008, 0.0, 0.0])
        deadline = time.monotonic() + 3
        k = info["hold"]["stiffness_n_per_m"]
        while np.linalg.norm(c.state()["position_w"] - centre - [0.008 * k / (k + 300.0), 0, 0]) > 0.0003:
            assert time.monotonic() < deadline, c.state()["position_w"] - centre
            time.sleep(0.02)
        c.release()
        c.pause()
        time.sleep(0.2)
        assert c.state()["state"] == "PAUSED"
        c.resume()
        time.sleep(0.2)
        assert c.state()["state"] == "ENABLED"
        stats = c.stats()
        assert stats["commands_rejected"] == 0, stats
    assert svc.finished() is True  # the service stopped with the block


def test_one_client_commands_at_a_time_until_another_takes_over():
    with serving() as (svc, ep, name), Client(name, ep, sender="first") as a, Client(name, ep, sender="second") as b:
        a.set_force([0, 0, 0.5])
        time.sleep(0.1)
        b.set_force([0, 0, -0.5])
        time.sleep(0.2)
        refused = [s for s in b.status if s["sender"] == "second"]
        assert refused and refused[-1]["cause"] == "not_owner" and refused[-1]["lease_holder"] == "first", b.status
        for _ in range(40):                       # the first's force, streamed, applied in full
            a.set_force([0, 0, 0.5])
            time.sleep(0.005)
        assert a.state()["force_w"][2] == pytest.approx(0.5, abs=0.05)
        assert b.take_lease()["holder"] == "second"
        # Taken over: the force blends from the first's to the second's over 0.2 s (it jumped
        # by their difference in one tick): 60 ms in, it is still nearer the first's.
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.06:
            b.set_force([0, 0, -0.5])
            time.sleep(0.005)
        assert b.state()["force_w"][2] > 0.0, b.state()["force_w"]
        for _ in range(40):
            b.set_force([0, 0, -0.5])
            time.sleep(0.005)
        assert b.state()["force_w"][2] == pytest.approx(-0.5, abs=0.05)
        a.set_force([0, 0, 0.5])
        time.sleep(0.2)
        assert [s["cause"] for s in a.status if s["sender"] == "first"][-1:] == ["not_owner"]
        assert svc.stats()["lease_changes"] >= 2


def test_a_refused_command_is_no_bid_for_the_lease():
    # A stream of refused NaN forces held the lease against a valid client, and an undecodable
    # payload took a free one: a command now takes the lease only once it is applied.
    with serving() as (svc, ep, name), Client(name, ep, sender="noise") as a, Client(name, ep, sender="valid") as b:
        # (The client refuses a NaN itself: the message is made by hand, a sentinel's 8 bytes
        # replaced by a NaN's.)
        import struct

        from rcube.client import TYPES, encode
        good = encode(TYPES["servo_cf"], {"header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "world"},
                                          "wrench": {"force": {"x": 1234.5, "y": 0.0, "z": 0.0},
                                                     "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}})
        nan = good.replace(struct.pack("<d", 1234.5), struct.pack("<d", float("nan")))
        assert nan != good
        for _ in range(20):
            a._put("servo_cf", nan)
            a._put("servo_cf", b"\x00\x01\x02")                       # undecodable
            time.sleep(0.005)
        time.sleep(0.05)
        assert b.lease()["holder"] is None, b.lease()
        b.set_force([0, 0, 0.3])
        time.sleep(0.1)
        assert b.lease()["holder"] == "valid"
        assert not [s for s in b.status if s.get("sender") == "valid" and s["cause"] == "not_owner"], b.status
        causes = {s["cause"] for s in a.status if s.get("sender") == "noise"}
        assert {"non_finite", "malformed"} <= causes, a.status


def test_authenticated_senders_are_who_their_credentials_say(monkeypatch, tmp_path):
    """With `senders = authenticated` and the shipped example, a sender is the principal of its
    key, which access control grants only to the user of that name: bob's credentials cannot
    command, take or hold the lease as alice, a plain key is refused by name, and a peer
    without a password does not get in."""
    monkeypatch.chdir(ROOT)                    # the example names its dictionary from the root
    opts = {"senders": "authenticated", "zenoh_config": str(AUTH / "service.json5")}
    with serving(**opts) as (svc, ep, name), \
            Client(name, ep, principal="alice", config=AUTH / "alice.json5") as alice, \
            Client(name, ep, principal="bob", config=AUTH / "bob.json5") as bob:
        for _ in range(40):
            alice.set_force([0, 0, 0.5])
            time.sleep(0.005)
        assert alice.lease()["holder"] == "alice"
        assert alice.state()["force_w"][2] == pytest.approx(0.5, abs=0.05)
        # bob's credentials on alice's key: access control drops them before the service.
        received = svc.stats()["received"].get("servo_cf", 0)
        with Client(name, ep, principal="alice", config=AUTH / "bob.json5") as forged:
            for _ in range(20):
                forged.set_force([0, 0, -0.5])
                forged._put("state_command", encode("std_msgs/msg/String", {"data": "disable"}))
                time.sleep(0.005)
            with pytest.raises(OSError):
                forged._query("lease", b"take", timeout=1.0, key=forged.command_key("lease"))
            # The name it gives in the attachment is no one's on this service.
            forged._session.put(forged.key("servo_cf"), encode("geometry_msgs/msg/WrenchStamped", {
                "header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "world"},
                "wrench": {"force": {"x": 0.0, "y": 0.0, "z": -0.5}, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}),
                attachment=b"sender=alice")
            # Nor do wildcards over the principals reach anyone's key.
            for ke in (f"rcube/{name}/from/*/servo_cf", f"rcube/{name}/**", "rcube/*/from/**"):
                forged._session.put(ke, b"\x00\x01\x00\x00")
            time.sleep(0.1)
        assert svc.stats()["received"].get("servo_cf", 0) == received
        assert svc.stats()["received"].get("state_command", 0) == 0
        assert alice.state()["state"] == "ENABLED"
        assert min(alice.state()["force_w"][2], 0.5) >= 0.0
        # bob as himself: refused while alice holds it, naming her; then takes it over.
        for _ in range(40):
            alice.set_force([0, 0, 0.5])
            time.sleep(0.005)
        bob.set_force([0, 0, -0.5])
        refused = _until(lambda: [s for s in bob.status if s["sender"] == "bob"])
        assert refused[-1]["cause"] == "not_owner" and refused[-1]["lease_holder"] == "alice", refused
        assert bob.take_lease()["holder"] == "bob"
        # A take on the plain key names no one: refused by the service, the lease stays.
        with Client(name, ep, config=AUTH / "alice.json5") as plain:
            with pytest.raises(PermissionError, match="only from authenticated senders"):
                plain.take_lease()
        assert bob.lease()["holder"] == "bob"
        # The CLI's readers give the user's credentials too.
        alice_cfg = str(AUTH / "alice.json5")
        r = subprocess.run(RCUBE + ["list", "--connect", ep, "--zenoh-config", alice_cfg], capture_output=True, text=True,
                           timeout=60, cwd=ROOT)
        assert r.returncode == 0 and r.stdout.split() == [name], (r.stdout, r.stderr)
        r = subprocess.run(RCUBE + ["echo", "measured_cp", "--connect", ep, "--zenoh-config", alice_cfg, "--count", "1"],
                           capture_output=True, text=True, timeout=60, cwd=ROOT)
        assert r.returncode == 0 and "position:" in r.stdout, (r.stdout, r.stderr)
        r = subprocess.run(RCUBE + ["list", "--connect", ep, "--timeout", "1"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 1 and "no service" in r.stderr, (r.stdout, r.stderr)
        # No password, or a wrong one: no transport at all.
        with pytest.raises(OSError, match="no rcube service"):
            Client(name, ep, timeout=1.0)
        wrong = tmp_path / "wrong.json5"
        wrong.write_text('{ transport: { auth: { usrpwd: { user: "alice", password: "guess" } } } }')
        with pytest.raises(OSError, match="no rcube service"):
            Client(name, ep, timeout=1.0, principal="alice", config=wrong)
    # An access control that lets plain keys in: the service refuses them itself, by cause.
    let_in = tmp_path / "plain.json5"
    let_in.write_text((AUTH / "service.json5").read_text().replace(
        'key_exprs: ["rcube/*/from/bob/**"]', 'key_exprs: ["rcube/*/from/bob/**", "rcube/*/servo_cf"]'))
    with serving(senders="authenticated", zenoh_config=str(let_in)) as (svc, ep, name), \
            Client(name, ep, principal="bob", config=AUTH / "bob.json5") as bob:
        bob._session.put(bob.key("servo_cf"), encode("geometry_msgs/msg/WrenchStamped", {
            "header": {"stamp": {"sec": 1, "nanosec": 0}, "frame_id": "world"},
            "wrench": {"force": {"x": 0.0, "y": 0.0, "z": 1.0}, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}),
            attachment=b"sender=bob")
        got = _until(lambda: [s for s in bob.status if s["cause"] == "unauthenticated"])
        assert "rcube/py-svc/from/<principal>/servo_cf" in got[0]["message"], got
        assert bob.lease()["holder"] is None


@pytest.mark.parametrize("change, says", [
    (None, "needs a Zenoh configuration"),
    (('key_exprs: ["rcube/*/from/bob/**"]', 'key_exprs: ["rcube/*/from/*/**"]'), 'rule "bob-commands" allows'),
    (('{ rules: ["bob-commands"], subjects: ["bob"] }', '{ rules: ["bob-commands"], subjects: ["bob", "alice"] }'),
     'lets subject "alice" send as "bob"'),
    (('default_permission: "deny"', 'default_permission: "allow"'), "default_permission"),
])
def test_authenticated_senders_refuse_an_access_control_that_does_not_bind_them(monkeypatch, tmp_path, change, says):
    monkeypatch.chdir(ROOT)
    opts = {"senders": "authenticated"}
    if change is not None:
        text = (AUTH / "service.json5").read_text()
        assert change[0] in text
        f = tmp_path / "loose.json5"
        f.write_text(text.replace(change[0], change[1]))
        opts["zenoh_config"] = str(f)
    with pytest.raises(ValueError, match=says) as e:
        with serving(**opts):
            pass
    assert change is None or "loose.json5" in str(e.value)


def test_a_dictionary_zenoh_cannot_read_is_named_with_where_it_looked(monkeypatch, tmp_path):
    # Zenoh's own error named neither the file nor the folder it read it from.
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=r'service\.json5: transport\.auth\.usrpwd\.dictionary_file '
                                         r'"examples/zenoh-authenticated/users\.txt": No such file .*working folder'):
        with serving(senders="authenticated", zenoh_config=str(AUTH / "service.json5")):
            pass


def test_button_presses_from_a_hand_script_reach_a_client():
    with serving(hand="hold:press=1@1.0-1.5,press=2@2.0-2.2") as (svc, ep, name), Client(name, ep) as c:
        seen = []
        c.on("buttons", lambda m: seen.append((m["header"]["stamp"]["sec"] + m["header"]["stamp"]["nanosec"] * 1e-9,
                                               tuple(m["buttons"]))))
        time.sleep(2.6)
        states = [b for _, b in seen]
        edges = [states[i] for i in range(1, len(states)) if states[i] != states[i - 1]]
        assert edges[:4] == [(1, 0), (0, 0), (0, 1), (0, 0)], edges
        t_press = [t for (t, b), (_, p) in zip(seen[1:], seen) if b == (0, 1) and p == (0, 0)][0]
        t_release = [t for (t, b), (_, p) in zip(seen[1:], seen) if b == (0, 0) and p == (0, 1)][0]
        assert t_release - t_press == pytest.approx(0.2, abs=0.01)


def test_live_session_commands_that_are_refused_raise_with_their_cause():
    with rcube.Session(hand="hold", rate=1000, duration=30).start() as live:
        for bad, cause in [([np.nan, 0, 0], "non_finite"), ([0, 0, 1e6], "absurd")]:
            with pytest.raises(ValueError) as e:
                live.set_force(bad)
            assert e.value.cause == cause
        with pytest.raises(ValueError) as e:
            live.hold([1.0, 1.0, 1.0])
        assert e.value.cause == "out_of_reach"
        with pytest.raises(ValueError) as e:
            live.set_scene("no-such-scene")
        assert e.value.cause == "bad_scene"
        with pytest.raises(ValueError, match="one of"):
            live.set_mode("flying")
        assert live.state()["state"] == "ENABLED"
    assert live.summary["ticks"] > 0


def _serve(*args, port):
    return subprocess.Popen(RCUBE + ["serve", "--rate", "1000", "--listen", f"tcp/127.0.0.1:{port}", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_rcube_serve_list_echo_and_sigterm():
    port = free_port()
    p = _serve("--hand", "hold:press=2@0-100", "--json", port=port)
    try:
        ep = f"tcp/127.0.0.1:{port}"
        deadline = time.monotonic() + 15
        while True:
            r = subprocess.run(RCUBE + ["list", "--connect", ep], capture_output=True, text=True)
            if r.returncode == 0 or time.monotonic() > deadline:
                break
            time.sleep(0.3)
        assert r.stdout.split() == ["r-cube-prototype"], (r.stdout, r.stderr)
        e = subprocess.run(RCUBE + ["echo", "buttons", "--connect", ep, "--count", "2"],
                           capture_output=True, text=True, timeout=30)
        assert e.returncode == 0, e.stderr
        docs = [d for d in e.stdout.split("---") if d.strip()]
        assert len(docs) == 2 and "buttons:\n- 0\n- 1" in docs[0], e.stdout
        with Client("r-cube-prototype", ep) as c:
            for _ in range(20):
                c.set_force([0, 0, 1.0])
                time.sleep(0.005)
            c._put("servo_cf", b"\x00\x01\x00\x00garbage")
            time.sleep(0.2)
    finally:
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err
    s = json.loads(out)
    assert s["session"]["interrupted"] is True
    assert s["service"]["received"]["servo_cf"] == 21 and s["service"]["rejected"]["malformed"] == 1
    assert s["service"]["watchdog_trips"] >= 1 and s["service"]["messages_sent"] > 100
    assert "stopped by SIGTERM" in err


def test_rcube_serve_refuses_a_remote_endpoint_and_bad_options():
    r = subprocess.run(RCUBE + ["serve", "--listen", "tcp/0.0.0.0:7999"], capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "--allow-remote" in r.stderr, r.stderr
    for args, says in [(["--name", "Bad Name"], "service name"), (["--name", ""], "service name"),
                       (["--publish-hz", "nan"], "--publish-hz nan"), (["--publish-hz", "0"], "publish rate 0"),
                       (["--duration", "0"], "duration = 0: more than 0 s"), (["--rate", "0"], "rate"),
                       (["--listen", "tcp/127.0.0.1:99999"], "the port is a number from 0 to 65535"),
                       (["--listen", "udp/127.0.0.1:7999"], "the scheme is tcp or tls"),
                       (["--listen", "tcp/0.0.0.0:7999", "--allow-remote"], "--senders authenticated"),
                       (["--senders", "authenticated"], "needs a Zenoh configuration"),
                       (["--senders", "nobody"], "invalid choice"),
                       (["--senders", "authenticated", "--zenoh-config", os.devnull], f"{os.devnull}: Empty config file")]:
        r = subprocess.run(RCUBE + ["serve", *args], capture_output=True, text=True, timeout=30)
        assert r.returncode == 2 and says in r.stderr, (args, r.stderr)
        assert ".rs:" not in r.stderr, r.stderr       # no source location of Zenoh's build


def _ns(*cmd):
    subprocess.run(["ip", *cmd], check=True, capture_output=True)


@pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None, reason="network namespaces need root and ip")
def test_across_two_network_namespaces_the_endpoint_needs_the_flag(tmp_path):
    """The service in one namespace, a client in another, joined by a veth pair: the service
    refuses the veth address without --allow-remote, and with it while senders name
    themselves; it serves it with the flag and authenticated senders, to a client who gives
    its user's password."""
    tag = f"{os.getpid() % 10000}"
    a, b = f"rcsvc{tag}", f"rccli{tag}"
    va, vb = f"vs{tag}", f"vc{tag}"
    try:
        _ns("netns", "add", a)
        _ns("netns", "add", b)
        _ns("link", "add", va, "type", "veth", "peer", "name", vb)
        _ns("link", "set", va, "netns", a)
        _ns("link", "set", vb, "netns", b)
        _ns("-n", a, "addr", "add", "10.231.0.1/24", "dev", va)
        _ns("-n", b, "addr", "add", "10.231.0.2/24", "dev", vb)
        for ns, dev in ((a, va), (b, vb)):
            _ns("-n", ns, "link", "set", dev, "up")
            _ns("-n", ns, "link", "set", "lo", "up")
        ep = "tcp/10.231.0.1:7447"
        base = ["ip", "netns", "exec", a, *RCUBE, "serve", "--rate", "1000", "--listen", ep]
        r = subprocess.run(base, capture_output=True, text=True, timeout=30, cwd=ROOT)
        assert r.returncode == 2 and "not loopback" in r.stderr, r.stderr
        r = subprocess.run(base + ["--allow-remote"], capture_output=True, text=True, timeout=30, cwd=ROOT)
        assert r.returncode == 2 and "--senders authenticated" in r.stderr, r.stderr
        auth = ["--senders", "authenticated", "--zenoh-config", str(AUTH / "service.json5")]
        p = subprocess.Popen(base + ["--allow-remote", *auth, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, cwd=ROOT)
        try:
            client = (
                "import rcube, time\n"
                f"c = rcube.connect('r-cube-prototype', {ep!r}, timeout=15, principal='alice', "
                f"config={str(AUTH / 'alice.json5')!r})\n"
                "for _ in range(50):\n    c.set_force([0, 0, 1.0]); time.sleep(0.005)\n"
                "print(round(float(c.state()['force_w'][2]), 2), c.info()['name'])\nc.close()\n"
            )
            r = subprocess.run(["ip", "netns", "exec", b, sys.executable, "-c", client],
                               capture_output=True, text=True, timeout=60)
            assert r.returncode == 0, r.stderr
            assert r.stdout.split() == ["1.0", "r-cube-prototype"], r.stdout
        finally:
            p.send_signal(signal.SIGTERM)
            out, err = p.communicate(timeout=30)
        assert "anyone who reaches this endpoint" in err, err
        assert json.loads(out)["service"]["received"]["servo_cf"] == 50
    finally:
        for ns in (a, b):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def test_the_codec_round_trips_and_refuses_bad_payloads():
    msg = {"header": {"stamp": {"sec": 3, "nanosec": 4}, "frame_id": "world"},
           "wrench": {"force": {"x": 1.0, "y": 2.0, "z": 3.0}, "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}
    b = encode("geometry_msgs/msg/WrenchStamped", msg)
    assert _native.cdr_decode("geometry_msgs/msg/WrenchStamped", b) == msg
    for bad in (b"", b"\x00\x00\x00\x00" + b[4:], b[:10], b + b"\x00" * 8):
        with pytest.raises(ValueError):
            _native.cdr_decode("geometry_msgs/msg/WrenchStamped", bad)
    with pytest.raises(ValueError, match="no message type"):
        _native.cdr_decode("geometry_msgs/msg/Nope", b)


def test_the_remote_sphere_example_renders_from_outside_the_loop():
    """examples/remote_sphere.py against a service whose hand pushes into the sphere: the force
    it sends is the sphere's penalty, and the service applies it."""
    example = os.path.join(os.path.dirname(__file__), "..", "examples", "remote_sphere.py")
    with serving(hand="push:depth=0.015,move=0.5,hold=3", rate=2000) as (svc, ep, name):
        r = subprocess.run([sys.executable, example, "--name", name, "--connect", ep, "--seconds", "2.5"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        words = r.stdout.split()
        depth_mm, peak_n = float(words[2]), float(words[6])
        assert 2.0 < depth_mm < 15.0 and peak_n == pytest.approx(150.0 * depth_mm * 1e-3, rel=1e-3), r.stdout
        assert words[-1] == "0"
        assert svc.stats()["commands_applied"] > 2000


def test_the_full_rate_telemetry_stream_carries_every_tick():
    import zenoh

    from rcube.client import zenoh_config

    with serving(rate=2000, telemetry=True) as (svc, ep, name):
        batches = []
        with zenoh.open(zenoh_config(ep)) as z:
            z.declare_subscriber(f"rcube/{name}/telemetry", lambda s: batches.append(json.loads(s.payload.to_bytes())))
            time.sleep(1.5)
        assert len(batches) >= 20
        ticks = np.concatenate([b["tick"] for b in batches])
        assert all(len(b["tick"]) == 100 for b in batches)
        assert np.all(np.diff(ticks) == 1), "consecutive ticks, none lost"
        assert set(batches[0]) >= {"tick", "pos_w", "force_w", "torque", "buttons", "state"}


def test_rcube_serve_plays_a_recording_back_under_its_own_settings(tmp_path):
    rec = tmp_path / "s.mcap"
    r = subprocess.run(RCUBE + ["run", "--scene", "spring", "--hand", "push", "--duration", "1", "--rate", "2000", "--stepped",
                                "--record", str(rec)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    p = subprocess.run(RCUBE + ["serve", "--playback", str(rec), "--listen", f"tcp/127.0.0.1:{free_port()}", "--json"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["session"]["backend"] == "playback" and s["session"]["scene"] == "spring"
    assert s["session"]["rate_hz_target"] == 2000 and s["service"]["messages_sent"] > 0
    assert "the session's duration ran out" in p.stderr


def _until(ok, secs: float = 5.0):
    deadline = time.monotonic() + secs
    while time.monotonic() < deadline:
        v = ok()
        if v:
            return v
        time.sleep(0.02)
    raise AssertionError(f"not within {secs} s")


def test_the_keys_for_views_view_scene_info_press_and_the_device_file():
    with serving(hand="hold", name="py-view") as (_, ep, name), Client(name, ep, keys=["view", "status"]) as c:
        v = _until(c.view)
        # The whole tick record, as the recording has it.
        assert set(v["record"]) == {col["name"] for col in rcube.session.SCHEMA["tick_columns"]}
        assert v["operating_state"] == "ENABLED" and v["scene_name"] == "free"
        assert c.scene_info()["id"] == v["scene_id"]
        assert c.device().params == rcube.Device.prototype().params
        # A soft box (passive at this twin's 1 kHz), sent as text.
        c.set_scene('format_version = 1\nname = "soft box"\n[[object]]\ntype = "box"\ncenter_mm = [0.0, 0.0, -30.0]\n'
                    'size_mm = [40.0, 40.0, 10.0]\nstiffness_n_per_m = 100.0\n')
        d = _until(lambda: (c.view() or {}).get("scene_name") == "soft box" and c.scene_info())
        assert d["objects"][0]["type"] == "box" and d["objects"][0]["half"] == [0.02, 0.02, 0.005]
        assert d["id"] == c.view()["scene_id"]
        c.press([False, True])
        _until(lambda: c.view()["record"]["buttons"] == 0b10)
        # More buttons than the device has, a button state that is not 0 or 1, axes: refused, as
        # they were, with the cause named.
        c.press([True, True, True])
        joy = lambda buttons, axes: encode("sensor_msgs/msg/Joy", {  # noqa: E731
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "axes": axes, "buttons": buttons})
        c._put("press", joy([2, 0], []))
        c._put("press", joy([1, 1], [0.5]))
        causes = _until(lambda: [s["cause"] for s in c.status if s["key"] == "press"] if len(c.status) >= 3 else None)
        assert causes == ["out_of_reach", "wrong_type", "wrong_type"], c.status
        time.sleep(0.1)
        assert c.view()["record"]["buttons"] == 0b10
        c.press([])
        _until(lambda: c.view()["record"]["buttons"] == 0)
        with pytest.raises(ValueError, match="no state key"):
            Client(name, ep, keys=["measured_xx"])
