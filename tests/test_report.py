"""`rcube report`: the analysis report, on the prototype and on a second device file. Every
number checked here is recomputed from direct API calls on the same inputs."""

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import rcube
from rcube.report import balancing, figures, registry, worst_case
from rcube.report.common import refine_peaks
from rcube.report.section import Figure
from rcube.summary import sample_motion, workspace_grid

ROOT = Path(__file__).resolve().parents[1]
LONG = ROOT / "devices/long_crank.toml"
FIGURE_NAMES = [fg.name for fg in registry.figure_list()]


def rcube_cmd(*args, cwd=None):
    exe = shutil.which("rcube") or str(Path(sys.executable).parent / "rcube")
    return subprocess.run([exe, *args], capture_output=True, text=True, cwd=cwd)


def run_report(out, device=None, session=None):
    args = ["report", "--out", str(out)] + (["--device", str(device)] if device else [])
    args += ["--session", str(session)] if session else []
    r = rcube_cmd(*args)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "results.json").read_text()), r


@pytest.fixture(scope="module")
def proto(tmp_path_factory):
    out = tmp_path_factory.mktemp("proto") / "report"
    R, proc = run_report(out)
    return out, R, proc


@pytest.fixture(scope="module")
def with_session(tmp_path_factory):
    # A session recorded now, in the current format (the one reader reads the older ones: its
    # own tests), with a fault in it.
    path = tmp_path_factory.mktemp("rec") / "session.mcap"
    s = rcube.Session(scene="spring", hand="push:depth=0.01,move=0.3,hold=0.4", duration=1.2345, record=path,
                      faults=["encoder_glitch:t=1.1,motor=3,counts=400"], safety={"max_force": 3.5})
    s.run(realtime=False)
    out = tmp_path_factory.mktemp("session") / "report"
    R, proc = run_report(out, session=path)
    return out, R, proc, s


def test_report_includes_a_recorded_session(with_session, tmp_path):
    out, R, _, s = with_session
    assert R["session"]["ticks"] == s.summary["ticks"] and R["session"]["summary"]["scene"] == "spring"
    assert "session.png" in R["figures"] and (out / "session.png").stat().st_size > 10_000
    page = (out / "report.html").read_text()
    assert "<h2>Haptic session</h2>" in page and '<img src="session.png"' in page
    r = rcube_cmd("report", "--out", str(tmp_path / "r2"), "--session", str(tmp_path / "none.mcap"))
    assert r.returncode == 2 and not (tmp_path / "r2").exists()


@pytest.fixture(scope="module")
def long_dev():
    return rcube.Device.from_toml(LONG)


@pytest.fixture(scope="module")
def longr(tmp_path_factory):
    out = tmp_path_factory.mktemp("long") / "report"
    R, proc = run_report(out, LONG)
    return out, R, proc


# -- the command and its files ----------------------------------------------------------------
def test_results_json_schema(proto):
    _, R, proc = proto
    for key in ("static_max_torque_nm", "gravity_max_torque_nm", "theta_total_deg", "fig9_max_torque_nm",
                "fast_to_gravity_ratio", "compute_s", "total_s"):
        assert isinstance(R[key], float) and np.isfinite(R[key]), key
    for key in ("sizing", "transparency", "capability", "balancing", "stiffness", "workspace", "statics",
                "dynamics", "worst_case_study", "paper", "timing_s", "device"):
        assert isinstance(R[key], dict), key
    wc = R["worst_case"]
    defs = set(worst_case.DEFINITIONS)
    assert len(wc) == 4 * len(defs)
    assert {(e["range_cm"], e["freq_hz"]) for e in wc} == {(4.0, 7.0), (2.0, 7.0), (4.0, 14.0), (4.0, 21.0)}
    assert {e["definition"] for e in wc} == defs
    paper = {(4.0, 7.0): 3.43, (2.0, 7.0): 1.78, (4.0, 14.0): 13.32, (4.0, 21.0): 29.79}
    for e in wc:
        assert set(e) >= {"range_cm", "freq_hz", "max_torque_nm", "at_mm", "paper_nm", "definition"}
        assert e["paper_nm"] == paper[(e["range_cm"], e["freq_hz"])]
        assert e["max_torque_nm"] > 0 and len(e["at_mm"]) == 3
    skip = [e for e in wc if e["definition"] == "centred_skip"]
    assert all(e["points_skipped"] == 18 and "skipped" in e["note"] for e in skip)
    shifted = [e for e in wc if e["definition"] == "centred_shifted"]
    assert all(e["points_shifted"] == 18 and "shifted" in e["note"] for e in shifted)
    # the timings are measured and reported (the budget is checked by make bench, not here)
    assert 0 < R["compute_s"] < R["total_s"]
    assert "report.html" in proc.stdout


