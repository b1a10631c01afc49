"""The shipped artifact: the wheel in dist/ (built by `make wheel`, which `make test` runs first)
installed into a fresh venv with only its declared dependencies, its commands run there, the
extras' messages, the forced baseline kernels; and the kernels' copies giving the same bits."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from rcube import _native

ROOT = Path(__file__).resolve().parents[1]
#: What the x86-64 baseline has; a portable build assumes nothing more outside the AVX2 copies.
BASELINE_FEATURES = {"sse", "sse2"}
PIP = ["-m", "pip", "--disable-pip-version-check", "--no-input"]


def the_wheel() -> Path:
    wheels = sorted((ROOT / "dist").glob("rcube-*.whl"))
    if not wheels:  # not built by make: build it (minutes)
        subprocess.run(["make", "wheel"], cwd=ROOT, check=True)
        wheels = sorted((ROOT / "dist").glob("rcube-*.whl"))
    assert len(wheels) == 1, f"expected one wheel in dist/, found {[w.name for w in wheels]}"
    return wheels[0]


class Venv:
    """A fresh venv in a temporary folder (pip's cache is the user's, so no download repeats)."""

    def __init__(self, path: Path):
        subprocess.run([sys.executable, "-m", "venv", str(path)], check=True)
        self.bin = path / "bin"
        self.python = str(self.bin / "python")
        # The user's environment, less the test venv's: nothing of .venv leaks in.
        self.env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH", "RCUBE_CPU")}
        self.env["PATH"] = str(self.bin) + os.pathsep + os.environ.get("PATH", "")

    def pip(self, *args: str) -> None:
        subprocess.run([self.python, *PIP, *args], check=True, env=self.env, capture_output=True, text=True)

    def installed(self) -> set[str]:
        out = subprocess.run([self.python, *PIP, "list", "--format=json"], check=True, env=self.env,
                             capture_output=True, text=True).stdout
        return {p["name"].lower() for p in json.loads(out)} - {"pip", "setuptools"}

    def run(self, *args: str, env: dict | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess:
        return subprocess.run([str(self.bin / "rcube"), *args], env={**self.env, **(env or {})}, cwd=cwd,
                              capture_output=True, text=True, timeout=300)

    def py(self, code: str, env: dict | None = None) -> str:
        out = subprocess.run([self.python, "-c", code], env={**self.env, **(env or {})}, capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, out.stderr
        return out.stdout


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """The wheel installed plainly: pip brings its declared dependencies and nothing else."""
    v = Venv(tmp_path_factory.mktemp("wheel") / "venv")
    v.pip("install", str(the_wheel()))
    return v


def test_the_wheel_is_abi3_manylinux2014_and_ships_one_extension():
    wheel = the_wheel()
    assert "-cp311-abi3-" in wheel.name and "manylinux_2_17_x86_64" in wheel.name, wheel.name
    names = zipfile.ZipFile(wheel).namelist()
    assert [n for n in names if n.endswith(".so")] == ["rcube/_native.abi3.so"]


def test_a_plain_install_brings_numpy_only(venv):
    assert venv.installed() == {"rcube", "numpy"}


def test_info_and_a_stepped_run(venv, tmp_path):
    info = venv.run("info")
    assert info.returncode == 0, info.stderr
    assert "workspace" in info.stdout.lower()
    rec = tmp_path / "s.mcap"
    run = venv.run("run", "--scene", "spring", "--hand", "push", "--duration", "0.5", "--stepped", "--json",
                   "--record", str(rec))
    assert run.returncode == 0, run.stderr
    summary = json.loads(run.stdout)
    assert summary["ticks"] == 5000 and summary["faults"] == []
    assert rec.stat().st_size > 1000  # the recording is written by the runtime, with no extra


def test_the_build_assumes_the_baseline_and_picks_its_kernels(venv):
    k = json.loads(venv.py("import json, rcube._native as n; print(json.dumps(n.kernels()))"))
    assert set(k["compiled_for"]) <= BASELINE_FEATURES, f"the wheel was compiled for {k['compiled_for']}"
    assert k["selected"] == ("avx2" if "avx2" in k["cpu"] else "baseline")
    assert k["available"] == (["baseline", "avx2"] if "avx2" in k["cpu"] else ["baseline"])


def test_the_baseline_kernels_forced(venv):
    """RCUBE_CPU=baseline: the copy a CPU without AVX2 runs, with the same results."""
    base = {"RCUBE_CPU": "baseline"}
    k = json.loads(venv.py("import json, rcube._native as n; print(json.dumps(n.kernels()))", env=base))
    assert k["selected"] == "baseline" and k["copies"]["baseline"] == "x86-64 (sse2)"
    assert venv.run("info", env=base).returncode == 0
    code = ("import rcube, numpy as np; d = rcube.Device.prototype(); r = np.random.default_rng(1);"
            "th = r.uniform(-1, 1, (1001, 3)) * d.theta_max; v = r.uniform(-10, 10, (1001, 3));"
            "print(d.inverse_dynamics(th, v, 100 * v).view(np.uint64).sum(dtype=np.uint64))")
    assert venv.py(code, env=base) == venv.py(code)
    runs = [venv.run("run", "--duration", "0.2", "--stepped", "--json", env=e) for e in (base, {})]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    a, b = (json.loads(r.stdout) for r in runs)
    assert a["ticks"] == b["ticks"] and a["max_force_n"] == b["max_force_n"]


def test_a_kernel_the_cpu_cannot_run_or_an_unknown_one_is_refused(venv):
    out = subprocess.run([venv.python, "-c", "import rcube"], env={**venv.env, "RCUBE_CPU": "sse9"},
                         capture_output=True, text=True)
    assert out.returncode != 0 and "RCUBE_CPU=sse9: use one of auto, baseline, avx2" in out.stderr


@pytest.mark.parametrize("args, extra", [
    (["verify", "--states", "10"], "mujoco"),
    (["report", "--out", "{tmp}/report"], "report"),
    (["list", "--timeout", "0.1"], "network"),
    (["view", "--static", "--no-browser"], "view"),
    (["replay", "{tmp}/none.mcap"], "report"),
])
def test_a_missing_extra_names_the_pip_install(venv, tmp_path, args, extra):
    (tmp_path / "none.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\0" * 64)
    out = venv.run(*[a.format(tmp=tmp_path) for a in args])
    assert out.returncode == 2, (out.stdout, out.stderr)
    lines = out.stderr.strip().splitlines()
    assert lines[-1].startswith("rcube: error: ") and lines[-1].endswith(f"pip install 'rcube[{extra}]'"), out.stderr
    assert "Traceback" not in out.stderr


def test_with_the_mujoco_extra_verify_runs(venv):
    venv.pip("install", f"{the_wheel()}[mujoco]")
    out = venv.run("verify", "--states", "2000", "--no-trajectories")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "mujoco" in venv.installed()


# -- the kernels' copies in this process (the wheel make installed) --------------------------

def each_kernel(fn):
    """fn() on each copy this CPU runs; {name: result}. The selection is put back after."""
    before = _native.kernels()["selected"]
    out = {}
    try:
        for name in _native.kernels()["available"]:
            _native.select_kernel(name)
            assert _native.kernels()["selected"] == name
            out[name] = fn()
    finally:
        _native.select_kernel(before)
    return out


def test_the_kernel_copies_give_the_same_bits(dev):
    """The baseline copy and the AVX2 one (on a CPU that has it) give bit-identical batched
    results: the same IEEE operations, no fused multiply-add in either."""
    rng = np.random.default_rng(7)
    n = 4097  # a short tail too
    th = rng.uniform(-1, 1, (n, 3)) * dev.theta_max
    dth = rng.uniform(-10, 10, (n, 3))
    ddth = rng.uniform(-1000, 1000, (n, 3))
    f = rng.uniform(-1, 1, (n, 3))

    def all_batched():
        tau = dev.inverse_dynamics(th, dth, ddth, force=f)
        return [tau, dev.gravity_torque(th), dev.mass_matrix(th), dev.forward_dynamics(th, dth, tau, force=f)]

    runs = each_kernel(all_batched)
    assert "baseline" in runs
    if "avx2" in _native.kernels()["cpu"]:
        assert set(runs) == {"baseline", "avx2"}
    first = next(iter(runs.values()))
    for name, arrays in runs.items():
        for a, b in zip(first, arrays):
            assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), name
    # and the single-state path agrees with every copy
    one = dev.inverse_dynamics(th[5], dth[5], ddth[5], force=f[5])
    assert np.array_equal(one.view(np.uint64), first[0][5].view(np.uint64))


def test_select_kernel_refuses_an_unknown_name():
    with pytest.raises(ValueError, match="one of auto, baseline, avx2"):
        _native.select_kernel("avx9")
