"""The portable wheel (`make wheel`, docs/BUILD.md), and the Rust tests on its build.

  python tools/wheel.py build        maturin build --zig --compatibility manylinux2014 into dist/,
                                     then auditwheel show: fails unless the wheel is manylinux2014
                                     (glibc 2.17) or more portable
  python tools/wheel.py cargo ARGS   cargo ARGS in the environment maturin built the wheel in

The wheel is built for the x86-64 baseline (RUSTFLAGS overrides any build.rustflags; the batched
kernels choose their AVX2 copy at run time) and linked by zig against glibc 2.17, so maturin
builds for the explicit target x86_64-unknown-linux-gnu with zig as C compiler and linker. Cargo
would then build every dependency a second time for `cargo test` (other target, other linker,
other C compiler). `build` keeps the environment maturin ran cargo in (the zig wrappers it made),
from maturin's own log of the command, and `cargo` runs cargo in it with the same target and
flags, so the Rust tests reuse the wheel's dependencies. Where that environment cannot be found
(another maturin), `cargo` says so and runs cargo plainly: slower, as correct.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DIST = ROOT / "dist"
ENV_FILE = ROOT / "target" / "wheel-cargo-env.json"
TARGET = "x86_64-unknown-linux-gnu"
RUSTFLAGS = "-C target-cpu=x86-64"
# The most recent glibc a manylinux2014 wheel may need.
GLIBC_MAX = (2, 17)
# A line of maturin's own log (RUST_LOG): a timestamp first, maybe in colour.
LOG_LINE = re.compile(r"^(\x1b\[[0-9;]*m)?\d{4}-\d\d-\d\dT")


def _bin(name: str) -> str:
    return str(Path(sys.executable).parent / name)


def _cargo_env(line: str) -> dict[str, str] | None:
    """The variables of maturin's logged `env -u CARGO K=V ... "cargo" "rustc" ...` line (the
    interpreter's, PyO3's, are left out: they are the extension's only)."""
    m = re.search(r"Running (env .*)$", line)
    if not m:
        return None
    words = shlex.split(m.group(1))
    env: dict[str, str] = {}
    k = 1
    while k < len(words) and words[k] != "cargo":
        if words[k] == "-u":
            k += 2
            continue
        key, sep, value = words[k].partition("=")
        if not sep:
            return None
        if not key.startswith(("PYO3_", "PYTHON_SYS_")):
            env[key] = value
        k += 1
    return env if k < len(words) and "--target" in words[k:] else None


def build() -> int:
    DIST.mkdir(exist_ok=True)
    for old in DIST.glob("rcube-*.whl"):
        old.unlink()
    for stale in (ROOT / "python" / "rcube").glob("_native*.so"):  # left by an in-place build
        stale.unlink()
    env = _env(RUSTFLAGS=RUSTFLAGS, RUST_LOG="maturin::compile=debug")
    cmd = [_bin("maturin"), "build", "--release", "--zig", "--compatibility", "manylinux2014", "--out", str(DIST)]
    print("wheel: " + " ".join(cmd[1:]), flush=True)
    cargo_env = None
    with subprocess.Popen(cmd, cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True, errors="replace") as p:
        assert p.stderr is not None
        for line in p.stderr:
            if LOG_LINE.match(line):  # maturin's log: only the cargo command's environment is kept
                cargo_env = _cargo_env(line) or cargo_env
                continue
            sys.stderr.write(line)
    if p.returncode != 0:
        print(f"wheel: maturin failed ({p.returncode})", file=sys.stderr)
        return p.returncode
    ENV_FILE.parent.mkdir(exist_ok=True)
    if cargo_env:
        ENV_FILE.write_text(json.dumps({"env": cargo_env, "rustflags": RUSTFLAGS, "target": TARGET}, indent=1))
    else:
        ENV_FILE.unlink(missing_ok=True)
        print("wheel: maturin's cargo environment not found in its log: the Rust tests will build on their own",
              file=sys.stderr)
    wheels = sorted(DIST.glob("rcube-*.whl"))
    if len(wheels) != 1:
        print(f"wheel: expected one wheel in {DIST}, found {len(wheels)}", file=sys.stderr)
        return 1
    return check(wheels[0])


def check(wheel: Path) -> int:
    """auditwheel show: the platform tag the wheel's symbols allow must be manylinux_2_17 or older."""
    out = subprocess.run([_bin("auditwheel"), "show", str(wheel)], capture_output=True, text=True)
    text = " ".join((out.stdout + out.stderr).split())
    m = re.search(r'is consistent with the following platform tag: "manylinux_(\d+)_(\d+)_x86_64"', text)
    if out.returncode != 0 or not m:
        print(f"wheel: auditwheel show {wheel.name} found no manylinux tag:\n{out.stdout}{out.stderr}", file=sys.stderr)
        return 1
    glibc = (int(m.group(1)), int(m.group(2)))
    if glibc > GLIBC_MAX:
        print(f"wheel: {wheel.name} needs glibc {glibc[0]}.{glibc[1]} (manylinux_{glibc[0]}_{glibc[1]}): "
              f"more than manylinux2014's {GLIBC_MAX[0]}.{GLIBC_MAX[1]}\n{out.stdout}", file=sys.stderr)
        return 1
    print(f"wheel: {wheel.relative_to(ROOT)}: auditwheel: manylinux_{glibc[0]}_{glibc[1]}_x86_64 (manylinux2014 or better)")
    return 0


def _env(**extra: str) -> dict[str, str]:
    """The environment with this venv's tools (maturin, zig) first on PATH."""
    env = dict(os.environ, **extra)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    return env


def cargo(args: list[str]) -> int:
    env = _env()
    cmd = ["cargo", *args]
    try:
        saved = json.loads(ENV_FILE.read_text())
    except (OSError, ValueError):
        saved = None
    if saved:
        env.update(saved["env"])
        env["RUSTFLAGS"] = saved["rustflags"]
        cmd[2:2] = ["--target", saved["target"]]
    else:
        print(f"wheel: no {ENV_FILE.relative_to(ROOT)}: cargo runs on its own build", file=sys.stderr)
    return subprocess.run(cmd, cwd=ROOT, env=env).returncode


def main(argv: list[str]) -> int:
    if argv[:1] == ["build"] and len(argv) == 1:
        return build()
    if argv[:1] == ["check"] and len(argv) == 2:
        return check(Path(argv[1]))
    if argv[:1] == ["cargo"] and len(argv) > 1:
        return cargo(argv[1:])
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
