"""Subcommands of `rcube`: one module each, with `register(subparsers)`."""

from __future__ import annotations

import argparse

from ..device import Device


def add_device_option(sp: argparse.ArgumentParser) -> argparse.ArgumentParser:
    sp.add_argument("--device", metavar="FILE", help="device file (TOML); default: the prototype")
    return sp


def add_twin_start_options(sp: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """How the twin comes up: encoders with an unknown zero, and miswiring (for homing and the
    self-test)."""
    sp.add_argument("--unknown-zero", type=nonneg_int, metavar="SEED",
                    help="the twin's encoders count from an unknown offset drawn from SEED, as incremental encoders do")
    sp.add_argument("--miswire", action="append", metavar="FAULT=N",
                    help="wire the twin wrong: reversed_motor=N, swapped_encoder=N or dead_pot=N, N in 1..3 (repeatable)")
    return sp


def twin_start(args) -> dict:
    """The Session's `twin` settings for `add_twin_start_options`."""
    twin: dict = {}
    if args.unknown_zero is not None:
        twin["unknown_zero_seed"] = args.unknown_zero
    for spec in args.miswire or ():
        key, eq, n = spec.partition("=")
        if not eq or not n.strip().isdigit():
            raise ValueError(f"--miswire {spec!r}: give FAULT=N, e.g. reversed_motor=2")
        twin.setdefault("wiring", {})[key.strip()] = int(n)
    return twin


def add_page_options(sp: argparse.ArgumentParser, when: str = "") -> argparse.ArgumentParser:
    """Where a 3D page is served (`rcube view`, `rcube replay --view`)."""
    sp.add_argument("--host", default="127.0.0.1", help=f"{when}the page's address (default 127.0.0.1)")
    sp.add_argument("--port", type=int, default=8080, help=f"{when}the page's port (default 8080; 0: any free one)")
    sp.add_argument("--allow-remote", action="store_true", help=f"{when}allow a --host that is not loopback")
    sp.add_argument("--no-browser", action="store_true", help=f"{when}do not open a browser")
    return sp


def add_bench_runs(sp: argparse.ArgumentParser, module: str) -> argparse.ArgumentParser:
    """A benchmark command of interleaved pairs of loop runs: `rcube.<module>`'s `run` and
    `format_results`, its options, and its output."""
    sp.set_defaults(func=lambda args: _run_bench(args, module))
    sp.add_argument("--seconds", type=float, default=20.0, metavar="S", help="length of each loop run (default 20)")
    sp.add_argument("--pairs", type=positive_int, default=3, metavar="N", help="interleaved pairs of runs (default 3)")
    sp.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    return sp


def _run_bench(args, module: str) -> int:
    import importlib
    import json
    import math

    bench = importlib.import_module(f"rcube.{module}")
    if not (math.isfinite(args.seconds) and args.seconds >= bench.MIN_SECONDS):
        raise ValueError(f"--seconds {args.seconds}: each run must last at least {bench.MIN_SECONDS:g} s")
    r = bench.run(load_device(args), seconds=args.seconds, pairs=args.pairs)
    print(json.dumps(r, indent=2) if args.json else bench.format_results(r))
    return 0


def positive_int(text: str) -> int:
    """An argparse type: a whole number of at least 1 (argparse reports anything else)."""
    n = int(text)
    if n < 1:
        raise ValueError
    return n


def nonneg_int(text: str) -> int:
    """An argparse type: a whole number of at least 0 (argparse reports anything else)."""
    n = int(text)
    if n < 0:
        raise ValueError
    return n


def load_device(args) -> Device:
    return Device.load(args.device)
