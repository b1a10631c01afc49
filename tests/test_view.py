"""The 3D pages in headless Chromium (Debian's, driven by playwright; `make` installs it): the live
page of a service loads with no request leaving loopback (the browser's own request log), shows
the device, moves with a scripted hand, and its controls change the session as a second client
sees it; the `--static` page and the replay page render and respond."""

from __future__ import annotations

import io
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from urllib.parse import urlparse

import numpy as np
import pytest
from PIL import Image

import rcube
from rcube import view
from rcube.client import Client
from rcube.session import read_recording
from rcube.view.mechanism import LEG_COLOURS

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
# Off the network and on software rendering (no GPU here).
ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
        "--disable-default-apps", "--disable-extensions", "--metrics-recording-only", "--no-default-browser-check"]
VIEWPORT = {"width": 1000, "height": 640}
SAFETY = {"max_stall": 0.5, "overrun_fraction": 0.9}


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    # Not a skip: the set-up (`make test`) installs Chromium, and a missing one is a failure.
    assert shutil.which("chromium"), "Chromium is missing: `make test` installs it (apt-get install chromium)"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        yield b
        b.close()


class Page:
    """A browser page on a viser server, with every request it made."""

    def __init__(self, browser, server, ready: str):
        self.page = browser.new_page(viewport=VIEWPORT)
        self.requests: list[str] = []
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.on("websocket", lambda w: self.requests.append(w.url))
        self.page.goto(view.pages.url(server))
        self.page.get_by_role("button", name=ready).first.wait_for(timeout=30_000)
        deadline = time.monotonic() + 20
        while not server.get_clients():
            assert time.monotonic() < deadline, "the page never connected"
            time.sleep(0.05)
        time.sleep(1.5)

    def shot(self) -> np.ndarray:
        return np.asarray(Image.open(io.BytesIO(self.page.screenshot())).convert("RGB")).astype(int)

    def drawn(self, secs: float = 20.0) -> np.ndarray:
        """A screenshot once the device is drawn (software rendering on a busy machine is slow to
        the first frame): fails if it is not within `secs`."""
        deadline = time.monotonic() + secs
        while True:
            im = self.shot()
            if leg_pixels(im) > 300 or time.monotonic() > deadline:
                return im
            time.sleep(0.5)

    def close(self):
        self.page.close()


def leg_pixels(im: np.ndarray) -> int:
    """Pixels of the legs' own colours (the device drawn) in the 3D area, left of the panel."""
    area = im[:, : int(0.7 * im.shape[1])]
    return int(sum((np.abs(area - np.array(c)).sum(axis=-1) < 60).sum() for c in LEG_COLOURS))


def loopback_only(urls: list[str]) -> None:
    hosts = {urlparse(u.removeprefix("blob:")).hostname for u in urls}
    assert urls and hosts <= {"127.0.0.1"}, f"requests beyond loopback: {urls}"


@pytest.fixture(scope="module")
def live_page(browser):
    dev = rcube.Device.prototype()
    svc, name, ep = view.twin.start(dev, scene="free", hand="circle", rate=1000, safety=SAFETY, duration=300)
    client = Client(name, ep, keys=["view", "status"])
    server = view.pages.start("rcube test", port=0)
    live = view.LiveView(server, client).start()
    page = Page(browser, server, "Clear faults")
    observer = Client(name, ep, keys=["view", "status"])
    try:
        yield page, live, observer, svc
    finally:
        page.close()
        live.stop()
        observer.close()
        client.close()
        svc.stop()
        view.pages.stop(server)


def test_the_live_page_loads_from_loopback_only_and_shows_the_device(live_page):
    page, live, _, _ = live_page
    loopback_only(page.requests)
    im = page.drawn()
    assert im.std() > 10, "a blank page"
    assert leg_pixels(im) > 300, f"the legs are not drawn: {leg_pixels(im)} pixels of their colours"
    assert live.stats()["frames"] > 10


