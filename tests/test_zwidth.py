"""The measured Z-width through the CLI and the API: the sweep, its cache keyed by the device
file's content, and the commands that quote it (rcube info, the service's info)."""

import json
import subprocess
import sys

import pytest

import rcube
from rcube import zwidth


def cli(*args):
    return subprocess.run([sys.executable, "-m", "rcube", *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    r = cli("zwidth", "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_rcube_zwidth_measures_every_damping_and_rate_and_caches_it(measured):
    z = measured
    assert z["rates_hz"] == list(zwidth.RATES) and z["dampings_n_s_per_m"] == list(zwidth.DAMPINGS)
    assert len(z["curves"]) == len(zwidth.RATES) * len(zwidth.DAMPINGS)
    lo, hi = zwidth.CRITERION["k_range_n_per_m"]
    by = {(c["rate_hz"], c["damping_n_s_per_m"]): c for c in z["curves"]}
    for c in z["curves"]:
        assert c["k_max_n_per_m"] == 0 or lo <= c["k_max_n_per_m"] <= hi
        # Every bound is a stable trial, and (below the range's top) the next one above it is not.
        stable = {t["stiffness"]: t["stable"] for t in c["trials"]}
        if 0 < c["k_max_n_per_m"] < hi:
            assert stable[c["k_max_n_per_m"]]
            above = min(k for k in stable if k > c["k_max_n_per_m"])
            assert not stable[above] and above / c["k_max_n_per_m"] <= zwidth.CRITERION["k_ratio"] * 1.0001
    # A faster loop renders a stiffer wall; the analytic bound is far below what the hand keeps stable.
    assert by[(10_000.0, 0.0)]["k_max_n_per_m"] > by[(1000.0, 0.0)]["k_max_n_per_m"]
    assert by[(1000.0, 0.0)]["k_max_n_per_m"] > by[(1000.0, 0.0)]["k_analytic_n_per_m"]
    assert by[(1000.0, 0.0)]["k_analytic_n_per_m"] == pytest.approx(2 * 1e-3 / 0.065**2 * 1000, rel=1e-9)
    # Cached under the device file's content: the API finds the same map.
    dev = rcube.Device.prototype()
    assert zwidth.cached(dev)["curves"] == z["curves"]


def test_a_second_run_reads_the_cache_and_another_device_file_does_not(measured, tmp_path):
    again = cli("zwidth")
    assert again.returncode == 0 and "cached in" in again.stdout, again.stderr
    assert f"{measured['seconds']:.1f} s" in again.stdout      # the cached run's own time, not a new one
    variant = rcube.Device.from_toml_str(rcube.Device.prototype().to_toml().replace("viscous_nm_s_per_rad = 0.001",
                                                                                    "viscous_nm_s_per_rad = 0.002"))
    assert zwidth.cached(variant) is None


def test_rcube_info_quotes_the_measured_bound_beside_the_analytic_one(measured):
    r = cli("info", "--json")
    assert r.returncode == 0, r.stderr
    st = json.loads(r.stdout)["stiffness"]
    want = next(c for c in measured["curves"] if c["rate_hz"] == 10_000.0 and c["damping_n_s_per_m"] == 0.0)
    assert st["measured_n_per_m"] == want["k_max_n_per_m"]
    assert st["analytic_n_per_m"] == pytest.approx(want["k_analytic_n_per_m"])
    text = cli("info")
    assert "measured Z-width" in text.stdout


def test_bad_sweeps_are_refused_with_the_value():
    with pytest.raises(ValueError, match="rate -5"):
        zwidth.sweep(rates=[-5.0], dampings=[0.0], cache=False)
    with pytest.raises(ValueError, match="workers -1"):
        zwidth.sweep(rates=[1000.0], dampings=[0.0], workers=-1, cache=False)
    with pytest.raises(ValueError, match="damping nan"):
        zwidth.sweep(rates=[1000.0], dampings=[float("nan")], cache=False)


def test_a_session_reports_the_measured_zwidth_beside_the_passivity_bound(measured, tmp_path):
    import os

    r = cli("run", "--scene", "wall", "--hand", "hold", "--duration", "0.05", "--stepped", "--json", "--measured-zwidth")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)["passivity"]
    assert p["measured_zwidth"] is True
    # The shipped wall's |B| = 0.05 N·s/m lies between the grid's 0 and 0.1: the lesser bound holds.
    at = {c["damping_n_s_per_m"]: c["k_max_n_per_m"] for c in measured["curves"] if c["rate_hz"] == 10_000.0}
    assert p["elements"][0]["measured_k_max_n_per_m"] == min(at[0.0], at[0.1])
    assert zwidth.measured(rcube.Device.prototype(), 10_000.0)["points"][0] == [0.0, at[0.0]]
    # Nothing cached: refused, saying what to run; a rate off the grid has no measured curve.
    env = dict(os.environ, RCUBE_CACHE_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-m", "rcube", "run", "--scene", "wall", "--duration", "0.05", "--stepped",
                        "--measured-zwidth"], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode != 0 and "--measured-zwidth: no Z-width of" in r.stderr and "run rcube zwidth" in r.stderr
    assert zwidth.measured(rcube.Device.prototype(), 3000.0) is None


def test_a_cache_of_the_wrong_shape_counts_as_not_measured(tmp_path, monkeypatch):
    monkeypatch.setenv("RCUBE_CACHE_DIR", str(tmp_path))
    dev = rcube.Device.prototype()
    p = zwidth.cache_path(dev)
    p.parent.mkdir(parents=True)
    for text in ("[1, 2]", '{"curves": 5}', '{"curves": [{"rate_hz": 10000.0}]}', '{"curves": [null]}'):
        p.write_text(text)
        assert zwidth.measured(dev, 10_000.0) is None, text