def test_figures_exist_as_png_and_svg(proto):
    out, R, _ = proto
    for name in FIGURE_NAMES:
        png, svg = out / f"{name}.png", out / f"{name}.svg"
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        assert len(data) > 10_000, name
        text = svg.read_text()
        assert "<svg" in text[:2000] and len(text) > 5_000, name
        assert f"{name}.png" in R["figures"] and f"{name}.svg" in R["figures"]


def test_html_is_self_contained(proto):
    out, R, _ = proto
    page = (out / "report.html").read_text()
    assert not re.search(r"https?://", page)
    srcs = re.findall(r'<img src="([^"]+)"', page)
    assert sorted(srcs) == sorted(f"{n}.png" for n in FIGURE_NAMES)
    for s in srcs:
        assert not s.startswith("/") and ":" not in s and (out / s).is_file()
    for needle in ("3.43", "13.32", "29.79", "0.22", f"{R['static_max_torque_nm']:.4f}",
                   f"{R['fig9_max_torque_nm']:.6f}", "ASSUMED", "Computations"):
        assert needle in page, needle
    # no stray temporary directory next to the report
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".rcube-report-")]


def test_the_declared_keys_are_the_keys_of_results_json(proto, with_session):
    """The sections' declarations (registry.SECTIONS) and the file cannot drift apart: the same
    keys in the same order, and the page's results.json table lists every one."""
    _, R, _ = proto
    assert list(R) == registry.result_keys()
    _, RS, _, _ = with_session
    assert list(RS) == registry.result_keys({"session"}) == list(R) + ["session"]
    listed = [k for names, _ in registry.key_rows() for k in names.split(", ")]
    # (The page's table lists every key a report may have: a teleoperation's too.)
    every = registry.result_keys({"session", "teleop"})
    assert listed == [k for k in every if k not in {h.name for h in registry.HEAD_KEYS}]


def test_every_declared_figure_is_written(proto, with_session):
    for (out, R, _), inputs in ((proto, ()), (with_session[:3], {"session"})):
        names = [fg.name for fg in registry.figure_list(inputs)]
        assert R["figures"] == [f"{n}.{ext}" for n in names for ext in ("png", "svg")]
        for n in names:
            assert (out / f"{n}.png").stat().st_size > 10_000 and (out / f"{n}.svg").stat().st_size > 5_000, n
        page = (out / "report.html").read_text()
        assert sorted(re.findall(r'<img src="([^"]+)\.png"', page)) == sorted(names)
    assert "session" not in FIGURE_NAMES and "session" in [fg.name for fg in registry.figure_list({"session"})]


# -- every number equals a direct API call ---------------------------------------------------------
def test_static_and_gravity_maxima_equal_the_api(proto, dev):
    _, R, _ = proto
    th = dev.inverse_kinematics(workspace_grid(dev))
    F = dev.to_device(np.array([0.0, 0.0, 0.8]))
    assert R["static_max_torque_nm"] == pytest.approx(np.abs(dev.static_torque(th, F)).max(), rel=1e-12)
    assert R["gravity_max_torque_nm"] == pytest.approx(np.abs(dev.gravity_torque(th)).max(), rel=1e-12)
    assert R["static_max_torque_nm"] == pytest.approx(0.2186, abs=5e-4)   # the paper: about 0.22
    Fx = dev.to_device(np.array([0.8, 0.0, 0.0]))
    assert R["statics"]["cases"]["x+"]["max_abs_torque_nm"] == pytest.approx(
        np.abs(dev.static_torque(th, Fx)).max(), rel=1e-12)
    assert R["theta_total_deg"] == pytest.approx(np.degrees(rcube.total_sweep(0.12, 0.065)), rel=1e-12)
    assert R["theta_total_deg"] == pytest.approx(134.76, abs=0.005)