def test_two_screenshots_while_the_hand_moves_differ_where_the_device_is(live_page):
    page, live, _, _ = live_page
    a = page.shot()
    time.sleep(0.7)
    b = page.shot()
    changed = np.abs(a - b).sum(axis=-1) > 40
    w = a.shape[1]
    assert changed[:, : int(0.7 * w)].sum() > 200, "the device did not move on the page"
    # Where it changed is where the device is drawn: the legs' pixels in either shot.
    legs = np.zeros(changed.shape, bool)
    for im in (a, b):
        for c in LEG_COLOURS:
            legs |= np.abs(im - np.array(c)).sum(axis=-1) < 60
    ys, xs = np.nonzero(legs)
    box = changed[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
    assert box.sum() > 0.5 * changed[:, : int(0.7 * w)].sum(), "the changes are away from the device"


def wait_view(client: Client, ok, secs: float = 5.0) -> dict:
    deadline = time.monotonic() + secs
    while time.monotonic() < deadline:
        v = client.view()
        if v is not None and ok(v):
            return v
        time.sleep(0.02)
    raise AssertionError(f"not seen within {secs} s; last view message {client.view()}")


def test_the_page_controls_change_the_session_through_the_service(live_page):
    page, live, observer, _ = live_page
    p = page.page
    p.get_by_role("button", name="Disable").click()
    wait_view(observer, lambda v: v["operating_state"] == "DISABLED")
    p.get_by_role("button", name="Enable").click()
    wait_view(observer, lambda v: v["operating_state"] == "ENABLED")
    p.get_by_label("Gravity compensation", exact=True).uncheck()
    wait_view(observer, lambda v: v["gravity_compensation"] is False)
    p.get_by_label("Gravity compensation", exact=True).check()
    wait_view(observer, lambda v: v["gravity_compensation"] is True)
    # A wall is not passive at this twin's 1 kHz: the service refuses it, the page says so.
    p.get_by_role("combobox", name="Scene", exact=True).click()
    p.get_by_role("option", name="wall", exact=True).click()
    deadline = time.monotonic() + 5
    while "not passive" not in live.status.content:
        assert time.monotonic() < deadline, live.status.content
        time.sleep(0.05)
    assert observer.view()["scene_name"] == "free"
    # So is the built-in spring, its 2 N·s/m of damping past the device's 0.24 at 1 kHz (the
    # field scenes are checked as objects are): refused, the page says so.
    p.get_by_role("combobox", name="Scene", exact=True).click()
    p.get_by_role("option", name="spring", exact=True).click()
    deadline = time.monotonic() + 5
    while "scene spring is not passive" not in live.status.content:
        assert time.monotonic() < deadline, live.status.content
        time.sleep(0.05)
    assert observer.view()["scene_name"] == "free"
    # A forged menu value (a page's own message naming a host file) is refused by the view,
    # never sent: the service would read the file, and its refusal would quote it.
    scenes_before = live.client.stats()["received"].get("scene", 0)
    live._scene_chosen("/etc/hostname", tuple(live.scene_menu.options))
    assert "not one of the menu's scenes" in live.refusal, live.refusal
    time.sleep(0.3)
    assert live.client.stats()["received"].get("scene", 0) == scenes_before
    p.get_by_label("Button 2", exact=True).check()
    wait_view(observer, lambda v: v["record"]["buttons"] == 0b10)
    p.get_by_label("Button 2", exact=True).uncheck()
    wait_view(observer, lambda v: v["record"]["buttons"] == 0)
    # The target gizmo: holding puts a hold at its position (servo_cp), releasing lets go.
    p.get_by_label("Hold at the target", exact=True).check()
    v = wait_view(observer, lambda v: v["hold_target_w"] is not None)
    assert np.allclose(v["hold_target_w"], live.gizmo.position, atol=1e-9)
    p.get_by_label("Hold at the target", exact=True).uncheck()
    wait_view(observer, lambda v: v["hold_target_w"] is None)
    # Clear with no fault latched: done, nothing refused from this page's client.
    p.get_by_role("button", name="Clear faults").click()
    time.sleep(0.5)
    assert live.client.received["view"] > 0 and observer.view()["operating_state"] == "ENABLED"
    assert not [s for s in observer.status if s.get("sender") == live.client.sender and s["key"] == "state_command"]


def test_dragging_the_gizmo_holds_the_handle_at_the_target(live_page):
    page, live, observer, _ = live_page
    p = page.page
    p.get_by_label("Hold at the target", exact=True).check()
    wait_view(observer, lambda v: v["hold_target_w"] is not None)
    client = next(iter(live.server.get_clients().values()))
    cam = client.camera
    r = view.mechanism.wxyz_to_matrix(cam.wxyz)
    f = (cam.image_height / 2) / np.tan(cam.fov / 2)

    def pixel(x):
        c = r.T @ (np.asarray(x) - cam.position)
        return cam.image_width / 2 + f * c[0] / c[2], cam.image_height / 2 + f * c[1] / c[2]

    start = np.asarray(live.gizmo.position)
    # Grab the gizmo's +x arrow and drag along it.
    a = pixel(start + np.array([0.05, 0, 0]))
    b = pixel(start + np.array([0.09, 0, 0]))
    p.mouse.move(*a)
    time.sleep(0.2)
    p.mouse.down()
    for k in range(1, 11):
        p.mouse.move(a[0] + (b[0] - a[0]) * k / 10, a[1] + (b[1] - a[1]) * k / 10)
        time.sleep(0.03)
    p.mouse.up()
    moved = np.asarray(live.gizmo.position)
    assert moved[0] - start[0] > 0.005, f"the gizmo did not move: {start} → {moved}"
    v = wait_view(observer, lambda v: v["hold_target_w"] is not None and abs(v["hold_target_w"][0] - moved[0]) < 1e-6)
    assert abs(v["hold_target_w"][1] - start[1]) < 1e-3
    p.get_by_label("Hold at the target", exact=True).uncheck()
    wait_view(observer, lambda v: v["hold_target_w"] is None)


def test_the_static_page_shows_a_device_file_at_the_pose_of_its_sliders(browser):
    dev = rcube.Device.prototype()
    server = view.pages.start("static", port=0)
    try:
        static = view.StaticView(server, dev)
        page = _page_with_text(browser, server, "Pose by")
        loopback_only(page.requests)
        a = page.drawn()
        assert leg_pixels(a) > 300
        assert "leg 1" in static.status.content
        # θ1 to its limit: the mechanism moves on the page and the status follows.
        static.theta[0].value = static.theta[0].max
        time.sleep(1.5)
        b = page.shot()
        assert (np.abs(a - b).sum(axis=-1) > 40).sum() > 200
        assert f"{static.theta[0].max:+.1f}°" in static.status.content
        # By a wrist point (the sliders span the workspace cube, all of it reachable): the
        # inverse kinematics puts the wrist point there.
        static.mode.value = "wrist point"
        static.point[0].value = static.point[0].max
        x = dev.forward_kinematics(static.pose())
        assert abs(1e3 * x[0] - static.point[0].max) < 1e-6
        assert f"{static.point[0].max:.1f}, " in static.status.content
        page.close()
    finally:
        view.pages.stop(server)


def _page_with_text(browser, server, text: str) -> Page:
    p = Page.__new__(Page)
    p.page = browser.new_page(viewport=VIEWPORT)
    p.requests = []
    p.page.on("request", lambda r: p.requests.append(r.url))
    p.page.on("websocket", lambda w: p.requests.append(w.url))
    p.page.goto(view.pages.url(server))
    p.page.get_by_text(text, exact=True).first.wait_for(timeout=30_000)
    time.sleep(1.5)
    return p


def test_the_replay_page_plays_a_recording_with_its_faults_on_the_timeline(browser, tmp_path):
    dev = rcube.Device.prototype()
    path = tmp_path / "s.mcap"
    s = rcube.Session(dev, scene="wall", hand="push", duration=1.5, rate=2000, record=str(path),
                      faults="encoder_glitch:t=1.0,motor=2,counts=4000")
    s.run()
    rec = read_recording(path)
    server = view.pages.start("replay", port=0)
    try:
        rv = view.ReplayView(server, dev, rec, 4.0).start()
        assert rv.fault_marks and rv.fault_marks[0][1] == "encoder_jump"
        page = Page(browser, server, "Play / pause")
        loopback_only(page.requests)
        a = page.drawn()
        assert leg_pixels(a) > 300
        page.page.get_by_role("button", name="Play / pause").click()
        time.sleep(1.2)
        assert rv.timeline.value > 0.3, "the timeline did not play"
        page.page.get_by_role("button", name="Play / pause").click()
        # In the wall (the push holds from 1 s): the proxy drawn on the surface, the arrow on.
        rv.timeline.value = 0.9
        k = rv.index_at(0.9)
        assert rec.telemetry["contacts"][k] == 1 and rv.overlay.proxy.visible and rv.overlay.force.visible
        assert np.allclose(rv.overlay.proxy.position, rec.telemetry["proxy_w"][k], atol=1e-6)
        rv.timeline.value = 1.2  # scrub past the fault
        assert "encoder_jump" in rv.status.content
        rv.timeline.value = 0.2
        assert "faults: **none**" in rv.status.content
        page.close()
        rv.stop()
    finally:
        view.pages.stop(server)


def test_a_websocket_from_another_origin_or_host_is_refused():
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    server = view.pages.start("guard", port=0)
    port = server.get_port()

    def attempt(headers):
        try:
            with connect(f"ws://127.0.0.1:{port}/", additional_headers=headers, subprotocols=["viser-v1.1.1"],
                         open_timeout=5):
                return 101
        except InvalidStatus as e:
            return e.response.status_code

    try:
        assert attempt({"Origin": f"http://127.0.0.1:{port}"}) == 101
        assert attempt({"Origin": "http://evil.example"}) == 403
        assert attempt({}) == 403  # no Origin: not the page
        # DNS rebinding: a page of a name that resolves to 127.0.0.1 is its own origin, but its
        # Host is not loopback.
        with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
            s.sendall(f"GET / HTTP/1.1\r\nHost: evil.example:{port}\r\nOrigin: http://evil.example:{port}\r\n"
                      "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n"
                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n".encode())
            assert s.recv(64).split(b"\r\n")[0].split()[1] == b"403"
        # The page itself is not served to another host either.
        with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
            s.sendall(f"GET / HTTP/1.1\r\nHost: evil.example:{port}\r\n\r\n".encode())
            assert s.recv(64).split(b"\r\n")[0].split()[1] == b"403"
    finally:
        view.pages.stop(server)


def test_rcube_view_serves_on_loopback_and_refuses_what_it_cannot_do(tmp_path):
    with socket.socket() as so:
        so.bind(("127.0.0.1", 0))
        port = so.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "rcube", "view", "--static", "--port", str(port), "--no-browser"],
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        assert f"http://127.0.0.1:{port}/" in line, line
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as r:
            assert r.status == 200 and b"<html" in r.read(4096).lower()
            # No other site may frame it (a click-jacking page over Enable or Scene).
            assert r.headers["X-Frame-Options"] == "DENY", dict(r.headers)
            assert r.headers["Content-Security-Policy"] == "frame-ancestors 'none'", dict(r.headers)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    for argv, msg in [
        (["view", "--static", "--host", "0.0.0.0"], "only with --allow-remote"),
        (["view", "--static", "--twin"], "--static shows a device file"),
        (["view", "--scene", "wall"], "give --twin"),
        (["view", "--static", "--port", "70000"], "--port 70000"),
        (["view", "--static", "--host", "not-a-host"], "not an IP address"),
        (["view", "--twin", "--principal", "alice"], "apply to a running service"),
    ]:
        r = subprocess.run([sys.executable, "-m", "rcube", *argv, "--no-browser"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and msg in r.stderr, (argv, r.returncode, r.stderr)


def test_the_replay_page_takes_a_recording_of_the_oldest_format():
    # Format 0, before the proxy, penetration, state and inputs columns: drawn without them.
    from pathlib import Path

    rec = read_recording(Path(__file__).parent / "fixtures" / "session_v0.mcap")
    server = view.pages.start("replay", port=0)
    try:
        rv = view.ReplayView(server, rcube.Device.prototype(), rec, 4.0)
        for t in (0.0, rv.t[-1] / 2, rv.t[-1]):
            rv.show_at(t)
            assert "ENABLED" in rv.status.content
        assert not rv.overlay.proxy.visible
    finally:
        view.pages.stop(server)