def test_fig9_max_is_refined_to_1e5(proto, dev):
    _, R, _ = proto
    coarse = sample_motion(dev)
    dense = sample_motion(dev, samples=400_001)
    tau_c = np.abs(dev.inverse_dynamics(coarse["theta"], coarse["dtheta"], coarse["ddtheta"])).max()
    tau_d = np.abs(dev.inverse_dynamics(dense["theta"], dense["dtheta"], dense["ddtheta"])).max()
    assert R["fig9_max_torque_nm"] >= tau_c - 1e-15
    assert R["fig9_max_torque_nm"] == pytest.approx(tau_d, rel=1e-9)
    assert R["dynamics"]["fig9_max_torque_coarse_nm"] == pytest.approx(tau_c, rel=1e-12)
    assert R["fast_to_gravity_ratio"] == pytest.approx(R["fig9_max_torque_nm"] / R["gravity_max_torque_nm"])


def _u1_sinusoid_max(dev, centers, A, f, n):
    """max |τ| over one period of x = c + A sin(ωt) U1 for each centre, by direct API calls."""
    w = 2 * np.pi * f
    t = np.linspace(0.0, 1.0 / f, n)
    e = np.array([1.0, 0.0, 0.0])
    out = []
    for c in centers:
        p = c + np.outer(A * np.sin(w * t), e)
        v = np.outer(A * w * np.cos(w * t), e)
        a = np.outer(-A * w * w * np.sin(w * t), e)
        th = dev.inverse_kinematics(p)
        dth = dev.joint_velocity(th, v)
        ddth = dev.joint_acceleration(th, dth, a)
        out.append(np.abs(dev.inverse_dynamics(th, dth, ddth)).max())
    return np.array(out)


@pytest.mark.parametrize("scenario", [(4.0, 7.0), (2.0, 7.0), (4.0, 21.0)])
def test_worst_case_equals_the_api(proto, dev, scenario):
    _, R, _ = proto
    rng, f = scenario
    A = rng / 200.0
    e = next(e for e in R["worst_case"] if e["definition"] == "centred_shifted"
             and (e["range_cm"], e["freq_hz"]) == scenario)
    lo, hi = dev.workspace_bounds[0]
    # the 27 points, each motion's mean shifted inside, by direct calls
    b = dev.workspace_bounds
    levels = [b[:, 0], b.mean(axis=1), b[:, 1]]
    pts = np.array([[levels[i][0], levels[j][1], levels[k][2]] for i in range(3) for j in range(3) for k in range(3)])
    centers = pts.copy()
    centers[:, 0] = np.clip(pts[:, 0], lo + A, hi - A)
    peaks = _u1_sinusoid_max(dev, centers, A, f, 4001)
    k = int(np.argmax(peaks))
    np.testing.assert_allclose(e["at_mm"], pts[k] * 1e3, atol=1e-9)
    assert e["max_torque_nm"] == pytest.approx(peaks[k], rel=1e-5)
    # and finely sampled at the worst point
    assert e["max_torque_nm"] == pytest.approx(_u1_sinusoid_max(dev, centers[k:k + 1], A, f, 200_001)[0], rel=1e-8)
    # 'from the point, inwards' is the same motion on the bounds, 'centred, skipping' sees the midpoints only
    inward = next(
        x for x in R["worst_case"] if x["definition"] == "from_point_inward" and (x["range_cm"], x["freq_hz"]) == scenario
    )
    assert inward["max_torque_nm"] >= e["max_torque_nm"] * (1 - 1e-9)
    skip = next(x for x in R["worst_case"] if x["definition"] == "centred_skip" and (x["range_cm"], x["freq_hz"]) == scenario)
    mid = np.isclose(pts[:, 0], dev.workspace_center[0])
    assert skip["max_torque_nm"] == pytest.approx(_u1_sinusoid_max(dev, pts[mid], A, f, 4001).max(), rel=1e-5)


def test_beyond_the_paper_equals_the_api(proto, dev):
    _, R, _ = proto
    grid = workspace_grid(dev)
    th = dev.inverse_kinematics(grid)
    J, M, tg = dev.jacobian(th), dev.mass_matrix(th), dev.gravity_torque(th)
    # transparency: Λ = J⁻ᵀ M J⁻¹
    Ji = np.linalg.inv(J)
    ev = np.linalg.eigvalsh(np.swapaxes(Ji, 1, 2) @ M @ Ji)
    tr = R["transparency"]
    assert tr["lambda_min_kg"] == pytest.approx(ev[:, 0].min(), rel=1e-10)
    assert tr["lambda_max_kg"] == pytest.approx(ev[:, 2].max(), rel=1e-10)
    # force capability: J is diagonal, the ball in the box |τ_g + J F| ≤ τ_c
    tc = dev.params["motors"]["continuous_torque"]
    jd = np.abs(np.diagonal(J, axis1=1, axis2=2))
    f_iso = ((tc - np.abs(tg)) / jd).min(axis=1)
    cp = R["capability"]
    assert cp["isotropic_min_n"] == pytest.approx(f_iso.min(), rel=1e-12)
    assert cp["isotropic_min_n"] > 0.8
    ez = dev.to_device(np.array([0.0, 0.0, 1.0]))
    # along +z(W): the largest f with |τ_g + f Jᵀ e_z| ≤ τ_c on every motor
    a = jd * ez
    fz = np.where(a > 0, (tc - tg) / a, (tc + tg) / -a).min(axis=1)
    assert cp["directional"]["z+"]["min_n"] == pytest.approx(fz.min(), rel=1e-12)
    # stiffness: b = B_j / (l1 cos θ)², smallest at θ = 0 (on the grid)
    Bj = dev.params["friction"]["viscous"]
    b = (Bj / jd**2).min()
    sf = R["stiffness"]
    assert sf["b_min_n_s_per_m"] == pytest.approx(b, rel=1e-12)
    for key, rate in (("1kHz", 1e3), ("4kHz", 4e3), ("10kHz", 1e4)):
        assert sf["k_max_n_per_m"][key] == pytest.approx(2 * b * rate, rel=1e-12)
    # balancing: before = the gravity torque; every design reduces it
    bl = R["balancing"]
    assert bl["before"]["max_nm"] == pytest.approx(np.abs(tg).max(), rel=1e-12)
    assert bl["before"]["rms_nm"] == pytest.approx(np.sqrt(np.mean(tg**2)), rel=1e-12)
    for d in bl["designs"].values():
        assert d["residual_rms_nm"] < bl["before"]["rms_nm"]
    # sizing: the Figure 9 scenario's peak per motor
    s9 = R["sizing"]["scenarios"][0]
    m = sample_motion(dev, periods=1.0)
    tau = dev.inverse_dynamics(m["theta"], m["dtheta"], m["ddtheta"])
    np.testing.assert_allclose(s9["peak_torque_nm"], np.abs(tau).max(axis=0), rtol=1e-12)
    np.testing.assert_allclose(s9["peak_speed_rad_s"], np.abs(m["dtheta"]).max(axis=0), rtol=1e-12)
    np.testing.assert_allclose(s9["peak_power_w"], np.abs(tau * m["dtheta"]).max(axis=0), rtol=1e-12)
    # sizing's heating: each motion held through the runtime's winding model. Independently here:
    # the motion repeated for ten thermal time constants, its last period's hottest point.
    th = dev.params["thermal"]
    for s in R["sizing"]["scenarios"]:
        w = s["thermal"]
        assert w["derate_from_c"] == th["max_winding"] - th["derate_band"]
        assert w["within_thermal"] == (max(w["steady_hottest_c"]) <= w["derate_from_c"])
        assert all((t is None) == (h <= w["derate_from_c"]) for t, h in zip(w["time_to_derate_s"], w["steady_hottest_c"]))
    n = 400
    t = np.linspace(0.0, 1.0 / 7.0, n, endpoint=False)
    e = dev.to_device(np.array([1.0, 0.0, 0.0]))
    x = dev.workspace_center + 0.02 * np.sin(2 * np.pi * 7 * t)[:, None] * e
    v = 0.02 * 2 * np.pi * 7 * np.cos(2 * np.pi * 7 * t)[:, None] * e
    a = -0.02 * (2 * np.pi * 7) ** 2 * np.sin(2 * np.pi * 7 * t)[:, None] * e
    q = dev.inverse_kinematics(x)
    dq = dev.joint_velocity(q, v)
    tq = dev.inverse_dynamics(q, dq, dev.joint_acceleration(q, dq, a))
    periods = int(10 * th["time_constant"] * 7)
    temps = dev.winding_temperature(np.tile(tq, (periods, 1)), 1.0 / (7.0 * n))
    np.testing.assert_allclose(temps[-n:].max(axis=0), s9["thermal"]["steady_hottest_c"], atol=0.05)
    # Figure 9's RMS on motor 1 (0.66 N·m) is above what the winding holds at its limit: it runs at
    # full torque until the derating begins, which the repeated motion crosses when the report says.
    crossed = np.argmax(temps[:, 0] > s9["thermal"]["derate_from_c"]) / (7.0 * n)
    assert s9["thermal"]["within_thermal"] is False
    assert s9["thermal"]["time_to_derate_s"][0] == pytest.approx(crossed, abs=1.0 / 7.0)
    assert s9["thermal"]["time_to_derate_s"][1:] == [None, None]


def test_counterweight_basis_is_the_models_parallelogram_form(dev, asym):
    """The parallelogram part of τ_g is exactly −(Σ m l) times the c1 basis term (eq. 17's general form)."""
    for d in (dev, asym):
        th = np.random.default_rng(1).uniform(-1, 1, (500, 3)) * d.theta_max
        B = balancing.basis(d, th)
        moment = np.array([leg["m1"] * leg["lm1"] + leg["m2"] * leg["l1"] + leg["m3"] * leg["lm3"] for leg in d.params["legs"]])
        np.testing.assert_allclose(-moment * B["c1"], d.gravity_torque_parts(th)["parallelograms"], atol=1e-15)
        # c2 is the same form a quarter turn on
        np.testing.assert_allclose(B["c2"], balancing.basis(d, th + np.pi / 2)["c1"], atol=1e-14)


def test_worst_case_motions_and_peak_refinement(dev):
    assert len(worst_case.motions(dev, "centred_shifted", 0.04)["point"]) == 27
    assert len(worst_case.motions(dev, "centred_skip", 0.04)["point"]) == 9
    assert len(worst_case.motions(dev, "from_point_inward", 0.04)["point"]) == 36
    mv = worst_case.motions(dev, "amplitude_reading", 0.04)
    assert mv["amplitude"] == 0.04 and len(mv["point"]) == 27
    assert len(worst_case.motions(dev, "amplitude_reading", 0.13)["point"]) == 0  # 26 cm stroke > 12 cm cube
    # refine_peaks finds the maximum of a sampled smooth function far below the sample step
    t = np.linspace(0, 1, 11)
    fn = lambda tt: -(tt - np.array([[0.3137], [0.71]])) ** 2  # noqa: E731
    val, at = refine_peaks(fn, t, fn(np.broadcast_to(t, (2, 11))))
    np.testing.assert_allclose(at, [0.3137, 0.71], atol=1e-6)
    np.testing.assert_allclose(val, 0.0, atol=1e-11)


# -- another device, and a bad one -------------------------------------------------------------------
def test_report_follows_the_device_file(proto, longr, long_dev):
    _, P, _ = proto
    _, L, _ = longr
    assert L["device"]["name"] == "R-CUBE long-crank variant" and not L["device"]["is_prototype"]
    assert P["device"]["is_prototype"]
    assert L["theta_total_deg"] == pytest.approx(np.degrees(rcube.total_sweep(0.12, 0.070)), rel=1e-12)
    assert L["theta_total_deg"] == pytest.approx(117.99, abs=0.01)
    np.testing.assert_allclose(L["workspace"]["workspace_bounds_mm"], [[180, 300]] * 3, atol=1e-9)
    th = long_dev.inverse_kinematics(workspace_grid(long_dev))
    F = long_dev.to_device(np.array([0.0, 0.0, 0.8]))
    assert L["static_max_torque_nm"] == pytest.approx(np.abs(long_dev.static_torque(th, F)).max(), rel=1e-12)
    assert L["gravity_max_torque_nm"] == pytest.approx(np.abs(long_dev.gravity_torque(th)).max(), rel=1e-12)
    m = sample_motion(long_dev, samples=200_001)
    assert L["fig9_max_torque_nm"] == pytest.approx(
        np.abs(long_dev.inverse_dynamics(m["theta"], m["dtheta"], m["ddtheta"])).max(), rel=1e-8)
    for key in ("static_max_torque_nm", "gravity_max_torque_nm", "fig9_max_torque_nm", "theta_total_deg"):
        assert abs(L[key] - P[key]) > 1e-3 * abs(P[key]), key
    for a, b in zip(L["worst_case"], P["worst_case"]):
        assert a["definition"] == b["definition"] and a["max_torque_nm"] != pytest.approx(b["max_torque_nm"], rel=1e-3)
    assert L["stiffness"]["b_min_n_s_per_m"] == pytest.approx(1e-3 / 0.070**2, rel=1e-12)
    assert L["transparency"]["lambda_max_kg"] != pytest.approx(P["transparency"]["lambda_max_kg"], rel=1e-3)


def test_long_crank_device_file_loads(long_dev):
    legs = long_dev.params["legs"]
    assert all(leg["l1"] == pytest.approx(0.070) and leg["l3"] == pytest.approx(0.070) for leg in legs)
    assert all(leg["s"] == pytest.approx(0.240) for leg in legs)


def test_invalid_device_file_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(rcube.Device.prototype_toml().replace("m5_g = 61.3", "m5_g = 0"))
    out = tmp_path / "out" / "report"
    r = rcube_cmd("report", "--device", str(bad), "--out", str(out))
    assert r.returncode == 2
    assert "bad.toml" in r.stderr and "m5_g = 0: must be positive" in r.stderr
    assert not out.exists() and not (tmp_path / "out").exists()
    assert r.stdout == ""


def test_a_failing_report_leaves_no_partial_report(tmp_path, dev, monkeypatch):
    from rcube.report import writer

    out = tmp_path / "report"
    out.mkdir()
    (out / "keep.txt").write_text("an earlier file")

    def boom(*a, **k):
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(registry, "draw_all", boom)
    with pytest.raises(RuntimeError, match="drawing failed"):
        writer.write_report(dev, out, progress=None)
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["report"]


# -- the figures drawn by several processes -------------------------------------------------------
class Steps:
    def __init__(self, steps):
        self.steps = steps

    def step(self, label, stage=None):
        self.steps.append((label, stage))


def line_figure(S, k):
    fig, ax = figures.subplots(1, 2, figsize=(6, 3), constrained_layout=True)
    for i, a in enumerate(ax):
        a.plot(S["x"], S["x"] ** (k + i), label=f"x^{k + i}")
        a.set_title(f"figure {k}, panel {i}")
        a.legend()
    return fig


def failing_in_a_child(S, parent):
    """Fails in a drawing process other than `parent`; slow in it, so that the others take some."""
    if os.getpid() != parent:
        raise ValueError("no data for this figure")
    time.sleep(0.3)
    return line_figure(S, 1)


DRAWN = [Figure(f"f{k}", "", lambda S, k=k: line_figure(S, k)) for k in range(3)]


@pytest.fixture()
def S():
    return {"x": np.linspace(0, 2, 50)}


def test_figures_drawn_by_two_processes_are_the_files_one_draws(tmp_path, S):
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir()
    two.mkdir()
    figures.pyplot()
    serial = [f for fg in DRAWN for f in figures.save(fg.draw(S), one, fg.name)]
    steps = []
    forked = registry._draw_forked(S, DRAWN, two, Steps(steps), 2)
    assert forked == serial == [f"f{k}.{ext}" for k in range(3) for ext in ("png", "svg")]
    assert sorted(steps) == [(f"figure f{k}", "drawing figures") for k in range(3)]  # each figure once, in the parent
    for k in range(3):
        assert (one / f"f{k}.png").read_bytes() == (two / f"f{k}.png").read_bytes(), k


def test_a_figure_failing_in_another_process_fails_the_report_naming_it(tmp_path, S):
    parent = os.getpid()
    todo = [Figure(f"broken{k}", "", lambda S: failing_in_a_child(S, parent)) for k in range(6)]
    with pytest.raises(RuntimeError, match=r"report: figure broken\d failed") as e:
        registry._draw_forked(S, todo, tmp_path, None, 2)
    assert isinstance(e.value.__cause__, ValueError) and "no data for this figure" in str(e.value.__cause__)


def test_the_number_of_drawing_processes(monkeypatch):
    monkeypatch.setattr(registry.threading, "active_count", lambda: 1)  # (whatever other tests left running)
    assert registry._drawing_processes(1, 18) == 1
    assert registry._drawing_processes(4, 3) == 3
    with pytest.raises(ValueError, match="processes 0 must be at least 1"):
        registry._drawing_processes(0, 18)
    monkeypatch.setattr(registry.threading, "active_count", lambda: 2)  # another thread: no fork
    assert registry._drawing_processes(2, 18) == 1
